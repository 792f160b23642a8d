"""Stability maps: 1000 x 1000 kc-mu (threads) and 500 x 500 kc-k1 (3-DOF) against budgets.

The baseline is the obvious per-point loop over ``control.ss(A, B, C, D).poles()``
(state-space matrices precomputed in one batch, so only the loop is timed), measured
on a random subset of the same grid in the same run and scaled to the grid size.
This machine is shared, so both sides are timed several times, in turns (a map, then
a loop sample on fresh points, and again), so that a slow spell of the machine slows
both of a pair. The speed-up is given from the best time of each side
(``speedup_vs_control_loop``), for every pair, and as the median over the pairs.

Each case is also mapped with velocity-dependent friction (:data:`SLOPE`: a Stribeck
curve at low speed, so mu'_ss < 0 everywhere, the closed forms are off and every
unstable point needs the mu'_ss = 0 reference for its mechanism), in turns with the
constant-mu map of the same size; ``slope_ratio`` is the best time with the slope over
the best time without, which must stay below :data:`SLOPE_RATIO_BUDGET`.
"""

from __future__ import annotations

import time

import numpy as np

from leadscrew import Drive, get_model
from leadscrew.maps import stability_map

BUDGET_S = {"threads_1000x1000": 1.0, "3dof_500x500": 5.0}
LOOP_SAMPLE = 1000
#: Stribeck friction at Omega = 1 rad/s (v_ss = 5.2e-3 m/s, mu'_ss ~ -3 s/m); mu_s above every mu of the axes.
SLOPE = dict(mu_s=0.45, v_s=1e-2, mu_v=0.05, Omega=1.0)
SLOPE_RATIO_BUDGET = 2.0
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
        sloped = model.with_drive(model.drive.replace(**SLOPE))
        for m in (model, sloped):  # warm-up (imports, caches)
            stability_map(m, (x[0], x[1][:50]), (y[0], y[1][:50]))
        walls, loops, slopes = [], [], []
        for _ in range(REPEATS):
            walls.append(stability_map(model, x, y).wall_s)
            slopes.append(stability_map(sloped, x, y).wall_s)
            loops.append(_loop_seconds_per_point(model, x, y, rng) * x[1].size * y[1].size)
        pairs = [loop / wall for loop, wall in zip(loops, walls, strict=True)]
        wall = min(walls)
        out[name] = {"wall_s": wall, "wall_s_runs": walls, "budget_s": BUDGET_S[name],
                     "within_budget": wall < BUDGET_S[name], "loop_s_estimated": min(loops),
                     "loop_s_estimated_runs": loops, "loop_sample_points": LOOP_SAMPLE,
                     "speedup_vs_control_loop": min(loops) / wall, "speedup_per_pair": pairs,
                     "speedup_median_of_pairs": float(np.median(pairs)),
                     "slope_wall_s": min(slopes), "slope_wall_s_runs": slopes,
                     "slope_ratio": min(slopes) / wall,
                     "slope_ratio_per_pair": [sl / w for sl, w in zip(slopes, walls, strict=True)],
                     "slope_within_budget": min(slopes) / wall < SLOPE_RATIO_BUDGET}
    return out
