"""Fig. 7.16: Poincare bifurcation diagrams along the dashed lines of the amplitude map (Fig. 7.15).

(a) along the horizontal line: c varied at cc = ``ROW_CC``; (b) along the vertical line:
cc varied at c = ``COLUMN_C`` (both defined in ``fig7_15_amplitude_map.py``, same drive
and initial condition: m = 5 kg, kc = 2e7 N/m, y1' = y2' = -Omega/10, 4 s simulated,
first second discarded). The chapter reports chaotic or multi-period motion in many
instances: many distinct Poincare values at one parameter value.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from leadscrew import get_model
from leadscrew.plotting.bifurcation import plot_poincare_lines
from leadscrew.sweeps import bifurcation

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fig7_15_amplitude_map as fig715  # noqa: E402  (the sibling study defines the lines)


def main(out_dir: Path, *, full: bool = False) -> dict:
    out_dir = Path(out_dir)
    n = 200 if full else 40
    d = fig715.drive()
    common = {"t_end": 4.0, "discard": 1.0, "ic": fig715.initial_condition(d), "timeout_s": 120.0}
    along_c = bifurcation(get_model("threads", d.replace(cc=fig715.ROW_CC)), "c",
                          np.geomspace(*fig715.C_RANGE, n), out_dir=out_dir / "fig7_16a_points", **common)
    along_cc = bifurcation(get_model("threads", d.replace(c=fig715.COLUMN_C)), "cc",
                           np.geomspace(*fig715.CC_RANGE, n), out_dir=out_dir / "fig7_16b_points", **common)
    titles = [f"(a) along the horizontal line of Fig. 7.15: cc = {fig715.ROW_CC:g} N s/m",
              f"(b) along the vertical line of Fig. 7.15: c = {fig715.COLUMN_C:g} N m s/rad"]
    plot_poincare_lines([along_c, along_cc], titles=titles).savefig(out_dir / "fig7_16_bifurcation_lines.png")
    summary = {}
    for key, res in (("a", along_c), ("b", along_cc)):
        counts = res.distinct_points()
        summary[key] = {"param": res.param, "max_distinct_poincare_values": int(counts.max()),
                        "values_with_more_than_4": int((counts > 4).sum()), "n": int(res.values.size),
                        "failed": len(res.failed)}
        print(f"Fig. 7.16{key}: {res.param} swept, {summary[key]['values_with_more_than_4']} of "
              f"{res.values.size} values show more than 4 distinct Poincare values (multi-period, chaotic); "
              f"up to {summary[key]['max_distinct_poincare_values']}")
    return summary


if __name__ == "__main__":
    main(Path("out"))
