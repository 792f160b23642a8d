"""Fig. 7.17: undamped 3-DOF model over kc and k1: (a) the three natural frequencies, (b) stability map.

The origin is unstable wherever two of the three modes merge (mode coupling); for a
stiff support (large k1) the coupling of the first two modes covers the kc range of
the undamped 2-DOF model (Fig. 7.1, (7.25)). m = 5 kg, m1 = 0.232 kg, mu = 0.218.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leadscrew import Drive, criteria, get_model
from leadscrew.maps import MODE_COUPLING, stability_map
from leadscrew.plotting import new_axes
from leadscrew.plotting.maps import axis_label, plot_map
from leadscrew.polynomials import roots

DRIVE = dict(m=5.0, m1=0.232, c=0.0, cc=0.0, c1=0.0)


def main(out_dir: Path, *, full: bool = False) -> dict:
    drive = Drive(**DRIVE)
    model = get_model("3dof", drive)
    n = 500 if full else 250
    kc, k1 = np.geomspace(1e5, 1e9, n), np.geomspace(1e5, 1e10, n)
    result = stability_map(model, ("kc", kc), ("k1", k1))
    # (a) natural frequencies on a coarser grid: |Im| of the eigenvalues with Im >= 0, sorted
    m = 60
    kc_a, k1_a = np.geomspace(1e5, 1e9, m), np.geomspace(1e5, 1e10, m)
    batch = get_model("3dof", drive.replace(kc=kc_a[None, :], k1=k1_a[:, None]))
    z = roots(batch.characteristic_polynomial())
    freqs = np.sort(np.where(z.imag >= 0, np.abs(z.imag), np.inf), axis=-1)[..., :3] / (2 * np.pi)
    fig, axes = new_axes(figsize=(12.5, 5.0))
    fig.clear()
    ax3d = fig.add_subplot(1, 2, 1, projection="3d")
    X, Y = np.meshgrid(np.log10(kc_a), np.log10(k1_a))
    for i, color in enumerate(("tab:blue", "tab:orange", "tab:green")):
        ax3d.plot_surface(X, Y, np.log10(freqs[..., i]), color=color, alpha=0.6, linewidth=0)
    ax3d.set_xlabel(r"$\log_{10} k_c$ [N/m]")
    ax3d.set_ylabel(r"$\log_{10} k_1$ [N/m]")
    ax3d.set_zlabel(r"$\log_{10} f$ [Hz]")
    ax3d.set_title("(a) natural frequencies, undamped 3-DOF")
    ax2 = fig.add_subplot(1, 2, 2)
    plot_map(result, ax2, style="bw", title="(b) stability map (black: stable)")
    ax2.set_xlabel(axis_label("kc"))
    path = Path(out_dir) / "fig7_17_3dof.png"
    fig.savefig(path, dpi=150)
    lo, hi = (float(v) for v in criteria.flutter_kc(drive))
    runs = result.unstable_runs(k1[-1])
    only_coupling = bool(np.all(result.has_mechanism(MODE_COUPLING)[result.unstable]))
    print("Fig. 7.17 (undamped 3-DOF, m = 5, m1 = 0.232, mu = 0.218)")
    print("  chapter: unstable whenever two modes merge; ours: every unstable point is mode coupling: "
          f"{only_coupling}")
    print(f"  chapter: for large k1 the 1-2 coupling range is the 2-DOF one; ours at k1 = {k1[-1]:.3g}: "
          f"unstable kc runs {[(f'{a:.4g}', f'{b:.4g}') for a, b in runs]}; "
          f"2-DOF (7.25): {lo:.4g} .. {hi:.4g}")
    print(f"  {result.shape[0]} x {result.shape[1]} map in {result.wall_s:.3g} s; wrote {path}")
    return {"unstable_runs_top_row": runs, "flutter_kc_2dof": (lo, hi), "all_mode_coupling": only_coupling,
            "unstable_fraction": result.unstable_fraction, "figure": str(path)}


if __name__ == "__main__":
    main(Path("out"))
