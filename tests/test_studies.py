"""The studies reproduce the chapter's numbers (physics.rst, checks) and write their figures.

Each study runs as `leadscrew study NAME` runs it. The nonlinear sweeps of Figs. 7.9, 7.11,
7.13 (200 kc values, with 12 s and 22 s runs of Fig. 7.13: about a minute on two cores),
7.15 (60 x 60: about 7 minutes) and 7.16 are marked slow, so the default run never starts
them; CI runs the Fig. 7.9 one (`make test-slow-ci`).
"""

from __future__ import annotations

import contextlib
import io

import pytest

from leadscrew.studies import get_study


def run(name, tmp_path):
    with contextlib.redirect_stdout(io.StringIO()) as printed:
        result = get_study(name).run(tmp_path)
    assert printed.getvalue().strip(), "a study prints its numbers beside the chapter's"
    for png in tmp_path.rglob("*.png"):
        assert png.stat().st_size > 10_000, f"{png.name} looks empty"
    assert any(tmp_path.rglob("*.png"))
    return result


def test_fig7_01_flutter_boundary_tangent_to_mu_tan_lam(tmp_path):
    r = run("fig7_01", tmp_path)
    # physics.rst, checks: tangent at kc = m k / I = 1.60e6; no instability below mu = tan(lam) (Lemma 7.1)
    assert r["tangent_kc_closed_form"] == pytest.approx(1.60e6, rel=3e-3)
    assert r["tan_lam"] < r["lowest_unstable_mu"] < 1.01 * r["tan_lam"]


def test_fig7_03_g0_and_flutter_onset_m15(tmp_path):
    r = run("fig7_03", tmp_path)
    assert round(r["mu_G0_zero"], 4) == 0.1784  # physics.rst, checks
    assert r["flutter_onset_kc_mu_0.218"] == pytest.approx(9.66e5, rel=5e-4)


@pytest.mark.parametrize(("name", "key", "value", "rel"), [
    ("fig7_04", "onset", 9.66e5, 5e-4),  # physics.rst, checks (chapter 9.65e5)
    ("fig7_08", "overdamped_below", 1.96e5, 3e-3),  # chapter, Sect. 7.2.4
])
def test_eigenvalue_sweeps(tmp_path, name, key, value, rel):
    assert run(name, tmp_path)[key] == pytest.approx(value, rel=rel)


def test_fig7_02_coalescence_is_the_closed_form_boundary(tmp_path):
    r = run("fig7_02", tmp_path)
    lo, hi = r["flutter_kc_closed_form"]
    assert r["unstable"][0] == pytest.approx([lo, hi], rel=1e-6)


@pytest.mark.parametrize("name", ["fig7_05", "fig7_07"])
def test_damped_maps_change_the_stable_region(tmp_path, name):
    r = run(name, tmp_path)
    if name == "fig7_05":  # the chapter: this damping reduces the stability region
        assert r["destabilized"] > 0.1 and r["stabilized"] < 0.01
    else:  # the chapter: the stable region now extends beyond the undamped instability region
        assert r["stabilized"] > 0.05


def test_fig7_10_limit_cycle_above_upper_eigenfrequency(tmp_path):
    r = run("fig7_10", tmp_path)
    # the chapter (Sect. 7.4.1): stick-slip, frequency above the upper damped eigenfrequency
    assert r["dominant_frequency_hz"] > r["upper_damped_eigenfrequency_hz"]
    assert 0.05 < r["stick_fraction"] < 0.5
    assert len(r["poincare_values"]) == 2  # period one: one value on each side


def test_fig7_14_period_doubling(tmp_path):
    r = run("fig7_14", tmp_path)
    assert r["kc=400000"]["period"] == 2 and r["kc=250000"]["period"] == 2


def test_fig7_17_and_7_18_3dof(tmp_path):
    r = run("fig7_17", tmp_path)
    assert r["all_mode_coupling"]
    # for large k1 the 3-DOF instability range is the 2-DOF one (7.25), within 2 %
    assert r["unstable_runs_top_row"][0] == pytest.approx(r["flutter_kc_2dof"], rel=0.02)
    r = run("fig7_18", tmp_path / "18")
    assert all(a > 0.95 for a in r["symmetry_agreement"])  # (kc, cc) and (k1, c1) act alike (Sect. 7.3)


