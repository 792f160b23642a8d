"""Zeros of exponential polynomials that cannot be missed: the guard locator of the exact backend.

Internal module. Along a segment of an affine mode every guard (and the Poincare
section) is an exponential polynomial in the time ``tau`` [s] since the segment start,

    g(tau) = Re sum_k c_k exp(mu_k tau) tau^p_k,

a sum of exponentials and damped sinusoids (``p_k > 0`` only where the mode's matrix
is defective, a stuck contact's drift). The locator proves that an interval holds no
zero of ``g`` before it looks further. On ``[a, b]`` (``0 <= a < b``) the j-th
derivative of a term is bounded by ``|c_k| exp(max(Re mu_k a, Re mu_k b))`` times the
magnitudes of its polynomial factor at ``b``; summed, these give ``M2 >= |g''|`` and
``M3 >= |g'''|``, and ``|g''| <= |g''(mid)| + M3 (b - a) / 2`` is the tighter one where
the terms cancel (near a double zero). ``g`` stays above its chord less
``M2 (b - a)^2 / 8``: ``min(g(a), g(b)) - M2 (b - a)^2 / 8 > eps`` excludes a zero.
``eps`` = ``REL_EPS`` times the sum of the terms' magnitudes bounds the rounding error
of an evaluated ``g`` (a few units in the last place of each term; 1e-14 leaves a
margin of ~20); the bounds carry a relative safety factor ``1 + 1e-9`` for the
rounding of the exponentials. An interval that is not excluded is either isolated
(it ends below zero and ``g' <= (g'(a) + g'(b) + M2 (b - a)) / 2 < 0`` on it: exactly
one zero, located by safeguarded Newton iteration to ``tol``) or halved, left half
first, so that the zero found is the first one. Halving stops at the width ``tol``:
an interval that still ends below zero holds a crossing; one with a local minimum
inside (``g'(a) <= 0 <= g'(b)``) that the bound cannot lift above ``eps`` holds a touch
(grazing: a double zero, within rounding).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import _law as law

__all__: list[str] = []

#: rounding error of an evaluated exponential polynomial, relative to the sum of its terms' magnitudes
REL_EPS = 1e-14
#: relative safety factor on the derivative bounds (rounding of exp and of the sums)
SAFETY = 1.0 + 1e-9
#: depth of the interval stack (halvings of one grid interval): 2^-60 of an interval is below any tol
_STACK = 64


@njit(nogil=True, cache=True, error_model="numpy")
def value(c, mu, pw, tau):
    """``(g, g', g'')`` at ``tau`` of ``g = Re sum_k c_k exp(mu_k tau) tau^p_k``."""
    f = 0.0
    d = 0.0
    d2 = 0.0
    for k in range(c.size):
        e = c[k] * np.exp(mu[k] * tau)
        m = mu[k]
        p = pw[k]
        if p == 0:
            f += e.real
            d += (m * e).real
            d2 += (m * m * e).real
        else:
            # (e tau^p)' = e (m tau^p + p tau^(p-1)); (e tau^p)'' adds 2 p m tau^(p-1) + p (p-1) tau^(p-2)
            t1 = tau ** (p - 1)
            t0 = t1 * tau
            t2 = tau ** (p - 2) if p >= 2 else 0.0
            f += (e * t0).real
            d += (e * (m * t0 + p * t1)).real
            d2 += (e * (m * m * t0 + 2.0 * p * m * t1 + p * (p - 1.0) * t2)).real
    return f, d, d2


@njit(nogil=True, cache=True, error_model="numpy")
def bounds(c, mu, pw, a, b):
    """``(M2, M3, S)`` on ``[a, b]``: bounds of the second and third derivatives and the terms' magnitude.

    The j-th derivative of ``exp(mu tau) tau^p`` is ``exp(mu tau)`` times
    ``sum_i C(j, i) mu^(j-i) p!/(p-i)! tau^(p-i)``, bounded term by term at ``tau = b``.
    """
    m2 = 0.0
    m3 = 0.0
    s = 0.0
    for k in range(c.size):
        r = mu[k].real
        g = abs(c[k]) * np.exp(max(r * a, r * b))
        am = abs(mu[k])
        p = pw[k]
        bp = b ** p
        b1 = p * b ** (p - 1) if p >= 1 else 0.0
        b2 = p * (p - 1.0) * b ** (p - 2) if p >= 2 else 0.0
        b3 = p * (p - 1.0) * (p - 2.0) * b ** (p - 3) if p >= 3 else 0.0
        s += g * bp
        m2 += g * (am * am * bp + 2.0 * am * b1 + b2)
        m3 += g * (am * am * am * bp + 3.0 * am * am * b1 + 3.0 * am * b2 + b3)
    return m2 * SAFETY, m3 * SAFETY, s


@njit(nogil=True, cache=True, error_model="numpy")
def _newton(c, mu, pw, sgn, a, b, fa, fb, tol):
    """The zero of a decreasing ``sgn g`` in ``[a, b]`` (``fa >= 0 > fb`` up to rounding)."""
    lo, hi = a, b
    den = fa - fb
    t = a + (b - a) * (fa / den if den > 0 else 0.5)
    t = min(max(t, a), b)
    for _ in range(100):
        f, d, _ = value(c, mu, pw, t)
        f *= sgn
        d *= sgn
        if f > 0:
            lo = t
        elif f < 0:
            hi = t
        else:
            return t
        tn = t - f / d if d != 0 else -1.0
        if not lo <= tn <= hi:
            tn = 0.5 * (lo + hi)
        if abs(tn - t) <= tol or hi - lo <= tol:
            return tn
        t = tn
    return t


@njit(nogil=True, cache=True, error_model="numpy")
def _refine(c, mu, pw, sgn, a, b, a0, tol, touch):
    """First zero of ``sgn g`` in ``[a, b]`` by halving, left half first: ``(tau, after, kind)``."""
    sa = np.empty(_STACK)
    sb = np.empty(_STACK)
    sfa = np.empty(_STACK)
    sfb = np.empty(_STACK)
    sda = np.empty(_STACK)
    sdb = np.empty(_STACK)
    fa, da, _ = value(c, mu, pw, a)
    fb, db, _ = value(c, mu, pw, b)
    sa[0], sb[0], sfa[0], sfb[0], sda[0], sdb[0] = a, b, sgn * fa, sgn * fb, sgn * da, sgn * db
    top = 1
    while top > 0:
        top -= 1
        x, y, fx, fy, dx, dy = sa[top], sb[top], sfa[top], sfb[top], sda[top], sdb[top]
        w = y - x
        m = 0.5 * (x + y)
        fm, dm, d2m = value(c, mu, pw, m)
        fm *= sgn
        dm *= sgn
        m2, m3, s = bounds(c, mu, pw, x, y)
        m2 = min(m2, (abs(d2m) + 0.5 * m3 * w) * SAFETY)
        eps = REL_EPS * s
        if min(fx, fy) - m2 * w * w / 8.0 > eps:
            continue  # excluded
        if fy < -eps and fx >= -eps and 0.5 * (dx + dy + m2 * w) < 0:
            return _newton(c, mu, pw, sgn, x, y, fx, fy, tol), y, 1  # isolated: one zero
        if w <= tol or max(fx, fy) + m2 * w * w / 8.0 <= eps or top >= _STACK - 2:
            # resolved: as narrow as tol, or within rounding of zero throughout
            if fy < -eps:
                return m, y, 1
            if touch and x > a0 and dx <= 0 <= dy:
                return m, y, 2
            continue
        sa[top], sb[top], sfa[top], sfb[top], sda[top], sdb[top] = m, y, fm, fy, dm, dy
        top += 1
        sa[top], sb[top], sfa[top], sfb[top], sda[top], sdb[top] = x, m, fx, fm, dx, dm
        top += 1
    return -1.0, -1.0, 0


@njit(nogil=True, cache=True, error_model="numpy")
def _start(c, mu, pw, sgn, a0, b0, h):
    """Where the search may start: past a zero of ``sgn g`` at ``a0`` itself (the guard that just fired).

    ``q(s) = g(a0) - eps + g'(a0) s + g''(a0) s^2 / 2 - M3 s^3 / 6 <= g(a0 + s) - eps`` is
    convex on ``[0, w = g''(a0) / M3]``: from an ``s1`` with ``q(s1) > 0`` and
    ``q'(s1) >= 0`` on, ``g > eps`` up to ``a0 + w``, and on ``[a0, a0 + s1]`` it is within
    rounding of that zero at ``a0`` (twice the root of the quadratic part). With
    ``g''(a0) <= 0`` the first-order bound ``g >= g(a0) + g'(a0) s / 2`` for
    ``s <= g'(a0) / M2`` serves.
    """
    fa, da, d2a = value(c, mu, pw, a0)
    fa *= sgn
    da *= sgn
    d2a *= sgn
    m2, m3, s = bounds(c, mu, pw, a0, min(a0 + h, b0))
    eps = REL_EPS * s
    if not -eps <= fa <= eps:
        return a0
    w = 0.0
    if d2a > 0:
        s1 = 2.0 * (np.sqrt(max(da * da + 2.0 * d2a * (eps - fa), 0.0)) - da) / d2a
        w = min(h, d2a / m3 if m3 > 0 else h)
        q = fa - eps + da * s1 + 0.5 * d2a * s1 * s1 - m3 * s1 ** 3 / 6.0
        if not (q > 0 and da + d2a * s1 - 0.5 * m3 * s1 * s1 >= 0 and s1 < 0.5 * w):
            w = 0.0
    elif da > 0:
        w = min(h, da / m2 if m2 > 0 else h)
        if not 2.0 * (eps - fa) / da < 0.5 * w:
            w = 0.0
    return a0 + min(w, b0 - a0)


@njit(nogil=True, cache=True, error_model="numpy")
def first_zero(c, mu, pw, sgn, a0, b0, h, tol, touch):
    """First zero of ``sgn g`` in ``(a0, b0]``, searched on sub-intervals of width about ``h``.

    A first pass walks the grid with the exponentials updated by their step factors
    and one bound ``M2`` for all of the interval (the rounding of the updates, ``8 i``
    units in the last place after ``i`` steps, is added to ``eps``); an interval it
    cannot exclude is refined with its own bounds.

    Parameters
    ----------
    c, mu : complex ndarray (K,)
        Coefficients and exponents [1/s] of the terms.
    pw : int ndarray (K,)
        Powers of ``tau`` of the terms.
    sgn : float
        +1 or -1: the function searched is ``sgn g``, which is not negative at ``a0``
        (up to rounding).
    a0, b0, h, tol : float, [s]
        Search interval, width of its first subdivision and the resolution in time.
    touch : bool
        Also report touches (a local minimum of ``sgn g`` at zero within rounding,
        strictly after ``a0``); otherwise only crossings to below zero.

    Returns
    -------
    tau : float, [s]
        The zero, or -1.0 when the interval provably holds none.
    after : float, [s]
        A time after which the next zero must be looked for (the end of the interval
        that isolates ``tau``).
    kind : int
        1 crossing, 2 touch, 0 none.
    """
    a = _start(c, mu, pw, sgn, a0, b0, h)
    if a >= b0:
        return -1.0, -1.0, 0
    fa = sgn * value(c, mu, pw, a)[0]
    m2, m3, s = bounds(c, mu, pw, a, b0)
    steps = int(np.ceil((b0 - a) / h))
    hh = (b0 - a) / steps
    cut = m2 * hh * hh / 8.0
    K = c.size
    e = np.empty(K, dtype=np.complex128)
    step = np.empty(K, dtype=np.complex128)
    for k in range(K):
        e[k] = c[k] * np.exp(mu[k] * a)
        step[k] = np.exp(mu[k] * hh)
    ulp = np.finfo(np.float64).eps
    for i in range(steps):
        x = a + i * hh
        y = b0 if i == steps - 1 else x + hh
        fy = 0.0
        for k in range(K):
            e[k] *= step[k]
            fy += e[k].real * y ** pw[k] if pw[k] > 0 else e[k].real
        fy *= sgn
        if min(fa, fy) - cut > (REL_EPS + 8.0 * (i + 1) * ulp) * s:
            fa = fy
            continue
        tau, after, kind = _refine(c, mu, pw, sgn, x, y, a0, tol, touch)
        if kind:
            return tau, after, kind
        fa = fy
    return -1.0, -1.0, 0


@njit(nogil=True, cache=True, error_model="numpy")
def crossings(c, mu, pw, a0, b0, h, tol, out):
    """All sign changes of ``g`` in ``(a0, b0]`` into ``out`` (in time order); returns their number.

    Touches (zeros without a sign change) are not crossings. At most ``out.size`` are
    stored.
    """
    n = 0
    a = a0
    while n < out.size:
        f, d, _ = value(c, mu, pw, a)
        eps = REL_EPS * bounds(c, mu, pw, a, a)[2]
        sgn = 1.0 if (f > eps or (f >= -eps and d >= 0)) else -1.0
        t, after, kind = first_zero(c, mu, pw, sgn, a, b0, h, tol, False)
        if kind == 0:
            break
        out[n] = t
        n += 1
        a = after
    return n


@njit(nogil=True, cache=True, error_model="numpy")
def segment(x, Ec, Mza, mu, pw, t0, H, K, rtol, section, cross, buf, start, code):
    """One segment call of the exact backend: guard zeros, section crossings and the samples.

    Parameters
    ----------
    x : float ndarray (N,)
        The start state.
    Ec : complex ndarray (T, 3 + N, N + 1)
        Per term ``E_k`` on the augmented state ``(x, 1)``: rows 0 and 1 the two guards,
        row 2 the Poincare section variable, rows ``3 + j`` the states (their term
        coefficients are ``Ec @ (x, 1)``).
    Mza : float ndarray (N + 1, nz)
        Consistent algebraic unknowns ``z = (x, 1) @ Mza``.
    mu, pw : ndarray (T,)
        Exponents [1/s] and powers of the terms.
    t0, H : float, [s]
        Start time and horizon; the output grid is ``t0 + H k / K``, k = 1..K.
    rtol : float
        Resolution of the zeros relative to the time, ``t0 + H`` (at least ``rtol H / K``).
    section : int
        Index of the section variable in the state (set to exactly 0 at its crossings).
    cross : float ndarray
        Work space for the section crossings (at most ``cross.size`` are kept).
    buf : float ndarray (rows, 1 + N + nzmax + 1)
        The run's trace; rows ``start`` on (at least ``K + cross.size + 1`` of them) are
        filled per sample with the time, the state, the algebraic unknowns (padded with
        zeros to ``nzmax``) and the mode ``code``.
    start : int
        First row written.
    code : float
        The mode code stored in the last column.

    Returns
    -------
    count : int
        Samples written (the guard zero, if any, last).
    row : int
        The guard whose zero ends the segment (first in time), -1 if none in ``(0, H]``.
    """
    T, N = Ec.shape[0], Ec.shape[2] - 1
    nz = Mza.shape[1]
    nzmax = buf.shape[1] - N - 2
    C = np.zeros((3, T), dtype=np.complex128)
    U = np.zeros((T, N), dtype=np.complex128)
    for k in range(T):
        for r in range(3 + N):
            acc = Ec[k, r, N]
            for q in range(N):
                acc += Ec[k, r, q] * x[q]
            if r < 3:
                C[r, k] = acc
            else:
                U[k, r - 3] = acc
    h = H / K
    tol = rtol * max(t0 + H, h)
    row = -1
    end = H
    for r in range(2):  # the second guard is searched only up to the first one's zero
        t, _, kind = first_zero(C[r], mu, pw, 1.0, 0.0, end, h, tol, True)
        if kind:
            row, end = r, t
    m = crossings(C[2], mu, pw, 0.0, end, h, tol, cross)
    # the sample times after t0: the grid, the section crossings (flag 1) and the guard zero (flag 2)
    tau = np.empty(K + m + 1)
    flag = np.zeros(K + m + 1, dtype=np.int8)
    n = 0
    j = 0
    for k in range(1, K + 1):
        g = h * k
        if row >= 0 and g >= end:
            break
        while j < m and cross[j] < g and (row < 0 or cross[j] < end):
            tau[n] = cross[j]
            flag[n] = 1
            n += 1
            j += 1
        tau[n] = g
        n += 1
    while j < m and (row < 0 or cross[j] < end):
        tau[n] = cross[j]
        flag[n] = 1
        n += 1
        j += 1
    if row >= 0:
        tau[n] = end
        flag[n] = 2
        n += 1
    # the states: on the grid with the exponentials advanced by their step factors (re-anchored
    # every 32 steps: the rounding of the products stays below 1e-14 relative), elsewhere directly
    cur = np.empty(T, dtype=np.complex128)
    step = np.empty(T, dtype=np.complex128)
    for k in range(T):
        cur[k] = 1.0
        step[k] = np.exp(mu[k] * h)
    g = 0
    for i in range(n):
        t = tau[i]
        direct = flag[i] != 0
        if not direct:
            g += 1
            for k in range(T):
                cur[k] = np.exp(mu[k] * (g * h)) if g % 32 == 0 else cur[k] * step[k]
        out = buf[start + i]
        out[0] = t0 + t
        for j in range(N):
            out[1 + j] = 0.0
        for k in range(T):
            e = np.exp(mu[k] * t) if direct else cur[k]
            if pw[k] > 0:
                e *= t ** pw[k]
            er, ei = e.real, e.imag
            for j in range(N):
                out[1 + j] += U[k, j].real * er - U[k, j].imag * ei
        if flag[i] == 1:
            out[1 + section] = 0.0
        for j in range(nz):
            acc = Mza[N, j]
            for q in range(N):
                acc += out[1 + q] * Mza[q, j]
            out[1 + N + j] = acc
        for j in range(nz, nzmax):
            out[1 + N + j] = 0.0
        out[N + 1 + nzmax] = code
    return n, row


#: outcomes of :func:`chain`
DONE, PENDING, CALLS, ROOM, BUDGET = 0, 1, 2, 3, 4


@njit(nogil=True, cache=True, error_model="numpy")
def chain(m, t, H, seg_start, t_end, h_out, H_max, H_pred, ready, Ec, Mza, nz, nt, mu, pw, R, r0,
          det_ok, mu_s, rtol, section, cross, buf, size, max_calls, max_switches, max_steps, switches):
    """Segments of the exact backend one after the other, with the driver's decisions (:mod:`._law`).

    From the last sample of ``buf`` (row ``size - 1``, in mode ``m``), calls
    :func:`segment` over the horizons of :func:`._law.grid`, enters at each guard zero
    the mode of :func:`._law.next_mode` (writing its first sample: the same state with
    that mode's algebraic unknowns) and updates the horizons by
    :func:`._law.horizon_after`, as :class:`._hybrid.HybridRun` does. It returns to the
    driver, which decides there itself, at a guard zero whose next mode is not
    consistent, fails the determinant condition (``det_ok``), has no table yet
    (``ready``) or would exceed ``max_switches``.

    Parameters
    ----------
    m : int
        Current mode number (:data:`._law.MODE_INDEX`, codes :data:`._law.MODE_CODE`).
    t, H, seg_start : float, [s]
        Current time, horizon of the next call and start of the current segment.
    t_end, h_out, H_max : float, [s]
        End time, output spacing and the longest call.
    H_pred : float ndarray (2,), [s]
        Predicted first horizon of a slip and of a stick segment (updated in place).
    ready : bool ndarray (6,)
        Modes whose tables are filled.
    Ec, Mza, mu, pw : ndarray
        Per mode the arguments of :func:`segment`, ``Ec[m, :nt[m]]``, ``Mza[m]``,
        ``mu[m, :nt[m]]``, ``pw[m, :nt[m]]`` (``Mza`` padded with a column of zero
        algebraic unknowns: F_f in slip).
    nz, nt : int ndarray (6,)
        The algebraic unknowns (n + 1 in slip, n + 2 in stick) and the terms of each mode.
    R, r0 : float ndarray (6, N), (6,)
        The values of :func:`._law.stick_law` at zero sliding velocity, ``R x + r0``.
    det_ok : bool ndarray (2,)
        Slip+ and slip- have accelerations determined by the state.
    mu_s, rtol : float
        Static friction coefficient; time resolution of the zeros (see :func:`segment`).
    section : int
        Index of the Poincare section variable in the state.
    cross : float ndarray
        Work space of :func:`segment`.
    buf : float ndarray
        The run's trace (see :func:`segment`); rows ``size`` on are written.
    size : int
        Rows of ``buf`` in use.
    max_calls, max_switches, max_steps : int
        Segment calls, mode switches and output intervals allowed in this call.
    switches : float ndarray (max_switches, 5)
        Filled per mode switch: time [s], mode left, mode entered, guard row and the
        row of ``buf`` of the guard zero.

    Returns
    -------
    status : int
        :data:`DONE` (``t_end`` reached), :data:`PENDING` (a guard zero at the last
        sample for the driver to decide), :data:`CALLS` (``max_calls`` made),
        :data:`ROOM` (``buf`` too short for the next call) or :data:`BUDGET` (more
        than ``max_steps`` output intervals).
    m, t, H, seg_start, size : as the arguments, at the return
    n_switches, steps : int
        Mode switches recorded, output intervals searched.
    row : int
        The pending guard (-1 unless ``PENDING``).
    t_prev : float, [s]
        Start of the last call.
    """
    N = Ec.shape[3] - 1
    nzmax = buf.shape[1] - N - 2
    n_sw = 0
    steps = 0
    t_prev = t
    v = np.empty(6)
    for _ in range(max_calls):
        if not t < t_end * (1 - 1e-15):
            return DONE, m, t, H, seg_start, size, n_sw, steps, -1, t_prev
        H, K = law.grid(H, t, t_end, H_max, h_out)
        if size + K + cross.size + 2 > buf.shape[0]:
            return ROOM, m, t, H, seg_start, size, n_sw, steps, -1, t_prev
        k = nt[m]
        count, row = segment(buf[size - 1, 1:N + 1], Ec[m, :k], Mza[m], mu[m, :k], pw[m, :k], t, H, K, rtol,
                             section, cross, buf, size, law.MODE_CODE[m])
        size += count
        steps += K
        t_prev = t
        t = buf[size - 1, 0]
        if row < 0:
            H = 2 * H
        else:
            x = buf[size - 1, 1:N + 1]
            for i in range(6):
                acc = r0[i]
                for j in range(N):
                    acc += R[i, j] * x[j]
                v[i] = acc
            new = law.next_mode(m, row, v, mu_s)
            if new < 0 or not ready[new] or (new < 4 and not det_ok[new // 2]):
                return PENDING, m, t, H, seg_start, size, n_sw, steps, row, t_prev
            switched = new != m
            H_new = law.horizon_after(H, t, t_prev, seg_start, switched, h_out)
            if switched:
                if n_sw == max_switches:
                    return PENDING, m, t, H, seg_start, size, n_sw, steps, row, t_prev
                switches[n_sw, 0] = t
                switches[n_sw, 1] = m
                switches[n_sw, 2] = new
                switches[n_sw, 3] = row
                switches[n_sw, 4] = size - 1
                n_sw += 1
                H_pred[1 if m >= 4 else 0] = H_new
                seg_start = t
                m = new
                out = buf[size]
                out[0] = t
                for j in range(N):
                    out[1 + j] = x[j]
                for j in range(nz[m]):
                    acc = Mza[m, N, j]
                    for q in range(N):
                        acc += x[q] * Mza[m, q, j]
                    out[1 + N + j] = acc
                for j in range(nz[m], nzmax):
                    out[1 + N + j] = 0.0
                out[N + 1 + nzmax] = law.MODE_CODE[m]
                size += 1
                H = H_pred[1 if m >= 4 else 0]
            else:
                H = H_new
        if steps > max_steps:
            return BUDGET, m, t, H, seg_start, size, n_sw, steps, -1, t_prev
    return CALLS, m, t, H, seg_start, size, n_sw, steps, -1, t_prev
