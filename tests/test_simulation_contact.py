"""The contact force, the nut's motion and the regularity of a stick-slip run, from its own arrays.

The default drive (Table 7.1, m = 5 kg, kc = 2e7 N/m) chatters in the thread model; its
contact force N swings through zero (the nut would bear on the other thread flank), and
its maxima of y1 do not repeat (irregular), while the support and 3-DOF models settle
on a period-2 motion in the chapter's Poincare section y1' = 0.
"""

from __future__ import annotations

import numpy as np
import pytest

from leadscrew import get_model
from leadscrew.simulation import simulate


@pytest.fixture(scope="module")
def run():
    return simulate(get_model("threads"), t_end=4.0)


def test_contact_force_range_and_flank_reversal_are_the_runs_arrays(run):
    keep = run.t >= 2.0
    lo, hi = run.contact_force_range(2.0)
    assert lo == run.N[keep].min() and hi == run.N[keep].max()
    assert lo < 0 < run.drive.N0 < hi  # measured -150.9 and 350.9 N about N0 = 98.4 N
    assert lo == pytest.approx(-150.9, abs=1.0) and hi == pytest.approx(350.9, abs=1.0)
    # second route: resample uniformly and count the time with N < 0
    t = np.linspace(2.0, run.t[-1], 400_001)
    n = np.interp(t, run.t, run.N)
    frac = run.flank_reversal_fraction(2.0)
    assert frac == pytest.approx(np.mean(n < 0), abs=0.01)
    assert 0.25 < frac < 0.4  # about a third of the time
    s = run.summary(2.0)
    assert (s["contact_force_min_N"], s["contact_force_max_N"]) == (lo, hi)
    assert s["flank_reversal_fraction"] == frac


def test_amplitude_about_the_mean_and_the_nut(run):
    keep = run.t >= 2.0
    t = np.linspace(2.0, run.t[-1], 400_001)
    y1 = np.interp(t, run.t, run.y[:, 0])
    assert run.amplitude_about_mean(2.0) == pytest.approx(np.abs(y1 - y1.mean()).max(), rel=0.01)
    assert run.amplitude_about_mean(2.0) < run.amplitude(2.0)  # y1 has a mean offset
    # the nut: x minus rm tan(lam) Omega t; in the thread model x = rm tan(lam) (y2 + Omega t) + const
    d = run.drive
    dev = run.nut_deviation()
    scaled = float(d.rm * d.tan_lam) * run.y[:, 1]
    np.testing.assert_allclose(dev - dev[0], scaled - scaled[0], atol=1e-9)
    x = np.interp(t, run.t, dev)
    assert run.nut_amplitude(2.0) == pytest.approx(np.abs(x - x.mean()).max(), rel=0.01)
    assert run.summary(2.0)["nut_amplitude_m"] == run.nut_amplitude(2.0)
    assert np.all(np.isfinite(dev[keep]))


def test_the_default_run_is_irregular(run):
    reg = run.regularity(2.0)
    assert reg["regularity"] == "irregular" and reg["period"] is None
    assert reg["distinct_maxima"] > 8
    s = run.summary(2.0)
    assert s["regularity"] == "irregular" and s["distinct_maxima"] == reg["distinct_maxima"]


def test_a_period_2_motion_is_classified_from_the_poincare_points():
    res = simulate(get_model("3dof"), t_end=3.0)
    reg = res.regularity(2.0)
    assert reg == {**reg, "regularity": "period-2", "period": 2, "distinct_maxima": 2}
    peaks = res.poincare(2.0, direction=-1)
    assert np.abs(peaks[2:] - peaks[:-2]).max() < 1e-3 * np.abs(peaks[1:] - peaks[:-1]).max()


def test_simulate_json_carries_the_contact_force_and_regularity(cli, run):
    # the command prints the same numbers as the run's summary (default drive, default window)
    import json

    code, out, err = cli("simulate", "--json")
    assert code == 0, err
    data, s = json.loads(out), run.summary(2.0)
    for key in ("contact_force_min_N", "contact_force_max_N", "flank_reversal_fraction",
                "amplitude_about_mean_rad", "nut_amplitude_m", "regularity", "period"):
        assert data[key] == (None if isinstance(s[key], float) and np.isnan(s[key]) else s[key]), key
    assert data["contact_force_min_N"] < 0 < data["contact_force_max_N"]
