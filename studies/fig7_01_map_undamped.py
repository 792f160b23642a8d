"""Fig. 7.1: stability map of the undamped 2-DOF model over kc and mu (m = 5 kg).

Hatched: the two natural frequencies are complex (mode coupling, flutter (7.22)). The
flutter boundary (7.25) is tangent to the line mu = tan(lam) and the instability region
lies entirely above it (Lemma 7.1: mode coupling needs a self-locking drive).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leadscrew import Drive, criteria, get_model
from leadscrew.maps import stability_map

DRIVE = dict(m=5.0, c=0.0, cc=0.0)


def main(out_dir: Path, *, full: bool = False) -> dict:
    drive = Drive(**DRIVE)
    n = 1000 if full else 400
    result = stability_map(get_model("threads", drive), ("kc", np.geomspace(1e5, 1e8, n)),
                           ("mu", np.linspace(0.0, 0.3, n)))
    h = result.plot(style="hatch", title="Fig. 7.1: undamped 2-DOF, m = 5 kg (hatched: unstable)")
    path = h.savefig(Path(out_dir) / "fig7_01_map_undamped.png")
    # tangent point: lowest unstable mu of the map, and the closed-form limit (7.25) at mu -> tan(lam)
    rows = np.flatnonzero(result.unstable.any(axis=1))
    lowest = result.y[rows[0]]
    tangent_map = np.sqrt(np.prod(result.unstable_runs(lowest)[0]))
    lo, hi = (float(v) for v in criteria.flutter_kc(drive.replace(mu=float(drive.tan_lam) * (1 + 1e-8))))
    mk_over_i = drive.m * drive.k / drive.I
    row_mu = 0.2
    (run,) = result.unstable_runs(row_mu)
    f_lo, f_hi = (float(v) for v in criteria.flutter_kc(drive.replace(mu=float(result.y[np.argmin(
        np.abs(result.y - row_mu))]))))
    print("Fig. 7.1 (undamped, m = 5 kg)")
    print("  chapter: flutter boundary tangent to mu = tan(lam) at kc ~ 1.7e6 N/m (read off); "
          "spec: m k / I = 1.60e6")
    print(f"  ours: closed form (7.25) at mu -> tan(lam): kc = {lo:.4g} .. {hi:.4g}; "
          f"m k / I = {mk_over_i:.4g}; "
          f"map: lowest unstable mu = {lowest:.4f} (tan(lam) = {float(drive.tan_lam):.4f}) "
          f"near kc = {tangent_map:.3g}")
    print(f"  chapter: unstable region entirely above mu = tan(lam); ours: lowest unstable mu "
          f"{lowest:.4f} > {float(drive.tan_lam):.4f}")
    print(f"  mu = {row_mu}: map unstable for kc = {run[0]:.4g} .. {run[1]:.4g}; "
          f"(7.25): {f_lo:.4g} .. {f_hi:.4g}")
    print(f"  {result.shape[0]} x {result.shape[1]} map in {result.wall_s:.3g} s; wrote {path}")
    return {"tangent_kc_closed_form": lo, "m_k_over_I": mk_over_i, "lowest_unstable_mu": float(lowest),
            "tan_lam": float(drive.tan_lam), "row_mu_0.2": run, "flutter_kc_mu_0.2": (f_lo, f_hi),
            "unstable_fraction": result.unstable_fraction, "figure": str(path)}


if __name__ == "__main__":
    main(Path("out"))
