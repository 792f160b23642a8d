"""Certified robust stability over a box of uncertain parameters, and certified margins.

:func:`certify` decides whether every drive in a box of 1 to 3 uncertain parameters
has all its eigenvalues with real part below ``-alpha``, with one of three outcomes,
never a guess:

``certified``
    proved for the whole box;
``violated``
    a witness point whose eigenvalues, computed independently (NumPy, from the
    state matrix), have real part ``>= -alpha``;
``undecided``
    the boxes left at the subdivision limit, their volume fraction and where they lie.

The proof is a zero-exclusion argument on the characteristic polynomial shifted by
the decay rate, ``q(s) = p(s - alpha) = det(s^2 M + s (C - 2 alpha M) + K - alpha C +
alpha^2 M)`` (the closed-form matrices of Sects. 7.1 and 7.5). Its roots can leave the
open left half plane only through ``s = 0`` (``q(0) = a_n = 0``), a pair of imaginary
roots (the Hurwitz determinant ``Delta_{n-1} = 0``, Orlando's formula) or infinity
(``a_0 = det M = 0``). So on a box where ``a_0``, ``a_n`` and ``Delta_{n-1}`` are all
proved positive, stability is the same at every point, and one point proved stable by
the Lienard-Chipart conditions proves the whole box; a box where a necessary
condition is proved violated is unstable throughout. Boxes that are not decided are
bisected (branch and bound), up to a limit.

Range bounds are rigorous: every matrix entry is evaluated from the drive's
closed-form expressions in ball arithmetic (python-flint's ``arb``: midpoint-radius
intervals with outward-rounded radii and rigorous elementary functions, so the lead
angle's sines and tangents are enclosed too), together with enclosures of the
gradient over the box; a quantity's range is the intersection of its natural interval
extension and its mean-value (centred) form ``f(c) + grad f(X) . (X - c)``, whose
overestimation shrinks quadratically with the box.

:func:`certified_margin` brackets the worst-case decay rate ``min over the box of
-max Re(lambda)``: ``margin_lower`` is proved by a certificate at ``alpha =
margin_lower``, ``margin_upper`` is attained at a witness point. A certificate is
written with :meth:`Certificate.save` and re-checked by :func:`check_certificate`,
which trusts nothing but the file and the model.
"""

from __future__ import annotations

import heapq
import json
import time
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .design.box import UncertaintyBox, margins, worst_case
from .errors import LeadscrewError, ParameterError
from .models import LeadScrewModel, get_model
from .params import PARAMETER_NAMES, Drive
from .polynomials import _minor_monomials, determinant_polynomial

__all__ = [
    "CERTIFIED",
    "VIOLATED",
    "UNDECIDED",
    "LEAF_STATUSES",
    "Certificate",
    "CertificateError",
    "certify",
    "certified_margin",
    "check_certificate",
]

CERTIFIED, VIOLATED, UNDECIDED = "certified", "violated", "undecided"
#: Outcome of a leaf box of the subdivision: proved stable, proved unstable throughout, open.
LEAF_STATUSES = ("stable", "unstable", "undecided")
#: Most uncertain parameters of a certificate.
MAX_PARAMETERS = 3
#: Default limit on the boxes examined by the branch and bound.
MAX_BOXES = 20_000
#: Smallest width of a box in scan coordinates (a fraction of the range) that is still halved.
MIN_WIDTH = 1e-12
#: File format tag of a saved certificate.
FORMAT = "leadscrew-certificate/1"


class CertificateError(LeadscrewError):
    """A certificate file does not prove what it states; the message says which check failed."""


# ------------------------------------------------------------- Taylor models in arb
def _arb():
    try:
        import flint
    except ImportError:  # pragma: no cover - a declared dependency
        raise LeadscrewError("certificates need python-flint (pip install python-flint)") from None
    return flint.arb


class _Space:
    """The local variables t in [-1, 1]^d of a box and the truncation degree of its models."""

    def __init__(self, d: int, degree: int) -> None:
        arb = _arb()
        self.d, self.degree = d, degree
        self.zero = (0,) * d
        self.unit = arb(0, 1)  # the interval [-1, 1]
        self.half_unit = arb(0.5, 0.5)  # [0, 1], the range of an even power
        self._products: dict = {}

    def product(self, ea: tuple, eb: tuple) -> tuple:
        """Exponent of a product of monomials within the truncation degree (cached)."""
        key = (ea, eb)
        try:
            return self._products[key]
        except KeyError:
            e = self._products[key] = tuple(x + y for x, y in zip(ea, eb, strict=True))
            return e

    def bound(self, e: tuple):
        """Range of the monomial t^e over [-1, 1]^d."""
        return self.half_unit if all(x % 2 == 0 for x in e) else self.unit


def _monotone(f, x, on=lambda x: x > 0 or x < 0):
    """Range of f over the ball x from its endpoints, where f is monotone on x (``on(x)``).

    Ball arithmetic on a wide ball overestimates (the cube of [0.07, 0.12] then contains 0);
    the endpoints do not. Elsewhere (by default where x contains 0, for 1/x^3), f of the
    ball itself, which may be unbounded: undecided.
    """
    arb = _arb()
    if on(x):
        return f(arb(x.lower())).union(f(arb(x.upper())))
    return f(x)


