"""Fig. 7.7: stability map of the 2-DOF model with more damping (m = 5, cc = 2e3, c = 4e-4).

Black: stable, white: unstable. With this damping the stable region extends beyond the
instability region of the undamped model (Fig. 7.1); the red line is the boundary (7.36),
the dashed one mu = tan(lam).
"""

from __future__ import annotations

from pathlib import Path

from _damped_maps import damped_map_study
from leadscrew import Drive

# The caption of Fig. 7.7 and the text of Sect. 7.2.4 agree: cc = 2e3, c = 4e-4.
DRIVE = dict(m=5.0, cc=2e3, c=4e-4)


def main(out_dir: Path, *, full: bool = False) -> dict:
    return damped_map_study(out_dir, Drive(**DRIVE), figure="7.7", png="fig7_07_map_more_damping.png",
                            chapter="the stable region is expanded beyond the instability region "
                                    "of the undamped system",
                            row_figure="7.8", full=full)


if __name__ == "__main__":
    main(Path("out"))
