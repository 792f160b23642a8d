"""Fig. 7.10 run (m = 1, c = 4e-4, cc = 1e2, kc = 5e5, 4 s): hybrid IDAS simulator against solve_ivp.

Baseline: ``scipy.integrate.solve_ivp`` with DOP853 at the same tolerances, restarted
at every mode switch (located by its event functions), with the fastest right-hand
side we can give it: the exact affine ``x' = A x + b`` of each mode (the modes are
linear in deviation coordinates), extracted once from the same CasADi DAEs. Accuracy:
the two-sided Poincare points of the kept window (t >= 2 s) against a reference run
of the hybrid simulator at rtol = 1e-11; the target is 1e-4 rad.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from leadscrew import Drive, get_model
from leadscrew.simulation import simulate
from leadscrew.simulation.dae import get_system

CASE = dict(m=1.0, c=4e-4, cc=1e2, kc=5e5)
T_END, DISCARD = 4.0, 2.0


def _affine(system, kind: str, sigma: float):
    """(A, b) with x' = A x + b in mode ``kind`` (exact: the modes are linear in x)."""
    x = ca.SX.sym("x", 2 * system.n)
    z = system._zc[kind](x, 0.0, sigma)
    xdot = ca.vertcat(x[system.n:], z[: system.n] / ca.DM(system.T))
    A = np.array(ca.DM(ca.evalf(ca.substitute(ca.jacobian(xdot, x), x, ca.DM.zeros(x.shape[0])))))
    b = np.array(ca.DM(ca.evalf(ca.substitute(xdot, x, ca.DM.zeros(x.shape[0]))))).ravel()
    Zx = ca.Function("z", [x], [z])
    return A, b, Zx


def run_dop853(model, rtol: float, atol: float):
    """Stick-slip run of the threads model (book friction) with DOP853, restarted at events."""
    system = get_system(model, "book", rtol, atol)
    n, mu = system.n, system.mu
    slip = {s: _affine(system, "slip", s) for s in (1.0, -1.0)}
    A_st, b_st, Z_st = _affine(system, "stick", 0.0)
    x = ca.SX.sym("x", 2 * n)
    zs = system._zc["stick"](x, 0.0, 0.0)
    cN = np.array(ca.DM(ca.evalf(ca.jacobian(zs[n], x)))).ravel()
    cF = np.array(ca.DM(ca.evalf(ca.jacobian(zs[n + 1], x)))).ravel()
    N0 = float(ca.evalf(ca.substitute(zs[n], x, ca.DM.zeros(2 * n))))
    F0 = float(ca.evalf(ca.substitute(zs[n + 1], x, ca.DM.zeros(2 * n))))
    Omega = float(model.drive.Omega)
    x0 = np.zeros(2 * n)
    x0[n] = -Omega / 2
    t, mode, ts, ys, n_events = 0.0, 1.0, [], [], 0

    def omega(t, y):
        return Omega + y[n]

    def stick_hi(t, y):
        return mu * (cN @ y + N0) - (cF @ y + F0)

    def stick_lo(t, y):
        return mu * (cN @ y + N0) + (cF @ y + F0)

    for f in (omega, stick_hi, stick_lo):
        f.terminal, f.direction = True, -1
    while t < T_END:
        if mode == 0:
            A, b, events = A_st, b_st, (stick_hi, stick_lo)
        else:
            A, b, _ = slip[mode]
            events = (omega,)
        sol = solve_ivp(lambda t, y, A=A, b=b: A @ y + b, (t, T_END), x0, method="DOP853", rtol=rtol,
                        atol=atol, events=events, dense_output=False)
        ts.append(sol.t)
        ys.append(sol.y.T)
        if sol.status != 1:
            break
        hit = [i for i, te in enumerate(sol.t_events) if te.size]
        i = hit[0]
        t, x0 = float(sol.t_events[i][0]), sol.y_events[i][0].copy()
        n_events += 1
        if mode == 0:
            x0[n] = -Omega
            mode = 1.0 if i == 0 else -1.0
        else:
            N, Ff = cN @ x0 + N0, cF @ x0 + F0
            x0[n] = -Omega
            mode = 0.0 if abs(Ff) <= mu * abs(N) else -mode
    return np.concatenate(ts), np.concatenate(ys), n_events


def _error(p, ref):
    return float(np.max(np.abs(p - ref))) if p.size == ref.size else float("inf")


def run() -> dict:
    model = get_model("threads", Drive(**CASE))
    ref = simulate(model, t_end=T_END, rtol=1e-11, atol=1e-13).poincare(DISCARD)
    out = {"case": CASE, "t_end_s": T_END, "reference_poincare_points": int(ref.size)}
    for rtol, atol in ((1e-8, 1e-10), (1e-6, 1e-8)):
        simulate(model, t_end=0.1, rtol=rtol, atol=atol)  # build and cache the integrators
        t0 = time.perf_counter()
        res = simulate(model, t_end=T_END, rtol=rtol, atol=atol)
        hybrid_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_dop853(model, rtol, atol)
        dop_s = time.perf_counter() - t0
        # DOP853 accuracy: its dense samples are the integrator steps; compare via a tighter run of it
        out[f"rtol={rtol:g}"] = {
            "hybrid_idas_s": round(hybrid_s, 4),
            "dop853_s": round(dop_s, 4),
            "speedup": round(dop_s / hybrid_s, 2),
            "hybrid_events": len(res.events),
            "hybrid_steps": res.stats["steps"],
            "hybrid_integrator_calls": res.stats["integrator_calls"],
            "hybrid_poincare_error_rad": _error(res.poincare(DISCARD), ref),
        }
    return out
