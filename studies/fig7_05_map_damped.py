"""Fig. 7.5: stability map of the damped 2-DOF model over kc and mu (m = 5, cc = 1e2, c = 4e-5).

Black: stable, white: unstable. Contrary to common experience, adding this damping
reduces the stability region compared with the undamped model (Fig. 7.1); the red line
is the boundary (7.36), the dashed one mu = tan(lam) (Lemma 7.4: stable below it).
"""

from __future__ import annotations

from pathlib import Path

from _damped_maps import damped_map_study
from leadscrew import Drive

# The caption's c = 4e-5 (the text of Sect. 7.2.4 says 2e-5; Fig. 7.6 also uses 4e-5).
DRIVE = dict(m=5.0, cc=1e2, c=4e-5)


def main(out_dir: Path, *, full: bool = False) -> dict:
    return damped_map_study(out_dir, Drive(**DRIVE), figure="7.5", png="fig7_05_map_damped.png",
                            chapter="damping has reduced the stability region (compared with Fig. 7.1)",
                            row_figure="7.6", full=full)


if __name__ == "__main__":
    main(Path("out"))
