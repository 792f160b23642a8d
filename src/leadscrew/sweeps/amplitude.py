"""Amplitude maps: stick-slip simulations over a grid of two parameters (Figs. 7.15, 7.16).

:func:`amplitude_map` returns an :class:`AmplitudeMap`, with bifurcation diagrams along a
row and a column of the grid.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._json import finite_or_none
from ..errors import ParameterError
from ..models import LeadScrewModel, get_model
from ..params import UNITS, Drive
from ._points import (
    LINEAR_MAP_POINTS,
    SCALARS,
    abscissa,
    checked_axis,
    columns,
    compute,
    fine,
    point_settings,
    start_workers,
    sweep_spec,
)
from .diagram import BifurcationResult, line_result

__all__ = ["AmplitudeMap", "amplitude_map"]


# --------------------------------------------------------------- amplitude map
@dataclass(frozen=True, eq=False)
class AmplitudeMap:
    """Stick-slip simulations over a grid of two parameters (result of :func:`amplitude_map`).

    Arrays are indexed ``[iy, ix]``: rows follow ``y_values``, columns ``x_values``.

    Attributes
    ----------
    model : str
    drive : Drive
        The fixed parameters (x and y at their first values).
    x_param, y_param : str
        The two swept parameters; ``x_unit``, ``y_unit`` their units.
    x_unit, y_unit : str
    x_values : ndarray, shape (nx,), [x_unit]
    y_values : ndarray, shape (ny,), [y_unit]
    mean_amplitude_rad : ndarray, shape (ny, nx), [rad]
        The averaged amplitude of y1 of Fig. 7.15; NaN where failed.
    amplitude_rad : ndarray, shape (ny, nx), [rad]
        max |y1| in the kept window.
    dominant_frequency_hz : ndarray, shape (ny, nx), [Hz]
    stick_fraction : ndarray, shape (ny, nx), [-]
    poincare : ndarray of object, shape (ny, nx)
        Each entry an ndarray of the Poincare points y1 [rad] at y1' = 0.
    errors : ndarray of object, shape (ny, nx)
        Error text of a failed point, None where it succeeded.
    spectral_abscissa : ndarray, shape (ny, nx), [1/s]
        Largest real part of the linear model's eigenvalues (> 0: steady sliding unstable).
    linear_x_values, linear_y_values : ndarray, shape (mx,), (my,), [x_unit], [y_unit]
        A finer grid over the same ranges, for the stability boundary of the plot.
    linear_abscissa : ndarray, shape (my, mx), [1/s]
        The spectral abscissa on that grid.
    settings : dict
    out_dir : Path or None
    reused : int
        How many points were read from the store, computed by an earlier run.
    """

    model: str
    drive: Drive
    x_param: str
    y_param: str
    x_unit: str
    y_unit: str
    x_values: NDArray[np.float64]
    y_values: NDArray[np.float64]
    mean_amplitude_rad: NDArray[np.float64]
    amplitude_rad: NDArray[np.float64]
    dominant_frequency_hz: NDArray[np.float64]
    stick_fraction: NDArray[np.float64]
    poincare: NDArray[np.object_] = field(repr=False)
    errors: NDArray[np.object_] = field(repr=False)
    spectral_abscissa: NDArray[np.float64] = field(repr=False)
    linear_x_values: NDArray[np.float64] = field(repr=False)
    linear_y_values: NDArray[np.float64] = field(repr=False)
    linear_abscissa: NDArray[np.float64] = field(repr=False)
    settings: dict = field(default_factory=dict)
    out_dir: Path | None = None
    reused: int = 0

    @property
    def failed(self) -> list[dict[str, Any]]:
        """``[{"x": x, "y": y, "error": "..."}]`` for every failed point."""
        return [{"x": float(self.x_values[j]), "y": float(self.y_values[i]), "error": self.errors[i, j]}
                for i, j in zip(*np.nonzero(self.errors != None), strict=True)]  # noqa: E711

    def _line(self, index: tuple, param: str, values: NDArray, **fixed: float) -> BifurcationResult:
        model = get_model(self.model, self.drive.replace(**fixed, **{param: values[0]}))
        cols = {k: getattr(self, k)[index] for k in SCALARS}
        cols["poincare"] = list(self.poincare[index])
        cols["errors"] = list(self.errors[index])
        return line_result(model, param, values, cols, self.settings, self.out_dir)

    def row(self, i: int) -> BifurcationResult:
        """Bifurcation diagram in ``x_param`` along row ``i`` (y = ``y_values[i]``), Fig. 7.16a.

        Parameters
        ----------
        i : int
            Row index into ``y_values``.
        """
        return self._line((i, slice(None)), self.x_param, self.x_values, **{self.y_param: self.y_values[i]})

    def column(self, j: int) -> BifurcationResult:
        """Bifurcation diagram in ``y_param`` along column ``j`` (x = ``x_values[j]``), Fig. 7.16b.

        Parameters
        ----------
        j : int
            Column index into ``x_values``.
        """
        return self._line((slice(None), j), self.y_param, self.y_values, **{self.x_param: self.x_values[j]})

    def to_dict(self) -> dict[str, Any]:
        """Plain data, the JSON of ``leadscrew amplitude-map --json`` (NaN as null)."""
        def grid(a):
            return [[finite_or_none(v) for v in row] for row in a]

        return {
            "x_param": self.x_param, "y_param": self.y_param,
            "x_values": self.x_values.tolist(), "y_values": self.y_values.tolist(),
            "mean_amplitude_rad": grid(self.mean_amplitude_rad), "amplitude_rad": grid(self.amplitude_rad),
            "dominant_frequency_hz": grid(self.dominant_frequency_hz), "failed": self.failed,
        }

    def to_xarray(self):
        """The map as an :class:`xarray.Dataset` on dims (``y_param``, ``x_param``), units in attrs.

        Poincare points are padded with NaN along ``crossing``.
        """
        import xarray as xr

        dims = (self.y_param, self.x_param)
        n_max = max((p.size for p in self.poincare.flat), default=0)
        pc = np.full(self.poincare.shape + (n_max,), np.nan)
        for idx, p in np.ndenumerate(self.poincare):
            pc[idx][:p.size] = p
        data = {
            **{k: (dims, getattr(self, k), {"units": u, "long_name": d}) for k, (u, d) in SCALARS.items()},
            "poincare_y1": (dims + ("crossing",), pc,
                            {"units": "rad", "long_name": "y1 at y1' = 0 (two-sided Poincare section)"}),
            "spectral_abscissa": (dims, self.spectral_abscissa, {
                "units": "1/s", "long_name": "largest real part of the linear eigenvalues"}),
            "error": (dims, np.vectorize(lambda e: e or "", otypes=[object])(self.errors),
                      {"long_name": "error of a failed point, empty when it succeeded"}),
        }
        coords = {self.x_param: (self.x_param, self.x_values, {"units": self.x_unit}),
                  self.y_param: (self.y_param, self.y_values, {"units": self.y_unit})}
        return xr.Dataset(data, coords=coords, attrs={
            "model": self.model, "drive": json.dumps(self.drive.as_dict()),
            "settings": json.dumps(self.settings), "source": "leadscrew.amplitude_map"})

    def plot(self, ax: Any = None, *, row: int | None = None, column: int | None = None, **kwargs: Any):
        """The map of Fig. 7.15 (log axes, colour = averaged amplitude [rad]).

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw into; a new figure when omitted.
        row, column : int, optional
            Grid row / column to mark dashed (the lines of :meth:`plot_lines`).
        **kwargs
            Passed to :func:`leadscrew.plotting.bifurcation.plot_amplitude_map`.

        Returns
        -------
        PlotHandle
        """
        from ..plotting.bifurcation import plot_amplitude_map

        return plot_amplitude_map(self, ax=ax, row=row, column=column, **kwargs)

    def plot_lines(self, row: int, column: int, ax: Any = None, **kwargs: Any):
        """Poincare bifurcation diagrams along ``row`` and ``column`` (Fig. 7.16a, b).

        Parameters
        ----------
        row, column : int
            Grid row (``x_param`` varies) and column (``y_param`` varies).
        ax : array of 2 matplotlib Axes, optional
            Axes to draw into; a new figure when omitted.
        **kwargs
            Passed to :func:`leadscrew.plotting.bifurcation.plot_poincare_lines`.

        Returns
        -------
        PlotHandle
        """
        from ..plotting.bifurcation import plot_poincare_lines

        return plot_poincare_lines([self.row(row), self.column(column)], ax=ax, **kwargs)


def amplitude_map(model: LeadScrewModel, x: tuple[str, ArrayLike], y: tuple[str, ArrayLike], *,
                  t_end: float = 4.0, discard: float = 1.0, ic: Mapping[str, float] | None = None,
                  friction: str = "book", rtol: float = 1e-8, atol: float = 1e-10,
                  out_dir: str | Path | None = None, workers: int | None = None, scheduler: Any = None,
                  retry_failed: bool = False, timeout_s: float | None = None, progress: bool = True,
                  options: Mapping[str, Any] | None = None) -> AmplitudeMap:
    """Simulate the drive over a grid of two parameters (Fig. 7.15).

    Parameters
    ----------
    model : LeadScrewModel
        Model with a single drive; the other parameters stay at its values.
    x, y : (str, array_like)
        Parameter name and strictly increasing values [its unit] of each axis, e.g.
        ``("c", np.geomspace(1e-5, 1e-3, 12))`` [N m s/rad].
    t_end : float, [s]
        Simulated time (Fig. 7.15: 4 s).
    discard : float, [s]
        Transient discarded (Fig. 7.15: the first second).
    ic : mapping of str to float, optional
        Initial deviation by state name [rad, rad/s]; Fig. 7.15 starts from
        y1' = y2' = -Omega/10.
    friction, rtol, atol, out_dir, workers, scheduler, retry_failed, progress, options
        As in :func:`bifurcation`.
    timeout_s : float, optional, [s]
        Wall-time limit of one point, as in :func:`bifurcation`.

    Returns
    -------
    AmplitudeMap
    """
    (xp, xv), (yp, yv) = x, y
    if xp == yp:
        raise ParameterError("y", f"the two axes must be different parameters, both are {xp!r}")
    start_workers(workers, scheduler)
    settings = point_settings(model, t_end=t_end, discard=discard, ic=ic, friction=friction, rtol=rtol,
                              atol=atol, options=options)
    axes = [(yp, checked_axis(model, yp, yv)), (xp, checked_axis(model, xp, xv))]
    spec = sweep_spec("amplitude_map", model, axes, settings)
    records, kept, reused = compute(spec, out_dir, workers=workers, scheduler=scheduler,
                                    retry_failed=retry_failed, timeout_s=timeout_s, progress=progress)
    return dataclasses.replace(map_from_records(spec, records, kept), reused=reused)


def map_from_records(spec: dict, records: Sequence, out_dir: Path | None) -> AmplitudeMap:
    """The result of a two-parameter sweep from its spec and records (point order)."""
    (yp, yv), (xp, xv) = spec["axes"]
    xs, ys = np.asarray(xv, dtype=float), np.asarray(yv, dtype=float)
    shape = (ys.size, xs.size)
    cols = columns(records)
    poincare = np.empty(shape, dtype=object)
    errors = np.empty(shape, dtype=object)
    for k, (p, e) in enumerate(zip(cols["poincare"], cols["errors"], strict=True)):
        poincare.flat[k], errors.flat[k] = p, e
    fx, fy = fine(xs, LINEAR_MAP_POINTS), fine(ys, LINEAR_MAP_POINTS)
    return AmplitudeMap(
        model=spec["model"], drive=Drive(**{**spec["drive"], xp: xs[0], yp: ys[0]}), x_param=xp, y_param=yp,
        x_unit=UNITS[xp], y_unit=UNITS[yp], x_values=xs, y_values=ys,
        **{k: cols[k].reshape(shape) for k in SCALARS}, poincare=poincare, errors=errors,
        spectral_abscissa=abscissa(spec, xp, xs, yp, ys), linear_x_values=fx, linear_y_values=fy,
        linear_abscissa=abscissa(spec, xp, fx, yp, fy), settings=spec["settings"], out_dir=out_dir,
    )


