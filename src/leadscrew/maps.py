"""Stability maps over two parameters: verdict, spectral abscissa and mechanism per point.

:func:`stability_map` evaluates a model over a grid of two parameters (linear or
logarithmic axes) as one batched drive, in chunks of grid rows that run on a few
threads (the compiled kernels and NumPy's array loops release the GIL), with no
Python loop per point:

* the verdict is the exact test :func:`leadscrew.polynomials.classify` of the
  model's characteristic polynomial (Lienard-Chipart; the conservative test for an
  undamped model), so rounding cannot move a boundary;
* the spectral abscissa comes from the roots of the same polynomial
  (:func:`leadscrew.polynomials.roots_and_abscissa`, warm-started along each row);
* the boundary field is :func:`leadscrew.polynomials.hurwitz_margin`, whose zero
  contour is the stability boundary (the figures draw it);
* the mechanism of every unstable point is a set of flags (:data:`MECHANISMS`).

Mechanism rules. For the 2-DOF models the chapter's closed forms decide
(:mod:`leadscrew.criteria`, coefficients a4 .. a0 and D1 .. D5):

* undamped (a3 = a1 = 0): mode coupling when a2^2 - 4 a4 a0 < 0 (7.22, flutter: the
  squared frequencies are complex); the (7.21)-type condition when a2 <= 0 for the
  s-polynomial (the chapter's a2 > 0 in the frequency equation: the squared
  frequencies have negative real parts). Both can hold at once (Fig. 7.3);
* damped: the kinematic constraint when D1 <= 0 (7.48, support model only); the
  (7.21)-type condition when D2 <= 0 or D3 <= 0 (a coefficient of the characteristic
  polynomial fails: (7.31)-(7.32), the damped form of a2 > 0); otherwise mode
  coupling: all coefficients are positive and stability is lost through the
  Hurwitz minors (7.33)-(7.34), whose boundary is (7.36) or (7.49).

For the 3-DOF model (no closed forms in the chapter) an eigenvalue rule with the
same meaning on the unstable eigenvalues s (Re s > 0, or the rightmost one): mode
coupling when one of them is complex (a merged pair, flutter); the (7.21)-type
condition when one has |Re s| >= |Im s|, that is, its squared frequency -s^2 has a
negative real part. For an undamped model this reproduces (7.21) and (7.22) exactly.

With velocity-dependent friction (the physics page, :ref:`physics-friction`) the
chapter's closed forms hold only where the slope mu'_ss of the friction law is zero, so
wherever a grid has a slope the verdict and abscissa come from the characteristic
polynomial of the full model (with its friction law), and the mechanism from the rule
of negative slope: an unstable point that is stable (or marginal) when analysed with
mu'_ss = 0 at the same mu_ss is flagged :data:`NEGATIVE_SLOPE` where mu'_ss < 0; one
that is unstable there too keeps the mechanism the rules above give it there. A rising
coefficient (mu'_ss > 0) is positive damping, which can still destabilize mode coupling
when it acts in one place only (as the chapter's Lemmas 7.5-7.6 for c, c_c): such a point
gets the eigenvalue rule of the 3-DOF model on its own eigenvalues.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from . import criteria, polynomials
from ._grid import check_job_size, check_parameter, check_values, is_log_spaced
from .errors import ParameterError
from .mechanisms import (
    KINEMATIC_CONSTRAINT,
    MECHANISMS,
    MODE_COUPLING,
    NEGATIVE_SLOPE,
    NEGATIVE_SQUARED_FREQUENCY,
)
from .models import LeadScrewModel, get_model
from .params import UNITS, Drive

__all__ = [
    "StabilityMap",
    "stability_map",
    "MECHANISMS",
    "MODE_COUPLING",
    "NEGATIVE_SQUARED_FREQUENCY",
    "KINEMATIC_CONSTRAINT",
    "NEGATIVE_SLOPE",
    "mechanism",
]


#: Grid points per chunk: small enough for the temporaries to stay in cache.
_CHUNK_POINTS = 1 << 16


@dataclass(frozen=True, eq=False)
class StabilityMap:
    """Stability of steady sliding over a grid of two parameters.

    Attributes
    ----------
    model : str
        Name of the model ("threads", "supports" or "3dof").
    drive : Drive
        The fixed parameters (the axes' own values in it are not used).
    x_name, y_name : str
        Parameters along the columns and the rows.
    x : ndarray, shape (nx,)
        Values of ``x_name`` [its unit, :attr:`x_unit`].
    y : ndarray, shape (ny,)
        Values of ``y_name`` [:attr:`y_unit`].
    x_log, y_log : bool
        Whether the axis is geometrically spaced (plotted on a log scale).
    verdict : ndarray of int8, shape (ny, nx)
        0 stable, 1 marginal, 2 unstable (exact test,
        :func:`leadscrew.polynomials.classify`).
    abscissa : ndarray, shape (ny, nx)
        Spectral abscissa, the largest real part of the eigenvalues [1/s].
    margin : ndarray, shape (ny, nx)
        :func:`leadscrew.polynomials.hurwitz_margin`: the exact Hurwitz quantity
        whose zero level is the stability boundary [-].
    mechanism : ndarray of int8, shape (ny, nx)
        Sum of the :data:`MECHANISMS` flags at unstable points, 0 elsewhere.
    wall_s : float, [s]
        Wall-clock time of the computation.
    """

    model: str
    drive: Drive
    x_name: str
    y_name: str
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    x_log: bool
    y_log: bool
    verdict: NDArray[np.int8]
    abscissa: NDArray[np.float64]
    margin: NDArray[np.float64]
    mechanism: NDArray[np.int8]
    wall_s: float

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx)."""
        return self.verdict.shape

    @property
    def x_unit(self) -> str:
        """Unit of the x parameter."""
        return UNITS[self.x_name]

    @property
    def y_unit(self) -> str:
        """Unit of the y parameter."""
        return UNITS[self.y_name]

    @property
    def unstable(self) -> NDArray[np.bool_]:
        """Mask of the unstable points, shape (ny, nx)."""
        return self.verdict == polynomials.UNSTABLE

    @property
    def unstable_fraction(self) -> float:
        """Fraction of the grid points that are unstable."""
        return float(np.mean(self.unstable))

    def has_mechanism(self, flag: int) -> NDArray[np.bool_]:
        """Mask of the points where a mechanism acts, shape (ny, nx).

        Parameters
        ----------
        flag : int
            One of :data:`MECHANISMS` (``MODE_COUPLING``, ...).
        """
        return (self.mechanism & flag) != 0

    def unstable_runs(self, y_value: float) -> list[tuple[float, float]]:
        """Unstable ranges of x along the grid row nearest to ``y_value``.

        Parameters
        ----------
        y_value : float
            Value of the y parameter [:attr:`y_unit`].

        Returns
        -------
        list of (float, float)
            First and last unstable grid value of x of each run [:attr:`x_unit`]
            (grid resolution; use :func:`leadscrew.loci.unstable_intervals` for
            refined edges).
        """
        row = int(np.argmin(np.abs(self.y - y_value)))
        idx = np.flatnonzero(self.unstable[row])
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1) if idx.size else []
        return [(float(self.x[r[0]]), float(self.x[r[-1]])) for r in runs]

    def summary(self) -> dict[str, Any]:
        """The stable JSON of ``leadscrew map --json``."""
        return {"x": self.x_name, "y": self.y_name, "shape": list(self.shape),
                "unstable_fraction": self.unstable_fraction, "wall_s": self.wall_s}

    def plot(self, ax: Any = None, **kwargs: Any):
        """Draw the map in the chapter's idiom.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw into.
        **kwargs
            Options of :func:`leadscrew.plotting.maps.plot_map` (``style``, ...).

        Returns
        -------
        PlotHandle
        """
        from .plotting.maps import plot_map

        return plot_map(self, ax, **kwargs)

    def to_xarray(self):
        """The map as an :class:`xarray.Dataset` with dimensions (y_name, x_name) and units."""
        import xarray as xr

        dims = (self.y_name, self.x_name)
        ds = xr.Dataset(
            {
                "verdict": (dims, self.verdict, {"description": "0 stable, 1 marginal, 2 unstable"}),
                "abscissa": (dims, self.abscissa, {"units": "1/s", "description": "spectral abscissa"}),
                "margin": (dims, self.margin, {"units": "-", "description": "Hurwitz margin, 0 on boundary"}),
                "mechanism": (dims, self.mechanism, {"description": json.dumps(MECHANISMS)}),
            },
            coords={
                self.x_name: (self.x_name, self.x, {"units": self.x_unit}),
                self.y_name: (self.y_name, self.y, {"units": self.y_unit}),
            },
            attrs={"model": self.model, "wall_s": self.wall_s,
                   "parameters": json.dumps({k: float(v) for k, v in self.drive.as_dict().items()})},
        )
        return ds

    def save(self, path: str | Path) -> Path:
        """Write the map to ``.npz`` (arrays x, y, verdict, abscissa, margin, mechanism,
        plus x_name, y_name, x_unit, y_unit, model, parameters as JSON) or ``.nc``.

        Parameters
        ----------
        path : str or Path
            Output file; the format follows the suffix.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        suffix = path.suffix.lower()
        if suffix == ".npz":
            np.savez_compressed(
                path, x=self.x, y=self.y, verdict=self.verdict, abscissa=self.abscissa,
                margin=self.margin, mechanism=self.mechanism, x_name=self.x_name, y_name=self.y_name,
                x_unit=self.x_unit, y_unit=self.y_unit, model=self.model,
                parameters=json.dumps({k: float(v) for k, v in self.drive.as_dict().items()}),
            )
        elif suffix == ".nc":
            self.to_xarray().to_netcdf(path)
        else:
            raise ParameterError("path", f"must end in .npz or .nc, got {path.name!r}")
        return path


def _axis(axis: Any, label: str) -> tuple[str, NDArray, bool]:
    """Check a (name, values) axis; returns name, values and whether they are log-spaced."""
    try:
        name, values = axis
    except (TypeError, ValueError):
        raise ParameterError(label, "must be a (name, values) pair") from None
    values = check_values(str(name), values, label=label)
    return str(name), values, is_log_spaced(values)


def _routh_hurwitz_mechanism(rh: criteria.RouthHurwitz, *, kinematic: bool) -> NDArray:
    """Mechanism flags of a 2-DOF model from its Routh-Hurwitz quantities (module notes)."""
    a4, a3, a2, a1, a0 = np.moveaxis(rh.coefficients, -1, 0)
    undamped = (a3 == 0) & (a1 == 0)
    flags = np.zeros(np.shape(a4), dtype=np.int8)
    coupling = np.where(undamped, a2 * a2 - 4 * a4 * a0 < 0, (rh.D2 > 0) & (rh.D3 > 0))
    negative_w2 = np.where(undamped, a2 <= 0, (rh.D2 <= 0) | (rh.D3 <= 0))
    if kinematic:
        constrained = rh.D1 <= 0
        flags |= np.where(constrained, KINEMATIC_CONSTRAINT, 0).astype(np.int8)
        coupling &= ~constrained
        negative_w2 &= ~constrained
    flags |= np.where(coupling, MODE_COUPLING, 0).astype(np.int8)
    flags |= np.where(negative_w2, NEGATIVE_SQUARED_FREQUENCY, 0).astype(np.int8)
    return flags


@njit(nogil=True, cache=True, error_model="numpy")
def _eigenvalue_mechanism(z: NDArray, unstable: NDArray) -> NDArray:
    """Mechanism flags from eigenvalues z (N, 2n) at the unstable points (module notes)."""
    flags = np.zeros(unstable.size, dtype=np.int8)
    for p in np.flatnonzero(unstable):
        size = top = -np.inf
        for k in range(z.shape[1]):
            size = max(size, abs(z[p, k]))
            top = max(top, z[p, k].real)
        for k in range(z.shape[1]):
            re, im = z[p, k].real, abs(z[p, k].imag)
            if re > 1e-9 * size or re == top:  # active: growing, or the rightmost
                if im > 1e-6 * size:
                    flags[p] |= MODE_COUPLING
                if abs(re) >= im:
                    flags[p] |= NEGATIVE_SQUARED_FREQUENCY
    return flags


def _chapter_mechanism(model: LeadScrewModel, a: NDArray, unstable: NDArray,
                       z: NDArray | None = None) -> NDArray:
    """The chapter's mechanism flags (module notes) at the unstable points of a model without slope.

    ``z`` are the roots of ``a`` when already known (only models without a closed form use them).
    """
    rh = model.routh_hurwitz()
    if rh is not None:
        return np.where(unstable, _routh_hurwitz_mechanism(rh, kinematic=model.kinematic_constraint), 0)
    if not np.any(unstable):
        return np.zeros(unstable.shape, dtype=np.int8)
    if z is None:  # on the whole grid: its warm starts make that cheaper than the unstable points alone
        z = polynomials.roots(a)
    return _eigenvalue_mechanism(z.reshape(-1, z.shape[-1]), unstable.ravel()).reshape(unstable.shape)


def _evaluate(model: LeadScrewModel) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Verdict, abscissa, margin and mechanism of a batched model (one chunk)."""
    a, a0 = model._polynomials()
    verdict, margin = polynomials.verdict_and_margin(a)
    unstable = verdict == polynomials.UNSTABLE
    z, abscissa = polynomials.roots_and_abscissa(a)
    if not model.drive.has_slope:
        mechanism = _chapter_mechanism(model, a, unstable, z)
    else:  # the negative-slope rule against the same drive at mu'_ss = 0 (module notes)
        reference = model.without_slope()  # its polynomial is a0: the same matrices without the slope term
        unstable0 = (polynomials.classify(a0) == polynomials.UNSTABLE) & unstable
        by_slope = unstable & ~unstable0
        falling = by_slope & (model.drive.dmu_ss < 0)
        rising = by_slope & ~falling  # a positive slope can destabilize too (damping in one place)
        mechanism = np.where(unstable0, _chapter_mechanism(reference, a0, unstable0),
                             np.where(falling, NEGATIVE_SLOPE, 0))
        if np.any(rising):
            mechanism = mechanism | _eigenvalue_mechanism(z.reshape(-1, z.shape[-1]),
                                                          rising.ravel()).reshape(rising.shape)
    return verdict.astype(np.int8), abscissa, margin, np.asarray(mechanism).astype(np.int8)