def test_damper_sizing_study(tmp_path):
    r = run("fig_damper_sizing", tmp_path)
    assert r["margin_1_per_s"] > 0 > r["nominal_margin_1_per_s"]
    assert r["margin_1_per_s"] >= r["grid_best"]["worst_case_alpha"]
    assert abs(r["margin_1_per_s"] - r["claimed_margin_1_per_s"]) <= 0.01 * r["margin_1_per_s"]


@pytest.mark.slow
def test_fig7_09_11_13_bifurcation(tmp_path):
    r = run("fig7_09", tmp_path)
    # physics.rst, checks unstable ranges; the vibration lives where steady sliding is unstable
    ranges = {"7.9": (2.18e5, 6.64e5), "7.11": (7.14e4, 7.21e5), "7.13": (1.84e5, 7.82e5)}
    for fig, (lo, hi) in ranges.items():
        entry = r[fig]
        assert entry["failed"] == 0
        (u_lo, u_hi), = entry["unstable_kc"]
        assert u_lo == pytest.approx(lo, rel=3e-3) and u_hi == pytest.approx(hi, rel=3e-3)
    # Fig. 7.9b: the frequency leaves the eigenfrequencies and exceeds the upper one
    assert r["7.9"]["dominant_above_upper_eigenfrequency_kc"] is not None
    # Fig. 7.13: period doubling starts near 1.8e5
    assert r["7.13"]["four_or_more_poincare_values_kc"][0] < 2.5e5
    # measured at 200 kc values: 2.07e5 .. 5.23e5 from the 4 s window and from 12 s and 22 s runs
    # alike (the orbits of fig7_13_orbits: 2.07e5 .. 5.365e5); only kc = 7.75e5 still settles at 4 s
    r13 = r["7.13"]
    for window in ("4 s", "12 s", "22 s"):
        got = r13["four_or_more_poincare_values_kc_by_run"][window]
        assert got == pytest.approx([2.07e5, 5.23e5], rel=5e-3)
    assert r13["transient_at_4s_kc"] == [pytest.approx(7.75e5, rel=5e-3)]
    assert r13["changed_from_12_to_22s_kc"] == [] and r13["failed_long"] == 0


@pytest.mark.slow
def test_fig7_15_amplitude_map(tmp_path):
    r = run("fig7_15", tmp_path)
    assert r["undamped_natural_frequencies_hz"] == pytest.approx([147.9, 195.0], abs=0.05)  # spec 5
    assert r["failed"] == 0
    # vibration lives where steady sliding is unstable: far larger amplitudes there
    assert r["mean_amplitude_range_rad"][1] > 10 * r["max_mean_amplitude_linearly_stable_rad"]


@pytest.mark.slow
def test_fig7_16_bifurcation_lines(tmp_path):
    r = run("fig7_16", tmp_path)
    # the chapter: multi-period and chaotic motion along both lines
    assert all(v["values_with_more_than_4"] > 0 for v in r.values())


def test_fig_stribeck_map_negative_slope_beside_mode_coupling(tmp_path):
    r = run("fig_stribeck_map", tmp_path)
    # the low-speed region is unstable by negative slope, a little below the speed where mu'_ss = 0
    assert r["omega_negative_slope_boundary"] == pytest.approx(4.556, rel=1e-3)
    assert r["omega_zero_slope"] == pytest.approx(4.900, rel=1e-3)
    assert r["omega_negative_slope_boundary"] < r["omega_zero_slope"]
    assert r["verdict_with_and_without_slope"] == ["unstable", "stable"]
    # mode coupling onset at the default speed moves with mu_ss = mu + mu_v v_ss only
    assert r["mode_coupling_onset_kc"] == pytest.approx(5.101e5, rel=1e-3)
    assert r["mode_coupling_onset_kc_constant_mu"] == pytest.approx(5.506e5, rel=1e-3)
    assert r["mechanisms_drawn"] == [1, 8]  # mode coupling, negative slope: each drawn, each in the legend
    assert r["negative_slope_fraction"] > 0.2 and r["mode_coupling_fraction"] > 0.5


