"""Figs. 7.9, 7.11 and 7.13 redone as continuation of the stick-slip orbit over kc, brute force underneath.

The families of :mod:`fig7_09_bifurcation` (compliant threads, m = 1 kg; c, cc per
figure). For each, the periodic orbit the chapter's run ends on is continued in kc
(:func:`leadscrew.orbits.continuation`, log steps) from 0.8 times the lower to 1.5 times
the upper linear stability boundary, so that each branch is followed past the
boundaries until it ends, and its Floquet multipliers give stability (solid: stable,
dashed: unstable) and the bifurcations. Underneath: the brute-force Poincare points of
the same family (4 s runs, 2 s discarded, the store of :mod:`fig7_09_bifurcation`).

What it states:

* where the branch ends at each side, and how (a fold: a multiplier at +1, the branch
  turns back; grazing: the stick phase shrinks to nothing where steady sliding loses
  stability, since in slip the modes are linear and a cycle needs stick);
* whether stable stick-slip coexists with stable steady sliding: a stable orbit at a kc
  where the linear model (docs/physics.rst, Sect. 7.2 of the chapter) is stable;
* Fig. 7.13's "period doubling" (the chapter: 1.8e5 < kc < 5.7e5, read as four distinct
  Poincare values): the kc interval where the orbit has four section values, and whether
  any multiplier goes through -1 (a period-doubling bifurcation) anywhere on the branch.

The continuation is pseudo-arclength: it passes the folds and follows the unstable
cycle beyond them. The fourth panel is a family beyond the chapter with a genuine
period doubling (m = 1, c = 1e-5, cc = 100; ``PD_FAMILY``): the continuation switches there
to the period-2 branch (red) and follows it; underneath, brute-force runs of that family
(exact backend, ``PD_RUN``: 20 s, the last 2 s kept; in the chapter's 4 s runs the motion
has not settled above kc = 1e6, where the scatter of their Poincare points is the
transient, not another attractor: 20 s runs at kc = 1.01e6 and 1.02e6 settle on the
period-2 orbit the continuation finds).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fig7_09_bifurcation import CASES, PERIOD_DOUBLING_7_13, run_case
from leadscrew import Drive, get_model
from leadscrew.loci import unstable_intervals
from leadscrew.orbits import continuation
from leadscrew.plotting import new_axes
from leadscrew.sweeps import bifurcation

#: A family with a period doubling on its stick-slip branch (m, c, cc) and its kc range [N/m]
PD_FAMILY = dict(m=1.0, c=1e-5, cc=100.0)
PD_RANGE = (8.5e5, 1.03e6)
#: Its brute-force runs [s]: duration and discarded start
PD_RUN = dict(t_end=20.0, discard=18.0)


def _family(fig: str) -> dict:
    tag, c, cc, chapter = CASES[fig]
    model = get_model("threads", Drive(m=1.0, c=c, cc=cc))
    (lin_lo, lin_hi), = unstable_intervals(model, "kc", 1e4, 1e6, log=True)
    res = continuation(model, "kc", 0.8 * lin_lo, 1.5 * lin_hi, log=True, min_points=100, max_points=800)
    return {"model": model, "res": res, "linear": (lin_lo, lin_hi), "chapter": chapter, "c": c, "cc": cc}


def _runs(res, mask: np.ndarray) -> list[tuple[float, float]]:
    """kc intervals of the runs of consecutive points (along each branch) where ``mask`` holds."""
    out = []
    for b in np.unique(res.branch):
        idx = np.flatnonzero(res.branch == b)
        for run in np.split(idx, np.flatnonzero(np.diff(mask[idx].astype(int))) + 1):
            if mask[run[0]]:
                out.append((float(res.values[run].min()), float(res.values[run].max())))
    return out


def _analyse(fig: str, fam: dict) -> dict:
    res, (lin_lo, lin_hi) = fam["res"], fam["linear"]
    v = res.values
    folds = [b for b in res.bifurcations if b["type"] == "fold"]
    # a point at a located fold (1e-6 relative) has a multiplier within the location's accuracy of 1
    # (it varies like the square root of the distance there): it bounds the stable and the unstable
    # side, and counts as both
    at_fold = np.array([any(abs(x - b["value"]) <= 1e-5 * abs(b["value"]) for b in folds) for x in v],
                       dtype=bool)
    is_stable, is_unstable = res.stable | at_fold, ~res.stable | at_fold
    stable = v[is_stable]
    ends = (float(v.min()), float(v.max()))
    how = {}
    for side, value in (("lower", ends[0]), ("upper", ends[1])):
        near = [b for b in res.bifurcations if abs(b["value"] - value) <= 1e-5 * value]
        how[side] = near[0]["type"] if near else "range end"
    # stable orbits where steady sliding is stable too (the linear model)
    # (beyond the located boundaries and grazes, 1e-6 relative, not at them)
    outside = stable[(stable < lin_lo * (1 - 1e-6)) | (stable > lin_hi * (1 + 1e-6))]
    coexist = []
    if outside.size:
        below, above = outside[outside < lin_lo], outside[outside > lin_hi]
        if below.size:
            coexist.append((float(below.min()), float(lin_lo)))
        if above.size:
            coexist.append((float(lin_hi), float(above.max())))
    npo = np.array([len(p) for p in res.poincare])
    four = v[npo >= 4]
    flips = [b for b in res.bifurcations if b["type"] == "period-doubling"]
    real = np.concatenate([m[(np.abs(m.imag) < 1e-12) & (np.abs(m) > 1e-9)].real for m in res.multipliers])
    # the period where the number of section values changes (a doubled period would jump by 2)
    order = np.argsort(v)
    change = np.flatnonzero(np.diff(npo[order]) != 0)
    jumps = [float(res.period_s[order][i + 1] / res.period_s[order][i]) for i in change]
    return {
        "linear_unstable_kc": (float(lin_lo), float(lin_hi)),
        "chapter_unstable_kc": fam["chapter"],
        "branch_kc": ends, "branch_ends": how, "points": int(v.size),
        "stable_kc": (float(stable.min()), float(stable.max())) if stable.size else None,
        "all_stable": bool(res.stable.all()),
        "unstable_kc": _runs(res, is_unstable),
        "folds_passed_kc": [float(b["value"]) for b in folds],
        "coexistence_kc": coexist,
        "four_poincare_values_kc": (float(four.min()), float(four.max())) if four.size else None,
        "period_doubling_bifurcations": [float(b["value"]) for b in flips],
        "most_negative_real_multiplier": float(real.min(initial=np.inf)),
        "period_ratio_where_the_section_count_changes": jumps,
        "bifurcations": [{"type": b["type"], "kc": float(b["value"]),
                          "multiplier": [float(np.real(b["multiplier"])), float(np.imag(b["multiplier"]))]}
                         for b in res.bifurcations],
        "wall_s": float(res.wall_s),
    }


def _period_doubling_family(axes, out_dir: Path, n: int) -> dict:
    """The family with a period doubling: continuation with the switch to period 2, brute force under it."""
    model = get_model("threads", Drive(**PD_FAMILY))
    res = continuation(model, "kc", *PD_RANGE, log=True, min_points=60)
    brute = bifurcation(model, "kc", np.geomspace(*PD_RANGE, n), **PD_RUN,
                        out_dir=out_dir / "fig7_13_orbits_pd_points", options={"backend": "exact"},
                        timeout_s=120.0)
    res.plot(ax=axes, brute=brute)
    for ax in axes:
        ax.set_xscale("log")
    # zoomed on the maxima of y1, where the two returns of the period-2 orbit part
    top = np.concatenate([np.asarray(p)[np.asarray(p) > 0] for p in res.poincare])
    pad = 0.3 * (top.max() - top.min())
    axes[0].set_ylim(top.min() - pad, top.max() + pad)
    axes[0].set_ylabel("y1 at y1' = 0 [rad] (maxima)")
    axes[0].set_title(f"beyond the chapter: c = {PD_FAMILY['c']:g}, cc = {PD_FAMILY['cc']:g} (period-2 "
                      f"branch red; grey: {PD_RUN['t_end']:g} s runs)", fontsize="small")
    pd = [b for b in res.bifurcations if b["type"] == "period-doubling"]
    two = res.branch == pd[0]["to_branch"] if pd and pd[0].get("branch_switched") else np.zeros(0, bool)
    ratio = float(res.period_s[two][np.argmin(res.values[two])] / pd[0]["period_s"]) if two.any() else None
    out = {"period_doubling_kc": [float(b["value"]) for b in pd],
           "multiplier": [[float(np.real(b["multiplier"])), float(np.imag(b["multiplier"]))] for b in pd],
           "branch_switched": bool(two.any()), "period_2_points": int(two.sum()),
           "period_2_stable": bool(res.stable[two].all()) if two.any() else None,
           "period_ratio_at_the_doubling": ratio}
    print(f"Beyond the chapter (m = 1, c = {PD_FAMILY['c']:g}, cc = {PD_FAMILY['cc']:g}): period doubling "
          "at kc = " + ", ".join(f"{v:.9g}" for v in out["period_doubling_kc"])
          + (f"; the period-2 branch ({out['period_2_points']} orbits, "
             f"{'stable' if out['period_2_stable'] else 'not all stable'}, period {ratio:.6f} times"
             " the period-1 one at the doubling) takes over where the period-1 orbit is unstable"
             if two.any() else "; no period-2 branch found"))
    return out


def main(out_dir: Path, *, full: bool = False) -> dict:
    out_dir = Path(out_dir)
    n = 300 if full else 60
    fig_, axes = new_axes(nrows=2, ncols=4, figsize=(22.0, 8.5), sharex="col")
    summary = {}
    for j, fig in enumerate(CASES):
        tag, c, cc, _ = CASES[fig]
        fam = _family(fig)
        brute = run_case(fig, out_dir, n=n)
        res = fam["res"]
        res.plot(ax=axes[:, j], brute=brute)
        lo, hi = fam["linear"]
        for ax in axes[:, j]:
            ax.axvspan(lo, hi, color="0.93", zorder=0, lw=0)
            ax.set_xscale("log")
            ax.set_xlim(0.75 * lo, 1.6 * hi)
        axes[0, j].set_title(f"Fig. {fig}: c = {c:g} N m s/rad, cc = {cc:g} N s/m (grey band: steady sliding "
                             "unstable)", fontsize="small")
        entry = summary[fig] = _analyse(fig, fam)
        print(f"Fig. {fig} (c = {c:g}, cc = {cc:g}): {entry['points']} orbits in {entry['wall_s']:.2f} s")
        print(f"  steady sliding unstable for kc {lo:.6g} .. {hi:.6g} (chapter {fam['chapter'][0]:.2g} .. "
              f"{fam['chapter'][1]:.2g})")
        b0, b1 = entry["branch_kc"]
        print(f"  stick-slip branch from kc = {b0:.7g} ({entry['branch_ends']['lower']}) to kc = {b1:.7g} "
              f"({entry['branch_ends']['upper']}); stable orbits for kc {entry['stable_kc'][0]:.7g} .. "
              f"{entry['stable_kc'][1]:.7g}")
        if entry["unstable_kc"]:
            folds = ", ".join(f"{x:.7g}" for x in entry["folds_passed_kc"])
            runs = ", ".join(f"{u0:.7g} .. {u1:.7g}" for u0, u1 in entry["unstable_kc"])
            print(f"  through the fold(s) {folds}: an unstable cycle for kc {runs} (a real multiplier above "
                  "1), the threshold a disturbance must cross to reach the stable one")
        if entry["coexistence_kc"]:
            for a, b in entry["coexistence_kc"]:
                print(f"  COEXISTENCE: stable stick-slip and stable steady sliding for kc {a:.7g} .. "
                      f"{b:.7g} ({100 * (b - a) / a:.2g} % of kc): a drive there is linearly stable but "
                      "chatters after a large enough disturbance")
        else:
            print("  no coexistence: the branch ends by grazing where steady sliding loses stability; the "
                  "linear verdict is the whole answer for this family")
        if fig == "7.13":
            lo_c, hi_c = PERIOD_DOUBLING_7_13
            four = entry["four_poincare_values_kc"]
            print(f"  chapter: period doubling for {lo_c:.2g} < kc < {hi_c:.2g} (four Poincare values in 4 s "
                  "runs)")
            print(f"  orbits: four Poincare values (two maxima of y1 per cycle) for kc "
                  f"{four[0]:.6g} .. {four[1]:.6g}; period-doubling bifurcations (a multiplier through -1) "
                  f"on the branch: {entry['period_doubling_bifurcations'] or 'none'} (most negative real "
                  f"multiplier {entry['most_negative_real_multiplier']:.3g}); where the number of Poincare "
                  "values changes the period changes by a factor "
                  + ", ".join(f"{r:.4f}" for r in entry["period_ratio_where_the_section_count_changes"])
                  + " (a doubled period would be 2): the four values are a second loop of the same cycle, "
                  "not a doubled period")
    summary["period_doubling_family"] = _period_doubling_family(axes[:, 3], out_dir, n)
    png = out_dir / "fig7_13_orbits_continuation.png"
    fig_.suptitle("Stick-slip orbits continued in kc (blue; stable solid, unstable dashed) over brute-force "
                  "Poincare points (grey)")
    fig_.savefig(png, dpi=130)
    both = [f for f in CASES if summary[f]["coexistence_kc"]]
    if both:
        print(f"Designer: in Fig(s). {', '.join(both)} the linear stability boundary does not bound the "
              "chatter: a drive in the coexistence band passes the linear check yet sticks and slips after a "
              "large enough disturbance (start-up, a load step); keep kc outside the whole stick-slip branch "
              "(to the fold values above), not just outside the linearly unstable band.")
    else:
        print("Designer: in these families the linear stability boundary is also the end of stick-slip.")
    summary["coexistence_families"] = both
    summary["png"] = str(png)
    return summary


if __name__ == "__main__":
    main(Path("out"))
