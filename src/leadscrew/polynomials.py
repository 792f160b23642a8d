"""Characteristic polynomials and their exact stability tests, batched.

Everything here works on stacks of matrices or coefficient arrays with arbitrary
leading (batch) dimensions, so a whole stability map is one call. Coefficients are
stored highest power first, as in :func:`numpy.polyval`.

The verdict avoids deciding stability from the sign of a computed real part of order
rounding: damped systems are judged by the Lienard-Chipart form of the Routh-Hurwitz
test on the normalized polynomial, undamped (conservative) systems by the exact test
on the polynomial in ``s**2``, whose roots must be real, negative and distinct.

Performance notes: the per-point work is compiled with Numba and runs without the
GIL, so threads can share a map. The Hurwitz minors are evaluated from their
closed-form expansion in the coefficients (a handful of monomials per degree),
written out as straight-line code for each degree and cached on disk
(:mod:`leadscrew._kernels`); the roots come from a factorization into real
quadratics warm-started along the batch and certified point by point
(:mod:`leadscrew._rootfinding`), with companion-matrix eigenvalues only where the
certificate fails. The characteristic polynomial is expanded on the matrix entries
at their own shapes, so entries that do not vary over a grid cost as scalars.
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from functools import cache

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from . import _kernels, _rootfinding

__all__ = [
    "STABLE",
    "MARGINAL",
    "UNSTABLE",
    "VERDICTS",
    "characteristic_polynomial",
    "determinant_polynomial",
    "hurwitz_determinants",
    "hurwitz_margin",
    "classify",
    "verdict_and_margin",
    "roots",
    "roots_and_abscissa",
    "spectral_abscissa",
    "minor_monomials",
]

#: Verdict codes used in batched results (index into :data:`VERDICTS`).
STABLE, MARGINAL, UNSTABLE = 0, 1, 2
VERDICTS = ("stable", "marginal", "unstable")

#: Relative tolerance below which a Hurwitz quantity counts as zero: well above the
#: rounding of the closed-form coefficients (about 1e-15 relative), well below any
#: physical margin.
RTOL = 1e-9

#: Backward error accepted for the quadratic factors found by :func:`roots`, relative
#: to the size of the coefficients.
_ROOT_TOL = 1e-12


def _permutation_sign(perm: tuple[int, ...]) -> int:
    inversions = sum(1 for i, j in itertools.combinations(range(len(perm)), 2) if perm[i] > perm[j])
    return -1 if inversions % 2 else 1


def _pmul(a: list, b: list) -> list:
    """Product of polynomials given as lists of coefficient arrays, lowest power first.

    ``None`` stands for an exact zero coefficient (skipped, so structural zeros stay
    exact and cost nothing).
    """
    out: list = [None] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        if x is None:
            continue
        for j, y in enumerate(b):
            if y is None:
                continue
            term = x * y
            out[i + j] = term if out[i + j] is None else out[i + j] + term
    return out


def determinant_polynomial(entries: list[list[list]]) -> list:
    """Determinant of a square matrix of polynomials, by the Leibniz expansion.

    Parameters
    ----------
    entries : list of list of list
        ``entries[i][j]`` is the polynomial in row i, column j as its coefficients,
        lowest power first, each a number, an array or any other ring element (an
        interval, say) and ``None`` for an exact zero; all of the same length.

    Returns
    -------
    list
        Coefficients of the determinant, lowest power first (``None`` for exact zeros),
        of length n (len(entries[0][0]) - 1) + 1.
    """
    n = len(entries)
    total: list = [None] * (n * (len(entries[0][0]) - 1) + 1)
    for perm in itertools.permutations(range(n)):
        term = entries[0][perm[0]]
        for row in range(1, n):
            term = _pmul(term, entries[row][perm[row]])
        sign = _permutation_sign(perm)
        for p, x in enumerate(term):
            if x is not None:
                total[p] = sign * x if total[p] is None else total[p] + sign * x
    return total


def _entries(X: ArrayLike | list) -> list[list[NDArray]]:
    """Entries of a matrix given as an array (..., n, n) or as nested lists of entries."""
    if isinstance(X, (list, tuple)) and all(isinstance(row, (list, tuple)) for row in X):
        return [[np.asarray(x, dtype=float) for x in row] for row in X]
    X = np.asarray(X, dtype=float)
    return [[X[..., i, j] for j in range(X.shape[-1])] for i in range(X.shape[-2])]


def characteristic_polynomial(M: ArrayLike, C: ArrayLike, K: ArrayLike) -> NDArray:
    """Coefficients of det(s^2 M + s C + K), highest power first.

    Parameters
    ----------
    M, C, K : array_like, shape (..., n, n), or nested lists of entries
        Mass, damping and stiffness matrices (any consistent units), n <= 4. As
        nested lists (rows) each entry may have its own shape, broadcastable to the
        others; an entry that does not vary over the batch then costs as a scalar.

    Returns
    -------
    ndarray, shape (..., 2 n + 1)
        Polynomial coefficients, computed by exact polynomial arithmetic on the
        entries (Leibniz expansion), so structurally zero coefficients stay zero.
        The batch shape is the broadcast shape of the entries.
    """
    ents = [_entries(X) for X in (M, C, K)]
    n = len(ents[0])
    if n > 4:
        raise ValueError("characteristic_polynomial supports n <= 4 degrees of freedom")
    batch = np.broadcast_shapes(*(x.shape for E in ents for row in E for x in row))

    def entry(i: int, j: int) -> list:
        # K + C s + M s^2, lowest power first; entries that are zero everywhere are exact zeros
        return [E[i][j] if np.any(E[i][j]) else None for E in ents[::-1]]

    total = determinant_polynomial([[entry(i, j) for j in range(n)] for i in range(n)])
    out = np.zeros(batch + (2 * n + 1,))
    for p, x in enumerate(total):
        if x is not None:
            out[..., 2 * n - p] = x
    return out


def _hurwitz_matrix(a: NDArray) -> NDArray:
    """Hurwitz matrices of polynomials a (..., n + 1), highest first: H[i, j] = a[2 j - i + 1]."""
    n = a.shape[-1] - 1
    H = np.zeros(a.shape[:-1] + (n, n))
    for i in range(n):
        for j in range(n):
            idx = 2 * j - i + 1
            if 0 <= idx <= n:
                H[..., i, j] = a[..., idx]
    return H


@cache
def minor_monomials(n: int, k: int) -> tuple[tuple[int, tuple[int, ...]], ...]:
    """Closed-form expansion of the k-th leading Hurwitz minor of a degree-n polynomial.

    Built once per (n, k) by the Leibniz expansion of the Hurwitz matrix
    H[i, j] = a[2 j - i + 1], so any arithmetic (floats, intervals) can evaluate it.

    Parameters
    ----------
    n : int
        Degree of the polynomial.
    k : int
        Order of the leading minor (1 .. n).

    Returns
    -------
    tuple of (int, tuple of int)
        (integer coefficient, coefficient indices) pairs: Delta_k = sum of
        coeff * prod(a[i] for i in indices), with ``a`` highest power first.
    """
    terms: dict[tuple[int, ...], int] = defaultdict(int)
    for perm in itertools.permutations(range(k)):
        idx = [2 * perm[i] - i + 1 for i in range(k)]
        if all(0 <= t <= n for t in idx):
            terms[tuple(sorted(idx))] += _permutation_sign(perm)
    return tuple((c, m) for m, c in sorted(terms.items()) if c)


def hurwitz_determinants(a: ArrayLike, *, relative: bool = False) -> NDArray:
    """Leading principal minors Delta_1 .. Delta_n of the Hurwitz matrix.

    Parameters
    ----------
    a : array_like, shape (..., n + 1)
        Polynomial coefficients, highest power first.
    relative : bool, optional
        If True, divide each minor by its Hadamard bound (the product of the row
        norms), so that values compare with rounding on a scale of one.

    Returns
    -------
    ndarray, shape (..., n)
    """
    a = np.asarray(a, dtype=float)
    H = _hurwitz_matrix(a)
    n = H.shape[-1]
    out = np.empty(a.shape[:-1] + (n,))
    for k in range(1, n + 1):
        sub = H[..., :k, :k]
        det = np.linalg.det(sub)
        if relative:
            bound = np.prod(np.linalg.norm(sub, axis=-1), axis=-1)
            with np.errstate(divide="ignore", invalid="ignore"):
                det = np.where(bound > 0, det / bound, 0.0)
        out[..., k - 1] = det
    return out


@njit(nogil=True, cache=True, error_model="numpy")
def _nanmin(x: float, y: float) -> float:
    """The smaller of two numbers, NaN if either is NaN (as numpy.minimum)."""
    return x if (x < y or x != x) else y


@njit(nogil=True, cache=True, error_model="numpy")
def _relative(value: float, size: float) -> float:
    """A quantity divided by the sum of the magnitudes of its terms (0 if all vanish)."""
    return value / size if size > 0.0 else 0.0


@njit(nogil=True, cache=True, error_model="numpy")
def _conservative_margin(w: NDArray) -> tuple[float, float]:
    """(min of the coefficients, relative discriminant) of a polynomial w in s^2 (highest first).

    Its roots are real, negative and distinct iff both are positive.
    """
    deg = w.size - 1
    w_min = w[0]
    for i in range(1, deg + 1):
        w_min = _nanmin(w_min, w[i])
    if deg == 1:
        return w_min, 1.0
    if deg == 2:
        t1, t2 = w[1] * w[1], -4.0 * w[0] * w[2]
        return w_min, _relative(t1 + t2, abs(t1) + abs(t2))
    if deg != 3:
        raise ValueError("conservative verdict implemented for up to 3 degrees of freedom")
    A, B, C, D = w[0], w[1], w[2], w[3]
    t1, t2, t3 = 18.0 * A * B * C * D, -4.0 * B**3 * D, B * B * C * C
    t4, t5 = -4.0 * A * C**3, -27.0 * A * A * D * D
    return w_min, _relative(t1 + t2 + t3 + t4 + t5, abs(t1) + abs(t2) + abs(t3) + abs(t4) + abs(t5))


def _margin_source(n: int) -> str:
    """Source of the compiled margin test for degree n: straight-line code per polynomial.

    The normalized coefficients b0 .. bn (s = rho z with rho = |a_n / a_0|^(1/n),
    divided by the constant coefficient), their minimum, the Lienard-Chipart minors
    Delta_{n-1}, Delta_{n-3}, ... of order >= 2 (Delta_1 = b1 is a coefficient) from
    their monomials, each relative to the sum of the magnitudes of its terms, and for
    an even polynomial the test on the polynomial in s^2 instead.
    """
    b = [f"b{i}" for i in range(n + 1)]
    body = [f"rho = abs(a[p, {n}] / a[p, 0]) ** (1.0 / {n})", f"scale = 1.0 / a[p, {n}]", f"b{n} = 1.0"]
    for i in range(n - 1, -1, -1):
        body += ["scale *= rho", f"b{i} = a[p, {i}] * scale"]
    body += ["m = b0"] + [f"m = _nanmin(m, {x})" for x in b[1:]]
    for k in range(n - 1, 1, -2):
        terms = [f"{float(c)!r} * " + " * ".join(b[i] for i in idx) for c, idx in minor_monomials(n, k)]
        body += [f"t{t} = {term}" for t, term in enumerate(terms)]
        body.append("m = _nanmin(m, _relative(" + " + ".join(f"t{t}" for t in range(len(terms)))
                    + ", " + " + ".join(f"abs(t{t})" for t in range(len(terms))) + "))")
    odd = [f"a[p, {i}] == 0.0" for i in range(n - 1, -1, -2)]
    body += [f"even[p] = {' and '.join(odd)}", "w_positive[p] = True", "if even[p]:"]
    body += [f"    w[{i}] = b{2 * i}" for i in range(n // 2 + 1)]
    body += ["    w_min, disc = _conservative_margin(w)", "    m = _nanmin(w_min, disc)",
             "    w_positive[p] = w_min > 0.0", "margin[p] = m"]
    return "\n".join([
        f'"""Generated by leadscrew.polynomials: the Hurwitz margin test of degree {n}."""',
        "import numpy as np",
        "from leadscrew.polynomials import _conservative_margin, _nanmin, _relative",
        "",
        "",
        "def margins(a, even, margin, w_positive):",
        f"    w = np.empty({n // 2 + 1})",
        "    for p in range(a.shape[0]):",
        *("        " + line for line in body),
        "",
    ])


@cache
def _margin_kernel(n: int):
    """The compiled margin test for degree n (compiled once per machine, see :mod:`._kernels`)."""
    if n < 1:
        raise ValueError("the Hurwitz test needs a polynomial of degree >= 1")
    return _kernels.load(_margin_source(n), "margins", (_nanmin, _relative, _conservative_margin),
                         nogil=True, error_model="numpy")


def _margins(a: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """(even mask, margin, strictly positive s^2-coefficients) of polynomials a (..., n + 1)."""
    n = a.shape[-1] - 1
    batch = a.shape[:-1]
    flat = np.ascontiguousarray(a.reshape(-1, n + 1))
    even = np.empty(flat.shape[0], dtype=bool)
    margin = np.empty(flat.shape[0])
    w_positive = np.empty(flat.shape[0], dtype=bool)
    _margin_kernel(n)(flat, even, margin, w_positive)
    return even.reshape(batch), margin.reshape(batch), w_positive.reshape(batch)


def hurwitz_margin(a: ArrayLike) -> NDArray:
    """Signed stability quantity of polynomials: its zero level is the stability boundary.

    Parameters
    ----------
    a : array_like, shape (..., n + 1)
        Characteristic polynomial coefficients, highest power first (as for
        :func:`classify`).

    Returns
    -------
    ndarray, shape (...)
        For a damped polynomial, the smallest of the Lienard-Chipart quantities of
        the normalized polynomial: its coefficients (leading and constant scaled to
        one) and the Hurwitz minors Delta_{n-1}, Delta_{n-3}, ... of order >= 2, each
        divided by the sum of the magnitudes of its terms. Positive means
        asymptotically stable. For an even (undamped) polynomial, the smaller of
        the coefficients of the polynomial in s^2 and its relative discriminant:
        positive means marginally stable (distinct imaginary roots). Continuous in
        the coefficients, so its zero contour draws the boundary of a map.
    """
    return _margins(np.asarray(a, dtype=float))[1]


def classify(a: ArrayLike, *, rtol: float = RTOL) -> NDArray:
    """Stability verdict of real polynomials from their coefficients.

    Parameters
    ----------
    a : array_like, shape (..., n + 1)
        Characteristic polynomial coefficients, highest power first, with
        ``a[..., 0] > 0`` and ``a[..., -1] > 0`` (no divergence, as for every model
        of the chapter).
    rtol : float, optional
        Quantities within ``rtol`` of zero (relative to their own scale) count as
        zero, that is, as a boundary: the verdict is then ``MARGINAL``.

    Returns
    -------
    ndarray of int, shape (...)
        ``STABLE`` (0), ``MARGINAL`` (1) or ``UNSTABLE`` (2).

    Notes
    -----
    An even polynomial (all odd coefficients exactly zero: an undamped model) is
    marginal when its roots in ``s**2`` are real, negative and distinct, else
    unstable. Otherwise the Lienard-Chipart criterion decides: all coefficients and
    the minors Delta_{n-1}, Delta_{n-3}, ... positive means stable; any of them
    clearly negative means unstable; a zero within tolerance means marginal.
    The quantities are those of :func:`hurwitz_margin`.
    """
    return verdict_and_margin(a, rtol=rtol)[0]


def verdict_and_margin(a: ArrayLike, *, rtol: float = RTOL) -> tuple[NDArray, NDArray]:
    """:func:`classify` and :func:`hurwitz_margin` in one pass (what a stability map needs).

    Parameters
    ----------
    a : array_like, shape (..., n + 1)
        Characteristic polynomial coefficients, highest power first.
    rtol : float, optional
        As for :func:`classify`.

    Returns
    -------
    verdict : ndarray of int, shape (...)
        As :func:`classify`.
    margin : ndarray, shape (...)
        As :func:`hurwitz_margin`.
    """
    a = np.asarray(a, dtype=float)
    even, margin, w_positive = _margins(a)
    verdict = np.where(margin > rtol, STABLE, np.where(margin < -rtol, UNSTABLE, MARGINAL))
    conservative = np.where(w_positive & (margin >= -rtol), MARGINAL, UNSTABLE)
    return np.where(even, conservative, verdict).astype(int), margin


def roots(a: ArrayLike) -> NDArray:
    """Roots of real polynomials, batched.

    Parameters
    ----------
    a : array_like, shape (..., n + 1)
        Coefficients, highest power first, with nonzero leading and constant
        coefficients (as for every characteristic polynomial of the chapter).

    Returns
    -------
    ndarray of complex, shape (..., n)
        The roots in no particular order (units of s: 1/s for a characteristic
        polynomial); NaN where a coefficient is not finite or the leading or
        constant one is zero.

    Notes
    -----
    The polynomials are rescaled so that their roots are of order one (s = rho z,
    rho the geometric mean root magnitude) and factored into real quadratics by
    Bairstow's iteration, each point warm-started from its neighbours along the last
    batch axis (a row of a map, the points of a sweep). Every factorization is
    certified by its backward error (at most ``1e-12`` of the size of the
    coefficients, close to what the eigenvalue solver reaches); points that fail
    it, and polynomials of odd degree, get the eigenvalues of their companion matrix
    instead. Near a double root the roots are accurate to about sqrt(eps) times
    their magnitude, as with any root finder. On ordered batches (grids, sweeps)
    this costs about 0.1 us per sixth-degree polynomial, some 50 times less than
    batched eigenvalues; an unordered batch costs about as much as eigenvalues.
    """
    return roots_and_abscissa(a)[0]


def roots_and_abscissa(a: ArrayLike) -> tuple[NDArray, NDArray]:
    """:func:`roots` and :func:`spectral_abscissa` in one pass (what a stability map needs).

    Parameters
    ----------
    a : array_like, shape (..., n + 1)
        Coefficients, highest power first (see :func:`roots`).

    Returns
    -------
    roots : ndarray of complex, shape (..., n)
        As :func:`roots` [1/s for a characteristic polynomial in s].
    abscissa : ndarray, shape (...)
        Their largest real parts [1/s].
    """
    a = np.asarray(a, dtype=float)
    n = a.shape[-1] - 1
    batch = a.shape[:-1]
    if n == 0 or a.size == 0:
        return np.zeros(batch + (n,), dtype=complex), np.full(batch, -np.inf)
    rows = np.ascontiguousarray(a.reshape((-1, batch[-1] if batch else 1, n + 1)))
    z, abscissa, _ = _rootfinding.grid_roots(rows, _ROOT_TOL)
    return z.reshape(batch + (n,)), abscissa.reshape(batch)


def spectral_abscissa(a: ArrayLike) -> NDArray:
    """Largest real part of the roots of polynomials, batched.

    Parameters
    ----------
    a : array_like, shape (..., n + 1)
        Coefficients, highest power first (see :func:`roots`).

    Returns
    -------
    ndarray, shape (...)
        Spectral abscissa [1/s for a characteristic polynomial in s].
    """
    return roots_and_abscissa(a)[1]
