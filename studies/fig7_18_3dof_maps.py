"""Fig. 7.18: stability maps of the damped 3-DOF model over kc and k1 for cc, c1 in {10, 1e2, 1e3}.

Black: stable, white: unstable; c = 3e-4, m = 5 kg, m1 = 0.232 kg. Damping both
stabilizes and destabilizes; the near-symmetry of the panels under exchanging
(kc, cc) with (k1, c1) shows that the two translational DOFs act alike (Sect. 7.3).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leadscrew import Drive, get_model
from leadscrew.maps import stability_map
from leadscrew.plotting.maps import plot_map_grid

DRIVE = dict(m=5.0, m1=0.232, c=3e-4)
DAMPING = (10.0, 1e2, 1e3)  # [N s/m]


def main(out_dir: Path, *, full: bool = False) -> dict:
    n = 400 if full else 150
    stiff = np.geomspace(1e5, 1e9, n)
    maps = [[stability_map(get_model("3dof", Drive(**DRIVE, cc=cc, c1=c1)), ("kc", stiff), ("k1", stiff))
             for cc in DAMPING] for c1 in DAMPING]
    h = plot_map_grid(maps, row_labels=[f"$c_1$ = {c:g} N s/m" for c in DAMPING],
                      col_labels=[f"$c_c$ = {c:g} N s/m" for c in DAMPING])
    h.figure.suptitle("Fig. 7.18: 3-DOF, c = 3e-4, m = 5, m1 = 0.232 (black: stable, white: unstable)")
    path = h.savefig(Path(out_dir) / "fig7_18_3dof_maps.png")
    fractions = [[mp.unstable_fraction for mp in row] for row in maps]
    # exchanging (kc, cc) with (k1, c1): panel (i, j) transposed against panel (j, i)
    symmetry = [float(np.mean(maps[i][j].unstable == maps[j][i].unstable.T))
                for i in range(3) for j in range(3) if i < j]
    wall = sum(mp.wall_s for row in maps for mp in row)
    print("Fig. 7.18 (3-DOF, c = 3e-4): unstable fraction of each panel (rows c1, columns cc = 10, 1e2, 1e3)")
    for c1, row in zip(DAMPING, fractions, strict=True):
        print(f"  c1 = {c1:6g}: " + "  ".join(f"{f:.3f}" for f in row))
    print("  chapter: damping both stabilizes and destabilizes; ours: the unstable fraction changes "
          f"from {min(min(r) for r in fractions):.3f} to {max(max(r) for r in fractions):.3f} with (cc, c1)")
    print("  chapter: near-symmetric panels, the two translational DOFs act alike; ours: panel (cc=a, c1=b) "
          "against panel (cc=b, c1=a) with kc <-> k1 agree at " + ", ".join(f"{s:.1%}" for s in symmetry)
          + " of the points")
    print(f"  9 maps of {n} x {n} in {wall:.3g} s; wrote {path}")
    return {"unstable_fractions": fractions, "symmetry_agreement": symmetry, "figure": str(path)}


if __name__ == "__main__":
    main(Path("out"))
