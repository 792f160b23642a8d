"""Fig. 7.2: eigenvalues of the undamped 2-DOF model against the contact stiffness (mu = 0.2, m = 5).

The two natural frequencies merge at the flutter boundary (7.25), the real parts split
into a +/- pair (mode coupling), and at a larger kc the modes uncouple again and the
system is marginally stable once more.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leadscrew import Drive, criteria, get_model
from leadscrew.loci import eigenvalue_loci

DRIVE = dict(m=5.0, mu=0.2, c=0.0, cc=0.0)


def main(out_dir: Path, *, full: bool = False) -> dict:
    drive = Drive(**DRIVE)
    sw = eigenvalue_loci(get_model("threads", drive), "kc", np.geomspace(1e4, 1e8, 1500 if full else 400))
    lo, hi = (float(x) for x in criteria.flutter_kc(drive))
    (ours,) = sw.unstable
    h = sw.plot(title="Fig. 7.2: undamped, mu = 0.2, m = 5 kg")
    path = h.savefig(Path(out_dir) / "fig7_02_eigenvalues_undamped.png")
    print("Fig. 7.2 (undamped, mu = 0.2, m = 5 kg)")
    print("  chapter: flutter as the two frequencies merge; larger kc uncouples them, stability restored")
    print(f"  ours: unstable for {ours[0]:.4g} < kc < {ours[1]:.4g} N/m; closed form (7.25): "
          f"{lo:.4g} .. {hi:.4g} N/m")
    for v, kind, z in zip(sw.coalescence, sw.coalescence_kinds, sw.coalescence_eigenvalues, strict=True):
        print(f"  coalescence ({kind}) at kc = {v:.4g} N/m, {abs(z.imag) / 2 / np.pi:.4g} Hz")
    print(f"  wrote {path}")
    return {"unstable": sw.unstable, "flutter_kc_closed_form": (lo, hi),
            "coalescence": sw.coalescence.tolist(), "figure": str(path)}


if __name__ == "__main__":
    main(Path("out"))