def _within_half_pi(x) -> bool:
    half_pi = _arb().pi() / 2
    return bool(x > -half_pi and x < half_pi)


class _TM:
    """A Taylor model: a polynomial in the box's local variables with arb-ball coefficients.

    It stands for every function f with, at each t in [-1, 1]^d, f(t) = sum c_e t^e for
    some coefficients c_e in the balls. Products are truncated at the space's degree,
    the dropped terms bounded on the box into the constant; elementary functions add
    their Lagrange remainder the same way, so every operation is sound, and exact
    polynomial dependencies (the cancellations of a determinant) cancel exactly.
    The ufuncs the drive's derived quantities use (``np.sin``, ``np.radians``,
    ``np.sign``, ...) dispatch here, so :class:`~leadscrew.params.Drive` properties and
    the models' closed-form matrices evaluate unchanged.
    """

    __slots__ = ("c", "space")
    __array_priority__ = 1000

    def __init__(self, c: dict, space: _Space) -> None:
        self.c = c
        self.space = space

    def _of(self, x) -> _TM:
        if isinstance(x, _TM):
            return x
        arb = _arb()
        return _TM({self.space.zero: x if isinstance(x, arb) else arb(float(x))}, self.space)

    def _scaled(self, k) -> _TM:
        return _TM({e: v * k for e, v in self.c.items()}, self.space)

    def constant(self):
        """The constant coefficient (the value at the box centre, up to the remainder)."""
        return self.c.get(self.space.zero, _arb()(0))

    def range(self):
        """An enclosure of the model's values over the box, as an arb ball."""
        total = self.constant()
        for e, v in self.c.items():
            if e != self.space.zero:
                total = total + v * self.space.bound(e)
        return total

    def __add__(self, other):
        if not isinstance(other, _TM):
            other = self._of(other)
        c = dict(self.c)
        for e, v in other.c.items():
            c[e] = c[e] + v if e in c else v
        return _TM(c, self.space)

    __radd__ = __add__

    def __neg__(self):
        return self._scaled(-1)

    def __sub__(self, other):
        return self + (-self._of(other))

    def __rsub__(self, other):
        return self._of(other) + (-self)

    def __mul__(self, other):
        if not isinstance(other, _TM):
            return self._scaled(self._of(other).constant())
        sp = self.space
        if len(other.c) == 1 and sp.zero in other.c:
            return self._scaled(other.c[sp.zero])
        if len(self.c) == 1 and sp.zero in self.c:
            return other._scaled(self.c[sp.zero])
        # terms by degree; pairs beyond the truncation degree are bounded by |a| |b| on the box
        ga, gb = self._by_degree(), other._by_degree()
        out: dict = {}
        for k, terms_a in enumerate(ga):
            for terms_b in gb[:sp.degree - k + 1]:
                for ea, va in terms_a:
                    for eb, vb in terms_b:
                        e = sp.product(ea, eb)
                        term = va * vb
                        out[e] = out[e] + term if e in out else term
        dropped = None
        for k, terms_a in enumerate(ga):
            size_a = None
            for l_, terms_b in enumerate(gb):
                if k + l_ > sp.degree and terms_a and terms_b:
                    if size_a is None:
                        size_a = sum((abs(v) for _, v in terms_a[1:]), abs(terms_a[0][1]))
                    size_b = sum((abs(v) for _, v in terms_b[1:]), abs(terms_b[0][1]))
                    dropped = size_a * size_b if dropped is None else dropped + size_a * size_b
        if dropped is not None:
            dropped = dropped * sp.unit
            out[sp.zero] = out[sp.zero] + dropped if sp.zero in out else dropped
        return _TM(out, sp)

    def _by_degree(self) -> list[list]:
        groups: list[list] = [[] for _ in range(self.space.degree + 1)]
        for e, v in self.c.items():
            groups[sum(e)].append((e, v))
        return groups

    __rmul__ = __mul__

    def __pow__(self, n):
        if not isinstance(n, int) or n < 1:
            return NotImplemented
        out = self
        for _ in range(n - 1):
            out = out * self
        return out

    def _unary(self, f, df, half_d2) -> _TM:
        """f(x) in f(m) + f'(m) (x - m) + f''(X) / 2 (x - m)^2, m the centre, X the range."""
        sp = self.space
        if len(self.c) == 1 and sp.zero in self.c:  # a point: plain ball arithmetic
            return _TM({sp.zero: f(self.c[sp.zero])}, sp)
        arb = _arb()
        m = arb(self.constant().mid())
        delta = self - m
        out = delta * df(m) + delta * delta * half_d2(self.range())
        return out + f(m)

    def __truediv__(self, other):
        return self * self._of(other)._unary(lambda x: 1 / x, lambda x: -1 / (x * x),
                                             lambda x: _monotone(lambda v: 1 / (v * v * v), x))

    def __rtruediv__(self, other):
        return self._of(other) / self

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        if method != "__call__" or kwargs:
            return NotImplemented
        name = ufunc.__name__
        binary = {"add": "__add__", "subtract": "__sub__", "multiply": "__mul__",
                  "true_divide": "__truediv__"}
        if name in binary:
            a, b = inputs
            return getattr(self._of(a), binary[name])(b)
        (x,) = inputs
        if name == "negative":
            return -x
        if name == "sin":
            return x._unary(lambda v: v.sin(), lambda v: v.cos(), lambda v: -v.sin() / 2)
        if name == "cos":
            return x._unary(lambda v: v.cos(), lambda v: -v.sin(), lambda v: -v.cos() / 2)
        if name == "tan":
            return x._unary(lambda v: v.tan(), lambda v: 1 + v.tan() ** 2,
                            lambda v: _monotone(lambda u: u.tan() * (1 + u.tan() ** 2), v, _within_half_pi))
        if name in ("radians", "deg2rad"):
            return x * (_arb().pi() / 180)
        if name == "sign":  # the sliding direction: constant on a box, or the box is invalid
            r = x.range()
            if r > 0:
                return 1.0
            if r < 0:
                return -1.0
            raise ParameterError("uncertain", "the sliding direction s = sgn(R Omega) changes within "
                                              "the box: R and Omega must keep their signs")
        return NotImplemented


