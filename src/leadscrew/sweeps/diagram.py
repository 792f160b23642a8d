"""Bifurcation diagrams: stick-slip simulations along one parameter (Figs. 7.9, 7.11, 7.13).

:func:`bifurcation` simulates the drive at every value and returns a
:class:`BifurcationResult`: the two-sided Poincare points (section y1' = 0), dominant
frequency and amplitude at each value, beside the eigenvalues of the linear model.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._json import finite_or_none
from ..loci import EigenvalueLoci
from ..models import LeadScrewModel
from ..params import UNITS, Drive
from ._points import (
    SCALARS,
    checked_axis,
    columns,
    compute,
    linear_loci,
    model_of,
    point_settings,
    start_workers,
    sweep_spec,
)

__all__ = ["BifurcationResult", "bifurcation"]


# ----------------------------------------------------------------- bifurcation
@dataclass(frozen=True, eq=False)
class BifurcationResult:
    """A one-parameter sweep of stick-slip simulations (result of :func:`bifurcation`).

    Attributes
    ----------
    model : str
        Model name ("threads", "supports" or "3dof").
    drive : Drive
        The drive; ``param`` holds its first swept value, the rest are the fixed values.
    param : str
        The swept parameter; ``unit`` is its unit.
    unit : str
    values : ndarray, shape (n,), [unit]
        Swept values, increasing.
    poincare : tuple of ndarray, length n, [rad]
        y1 at every crossing of the section y1' = 0 (both directions) in the kept
        window, per value (ragged; empty where the point failed).
    dominant_frequency_hz : ndarray, shape (n,), [Hz]
        Dominant frequency of y1 in the kept window; NaN where failed.
    amplitude_rad : ndarray, shape (n,), [rad]
        max |y1| in the kept window; NaN where failed.
    mean_amplitude_rad : ndarray, shape (n,), [rad]
        The averaged amplitude of Fig. 7.15; NaN where failed.
    stick_fraction : ndarray, shape (n,), [-]
        Fraction of the kept window spent stuck; NaN where failed.
    errors : tuple of (str or None), length n
        Why a point failed ("Type: message"), None where it succeeded.
    linear : EigenvalueLoci
        Eigenvalues of the linear model on a fine grid over the same range.
    settings : dict
        Simulation settings (t_end [s], discard [s], ic, friction, rtol, atol, options).
    out_dir : Path or None
        The store the points came from (None for a temporary one).
    reused : int
        How many points were read from the store, computed by an earlier run.
    """

    model: str
    drive: Drive
    param: str
    unit: str
    values: NDArray[np.float64]
    poincare: tuple[NDArray[np.float64], ...]
    dominant_frequency_hz: NDArray[np.float64]
    amplitude_rad: NDArray[np.float64]
    mean_amplitude_rad: NDArray[np.float64]
    stick_fraction: NDArray[np.float64]
    errors: tuple[str | None, ...]
    linear: EigenvalueLoci = field(repr=False)
    settings: dict = field(default_factory=dict)
    out_dir: Path | None = None
    reused: int = 0

    @property
    def success(self) -> NDArray[np.bool_]:
        """True where the point succeeded, shape (n,)."""
        return np.array([e is None for e in self.errors])

    @property
    def failed(self) -> list[dict[str, Any]]:
        """``[{"value": v, "error": "..."}]`` for every failed point."""
        return [{"value": float(v), "error": e} for v, e in zip(self.values, self.errors, strict=True)
                if e is not None]

    def distinct_points(self, rtol: float = 2e-3) -> NDArray[np.int_]:
        """Number of distinct Poincare values at each parameter value, shape (n,).

        A period-1 cycle whose y1 has one maximum and one minimum gives 2, a
        period-doubled one 4, a chaotic motion many; 0 where the point failed or never
        crossed the section.

        Parameters
        ----------
        rtol : float, [-]
            Values closer than ``rtol`` times the amplitude count as one.
        """
        out = np.zeros(self.values.size, dtype=int)
        for i, p in enumerate(self.poincare):
            if p.size:
                gaps = np.diff(np.sort(p)) > rtol * max(self.amplitude_rad[i], np.finfo(float).tiny)
                out[i] = 1 + int(gaps.sum())
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain data, the stable JSON of ``leadscrew bifurcation --json`` (NaN as null)."""
        return {
            "param": self.param,
            "values": self.values.tolist(),
            "poincare": [p.tolist() for p in self.poincare],
            "dominant_frequency_hz": [finite_or_none(f) for f in self.dominant_frequency_hz],
            "amplitude_rad": [finite_or_none(a) for a in self.amplitude_rad],
            "failed": self.failed,
        }

    def to_xarray(self):
        """The result as an :class:`xarray.Dataset`, units in each variable's attrs.

        Dimensions: the parameter's name (the swept values), ``crossing`` (Poincare points, padded
        with NaN; ``n_crossings`` counts them), ``<param>_linear`` and ``branch`` for
        the eigenvalues of the linear model.
        """
        import xarray as xr

        n_max = max((p.size for p in self.poincare), default=0)
        pc = np.full((self.values.size, n_max), np.nan)
        for i, p in enumerate(self.poincare):
            pc[i, :p.size] = p
        dim, lin = self.param, f"{self.param}_linear"
        data = {
            "poincare_y1": ((dim, "crossing"), pc,
                            {"units": "rad", "long_name": "y1 at y1' = 0 (two-sided Poincare section)"}),
            "n_crossings": (dim, np.array([p.size for p in self.poincare]), {"units": "1"}),
            **{k: (dim, getattr(self, k), {"units": u, "long_name": d})
               for k, (u, d) in SCALARS.items()},
            "error": (dim, np.array([e or "" for e in self.errors], dtype=object),
                      {"long_name": "error of a failed point, empty when it succeeded"}),
            "eigenvalue_real": ((lin, "branch"), self.linear.real_parts,
                                {"units": "1/s", "long_name": "real part of the eigenvalues"}),
            "eigenfrequency_hz": ((lin, "branch"), self.linear.frequencies_hz,
                                  {"units": "Hz", "long_name": "damped eigenfrequency |Im| / 2 pi"}),
        }
        coords = {dim: (dim, self.values, {"units": self.unit, "long_name": self.param}),
                  lin: (lin, self.linear.values, {"units": self.unit})}
        return xr.Dataset(data, coords=coords, attrs={
            "model": self.model, "param": self.param, "drive": json.dumps(self.drive.as_dict()),
            "settings": json.dumps(self.settings), "source": "leadscrew.sweeps"})

    def plot(self, ax: Any = None, **kwargs: Any):
        """The three panels of Figs. 7.9, 7.11, 7.13.

        (a) Poincare bifurcation diagram, y1 against the parameter; (b) dominant
        frequency (black) against the damped eigenfrequencies (dashed grey); (c) real
        parts of the eigenvalues.

        Parameters
        ----------
        ax : array of 3 matplotlib Axes, optional
            Axes for the panels; a new figure when omitted.
        **kwargs
            Passed to :func:`leadscrew.plotting.bifurcation.plot_bifurcation`.

        Returns
        -------
        PlotHandle
        """
        from ..plotting.bifurcation import plot_bifurcation

        return plot_bifurcation(self, ax=ax, **kwargs)