@pytest.mark.slow
def test_fig7_13_orbits_continuation(tmp_path):
    r = run("fig7_13_orbits", tmp_path)
    # the Fig. 7.9 branch: grazing at the lower linear boundary, a fold 0.07 % above the upper one
    r9 = r["7.9"]
    assert r9["branch_ends"] == {"lower": "sequence-change", "upper": "fold"}
    assert r9["branch_kc"][0] == pytest.approx(r9["linear_unstable_kc"][0], rel=2e-6)
    assert r9["branch_kc"][1] == pytest.approx(6.6483e5, rel=1e-4)
    assert r["7.11"]["coexistence_kc"] == []
    # Fig. 7.13: stick-slip beyond both linear boundaries; four Poincare values without a flip
    r13 = r["7.13"]
    assert r13["branch_ends"] == {"lower": "fold", "upper": "fold"}
    assert r13["branch_kc"][0] == pytest.approx(1.63357e5, rel=1e-4)
    assert r13["branch_kc"][1] == pytest.approx(8.90176e5, rel=1e-4)
    assert r13["period_doubling_bifurcations"] == [] and r13["most_negative_real_multiplier"] > -1
    lo, hi = r13["four_poincare_values_kc"]
    assert lo == pytest.approx(2.07e5, rel=0.02) and hi == pytest.approx(5.365e5, rel=1e-3)
    assert r["coexistence_families"] == ["7.9", "7.13"]
    # the folds are passed: unstable cycles between the linear boundary (7.9) and the fold
    assert r9["folds_passed_kc"] == [pytest.approx(6.6483e5, rel=1e-4)]
    (u0, u1), = r9["unstable_kc"]
    assert r9["linear_unstable_kc"][1] * (1 - 1e-6) < u0 < u1 <= r9["branch_kc"][1]
    # the branch point at the fold (its multiplier 1 within the fold's location) bounds both sides: the
    # unstable cycle, the stable orbits and the coexistence band all reach the fold, whichever side of 1
    # its computed multiplier falls on
    fold, = r9["folds_passed_kc"]
    assert u1 == pytest.approx(fold, rel=1e-5) and r9["stable_kc"][1] == pytest.approx(fold, rel=1e-5)
    (c0, c1), = r9["coexistence_kc"]
    assert c0 == pytest.approx(r9["linear_unstable_kc"][1]) and c1 == pytest.approx(fold, rel=1e-5)
    # beyond the chapter: a period doubling switched to its stable period-2 branch
    pd = r["period_doubling_family"]
    assert pd["period_doubling_kc"] == [pytest.approx(950335.9, rel=1e-6)] and pd["branch_switched"]
    assert pd["period_2_stable"] and pd["period_ratio_at_the_doubling"] == pytest.approx(2.0, rel=1e-4)

def test_fig_stribeck_stick_slip_grows_from_the_negative_slope_into_stick_slip(tmp_path):
    r = run("fig_stribeck_stick_slip", tmp_path)
    # Omega = 4 rad/s lies in the negative-slope region of fig_stribeck_map (below 4.556 rad/s at kc = 1e5)
    assert r["v_ss"] == pytest.approx(2.082e-2, rel=1e-3) and r["dmu_ss"] == pytest.approx(-0.3071, rel=1e-3)
    assert r["max_real_eigenvalue"] == pytest.approx(103.98, rel=1e-3)
    assert r["max_real_eigenvalue_without_slope"] == pytest.approx(-10.78, rel=1e-3)
    # a stick-slip cycle on IDAS: stuck about two thirds of the time, two Poincare values (one per side)
    assert r["success"] and r["backend"] == "idas"
    assert r["stick_fraction"] == pytest.approx(0.685, abs=0.01)
    assert r["dominant_frequency_hz"] == pytest.approx(43.13, rel=1e-2)
    assert r["amplitude_rad"] == pytest.approx(0.03779, rel=1e-3)
    assert r["poincare_values"] == pytest.approx([-0.03779, 0.03039], abs=2e-5)
    # slip runs down the falling branch from mu_s and past v_ss up the viscous one
    assert 4 * r["v_ss"] < r["max_slip_speed"] < 8 * r["v_ss"]
