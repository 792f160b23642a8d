"""Fig. 7.14: period-doubled stick-slip cycles (m = 1, c = 5e-5, cc = 10; kc = 4e5 and 2.5e5).

Chapter: for 1.8e5 < kc < 5.7e5 the system shows period-doubled vibration, clearly
seen for kc = 4e5 and kc = 2.5e5 (Sect. 7.4.1). A period-2 orbit has two distinct
values of y1 at each side of the two-sided Poincare section y1' = 0.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leadscrew import Drive, get_model
from leadscrew.plotting import new_axes
from leadscrew.simulation import simulate

KCS = (4e5, 2.5e5)


def main(out_dir: Path, *, full: bool = False) -> dict:
    fig, axes = new_axes(ncols=2, figsize=(11.0, 4.5))
    out = {}
    for ax, kc in zip(axes.flat, KCS, strict=True):
        res = simulate(get_model("threads", Drive(m=1.0, c=5e-5, cc=10.0, kc=kc)), t_end=4.0)
        maxima = np.unique(np.round(res.poincare(2.0, direction=-1), 4)).tolist()
        minima = np.unique(np.round(res.poincare(2.0, direction=1), 4)).tolist()
        out[f"kc={kc:g}"] = {"maxima_rad": maxima, "minima_rad": minima, "period": len(maxima),
                             "dominant_frequency_hz": res.dominant_frequency(2.0),
                             "stick_fraction": res.stick_fraction(2.0), "n_events": len(res.events)}
        res.plot("phase", ax=ax, discard=2.0, title=f"kc = {kc:g} N/m: {len(maxima)} maxima of y1")
        print(f"Fig. 7.14 kc={kc:g}: chapter: period doubling; ours: y1 maxima {maxima}, minima {minima}")
    fig.suptitle("Fig. 7.14: m = 1, c = 5e-5, cc = 10 (t = 2..4 s)")
    path = Path(out_dir) / "fig7_14_period_doubling.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150)
    out["figure"] = str(path)
    return out


if __name__ == "__main__":
    main(Path("out"))
