"""Characteristic polynomials and their exact stability tests, batched.

Everything here works on stacks of matrices or coefficient arrays with arbitrary
leading (batch) dimensions, so a whole stability map is one call. Coefficients are
stored highest power first, as in :func:`numpy.polyval`.

The verdict avoids deciding stability from the sign of a computed real part of order
rounding: damped systems are judged by the Lienard-Chipart form of the Routh-Hurwitz
test on the normalized polynomial, undamped (conservative) systems by the exact test
on the polynomial in ``s**2``, whose roots must be real, negative and distinct.

Performance notes: internally the coefficient index is the *first* axis, so every
operation runs on contiguous arrays of the batch shape; the Hurwitz minors are
evaluated from their closed-form expansion in the coefficients (a handful of
monomials, computed once per degree) instead of batched determinants; and the roots
of polynomials up to degree four come from Ferrari's formula polished by Newton's
method, with batched eigenvalues only where that fails.
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from functools import cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "STABLE",
    "MARGINAL",
    "UNSTABLE",
    "VERDICTS",
    "characteristic_polynomial",
    "hurwitz_determinants",
    "hurwitz_margin",
    "classify",
    "verdict_and_margin",
    "roots",
    "spectral_abscissa",
]

#: Verdict codes used in batched results (index into :data:`VERDICTS`).
STABLE, MARGINAL, UNSTABLE = 0, 1, 2
VERDICTS = ("stable", "marginal", "unstable")

#: Relative tolerance below which a Hurwitz quantity counts as zero: well above the
#: rounding of the closed-form coefficients (about 1e-15 relative), well below any
#: physical margin.
RTOL = 1e-9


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

    entries = [[entry(i, j) for j in range(n)] for i in range(n)]
    total: list = [None] * (2 * n + 1)
    for perm in itertools.permutations(range(n)):
        term = entries[0][perm[0]]
        for row in range(1, n):
            term = _pmul(term, entries[row][perm[row]])
        sign = _permutation_sign(perm)
        for p, x in enumerate(term):
            if x is not None:
                total[p] = sign * x if total[p] is None else total[p] + sign * x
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


def _normalized_rows(a: NDArray) -> tuple[list[NDArray], NDArray]:
    """Normalized coefficients as a list of contiguous batch arrays (highest first) and rho.

    Scaling s = rho z with rho = |a_0 / a_n|^(1/n)
    (constant over leading), and the result divided by the constant coefficient.
    """
    n = a.shape[-1] - 1
    c = [a[..., i].copy() for i in range(n + 1)]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        rho = np.abs(c[n] / c[0]) ** (1.0 / n)
        inv_const = 1.0 / c[n]
        b = [None] * (n + 1)
        b[n] = np.ones_like(c[n])
        scale = inv_const
        for i in range(n - 1, -1, -1):
            scale = scale * rho
            b[i] = c[i] * scale
    return b, rho


@cache
def _minor_monomials(n: int, k: int) -> tuple[tuple[int, tuple[int, ...]], ...]:
    """Closed-form expansion of the k-th leading Hurwitz minor of a degree-n polynomial.

    Returns (integer coefficient, coefficient indices) pairs: Delta_k = sum of
    coeff * prod(a[i] for i in indices), with a highest power first. Built once per
    (n, k) by the Leibniz expansion of the Hurwitz matrix H[i, j] = a[2 j - i + 1].
    """
    terms: dict[tuple[int, ...], int] = defaultdict(int)
    for perm in itertools.permutations(range(k)):
        idx = [2 * perm[i] - i + 1 for i in range(k)]
        if all(0 <= t <= n for t in idx):
            terms[tuple(sorted(idx))] += _permutation_sign(perm)
    return tuple((c, m) for m, c in sorted(terms.items()) if c)


def _relative_minor(b: list[NDArray], n: int, k: int) -> NDArray:
    """Delta_k divided by the sum of the magnitudes of its terms (rounding is relative to it)."""
    value = scale = None
    for coeff, idx in _minor_monomials(n, k):
        term = b[idx[0]] * coeff
        for i in idx[1:]:
            term = term * b[i]
        value = term if value is None else value + term
        mag = np.abs(term)
        scale = mag if scale is None else scale + mag
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(scale > 0, value / scale, 0.0)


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


def _conservative_margin(b: list[NDArray]) -> tuple[NDArray, NDArray]:
    """Even polynomial (no odd terms): (min of the s^2-coefficients, relative discriminant).

    The roots in w = s^2 are real, negative and distinct iff all coefficients of the
    polynomial in w are positive and its discriminant is positive.
    """
    w = b[::2]  # polynomial in w = s^2, highest first
    deg = len(w) - 1
    if deg == 1:
        disc = np.ones_like(w[0])
    elif deg == 2:
        A, B, Cc = w
        disc_terms = [B * B, -4 * A * Cc]
    elif deg == 3:
        A, B, Cc, Dd = w
        disc_terms = [18 * A * B * Cc * Dd, -4 * B**3 * Dd, B**2 * Cc**2, -4 * A * Cc**3, -27 * A**2 * Dd**2]
    else:
        raise ValueError("conservative verdict implemented for up to 3 degrees of freedom")
    if deg > 1:
        disc = sum(disc_terms)
        scale = sum(np.abs(t) for t in disc_terms)
        with np.errstate(divide="ignore", invalid="ignore"):
            disc = np.where(scale > 0, disc / scale, 0.0)
    return np.minimum.reduce(w), disc


def _margins(a: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """(even mask, margin, strictly positive s^2-coefficients) of polynomials a (..., n + 1)."""
    n = a.shape[-1] - 1
    b, _ = _normalized_rows(a)
    even = np.all(a[..., -2::-2] == 0, axis=-1)
    w_positive = np.ones(a.shape[:-1], dtype=bool)
    with np.errstate(invalid="ignore"):
        margin = np.minimum.reduce(b)
        # Lienard-Chipart: coefficients and Delta_{n-1}, Delta_{n-3}, ... (Delta_1 = b_1 is a coefficient)
        for k in range(n - 1, 1, -2):
            margin = np.minimum(margin, _relative_minor(b, n, k))
        if np.any(even):
            w_min, disc = _conservative_margin(b)
            margin = np.where(even, np.minimum(w_min, disc), margin)
            w_positive = w_min > 0
    return even, margin, w_positive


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


def _largest_real_cubic_root(B: NDArray, C: NDArray, D: NDArray) -> NDArray:
    """Largest real root of y^3 + B y^2 + C y + D (real arithmetic, batched)."""
    P = C - B * B / 3
    Q = 2 * B**3 / 27 - B * C / 3 + D
    disc = (Q / 2) ** 2 + (P / 3) ** 3
    with np.errstate(invalid="ignore", divide="ignore"):
        # one real root (disc > 0): Cardano, written to avoid cancellation
        sq = np.sqrt(np.maximum(disc, 0.0))
        u = np.cbrt(-Q / 2 - np.copysign(sq, Q))
        one = u - np.where(u != 0, P / (3 * u), 0.0)
        # three real roots (disc <= 0, P <= 0): trigonometric form, largest branch
        m = 2 * np.sqrt(np.maximum(-P / 3, 0.0))
        cos_arg = np.where(m > 0, 3 * Q / (P * np.where(m > 0, m, 1.0)), 0.0)
        three = m * np.cos(np.arccos(np.clip(cos_arg, -1.0, 1.0)) / 3)
    return np.where(disc > 0, one, three) - B / 3


def _quadratic_max_real(alpha: NDArray, beta: NDArray) -> NDArray:
    """Largest real part of the roots of z^2 + alpha z + beta."""
    d = alpha * alpha - 4 * beta
    sq = np.sqrt(np.maximum(d, 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        # for alpha > 0 the larger real root is -2 beta / (alpha + sq), free of cancellation
        big = alpha + sq
        real_root = np.where(alpha > 0, np.where(big != 0, -2 * beta / big, 0.0), (-alpha + sq) / 2)
    return np.where(d >= 0, real_root, -alpha / 2)


def _quartic_abscissa(b: list[NDArray]) -> tuple[NDArray, NDArray]:
    """Largest real part of the roots of b0 z^4 + ... + b4, by Ferrari's real factorization.

    The depressed quartic w^4 + p w^2 + q w + r is split into the real quadratics
    w^2 +- s w + ((p + y) / 2 -+ h), with y >= 0 the largest root of the resolvent
    cubic (refined by Newton's method), s = sqrt(y) and h = q / (2 s), which equals
    sgn(q) sqrt((y + p)^2 - 4 r) / 2 (the form used where it does not cancel).

    Returns
    -------
    abscissa : ndarray
    error : ndarray
        Backward error of the factorization relative to the size of the depressed
        coefficients (large where the closed form lost accuracy).
    """
    b3, b2, b1, b0 = (x / b[0] for x in b[1:])
    p = b2 - 3 * b3**2 / 8
    q = b1 - b3 * b2 / 2 + b3**3 / 8
    r = b0 - b3 * b1 / 4 + b3**2 * b2 / 16 - 3 * b3**4 / 256
    c2, c1, c0 = 2 * p, p * p - 4 * r, -q * q
    y = np.maximum(_largest_real_cubic_root(c2, c1, c0), 0.0)
    for _ in range(2):  # Newton on the resolvent: recovers a small root (y ~ q^2 / c1) to full accuracy
        f, df = ((y + c2) * y + c1) * y + c0, (3 * y + 2 * c2) * y + c1
        step = np.where(df > 0, f / np.where(df > 0, df, 1.0), 0.0)
        y = np.maximum(y - step, 0.0)
    s = np.sqrt(y)
    # h = q / (2 s) = sgn(q) sqrt((y + p)^2 - 4 r) / 2 by the resolvent: the square root where
    # it does not cancel (always where s = 0), the quotient elsewhere
    arg = (y + p) ** 2 - 4 * r
    root_ok = (arg >= 1e-3 * ((y + p) ** 2 + 4 * np.abs(r))) | (s == 0)
    h = np.where(root_ok, np.copysign(np.sqrt(np.maximum(arg, 0.0)), q) / 2,
                 q / (2 * np.where(s > 0, s, 1.0)))
    beta1, beta2 = (p + y) / 2 - h, (p + y) / 2 + h
    shift = -b3 / 4
    absc = np.maximum(_quadratic_max_real(s, beta1), _quadratic_max_real(-s, beta2)) + shift
    # (w^2 + s w + beta1)(w^2 - s w + beta2) has w^2: beta1 + beta2 - y, w: s (beta2 - beta1), 1: beta1 beta2
    size = np.abs(p) + np.abs(q) + np.abs(r) + y + 1e-300
    err = (np.abs(beta1 + beta2 - y - p) + np.abs(s * (beta2 - beta1) - q) + np.abs(beta1 * beta2 - r)) / size
    return absc, err


def _companion_roots(b: NDArray) -> NDArray:
    """Roots of polynomials b (m, n + 1) (highest first) as companion-matrix eigenvalues."""
    m, n = b.shape[0], b.shape[1] - 1
    comp = np.zeros((m, n, n))
    comp[:, 0, :] = -b[:, 1:] / b[:, :1]
    comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
    return np.linalg.eigvals(comp)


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
        polynomial), computed as eigenvalues of the companion matrices of the
        polynomials rescaled so that their roots are of order one (s = rho z,
        rho the geometric mean root magnitude; LAPACK balances them).
    """
    a = np.asarray(a, dtype=float)
    b, rho = _normalized_rows(a)
    return _companion_roots(np.stack(b, axis=-1).reshape(-1, a.shape[-1])).reshape(
        a.shape[:-1] + (a.shape[-1] - 1,)) * rho[..., None]


def spectral_abscissa(a: ArrayLike, *, tol: float = 1e-10) -> NDArray:
    """Largest real part of the roots of polynomials, batched.

    Parameters
    ----------
    a : array_like, shape (..., n + 1)
        Coefficients, highest power first (see :func:`roots`).
    tol : float, optional
        Largest accepted backward error of the closed form for quartics, relative
        to the size of the coefficients; beyond it the point is solved again by
        :func:`roots`.

    Returns
    -------
    ndarray, shape (...)
        Spectral abscissa [1/s for a characteristic polynomial in s].

    Notes
    -----
    Quartics (the 2-DOF models) are factored in closed form into two real
    quadratics (Ferrari), in real arithmetic only, which is some ten times faster
    than batched eigenvalues; near a double root the abscissa is accurate to
    about sqrt(eps) times the root magnitude, as any root finder is. Other degrees
    use :func:`roots`.
    """
    a = np.asarray(a, dtype=float)
    if a.shape[-1] != 5:
        return roots(a).real.max(axis=-1)
    b, rho = _normalized_rows(a)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        absc, err = _quartic_abscissa(b)
    bad = ~(err <= tol)
    if np.any(bad):
        absc = np.where(bad, 0.0, absc)
        absc[bad] = roots(a[bad]).real.max(axis=-1) / rho[bad]
    return absc * rho
