"""Fig. 7.5: stability map of the damped 2-DOF model over kc and mu (m = 5, cc = 1e2, c = 4e-5).

Black: stable, white: unstable. Contrary to common experience, adding this damping
reduces the stability region compared with the undamped model (Fig. 7.1); the red line
is the boundary (7.36), the dashed one mu = tan(lam) (Lemma 7.4: stable below it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leadscrew import Drive, get_model
from leadscrew.maps import stability_map

# The caption's c = 4e-5 (the text of Sect. 7.2.4 says 2e-5; Fig. 7.6 also uses 4e-5).
DRIVE = dict(m=5.0, cc=1e2, c=4e-5)


def main(out_dir: Path, *, full: bool = False) -> dict:
    drive = Drive(**DRIVE)
    n = 1000 if full else 400
    axes = (("kc", np.geomspace(1e5, 1e8, n)), ("mu", np.linspace(0.0, 0.3, n)))
    damped = stability_map(get_model("threads", drive), *axes)
    undamped = stability_map(get_model("threads", drive.replace(c=0.0, cc=0.0)), *axes)
    h = damped.plot(style="bw", title="Fig. 7.5: m = 5, cc = 1e2, c = 4e-5 (black: stable)")
    path = h.savefig(Path(out_dir) / "fig7_05_map_damped.png")
    lowest = float(damped.y[np.flatnonzero(damped.unstable.any(axis=1))[0]])
    was_unstable, now_unstable = undamped.unstable, damped.unstable
    stabilized = float(np.mean(~now_unstable[was_unstable]))  # share of the undamped unstable region
    destabilized = float(np.mean(now_unstable[~was_unstable]))  # share of the undamped stable region
    runs = damped.unstable_runs(0.15)
    print("Fig. 7.5 (damped: m = 5, cc = 1e2, c = 4e-5)")
    print("  chapter: damping has reduced the stability region (compared with Fig. 7.1)")
    print(f"  ours: unstable fraction {damped.unstable_fraction:.3f} damped vs "
          f"{undamped.unstable_fraction:.3f} "
          f"undamped on the same grid; damping destabilizes {destabilized:.1%} of the undamped stable "
          f"region and stabilizes {stabilized:.1%} of the undamped unstable region")
    print(f"  Lemma 7.4 (stable for mu < tan(lam) = {float(drive.tan_lam):.4f}): "
          f"lowest unstable mu {lowest:.4f}")
    print(f"  mu = 0.15 (Fig. 7.6): unstable for kc in {[(round(a, -2), round(b, -2)) for a, b in runs]} N/m")
    print(f"  {damped.shape[0]} x {damped.shape[1]} map in {damped.wall_s:.3g} s; wrote {path}")
    return {"unstable_fraction": damped.unstable_fraction,
            "unstable_fraction_undamped": undamped.unstable_fraction,
            "destabilized": destabilized, "stabilized": stabilized, "lowest_unstable_mu": lowest,
            "row_mu_0.15": runs, "figure": str(path)}


if __name__ == "__main__":
    main(Path("out"))
