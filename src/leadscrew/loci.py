"""Eigenvalues of the linear models along one parameter, and the unstable ranges.

:func:`eigenvalue_loci` evaluates the eigenvalues of a model's state matrix over a grid of one
parameter in one batched call, tracks the branches by continuity (each mode is one
curve, as in Figs. 7.2, 7.4, 7.6 and 7.8), gives the exact stability verdict at every
value and locates the coalescence points (two eigenvalues meeting) and the stability
boundaries by bisection. :func:`unstable_intervals` gives only the unstable ranges,
from the exact polynomial verdict alone (no eigenvalues), with every edge refined to a
relative accuracy of 1e-6 or better.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import polynomials
from ._grid import (
    axis_values,
    batched_model,
    check_parameter,
    check_values,
    grid_edges,
    intervals,
    is_log_spaced,
    verdicts,
)
from .models import LeadScrewModel
from .params import UNITS

__all__ = ["EigenvalueLoci", "eigenvalue_loci", "unstable_intervals", "COALESCENCE_KINDS"]

#: Kinds of coalescence: two modes' frequencies merge on the imaginary axis (the
#: undamped flutter boundary, mode coupling), or a conjugate pair meets on the real
#: axis (a mode becomes overdamped, or a real pair appears).
COALESCENCE_KINDS = ("mode coupling", "real axis")

def _eigenvalues(model: LeadScrewModel, param: str, values: NDArray) -> NDArray:
    """Eigenvalues of the state matrix at each value, shape (len(values), 2n)."""
    return np.linalg.eigvals(batched_model(model, param, values).state_matrix())


def unstable_intervals(model: LeadScrewModel, param: str, lo: float, hi: float, *, log: bool = False,
                       n: int = 401) -> list[tuple[float, float]]:
    """Ranges of one parameter in which steady sliding is unstable.

    The exact verdict (:func:`leadscrew.polynomials.classify`) is evaluated on a grid
    of ``n`` values in one batched call; every change of verdict between neighbours is
    then bisected on the same exact verdict to a relative accuracy of 1e-10.

    Parameters
    ----------
    model : LeadScrewModel
        Model with a single drive; the other parameters stay at its values.
    param : str
        Parameter name, one of ``model.parameters``.
    lo, hi : float, [unit of param]
        Range (``lo < hi``).
    log : bool, optional
        Log-spaced grid (needs ``lo > 0``).
    n : int, optional
        Grid points; an unstable (or stable) range narrower than the grid spacing
        can be missed.

    Returns
    -------
    list of (float, float), [unit of param]
        Unstable intervals, increasing; an interval that reaches an end of the range
        ends there. Marginal points (an undamped model at best) count as not unstable.

    Raises
    ------
    ParameterError
        For a parameter the model does not have, an invalid range, or values that
        break a rule of the drive.
    """
    check_parameter(model, param)
    values = axis_values(param, lo, hi, n, log=log)

    def unstable(v: NDArray) -> NDArray:
        return verdicts(model, param, v) == polynomials.UNSTABLE

    flags = unstable(values)
    return intervals(flags, values, grid_edges(flags, values, unstable))


@dataclass(frozen=True, eq=False)
class EigenvalueLoci:
    """Eigenvalues of a linear model along one parameter (result of :func:`eigenvalue_loci`).

    Attributes
    ----------
    model : str
        Model name ("threads", "supports" or "3dof").
    param : str
        The varied parameter; ``unit`` is its unit.
    unit : str
    values : ndarray, shape (n,), [unit]
        Parameter values, increasing.
    eigenvalues : ndarray of complex, shape (n, 2 dof), [1/s]
        Column j is branch j, tracked by continuity (nearest-neighbour assignment
        between consecutive values), so each eigenvalue is one curve.
    verdict : ndarray of int, shape (n,)
        Exact verdict at each value: 0 stable, 1 marginal, 2 unstable.
    unstable : tuple of (float, float), [unit]
        Unstable intervals with refined edges (see :func:`unstable_intervals`).
    boundaries : ndarray, shape (k,), [unit]
        The interior edges of ``unstable`` (stability boundaries), increasing.
    boundary_eigenvalues : ndarray of complex, shape (k,), [1/s]
        At each boundary, the eigenvalue (upper half plane) on the imaginary axis.
    coalescence : ndarray, shape (c,), [unit]
        Parameter values at which two eigenvalues coincide, refined by bisection.
    coalescence_eigenvalues : ndarray of complex, shape (c,), [1/s]
        The double eigenvalue there (upper half plane).
    coalescence_kinds : tuple of str, length c
        One of :data:`COALESCENCE_KINDS`.
    mode : ndarray of int, shape (2 dof,)
        Mode number of each branch (conjugate branches share one), from the order
        of the natural frequencies at the first value.
    log : bool
        True when the values are log-spaced (plots then use a log axis).
    """

    model: str
    param: str
    unit: str
    values: NDArray[np.float64]
    eigenvalues: NDArray[np.complex128]
    verdict: NDArray[np.int_]
    unstable: tuple[tuple[float, float], ...]
    boundaries: NDArray[np.float64]
    boundary_eigenvalues: NDArray[np.complex128]
    coalescence: NDArray[np.float64]
    coalescence_eigenvalues: NDArray[np.complex128]
    coalescence_kinds: tuple[str, ...]
    mode: NDArray[np.int_]
    log: bool

    @property
    def real_parts(self) -> NDArray[np.float64]:
        """Real parts of the branches, shape (n, 2 dof), [1/s]."""
        return self.eigenvalues.real

    @property
    def frequencies_hz(self) -> NDArray[np.float64]:
        """Damped frequencies |Im| / (2 pi) of the branches, shape (n, 2 dof), [Hz]."""
        return np.abs(self.eigenvalues.imag) / (2 * np.pi)

    @property
    def spectral_abscissa(self) -> NDArray[np.float64]:
        """Largest real part at each value, shape (n,), [1/s]."""
        return self.eigenvalues.real.max(axis=-1)

    def summary(self) -> dict[str, Any]:
        """Plain data: parameter, unit, range, unstable intervals, boundaries, coalescences."""
        return {
            "model": self.model,
            "param": self.param,
            "unit": self.unit,
            "range": [float(self.values[0]), float(self.values[-1])],
            "n": int(self.values.size),
            "unstable": [list(iv) for iv in self.unstable],
            "boundaries": [
                {"value": float(v), "eigenvalue": [float(z.real), float(z.imag)],
                 "frequency_hz": float(abs(z.imag) / (2 * np.pi))}
                for v, z in zip(self.boundaries, self.boundary_eigenvalues, strict=True)
            ],
            "coalescence": [
                {"value": float(v), "kind": k, "eigenvalue": [float(z.real), float(z.imag)],
                 "frequency_hz": float(abs(z.imag) / (2 * np.pi))}
                for v, z, k in zip(self.coalescence, self.coalescence_eigenvalues,
                                   self.coalescence_kinds, strict=True)
            ],
        }

    def save(self, path: str | Path) -> Path:
        """Write the arrays with their coordinates and units to ``.npz``.

        Arrays: ``values`` [unit], ``eigenvalues`` (n, 2 dof) [1/s], ``real_part``
        [1/s], ``frequency_hz`` [Hz], ``verdict``, ``unstable`` (k, 2) [unit],
        ``coalescence`` [unit], ``coalescence_kind``, ``mode``; ``param``, ``unit``
        and ``units`` (a JSON string mapping each array to its unit).

        Parameters
        ----------
        path : str or Path
            Output file (``.npz``).
        """
        import json

        path = Path(path)
        units = {"values": self.unit, "eigenvalues": "1/s", "real_part": "1/s",
                 "frequency_hz": "Hz", "verdict": "0 stable, 1 marginal, 2 unstable",
                 "unstable": self.unit, "coalescence": self.unit, "boundaries": self.unit}
        np.savez(
            path, values=self.values, eigenvalues=self.eigenvalues, real_part=self.real_parts,
            frequency_hz=self.frequencies_hz, verdict=self.verdict,
            unstable=np.asarray(self.unstable, dtype=float).reshape(-1, 2),
            boundaries=self.boundaries, coalescence=self.coalescence,
            coalescence_kind=np.asarray(self.coalescence_kinds, dtype=str), mode=self.mode,
            param=self.param, unit=self.unit, model=self.model, units=json.dumps(units),
        )
        return path

    def plot(self, ax: Any = None, **kwargs: Any):
        """Real parts and frequencies against the parameter (Figs. 7.2, 7.4, 7.6, 7.8).

        Parameters
        ----------
        ax : array of 2 matplotlib Axes, optional
            Axes for (a) the real parts and (b) the frequencies; new figure if omitted.
        **kwargs
            Passed to :func:`leadscrew.plotting.loci.plot_loci`.

        Returns
        -------
        PlotHandle
        """
        from .plotting.loci import plot_loci

        return plot_loci(self, ax=ax, **kwargs)

    def plot_poles(self, ax: Any = None, **kwargs: Any):
        """Pole cloud: every eigenvalue of the sweep coloured by the parameter value.

        Parameters
        ----------
        ax : matplotlib Axes, optional
        **kwargs
            Passed to :func:`leadscrew.plotting.loci.plot_pole_cloud`.

        Returns
        -------
        PlotHandle
        """
        from .plotting.loci import plot_pole_cloud

        return plot_pole_cloud(self, ax=ax, **kwargs)


def _track(ev: NDArray) -> NDArray:
    """Reorder each row of ``ev`` (n, m) so that the columns are continuous branches."""
    from scipy.optimize import linear_sum_assignment  # here: scipy.optimize costs ~0.5 s to import

    out = np.empty_like(ev)
    out[0] = ev[0][np.lexsort((-ev[0].imag, np.abs(ev[0])))]
    for t in range(1, ev.shape[0]):
        cost = np.abs(out[t - 1][:, None] - ev[t][None, :])
        _, col = linear_sum_assignment(cost)
        out[t] = ev[t][col]
    return out


def _critical(ev: NDArray) -> NDArray:
    """Per row, the upper-half-plane eigenvalue with the largest real part."""
    score = np.where(ev.imag >= 0, ev.real, -np.inf)
    return ev[np.arange(ev.shape[0]), np.argmax(score, axis=-1)]


def _closest_pair(ev: NDArray) -> NDArray:
    """Per row, the mean of the two closest eigenvalues, folded into the upper half plane."""
    d = np.abs(ev[:, :, None] - ev[:, None, :])
    m = ev.shape[-1]
    d[:, np.arange(m), np.arange(m)] = np.inf
    flat = np.argmin(d.reshape(ev.shape[0], -1), axis=-1)
    i, j = np.unravel_index(flat, (m, m))
    rows = np.arange(ev.shape[0])
    mean = 0.5 * (ev[rows, i] + ev[rows, j])
    return mean.real + 1j * np.abs(mean.imag)


def eigenvalue_loci(model: LeadScrewModel, param: str, values: ArrayLike) -> EigenvalueLoci:
    """Eigenvalues of the linear model as one parameter varies.

    Parameters
    ----------
    model : LeadScrewModel
        Model with a single drive; the other parameters stay at its values.
    param : str
        Parameter name, one of ``model.parameters``.
    values : array_like, shape (n,), [unit of param]
        Strictly increasing values (n >= 2), e.g. ``np.geomspace(1e4, 1e8, 400)``.

    Returns
    -------
    EigenvalueLoci
        Tracked eigenvalue branches, verdicts, unstable intervals with edges refined
        to 1e-10 relative, and coalescence points.

    Raises
    ------
    ParameterError
        For a parameter the model does not have, values that are not strictly
        increasing, or values that break a rule of the drive.

    Notes
    -----
    Coalescences are located where the structure of the spectrum changes: the number
    of real eigenvalues (a pair meets on the real axis), or, for an undamped model
    (even characteristic polynomial), the exact verdict between marginal and unstable
    (two frequencies merge: the flutter boundary (7.22)). A damped model has no exact
    frequency coalescence in one parameter; its flutter onset is the stability
    boundary (``boundaries``).
    """
    check_parameter(model, param)
    values = check_values(param, values)
    batch = batched_model(model, param, values)
    ev = _track(np.linalg.eigvals(batch.state_matrix()))
    poly = batch.characteristic_polynomial()
    verdict = polynomials.classify(poly)

    def unstable(v: NDArray) -> NDArray:
        return verdicts(model, param, v) == polynomials.UNSTABLE

    flags = verdict == polynomials.UNSTABLE
    edges = grid_edges(flags, values, unstable)
    ranges = intervals(flags, values, edges)
    boundary_ev = _critical(_eigenvalues(model, param, edges)) if edges.size else np.zeros(0, complex)

    def n_real(v: NDArray) -> NDArray:
        return np.sum(_eigenvalues(model, param, v).imag == 0, axis=-1)

    real_edges = grid_edges(np.sum(ev.imag == 0, axis=-1), values, n_real)
    def flutter(v: NDArray) -> NDArray:
        """Unstable with an even polynomial: past an undamped frequency coalescence."""
        a = batched_model(model, param, v).characteristic_polynomial()
        even = np.all(a[..., -2::-2] == 0, axis=-1)
        return even & (polynomials.classify(a) == polynomials.UNSTABLE)

    even = np.all(poly[:, -2::-2] == 0, axis=-1)
    flutter_edges = grid_edges(even & flags, values, flutter)
    co = np.concatenate([flutter_edges, real_edges])
    kinds = np.array([COALESCENCE_KINDS[0]] * flutter_edges.size + [COALESCENCE_KINDS[1]] * real_edges.size,
                     dtype=object)
    order = np.argsort(co)
    co, kinds = co[order], kinds[order]
    co_ev = _closest_pair(_eigenvalues(model, param, co)) if co.size else np.zeros(0, complex)

    mode = np.arange(ev.shape[1]) // 2  # _track sorts the first row by |lambda|: pairs
    return EigenvalueLoci(
        model=model.name, param=param, unit=UNITS[param], values=values, eigenvalues=ev,
        verdict=verdict, unstable=tuple(ranges), boundaries=edges,
        boundary_eigenvalues=np.asarray(boundary_ev), coalescence=co,
        coalescence_eigenvalues=np.asarray(co_ev), coalescence_kinds=tuple(kinds), mode=mode,
        log=is_log_spaced(values),
    )


_DEPRECATED = {"sweep": "eigenvalue_loci", "EigenSweep": "EigenvalueLoci"}


def __getattr__(name: str) -> Any:
    """The 0.1 names ``sweep`` and ``EigenSweep``, for one release, with a warning."""
    if name in _DEPRECATED:
        import warnings

        warnings.warn(f"leadscrew.loci.{name} is deprecated and will be removed in 0.3: use "
                      f"{_DEPRECATED[name]}", DeprecationWarning, stacklevel=2)
        return globals()[_DEPRECATED[name]]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
