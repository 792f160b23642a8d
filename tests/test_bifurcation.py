"""Bifurcation sweeps and amplitude maps with the real stick-slip simulator.

Runs are shortened to 1 s with the first 0.5 s discarded (the chapter: 4 s, 2 s): the
Fig. 7.9 limit cycles settle within 0.2 s, and at kc = 3e5 and 5e5 the dominant
frequency and amplitude of the 1 s runs agree with the 4 s runs to 5e-4 relative
(checked when these tests were written).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from leadscrew import Drive, ParameterError, get_model
from leadscrew.sweeps import (
    AmplitudeMap,
    BifurcationResult,
    amplitude_map,
    bifurcation,
    load_sweep,
)

SHORT = {"t_end": 1.0, "discard": 0.5, "progress": False}
FIG_7_9 = Drive(m=1.0, c=4e-4, cc=1e2)


@pytest.fixture(scope="module")
def fig79(tmp_path_factory) -> BifurcationResult:
    out = tmp_path_factory.mktemp("fig79")
    return bifurcation(get_model("threads", FIG_7_9), "kc", [3e5, 5e5], out_dir=out, workers=2, **SHORT)


def test_fig_7_9_points_follow_the_chapter(fig79):
    lin = fig79.linear
    # physics.rst, checks: the Fig. 7.9 case is unstable for 2.18e5 < kc < 6.64e5, so the linear
    # panel over 3e5 .. 5e5 is unstable throughout; its ends equal a direct eigenvalue solve
    assert lin.unstable == ((3e5, 5e5),)
    an = [get_model("threads", FIG_7_9.replace(kc=k)).linearize().analyze() for k in fig79.values]
    assert lin.spectral_abscissa[[0, -1]] == pytest.approx([a.spectral_abscissa for a in an], rel=1e-9)
    f_lin = [a.frequencies_hz for a in an]
    f3, f5 = fig79.dominant_frequency_hz
    # Sect. 7.4.1: the frequency starts between the two damped eigenfrequencies ...
    assert min(f_lin[0]) < f3 < max(f_lin[0])
    # ... and at kc = 5e5 (Fig. 7.10) exceeds the upper one (Sect. 7.4 of the chapter)
    assert f5 > max(f_lin[1])
    # a stick-slip limit cycle (Fig. 7.10: flat segments at y1' = -Omega): sticks, and y1 of both signs
    assert np.all(fig79.stick_fraction > 0.05) and np.all(fig79.amplitude_rad > 1e-2)
    assert all(p.min() < 0 < p.max() for p in fig79.poincare)
    # period 1 in Fig. 7.9: one maximum and one minimum of y1 per period
    assert fig79.distinct_points().tolist() == [2, 2]
    # y1 peaks where y1' = 0, so max |Poincare value| is max |y1|; the amplitude is taken over
    # the output samples and misses the exact peak by O(h^2): below it, by less than 1e-3
    peak = np.array([np.abs(p).max() for p in fig79.poincare])
    assert np.all(fig79.amplitude_rad <= peak * (1 + 1e-12))
    assert fig79.amplitude_rad == pytest.approx(peak, rel=1e-3)
    assert fig79.failed == []


def test_load_sweep_replots_without_simulating(fig79, monkeypatch):
    import leadscrew.simulation as sim

    def refuse(*a, **k):
        raise AssertionError("load_sweep must not simulate")

    monkeypatch.setattr(sim, "simulate", refuse)
    back = load_sweep(fig79.out_dir)
    assert isinstance(back, BifurcationResult)
    assert back.to_dict() == fig79.to_dict()
    handle = back.plot()
    assert len(handle.axes.flat) == 3
    ds = back.to_xarray()
    assert ds["dominant_frequency_hz"].attrs["units"] == "Hz" and ds["kc"].attrs["units"] == "N/m"
    assert ds["poincare_y1"].attrs["units"] == "rad" and ds["eigenvalue_real"].attrs["units"] == "1/s"
    np.testing.assert_array_equal(ds["n_crossings"].values, [p.size for p in fig79.poincare])
    # the stable JSON round-trips through json (no NaN)
    assert json.loads(json.dumps(back.to_dict(), allow_nan=False))["param"] == "kc"


def test_resume_recomputes_only_deleted_points_and_equals_the_first_run(fig79, tmp_path):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(fig79.out_dir, out)
    files = sorted((out / "points").glob("*.json"))
    kept = json.loads(files[0].read_text())
    files[1].unlink()
    again = bifurcation(get_model("threads", FIG_7_9), "kc", [3e5, 5e5], out_dir=out, workers=1, **SHORT)
    # identical numbers (deterministic simulator); the kept point was not recomputed (same run id)
    assert again.to_dict() == fig79.to_dict()
    assert json.loads(files[0].read_text())["run_id"] == kept["run_id"]
    assert json.loads(files[1].read_text())["run_id"] != kept["run_id"]


def test_different_sweep_in_the_same_directory_is_refused(fig79):
    with pytest.raises(ParameterError, match=r"different sweep \(differs in settings\.t_end\)"):
        bifurcation(get_model("threads", FIG_7_9), "kc", [3e5, 5e5], out_dir=fig79.out_dir,
                    **{**SHORT, "t_end": 1.5})


def test_store_of_other_simulator_code_is_refused(fig79, monkeypatch):
    # results computed by a changed model or simulator must not be mixed into a resumed sweep
    import leadscrew.sweeps._points as points

    monkeypatch.setattr(points, "code_fingerprint", lambda: "0" * 16)
    with pytest.raises(ParameterError, match=r"differs in code"):
        bifurcation(get_model("threads", FIG_7_9), "kc", [3e5, 5e5], out_dir=fig79.out_dir, **SHORT)


def test_dask_local_cluster_gives_identical_results(fig79, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        res = bifurcation(get_model("threads", FIG_7_9), "kc", [3e5, 5e5], out_dir=tmp_path,
                          scheduler=cluster.scheduler_address, **SHORT)
    assert res.to_dict() == fig79.to_dict()
    np.testing.assert_array_equal(res.stick_fraction, fig79.stick_fraction)


def test_failing_points_are_recorded_and_the_sweep_goes_on(fig79, tmp_path):
    # max_events = 186 lies between the mode switches of the 1 s runs at kc = 3e5 (166)
    # and 5e5 (206, Fig. 7.10): the second run stops early (status 1, success False)
    res = bifurcation(get_model("threads", FIG_7_9), "kc", [3e5, 5e5], out_dir=tmp_path, workers=1,
                      options={"max_events": 186}, **SHORT)
    assert [f["value"] for f in res.failed] == [5e5]
    assert res.failed[0]["error"].startswith("SolverError: ") and "status 1" in res.failed[0]["error"]
    assert np.isnan(res.dominant_frequency_hz[1]) and res.poincare[1].size == 0
    assert res.to_dict()["dominant_frequency_hz"][1] is None
    # the point that succeeded is the same as without the option
    assert res.errors[0] is None and res.poincare[0].tolist() == fig79.poincare[0].tolist()


def test_invalid_inputs_name_the_option():
    model = get_model("threads", FIG_7_9)
    with pytest.raises(ParameterError, match="k1: does not enter the 'threads' model"):
        bifurcation(model, "k1", [1e7, 1e8], **SHORT)
    with pytest.raises(ParameterError, match="discard: must satisfy 0 <= discard < t_end"):
        bifurcation(model, "kc", [1e5], t_end=1.0, discard=1.0)
    with pytest.raises(ParameterError, match="ic: unknown state 'y3'"):
        bifurcation(model, "kc", [1e5], ic={"y3": 1.0}, **SHORT)
    with pytest.raises(ParameterError, match="strictly increasing"):
        bifurcation(model, "kc", [2e5, 1e5], **SHORT)
    with pytest.raises(ParameterError, match="kc: must be positive"):
        bifurcation(model, "kc", [-1.0, 1e5], **SHORT)


def test_amplitude_map_grid_lines_and_linear_verdict(tmp_path):
    from leadscrew import polynomials

    # Fig. 7.15 drive (m = 5, kc = 2e7) and initial condition, a 2 x 2 corner of the grid
    d = Drive(m=5.0, kc=2e7)
    ic = {"y1dot": -d.Omega / 10, "y2dot": -d.Omega / 10}
    c, cc = [1e-5, 1e-4], [1.0, 10.0]
    amap = amplitude_map(get_model("threads", d), ("c", c), ("cc", cc), ic=ic, out_dir=tmp_path, workers=2,
                         **SHORT)
    assert isinstance(amap, AmplitudeMap) and amap.mean_amplitude_rad.shape == (2, 2)
    # exact verdict of the linear model at each grid point agrees with the sign of the abscissa
    for i, j in np.ndindex(2, 2):
        poly = get_model("threads", d.replace(c=c[j], cc=cc[i])).characteristic_polynomial()
        unstable = polynomials.classify(poly) == polynomials.UNSTABLE
        assert unstable == (amap.spectral_abscissa[i, j] > 0)
    # a row is a bifurcation diagram in c at fixed cc, with the map's own numbers
    row = amap.row(1)
    assert row.param == "c" and row.drive.cc == 10.0
    np.testing.assert_array_equal(row.mean_amplitude_rad, amap.mean_amplitude_rad[1])
    col = amap.column(0)
    assert col.param == "cc" and col.drive.c == 1e-5
    np.testing.assert_array_equal(col.dominant_frequency_hz, amap.dominant_frequency_hz[:, 0])
    back = load_sweep(tmp_path)
    assert back.to_dict() == amap.to_dict()
    ds = back.to_xarray()
    assert ds["mean_amplitude_rad"].dims == ("cc", "c") and ds["mean_amplitude_rad"].attrs["units"] == "rad"
    assert len(amap.plot(row=1, column=0).lines) >= 1
    assert len(amap.plot_lines(1, 0).axes.flat) == 2
