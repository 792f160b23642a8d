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

The chapter's 4 s window is short near the ends of Fig. 7.13's vibration range: a run
there has not settled by 2 s (near 7e5 N/m the kept window still holds the start-up
transient), so Fig. 7.13 is run again over the same kc values for ``LONG_T_END`` = 12 s,
keeping the last 2 s (the same window length, so the counts of Poincare values compare),
and once more for ``CHECK_T_END`` = 22 s to see that 12 s is enough. The period-doubling
range is printed from the 4 s window and from the long runs, with the kc values still
settling at 4 s: a vibration whose motion class (no vibration, period one, four or more
Poincare values) or amplitude (by more than 1 %) differs from the 12 s run. The long-run diagram is
``fig7_13_long_bifurcation.png``.

Sweep: 200 kc values by default (the chapter's resolution, and the stored gallery
figures; a minute or two on two cores with the exact backend), 400 with ``full``.
Every simulation is stored in ``out_dir/fig7_NN_points`` (the long runs of Fig. 7.13 in
``fig7_13_t12_points`` and ``fig7_13_t22_points``); a re-run only re-plots.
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
#: Simulated time of the long runs of Fig. 7.13, and of the check that they have settled [s];
#: each keeps its last ``WINDOW`` seconds, as the chapter keeps 2 s of 4.
LONG_T_END = 12.0
CHECK_T_END = 22.0
WINDOW = 2.0
#: Sweep sizes: default (the stored gallery figures), full.
N_DEFAULT, N_FULL = 200, 400


def run_case(fig: str, out_dir: Path, *, n: int, workers: int | None = None, t_end: float = 4.0
             ) -> BifurcationResult:
    """The sweep of one figure over ``t_end`` seconds, the last ``WINDOW`` kept (resumable in ``out_dir``)."""
    tag, c, cc, _ = CASES[fig]
    drive = Drive(m=1.0, c=c, cc=cc)
    store = f"{tag}_points" if t_end == 4.0 else f"{tag}_t{t_end:g}_points"
    ic = {"y1": 0.0, "y2": 0.0, "y1dot": -drive.Omega / 2, "y2dot": 0.0}
    return bifurcation(get_model("threads", drive), "kc", np.geomspace(1e4, 1e6, n), t_end=t_end,
                       discard=t_end - WINDOW, ic=ic,
                       out_dir=out_dir / store, workers=workers, timeout_s=120.0)


def motion_class(res: BifurcationResult) -> np.ndarray:
    """Per kc: 0 no steady vibration (small or decaying), 2 period one, 4 four or more Poincare values."""
    vib = (res.amplitude_rad > 1e-4) & ~decaying(res)
    return np.where(vib, np.where(res.distinct_points() >= 4, 4, 2), 0)


def span(values: np.ndarray) -> list[float] | None:
    """[min, max] of some kc values, None when there are none."""
    return [float(values.min()), float(values.max())] if values.size else None


def unsettled(a: BifurcationResult, b: BifurcationResult) -> np.ndarray:
    """Per kc: a steady vibration in either run whose class or amplitude (by > 1 %) differs between them."""
    steady = (motion_class(a) > 0) | (motion_class(b) > 0)
    moved = np.abs(a.amplitude_rad - b.amplitude_rad) > 0.01 * np.fmax(a.amplitude_rad, b.amplitude_rad)
    return steady & ((motion_class(a) != motion_class(b)) | moved)


def period_doubling_long_runs(out_dir: Path, res4: BifurcationResult, *, n: int) -> dict:
    """Fig. 7.13's four-or-more-values range from the 4 s window, 12 s and 22 s runs; what 4 s gets wrong."""
    runs = {4.0: res4}
    for t_end in (LONG_T_END, CHECK_T_END):
        runs[t_end] = run_case("7.13", out_dir, n=n, t_end=t_end)
    long_ = runs[LONG_T_END]
    long_.plot(title=f"Fig. 7.13 from {LONG_T_END:g} s runs (last {WINDOW:g} s kept): m = 1 kg, c = 5e-05, "
               "cc = 10").savefig(out_dir / "fig7_13_long_bifurcation.png")
    kc = res4.values
    fading = (res4.amplitude_rad > 1e-4) & decaying(res4)
    return {
        "four_or_more_poincare_values_kc_by_run": {f"{t:g} s": span(kc[motion_class(r) == 4])
                                                   for t, r in runs.items()},
        "transient_at_4s_kc": [float(k) for k in kc[unsettled(res4, long_)]],
        "decaying_at_4s_kc": span(kc[fading]),
        "changed_from_12_to_22s_kc": [float(k) for k in kc[unsettled(long_, runs[CHECK_T_END])]],
        "failed_long": len(long_.failed) + len(runs[CHECK_T_END].failed),
    }


def _listed(kc: list[float]) -> str:
    return (": " + ", ".join(f"{k:.3g}" for k in kc)) if kc else ""


def main(out_dir: Path, *, full: bool = False) -> dict:
    out_dir = Path(out_dir)
    n = N_FULL if full else N_DEFAULT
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
                  f"ours {got} (4 s runs, 2 s kept)")
            entry.update(period_doubling_long_runs(out_dir, res, n=n))
            for window, rng in entry["four_or_more_poincare_values_kc_by_run"].items():
                if window != "4 s":
                    print(f"  period doubling from {window} runs (last {WINDOW:g} s kept): "
                          + (f"{rng[0]:.3g} .. {rng[1]:.3g}" if rng else "none"))
            wrong = entry["transient_at_4s_kc"]
            print(f"  still settling at 4 s (a vibration whose class or amplitude, by > 1 %, differs from "
                  "the "
                  f"{LONG_T_END:g} s run) for {len(wrong)} of {n} kc values" + _listed(wrong))
            if entry["decaying_at_4s_kc"]:
                lo4, hi4 = entry["decaying_at_4s_kc"]
                print(f"  decaying transients at 4 s (max|y1| > 1e-4 rad, drawn grey) for kc {lo4:.3g} .. "
                      f"{hi4:.3g}")
            moved = entry["changed_from_12_to_22s_kc"]
            print(f"  {LONG_T_END:g} s vs {CHECK_T_END:g} s runs: {len(moved)} vibrations differ"
                  + _listed(moved))
            print("  (study fig7_13_orbits finds four Poincare values on the periodic orbits for about "
                  "2.07e5 .. 5.37e5, a second loop per cycle with no multiplier through -1)")
        if res.failed:
            print(f"  {len(res.failed)} failed points, e.g. {res.failed[0]}")
    return summary


if __name__ == "__main__":
    main(Path("out"))
