"""The Fig. 7.9 sweep (100 values of kc, 4 s simulated each) on one worker and on two.

Target (issue 5): at most 30 s on the 2-core machine, and a speed-up of at least 1.8 from
one worker to two, measured in the same run. Each timing runs in a fresh Python process
(after its imports), so that no run profits from integrators another one built. One
worker runs in that process (no pool, the fairest baseline); two workers are spawned
processes, so their start-up (importing leadscrew and CasADi) counts against the
speed-up. Other load on the two cores only slows a run, so the best of interleaved
repeats is reported.

``backends`` (issue 13): the same sweep on two workers with the exact backend against
the IDAS backend, in the same run (target: at least 10 times faster), with the share of
the exact sweep that is start-up: a fresh process's imports, and what two workers cost
before their first point (the pool's fork server importing and loading the compiled
kernels, the first small simulation) measured by a sweep of two points. Both sweeps
are also timed a second time in their process (``exact_again_s``, ``idas_again_s``: the
fork server is running, so these are the sweeps without start-up, and
``speedup_again`` their ratio), the digests of the results are shown
(they must not change with the code's speed) and the load average of the machine is
reported before and after (other load only slows a run; best of the repeats).
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from leadscrew import Drive, get_model
from leadscrew.sweeps import bifurcation

N_VALUES = 100


def _timed(workers: int, backend: str = "idas", n_values: int = N_VALUES) -> dict:
    """Run the sweep here; wall time [s], failures and a digest of the stable JSON."""
    model = get_model("threads", Drive(m=1.0, c=4e-4, cc=1e2))
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = bifurcation(model, "kc", np.geomspace(1e4, 1e6, n_values), t_end=4.0, discard=2.0,
                          out_dir=tmp, workers=workers, progress=False, options={"backend": backend})
        wall = time.perf_counter() - t0
    digest = hashlib.sha256(json.dumps(res.to_dict(), sort_keys=True).encode()).hexdigest()
    return {"wall_s": wall, "failed": len(res.failed), "digest": digest}


def _timed_fresh(workers: int, backend: str = "idas", n_values: int = N_VALUES, again: bool = False) -> dict:
    """:func:`_timed` in a fresh process (its imports timed too); ``again``: a second sweep there."""
    code = ("import json, sys, time; t0 = time.perf_counter(); "
            "from benchmarks.bench_bifurcation import _timed; imports = time.perf_counter() - t0; "
            f"r = {{**_timed({workers}, {backend!r}, {n_values}), 'imports_s': imports}}; "
            f"r['again'] = _timed({workers}, {backend!r}, {n_values}) if {again} else None; "
            "print(json.dumps(r))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def backends(repeats: int = 3) -> dict:
    """The sweep on two workers, exact against IDAS, and the start-up share of the exact one."""
    load_before = os.getloadavg()
    exact, idas, startup = [], [], []
    for _ in range(repeats):
        exact.append(_timed_fresh(2, "exact", again=True))
        idas.append(_timed_fresh(2, "idas", again=True))
        startup.append(_timed_fresh(2, "exact", 2))
    te, ti = min(r["wall_s"] for r in exact), min(r["wall_s"] for r in idas)
    ts = min(r["wall_s"] for r in startup)
    imports = min(r["imports_s"] for r in exact)
    return {
        "exact_two_workers_s": round(te, 3), "idas_two_workers_s": round(ti, 3), "speedup": round(ti / te, 2),
        "target_speedup": 10.0,
        "imports_s": round(imports, 3),
        "two_point_sweep_s": round(ts, 3),
        "startup_share_of_exact": round((imports + ts) / (imports + te), 3),
        "exact_again_s": round(min(r["again"]["wall_s"] for r in exact), 3),
        "idas_again_s": round(min(r["again"]["wall_s"] for r in idas), 3),
        "speedup_again": round(min(r["again"]["wall_s"] for r in idas)
                               / min(r["again"]["wall_s"] for r in exact), 2),
        "all_exact_s": [round(r["wall_s"], 2) for r in exact],
        "all_idas_s": [round(r["wall_s"], 2) for r in idas],
        "failed_points": {"exact": exact[0]["failed"], "idas": idas[0]["failed"]},
        "digests": {"exact": sorted({r["digest"] for r in exact} | {r["again"]["digest"] for r in exact}),
                    "idas": sorted({r["digest"] for r in idas} | {r["again"]["digest"] for r in idas})},
        "load_average_before_after": [round(load_before[0], 2), round(os.getloadavg()[0], 2)],
    }


def run(repeats: int = 2) -> dict:
    one, two = [], []
    for _ in range(repeats):
        one.append(_timed_fresh(1))
        two.append(_timed_fresh(2))
    t1, t2 = min(r["wall_s"] for r in one), min(r["wall_s"] for r in two)
    return {
        "n_values": N_VALUES,
        "one_worker_s": round(t1, 2),
        "two_workers_s": round(t2, 2),
        "speedup": round(t1 / t2, 3),
        "all_one_worker_s": [round(r["wall_s"], 2) for r in one],
        "all_two_workers_s": [round(r["wall_s"], 2) for r in two],
        "target_two_workers_s": 30.0,
        "target_speedup": 1.8,
        "failed_points": two[0]["failed"],
        "identical_results": len({r["digest"] for r in one + two}) == 1,
        "backends": backends(repeats),
    }