def bifurcation(model: LeadScrewModel, param: str, values: ArrayLike, *, t_end: float = 4.0,
                discard: float = 2.0, ic: Mapping[str, float] | None = None, friction: str = "book",
                rtol: float = 1e-8, atol: float = 1e-10, out_dir: str | Path | None = None,
                workers: int | None = None, scheduler: Any = None, retry_failed: bool = False,
                timeout_s: float | None = None, progress: bool = True,
                options: Mapping[str, Any] | None = None) -> BifurcationResult:
    """Simulate the drive at every value of one parameter (Figs. 7.9, 7.11, 7.13).

    Parameters
    ----------
    model : LeadScrewModel
        Model with a single drive; the other parameters stay at its values.
    param : str
        Parameter to sweep, one of ``model.parameters``.
    values : array_like, shape (n,), [unit of param]
        Strictly increasing values.
    t_end : float, [s]
        Simulated time of every run (the chapter: 4 s).
    discard : float, [s]
        Transient discarded before the Poincare points, frequency and amplitude are
        taken (the chapter: 2 s).
    ic : mapping of str to float, optional
        Initial deviation from steady sliding by state name (``y1`` [rad], ``y1dot``
        [rad/s], ...; see ``model.state_names``); the simulator's default (the
        chapter's y1' = -Omega/2) when omitted.
    friction : {"book", "exact"}
        Sliding direction of the friction law (see :func:`leadscrew.simulation.simulate`).
    rtol, atol : float
        Integrator tolerances.
    out_dir : str or Path, optional
        Directory of the point store: re-running with it resumes, computing only
        what is missing. A temporary store (lost afterwards) when omitted.
    workers : int, optional
        Local processes (default all cores; 1 = this process).
    scheduler : str or distributed.Client, optional
        Dask scheduler address (``tcp://host:8786``) or client, instead of local processes.
    retry_failed : bool
        Simulate again the points stored as failed (e.g. after a simulator fix).
    timeout_s : float, optional, [s]
        Wall-time limit of one point: a longer simulation is recorded as failed
        (``PointTimeout``) and the sweep goes on (local workers only).
    progress : bool
        Progress bar on stderr.
    options : mapping, optional
        Further keyword arguments of :func:`~leadscrew.simulation.simulate`.

    Returns
    -------
    BifurcationResult
        A point whose simulation raised or reported ``success=False`` is kept with
        its error (``.failed``); the others are unaffected.

    Raises
    ------
    ParameterError
        For an unknown or unused parameter, values that break a rule of the drive,
        invalid settings, or an ``out_dir`` that holds a different sweep.
    KeyboardInterrupt
        On Ctrl-C; the finished points are in ``out_dir``.

    Notes
    -----
    Worker processes are forked from a fork server, a fresh interpreter (see
    :class:`~leadscrew.sweeps.LocalExecutor`), and import the calling script again as
    with :mod:`multiprocessing`'s other start methods, so a script that calls this with
    ``workers > 1`` must do so under ``if __name__ == "__main__":``; the points
    themselves run ``leadscrew.sweeps``'s own point function, never code of the script.
    """
    start_workers(workers, scheduler)
    settings = point_settings(model, t_end=t_end, discard=discard, ic=ic, friction=friction, rtol=rtol,
                              atol=atol, options=options)
    spec = sweep_spec("bifurcation", model, [(param, checked_axis(model, param, values))], settings)
    # the linear loci need no simulation: a thread of this process computes them (its first use of
    # Numba included, ~1 s) while the points run
    pool = ThreadPoolExecutor(max_workers=1)
    try:
        linear = pool.submit(_linear_of, spec)
        records, kept, reused = compute(spec, out_dir, workers=workers, scheduler=scheduler,
                                        retry_failed=retry_failed, timeout_s=timeout_s, progress=progress)
        result = bifurcation_from_records(spec, records, kept, linear=linear.result())
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
    return dataclasses.replace(result, reused=reused)


