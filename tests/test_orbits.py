"""Periodic orbits: shooting, Floquet multipliers against simulations, the orbit command."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from leadscrew import Drive, ParameterError, get_model
from leadscrew.orbits import periodic_orbit
from leadscrew.orbits._shooting import Shooter
from leadscrew.orbits.orbit import MAX_PERIOD_K, RETURN_TOL, check_orbit_model, detect_period
from leadscrew.simulation import simulate
from leadscrew.simulation._dae import get_system
from leadscrew.simulation._exact import mode_flow
from poincare import return_map_jacobian, section_returns

FIG_7_10 = dict(m=1.0, c=4e-4, cc=1e2, kc=5e5)


@pytest.fixture(scope="module")
def fig710():
    model = get_model("threads", Drive(**FIG_7_10))
    return model, periodic_orbit(model, t_end=1.0)


def _shooter(model):
    return Shooter(get_system(model, "book", 1e-8, 1e-10), float(model.drive.mu))


def test_fig_7_10_orbit_matches_the_long_run(fig710):
    model, orbit = fig710
    assert orbit.success, orbit.message
    assert orbit.residual < 1e-10
    assert orbit.sequence == ("slip+", "stick", "slip+") and orbit.period_k == 1
    # second method: the last switches and Poincare points of the 4 s brute-force run
    res = simulate(model, t_end=4.0, backend="exact")
    starts = [e.time for e in res.events if e.to_mode == "stick"]
    assert orbit.period_s == pytest.approx(starts[-1] - starts[-2], rel=1e-9)
    assert orbit.frequency_hz == pytest.approx(1 / orbit.period_s)
    p = np.array(res.poincare(3.9))
    np.testing.assert_allclose(sorted(orbit.poincare), [p.min(), p.max()], rtol=1e-9)
    assert orbit.amplitude_rad == pytest.approx(np.abs(res.y[res.t > 3.9, 0]).max(), rel=1e-6)
    # the trivial multiplier is 1 (the flow direction), set apart; one exact zero from the stick phase
    assert abs(orbit.trivial_multiplier - 1) < 1e-9
    assert orbit.stick_collapsed == 1 and abs(orbit.multipliers[-1]) < 1e-12
    assert orbit.stable and abs(orbit.multipliers[0]) < 1
    # the monodromy has the trivial multiplier too, with the flow direction as eigenvector
    lam = np.linalg.eigvals(orbit.monodromy)
    assert np.min(np.abs(lam - 1)) < 1e-9
    np.testing.assert_allclose(np.sort_complex(lam[np.argsort(np.abs(lam - 1))[1:]]),
                               np.sort_complex(orbit.multipliers), atol=1e-9)


def test_multipliers_match_finite_differences_of_the_simulated_poincare_map(fig710):
    # second method: central differences of the return map of runs of the hybrid driver (which
    # locates the switches itself), in the section coordinates y1, y2, y2'
    model, orbit = fig710
    shooter = _shooter(model)
    inv = np.argsort(model.state_order)
    J = return_map_jacobian(shooter, orbit.x0[inv], orbit.period_s, np.abs(orbit.y).max(axis=0)[inv], 1e-6)
    fd = np.linalg.eigvals(J)
    fd = fd[np.argsort(-np.abs(fd))]
    np.testing.assert_allclose(fd, orbit.multipliers, atol=1e-6)


def test_product_of_a_slip_segments_multipliers_is_the_exponential_of_its_trace(fig710):
    # Liouville: over a pure-slip segment det(transition) = exp(trace(A) tau); the slip segment of the
    # orbit is its last piece followed by its first (the section cuts it)
    model, orbit = fig710
    system = get_system(model, "book", 1e-8, 1e-10)
    flow = mode_flow(system, "slip", 1.0)
    tau = orbit.durations_s[-1] + orbit.durations_s[0]
    Phi = flow.transition(orbit.durations_s[0]) @ flow.transition(orbit.durations_s[-1])
    eig = np.linalg.eigvals(Phi)
    assert np.prod(eig).real == pytest.approx(np.exp(np.trace(flow.A) * tau), rel=1e-9)
    assert abs(np.prod(eig).imag) < 1e-12
    # the whole orbit: a stick phase makes the product of the multipliers (and det M) zero
    assert abs(np.prod(orbit.multipliers)) < 1e-12 and abs(np.linalg.det(orbit.monodromy)) < 1e-12


def test_a_perturbed_run_is_attracted_at_the_rate_of_the_largest_multiplier(fig710):
    model, orbit = fig710
    shooter = _shooter(model)
    inv = np.argsort(model.state_order)
    x0 = orbit.x0[inv]
    # the eigenvector of the largest multiplier of the Poincare map, on the section (y1' = 0)
    lam1 = orbit.multipliers[0]
    assert abs(lam1.imag) < 1e-12
    n2 = x0.size
    e = np.zeros(n2)
    e[shooter.sec] = 1.0
    f0 = shooter.rate(shooter.run.initial_mode(x0, 0.0), x0)
    P = (np.eye(n2) - np.outer(f0, e) / (e @ f0)) @ orbit.monodromy
    w, V = np.linalg.eig(P[np.ix_(shooter.keep, shooter.keep)])
    v = np.zeros(n2)
    v[shooter.keep] = np.real(V[:, np.argmin(np.abs(w - lam1))])
    scale = np.abs(orbit.y).max(axis=0)[inv]
    v *= 1e-5 / np.max(np.abs(v) / scale)
    ret = section_returns(shooter, x0 + v, 12.5 * orbit.period_s)
    d = np.max(np.abs(ret - x0) / scale, axis=1)
    rates = d[1:] / d[:-1]
    np.testing.assert_allclose(rates[:8], abs(lam1), rtol=1e-3)
    assert d[-1] < 2e-6 * abs(lam1) ** 6


def test_an_irregular_run_tries_every_period_nearest_return_first():
    # last return 1.0; the returns 1, 2, 3, 4 crossings before it are 0.5, 0.2, 0.05, 0.3 away: none within
    # RETURN_TOL, so every k is a candidate, nearest first; a return within RETURN_TOL is the only one
    x, idx, scale = np.array([[1.3], [1.05], [1.2], [1.5], [1.0]]), np.arange(5), np.ones(1)
    got = detect_period(x, idx, scale, None)
    assert [k for k, _ in got] == [3, 2, 4, 1]
    np.testing.assert_allclose([d for _, d in got], [0.05, 0.2, 0.3, 0.5])
    x[2] = 1.0 + RETURN_TOL / 10
    assert detect_period(x, idx, scale, None) == [(2, pytest.approx(RETURN_TOL / 10))]
    assert [k for k, _ in detect_period(x, idx, scale, 4)] == [4]


def test_the_default_drives_irregular_motion_wanders_near_an_unstable_orbit():
    # the default drive's run is irregular: no return within RETURN_TOL. The nearest return's period
    # need not converge; a farther one does, an unstable cycle (a multiplier outside the unit circle)
    # with the stick phase's collapsed direction, periodic to 1e-10 on the re-run
    orbit = periodic_orbit(get_model("threads"))
    assert orbit.success and orbit.residual < 1e-10 and not orbit.stable
    assert abs(orbit.multipliers[0]) > 1 and orbit.stick_collapsed >= 1
    assert float(orbit.message.split("return distance ")[1].split()[0]) > RETURN_TOL


def test_an_irregular_run_whose_every_period_fails_says_which_were_tried(monkeypatch):
    # every Newton made to fail on the default drive's irregular start: the message is the nearest
    # return's, and names the seven other periods tried after it
    from leadscrew.orbits import orbit as orbit_module

    monkeypatch.setattr(orbit_module, "finish", lambda model, *a, **kw: orbit_module._failure(model, {})(
        "Newton did not converge (forced)"))
    res = periodic_orbit(get_model("threads"))
    assert not res.success and res.message.startswith("Newton did not converge (forced); periods ")
    tried = [int(k) for k in res.message.split("; periods ")[1].split(" (farther")[0].split(", ")]
    assert len(set(tried)) == MAX_PERIOD_K - 1 and set(tried) <= set(range(1, MAX_PERIOD_K + 1))


def test_period_two_orbit_of_the_fig_7_13_family():
    # Fig. 7.13 (c = 5e-5, cc = 10): period doubling for kc inside 1.8e5 .. 5.7e5
    model = get_model("threads", Drive(m=1.0, c=5e-5, cc=10.0, kc=3e5))
    orbit = periodic_orbit(model, t_end=2.0)
    assert orbit.success, orbit.message
    assert orbit.period_k == 2 and orbit.residual < 1e-10
    assert len(orbit.poincare) == 4 and len(set(np.round(orbit.poincare, 6))) == 4


def test_a_shorter_orbit_traversed_k_times_is_not_reported_as_one_of_k_returns():
    # c = 1e-5, cc = 100, kc = 1.02e6 (past the period doubling at 9.5e5): a 4 s start has not settled
    # and lies near the unstable period-1 cycle, on which Newton with k = 2 (or 4) converges traversed
    # 2 (or 4) times: its returns coincide, and the result says so instead of calling it a period-2
    # orbit (with the period-1 orbit's multiplier squared); a 20 s start lands on the genuine cycle
    model = get_model("threads", Drive(m=1.0, c=1e-5, cc=100.0, kc=1.02e6))
    for k in (2, 4):
        o = periodic_orbit(model, t_end=4.0, period_k=k)
        assert not o.success
        assert f"an orbit of 1 return(s) to the section traversed {k} times, not one of {k}" in o.message
    one = periodic_orbit(model, t_end=4.0)
    assert one.success and one.period_k == 1 and not one.stable
    o = periodic_orbit(model, t_end=20.0, period_k=2)
    assert o.success and o.stable and o.period_k == 2, o.message
    top = sorted(p for p in o.poincare if p > 0)
    assert len(top) == 2 and top[1] - top[0] > 5e-5  # two distinct maxima of y1 (0.064891, 0.064990)
    assert o.period_s == pytest.approx(2 * one.period_s, rel=1e-3)
    four = periodic_orbit(model, t_end=20.0, period_k=4)
    assert not four.success and "an orbit of 2 return(s) to the section traversed 2 times" in four.message


def test_a_start_that_decays_to_steady_sliding_is_reported(cli):
    model = get_model("threads", Drive(m=1.0, c=4e-4, cc=1e2, kc=1e5))
    orbit = periodic_orbit(model, t_end=1.0)
    assert not orbit.success and "decays to steady sliding" in orbit.message
    code, out, _ = cli("orbit", "--set", "m=1", "--set", "c=4e-4", "--set", "kc=1e5", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["success"] is False and "steady sliding" in data["message"] and data["period_s"] is None


def test_orbit_command_prints_the_issue_keys(cli, tmp_path):
    png = tmp_path / "orbit.png"
    code, out, err = cli("orbit", "--set", "m=1", "--set", "c=4e-4", "--set", "cc=100", "--set", "kc=5e5",
                         "--json", "--plot", str(png))
    assert code == 0, err
    data = json.loads(out)
    assert list(data) == ["period_s", "frequency_hz", "sequence", "amplitude_rad", "poincare", "multipliers",
                          "stable", "residual", "success", "message"]
    assert data["success"] and data["stable"] and data["residual"] < 1e-10
    assert data["sequence"] == ["slip+", "stick", "slip+"]
    assert data["period_s"] == pytest.approx(9.3556692866e-3, rel=1e-9)
    assert data["multipliers"][0][0] == pytest.approx(0.69004400914, rel=1e-8)
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("argv, name", [
    (["--period-k", "9"], "period_k"),
    (["--period-k", "0"], "period_k"),
    (["--set", "k1=1e6"], "k1"),
    (["--set", "T0=0.01"], "T0"),
    (["--set", "F0=1"], "F0"),
    (["--ic", "y7=1"], "ic"),
    (["--t-end", "-1"], "t_end"),
])
def test_bad_orbit_input_is_one_line_and_exit_2(cli, argv, name):
    code, out, err = cli("orbit", "--set", "m=1", *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and name in err


def test_velocity_dependent_friction_is_accepted_t0_is_refused():
    # mu(v) (v_s, mu_v) makes the slip modes non-affine: accepted now (IDAS sensitivities,
    # tests/test_orbits_stribeck.py); what the engine does not know is still named
    for extra in (dict(v_s=1e-2, mu_s=0.28), dict(mu_v=0.1)):
        check_orbit_model(get_model("threads", Drive(**FIG_7_10, **extra)))
    with pytest.raises(ParameterError) as err:
        check_orbit_model(get_model("threads", Drive(**FIG_7_10, v_s=1e-2, mu_s=0.28, T0=0.01)))
    assert err.value.name == "T0"


def test_plot_has_the_orbit_stick_segments_and_the_unit_circle(fig710):
    _, orbit = fig710
    h = orbit.plot()
    labels = [t.get_text() for t in h.axes.flat[0].get_legend().get_texts()]
    assert "slip" in labels and any(lab.startswith("stick") for lab in labels)
    labels1 = [t.get_text() for t in h.axes.flat[1].get_legend().get_texts()]
    assert "unit circle" in labels1
    stick = h.lines[1].get_ydata()
    assert np.nanmax(np.abs(np.asarray(stick) + 40.0)) < 1e-9  # stick is y1' = -Omega


# ------------------------------------------------------------------ continuation
FIG_7_9 = dict(m=1.0, c=4e-4, cc=1e2)


@pytest.fixture(scope="module")
def fig79_model():
    return get_model("threads", Drive(**FIG_7_9))


def test_the_fig_7_9_branch_passes_its_fold_just_past_the_linear_stability_boundary(fig79_model):
    from leadscrew.loci import unstable_intervals
    from leadscrew.orbits import continuation

    (_, upper), = unstable_intervals(fig79_model, "kc", 1e4, 1e6, log=True)
    res = continuation(fig79_model, "kc", 6.5e5, 6.7e5, min_points=10)
    folds = [b for b in res.bifurcations if b["type"] == "fold"]
    assert len(folds) == 1, res.message
    fold = folds[0]
    # second method: the natural-parameter continuation this one replaced found the last parameter-fixed
    # Newton to converge below the fold at 664833.167 (a lower bound within 1e-6)
    assert fold["value"] == pytest.approx(664833.17, rel=1e-6)
    # a multiplier at +1 where the stable branch turns back, beyond the linear boundary (6.6436e5):
    # stable stick-slip coexists with stable steady sliding in between
    assert abs(fold["multiplier"] - 1) < 1e-3
    assert upper * 1.0003 < fold["value"] < upper * 1.002
    # the branch goes through the fold (one branch, arclength order): stable up to it, unstable after it
    # (a real multiplier above 1), running back to the linear boundary
    assert set(res.branch) == {0}
    i_f = int(np.argmax(res.values))
    assert 0 < i_f < res.values.size - 1
    assert fold["value"] * (1 - 1e-6) < res.values[i_f] <= fold["value"] * (1 + 1e-9)
    assert np.all(np.diff(res.values[:i_f + 1]) > 0) and np.all(np.diff(res.values[i_f:]) < 0)
    assert res.stable[:i_f].all() and not res.stable[i_f + 1:].any()
    lead = np.array([m[0] for m in res.multipliers])
    after = np.arange(res.values.size) > i_f
    assert np.all((lead.real[after] > 1) & (np.abs(lead.imag[after]) < 1e-12))
    # where the stick phase of the unstable cycle vanishes (it grazes y1' = -Omega at the Hopf point)
    graze = [b for b in res.bifurcations if b["type"] == "sequence-change"]
    assert len(graze) == 1 and abs(graze[0]["value"] - upper) < 2e-6 * upper
    assert graze[0]["shortest_piece"][0] == "stick" and graze[0]["shortest_piece"][1] < 1e-5
    # both sides of the fold at one parameter value: a stable and an unstable cycle coexist with stable
    # sliding, the stable one larger (the unstable one is the threshold a disturbance must cross)
    amp = (np.interp(6.646e5, res.values[:i_f + 1], res.amplitude_rad[:i_f + 1]),
           np.interp(6.646e5, res.values[i_f:][::-1], res.amplitude_rad[i_f:][::-1]))
    assert amp[0] > amp[1] > 0


def test_the_tangent_is_the_direction_of_the_branch():
    # second method for R_s (the parameter derivative of the shooting residual) and the tangent: the chord
    # between two converged orbits 1e-4 apart in kc, against the tangent from the central difference
    from leadscrew.orbits import continuation as cont_mod
    from leadscrew.orbits.continuation import _Branch, _point, _scale_of

    cont = __import__("importlib").import_module(cont_mod.__module__)
    br = _Branch(Drive(**FIG_7_9), "threads", "kc", "book", None, (float, float), (4e5, 5e5))
    _, a, sh = br.restart(4.5e5, np.array([0.0, 0.0, -20.0, 0.0]), 1.0, None)
    pa = _point(br, 4.5e5, br.correct(4.5e5, a.chain, 1, _scale_of(a.chain.x0, a.states))[0], a, sh, None,
                0.0)
    ob, b = br.correct(4.5e5 + 10.0, a.chain, 1, pa.sc[:4])
    chord = np.concatenate([b.chain.x0 - a.chain.x0, b.chain.tau - a.chain.tau, [10.0]]) / pa.sc
    np.testing.assert_allclose(pa.t, chord / np.linalg.norm(chord), atol=1e-4)
    # the quadratic through three Shooters (the walk's R_s) against the central difference
    c_s = 4.5e5 + 20.0
    oc, c = br.correct(c_s, b.chain, 1, pa.sc[:4])
    pb = _point(br, 4.5e5 + 10.0, ob, b, br.shooter(br.model(4.5e5 + 10.0)), pa, 1.0)
    pc = _point(br, c_s, oc, c, br.shooter(br.model(c_s)), pb, 2.0)
    fd = cont._param_derivative(br, c.chain, c_s, pc.sc[:4])
    np.testing.assert_allclose(pc.Rs, fd, atol=1e-7 * np.abs(fd).max())
    assert not pc.exact and pc.t @ pb.t * pb.sc @ pb.sc > 0


def test_the_fig_7_9_branch_ends_by_grazing_at_the_lower_linear_boundary(fig79_model):
    from leadscrew.loci import unstable_intervals
    from leadscrew.orbits import continuation

    (lower, _), = unstable_intervals(fig79_model, "kc", 1e4, 1e6, log=True)
    res = continuation(fig79_model, "kc", 2.1e5, 2.3e5, min_points=10)
    change = [b for b in res.bifurcations if b["type"] == "sequence-change"]
    assert len(change) == 1
    b = change[0]
    # the stick phase shrinks to nothing: the cycle grazes y1' = -Omega where steady sliding loses
    # stability (in slip the modes are linear, so the cycle needs stick: no stick-slip below it)
    assert b["shortest_piece"][0] == "stick" and b["shortest_piece"][1] < 1e-5
    assert abs(b["value"] - lower) < 2e-6 * lower
    assert res.values.min() > lower * (1 - 1e-7) and res.stable.all()  # the graze is located to ~1e-8
    # along the branch the amplitude grows with kc (Fig. 7.9) and the period matches single orbits
    i = int(np.argmax(res.values))
    one = periodic_orbit(get_model("threads", Drive(**FIG_7_9, kc=float(res.values[i]))), t_end=2.0)
    assert one.success, one.message
    assert res.period_s[i] == pytest.approx(one.period_s, rel=1e-9)
    np.testing.assert_allclose(res.multipliers[i], one.multipliers, atol=1e-8)
    assert np.all(np.diff(res.amplitude_rad[np.argsort(res.values)]) > 0)


def test_a_torus_bifurcation_is_located_where_a_complex_pair_leaves_the_unit_circle():
    # beyond the chapter: c = 2e-5, cc = 10 loses stability of its stick-slip cycle to a complex pair
    from leadscrew.orbits import continuation

    model = get_model("threads", Drive(m=1.0, c=2e-5, cc=10.0))
    res = continuation(model, "kc", 1.6e5, 1.75e5, min_points=10)
    tori = [b for b in res.bifurcations if b["type"] == "torus"]
    assert len(tori) == 1
    b = tori[0]
    z = b["multiplier"]
    # |multiplier| = 1 at the located value: d|m|/dkc ~ 1.6e-5 per N/m, so 1e-5 means ~1e-6 relative
    assert abs(abs(z) - 1) < 1e-5 and abs(z.imag) > 0.5
    assert b["value"] == pytest.approx(1.668209e5, rel=1e-6)
    below, above = res.values < b["value"], res.values > b["value"]
    assert res.stable[below].all() and not res.stable[above].any()
    lead = np.array([m[0] for m in res.multipliers])
    assert np.all(np.abs(lead[above].imag) > 0.01)  # a complex pair outside, not a real multiplier


def test_bifurcation_types_from_the_multiplier_that_crossed():
    from leadscrew.orbits.continuation import _kind

    assert _kind(np.array([-1.02, 0.3]))[0] == "period-doubling"
    assert _kind(np.array([1.01, 0.3]))[0] == "fold"
    assert _kind(np.array([0.6 + 0.81j, 0.6 - 0.81j]))[0] == "torus"
    # the one that crossed is the unstable multiplier nearest the circle, not the largest
    assert _kind(np.array([1.8, -1.01, 0.2])) == ("period-doubling", -1.01 + 0j)


def test_continuation_command_json_and_bad_input(cli, tmp_path):
    code, out, err = cli("continuation", "--set", "m=1", "--set", "c=4e-4", "--set", "cc=100",
                         "--param", "kc", "--range", "4e5", "4.2e5", "--min-points", "5", "--json", "--plot",
                         str(tmp_path / "b.png"))
    assert code == 0, err
    data = json.loads(out)
    assert list(data) == ["param", "points", "bifurcations"] and data["param"] == "kc"
    assert len(data["points"]) >= 5 and data["bifurcations"] == []
    p = data["points"][0]
    assert list(p) == ["kc", "period_s", "amplitude_rad", "poincare", "multipliers", "stable", "sequence"]
    assert p["sequence"] == ["slip+", "stick", "slip+"] and p["stable"] is True
    for argv, name in ((["--param", "k1", "--range", "1e6", "2e6"], "k1"),
                       (["--param", "kc", "--range", "-1", "2e5"], "kc = -1"),
                       (["--param", "kc", "--range", "3e5", "2e5"], "LO < HI"),
                       (["--param", "kc", "--range", "2e5", "3e5", "--period-k", "9"], "period_k")):
        code, out, err = cli("continuation", "--set", "m=1", *argv)
        assert code == 2 and out == "" and err.count("\n") == 1 and name in err


def test_stick_slip_coexists_with_stable_steady_sliding_beyond_the_fig_7_13_boundary():
    # kc = 8.5e5 lies above the linear boundary 7.83e5 of Fig. 7.13's family but below the fold the
    # continuation finds (8.90e5): the chapter's small start decays, a large one ends on a stable cycle
    from leadscrew.loci import unstable_intervals

    model = get_model("threads", Drive(m=1.0, c=5e-5, cc=10.0, kc=8.5e5))
    (_, upper), = unstable_intervals(model, "kc", 1e4, 1e6, log=True)
    assert upper < 8.5e5
    small = periodic_orbit(model, t_end=1.0)
    assert not small.success
    res = simulate(model, t_end=2.0, backend="exact")
    # no stick after the first half second, and the slip oscillation decays (steady sliding is stable)
    assert not [e for e in res.events if e.time > 0.5]
    late, early = (np.abs(res.y[(res.t > a) & (res.t <= a + 0.5), 0]).max() for a in (1.5, 1.0))
    rate = float(np.max(model.linearize().eigenvalues.real))  # < 0: the slowest linear mode decays
    assert late / early == pytest.approx(np.exp(0.5 * rate), rel=0.1)
    large = periodic_orbit(model, t_end=1.0, ic={"y1": -0.1})
    assert large.success and large.stable and large.residual < 1e-10
    assert large.multipliers[0] == pytest.approx(0.7486385, abs=1e-6)
    assert large.amplitude_rad == pytest.approx(0.0505904479, rel=1e-8)


# a family with a period doubling (beyond the chapter: c = 1e-5, cc = 100): the orbit's multiplier goes
# through -1 near kc = 9.5e5 and a stable period-2 orbit takes over
PD_FAMILY = dict(m=1.0, c=1e-5, cc=100.0)


@pytest.fixture(scope="module")
def pd_branch():
    from leadscrew.orbits import continuation

    return continuation(get_model("threads", Drive(**PD_FAMILY)), "kc", 8.5e5, 1.03e6, log=True,
                        min_points=20)


def test_period_doubling_is_located_and_switched_to_the_period_two_branch(pd_branch):
    res = pd_branch
    pds = [b for b in res.bifurcations if b["type"] == "period-doubling"]
    assert len(pds) == 1, res.message
    pd = pds[0]
    # second method: the natural-parameter continuation this one replaced (bisection to 1e-6 relative:
    # 950335.98 and 950335.81 with 20 and 100 points)
    assert pd["value"] == pytest.approx(950335.9, rel=1e-6)
    assert abs(pd["multiplier"] + 1) < 1e-3
    assert pd["branch_switched"] is True
    two = res.branch == pd["to_branch"]
    assert np.all(res.period_k[two] == 2) and two.sum() > 10
    # near the period doubling: period twice the period-1 one there, the halves of the Poincare values
    # merging into the period-1 values there
    i = np.flatnonzero(two)[np.argmin(np.abs(res.values[two] - pd["value"]))]
    assert abs(res.values[i] / pd["value"] - 1) < 1e-5
    assert res.period_s[i] == pytest.approx(2 * pd["period_s"], rel=1e-4)
    one = np.flatnonzero(res.branch == 0)
    j = one[np.argmin(np.abs(res.values[one] - pd["value"]))]
    p2, p1 = np.array(res.poincare[i]), np.array(res.poincare[j])
    np.testing.assert_allclose(p2, np.tile(p1, 2), rtol=2e-3)
    # supercritical: the period-2 orbit lives where the period-1 one is unstable, and is stable
    assert np.all(res.values[two] > pd["value"] * (1 - 1e-9)) and res.stable[two].all()
    assert not res.stable[(res.branch == 0) & (res.values > pd["value"])].any()


def test_a_long_run_inside_the_period_doubling_interval_lands_on_the_period_two_orbit(pd_branch):
    res = pd_branch
    sel = np.flatnonzero(res.period_k == 2)
    i = sel[np.argmin(np.abs(res.values[sel] - 9.9e5))]
    run = simulate(get_model("threads", Drive(**PD_FAMILY, kc=float(res.values[i]))), t_end=4.0,
                   backend="exact")
    maxima = np.unique(np.round(run.poincare(3.9, direction=-1), 9))
    minima = np.unique(np.round(run.poincare(3.9, direction=1), 9))
    p = np.array(res.poincare[i])
    assert maxima.size == 2 and minima.size == 2
    np.testing.assert_allclose(maxima, np.sort(p[p > 0]), atol=1e-6)
    np.testing.assert_allclose(minima, np.sort(p[p < 0]), atol=1e-6)


def test_the_branch_plot_keys_the_period_two_branch_in_both_panels(pd_branch):
    # every colour keyed: the period-2 branch (red) in the Poincare panel and in the multiplier panel
    h = pd_branch.plot()
    for ax, key in zip(h.axes.flat, ("stable period-2 orbit", "largest |multiplier|, period-2 orbit"),
                       strict=True):
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        colours = {line.get_label(): line.get_color() for line in ax.get_lines()}
        assert key in labels and colours[key] == "tab:red"


def test_no_switch_leaves_the_period_one_branch_alone():
    from leadscrew.orbits import continuation

    res = continuation(get_model("threads", Drive(**PD_FAMILY)), "kc", 9.4e5, 9.6e5, min_points=5,
                       switch_branches=False)
    pd, = (b for b in res.bifurcations if b["type"] == "period-doubling")
    assert "branch_switched" not in pd and set(res.branch) == {0} and set(res.period_k) == {1}


_ENDS = st.one_of(st.floats(-1e7, 1e7), st.sampled_from([float("nan"), float("inf"), -float("inf")]))


@settings(max_examples=40, deadline=None)
@example(lo=6.52057e-49, hi=1.0, log=False, points=1)  # below the drive's smallest magnitude
@given(lo=_ENDS, hi=_ENDS, log=st.booleans(), points=st.integers(-3, 1))
def test_bad_continuation_input_is_refused_naming_it(lo, hi, log, points):
    # property: a range that is not finite, not increasing, or not positive on a log axis, a value the
    # drive refuses (kc <= 0, or below MIN_MAGNITUDE), or fewer than 2 points is a ParameterError before
    # anything is computed
    from leadscrew.orbits import continuation
    from leadscrew.params import MIN_MAGNITUDE

    model = get_model("threads", Drive(**FIG_7_9))
    bad_range = not (np.isfinite(lo) and np.isfinite(hi) and MIN_MAGNITUDE <= lo < hi)
    with pytest.raises(ParameterError) as err:
        continuation(model, "kc", lo, hi, log=log, max_points=points if not bad_range else 400)
    assert err.value.name in ({"range", "kc"} if bad_range else {"max_points"})


def test_parameter_derivative_from_nodes_is_exact_on_a_quadratic_and_skips_failed_nodes():
    import importlib

    nodes_derivative = importlib.import_module("leadscrew.orbits.continuation")._nodes_derivative
    r = lambda s: np.array([3 * s**2 - s + 1, -2 * s**2])  # noqa: E731
    dr = lambda s: np.array([6 * s - 1, -4 * s])  # noqa: E731
    s = [0.7, 0.6, 0.45]
    np.testing.assert_allclose(nodes_derivative([(v, r(v)) for v in s], 1e-9), dr(0.7), rtol=1e-12)
    # a node whose residual could not be computed (NaN) is dropped: the secant of the other two
    got = nodes_derivative([(s[0], r(s[0])), (s[1], r(s[1])), (s[2], np.full(2, np.nan))], 1e-9)
    np.testing.assert_allclose(got, (r(0.7) - r(0.6)) / 0.1, rtol=1e-12)
    assert nodes_derivative([(s[0], r(s[0])), (s[1], np.full(2, np.nan))], 1e-9) is None
