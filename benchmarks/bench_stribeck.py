"""The Stribeck stick-slip run of study ``fig_stribeck_stick_slip`` (1 s): IDAS against solve_ivp DOP853.

The slip modes are not affine in the state (mu(v) depends on the sliding speed), so the
exact backend does not apply and the comparison is the one of ``bench_simulate`` for
IDAS: DOP853 restarted at every mode switch with the simulator's own NumPy slip rate
(:class:`benchmarks.bench_simulate.Dop853Run`), at the same tolerance pairs, accuracy
measured on the Poincare points of the kept window (t >= 0.5 s) against IDAS at rtol
1e-11, atol 1e-13; "equal accuracy" is both errors <= 1e-4 rad at the same pair. The
target is IDAS at least 3 times faster there.
"""

from __future__ import annotations

import importlib
import sys

from leadscrew.simulation import simulate
from leadscrew.studies import studies_dir

from .bench_simulate import POINCARE_TOL, Dop853Run, idas_against_dop853

STUDY = "fig_stribeck_stick_slip"


def _study():
    """The study's module (its folder importable, as when the study runs)."""
    folder = str(studies_dir())
    sys.path.insert(0, folder)
    try:
        return importlib.import_module(STUDY)
    finally:
        sys.path.remove(folder)


def run(repeats: int = 3) -> dict:
    study = _study()
    model = study.stribeck_model()
    ref = simulate(model, t_end=study.T_END, rtol=1e-11, atol=1e-13, backend="idas").poincare(study.DISCARD)
    dop = Dop853Run(model, study.T_END, study.DISCARD)
    out = {"study": STUDY, "drive": model.drive.as_dict(), "t_end_s": study.T_END, "discard_s": study.DISCARD,
           "reference": "idas, rtol 1e-11, atol 1e-13", "reference_poincare_points": int(ref.size),
           "poincare_tolerance_rad": POINCARE_TOL, "target_speedup": 3}
    out.update(idas_against_dop853(model, dop, ref, repeats))
    return out
