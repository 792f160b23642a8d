"""Fig. 7.8: eigenvalues of the damped 2-DOF model against kc (mu = 0.15, m = 5, cc = 2e3, c = 4e-4).

The larger damping overdamps the lower mode for kc below about 1.96e5 N/m (a pair of
real eigenvalues that meets on the real axis), and the range over which the two
frequencies are close has almost disappeared.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leadscrew import Drive, get_model
from leadscrew.loci import eigenvalue_loci

DRIVE = dict(m=5.0, mu=0.15, cc=2e3, c=4e-4)
CHAPTER_OVERDAMPED = 1.96e5  # N/m, Sect. 7.2.4


def main(out_dir: Path, *, full: bool = False) -> dict:
    kc = np.geomspace(1e4, 1e8, 1500 if full else 400)
    sw = eigenvalue_loci(get_model("threads", Drive(**DRIVE)), "kc", kc)
    real = [v for v, k in zip(sw.coalescence, sw.coalescence_kinds, strict=True) if k == "real axis"]
    h = sw.plot(title="Fig. 7.8: mu = 0.15, m = 5 kg, cc = 2e3 N s/m, c = 4e-4 N m s/rad")
    path = h.savefig(Path(out_dir) / "fig7_08_eigenvalues_overdamped.png")
    print("Fig. 7.8 (mu = 0.15, m = 5 kg, cc = 2e3, c = 4e-4)")
    print(f"  lower mode overdamped for kc below: chapter {CHAPTER_OVERDAMPED:.3g} N/m, "
          f"ours {real[0]:.4g} N/m")
    for a, b in sw.unstable:
        print(f"  ours: unstable for {a:.4g} < kc < {b:.4g} N/m")
    print(f"  wrote {path}")
    return {"overdamped_below": float(real[0]), "chapter_overdamped_below": CHAPTER_OVERDAMPED,
            "unstable": sw.unstable, "figure": str(path)}


if __name__ == "__main__":
    main(Path("out"))
