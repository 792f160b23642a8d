"""Stability maps: 1000 x 1000 kc-mu (threads) and 500 x 500 kc-k1 (3-DOF) against budgets.

The baseline is the obvious per-point loop over ``control.ss(A, B, C, D).poles()``
(state-space matrices precomputed in one batch, so only the loop is timed), measured
on a random subset of the same grid in the same run and scaled to the grid size.
This machine is shared, so both sides are timed several times, in turns (a map, then
a loop sample on fresh points, and again), so that a slow spell of the machine slows
both of a pair. The speed-up is given from the best time of each side
(``speedup_vs_control_loop``), for every pair, and as the median over the pairs.
"""

from __future__ import annotations

import time

import numpy as np

from leadscrew import Drive, get_model
from leadscrew.maps import stability_map

BUDGET_S = {"threads_1000x1000": 1.0, "3dof_500x500": 5.0}
LOOP_SAMPLE = 1000
REPEATS = 7


def _loop_seconds_per_point(model, x, y, rng) -> float:
    """Seconds per point of the python-control loop on LOOP_SAMPLE random grid points."""
    import control

    (xn, xv), (yn, yv) = x, y
    i, j = rng.integers(0, yv.size, LOOP_SAMPLE), rng.integers(0, xv.size, LOOP_SAMPLE)
    batch = type(model)(model.drive.replace(**{xn: xv[j], yn: yv[i]}))
    A, B, C, D = batch._state_space()
    start = time.perf_counter()
    for k in range(LOOP_SAMPLE):
        poles = control.ss(A[k], B[k], C[k], D[k]).poles()
        _ = poles.real.max() > 0
    return (time.perf_counter() - start) / LOOP_SAMPLE


def run() -> dict:
    rng = np.random.default_rng(1)
    cases = {
        "threads_1000x1000": (get_model("threads", Drive(m=5.0)), ("kc", np.geomspace(1e4, 1e8, 1000)),
                              ("mu", np.linspace(0.0, 0.4, 1000))),
        "3dof_500x500": (get_model("3dof", Drive(m=5.0, c=3e-4)), ("kc", np.geomspace(1e5, 1e9, 500)),
                         ("k1", np.geomspace(1e5, 1e9, 500))),
    }
    out = {}
    for name, (model, x, y) in cases.items():
        stability_map(model, (x[0], x[1][:50]), (y[0], y[1][:50]))  # warm-up (imports, caches)
        walls, loops = [], []
        for _ in range(REPEATS):
            walls.append(stability_map(model, x, y).wall_s)
            loops.append(_loop_seconds_per_point(model, x, y, rng) * x[1].size * y[1].size)
        pairs = [loop / wall for loop, wall in zip(loops, walls, strict=True)]
        wall = min(walls)
        out[name] = {"wall_s": wall, "wall_s_runs": walls, "budget_s": BUDGET_S[name],
                     "within_budget": wall < BUDGET_S[name], "loop_s_estimated": min(loops),
                     "loop_s_estimated_runs": loops, "loop_sample_points": LOOP_SAMPLE,
                     "speedup_vs_control_loop": min(loops) / wall, "speedup_per_pair": pairs,
                     "speedup_median_of_pairs": float(np.median(pairs))}
    return out
