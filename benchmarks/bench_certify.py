"""Certified robust stability: certificates and margin brackets against a dense scan of the same box.

Budgets: a 2-parameter certificate of the design report's default box (mu within +-30 %,
kc within a factor 3, log) on the default drive with the report's recommended damping in
at most 20 times a 101 x 101 eigenvalue scan of that box; the certified margin bracket of
that design in at most 50 scans; a 3-parameter certificate of the 3-DOF model (its
recommended damping, k1 within a factor 3 added to the box) within 60 s on the
development machine (2 cores). The scan is timed in the same run, so the ratios
``*_in_scans`` are machine-independent; each timing is the best of a few repetitions.
"""

from __future__ import annotations

import time

import numpy as np

from leadscrew import get_model
from leadscrew.certify import certified_margin, certify
from leadscrew.design import UncertaintyBox, optimize_damping
from leadscrew.design.box import margins
from leadscrew.report import default_tuning, default_uncertainty


def _best(f, repeat: int) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _recommended(name: str):
    """The model with the damping the design report recommends over its default box."""
    model = get_model(name)
    res = optimize_damping(model, default_tuning(model), default_uncertainty(model))
    return get_model(name, model.drive.replace(**res.damping)), res.damping


def run() -> dict:
    model, damping = _recommended("threads")
    uncertain = default_uncertainty(model)
    box = UncertaintyBox.from_mapping(uncertain, model)
    grid = np.meshgrid(*box.axes(101), indexing="ij")
    scan, rates = _best(lambda: margins(model, dict(zip(box.names, grid, strict=True)))[0], 5)
    cert_s, cert = _best(lambda: certify(model, uncertain), 3)
    margin_s, margin = _best(lambda: certified_margin(model, uncertain), 2)

    model3, damping3 = _recommended("3dof")
    uncertain3 = {**default_uncertainty(model3), "k1": (1e8 / 3, 3e8, True)}
    cert3_s, cert3 = _best(lambda: certify(model3, uncertain3), 1)
    return {
        "threads_report_box": {
            "damping": damping, "box": uncertain, "scan_101x101_s": scan,
            "scan_min_decay_rate_per_s": float(rates.min()),
            "certificate_s": cert_s, "certificate_in_scans": cert_s / scan, "certificate_budget_in_scans": 20,
            "verdict": cert.verdict, "boxes": cert.boxes,
            "margin_s": margin_s, "margin_in_scans": margin_s / scan, "margin_budget_in_scans": 50,
            "margin_lower_per_s": margin.margin_lower, "margin_upper_per_s": margin.margin_upper,
            "margin_boxes": margin.boxes,
        },
        "3dof_three_parameters": {
            "damping": damping3, "box": uncertain3, "certificate_s": cert3_s, "budget_s": 60.0,
            "within_budget": cert3_s <= 60.0, "verdict": cert3.verdict, "boxes": cert3.boxes,
        },
    }
