"""The Fig. 7.9 sweep (100 values of kc, 4 s simulated each) on one worker and on two.

Target (issue 5): at most 30 s on the 2-core machine, and a speed-up of at least 1.8 from
one worker to two, measured in the same run. One worker runs in this process (no pool
overhead, the fairest baseline); two workers are spawned processes, so their start-up
(importing CasADi, building the integrators) counts against the speed-up.
"""

from __future__ import annotations

import tempfile
import time

import numpy as np

from leadscrew import Drive, get_model
from leadscrew.bifurcation import bifurcation

N_VALUES = 100


def _timed(workers: int) -> tuple[float, object]:
    model = get_model("threads", Drive(m=1.0, c=4e-4, cc=1e2))
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = bifurcation(model, "kc", np.geomspace(1e4, 1e6, N_VALUES), t_end=4.0, discard=2.0,
                          out_dir=tmp, workers=workers, progress=False)
        return time.perf_counter() - t0, res


def run() -> dict:
    t1, r1 = _timed(1)
    t2, r2 = _timed(2)
    same = all(np.array_equal(a, b) for a, b in zip(r1.poincare, r2.poincare, strict=True)) and \
        np.array_equal(r1.dominant_frequency_hz, r2.dominant_frequency_hz, equal_nan=True)
    return {
        "n_values": N_VALUES,
        "one_worker_s": round(t1, 2),
        "two_workers_s": round(t2, 2),
        "speedup": round(t1 / t2, 3),
        "target_two_workers_s": 30.0,
        "target_speedup": 1.8,
        "failed_points": len(r2.failed),
        "identical_results": bool(same),
    }
