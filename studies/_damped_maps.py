"""Shared by the studies of Figs. 7.5 and 7.7: a damped kc-mu map beside the undamped one."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leadscrew import Drive, get_model
from leadscrew.maps import stability_map


def damped_map_study(out_dir: Path, drive: Drive, *, figure: str, png: str, chapter: str,
                     row_figure: str, full: bool = False) -> dict:
    """Map the damped drive over (kc, mu), compare with the undamped one, print and plot.

    Parameters
    ----------
    out_dir : Path
        Folder of the PNG.
    drive : Drive
        The damped drive (m, c, cc of the figure).
    figure, png, chapter, row_figure : str
        Figure number ("7.5"), PNG file name, what the chapter says, and the number of the
        eigenvalue figure along mu = 0.15 ("7.6").
    full : bool
        1000 x 1000 points instead of 400 x 400.
    """
    n = 1000 if full else 400
    axes = (("kc", np.geomspace(1e5, 1e8, n)), ("mu", np.linspace(0.0, 0.3, n)))
    damped = stability_map(get_model("threads", drive), *axes)
    undamped = stability_map(get_model("threads", drive.replace(c=0.0, cc=0.0)), *axes)
    label = f"m = {drive.m:g}, cc = {drive.cc:g}, c = {drive.c:g}"
    h = damped.plot(style="bw", title=f"Fig. {figure}: {label} (black: stable)")
    path = h.savefig(Path(out_dir) / png)
    lowest = float(damped.y[np.flatnonzero(damped.unstable.any(axis=1))[0]])
    was_unstable, now_unstable = undamped.unstable, damped.unstable
    stabilized = float(np.mean(~now_unstable[was_unstable]))  # share of the undamped unstable region
    destabilized = float(np.mean(now_unstable[~was_unstable]))  # share of the undamped stable region
    runs = damped.unstable_runs(0.15)
    print(f"Fig. {figure} (damped: {label})")
    print(f"  chapter: {chapter}")
    print(f"  ours: unstable fraction {damped.unstable_fraction:.3f} damped vs "
          f"{undamped.unstable_fraction:.3f} "
          f"undamped on the same grid; damping destabilizes {destabilized:.1%} of the undamped stable "
          f"region and stabilizes {stabilized:.1%} of the undamped unstable region")
    print(f"  Lemma 7.4 (stable for mu < tan(lam) = {float(drive.tan_lam):.4f}): "
          f"lowest unstable mu {lowest:.4f}")
    print(f"  mu = 0.15 (Fig. {row_figure}): unstable for kc in "
          f"{[(round(a, -2), round(b, -2)) for a, b in runs]} N/m")
    print(f"  {damped.shape[0]} x {damped.shape[1]} map in {damped.wall_s:.3g} s; wrote {path}")
    return {"unstable_fraction": damped.unstable_fraction,
            "unstable_fraction_undamped": undamped.unstable_fraction,
            "destabilized": destabilized, "stabilized": stabilized, "lowest_unstable_mu": lowest,
            "row_mu_0.15": runs, "figure": str(path)}
