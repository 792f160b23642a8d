"""Damper sizing for the Table 7.1 drive (m = 5): stabilizing and destabilizing damping over (c, cc).

The friction coefficient and the contact stiffness are uncertain, mu in [0.15, 0.3]
and kc in [1e5, 1e7] N/m, and every mu of the box exceeds tan(lam) = 0.0975: the drive
is self-locking throughout, so by Lemmas 7.5 and 7.6 it is unstable when exactly one of
c, cc is zero. The map is the worst-case decay margin over the box for each (c, cc)
(blue: stable for every mu and kc of the box; red: unstable somewhere), on
symmetric-log axes so that the lines c = 0 and cc = 0 are visible; the star is the
design of :func:`leadscrew.design.optimize_damping` (maximum worst-case margin), the
circle the nominal damping of Table 7.1 (c = 2e-4, cc = 100), unstable over this box.

For contrast the study also sizes (c, c1) of the support model over the design report's
default box (mu within +-30 % of 0.218, k1 within a factor 3 of 1e8): no damping within
c <= 0.05, c1 <= 5000 keeps it stable (status "infeasible", flutter), and the best design
is printed beside the nominal one.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from leadscrew import Drive, get_model
from leadscrew.design import UncertaintyBox, margins, optimize_damping, worst_case_map
from leadscrew.plotting import new_axes
from leadscrew.plotting.damping import plot_margin_map

TUNE = {"c": (0.0, 1.0), "cc": (0.0, 1e5)}
UNCERTAIN = {"mu": (0.15, 0.3), "kc": (1e5, 1e7, True)}
SUPPORTS_TUNE = {"c": (0.0, 0.05), "c1": (0.0, 5000.0)}
SUPPORTS_UNCERTAIN = {"mu": (0.7 * 0.218, 1.3 * 0.218), "k1": (1e8 / 3, 3e8, True)}


def main(out_dir: Path, *, full: bool = False) -> dict:
    out_dir = Path(out_dir)
    model = get_model("threads", Drive(m=5.0))
    t0 = time.perf_counter()
    res = optimize_damping(model, TUNE, UNCERTAIN)
    t_opt = time.perf_counter() - t0

    n_design, n_box = (61, 15) if full else (36, 9)
    c = np.concatenate([[0.0], np.geomspace(1e-6, TUNE["c"][1], n_design)])
    cc = np.concatenate([[0.0], np.geomspace(1e-2, TUNE["cc"][1], n_design)])
    box = UncertaintyBox.from_mapping(UNCERTAIN, model)
    alpha, _ = worst_case_map(model, box, {"c": c[:, None], "cc": cc[None, :]}, n=n_box)
    # Lemmas 7.5, 7.6: unstable at every point of the box when exactly one of c, cc is zero.
    lemma = {
        "c=0: best alpha over cc of the worst case": float(alpha[0, 1:].max()),
        "cc=0: best alpha over c of the worst case": float(alpha[1:, 0].max()),
    }
    # The stronger statement, every point of the box unstable: the best case over the box.
    axes = box.axes(n_box)

    a_c0, _ = margins(model, {"c": 0.0, "cc": cc[1:, None, None], "mu": axes[0][:, None], "kc": axes[1]})
    a_cc0, _ = margins(model, {"c": c[1:, None, None], "cc": 0.0, "mu": axes[0][:, None], "kc": axes[1]})
    lemma["c=0: largest alpha anywhere (Lemma 7.6 says < 0)"] = float(a_c0.max())
    lemma["cc=0: largest alpha anywhere (Lemma 7.5 says < 0)"] = float(a_cc0.max())

    i, j = np.unravel_index(np.argmax(alpha), alpha.shape)
    ax = new_axes()[1].flat[0]
    ax.set_xscale("symlog", linthresh=1e-6)  # both axes start at 0 (Lemmas 7.5, 7.6)
    ax.set_yscale("symlog", linthresh=1e-2)
    h = plot_margin_map(c, cc, alpha, ax=ax, xlabel="c [N m s/rad]", ylabel="cc [N s/m]",
                        title="worst-case decay margin over mu in [0.15, 0.3], kc in [1e5, 1e7] N/m\n"
                              "Table 7.1, m = 5 kg (self-locking: mu > tan(lam) = 0.0975)",
                        marker=(res.damping["c"], res.damping["cc"]),
                        marker_label=f"optimum: alpha = {res.margin:.3g} 1/s")
    ax.set_xlim(0.0, TUNE["c"][1])
    ax.set_ylim(0.0, TUNE["cc"][1])
    ax.plot(2e-4, 100.0, "o", color="w", markeredgecolor="k", label="Table 7.1 (c = 2e-4, cc = 100)")
    ax.legend(loc="center right", fontsize="small")
    ax.text(0.5e-6, 1.0, "c = 0: unstable (Lemma 7.6)", rotation=90, fontsize="x-small", ha="center",
            va="center")
    ax.text(3e-5, 0.5e-2, "cc = 0: unstable (Lemma 7.5)", fontsize="x-small", ha="center", va="center")
    path = h.savefig(out_dir / "fig_damper_sizing.png")
    res.plot().savefig(out_dir / "fig_damper_sizing_box.png")

    sup = optimize_damping(get_model("supports", Drive()), SUPPORTS_TUNE, SUPPORTS_UNCERTAIN)
    out = {
        "supports_report_box": {"status": sup.status, "damping": sup.damping, "margin_1_per_s": sup.margin,
                                "nominal_margin_1_per_s": sup.nominal_margin, "mechanism": sup.mechanism},
        "damping": res.damping,
        "margin_1_per_s": res.margin,
        "claimed_margin_1_per_s": res.claimed_margin,
        "worst_case": res.worst_case,
        "iterations": res.iterations,
        "optimize_wall_s": t_opt,
        "nominal_margin_1_per_s": res.nominal_margin,
        "grid_best": {"c": float(c[i]), "cc": float(cc[j]), "worst_case_alpha": float(alpha[i, j])},
        "lemmas": lemma,
        "figures": [str(path), str(out_dir / "fig_damper_sizing_box.png")],
    }
    print(f"optimum c = {res.damping['c']:.4g} N m s/rad, cc = {res.damping['cc']:.4g} N s/m: worst-case "
          f"margin {res.margin:.4g} 1/s at mu = {res.worst_case['mu']:.3g}, kc = {res.worst_case['kc']:.3g} "
          f"({res.iterations} iterations, {t_opt:.2f} s)")
    print(f"best of the {alpha.size}-design grid: c = {c[i]:.3g}, cc = {cc[j]:.3g}, "
          f"alpha = {alpha[i, j]:.4g} 1/s (not better than the optimum)")
    print(f"nominal damping of Table 7.1: worst-case margin {res.nominal_margin:.4g} 1/s (unstable)")
    for k, v in lemma.items():
        print(f"{k}: {v:.4g} 1/s")
    print(f"support model, report's default box: {sup.status}; best c = {sup.damping['c']:.4g}, "
          f"c1 = {sup.damping['c1']:.4g}: worst case {sup.margin:.4g} 1/s "
          f"(nominal {sup.nominal_margin:.4g} 1/s; {sup.mechanism})")
    return out


if __name__ == "__main__":
    main(Path("out"))
