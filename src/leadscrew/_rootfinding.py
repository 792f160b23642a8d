"""Roots of many real polynomials along the rows of a grid, compiled with Numba.

A real polynomial of even degree is a product of real quadratics. Along a row of a
parameter grid these quadratic factors move smoothly, so each point starts Bairstow's
iteration from the factors of the points before it (extrapolated), needs about one
Newton step per factor, and deflates the factor it found. Every point is certified:
the division remainders bound the backward error of the whole factorization,

    p - F_0 F_1 ... F_m = R_0 + F_0 R_1 + F_0 F_1 R_2 + ...,

so ||p - prod F|| <= sum_k ||F_0|| ... ||F_{k-1}|| ||R_k|| (1-norms of the
coefficients, plus the rounding of each division), and the bound must stay below
``tol`` times ||p||. A point that fails (a factor did not converge, as near a double
root, or the deflation lost accuracy) is tried once more with a stricter stopping
rule; if it fails again, it gets the eigenvalues of its companion matrix (LAPACK),
as do the first point and every point of odd degree, and these restart the warm
start. The first point of a row starts from the first point of the row before.

The kernels hold no Python objects and release the GIL, so threads can run them on
different blocks of rows at the same time.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Implementation of :mod:`leadscrew.polynomials`, no public names of its own.
__all__: list[str] = []

#: Bairstow steps per factor before the point is handed to the eigenvalue solver.
_MAX_STEPS = 30
#: A step smaller than this (relative to the factor) ends the iteration: Newton's
#: method converges quadratically, so the step just taken leaves an error of about its
#: square, and the certificate checks the result anyway.
_STEP_TOL = 1e-6
#: The same for a second try of a point that failed the certificate: near another
#: factor the quadratic convergence has a large constant, and one more step is needed.
_POLISH_TOL = 1e-12
#: Rounding of one synthetic division, relative to the sizes it works with.
_DIVISION_ROUNDING = 8 * np.finfo(float).eps


@njit(nogil=True, cache=True, error_model="numpy")
def _companion_factors(c, r, s):
    """Eigenvalues of the companion matrix of the monic polynomial c (highest first).

    Also stores them as quadratic factors x^2 - r x - s in the order of increasing
    modulus (conjugate pairs together, real roots in neighbouring pairs), the order in
    which forward deflation is stable. Returns the roots.
    """
    d = c.size - 1
    comp = np.zeros((d, d), dtype=np.complex128)
    for j in range(d):
        comp[0, j] = -c[j + 1]
    for i in range(1, d):
        comp[i, i - 1] = 1.0
    z = np.linalg.eigvals(comp)
    z = z[np.argsort(np.abs(z))]
    used = np.zeros(d, dtype=np.bool_)
    k = 0
    pending = -1
    for i in range(d):
        if used[i] or k >= r.size:
            continue
        used[i] = True
        partner = -1
        if z[i].imag != 0.0:  # its conjugate: the nearest unused root of opposite imaginary sign
            best = np.inf
            for j in range(d):
                if not used[j] and z[j].imag * z[i].imag < 0.0 and abs(z[j] - np.conj(z[i])) < best:
                    best = abs(z[j] - np.conj(z[i]))
                    partner = j
        if partner >= 0:
            used[partner] = True
            r[k] = 2.0 * z[i].real
            s[k] = -(z[i].real ** 2 + z[i].imag ** 2)
            k += 1
        elif pending < 0:
            pending = i
        else:
            r[k] = z[pending].real + z[i].real
            s[k] = -z[pending].real * z[i].real
            k += 1
            pending = -1
    return z


@njit(nogil=True, cache=True, error_model="numpy")
def _bairstow(poly, deg, r, s, step_tol):
    """Refine the factor x^2 - r x - s of the monic poly[:deg + 1], deg >= 3.

    Returns (r, s, converged). Each step divides twice by the factor (quotient q, its
    quotient e) keeping only the last terms, and solves Bairstow's 2 x 2 system.
    """
    for _ in range(_MAX_STEPS):
        q1 = q2 = e1 = e2 = e3 = 0.0  # q[i-1], q[i-2], e[i-1], e[i-2], e[i-3]
        for i in range(deg + 1):
            qi = poly[i] + r * q1 + s * q2
            q2, q1 = q1, qi
            if i < deg:
                ei = qi + r * e1 + s * e2
                e3, e2, e1 = e2, e1, ei
        det = e2 * e2 - e1 * e3
        if det == 0.0 or not np.isfinite(det):
            return r, s, False
        dr = (q1 * e3 - q2 * e2) / det
        ds = (q2 * e1 - q1 * e2) / det
        r += dr
        s += ds
        if abs(dr) + abs(ds) <= step_tol * (abs(r) + abs(s)):
            return r, s, True
    return r, s, False


@njit(nogil=True, cache=True, error_model="numpy")
def _deflate(poly, deg, r, s):
    """Divide the monic poly[:deg + 1] by x^2 - r x - s in place (quotient in poly[:deg - 1]).

    Returns the bound on ||poly - factor * quotient|| (1-norm): the remainder plus
    the rounding of the division.
    """
    q1 = q2 = size = 0.0
    for i in range(deg + 1):
        size += abs(poly[i])
        qi = poly[i] + r * q1 + s * q2
        if i <= deg - 2:
            poly[i] = qi
            size += (1.0 + abs(r) + abs(s)) * abs(qi)
        q2, q1 = q1, qi
    # remainder q[deg - 1] (x - r) + q[deg]
    return abs(q2) + abs(q1 - r * q2) + _DIVISION_ROUNDING * size


@njit(nogil=True, cache=True, error_model="numpy")
def _store_roots(r, s, out):
    """Roots of the factors x^2 - r x - s into out (real roots without cancellation)."""
    for k in range(r.size):
        disc = r[k] * r[k] + 4.0 * s[k]
        if disc >= 0.0:
            big = 0.5 * (r[k] + np.copysign(np.sqrt(disc), r[k]))
            out[2 * k] = big
            out[2 * k + 1] = -s[k] / big if big != 0.0 else 0.0
        else:
            im = 0.5 * np.sqrt(-disc)
            out[2 * k] = complex(0.5 * r[k], im)
            out[2 * k + 1] = complex(0.5 * r[k], -im)


@njit(nogil=True, cache=True, error_model="numpy")
def grid_roots(a, tol):
    """Roots and spectral abscissa of polynomials a (rows, points, d + 1), highest first.

    Each polynomial is solved in the variable z = s / rho, with rho the power of two
    nearest to |a_d / a_0|^(1/d) (so the scaling is exact), in which its roots are
    of order one; the warm starts are kept in s. Returns the roots, shape
    (rows, points, d), their largest real parts, shape (rows, points), and how many
    points needed the eigenvalue solver. Points with a coefficient that is not
    finite, or a zero leading or constant coefficient, get NaN.
    """
    rows, points, d1 = a.shape
    d = d1 - 1
    nq = d // 2
    out = np.empty((rows, points, d), dtype=np.complex128)
    abscissa = np.empty((rows, points))
    # factors in s of this point, of the two before it and of the first point of the last row
    r, s = np.zeros(nq), np.zeros(nq)
    r1, s1, r2, s2 = np.zeros(nq), np.zeros(nq), np.zeros(nq), np.zeros(nq)
    row_r, row_s = np.zeros(nq), np.zeros(nq)
    rz, sz, r0, s0 = np.zeros(nq), np.zeros(nq), np.zeros(nq), np.zeros(nq)  # in z: factors, starts
    cp, poly = np.empty(d1), np.empty(d1)
    history = 0  # points solved since the last restart (0: no factors yet)
    eigen_points = 0
    for i in range(rows):
        if i > 0 and history > 0:
            r[:] = row_r
            s[:] = row_s
            history = 1
        for j in range(points):
            total = 0.0
            for k in range(d1):
                total += abs(a[i, j, k])
            if not (np.isfinite(total) and a[i, j, 0] != 0.0 and a[i, j, d] != 0.0):
                out[i, j, :] = np.nan
                abscissa[i, j] = np.nan
                continue
            rho = math.ldexp(1.0, round(math.frexp(abs(a[i, j, d] / a[i, j, 0]))[1] / d))
            inv_rho = 1.0 / rho
            factor = 1.0 / a[i, j, 0]
            for k in range(d1):
                cp[k] = a[i, j, k] * factor
                factor *= inv_rho
            ok = history > 0 and d % 2 == 0
            if ok:
                for k in range(nq - 1):
                    # start from the factor's last values, extrapolated along the row
                    if history >= 3:
                        r0[k], s0[k] = 3.0 * (r[k] - r1[k]) + r2[k], 3.0 * (s[k] - s1[k]) + s2[k]
                    elif history == 2:
                        r0[k], s0[k] = 2.0 * r[k] - r1[k], 2.0 * s[k] - s1[k]
                    else:
                        r0[k], s0[k] = r[k], s[k]
                    r0[k] *= inv_rho
                    s0[k] *= inv_rho * inv_rho
                    r2[k], s2[k], r1[k], s1[k] = r1[k], s1[k], r[k], s[k]
                size = 0.0
                for k in range(d1):
                    size += abs(cp[k])
                for step_tol in (_STEP_TOL, _POLISH_TOL):  # a second, stricter try (inline: faster)
                    poly[:] = cp
                    deg = d
                    error, weight = 0.0, 1.0  # bound on the backward error; product of factor norms
                    for k in range(nq - 1):
                        rz[k], sz[k], ok = _bairstow(poly, deg, r0[k], s0[k], step_tol)
                        if not ok:
                            break
                        error += weight * _deflate(poly, deg, rz[k], sz[k])
                        weight *= 1.0 + abs(rz[k]) + abs(sz[k])
                        deg -= 2
                    # the monic quadratic left over is the last factor
                    rz[nq - 1], sz[nq - 1] = -poly[1], -poly[2]
                    ok = ok and error <= tol * size
                    if ok:
                        break
            if ok:
                for k in range(nq):
                    r[k], s[k] = rz[k] * rho, sz[k] * rho * rho
                _store_roots(r, s, out[i, j])
                history += 1
            else:
                z = _companion_factors(cp, rz, sz)
                for k in range(d):
                    out[i, j, k] = z[k] * rho
                for k in range(nq):
                    r[k], s[k] = rz[k] * rho, sz[k] * rho * rho
                eigen_points += 1
                history = 1
            top = -np.inf
            for k in range(d):
                top = max(top, out[i, j, k].real)
            abscissa[i, j] = top
            if j == 0:
                row_r[:] = r
                row_s[:] = s
    return out, abscissa, eigen_points
