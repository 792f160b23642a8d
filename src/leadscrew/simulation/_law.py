"""The hybrid driver's decisions as compiled functions: the one implementation of each.

Internal module. :class:`._hybrid.HybridRun` calls these from Python (on every
backend) and the exact backend's compiled chain of segments
(:func:`._guards.chain`) calls the same functions, so a run takes the same decisions
whichever loop executes them: the stick law at zero sliding velocity
(:func:`stick_law`), the mode entered at a guard zero (:func:`next_mode`), the output
grid of a segment call (:func:`grid`) and the horizons (:func:`horizon_after`).

Modes are numbered as in the exact backend's tables (:data:`MODE_INDEX`): slip+ with
``sgn N`` = +1, -1, slip- with +1, -1, stick with +1, -1.
"""

from __future__ import annotations

from numba import njit

__all__: list[str] = []

#: (kind, sigma, sN) of each mode number
MODE_INDEX = (("slip", 1.0, 1.0), ("slip", 1.0, -1.0), ("slip", -1.0, 1.0), ("slip", -1.0, -1.0),
              ("stick", 0.0, 1.0), ("stick", 0.0, -1.0))
#: the code stored per sample (sigma, 0 when stuck) of each mode number
MODE_CODE = (1.0, 1.0, -1.0, -1.0, 0.0, 0.0)

#: outcomes of :func:`stick_law`: a mode, or why none is consistent
STICK, SLIP_PLUS, SLIP_MINUS = 0, 1, 2
PARADOX, NO_MODE, NO_SLIP_IN_DIRECTION, BOTH_DIRECTIONS = -1, -2, -3, -4

#: horizon of a segment's first call as a multiple of the duration of the last segment in that mode
HORIZON = 1.1


@njit(nogil=True, cache=True)
def stick_law(Np, wdp, Nm, wdm, N, Ff, mu_s, exit_dir):
    """The mode at zero sliding velocity, from the consistent values of the three modes there.

    Parameters
    ----------
    Np, wdp, Nm, wdm : float
        Normal force [N] and sliding acceleration of slip+ and of slip-.
    N, Ff : float, [N]
        Normal force and the friction force ``F_f*`` that holds stick.
    mu_s : float
        Static friction coefficient.
    exit_dir : float
        0 at a stop (stick while ``|F_f*| <= mu_s |N|``); +1 or -1 when leaving stick
        in that direction (the stick test is skipped).

    Returns
    -------
    int
        :data:`STICK`, :data:`SLIP_PLUS`, :data:`SLIP_MINUS`, or a negative code:
        :data:`PARADOX` (both slip directions consistent), :data:`NO_MODE`,
        :data:`NO_SLIP_IN_DIRECTION` or :data:`BOTH_DIRECTIONS` (at the end of stick).
    """
    # per slip mode sigma: the sliding direction sigma sgn N and the acceleration away from rest
    dp = 1.0 if Np >= 0 else -1.0
    dm = -1.0 if Nm >= 0 else 1.0
    ap = dp * wdp
    am = dm * wdm
    tol = 1e-9 * (max(abs(wdp), abs(wdm)) + 1e-300)
    cp, cm = ap > -tol, am > -tol  # consistent
    sp, sm = ap > tol, am > tol  # strictly accelerating away
    if exit_dir == 0.0:
        if sp and sm:
            return PARADOX
        if abs(Ff) <= mu_s * abs(N):
            return STICK
        if not (cp or cm):
            return NO_MODE
        plus = cp if cp != cm else sp
        return SLIP_PLUS if plus else SLIP_MINUS
    chosen_p = cp and dp == exit_dir
    chosen_m = cm and dm == exit_dir
    if not (chosen_p or chosen_m):
        return NO_SLIP_IN_DIRECTION
    if (sp and dp != exit_dir) or (sm and dm != exit_dir):
        return BOTH_DIRECTIONS
    return SLIP_PLUS if chosen_p else SLIP_MINUS


@njit(nogil=True, cache=True)
def slip_index(sigma, N):
    """Number of slip mode ``sigma`` with the sign of its consistent normal force ``N``."""
    return (0 if sigma > 0 else 2) + (1 if N < 0 else 0)


@njit(nogil=True, cache=True)
def next_mode(m, row, v, mu_s):
    """The mode entered where guard ``row`` of mode ``m`` fires, with the rest values ``v`` there.

    ``v`` (6,): the arguments ``Np, wdp, Nm, wdm, N, Ff`` of :func:`stick_law` (only
    read where the sliding velocity is zero). Returns the mode number, or the
    negative :func:`stick_law` code when no mode is consistent. The slip modes'
    determinant condition is not tested here.
    """
    if m < 4 and row == 1:  # the contact force changes sign: sigma flips with it
        sigma = -1.0 if m < 2 else 1.0
        return slip_index(sigma, -1.0 if m % 2 == 0 else 1.0)  # and so does sgn N
    exit_dir = 0.0 if m < 4 else (1.0 if row == 0 else -1.0)
    out = stick_law(v[0], v[1], v[2], v[3], v[4], v[5], mu_s, exit_dir)
    if out == STICK:
        return 5 if v[4] < 0 else 4
    if out == SLIP_PLUS:
        return slip_index(1.0, v[0])
    if out == SLIP_MINUS:
        return slip_index(-1.0, v[2])
    return out


@njit(nogil=True, cache=True)
def grid(H, t, t_end, H_max, h_out):
    """``(H, K)``: the horizon [s] of a segment call, cut to ``t_end`` and ``H_max``, and its output
    intervals (the least ``8 * 2^j`` with ``H / K <= h_out``)."""
    H = min(H, t_end - t, H_max)
    K = 8
    while H > K * h_out:
        K *= 2
    return H, K


@njit(nogil=True, cache=True)
def horizon_after(H, t, t_prev, seg_start, switched, h_out):
    """Horizon after a guard zero at ``t`` that ended a call started at ``t_prev``.

    ``switched``: the mode changed; then the result is the prediction for the next
    segment of the mode left, ``HORIZON`` times its duration since ``seg_start``;
    otherwise what is left of the call's horizon. At least ``8 h_out`` [s].
    """
    if switched:
        return max(HORIZON * (t - seg_start), 8 * h_out)
    return max(H - (t - t_prev), 8 * h_out)