def _model_drive(values: Mapping[str, Any]) -> Drive:
    """A :class:`Drive` holding Taylor models: its derived quantities then evaluate in them.

    The drive's rules are not re-checked here: :meth:`UncertaintyBox.from_mapping` checked
    them at the box's corners, and each rule is monotone in every parameter on a box
    where the sliding direction is constant (which :class:`_TM` enforces).
    """
    drive = object.__new__(Drive)
    for name in PARAMETER_NAMES:
        object.__setattr__(drive, name, values[name])
    return drive


def _shifted_coefficients(model: LeadScrewModel, values: Mapping[str, Any], alpha: float) -> list:
    """Coefficients of q(s) = det(s^2 M + s C + K) at s - alpha, highest first, as Taylor models.

    The shift is applied to the matrices (eq. (7.6)'s M, C, K), before the determinant:
    C - 2 alpha M and K - alpha C + alpha^2 M.
    """
    twin = object.__new__(type(model))
    twin.drive = _model_drive(values)
    M, C, K, _ = twin._second_order()
    some = next(iter(values.values()))
    a = _arb()(alpha)

    def entry(i, j):
        m, c, k = (None if isinstance(x, (int, float)) and x == 0 else some._of(x)
                   for x in (X[i][j] for X in (M, C, K)))
        if alpha == 0:
            return [k, c, m]
        c2 = c if m is None else (m * (-2 * a) if c is None else c - m * (2 * a))
        k2 = k
        for term in (None if c is None else c * (-a), None if m is None else m * (a * a)):
            if term is not None:
                k2 = term if k2 is None else k2 + term
        return [k2, c2, m]

    n = len(M)
    low_first = determinant_polynomial([[entry(i, j) for j in range(n)] for i in range(n)])
    return [some._of(0.0) if x is None else x for x in low_first[::-1]]


@cache
def _minor_scheme(n: int, k: int) -> tuple:
    """The monomials of the k-th Hurwitz minor (:func:`leadscrew.polynomials._minor_monomials`)
    factored greedily, Horner fashion, to save products: a nested ``(index, factor, rest)``
    stands for ``a[index] * factor + rest``, an int for a constant, None for zero."""

    def build(terms: tuple) -> Any:
        if not terms:
            return None
        counts: dict[int, int] = {}
        for _, idx in terms:
            for i in set(idx):
                counts[i] = counts.get(i, 0) + 1
        if not counts:
            return sum(c for c, _ in terms)
        i = max(counts, key=lambda j: (counts[j], -j))
        with_i = tuple((c, idx[:idx.index(i)] + idx[idx.index(i) + 1:]) for c, idx in terms if i in idx)
        return (i, build(with_i), build(tuple(t for t in terms if i not in t[1])))

    return build(_minor_monomials(n, k))


def _minor(a: list, k: int):
    """The k-th leading Hurwitz minor of coefficients a (highest first)."""

    def value(node):
        if node is None or isinstance(node, int):
            return node
        i, factor, rest = node
        f = value(factor)
        term = a[i] if f == 1 else a[i] * f
        r = value(rest)
        return term if r is None else term + r

    return value(_minor_scheme(len(a) - 1, k))


def _sign(x) -> int:
    """+1 or -1 if the ball is proved positive or negative, else 0."""
    return 1 if x > 0 else (-1 if x < 0 else 0)


