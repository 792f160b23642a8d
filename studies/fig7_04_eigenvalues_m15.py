"""Fig. 7.4: eigenvalues of the undamped 2-DOF model against kc for m = 15 kg, mu = 0.218.

Mode coupling sets in at the flutter boundary kc = 9.65e5 N/m (chapter); because
(7.21) is active (mu = 0.218 > 0.178, where G0 vanishes), the steady sliding stays
unstable even after the two modes decouple at large kc.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leadscrew import Drive, criteria, get_model
from leadscrew.loci import eigenvalue_loci

DRIVE = dict(m=15.0, mu=0.218, c=0.0, cc=0.0)
CHAPTER_ONSET = 9.65e5  # N/m, Sect. 7.2.2


def main(out_dir: Path, *, full: bool = False) -> dict:
    drive = Drive(**DRIVE)
    sw = eigenvalue_loci(get_model("threads", drive), "kc", np.geomspace(1e4, 1e8, 1500 if full else 400))
    lo, hi = (float(x) for x in criteria.flutter_kc(drive))
    onset = sw.unstable[0][0]
    to_end = sw.unstable[-1][1] == sw.values[-1]
    h = sw.plot(title="Fig. 7.4: undamped, mu = 0.218, m = 15 kg")
    path = h.savefig(Path(out_dir) / "fig7_04_eigenvalues_m15.png")
    print("Fig. 7.4 (undamped, mu = 0.218, m = 15 kg)")
    print(f"  flutter onset: chapter {CHAPTER_ONSET:.3g} N/m, ours {onset:.3g} N/m ({onset:.7g}; "
          f"closed form (7.25): {lo:.7g})")
    print(f"  chapter: stays unstable after the modes decouple; ours: unstable to the end of the range: "
          f"{to_end}; frequencies decouple at kc = {hi:.4g} N/m; G0 = {float(drive.G0):.3g} kg m^2")
    print(f"  wrote {path}")
    return {"onset": onset, "chapter_onset": CHAPTER_ONSET, "closed_form": (lo, hi),
            "unstable_to_end": to_end, "figure": str(path)}


if __name__ == "__main__":
    main(Path("out"))
