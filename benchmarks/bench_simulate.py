"""Fig. 7.10 run (m = 1, c = 4e-4, cc = 1e2, kc = 5e5, 4 s): the exact and IDAS backends against solve_ivp.

Baseline: ``scipy.integrate.solve_ivp`` with DOP853 at the same tolerances (rtol, atol),
restarted at every mode switch (located by its terminal event functions), with the
fastest right-hand side we can give it: the exact affine ``x' = A x + b`` of each mode
(the modes are linear in deviation coordinates), the same maps the hybrid simulator
uses for its guards; its Poincare points are located by a non-terminal event on the section y1' = 0.

Accuracy: the two-sided Poincare points of the kept window (t >= 2 s) of each method
against a reference run of the IDAS backend at rtol = 1e-11, atol = 1e-13 (the two
methods agree with each other to ~1e-8 rad there). Times are the best of ``repeats``
alternating runs in this process (the machine may be shared); "equal accuracy" means
both Poincare errors <= 1e-4 rad at the same tolerance pair.

``exact`` (the issue-13 targets): the exact backend against the IDAS backend at rtol 1e-8,
atol 1e-10 and against DOP853 at rtol 1e-8, best of ``repeats`` rounds in which the three
alternate (each timed right after an untimed run of its own), with the Poincare errors of
exact and IDAS against the reference.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from leadscrew import Drive, get_model
from leadscrew.simulation import simulate
from leadscrew.simulation._dae import VelocitySlip, get_system

CASE = dict(m=1.0, c=4e-4, cc=1e2, kc=5e5)
T_END, DISCARD = 4.0, 2.0
#: the issue's accuracy criterion on the Poincare points [rad]
POINCARE_TOL = 1e-4
#: the common tolerance pairs (rtol, atol) compared
TOLERANCES = ((1e-3, 1e-5), (3e-4, 3e-6), (1e-4, 1e-6), (1e-5, 1e-7), (1e-6, 1e-8), (1e-8, 1e-10))


class Dop853Run:
    """Stick-slip run of the threads model (book friction) with DOP853, restarted at events.

    The mode maps are built once (``__init__``, not timed); :meth:`run` integrates. The
    slip right-hand sides are the affine ``A x + b`` with constant friction, and with a
    velocity-dependent mu(v) the simulator's own NumPy slip rate (``_dae.VelocitySlip``);
    the stick law holds up to the drive's ``mu_s``.

    Parameters
    ----------
    model : LeadScrewModel
        The threads model of a single drive.
    t_end, discard : float, [s]
        End of the run and start of the window of Poincare points.
    """

    def __init__(self, model, t_end: float = T_END, discard: float = DISCARD) -> None:
        system = get_system(model, "book", 1e-8, 1e-10)
        n = self.n = system.n
        self.t_end, self.discard = t_end, discard
        self.mu_s = system.mu_s
        self.slip = {s: _slip_rate(system, s) for s in (1.0, -1.0)}
        A, b = system.rate_map("stick", 0.0)
        self.stick = lambda t, y: A @ y + b
        Mz, cz = system.affine_z("stick", 0.0)
        self.cN, self.cF, self.N0, self.F0 = Mz[n], Mz[n + 1], float(cz[n]), float(cz[n + 1])
        self.Omega = float(model.drive.Omega)

    def run(self, rtol: float, atol: float) -> tuple[np.ndarray, int]:
        """Poincare points y1 at y1' = 0 (t >= DISCARD) and the number of mode switches."""
        n, mu, Omega, cN, cF, N0, F0 = self.n, self.mu_s, self.Omega, self.cN, self.cF, self.N0, self.F0
        x0 = np.zeros(2 * n)
        x0[n] = -Omega / 2
        t, mode, n_events, points = 0.0, 1.0, 0, []
        t_end, discard = self.t_end, self.discard

        def omega(t, y):
            return Omega + y[n]

        def stick_hi(t, y):
            return mu * (cN @ y + N0) - (cF @ y + F0)

        def stick_lo(t, y):
            return mu * (cN @ y + N0) + (cF @ y + F0)

        def section(t, y):
            return y[n]

        for f in (omega, stick_hi, stick_lo):
            f.terminal, f.direction = True, -1
        while t < t_end:
            if mode == 0:
                rhs, events = self.stick, (stick_hi, stick_lo)
            else:
                rhs, events = self.slip[mode], (omega, section)
            sol = solve_ivp(rhs, (t, t_end), x0, method="DOP853", rtol=rtol, atol=atol, events=events)
            if mode != 0:
                keep = sol.t_events[1] >= discard
                points.append(np.reshape(sol.y_events[1], (-1, 2 * n))[keep, 0])
            if sol.status != 1:
                break
            i = (0 if sol.t_events[0].size else 1) if mode == 0 else 0  # the terminal event that fired
            t, x0 = float(sol.t_events[i][0]), sol.y_events[i][0].copy()
            n_events += 1
            if mode == 0:
                x0[n] = -Omega
                mode = 1.0 if i == 0 else -1.0
            else:
                N, Ff = cN @ x0 + N0, cF @ x0 + F0
                x0[n] = -Omega
                mode = 0.0 if abs(Ff) <= mu * abs(N) else -mode
        return np.concatenate(points), n_events