class _Evaluator:
    """Rigorous bounds of the Hurwitz quantities of one model and drive over boxes.

    Parameters
    ----------
    model : LeadScrewModel
    box : UncertaintyBox
    alpha : float, [1/s]
        The decay rate of the shift.
    degree : int, optional
        Truncation degree of the Taylor models.
    """

    def __init__(self, model: LeadScrewModel, box: UncertaintyBox, alpha: float, degree: int = 2) -> None:
        self.model, self.box, self.alpha = model, box, float(alpha)
        self.fixed = {n: float(v) for n, v in model.drive.as_dict().items() if n not in box.names}
        self.point_space = _Space(0, 0)
        self.box_space = _Space(box.ndim, degree)
        self.count = 0

    def _values(self, space: _Space, centre: NDArray, half: NDArray | None = None) -> dict[str, _TM]:
        arb = _arb()
        out = {n: _TM({space.zero: arb(v)}, space) for n, v in self.fixed.items()}
        for i, name in enumerate(self.box.names):
            c = {space.zero: arb(float(centre[i]))}
            if half is not None:
                e = tuple(int(j == i) for j in range(space.d))
                c[e] = arb(float(half[i]))
            out[name] = _TM(c, space)
        return out

    def point(self, x: NDArray) -> tuple[list, list]:
        """(coefficients, Lienard-Chipart minors Delta_{n-1}, Delta_{n-3}, ...) at a point, as balls."""
        q = _shifted_coefficients(self.model, self._values(self.point_space, x), self.alpha)
        a = [t.constant() for t in q]
        n = len(a) - 1
        return a, [_minor(a, k) for k in range(n - 1, 1, -2)]

    def classify(self, lo: NDArray, hi: NDArray) -> tuple[str, NDArray]:
        """Status of one box (see :data:`LEAF_STATUSES`) and the centre it was decided at."""
        self.count += 1
        c = 0.5 * (lo + hi)
        # the models cover [c - h, c + h], a superset of [lo, hi] despite the rounding of c and h
        h = np.nextafter(np.maximum(hi - c, c - lo), np.inf)
        q = _shifted_coefficients(self.model, self._values(self.box_space, c, h), self.alpha)
        n = len(q) - 1
        s0, sn, sd = (_sign(t.range()) for t in (q[0], q[n], _minor(q, n - 1)))
        if (s0 > 0 and (sn < 0 or sd < 0)) or (s0 < 0 and sn > 0):
            return "unstable", c
        if s0 > 0 and sn > 0 and sd > 0:  # stability is the same at every point of the box
            a_c, minors_c = self.point(c)
            centre = [_sign(x) for x in a_c + minors_c]
            if all(s > 0 for s in centre):
                return "stable", c
            if any(s < 0 for s in centre):
                return "unstable", c
        return "undecided", c

    def proved_stable(self, x: NDArray) -> bool:
        """Whether the point is proved alpha-stable by the Lienard-Chipart conditions."""
        a, minors = self.point(x)
        return all(_sign(v) > 0 for v in a + minors)


