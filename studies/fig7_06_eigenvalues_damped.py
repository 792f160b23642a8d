"""Fig. 7.6: eigenvalues of the damped 2-DOF model against kc (mu = 0.15, m = 5, cc = 1e2, c = 4e-5).

With damping the two frequencies approach without matching exactly, and the unstable
range does not coincide with the range where they are close. Damping values from the
caption of Figs. 7.5-7.6 (the text of Sect. 7.2.4 says c = 2e-5).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leadscrew import Drive, criteria, get_model
from leadscrew.loci import eigenvalue_loci

DRIVE = dict(m=5.0, mu=0.15, cc=1e2, c=4e-5)


def main(out_dir: Path, *, full: bool = False) -> dict:
    drive = Drive(**DRIVE)
    sw = eigenvalue_loci(get_model("threads", drive), "kc", np.geomspace(1e4, 1e8, 1500 if full else 400))
    lo, hi = (float(x) for x in criteria.flutter_kc(drive))
    upper = sw.eigenvalues.imag > 0
    f = np.where(upper, sw.frequencies_hz, np.nan)
    f.sort(axis=1)
    gap = (f[:, 1] - f[:, 0]) / f[:, 1]
    i = int(np.nanargmin(gap))
    h = sw.plot(title="Fig. 7.6: mu = 0.15, m = 5 kg, cc = 1e2 N s/m, c = 4e-5 N m s/rad")
    path = h.savefig(Path(out_dir) / "fig7_06_eigenvalues_damped.png")
    print("Fig. 7.6 (mu = 0.15, m = 5 kg, cc = 1e2, c = 4e-5)")
    for a, b in sw.unstable:
        print(f"  ours: unstable for {a:.4g} < kc < {b:.4g} N/m (undamped (7.25): {lo:.4g} .. {hi:.4g})")
    print("  chapter: the frequencies come close but do not match; ours: closest at "
          f"kc = {sw.values[i]:.3g} N/m, {f[i, 0]:.4g} vs {f[i, 1]:.4g} Hz (gap {100 * gap[i]:.2g} %)")
    print(f"  wrote {path}")
    return {"unstable": sw.unstable, "undamped_flutter_kc": (lo, hi), "closest_kc": float(sw.values[i]),
            "closest_gap": float(gap[i]), "figure": str(path)}


if __name__ == "__main__":
    main(Path("out"))
