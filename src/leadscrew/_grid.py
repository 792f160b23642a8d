"""Parameters, axes and grids: the one place for their rules.

Every analysis that varies drive parameters checks them here: that a parameter enters
the model (:func:`check_parameter`), that a range is valid (:func:`check_range`: finite,
``lo < hi``, ``lo > 0`` on a log axis), that a grid has enough points
(:func:`check_points`), that given values form an axis (:func:`check_values`), and
whether an axis is logarithmic (:func:`is_log_spaced`, the one rule). It also holds the
batched model along a parameter and the vectorized bisection that refines where a
grid verdict changes.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import polynomials
from .errors import ParameterError
from .models import LeadScrewModel
from .params import DEFAULTS, PARAMETER_NAMES, unknown_name_error

__all__: list[str] = []

#: Fraction of physical memory one job's arrays may take (:func:`check_job_size`).
MEMORY_FRACTION = 0.25


def memory_budget() -> int:
    """Bytes a single job may allocate: :data:`MEMORY_FRACTION` of physical memory.

    ``$LEADSCREW_MEMORY_BYTES`` overrides the physical memory (for tests and for
    shared machines); where neither is known, 8 GiB is assumed.
    """
    env = os.environ.get("LEADSCREW_MEMORY_BYTES")
    if env:
        try:
            return int(MEMORY_FRACTION * float(env))
        except ValueError:
            pass
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        total = 8 << 30
    return int(MEMORY_FRACTION * total)


def _bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} B"  # pragma: no cover


def check_job_size(n_points: float, bytes_per_point: float, what: str, *, label: str = "n",
                   hint: str = "use fewer points or split the range into chunks and run them one by one"
                   ) -> int:
    """Refuse a job whose arrays would not fit in :data:`MEMORY_FRACTION` of memory.

    The one memory guard of the toolkit: every entry point that allocates per point
    (grids, maps, loci, sweeps, scans, simulation output) calls it before allocating.

    Parameters
    ----------
    n_points : float
        Number of points (grid values, map cells, sweep points, output samples).
    bytes_per_point : float
        Memory each point takes, [B].
    what : str
        What the points are, for the message.
    label : str, optional
        The option or parameter named in the error.
    hint : str, optional
        How to chunk the job.

    Returns
    -------
    int
        ``n_points`` as an int.
    """
    need = float(n_points) * float(bytes_per_point)
    budget = memory_budget()
    if not np.isfinite(need) or need > budget:
        raise ParameterError(
            label, f"{what}: {float(n_points):.4g} points would need {_bytes(need)}, more than "
            f"{MEMORY_FRACTION:.0%} of memory ({_bytes(budget)}); {hint}")
    return int(n_points)


#: Memory per axis value of the analyses along one parameter (a batched drive, its
#: characteristic polynomial, eigenvalues and verdicts), [B]: a generous bound.
BYTES_PER_VALUE = 4096

#: Relative width to which edges are bisected: far below the promised 1e-6, far above
#: rounding, so the edge is exact to the verdict's own resolution.
EDGE_RTOL = 1e-10


def check_parameter(model: LeadScrewModel, param: str) -> None:
    """Raise :class:`ParameterError` unless ``param`` enters ``model`` and the drive is single.

    Parameters
    ----------
    model : LeadScrewModel
        The model whose parameters may vary.
    param : str
        The parameter's name.
    """
    if param not in DEFAULTS:
        raise unknown_name_error(param, PARAMETER_NAMES)
    if param not in model.parameters:
        raise ParameterError(
            param, f"does not enter the {model.name!r} model; its parameters are "
            f"{', '.join(model.parameters)}"
        )
    if model.drive.shape != ():
        raise ParameterError("drive", "a parameter sweep needs a single drive, not a batch")


def check_range(name: str, lo: float, hi: float, *, log: bool = False, label: str | None = None
                ) -> tuple[float, float]:
    """A checked range ``(lo, hi)``: finite, ``lo < hi``, and ``lo > 0`` on a log axis.

    Parameters
    ----------
    name : str
        The parameter the range is of.
    lo, hi : float, [unit of the parameter]
        The ends.
    log : bool, optional
        Whether the axis is logarithmic.
    label : str, optional
        What the error names (an option such as ``--range``); default ``name``.

    Returns
    -------
    (float, float)
    """
    label = label or name
    try:
        lo, hi = float(lo), float(hi)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(label, f"range of {name} must be two numbers, got {lo!r} .. {hi!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo >= hi:
        raise ParameterError(label, f"range of {name} must satisfy LO < HI, got {lo:g} .. {hi:g}")
    if log and lo <= 0:
        raise ParameterError(label, f"a log range of {name} needs LO > 0, got {lo:g}")
    return lo, hi


def check_points(n: int, label: str = "n") -> int:
    """A checked number of grid points (at least 2).

    Parameters
    ----------
    n : int
        Number of points.
    label : str, optional
        What the error names.
    """
    try:
        ok = int(n) == n and n >= 2
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ParameterError(label, f"needs a whole number of at least 2 points, got {n!r}")
    return int(n)


def axis_values(name: str, lo: float, hi: float, n: int, *, log: bool = False,
                label: str | None = None) -> NDArray[np.float64]:
    """``n`` checked grid values from ``lo`` to ``hi``, log-spaced when ``log``.

    Parameters
    ----------
    name : str
        The parameter.
    lo, hi : float, [unit of the parameter]
        The ends (:func:`check_range`).
    n : int
        Number of points (:func:`check_points`).
    log : bool, optional
        Log-spaced values.
    label : str, optional
        What errors name; default ``name``.
    """
    lo, hi = check_range(name, lo, hi, log=log, label=label)
    n = check_points(n, label="n" if label is None else label)
    check_job_size(n, BYTES_PER_VALUE, f"an axis of {name}", label="n" if label is None else label)
    return np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)


def check_values(name: str, values: ArrayLike, *, label: str | None = None, min_size: int = 2
                 ) -> NDArray[np.float64]:
    """Given axis values, checked: 1-D, finite, strictly increasing, at least ``min_size``.

    Parameters
    ----------
    name : str
        The parameter.
    values : array_like, shape (n,), [unit of the parameter]
        The values.
    label : str, optional
        What errors name; default ``name``.
    min_size : int, optional
        Fewest values accepted.
    """
    label = label or name
    try:
        v = np.asarray(values, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(label, f"values of {name} must be numbers") from None
    if v.ndim != 1 or v.size < min_size:
        raise ParameterError(label, f"values of {name} must be a 1-D array of at least {min_size} numbers")
    if not np.all(np.isfinite(v)):
        raise ParameterError(label, f"values of {name} must be finite")
    if np.any(np.diff(v) <= 0):
        raise ParameterError(label, f"values of {name} must be strictly increasing")
    return v


def is_log_spaced(values: ArrayLike) -> bool:
    """Whether an axis is logarithmic: positive values in equal ratios, not equal steps.

    The one rule of the toolkit: grids made by ``np.geomspace`` are log axes, grids made
    by ``np.linspace`` are not, two points are not.

    Parameters
    ----------
    values : array_like, shape (n,)
        Strictly increasing axis values.
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size < 3 or np.any(v <= 0):
        return False
    ratios, steps = np.diff(np.log(v)), np.diff(v)
    return bool(np.allclose(ratios, ratios[0], rtol=1e-6) and not np.allclose(steps, steps[0], rtol=1e-6))


