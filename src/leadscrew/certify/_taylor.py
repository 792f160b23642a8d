"""Rigorous range bounds of the Hurwitz quantities of a model over a box: Taylor models in arb.

Each quantity is a polynomial in the box's local coordinates t in [-1, 1]^d with
arb-ball coefficients (python-flint), truncated at degree 2 with the dropped terms
bounded into the constant; elementary functions add their Lagrange remainders. The
drive's closed-form expressions evaluate on these models unchanged, so the
characteristic polynomial's coefficients and Hurwitz determinants are enclosed over the
whole box, outward-rounded, with the determinant's cancellations exact.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..design.box import UncertaintyBox
from ..errors import LeadscrewError, ParameterError
from ..models import LeadScrewModel
from ..params import PARAMETER_NAMES, Drive
from ..polynomials import determinant_polynomial, minor_monomials

__all__: list[str] = []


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


#: Parameters of the velocity-dependent friction law, kept as plain numbers.
_FRICTION_LAW = ("mu_s", "v_s", "mu_v")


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
    """The monomials of the k-th Hurwitz minor (:func:`leadscrew.polynomials.minor_monomials`)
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

    return build(minor_monomials(n, k))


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


class Evaluator:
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
        # the friction law's own parameters stay plain numbers: a certificate is for constant
        # friction (they do not enter the matrices then)
        out = {n: (v if n in _FRICTION_LAW else _TM({space.zero: arb(v)}, space))
               for n, v in self.fixed.items()}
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