def _slip_rate(system, sigma: float):
    """``f(t, y)``, the state rate of slip mode ``sigma`` for solve_ivp."""
    if system.velocity_dependent:
        rate = VelocitySlip(system, sigma, np.eye(2)).rate
        return lambda t, y: rate(y)
    A, b = system.rate_map("slip", sigma)
    return lambda t, y: A @ y + b


def _error(p, ref) -> float:
    return float(np.max(np.abs(p - ref))) if p.size == ref.size else float("inf")


def _timed(fn, *args):
    """(result, wall time [s], CPU time [s]) of one call."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args)
    return out, time.perf_counter() - t0, time.process_time() - c0


def _hybrid(model, rtol: float, atol: float, backend: str = "idas", t_end: float = T_END,
            discard: float = DISCARD):
    """A stick-slip run and its Poincare points (both timed: DOP853 locates its points while running)."""
    res = simulate(model, t_end=t_end, rtol=rtol, atol=atol, backend=backend)
    return res, res.poincare(discard)


def _exact_targets(model, ref: np.ndarray, dop: Dop853Run, repeats: int) -> dict:
    """Exact against IDAS (rtol 1e-8, atol 1e-10) and DOP853 (rtol 1e-8): best wall times and ratios."""
    rtol, atol = 1e-8, 1e-10
    simulate(model, t_end=0.1, rtol=rtol, atol=atol, backend="exact")  # load the compiled kernels
    best = {"exact": np.inf, "idas": np.inf, "dop853": np.inf}
    for _ in range(repeats):
        # each method is timed warm, right after an untimed run of its own: a run that follows another
        # method's finds the caches filled with that method's data (the exact run, 30 times shorter than
        # the IDAS one it follows, measured 10-15 % slower that way)
        _hybrid(model, rtol, atol, "exact")
        (res_e, p_e), w, _ = _timed(_hybrid, model, rtol, atol, "exact")
        best["exact"] = min(best["exact"], w)
        _hybrid(model, rtol, atol, "idas")
        (res_i, p_i), w, _ = _timed(_hybrid, model, rtol, atol, "idas")
        best["idas"] = min(best["idas"], w)
        dop.run(rtol, atol)
        (p_d, _), w, _ = _timed(dop.run, rtol, atol)
        best["dop853"] = min(best["dop853"], w)
    return {
        "exact_s": round(best["exact"], 4), "idas_s": round(best["idas"], 4),
        "dop853_s": round(best["dop853"], 4),
        "speedup_vs_idas": round(best["idas"] / best["exact"], 1),
        "speedup_vs_dop853": round(best["dop853"] / best["exact"], 1),
        "target_speedup_vs_idas": 30, "target_speedup_vs_dop853": 50,
        "exact_poincare_error_rad": _error(p_e, ref), "idas_poincare_error_rad": _error(p_i, ref),
        "exact_events": len(res_e.events), "idas_events": len(res_i.events),
        "exact_run_wall_s": round(res_e.wall_s, 4),  # the driver alone, without building the result
    }


def _setup():
    """The Fig. 7.10 model, the IDAS reference Poincare points and the DOP853 baseline (not timed)."""
    model = get_model("threads", Drive(**CASE))
    ref = simulate(model, t_end=T_END, rtol=1e-11, atol=1e-13, backend="idas").poincare(DISCARD)
    return model, ref, Dop853Run(model)


def exact(repeats: int = 3) -> dict:
    """The issue-13 targets alone (``python -m benchmarks simulate:exact``)."""
    return _exact_targets(*_setup(), repeats)


def run(repeats: int = 3) -> dict:
    model, ref, dop = _setup()
    out = {"case": CASE, "t_end_s": T_END, "discard_s": DISCARD,
           "reference": "idas, rtol 1e-11, atol 1e-13", "reference_poincare_points": int(ref.size),
           "poincare_tolerance_rad": POINCARE_TOL}
    out["exact"] = _exact_targets(model, ref, dop, repeats)
    out.update(idas_against_dop853(model, dop, ref, repeats))
    return out


def idas_against_dop853(model, dop: Dop853Run, ref: np.ndarray, repeats: int) -> dict:
    """The IDAS backend against DOP853 at each pair of :data:`TOLERANCES` (best of ``repeats``).

    Parameters
    ----------
    model : LeadScrewModel
        The model run by both.
    dop : Dop853Run
        The DOP853 run of the same model (its ``t_end`` and ``discard`` are used for both).
    ref : ndarray
        Reference Poincare points [rad].
    repeats : int
        Alternating rounds; the best wall and CPU times [s] are kept.

    Returns
    -------
    dict
        ``runs`` (per tolerance pair: times, ratios, Poincare errors, whether both meet
        :data:`POINCARE_TOL`) and, at the loosest pair where both do, ``comparison_at``,
        ``hybrid_s``, ``dop853_s`` and ``speedup`` (DOP853 time over IDAS time).
    """
    rows, out = {}, {}
    for rtol, atol in TOLERANCES:
        simulate(model, t_end=0.1, rtol=rtol, atol=atol)  # build and cache the integrators (not timed)
        hyb_wall = hyb_cpu = dop_wall = dop_cpu = float("inf")
        for _ in range(repeats):  # alternate the two methods so that both see the same machine load
            (res, p_hyb), w, c = _timed(_hybrid, model, rtol, atol, "idas", dop.t_end, dop.discard)
            hyb_wall, hyb_cpu = min(hyb_wall, w), min(hyb_cpu, c)
            (p_dop, n_dop), w, c = _timed(dop.run, rtol, atol)
            dop_wall, dop_cpu = min(dop_wall, w), min(dop_cpu, c)
        e_hyb, e_dop = _error(p_hyb, ref), _error(p_dop, ref)
        rows[f"rtol={rtol:g},atol={atol:g}"] = {
            "hybrid_idas_s": round(hyb_wall, 4), "dop853_s": round(dop_wall, 4),
            "speedup": round(dop_wall / hyb_wall, 2),
            "hybrid_cpu_s": round(hyb_cpu, 4), "dop853_cpu_s": round(dop_cpu, 4),
            "speedup_cpu": round(dop_cpu / hyb_cpu, 2),
            "hybrid_poincare_error_rad": e_hyb, "dop853_poincare_error_rad": e_dop,
            "equal_accuracy": bool(e_hyb <= POINCARE_TOL and e_dop <= POINCARE_TOL),
            "hybrid_events": len(res.events), "dop853_events": n_dop,
            "hybrid_steps": res.stats["steps"], "hybrid_integrator_calls": res.stats["integrator_calls"],
        }
    out["runs"] = rows
    ok = [k for k, r in rows.items() if r["equal_accuracy"]]
    if ok:  # the loosest common tolerance at which both meet the criterion
        best = rows[ok[0]]
        out["comparison_at"] = ok[0]
        out.update(hybrid_s=best["hybrid_idas_s"], dop853_s=best["dop853_s"], speedup=best["speedup"])
    return out