def batched_model(model: LeadScrewModel, param: str, values: ArrayLike) -> LeadScrewModel:
    """The model with ``param`` replaced by an array of values (a batched drive).

    Parameters
    ----------
    model : LeadScrewModel
        The model.
    param : str
        The parameter.
    values : array_like, [unit of param]
        Its values.
    """
    return model.with_drive(model.drive.replace(**{param: np.asarray(values, dtype=float)}))


def verdicts(model: LeadScrewModel, param: str, values: ArrayLike) -> NDArray[np.int_]:
    """Exact verdicts (0 stable, 1 marginal, 2 unstable) at each value of ``param``.

    Parameters
    ----------
    model : LeadScrewModel
        The model.
    param : str
        The parameter.
    values : array_like, [unit of param]
        Its values.
    """
    return polynomials.classify(batched_model(model, param, values).characteristic_polynomial())


def bisect(predicate: Callable[[NDArray], NDArray], a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """Edges where a boolean ``predicate`` changes between ``a`` and ``b``, all at once.

    ``predicate(a) != predicate(b)`` element-wise; the brackets are halved together
    until each is narrower than :data:`EDGE_RTOL` relative to its ends.

    Parameters
    ----------
    predicate : callable
        Vectorized: array of values to array of booleans (or labels).
    a, b : array_like
        The brackets' ends.
    """
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)
    if a.size == 0:
        return a
    fa = predicate(a)
    while np.any(np.abs(b - a) > EDGE_RTOL * np.maximum(np.abs(a), np.abs(b))):
        mid = 0.5 * (a + b)
        fm = predicate(mid)
        same = fm == fa
        a = np.where(same, mid, a)
        b = np.where(same, b, mid)
    return 0.5 * (a + b)


def grid_edges(flags: NDArray, values: NDArray, predicate: Callable[[NDArray], NDArray]) -> NDArray:
    """Refined positions where ``flags`` on the grid ``values`` change.

    Parameters
    ----------
    flags : ndarray, shape (n,)
        The predicate on the grid.
    values : ndarray, shape (n,)
        The grid.
    predicate : callable
        The predicate, for :func:`bisect`.
    """
    i = np.flatnonzero(flags[1:] != flags[:-1])
    return bisect(predicate, values[i], values[i + 1])


def intervals(flags: NDArray, values: NDArray, edges: NDArray) -> list[tuple[float, float]]:
    """Intervals where ``flags`` hold, from the grid flags and the refined edges between them.

    Parameters
    ----------
    flags : ndarray of bool, shape (n,)
        The condition on the grid.
    values : ndarray, shape (n,)
        The grid.
    edges : ndarray
        The refined changes of ``flags`` (:func:`grid_edges`).
    """
    bounds = [float(values[0])] if flags[0] else []
    bounds += [float(e) for e in edges]
    if flags[-1]:
        bounds.append(float(values[-1]))
    return [(bounds[j], bounds[j + 1]) for j in range(0, len(bounds), 2)]
