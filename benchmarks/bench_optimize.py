"""Damper sizing: wall time of the 2-DOF study problem and of a 3-DOF problem tuning (c, cc, c1).

Budgets (issue 6): at most 20 s for the 2-DOF study and 60 s for the 3-DOF problem on the
development machine (2 cores). The baseline measured in the same run is one dense
worst-case scan of the box for the nominal damping, so ``*_in_scans`` are machine-independent.
The third problem is the design report's default box for the support model (mu +-30 %,
k1 within a factor 3), where no damping within the bounds gives a positive margin (status
"infeasible"); it is held to the 2-DOF budget.
"""

from __future__ import annotations

import time

from leadscrew import Drive, get_model
from leadscrew.design import UncertaintyBox, optimize_damping, worst_case

PROBLEMS = {
    "threads_study": ("threads", {}, {"c": (0.0, 1.0), "cc": (0.0, 1e5)},
                      {"mu": (0.15, 0.3), "kc": (1e5, 1e7, True)}, 20.0),
    "3dof_c_cc_c1": ("3dof", {"c": 3e-4}, {"c": (0.0, 0.1), "cc": (0.0, 1e4), "c1": (0.0, 1e4)},
                     {"mu": (0.15, 0.3), "kc": (1e5, 1e7, True), "k1": (1e6, 1e8, True)}, 60.0),
    "supports_report_box": ("supports", {}, {"c": (0.0, 0.05), "c1": (0.0, 5000.0)},
                            {"mu": (0.1526, 0.2834), "k1": (1e8 / 3, 3e8, True)}, 20.0),
}


def run() -> dict:
    out = {}
    for key, (name, extra, tune, uncertain, budget) in PROBLEMS.items():
        model = get_model(name, Drive(m=5.0, **extra))
        box = UncertaintyBox.from_mapping(uncertain, model)
        t0 = time.perf_counter()
        worst_case(model, box, {n: getattr(model.drive, n) for n in tune})
        scan = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = optimize_damping(model, tune, uncertain)
        wall = time.perf_counter() - t0
        out[key] = {
            "wall_s": wall, "budget_s": budget, "within_budget": wall <= budget, "scan_s": scan,
            "wall_in_scans": wall / scan, "iterations": res.iterations, "status": res.status,
            "margin": res.margin, "claimed_margin": res.claimed_margin, "damping": res.damping,
            "worst_case": res.worst_case, "start_margin": res.start_margin,
            "nominal_margin": res.nominal_margin,
        }
    return out