# ---------------------------------------------------------------------- results
def _decay_rates(model: LeadScrewModel, box: UncertaintyBox, x: NDArray) -> NDArray:
    """-max Re(lambda) [1/s] at points x (k, d) or one point (d,), NumPy eigenvalues of the state matrix."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    return margins(model, {n: x[:, i] for i, n in enumerate(box.names)})[0]


def _finite(x: float | None) -> float | None:
    """None for a missing or non-finite number (strict JSON: an infinite growth rate at a
    singular mass matrix, the kinematic constraint (7.48))."""
    return x if x is not None and np.isfinite(x) else None


@dataclass(frozen=True)
class Certificate:
    """Outcome of :func:`certify` or :func:`certified_margin`: a proof, a witness, or what is open.

    Attributes
    ----------
    model : str
        Model name (:data:`leadscrew.models.MODELS`).
    drive : Drive
        The drive; the box's parameters replace its values.
    box : UncertaintyBox
        The uncertain parameters and their ranges (SI units).
    alpha : float, [1/s]
        Required decay rate: every eigenvalue must have real part below ``-alpha``.
    verdict : {"certified", "violated", "undecided"}
    witness : dict of str to float or None
        For "violated": a point of the box (SI units) whose eigenvalues have real
        part ``>= -alpha``.
    witness_abscissa : float or None, [1/s]
        Largest real part of the eigenvalues at the witness (NumPy).
    leaves_lo, leaves_hi : ndarray, shape (k, d)
        The leaf boxes of the subdivision (SI units); they tile the box unless the
        search stopped at a witness.
    leaves_status : tuple of str, length k
        Each leaf's outcome, one of :data:`LEAF_STATUSES`.
    boxes : int
        Boxes examined by the branch and bound.
    wall_s : float, [s]
        Wall time.
    margin_lower, margin_upper : float or None, [1/s]
        Certified bracket of the worst-case decay rate ``min -max Re(lambda)`` over the
        box (from :func:`certified_margin`): every point decays at least at
        ``margin_lower`` (this certificate proves it, ``alpha = margin_lower``), and
        ``margin_upper`` is attained at ``worst_point``.
    worst_point : dict of str to float or None
        Where ``margin_upper`` is attained (SI units).
    tol : float or None, [1/s]
        Requested width of the margin bracket.
    """

    model: str
    drive: Drive
    box: UncertaintyBox
    alpha: float
    verdict: str
    witness: dict[str, float] | None
    witness_abscissa: float | None
    leaves_lo: NDArray[np.float64]
    leaves_hi: NDArray[np.float64]
    leaves_status: tuple[str, ...]
    boxes: int
    wall_s: float
    margin_lower: float | None = None
    margin_upper: float | None = None
    worst_point: dict[str, float] | None = None
    tol: float | None = None

    def _unit_volumes(self, status: str) -> NDArray:
        mask = np.array([s == status for s in self.leaves_status], dtype=bool)
        if not mask.any():
            return np.zeros(0)
        lo, hi = self.box.to_unit(self.leaves_lo[mask]), self.box.to_unit(self.leaves_hi[mask])
        return np.prod(hi - lo, axis=-1)

    @property
    def undecided_fraction(self) -> float:
        """Volume fraction of the box (in its scan coordinates, logarithmic on log axes) left open."""
        return float(self._unit_volumes("undecided").sum())

    def undecided_boxes(self) -> list[dict[str, tuple[float, float]]]:
        """The open leaf boxes, ``{name: (lo, hi)}`` each (SI units)."""
        return [{n: (float(a), float(b)) for n, a, b in zip(self.box.names, lo, hi, strict=True)}
                for lo, hi, s in zip(self.leaves_lo, self.leaves_hi, self.leaves_status, strict=True)
                if s == "undecided"]

    def summary(self) -> dict[str, Any]:
        """Plain-data summary (the JSON of ``leadscrew certify``).

        Returns
        -------
        dict
            ``verdict``, ``alpha_per_s``, ``witness`` (or None),
            ``witness_spectral_abscissa_per_s``, ``undecided_fraction``, ``boxes``,
            ``wall_s``, the ``box``, the count of leaves by outcome and the open boxes
            (at most 20, ``undecided_boxes``, with their hull ``undecided_hull``); for a
            margin also ``margin_lower_per_s``, ``margin_upper_per_s``, ``worst_point``
            and ``tol_per_s``.
        """
        open_boxes = self.undecided_boxes()
        hull = None
        if open_boxes:
            hull = {n: (min(b[n][0] for b in open_boxes), max(b[n][1] for b in open_boxes))
                    for n in self.box.names}
        out: dict[str, Any] = {
            "model": self.model,
            "verdict": self.verdict,
            "alpha_per_s": self.alpha,
            "witness": self.witness,
            "witness_spectral_abscissa_per_s": _finite(self.witness_abscissa),
            "undecided_fraction": self.undecided_fraction,
            "boxes": self.boxes,
            "wall_s": self.wall_s,
            "box": self.box.as_dict(),
            "leaves": {s: int(sum(x == s for x in self.leaves_status)) for s in LEAF_STATUSES},
            "undecided_boxes": open_boxes[:20],
            "undecided_hull": hull,
        }
        if self.margin_lower is not None or self.margin_upper is not None:
            out.update(margin_lower_per_s=self.margin_lower, margin_upper_per_s=self.margin_upper,
                       worst_point=self.worst_point, tol_per_s=self.tol)
        return out

    def save(self, path: str | Path) -> Path:
        """Write the certificate as JSON (every number exactly); :func:`check_certificate` reads it.

        Parameters
        ----------
        path : str or Path

        Returns
        -------
        Path
        """
        data = {
            "format": FORMAT,
            "model": self.model,
            "drive": {n: float(v) for n, v in self.drive.as_dict().items()},
            "box": {n: list(v) for n, v in self.box.as_dict().items()},
            "alpha_per_s": self.alpha,
            "verdict": self.verdict,
            "witness": self.witness,
            "witness_spectral_abscissa_per_s": self.witness_abscissa,
            "leaves": [{"lo": lo.tolist(), "hi": hi.tolist(), "status": s}
                       for lo, hi, s in zip(self.leaves_lo, self.leaves_hi, self.leaves_status, strict=True)],
            "boxes": self.boxes,
            "wall_s": self.wall_s,
            "margin_lower_per_s": self.margin_lower,
            "margin_upper_per_s": self.margin_upper,
            "worst_point": self.worst_point,
            "tol_per_s": self.tol,
        }
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=1) + "\n")
        return path

    def plot(self, ax: Any = None, **kwargs: Any):
        """The subdivision coloured by outcome over the stability map.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
        **kwargs
            Passed to :func:`~leadscrew.plotting.certify.plot_certificate`.

        Returns
        -------
        PlotHandle
        """
        from .plotting.certify import plot_certificate

        return plot_certificate(self, ax=ax, **kwargs)


# ------------------------------------------------------------------ the search
def _check_box(model: LeadScrewModel, box: UncertaintyBox | Mapping[str, Any]) -> UncertaintyBox:
    box = UncertaintyBox.from_mapping(box.as_dict() if isinstance(box, UncertaintyBox) else box, model)
    if box.ndim > MAX_PARAMETERS:
        raise ParameterError("uncertain", f"a certificate takes 1 to {MAX_PARAMETERS} uncertain "
                                          f"parameters, got {box.ndim}: {', '.join(box.names)}")
    return box


def _split(box: UncertaintyBox, lo: NDArray, hi: NDArray) -> list[tuple[NDArray, NDArray]]:
    """Halves of a box along its widest axis in scan coordinates (none below :data:`MIN_WIDTH`)."""
    ulo, uhi = box.to_unit(lo), box.to_unit(hi)
    axis = int(np.argmax(uhi - ulo))
    mid = float(box.to_physical(0.5 * (ulo + uhi))[axis])
    if uhi[axis] - ulo[axis] < MIN_WIDTH or not lo[axis] < mid < hi[axis]:
        return []
    h1, l2 = hi.copy(), lo.copy()
    h1[axis] = l2[axis] = mid
    return [(lo, h1), (l2, hi)]


def _search(model: LeadScrewModel, box: UncertaintyBox, alpha: float, max_boxes: int,
            exhaustive: bool) -> Certificate:
    """Branch and bound: best first (the box whose centre decays slowest) until a witness is
    found, then (exhaustive) largest first, so that the rest of the box is classified evenly."""
    start = time.perf_counter()
    if not isinstance(max_boxes, (int, np.integer)) or max_boxes < 1:
        raise ParameterError("max_boxes", f"must be a positive integer, got {max_boxes!r}")
    ev = _Evaluator(model, box, alpha)
    lo, hi = box.lo.astype(float).copy(), box.hi.astype(float).copy()
    rate = float(_decay_rates(model, box, 0.5 * (lo + hi))[0])
    heap = [(rate, 0, lo, hi, rate)]
    pushed = 1
    leaves: list[tuple[NDArray, NDArray, str]] = []
    witness, witness_rate = None, None

    def key(a, b, r):
        return r if witness is None else -float(np.prod(box.to_unit(b) - box.to_unit(a)))

    while heap:
        if ev.count >= max_boxes:
            break
        _, _, lo, hi, rate = heapq.heappop(heap)
        status, c = ev.classify(lo, hi)
        if witness is None and status != "stable" and rate <= alpha and not ev.proved_stable(c):
            witness, witness_rate = c, rate
            if not exhaustive:
                leaves.append((lo, hi, "unstable" if status == "unstable" else "undecided"))
                break
            heap = [(key(a, b, r), i, a, b, r) for _, i, a, b, r in heap]
            heapq.heapify(heap)
        if status == "stable" or (status == "unstable" and witness is not None):
            leaves.append((lo, hi, status))
            continue
        halves = _split(box, lo, hi)
        if not halves:
            leaves.append((lo, hi, "undecided"))
            continue
        rates = _decay_rates(model, box, np.array([0.5 * (a + b) for a, b in halves]))
        for r, (a, b) in zip(rates, halves, strict=True):
            heapq.heappush(heap, (key(a, b, float(r)), pushed, a, b, float(r)))
            pushed += 1
    leaves.extend((a, b, "undecided") for _, _, a, b, _ in heap)
    statuses = tuple(s for _, _, s in leaves)
    if witness is not None:
        verdict = VIOLATED
    else:
        verdict = CERTIFIED if all(s == "stable" for s in statuses) else UNDECIDED
    d = box.ndim
    return Certificate(
        model=model.name, drive=model.drive, box=box, alpha=float(alpha), verdict=verdict,
        witness=None if witness is None else {n: float(v) for n, v in zip(box.names, witness, strict=True)},
        witness_abscissa=None if witness_rate is None else -witness_rate,
        leaves_lo=np.array([lo for lo, _, _ in leaves]).reshape(-1, d),
        leaves_hi=np.array([hi for _, hi, _ in leaves]).reshape(-1, d),
        leaves_status=statuses, boxes=ev.count, wall_s=time.perf_counter() - start)


def certify(model: LeadScrewModel, box: UncertaintyBox | Mapping[str, Any], *, alpha: float = 0.0,
            max_boxes: int = MAX_BOXES, exhaustive: bool = False) -> Certificate:
    """Decide whether every drive in a box has all eigenvalues with real part below ``-alpha``.

    Parameters
    ----------
    model : LeadScrewModel
        The model; its (single) drive supplies the parameters that are not uncertain.
    box : UncertaintyBox or mapping of str to (float, float[, bool])
        1 to 3 uncertain parameters the model has, ``{name: (lo, hi[, log])}`` in SI
        units (``lam_deg`` in degrees), checked by :meth:`UncertaintyBox.from_mapping`;
        the flag bisects an axis geometrically.
    alpha : float, [1/s], optional
        Required decay rate, ``alpha >= 0`` (0: plain asymptotic stability).
    max_boxes : int, optional
        Most boxes the branch and bound examines; what is open then is "undecided".
    exhaustive : bool, optional
        Keep subdividing after a witness is found, to classify the whole box (for a
        figure); by default the search stops at the first witness.

    Returns
    -------
    Certificate
        Verdict "certified", "violated" (with a witness) or "undecided" (with the open
        boxes).

    Raises
    ------
    ParameterError
        For an empty or inverted range, a log axis through zero, a parameter the
        model does not have, more than 3 parameters, a box over which the sliding
        direction changes, a batched drive, or ``alpha < 0``.

    Examples
    --------
    >>> from leadscrew import Drive, get_model
    >>> from leadscrew.certify import certify
    >>> model = get_model("threads", Drive(c=0.05, cc=5000.0))
    >>> certify(model, {"mu": (0.15, 0.28), "kc": (7e6, 6e7, True)}).verdict
    'certified'
    """
    if not np.isfinite(alpha) or alpha < 0:
        raise ParameterError("alpha", f"the required decay rate must be >= 0 1/s, got {alpha!r}")
    if model.drive.shape != ():
        raise ParameterError("drive", "a certificate needs a single drive, not a batch")
    return _search(model, _check_box(model, box), float(alpha), max_boxes, exhaustive)


def certified_margin(model: LeadScrewModel, box: UncertaintyBox | Mapping[str, Any], *,
                     tol: float | None = None, max_boxes: int = MAX_BOXES,
                     max_rounds: int = 8) -> Certificate:
    """Bracket the worst-case decay rate over a box: a proved lower and an attained upper bound.

    Parameters
    ----------
    model : LeadScrewModel
        The model and its (single) drive.
    box : UncertaintyBox or mapping of str to (float, float[, bool])
        As for :func:`certify`.
    tol : float, [1/s], optional
        Width of the bracket ``margin_upper - margin_lower``; default the larger of 1 %
        of ``|margin_upper|`` and 0.1 1/s.
    max_boxes : int, optional
        Limit of each certificate's branch and bound.
    max_rounds : int, optional
        Most certificates tried.

    Returns
    -------
    Certificate
        With ``margin_lower`` (proved: the certificate at ``alpha = margin_lower``;
        None if no round certified), ``margin_upper`` (the decay rate at
        ``worst_point``, NumPy eigenvalues) and ``tol``. The bracket is within ``tol``
        unless the subdivision limit left a certificate undecided; the gap is then
        widened, doubling, until one certifies.

    Raises
    ------
    ParameterError
        As :func:`certify` (``alpha`` aside), a ``tol`` that is not positive, or a box
        that reaches a singular mass matrix (the kinematic constraint (7.48): the
        margin is unbounded).

    Notes
    -----
    The upper bound starts at the dense scan plus local search of
    :func:`leadscrew.design.box.worst_case`; the lower bound is tried at ``margin_upper
    - tol``. A certificate that is violated there yields a worse point, which becomes
    the new upper bound (each round lowers it by at least ``tol``).
    """
    start = time.perf_counter()
    if model.drive.shape != ():
        raise ParameterError("drive", "a certificate needs a single drive, not a batch")
    box = _check_box(model, box)
    if tol is not None and not (np.isfinite(tol) and tol > 0):
        raise ParameterError("tol", f"must be a positive number [1/s], got {tol!r}")
    wc = worst_case(model, box, {})
    upper, point = float(wc.margin), np.asarray(wc.point, dtype=float)
    if not np.isfinite(upper):
        raise ParameterError("uncertain", "the box reaches a singular mass matrix (the kinematic "
                                          "constraint (7.48)): the decay margin is unbounded")
    width = max(0.01 * abs(upper), 0.1) if tol is None else float(tol)
    gap, boxes, cert = width, 0, None
    for _ in range(max_rounds):
        alpha = upper - gap
        while upper - alpha > gap:  # the rounding of the difference
            alpha = float(np.nextafter(alpha, np.inf))
        cert = _search(model, box, alpha, max_boxes, False)
        boxes += cert.boxes
        if cert.verdict == VIOLATED:
            point = np.array([cert.witness[n] for n in box.names])
            upper = -cert.witness_abscissa
            gap = width
        elif cert.verdict == CERTIFIED:
            break
        else:
            gap *= 2.0
    lower = cert.alpha if cert.verdict == CERTIFIED else None
    return Certificate(
        model=cert.model, drive=cert.drive, box=box, alpha=cert.alpha, verdict=cert.verdict,
        witness=cert.witness, witness_abscissa=cert.witness_abscissa, leaves_lo=cert.leaves_lo,
        leaves_hi=cert.leaves_hi, leaves_status=cert.leaves_status, boxes=boxes,
        wall_s=time.perf_counter() - start, margin_lower=lower, margin_upper=upper,
        worst_point={n: float(v) for n, v in zip(box.names, point, strict=True)}, tol=width)


# ---------------------------------------------------------------- the re-check
def _tiles(lo: NDArray, hi: NDArray, leaves_lo: NDArray, leaves_hi: NDArray) -> bool:
    """Whether the leaves tile the box [lo, hi] exactly (a guillotine partition, as bisection makes).

    Exact in floating point: the box is cut recursively at a leaf face that no leaf
    straddles, and every final piece must be exactly one leaf.
    """
    stack = [(lo, hi, np.arange(len(leaves_lo)))]
    while stack:
        a, b, idx = stack.pop()
        L, H = leaves_lo[idx], leaves_hi[idx]
        if len(idx) == 0:
            return False
        if len(idx) == 1:
            if not (np.array_equal(L[0], a) and np.array_equal(H[0], b)):
                return False
            continue
        for axis in range(len(a)):
            cuts = np.unique(L[:, axis])
            cuts = cuts[(cuts > a[axis]) & (cuts < b[axis])]
            ok = [x for x in cuts if not np.any((L[:, axis] < x) & (H[:, axis] > x))]
            if ok:
                x = ok[0]
                b1, a2 = b.copy(), a.copy()
                b1[axis] = a2[axis] = x
                stack += [(a, b1, idx[H[:, axis] <= x]), (a2, b, idx[L[:, axis] >= x])]
                break
        else:
            return False
    return True


def check_certificate(path: str | Path) -> Certificate:
    """Re-check a saved certificate, trusting nothing but the file and the model.

    The model and drive are rebuilt from the file and the box checked again; for
    "certified" the leaves must tile the box and every leaf is proved stable anew;
    for "violated" the witness must lie in the box and its eigenvalues (NumPy) have
    real part ``>= -alpha``; for a margin, ``margin_lower`` must be the certified
    ``alpha`` and the decay rate at ``worst_point`` must be ``margin_upper``.

    Parameters
    ----------
    path : str or Path
        A file written by :meth:`Certificate.save`.

    Returns
    -------
    Certificate
        The certificate as re-checked (leaves with their re-proved status).

    Raises
    ------
    CertificateError
        If the file is not a certificate or any claim fails to check.
    """
    start = time.perf_counter()
    try:
        data = json.loads(Path(path).read_text())
        if data.get("format") != FORMAT:
            raise CertificateError(f"{path}: not a leadscrew certificate")
        model = get_model(data["model"], Drive(**data["drive"]))
        box = _check_box(model, {n: tuple(v) for n, v in data["box"].items()})
        alpha = float(data["alpha_per_s"])
        verdict = data["verdict"]
        leaves = data["leaves"]
        lo = np.array([leaf["lo"] for leaf in leaves], dtype=float).reshape(-1, box.ndim)
        hi = np.array([leaf["hi"] for leaf in leaves], dtype=float).reshape(-1, box.ndim)
        claimed = [leaf["status"] for leaf in leaves]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CertificateError(f"{path}: unreadable certificate ({exc})") from None
    ev = _Evaluator(model, box, alpha)
    statuses = tuple(ev.classify(a, b)[0] for a, b in zip(lo, hi, strict=True))
    for i, (was, now) in enumerate(zip(claimed, statuses, strict=True)):
        if was != "undecided" and was != now:  # every proved leaf must prove again
            raise CertificateError(f"{path}: leaf {i} ({lo[i]} .. {hi[i]}) is claimed {was} but is "
                                   f"not proved {was} at alpha = {alpha:g} 1/s")
    witness, rate = data.get("witness"), None
    if verdict == CERTIFIED:
        if not _tiles(box.lo, box.hi, lo, hi):
            raise CertificateError(f"{path}: the leaf boxes do not tile the uncertainty box")
        bad = [i for i, s in enumerate(statuses) if s != "stable"]
        if bad:
            raise CertificateError(f"{path}: leaf {bad[0]} ({lo[bad[0]]} .. {hi[bad[0]]}) is not proved "
                                   f"stable at alpha = {alpha:g} 1/s")
    elif verdict == VIOLATED:
        try:
            x = np.array([float(witness[n]) for n in box.names])
        except (TypeError, KeyError, ValueError):
            raise CertificateError(f"{path}: a violated certificate needs a witness point") from None
        if np.any(x < box.lo) or np.any(x > box.hi):
            raise CertificateError(f"{path}: the witness lies outside the box")
        rate = float(_decay_rates(model, box, x)[0])
        if rate > alpha:
            raise CertificateError(f"{path}: the witness decays at {rate:.6g} 1/s, faster than "
                                   f"alpha = {alpha:g} 1/s: it violates nothing")
    elif verdict != UNDECIDED:
        raise CertificateError(f"{path}: unknown verdict {verdict!r}")
    lower, upper = data.get("margin_lower_per_s"), data.get("margin_upper_per_s")
    worst = data.get("worst_point")
    if lower is not None and (verdict != CERTIFIED or lower != alpha):
        raise CertificateError(f"{path}: margin_lower = {lower!r} is not the certified alpha")
    if upper is not None:
        x = np.array([float(worst[n]) for n in box.names])
        found = float(_decay_rates(model, box, x)[0]) if np.all((x >= box.lo) & (x <= box.hi)) else np.inf
        if not abs(found - upper) <= 1e-9 * max(1.0, abs(upper)):
            raise CertificateError(f"{path}: the decay rate at the worst point is {found:.9g} 1/s, "
                                   f"not margin_upper = {upper!r}")
    return Certificate(
        model=model.name, drive=model.drive, box=box, alpha=alpha, verdict=verdict,
        witness=witness, witness_abscissa=None if rate is None else -rate, leaves_lo=lo, leaves_hi=hi,
        leaves_status=statuses, boxes=ev.count, wall_s=time.perf_counter() - start,
        margin_lower=lower, margin_upper=upper, worst_point=worst, tol=data.get("tol_per_s"))
