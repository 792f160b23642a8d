"""Fig. 7.10: stick-slip limit cycle of the compliant-thread model (m = 1, c = 4e-4, cc = 1e2, kc = 5e5).

Chapter: the trajectory projected on the (y1, y1') plane after the transient shows
stick-slip (flat segments at y1' = -Omega) and the vibration frequency exceeds the
damped natural frequency of the higher mode (Sect. 7.4.1, Fig. 7.9b).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leadscrew import Drive, get_model
from leadscrew.simulation import simulate

CASE = dict(m=1.0, c=4e-4, cc=1e2, kc=5e5)


def main(out_dir: Path, *, full: bool = False) -> dict:
    model = get_model("threads", Drive(**CASE))
    res = simulate(model, t_end=4.0)
    upper = float(np.abs(model.linearize().eigenvalues.imag).max() / (2 * np.pi))
    summary = res.summary(2.0)
    out = {
        "upper_damped_eigenfrequency_hz": upper,
        **{k: summary[k] for k in ("dominant_frequency_hz", "amplitude_rad", "stick_fraction", "n_events",
                                   "wall_s")},
        "poincare_values": sorted(set(np.round(summary["poincare"], 5).tolist())),
    }
    h = res.plot("phase", discard=2.0, title="Fig. 7.10: m=1, c=4e-4, cc=1e2, kc=5e5 (t = 2..4 s)")
    out["figure"] = str(h.savefig(Path(out_dir) / "fig7_10_limit_cycle.png"))
    print(f"Fig. 7.10: chapter: stick-slip, frequency above the upper eigenfrequency; ours: "
          f"{out['dominant_frequency_hz']:.2f} Hz > {upper:.2f} Hz, "
          f"stuck {100 * out['stick_fraction']:.1f} %, "
          f"Poincare values {out['poincare_values']}")
    return out


if __name__ == "__main__":
    main(Path("out"))
