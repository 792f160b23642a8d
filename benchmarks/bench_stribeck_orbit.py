"""One periodic orbit of a Stribeck drive against its 4 s brute-force run, ratio measured in the same run.

The drive of study ``fig_stribeck_stick_slip`` (mu(v) with mu_s = 1.3 mu, v_s = 1e-2 m/s,
mu_v = 0.05 s/m; kc = 1e5 N/m, Omega = 4 rad/s: a slip+/stick/slip+ cycle at 43 Hz). Its
slip modes are not affine, so both run on IDAS: :func:`leadscrew.orbits.periodic_orbit`
(its 1 s simulated start at rtol 1e-8, Newton on pieces with IDAS forward sensitivities
at rtol 1e-12, the checking re-run at rtol 1e-12) against
:func:`leadscrew.simulation.simulate` over 4 s (rtol 1e-8, the brute-force answer of the
chapter's Sect. 7.4), timed by :func:`benchmarks.bench_orbits.orbit_against_run` (the
orbit's sensitivity integrators are built per call).
"""

from __future__ import annotations

from benchmarks.bench_orbits import orbit_against_run
from leadscrew import Drive, get_model

MU = 0.218
STRIBECK = dict(mu=MU, mu_s=1.3 * MU, v_s=1e-2, mu_v=0.05, kc=1e5, Omega=4.0)


def run(repeats: int = 5) -> dict:
    """The orbit (start included) against the 4 s IDAS run of the same drive."""
    orbit, to, brute, tb = orbit_against_run(get_model("threads", Drive(**STRIBECK)), "idas", repeats)
    return {"orbit_s": round(to, 4), "brute_force_4s_run_s": round(tb, 4), "ratio": round(tb / to, 2),
            "engine": orbit.parameters["engine"], "residual": orbit.residual, "success": orbit.success,
            "period_s": orbit.period_s, "multipliers": [[z.real, z.imag] for z in orbit.multipliers[:2]],
            "brute_force_backend": brute.backend, "brute_force_success": brute.success}
