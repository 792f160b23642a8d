"""Characteristic polynomials and their exact stability tests, batched.

Everything here works on stacks of matrices or coefficient arrays with arbitrary
leading (batch) dimensions, so a whole stability map is one call. Coefficients are
stored highest power first, as in :func:`numpy.polyval`.

The verdict avoids deciding stability from the sign of a computed real part of order
rounding: damped systems are judged by the Lienard-Chipart form of the Routh-Hurwitz
test on the normalized polynomial, undamped (conservative) systems by the exact test
on the polynomial in ``s**2``, whose roots must be real, negative and distinct.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "STABLE",
    "MARGINAL",
    "UNSTABLE",
    "VERDICTS",
    "characteristic_polynomial",
    "hurwitz_determinants",
    "classify",
]

#: Verdict codes used in batched results (index into :data:`VERDICTS`).
STABLE, MARGINAL, UNSTABLE = 0, 1, 2
VERDICTS = ("stable", "marginal", "unstable")

#: Relative tolerance below which a Hurwitz quantity counts as zero: well above the
#: rounding of the closed-form coefficients (about 1e-15 relative), well below any
#: physical margin.
RTOL = 1e-9


def _pmul(a: NDArray, b: NDArray) -> NDArray:
    """Product of batched polynomials, coefficients lowest power first on the last axis."""
    n = a.shape[-1] + b.shape[-1] - 1
    shape = np.broadcast_shapes(a.shape[:-1], b.shape[:-1]) + (n,)
    out = np.zeros(shape, dtype=np.result_type(a, b))
    for i in range(a.shape[-1]):
        out[..., i : i + b.shape[-1]] += a[..., i : i + 1] * b
    return out


def characteristic_polynomial(M: ArrayLike, C: ArrayLike, K: ArrayLike) -> NDArray:
    """Coefficients of det(s^2 M + s C + K), highest power first.

    Parameters
    ----------
    M, C, K : array_like, shape (..., n, n)
        Mass, damping and stiffness matrices (any consistent units), n <= 4.

    Returns
    -------
    ndarray, shape (..., 2 n + 1)
        Polynomial coefficients, computed by exact polynomial arithmetic on the
        entries (Leibniz expansion), so structurally zero coefficients stay zero.
    """
    M, C, K = np.broadcast_arrays(*(np.asarray(X, dtype=float) for X in (M, C, K)))
    n = M.shape[-1]
    if n > 4:
        raise ValueError("characteristic_polynomial supports n <= 4 degrees of freedom")
    entry = np.stack([K, C, M], axis=-1)  # (..., n, n, 3): K + C s + M s^2
    total = np.zeros(M.shape[:-2] + (2 * n + 1,))
    for perm in itertools.permutations(range(n)):
        sign = np.linalg.det(np.eye(n)[list(perm)])
        term = entry[..., 0, perm[0], :]
        for row in range(1, n):
            term = _pmul(term, entry[..., row, perm[row], :])
        total += np.rint(sign) * term
    return total[..., ::-1]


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


def _normalize(a: NDArray) -> NDArray:
    """Scale s so that the leading and constant coefficients are 1 (needs a_n, a_0 > 0)."""
    n = a.shape[-1] - 1
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = np.abs(a[..., -1] / a[..., 0]) ** (1.0 / n)
        powers = rho[..., None] ** np.arange(n, -1, -1)
        return a * powers / a[..., -1:]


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


def _conservative_verdict(a: NDArray, rtol: float) -> NDArray:
    """Verdict of an even polynomial (no odd terms): roots in s^2 real, negative, distinct."""
    w = a[..., ::2]  # polynomial in w = s^2, highest first
    deg = w.shape[-1] - 1
    if deg == 1:
        disc = np.ones(w.shape[:-1])
        scale = disc
    elif deg == 2:
        A, B, Cc = w[..., 0], w[..., 1], w[..., 2]
        disc = B * B - 4 * A * Cc
        scale = B * B + 4 * np.abs(A * Cc)
    elif deg == 3:
        A, B, Cc, Dd = (w[..., i] for i in range(4))
        terms = np.stack(
            [18 * A * B * Cc * Dd, -4 * B**3 * Dd, B**2 * Cc**2, -4 * A * Cc**3, -27 * A**2 * Dd**2],
            axis=-1,
        )
        disc = terms.sum(axis=-1)
        scale = np.abs(terms).sum(axis=-1)
    else:
        raise ValueError("conservative verdict implemented for up to 3 degrees of freedom")
    positive = np.all(w > 0, axis=-1)
    tol = rtol * scale
    verdict = np.where(disc > tol, MARGINAL, UNSTABLE)
    # A double root (disc ~ 0) sits on the flutter boundary: at best marginal.
    verdict = np.where(np.abs(disc) <= tol, MARGINAL, verdict)
    return np.where(positive, verdict, UNSTABLE)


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
    """
    a = np.asarray(a, dtype=float)
    b = _normalize(a)
    n = b.shape[-1] - 1
    even = np.all(a[..., -2::-2] == 0, axis=-1)
    delta = hurwitz_determinants(b, relative=True)
    quantities = np.concatenate([b, delta[..., n - 2 :: -2]], axis=-1)
    verdict = np.where(
        np.all(quantities > rtol, axis=-1),
        STABLE,
        np.where(np.any(quantities < -rtol, axis=-1), UNSTABLE, MARGINAL),
    )
    if np.any(even):
        verdict = np.where(even, _conservative_verdict(b, rtol), verdict)
    return verdict.astype(int)