def _linear_of(sweep: dict) -> EigenvalueLoci:
    """The linear loci of a one-parameter sweep (:func:`linear_loci` over its values)."""
    (param, vals), = sweep["axes"]
    values = np.asarray(vals, dtype=float)
    return linear_loci(model_of(sweep, **{param: values[0]}), param, values)


def bifurcation_from_records(spec: dict, records: Sequence, out_dir: Path | None, *,
                             linear: EigenvalueLoci | None = None) -> BifurcationResult:
    """The result of a one-parameter sweep from its spec and records (point order).

    ``linear``: its linear loci if already computed (:func:`_linear_of`).
    """
    (param, vals), = spec["axes"]
    values = np.asarray(vals, dtype=float)
    model = model_of(spec, **{param: values[0]})
    return line_result(model, param, values, columns(records), spec["settings"], out_dir, linear=linear)


def line_result(model: LeadScrewModel, param: str, values: NDArray, cols: dict, settings: dict,
                out_dir: Path | None, *, linear: EigenvalueLoci | None = None) -> BifurcationResult:
    """A :class:`BifurcationResult` from per-point columns, with the linear loci beside them.

    ``linear``: the loci of ``param`` over ``values`` if already computed.
    """
    return BifurcationResult(
        model=model.name, drive=model.drive, param=param, unit=UNITS[param], values=values,
        poincare=tuple(cols["poincare"]), errors=tuple(cols["errors"]),
        **{k: np.asarray(cols[k], dtype=float) for k in SCALARS},
        linear=linear_loci(model, param, values) if linear is None else linear, settings=settings,
        out_dir=out_dir,
    )


