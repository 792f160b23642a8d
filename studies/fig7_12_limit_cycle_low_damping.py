"""Fig. 7.12: limit cycle with reduced screw damping (m = 1, c = 5e-5, cc = 1e2, kc = 3e5).

Chapter: with c lowered to 5e-5 the unstable range widens (7.1e4 < kc < 7.2e5, Fig.
7.11) and the amplitude grows; Fig. 7.12 is the (y1, y1') projection at kc = 3e5.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leadscrew import Drive, get_model
from leadscrew.simulation import simulate

CASE = dict(m=1.0, c=5e-5, cc=1e2, kc=3e5)


def main(out_dir: Path, *, full: bool = False) -> dict:
    model = get_model("threads", Drive(**CASE))
    res = simulate(model, t_end=4.0)
    freqs = np.unique(np.round(np.abs(model.linearize().eigenvalues.imag) / (2 * np.pi), 3)).tolist()
    summary = res.summary(2.0)
    out = {
        "damped_eigenfrequencies_hz": freqs,
        **{k: summary[k] for k in ("dominant_frequency_hz", "amplitude_rad", "stick_fraction", "n_events",
                                   "wall_s")},
        "poincare_values": sorted(set(np.round(summary["poincare"], 4).tolist())),
    }
    h = res.plot("phase", discard=2.0, title="Fig. 7.12: m=1, c=5e-5, cc=1e2, kc=3e5 (t = 2..4 s)")
    out["figure"] = str(h.savefig(Path(out_dir) / "fig7_12_limit_cycle_low_damping.png"))
    print(f"Fig. 7.12: chapter: larger stick-slip cycle than Fig. 7.10; ours: max |y1| "
          f"{out['amplitude_rad']:.4f} rad, {out['dominant_frequency_hz']:.2f} Hz "
          f"(eigenfrequencies {freqs} Hz), "
          f"stuck {100 * out['stick_fraction']:.1f} %")
    return out


if __name__ == "__main__":
    main(Path("out"))
