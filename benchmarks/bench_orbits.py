"""Periodic orbits against brute force (issue 15), ratios measured in the same run.

``orbit``: one orbit of the Fig. 7.10 drive (m = 1, c = 4e-4, cc = 100, kc = 5e5) by
:func:`leadscrew.orbits.periodic_orbit`, its 1 s simulated start included, against the
4 s brute-force run of :func:`leadscrew.simulation.simulate` with the same (exact)
backend. Both run in this process after one warm-up run (the compiled kernels loaded);
the cached systems and mode closed forms are cleared before every timing, so neither
profits from the other. Best of interleaved repeats (other load only slows a run).
Target: the orbit cheaper, with a periodicity residual below 1e-10.

``continuation``: the Fig. 7.9 family (m = 1, c = 4e-4, cc = 100) continued over kc in
its unstable range 2.18e5 .. 6.64e5 N/m (at least 100 branch points) against the
brute-force sweep of 100 values of the same range (4 s each, exact backend, 2
workers). Each in a fresh Python process (imports not counted; the two workers'
start-up is), best of three interleaved repeats. Target: continuation at least 5
times faster. A branch point costs ~2 ms in one process; timing the parts of one
continuation (2-core machine, December 2026) gave ~40 % building the drive's affine
maps and their closed forms (``simulation._dae.System`` and
``simulation._exact.ModeFlow``, new at every parameter value), ~30 % the shooting
residuals and Newton, ~12 % the checking re-run. In the fresh process the first use of
the compiled kernels (~0.13 s, Numba's registries and cache) is part of the
continuation's time, as the workers' start-up is part of the sweep's.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time

import numpy as np

from leadscrew import Drive, get_model

FIG_7_10 = dict(m=1.0, c=4e-4, cc=1e2, kc=5e5)
FIG_7_9 = dict(m=1.0, c=4e-4, cc=1e2)
RANGE = (2.18e5, 6.64e5)


def _clear() -> None:
    from leadscrew.simulation import _dae, _exact

    _dae._SYSTEMS.clear()
    _exact.mode_flow.cache_clear()


def orbit_against_run(model, backend: str, repeats: int):
    """Best wall times [s] of one orbit (1 s start included) and of the 4 s run, interleaved.

    The cached systems and mode closed forms are cleared before every timing, after one
    warm-up of each. Returns ``(orbit, orbit_s, run, run_s)`` with the last results.
    """
    from leadscrew.orbits import periodic_orbit
    from leadscrew.simulation import simulate

    periodic_orbit(model, t_end=1.0)  # warm-up: imports and compiled kernels
    simulate(model, t_end=0.05, backend=backend)
    t_orbit, t_run, res, run = [], [], None, None
    for _ in range(repeats):
        _clear()
        t0 = time.perf_counter()
        res = periodic_orbit(model, t_end=1.0)
        t_orbit.append(time.perf_counter() - t0)
        _clear()
        t0 = time.perf_counter()
        run = simulate(model, t_end=4.0, backend=backend)
        t_run.append(time.perf_counter() - t0)
    return res, min(t_orbit), run, min(t_run)


def orbit(repeats: int = 5) -> dict:
    """One orbit (start included) against the 4 s brute-force run, same process, exact backend."""
    res, to, run, tb = orbit_against_run(get_model("threads", Drive(**FIG_7_10)), "exact", repeats)
    return {"orbit_s": round(to, 4), "brute_force_4s_run_s": round(tb, 4), "ratio": round(tb / to, 2),
            "target_ratio": 1.0, "residual": res.residual, "success": res.success,
            "period_s": res.period_s, "brute_force_success": run.success}


def _continuation() -> dict:
    from leadscrew.orbits import continuation

    model = get_model("threads", Drive(**FIG_7_9))
    t0 = time.perf_counter()
    res = continuation(model, "kc", *RANGE, min_points=100)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "points": int(len(res.values)), "bifurcations": [
        {"type": b["type"], "value": b["value"]} for b in res.bifurcations], "message": res.message}


def _sweep() -> dict:
    from leadscrew.sweeps import bifurcation

    model = get_model("threads", Drive(**FIG_7_9))
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = bifurcation(model, "kc", np.linspace(*RANGE, 100), t_end=4.0, discard=2.0, out_dir=tmp,
                          workers=2, progress=False, options={"backend": "exact"})
        wall = time.perf_counter() - t0
    return {"wall_s": wall, "failed": len(res.failed)}


def _fresh(name: str) -> dict:
    code = (f"import json; from benchmarks.bench_orbits import {name}; print(json.dumps({name}()))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def continuation_vs_sweep(repeats: int = 3) -> dict:
    """Continuation of the Fig. 7.9 branch against the 100-point brute-force sweep (2 workers)."""
    cont, sweep = [], []
    for _ in range(repeats):
        cont.append(_fresh("_continuation"))
        sweep.append(_fresh("_sweep"))
    tc, ts = min(r["wall_s"] for r in cont), min(r["wall_s"] for r in sweep)
    return {"continuation_s": round(tc, 3), "points": cont[0]["points"], "sweep_two_workers_s": round(ts, 3),
            "sweep_failed": sweep[0]["failed"], "ratio": round(ts / tc, 2), "target_ratio": 5.0,
            "bifurcations": cont[0]["bifurcations"], "message": cont[0]["message"]}


def run() -> dict:
    """Both comparisons."""
    return {"orbit": orbit(), "continuation": continuation_vs_sweep()}
