"""Fig. 7.15: averaged amplitude of y1 over the support damping c and the contact damping cc.

Sect. 7.4 of the chapter: compliant-thread model, m = 5 kg, kc = 2e7 N/m (undamped natural
frequencies about 148.2 and 194.6 Hz), initial deviation y1 = y2 = 0,
y1' = y2' = -Omega/10, 4 s simulated and the first second discarded; log axes. The
chapter's axis ranges are not in its text; we take c in 1e-5 ... 1e-3 N m s/rad and cc
in 1 ... 1e3 N s/m, which hold both the narrow stable band (white line: linear stability
boundary) and the unstable region around it. The dashed lines are the grid row and
column nearest to the lines of Fig. 7.16 (cc = 10 N s/m, c = 1e-4 N m s/rad; see
``fig7_16_bifurcation_lines.py``). Points are stored in ``out_dir/fig7_15_points``.

Grid: 60 x 60 by default (the chapter's resolution, and the stored gallery figure;
a few minutes on two cores with the exact backend), 100 x 100 with ``full``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leadscrew import Drive, get_model
from leadscrew.sweeps import AmplitudeMap, amplitude_map

C_RANGE = (1e-5, 1e-3)       # [N m s/rad]
CC_RANGE = (1.0, 1e3)        # [N s/m]
#: The lines of Fig. 7.16: cc of the horizontal line [N s/m], c of the vertical line [N m s/rad].
ROW_CC = 10.0
COLUMN_C = 1e-4


def drive() -> Drive:
    """The drive of Fig. 7.15 (c and cc are swept)."""
    return Drive(m=5.0, kc=2e7)


def initial_condition(d: Drive) -> dict[str, float]:
    """y1 = y2 = 0, y1' = y2' = -Omega/10 [rad, rad/s]."""
    return {"y1": 0.0, "y2": 0.0, "y1dot": -d.Omega / 10, "y2dot": -d.Omega / 10}


def run(out_dir: Path, *, n: int, workers: int | None = None) -> AmplitudeMap:
    """The map on an n x n log grid (resumable in ``out_dir/fig7_15_points``)."""
    d = drive()
    return amplitude_map(get_model("threads", d), ("c", np.geomspace(*C_RANGE, n)),
                         ("cc", np.geomspace(*CC_RANGE, n)), t_end=4.0, discard=1.0,
                         ic=initial_condition(d), out_dir=Path(out_dir) / "fig7_15_points", workers=workers,
                         timeout_s=120.0)


def nearest(values: np.ndarray, x: float) -> int:
    """Index of the grid value nearest to x in log distance."""
    return int(np.argmin(np.abs(np.log(values) - np.log(x))))


def main(out_dir: Path, *, full: bool = False) -> dict:
    out_dir = Path(out_dir)
    amap = run(out_dir, n=100 if full else 60)
    row, col = nearest(amap.y_values, ROW_CC), nearest(amap.x_values, COLUMN_C)
    amap.plot(row=row, column=col, title="Fig. 7.15: averaged amplitude of y1 [rad], m = 5 kg, kc = 2e7 N/m"
              ).savefig(out_dir / "fig7_15_amplitude_map.png")
    a = amap.mean_amplitude_rad
    stable = amap.spectral_abscissa < 0
    d = drive()
    fn = get_model("threads", d.replace(c=0.0, cc=0.0)).linearize().analyze().natural_frequencies_hz
    summary = {
        "undamped_natural_frequencies_hz": sorted({round(float(f), 1) for f in fn}),
        "chapter_natural_frequencies_hz": [148.2, 194.6],
        "mean_amplitude_range_rad": [float(np.nanmin(a)), float(np.nanmax(a))],
        "max_mean_amplitude_linearly_stable_rad": float(np.nanmax(np.where(stable, a, np.nan)))
        if stable.any() else None,
        "min_mean_amplitude_linearly_unstable_rad": float(np.nanmin(np.where(~stable, a, np.nan)))
        if (~stable).any() else None,
        "failed": len(amap.failed),
        "row_cc": float(amap.y_values[row]), "column_c": float(amap.x_values[col]),
    }
    print(f"Fig. 7.15: undamped natural frequencies {summary['undamped_natural_frequencies_hz']} Hz "
          f"(chapter 148.2, 194.6)")
    print(f"  averaged amplitude of y1 over the grid: {summary['mean_amplitude_range_rad'][0]:.3g} .. "
          f"{summary['mean_amplitude_range_rad'][1]:.3g} rad; {int(stable.sum())} of {stable.size} grid "
          "points linearly stable")
    if summary["max_mean_amplitude_linearly_stable_rad"] is not None:
        print(f"  largest averaged amplitude where steady sliding is linearly stable: "
              f"{summary['max_mean_amplitude_linearly_stable_rad']:.3g} rad")
    if amap.failed:
        print(f"  {len(amap.failed)} failed points, e.g. {amap.failed[0]}")
    return summary


if __name__ == "__main__":
    main(Path("out"))
