"""Uncertainty boxes and the worst-case stability margin over them, by dense eigenvalue scans.

The margin of a design is its decay rate ``alpha = -max Re(lambda)`` [1/s] (every
eigenvalue has real part ``<= -alpha``) and, optionally, its smallest modal damping
ratio ``zeta = min(-Re(lambda) / |lambda|)``. Everything here evaluates the closed-form
state matrices of a batched :class:`~leadscrew.params.Drive` and their eigenvalues in
one vectorized call, so a box of thousands of points costs milliseconds.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from .._grid import check_parameter, check_range
from ..errors import ParameterError
from ..models import LeadScrewModel

__all__ = ["UncertaintyBox", "WorstCase", "margins", "worst_case", "worst_case_map", "mass_determinant",
           "kinematic_point"]

#: Largest number of eigenvalue problems evaluated in one batch (memory bound).
_CHUNK = 200_000


@dataclass(frozen=True)
class UncertaintyBox:
    """A box of uncertain model parameters.

    Attributes
    ----------
    names : tuple of str
        Parameter names (docs/physics.rst, 'The drive').
    lo, hi : ndarray, shape (d,)
        Bounds, SI units (``lam_deg`` in degrees), ``lo < hi``.
    log : ndarray of bool, shape (d,)
        Whether an axis is scanned and refined on a logarithmic scale.
    """

    names: tuple[str, ...]
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]
    log: NDArray[np.bool_]

    @classmethod
    def from_mapping(cls, uncertain: Mapping[str, Any], model: LeadScrewModel,
                     option: str = "uncertain") -> UncertaintyBox:
        """Build a box from ``{name: (lo, hi[, log])}``, checked against the model.

        Parameters
        ----------
        uncertain : mapping of str to (float, float[, bool])
            Ranges in SI units (``lam_deg`` in degrees); the flag marks a log axis.
        model : LeadScrewModel
            The model whose parameters may be uncertain; its drive checks the corners.
        option : str, optional
            Name used in the error for an empty box.

        Returns
        -------
        UncertaintyBox

        Raises
        ------
        ParameterError
            For an unknown name or one the model does not use, a malformed entry, an
            empty or inverted range, a log axis that is not positive, or bounds the
            drive refuses (for instance ``mu >= cot(lam)``).
        """
        if not uncertain:
            raise ParameterError(option, "give at least one uncertain parameter, as name: (lo, hi[, log])")
        names, lo, hi, log = [], [], [], []
        for name, entry in uncertain.items():
            check_parameter(model, name)
            try:
                a, b, *rest = entry
            except (TypeError, ValueError):
                rest = [None, None]
            if len(rest) > 1:
                raise ParameterError(name, f"an uncertain range must be (lo, hi[, log]), got {entry!r}")
            is_log = bool(rest[0]) if rest else False
            a, b = check_range(name, a, b, log=is_log)
            names.append(name)
            lo.append(a)
            hi.append(b)
            log.append(is_log)
        box = cls(tuple(names), np.array(lo), np.array(hi), np.array(log, dtype=bool))
        model.drive.replace(**box.corners_values())  # the drive checks every corner
        return box

    @property
    def ndim(self) -> int:
        """Number of uncertain parameters d."""
        return len(self.names)

    def to_physical(self, unit: ArrayLike) -> NDArray:
        """Map unit-cube coordinates to parameter values (geometric on log axes).

        Parameters
        ----------
        unit : array_like, shape (..., d)
            Coordinates in [0, 1] (clipped).

        Returns
        -------
        ndarray, shape (..., d)
            Parameter values, SI units.
        """
        unit = np.clip(np.asarray(unit, dtype=float), 0.0, 1.0)
        lin = self.lo + (self.hi - self.lo) * unit
        with np.errstate(divide="ignore", invalid="ignore"):
            geo = self.lo * (self.hi / self.lo) ** unit
        return np.where(self.log, geo, lin)

    def to_unit(self, values: ArrayLike) -> NDArray:
        """Inverse of :meth:`to_physical`.

        Parameters
        ----------
        values : array_like, shape (..., d)
            Parameter values, SI units.

        Returns
        -------
        ndarray, shape (..., d)
            Unit-cube coordinates.
        """
        values = np.asarray(values, dtype=float)
        lin = (values - self.lo) / (self.hi - self.lo)
        with np.errstate(divide="ignore", invalid="ignore"):
            geo = np.log(values / self.lo) / np.log(self.hi / self.lo)
        return np.where(self.log, geo, lin)

    def axes(self, n: int) -> tuple[NDArray, ...]:
        """Scan axes: ``n`` values per parameter, endpoints included (geometric on log axes).

        Parameters
        ----------
        n : int
            Points per axis.

        Returns
        -------
        tuple of ndarray, each shape (n,)
        """
        u = np.linspace(0.0, 1.0, n)
        return tuple(self.to_physical(np.outer(u, np.ones(self.ndim)))[:, i] for i in range(self.ndim))

    def grid(self, n: int, lead: int = 0) -> dict[str, NDArray]:
        """The box's ``n``-point axes as broadcastable arrays, after ``lead`` leading dimensions.

        Parameters
        ----------
        n : int
            Points per axis (:meth:`axes`).
        lead : int, optional
            Leading dimensions left free for a batch of designs.

        Returns
        -------
        dict of str to ndarray
            ``{name: values}``, axis ``lead + i`` of length ``n`` for the ``i``-th name.
        """
        out = {}
        for i, (name, ax) in enumerate(zip(self.names, self.axes(n), strict=True)):
            shape = [1] * (lead + self.ndim)
            shape[lead + i] = n
            out[name] = ax.reshape(shape)
        return out

    def corners(self) -> NDArray:
        """The 2**d corners and the centre, shape (2**d + 1, d), parameter values."""
        unit = np.array(list(itertools.product([0.0, 1.0], repeat=self.ndim)) + [[0.5] * self.ndim])
        return self.to_physical(unit)

    def corners_values(self) -> dict[str, NDArray]:
        """The corners as a dict of arrays, for a batched drive."""
        c = self.corners()
        return {name: c[:, i] for i, name in enumerate(self.names)}

    def named(self, point: ArrayLike) -> dict[str, float]:
        """One point of the box as ``{name: value}``.

        Parameters
        ----------
        point : array_like, shape (d,)
            Parameter values, SI units, in the order of :attr:`names`.

        Returns
        -------
        dict of str to float
        """
        return {name: float(v) for name, v in zip(self.names, np.asarray(point, dtype=float), strict=True)}

    def as_dict(self) -> dict[str, tuple[float, float, bool]]:
        """``{name: (lo, hi, log)}``."""
        return {n: (float(a), float(b), bool(g)) for n, a, b, g in zip(self.names, self.lo, self.hi,
                                                                       self.log, strict=True)}


def mass_determinant(model: LeadScrewModel, values: Mapping[str, ArrayLike]) -> NDArray:
    """det M of the linear model with some parameters replaced: independent of the damping.

    For the support model it is ``r_m^2 tan^2(lam) D1`` (7.38), the quantity of the
    kinematic constraint (7.48); the other models' mass matrices are always positive.

    Parameters
    ----------
    model : LeadScrewModel
        Supplies the model equations and the parameters not in ``values``.
    values : mapping of str to array_like
        Parameter values (SI units) that broadcast to one batch shape.

    Returns
    -------
    ndarray, shape (batch)
        The determinant of the mass matrix, SI units of its entries' product.
    """
    return np.linalg.det(model.with_drive(model.drive.replace(**values)).second_order()[0])


def kinematic_point(model: LeadScrewModel, box: UncertaintyBox, n: int) -> dict[str, float] | None:
    """The scan-grid point of smallest det M when the box reaches the kinematic constraint D1 <= 0.

    Parameters
    ----------
    model : LeadScrewModel
        Model and the fixed parameters.
    box : UncertaintyBox
        The uncertain parameters.
    n : int
        Points per axis of the scan grid (:meth:`UncertaintyBox.axes`).

    Returns
    -------
    dict of str to float or None
        ``{name: value}`` (SI units) of that point; None when det M > 0 on the whole grid.
    """
    det = np.broadcast_to(mass_determinant(model, box.grid(n)), (n,) * box.ndim)
    k = int(np.argmin(det))
    if det.flat[k] > 0:
        return None
    return box.named([ax[j] for ax, j in zip(box.axes(n), np.unravel_index(k, det.shape), strict=True)])


def margins(model: LeadScrewModel, values: Mapping[str, ArrayLike]) -> tuple[NDArray, NDArray]:
    """Decay margin and smallest damping ratio of the model's drive with some parameters replaced.

    Parameters
    ----------
    model : LeadScrewModel
        Supplies the model equations and the parameters not in ``values``.
    values : mapping of str to array_like
        Parameter values (SI units) that broadcast to one batch shape.

    Returns
    -------
    alpha : ndarray, shape (batch), [1/s]
        ``-max Re(lambda)``: positive when steady sliding is stable; ``-inf`` where the
        mass matrix is singular (the kinematic constraint D1 = 0 of the support model,
        where an eigenvalue passes through infinity).
    zeta : ndarray, shape (batch), [-]
        Smallest modal damping ratio ``min(-Re(lambda) / |lambda|)``; -1 where the mass
        matrix is singular.
    """
    arrays = dict(zip(values, np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in values.values())),
                      strict=True))
    shape = next(iter(arrays.values())).shape if arrays else ()
    size = int(np.prod(shape))
    flat = {k: v.reshape(-1) for k, v in arrays.items()}
    alpha, zeta = np.empty(size), np.empty(size)
    for start in range(0, max(size, 1), _CHUNK):
        part = {k: v[start:start + _CHUNK] for k, v in flat.items()}
        drive = model.drive.replace(**part)
        try:
            ev = np.linalg.eigvals(model.with_drive(drive).state_matrix())
        except np.linalg.LinAlgError:  # a singular mass matrix in the chunk: point by point
            count = len(next(iter(part.values()))) if part else 0
            ev = np.array([_eigenvalues_or_infinite(model, drive[i]) for i in range(count)]) if part else \
                _eigenvalues_or_infinite(model, drive)
        alpha[start:start + _CHUNK] = -ev.real.max(axis=-1)
        with np.errstate(invalid="ignore"):
            zeta[start:start + _CHUNK] = np.nan_to_num((-ev.real / np.abs(ev)), nan=-1.0).min(axis=-1)
    return alpha.reshape(shape), zeta.reshape(shape)


class _Unbounded(Exception):
    """Raised by the refinement at a point of infinite growth rate (singular mass matrix)."""

    def __init__(self, point: NDArray) -> None:
        super().__init__()
        self.point = point


def _eigenvalues_or_infinite(model: LeadScrewModel, drive) -> NDArray:
    """Eigenvalues of one design, all +inf when its mass matrix is singular."""
    try:
        return np.linalg.eigvals(model.with_drive(drive).state_matrix())
    except np.linalg.LinAlgError:
        return np.full(2 * model.dof, np.inf + 0j)


@dataclass(frozen=True)
class WorstCase:
    """The worst point of an uncertainty box for one design.

    Attributes
    ----------
    margin : float, [1/s]
        Worst-case decay margin ``min over the box of -max Re(lambda)``.
    point : ndarray, shape (d,)
        Parameter values where it is attained (SI units).
    damping_ratio : float, [-]
        Worst-case smallest damping ratio over the box.
    damping_ratio_point : ndarray, shape (d,)
        Where that is attained.
    axes : tuple of ndarray, each shape (n,)
        The scan axes.
    grid_margin : ndarray, shape (n,) * d, [1/s]
        Decay margin on the scan grid (``indexing="ij"``).
    grid_damping_ratio : ndarray, shape (n,) * d, [-]
        Smallest damping ratio on the scan grid.
    """

    margin: float
    point: NDArray[np.float64]
    damping_ratio: float
    damping_ratio_point: NDArray[np.float64]
    axes: tuple[NDArray[np.float64], ...]
    grid_margin: NDArray[np.float64]
    grid_damping_ratio: NDArray[np.float64]


def default_scan_points(ndim: int) -> int:
    """Points per axis of the default scan: about 2500 points in all, at least 9 per axis."""
    return max(9, int(round(2500 ** (1.0 / ndim))))


def worst_case(model: LeadScrewModel, box: UncertaintyBox, design: Mapping[str, float], *,
               n: int | None = None, refine: int = 3) -> WorstCase:
    """Worst-case margin of one design over a box: dense scan, then local refinement.

    Parameters
    ----------
    model : LeadScrewModel
        Model and the fixed parameters.
    box : UncertaintyBox
        The uncertain parameters.
    design : mapping of str to float
        The design's damping coefficients (SI units), e.g. ``{"c": 2e-4, "cc": 100}``.
    n : int, optional
        Scan points per axis (default :func:`default_scan_points`).
    refine : int, optional
        Number of best scan points from which a bounded Nelder-Mead search on the
        spectral abscissa (in unit-cube coordinates, logarithmic on log axes) looks for
        a worse point; 0 to skip.

    Returns
    -------
    WorstCase
    """
    n = default_scan_points(box.ndim) if n is None else n
    from .._grid import check_job_size  # the one memory guard (a scan is n**ndim drives)

    check_job_size(float(n) ** box.ndim, 2048, f"a scan of {n} points on each of {box.ndim} axes",
                   label="scan",
                   hint="use fewer scan points per axis")
    grid = box.grid(n)
    alpha, zeta = margins(model, {**dict(design), **grid})
    axes = box.axes(n)

    def at(index):
        return np.array([axes[i][j] for i, j in enumerate(np.unravel_index(index, alpha.shape))])

    def local(values_of, starts):
        best_val, best_pt = None, None
        for k in starts:
            x0 = box.to_unit(at(k))

            def f(u):
                pt = box.to_physical(u)
                value = float(values_of({**dict(design), **{nm: pt[i] for i, nm in enumerate(box.names)}}))
                if value == -np.inf:  # a singular mass matrix (kinematic constraint): nothing is worse
                    raise _Unbounded(pt)
                return value

            try:
                res = minimize(f, x0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * box.ndim,
                               options={"xatol": 1e-6, "fatol": 1e-9, "maxfev": 200 * box.ndim})
            except _Unbounded as stop:
                return -np.inf, stop.point
            if best_val is None or res.fun < best_val:
                best_val, best_pt = res.fun, box.to_physical(res.x)
        return best_val, best_pt

    order_a = np.argsort(alpha, axis=None)
    order_z = np.argsort(zeta, axis=None)
    a_min, a_pt = float(alpha.flat[order_a[0]]), at(order_a[0])
    z_min, z_pt = float(zeta.flat[order_z[0]]), at(order_z[0])
    if refine:
        val, pt = local(lambda v: margins(model, v)[0], order_a[:refine])
        if val < a_min:
            a_min, a_pt = val, pt
        val, pt = local(lambda v: margins(model, v)[1], order_z[:refine])
        if val < z_min:
            z_min, z_pt = val, pt
    return WorstCase(a_min, a_pt, z_min, z_pt, axes, alpha, zeta)


def worst_case_map(model: LeadScrewModel, box: UncertaintyBox, designs: Mapping[str, ArrayLike], *,
                   n: int = 9) -> tuple[NDArray, NDArray]:
    """Worst-case margins over a box for a whole grid of designs (scan only, no refinement).

    Parameters
    ----------
    model : LeadScrewModel
    box : UncertaintyBox
    designs : mapping of str to array_like
        Damping coefficients (SI units) broadcasting to the design shape D.
    n : int, optional
        Scan points per box axis, endpoints (the corners) included.

    Returns
    -------
    alpha : ndarray, shape D, [1/s]
        Worst-case decay margin of each design.
    zeta : ndarray, shape D, [-]
        Worst-case smallest damping ratio of each design.
    """
    arrays = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in designs.values()))
    shape = arrays[0].shape
    flat = [a.reshape(-1) for a in arrays]
    per = max(1, _CHUNK // n**box.ndim)
    out_a, out_z = np.empty(len(flat[0])), np.empty(len(flat[0]))
    for s in range(0, len(flat[0]), per):
        part = {k: v[s:s + per].reshape((-1,) + (1,) * box.ndim) for k, v in zip(designs, flat, strict=True)}
        alpha, zeta = margins(model, {**part, **box.grid(n, lead=1)})
        axes = tuple(range(1, 1 + box.ndim))
        out_a[s:s + per] = alpha.min(axis=axes)
        out_z[s:s + per] = zeta.min(axis=axes)
    return out_a.reshape(shape), out_z.reshape(shape)
