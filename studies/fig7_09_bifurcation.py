"""Figs. 7.9, 7.11 and 7.13: Poincare bifurcation diagrams, frequency and eigenvalues against kc.

Sect. 7.4 of the chapter: the compliant-thread model with m = 1 kg, kc swept over 1e4 ... 1e6 N/m,
initial deviation y1 = y2 = y2' = 0, y1' = -Omega/2, 4 s simulated and the first 2 s
discarded; the two-sided Poincare section y1' = 0. Three damping cases:

* Fig. 7.9:  c = 4e-4 N m s/rad, cc = 1e2 N s/m; unstable for about 2.1e5 < kc < 6.6e5;
  the frequency starts between the two damped eigenfrequencies and rises above the upper.
* Fig. 7.11: c = 5e-5, cc = 1e2; unstable for 7.1e4 < kc < 7.2e5; larger amplitude; the
  frequency first follows the upper mode, then switches to the lower one.
* Fig. 7.13: c = 5e-5, cc = 10; unstable for 1.8e5 < kc < 7.8e5; period-doubled
  vibration for 1.8e5 < kc < 5.7e5.

Near the stability boundaries steady sliding decays slowly (Re lambda of a few 1/s, as at
the edges of Fig. 7.11), so after the discarded 2 s the motion is still visible; such
decaying transients (their Poincare points shrink over the kept window) are drawn grey
and left out of the vibration and period-doubling ranges printed below.

Every simulation is stored in ``out_dir/fig7_NN_points``; a re-run only re-plots.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leadscrew import Drive, get_model
from leadscrew.plotting.bifurcation import decaying
from leadscrew.sweeps import BifurcationResult, bifurcation

#: figure -> (file tag, c [N m s/rad], cc [N s/m], the chapter's unstable kc range [N/m])
CASES = {
    "7.9": ("fig7_09", 4e-4, 1e2, (2.1e5, 6.6e5)),
    "7.11": ("fig7_11", 5e-5, 1e2, (7.1e4, 7.2e5)),
    "7.13": ("fig7_13", 5e-5, 10.0, (1.8e5, 7.8e5)),
}
#: The chapter's period-doubling range of Fig. 7.13 [N/m].
PERIOD_DOUBLING_7_13 = (1.8e5, 5.7e5)


def run_case(fig: str, out_dir: Path, *, n: int, workers: int | None = None) -> BifurcationResult:
    """The sweep of one figure (resumable in ``out_dir``)."""
    tag, c, cc, _ = CASES[fig]
    drive = Drive(m=1.0, c=c, cc=cc)
    return bifurcation(get_model("threads", drive), "kc", np.geomspace(1e4, 1e6, n), t_end=4.0, discard=2.0,
                       ic={"y1": 0.0, "y2": 0.0, "y1dot": -drive.Omega / 2, "y2dot": 0.0},
                       out_dir=out_dir / f"{tag}_points", workers=workers, timeout_s=120.0)


def main(out_dir: Path, *, full: bool = False) -> dict:
    out_dir = Path(out_dir)
    n = 300 if full else 60
    summary = {}
    for fig, (tag, c, cc, chapter) in CASES.items():
        res = run_case(fig, out_dir, n=n)
        res.plot(title=f"Fig. {fig}: m = 1 kg, c = {c:g} N m s/rad, cc = {cc:g} N s/m").savefig(
            out_dir / f"{tag}_bifurcation.png")
        unstable = [tuple(float(x) for x in iv) for iv in res.linear.unstable]
        steady = ~decaying(res)  # a decaying transient near the boundaries is not a vibration
        vib = res.values[(res.amplitude_rad > 1e-4) & steady]
        f_up = res.linear.frequencies_hz.max(axis=1)
        upper = np.interp(res.values, res.linear.values, f_up)
        above = res.values[(res.dominant_frequency_hz > 1.02 * upper) & steady]
        npts = res.distinct_points()
        doubled = res.values[(npts >= 4) & (res.amplitude_rad > 1e-4) & steady]
        entry = {
            "chapter_unstable_kc": chapter,
            "unstable_kc": unstable,
            "vibrating_kc": [float(vib.min()), float(vib.max())] if vib.size else None,
            "max_amplitude_rad": float(np.nanmax(res.amplitude_rad)),
            "dominant_above_upper_eigenfrequency_kc": [float(above.min()), float(above.max())]
            if above.size else None,
            "four_or_more_poincare_values_kc": [float(doubled.min()), float(doubled.max())]
            if doubled.size else None,
            "failed": len(res.failed),
        }
        summary[fig] = entry
        print(f"Fig. {fig} (c = {c:g}, cc = {cc:g}):")
        print(f"  unstable kc: chapter {chapter[0]:.3g} .. {chapter[1]:.3g}; linear model "
              + ", ".join(f"{a:.3g} .. {b:.3g}" for a, b in unstable))
        if vib.size:
            print(f"  steady vibration (max|y1| > 1e-4 rad, not decaying) for kc {vib.min():.3g} .. "
                  f"{vib.max():.3g}, "
                  f"max amplitude {entry['max_amplitude_rad']:.3g} rad")
        if above.size:
            print(f"  dominant frequency above the upper eigenfrequency for kc {above.min():.3g} .. "
                  f"{above.max():.3g}")
        if fig == "7.13":
            lo, hi = PERIOD_DOUBLING_7_13
            got = f"{doubled.min():.3g} .. {doubled.max():.3g}" if doubled.size else "none"
            print(f"  period doubling (>= 4 distinct Poincare values, not decaying): chapter {lo:.3g} .. "
                  f"{hi:.3g}; "
                  f"ours {got}")
        if res.failed:
            print(f"  {len(res.failed)} failed points, e.g. {res.failed[0]}")
    return summary


if __name__ == "__main__":
    main(Path("out"))