def mechanism(model: LeadScrewModel) -> int:
    """Mechanism flags of the model's (single or batched) drive, 0 where stable.

    The rules of :func:`stability_map` (module notes), at the model's own drive.

    Parameters
    ----------
    model : LeadScrewModel
        The model, with its friction law.

    Returns
    -------
    int or ndarray of int8
        Sum of :data:`MECHANISMS` flags (:func:`leadscrew.mechanisms.mechanism_names`
        gives their names); an array of the drive's shape for a batched drive.
    """
    flags = _evaluate(model)[3]
    return int(flags) if flags.ndim == 0 else flags


def stability_map(
    model: LeadScrewModel | str,
    x: tuple[str, ArrayLike],
    y: tuple[str, ArrayLike],
    *,
    workers: int = 2,
    progress: bool = False,
) -> StabilityMap:
    """Stability of steady sliding over a grid of two parameters.

    Parameters
    ----------
    model : LeadScrewModel or str
        The model, its friction law (:attr:`LeadScrewModel.friction`) and the drive
        that fixes the other parameters, or a model name ("threads", "supports",
        "3dof") for the default drive (Table 7.1) and the book's law.
    x : (str, array_like)
        Parameter along the columns and its increasing values (SI units of
        :data:`leadscrew.params.UNITS`, e.g. ``("kc", np.geomspace(1e5, 1e8, 400))``
        for kc [N/m]); geometric spacing is detected and plotted on a log axis.
    y : (str, array_like)
        Parameter along the rows and its values, as ``x``.
    workers : int, optional
        Threads that evaluate chunks of rows in parallel.
    progress : bool, optional
        Show a progress bar (tqdm) over the chunks.

    Returns
    -------
    StabilityMap
        Verdict, spectral abscissa [1/s], Hurwitz margin and mechanism, each of
        shape (ny, nx).

    Raises
    ------
    ParameterError
        For an unknown parameter, one that does not enter the model, the same
        parameter on both axes, axis values that are not increasing, or values
        that break a rule of the drive (e.g. mu >= cot(lam)).

    Examples
    --------
    >>> import numpy as np
    >>> from leadscrew import CompliantThreads, Drive
    >>> from leadscrew.maps import stability_map
    >>> m = stability_map(CompliantThreads(Drive(c=0.0, cc=0.0)),
    ...                   ("kc", np.geomspace(1e5, 1e8, 50)), ("mu", np.linspace(0, 0.3, 40)))
    >>> m.shape
    (40, 50)
    """
    start = time.perf_counter()
    if isinstance(model, str):
        model = get_model(model)
    xn, xv, xlog = _axis(x, "x")
    yn, yv, ylog = _axis(y, "y")
    for name in (xn, yn):
        check_parameter(model, name)
    if xn == yn:
        raise ParameterError("y", f"must differ from the x parameter ({xn!r})")
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ParameterError("workers", f"must be a whole number of at least 1, got {workers!r}")
    # the whole grid's drive (16 parameters) and four result arrays, plus the chunk work
    check_job_size(xv.size * yv.size, 16 * 8 + 32, f"a {yv.size} x {xv.size} map", label="x, y",
                   hint="use fewer points per axis, or map sub-ranges one by one and join them")
    base = model.drive
    base.replace(**{xn: xv[None, :], yn: yv[:, None]})  # validates the whole grid before any work
    ny, nx = yv.size, xv.size
    rows = max(1, _CHUNK_POINTS // nx)
    chunks = [slice(i, min(i + rows, ny)) for i in range(0, ny, rows)]
    verdict = np.empty((ny, nx), dtype=np.int8)
    abscissa = np.empty((ny, nx))
    margin = np.empty((ny, nx))
    mechanism = np.empty((ny, nx), dtype=np.int8)

    def work(rows_: slice) -> None:
        drive = base.replace(**{xn: xv[None, :], yn: yv[rows_, None]})
        out = _evaluate(model.with_drive(drive))
        for arr, val in zip((verdict, abscissa, margin, mechanism), out, strict=True):
            arr[rows_] = np.broadcast_to(val, (rows_.stop - rows_.start, nx))

    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        futures = [pool.submit(work, c) for c in chunks]
        try:
            iterator: Sequence = futures
            if progress:
                from tqdm.auto import tqdm

                iterator = tqdm(futures, desc=f"map {model.name} {yn} x {xn}", unit="chunk")
            for fut in iterator:
                fut.result()
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise
    return StabilityMap(
        model=model.name, drive=base, x_name=xn, y_name=yn, x=xv, y=yv, x_log=xlog, y_log=ylog,
        verdict=verdict, abscissa=abscissa, margin=margin, mechanism=mechanism,
        wall_s=time.perf_counter() - start,
    )
