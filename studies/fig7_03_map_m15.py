"""Fig. 7.3: stability map of the undamped 2-DOF model over kc and mu for m = 15 kg.

Two mechanisms: mode coupling (complex squared frequencies, (7.22)) and, for the larger
mass, the (7.21)-type condition a2 > 0 (squared frequencies with negative real part),
which becomes active beyond G0 = 0 (7.23)-(7.24), at mu ~ 0.178.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from leadscrew import Drive, criteria, get_model
from leadscrew.maps import MODE_COUPLING, NEGATIVE_SQUARED_FREQUENCY, stability_map

DRIVE = dict(m=15.0, c=0.0, cc=0.0)


def main(out_dir: Path, *, full: bool = False) -> dict:
    drive = Drive(**DRIVE)
    n = 1000 if full else 400
    result = stability_map(get_model("threads", drive), ("kc", np.geomspace(1e5, 1e8, n)),
                           ("mu", np.linspace(0.0, 0.3, n)))
    h = result.plot(style="hatch", title="Fig. 7.3: undamped 2-DOF, m = 15 kg")
    path = h.savefig(Path(out_dir) / "fig7_03_map_m15.png")
    mu_g0 = brentq(lambda mu: float(drive.replace(mu=mu).G0), 0.0, 0.3, xtol=1e-12)
    # lowest mu where (7.21) acts, at the largest kc of the map (it tends to G0 = 0 as kc -> inf)
    a2_rows = np.flatnonzero(result.has_mechanism(NEGATIVE_SQUARED_FREQUENCY)[:, -1])
    mu_a2 = float(result.y[a2_rows[0]])
    lo, hi = (float(v) for v in criteria.flutter_kc(drive.replace(mu=0.218)))
    runs = result.unstable_runs(0.218)
    coupling_only = bool(np.any(result.has_mechanism(MODE_COUPLING) & ~result.has_mechanism(
        NEGATIVE_SQUARED_FREQUENCY)))
    print("Fig. 7.3 (undamped, m = 15 kg)")
    print(f"  chapter: G0 vanishes at mu ~ 0.178; spec: 0.1784; ours: G0 = 0 at mu = {mu_g0:.4f}")
    print(f"  ours: (7.21) active at kc = {result.x[-1]:.3g} N/m from mu = {mu_a2:.4f} on "
          "(tends to the G0 = 0 value as kc grows)")
    print(f"  chapter: flutter onset at mu = 0.218: kc = 9.65e5 N/m (Fig. 7.4); spec 9.66e5; ours (7.25): "
          f"{lo:.4g}; map row mu = 0.218 unstable from kc = {runs[0][0]:.4g} to {runs[-1][1]:.4g}")
    print(f"  chapter: at mu = 0.218 the origin stays unstable for large kc (7.21); ours: unstable up to "
          f"kc = {runs[-1][1]:.3g} (end of the map), mode coupling ends at {hi:.4g}")
    print(f"  both mechanisms present separately: coupling-only region {coupling_only}")
    print(f"  {result.shape[0]} x {result.shape[1]} map in {result.wall_s:.3g} s; wrote {path}")
    return {"mu_G0_zero": mu_g0, "mu_a2_at_kc_max": mu_a2, "flutter_onset_kc_mu_0.218": lo,
            "flutter_end_kc_mu_0.218": hi, "row_mu_0.218": runs, "figure": str(path)}


if __name__ == "__main__":
    main(Path("out"))
