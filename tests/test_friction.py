"""Velocity-dependent thread friction (physics.rst, 'Velocity-dependent friction'): the drive's
Stribeck law, the slope term of the linear models for both sliding laws, verdicts and
mechanisms with a slope, which parameters keep the rank-one structure, and the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from leadscrew import Drive, get_model
from leadscrew.errors import ParameterError
from leadscrew.loci import eigenvalue_loci, unstable_intervals
from leadscrew.locus import parameter_loop
from leadscrew.maps import MODE_COUPLING, NEGATIVE_SLOPE, mechanism, stability_map
from leadscrew.mechanisms import mechanism_names
from leadscrew.models import FRICTION_LAWS, MODELS
from leadscrew.polynomials import UNSTABLE
from strategies import drives

MU = 0.218
#: Stable by the chapter's rules (kc below the mode coupling band), unstable by negative slope
#: at Omega = 1 rad/s on the Stribeck branch: v_ss = 5.2e-3 m/s, mu'_ss = -5.19 s/m.
FALLING = dict(mu_s=1.3 * MU, v_s=1e-2, kc=1e5, Omega=1.0)


# ------------------------------------------------------------------------------ the drive
def test_defaults_are_the_chapters_constant_friction():
    d = Drive()
    # physics.rst: v_ss = rm Omega / cos(lam) ~ 0.208 m/s at the default drive
    assert d.v_ss == pytest.approx(5.18e-3 * 40.0 / np.cos(np.radians(5.57)), rel=1e-15)
    assert d.v_ss == pytest.approx(0.20818, abs=1e-5)
    assert d.mu_s == d.mu_ss == d.mu == MU  # exactly
    assert d.dmu_ss == 0 and not d.has_slope and not d.velocity_dependent


def test_mu_s_follows_mu_unless_given():
    assert Drive(mu=0.3).mu_s == 0.3  # valid without also setting mu_s
    assert Drive().replace(mu=0.3).mu_s == 0.3
    assert Drive(mu_s=0.3).replace(mu=0.25).mu_s == 0.3
    with pytest.raises(ParameterError, match="mu_s"):
        Drive(mu_s=0.3).replace(mu=0.31)
    batch = Drive(mu=np.array([0.1, 0.2]))
    np.testing.assert_array_equal(batch.mu_s, [0.1, 0.2])
    assert batch[1].replace(mu=0.25).mu_s == 0.25


def test_toml_round_trip_keeps_the_rule_of_mu_s(tmp_path):
    follows, given_ = Drive(mu=0.2), Drive(mu_s=0.3, v_s=2e-3, mu_v=0.4)
    for d in (follows, given_):
        d.save(tmp_path / "d.toml")
        back = Drive.load(tmp_path / "d.toml")
        assert back == d
    follows.save(tmp_path / "f.toml")
    assert Drive.load(tmp_path / "f.toml").replace(mu=0.25).mu_s == 0.25


def test_stribeck_law_values_and_slope():
    d = Drive(mu_s=0.3, v_s=1e-2, mu_v=0.5)
    assert d.mu_at(0.0) == 0.3  # mu(0+) = mu_s: continuous at breakaway
    v = 7e-3
    assert d.mu_at(v) == pytest.approx(MU + 0.082 * np.exp(-0.49) + 0.5 * v, rel=1e-14)
    h = 1e-7
    assert d.dmu_at(v) == pytest.approx((d.mu_at(v + h) - d.mu_at(v - h)) / (2 * h), rel=1e-7)
    # v_s = 0: no Stribeck term, mu(v) = mu + mu_v |v|
    d0 = Drive(mu_s=0.3, v_s=0.0, mu_v=0.5)
    assert d0.mu_ss == MU + 0.5 * abs(d0.v_ss) and d0.dmu_ss == 0.5
    # batched v_s with a zero in it
    b = Drive(mu_s=0.3, v_s=np.array([0.0, 1e-2]), Omega=1.0)
    np.testing.assert_allclose(b.mu_ss, [MU, Drive(mu_s=0.3, v_s=1e-2, Omega=1.0).mu_ss], rtol=1e-15)


@pytest.mark.parametrize(("values", "name"), [
    ({"mu_s": 0.1}, "mu_s"), ({"v_s": -1e-3}, "v_s"), ({"mu_v": -0.1}, "mu_v"),
    ({"mu_v": float("nan")}, "mu_v"), ({"v_s": float("inf")}, "v_s"), ({"mu_s": float("nan")}, "mu_s"),
    ({"mu_v": 200.0}, "mu_v"),  # mu_ss = mu + mu_v v_ss beyond cot(lam)
    ({"mu_s": 20.0, "v_s": 1.0}, "mu_s"),  # mu_ss on the Stribeck branch beyond cot(lam)
])
def test_bad_friction_parameters_are_refused(values, name):
    with pytest.raises(ParameterError) as exc:
        Drive(**values)
    assert exc.value.name == name


# ------------------------------------------------------------------------------ the models
@st.composite
def sloped_drives(draw, sign):
    """A random drive whose friction law has a slope of the given sign at steady sliding."""
    d = draw(drives())
    v = abs(float(d.v_ss))
    if sign < 0:  # on the Stribeck branch, v_s of the order of v_ss
        values = dict(mu_s=d.mu * draw(st.floats(1.05, 1.6)) + 1e-3, v_s=v * draw(st.floats(0.4, 2.5)),
                      mu_v=draw(st.floats(0.0, 0.05)))
    else:  # viscous rise, with or without a decayed Stribeck term
        values = dict(mu_v=draw(st.floats(0.05, 2.0)), mu_s=d.mu * 1.2,
                      v_s=draw(st.sampled_from([0.0, 0.05 * v])))
    try:
        d = d.replace(**values)
    except ParameterError:
        assume(False)
    assume(np.sign(d.dmu_ss) == sign and abs(d.dmu_ss) > 1e-3)
    return d


def _assert_ad_equals_closed_form(model):
    lc, la = model.linearize(), model.linearize(method="ad")
    for X in "ABCD":
        ref, val = getattr(lc, X), getattr(la, X)
        scale = max(np.abs(ref).max(), 1e-300)
        np.testing.assert_allclose(val, ref, rtol=1e-8, atol=1e-9 * scale, err_msg=f"{model!r} {X}")


@pytest.mark.parametrize("sign", [-1, 1])
@settings(max_examples=15, deadline=None)
@given(data=st.data())
def test_closed_form_slope_term_equals_ad_random(sign, data):
    d = data.draw(sloped_drives(sign))
    for name in MODELS:
        for law in FRICTION_LAWS:
            _assert_ad_equals_closed_form(get_model(name, d, friction=law))


@pytest.mark.parametrize("name", list(MODELS))
@pytest.mark.parametrize("law", FRICTION_LAWS)
def test_closed_form_equals_ad_with_falling_friction(name, law):
    _assert_ad_equals_closed_form(get_model(name, Drive(**FALLING, T0=1e-3, F0=5.0), friction=law))


@pytest.mark.parametrize("name", list(MODELS))
def test_zero_slope_gives_todays_matrices_for_both_laws(name):
    base = get_model(name, Drive()).linearize()
    # mu_s > mu with v_s = 0 does not enter the slip law; mu'_ss = 0
    for law in FRICTION_LAWS:
        lin = get_model(name, Drive(mu_s=0.3), friction=law).linearize()
        for X in "ABCD":
            np.testing.assert_array_equal(getattr(lin, X), getattr(base, X))
    np.testing.assert_array_equal(get_model(name, Drive(mu_s=0.3)).characteristic_polynomial(),
                                  get_model(name).characteristic_polynomial())


def test_slope_term_is_the_rank_one_damping_of_the_physics_page():
    d = Drive(**FALLING)
    lam, rm, slope = d.lam, d.rm, abs(d.N0) * d.dmu_ss
    g = np.array([rm * np.cos(lam), np.sin(lam), -np.sin(lam)])
    C0 = get_model("3dof", d.without_slope()).mck()[1]
    exact = get_model("3dof", d, friction="exact").mck()[1] - C0
    book = get_model("3dof", d, friction="book").mck()[1] - C0
    np.testing.assert_allclose(exact, slope * np.outer(g, g), rtol=1e-12, atol=1e-12 * abs(slope))
    np.testing.assert_allclose(book, slope * np.outer(g, [rm / np.cos(lam), 0, 0]), rtol=1e-12,
                               atol=1e-12 * abs(slope))
    assert slope < 0 and not np.allclose(book, book.T)  # negative damping; the book's law non-symmetric
    # the thread model in the chapter's coordinates: (T g)(T L)^T, T = diag(1, rm tan lam)
    T = np.array([1.0, rm * d.tan_lam])
    C2 = get_model("threads", d, friction="exact").mck()[1] - get_model("threads", d.without_slope()).mck()[1]
    np.testing.assert_allclose(C2, slope * np.outer(T * g[:2], T * g[:2]), rtol=1e-12, atol=1e-15)


def test_linearize_overrides_the_models_law():
    d = Drive(**FALLING)
    book, exact = get_model("threads", d), get_model("threads", d, friction="exact")
    np.testing.assert_array_equal(book.linearize(friction="exact").A, exact.linearize().A)
    assert not np.allclose(book.linearize().A, exact.linearize().A)
    with pytest.raises(ParameterError, match="friction"):
        get_model("threads", d, friction="coulomb")


# ------------------------------------------------------------------ verdicts and mechanisms
@pytest.mark.parametrize("name", list(MODELS))
def test_negative_slope_drive_flips_when_the_slope_is_zeroed(name):
    drive = Drive(**FALLING) if name != "supports" else Drive(**FALLING, k1=1e5)  # below its flutter
    model = get_model(name, drive)
    x = drive.v_ss / drive.v_s
    assert drive.dmu_ss == pytest.approx(-2 * 0.3 * MU * x / drive.v_s * np.exp(-x * x), rel=1e-12)
    assert drive.dmu_ss == pytest.approx(-5.192, abs=1e-3)
    an = model.linearize().analyze()
    assert an.verdict == "unstable" and an.spectral_abscissa > 0
    reference = model.without_slope()
    assert reference.drive.mu_ss == drive.mu_ss and reference.drive.dmu_ss == 0
    assert reference.linearize().analyze().verdict == "stable"
    assert mechanism(model) == NEGATIVE_SLOPE and mechanism_names(mechanism(model)) == ["negative slope"]
    assert mechanism(reference) == 0


def test_closed_forms_only_without_slope():
    model = get_model("threads", Drive(**FALLING))
    assert model.routh_hurwitz() is None and model.closed_form_criteria() == {}
    assert get_model("supports", Drive(**FALLING)).routh_hurwitz() is None
    assert model.without_slope().routh_hurwitz() is not None
    assert "D4" in model.without_slope().closed_form_criteria()


def test_mode_coupling_keeps_its_name_with_a_slope():
    model = get_model("threads", Drive(**{**FALLING, "kc": 2e7}))
    assert model.linearize().analyze().verdict == "unstable"
    assert mechanism(model) == MODE_COUPLING  # unstable at mu'_ss = 0 too


@pytest.mark.parametrize("name", list(MODELS))
def test_map_over_speed_with_a_slope(name):
    drive = Drive(mu_s=1.3 * MU, v_s=1e-2, mu_v=0.05)
    y = ("kc", np.geomspace(1e4, 1e8, 12)) if name != "supports" else ("k1", np.geomspace(1e5, 1e9, 12))
    model = get_model(name, drive)
    result = stability_map(model, ("Omega", np.geomspace(0.05, 100, 15)), y)
    low = result.has_mechanism(NEGATIVE_SLOPE)
    assert low[:, 0].any() and not low[:, -1].any()  # negative slope at low speed only
    for i, j in [(0, 0), (3, 2), (11, 14), (6, 9)]:
        point = model.with_drive(drive.replace(Omega=result.x[j], **{y[0]: result.y[i]}))
        assert result.verdict[i, j] == ("stable", "marginal", "unstable").index(
            point.linearize().analyze().verdict)
        assert result.mechanism[i, j] == mechanism(point)
    assert np.all((result.mechanism != 0) == (result.verdict == UNSTABLE))


def test_speed_range_of_the_negative_slope_instability():
    model = get_model("threads", Drive(mu_s=1.3 * MU, v_s=1e-2, mu_v=0.05, kc=1e5))
    (lo, hi), = unstable_intervals(model, "Omega", 0.05, 100, log=True)
    assert lo == 0.05 and hi == pytest.approx(4.556, rel=1e-3)
    for omega, verdict in ((hi * (1 - 1e-6), "unstable"), (hi * (1 + 1e-6), "stable")):
        assert model.with_drive(model.drive.replace(Omega=omega)).linearize().analyze().verdict == verdict
    loci = eigenvalue_loci(model, "Omega", np.geomspace(0.05, 100, 60))
    assert loci.boundaries[0] == pytest.approx(hi, rel=1e-8)


@pytest.mark.parametrize("param", ["mu_s", "v_s", "mu_v", "Omega"])
@pytest.mark.parametrize("name", list(MODELS))
def test_new_parameters_are_accepted_by_loci_and_refused_as_loop_gains(name, param):
    model = get_model(name, Drive(**FALLING))
    values = {"mu_s": (0.22, 0.4), "v_s": (1e-3, 1e-1), "mu_v": (0.0, 1.0), "Omega": (0.1, 50.0)}[param]
    unstable_intervals(model, param, *values, n=21)
    with pytest.raises(ParameterError, match="rank-one") as exc:
        parameter_loop(model, param)
    assert exc.value.name == param


def test_rank_one_parameters_with_a_slope():
    model = get_model("threads", Drive(**FALLING))
    for param in ("kc", "cc", "c", "k", "m", "I", "R"):
        loop = parameter_loop(model, param)
        p = float(getattr(model.drive, param)) * 1.7
        exact = model.with_drive(model.drive.replace(**{param: p})).characteristic_polynomial()
        np.testing.assert_allclose(loop.polynomial(p), exact, rtol=1e-9)
    with pytest.raises(ParameterError, match="rank-one"):  # mu now also scales |N_ss| = (R - F0 s) / r20
        parameter_loop(get_model("threads", Drive(mu_v=0.5)), "mu")
    assert parameter_loop(get_model("threads"), "mu").param == "mu"  # rank one without a slope


# ------------------------------------------------------------------------------------ CLI
def test_info_shows_the_friction_quantities(cli):
    code, out, err = cli("info", "--json", "--set", "mu_s=0.2834", "--set", "v_s=1e-2", "--set", "Omega=1")
    assert code == 0, err
    der = json.loads(out)["derived"]
    d = Drive(mu_s=0.2834, v_s=1e-2, Omega=1.0)
    assert der["v_ss"] == d.v_ss and der["mu_ss"] == d.mu_ss and der["dmu_ss"] == d.dmu_ss
    assert "criteria" not in json.loads(out)
    code, out, _ = cli("info")
    assert "v_ss     = 0.208183" in out and "mu_ss    = 0.218" in out and "dmu_ss   = 0" in out


def test_eig_json_names_the_mechanism_and_takes_the_law(cli):
    args = [f"--set={k}={v}" for k, v in FALLING.items()]
    code, out, err = cli("eig", "--json", *args)
    assert code == 0, err
    book = json.loads(out)
    assert book["mechanism"] == ["negative slope"] and book["friction"] == "book"
    exact = json.loads(cli("eig", "--json", "--friction", "exact", *args)[1])
    assert exact["friction"] == "exact" and exact["eigenvalues"] != book["eigenvalues"]
    ev = get_model("threads", Drive(**FALLING), friction="exact").linearize().eigenvalues
    np.testing.assert_allclose(np.array(exact["eigenvalues"]) @ [1, 1j], ev, rtol=1e-12)
    assert json.loads(cli("eig", "--json")[1])["mechanism"] == ["mode coupling"]
    assert json.loads(cli("eig", "--json", "--set", "kc=1e5")[1])["mechanism"] == []


@pytest.mark.parametrize("command", [
    ["info"], ["eig"], ["map", "--x", "Omega:0.1:50:5:log", "--y", "kc:1e4:1e7:4:log"],
    ["loci", "--param", "Omega", "--range", "0.1", "50", "-n", "8"],
    ["intervals", "--param", "mu_v", "--range", "0", "1", "-n", "8"],
    ["poles"], ["locus", "--param", "kc", "-n", "20"], ["nyquist", "--param", "cc"],
])
def test_linear_commands_take_friction(cli, command):
    args = [f"--set={k}={v}" for k, v in FALLING.items()]
    code, out, err = cli(*command, "--friction", "exact", *args, "--json")
    assert code == 0, err


def test_export_takes_friction(cli, tmp_path):
    args = [f"--set={k}={v}" for k, v in FALLING.items()]
    code, _, err = cli("export", "--friction", "exact", *args, "-o", str(tmp_path / "lin.json"))
    assert code == 0, err
    A = np.array(json.loads((tmp_path / "lin.json").read_text())["A"])
    np.testing.assert_array_equal(A, get_model("threads", Drive(**FALLING), friction="exact").linearize().A)


def test_map_cli_flags_negative_slope(cli):
    code, out, err = cli("map", "--x", "Omega:0.05:100:20:log", "--y", "kc:1e4:1e8:10:log",
                         "--set", "mu_s=0.2834", "--set", "v_s=1e-2", "--set", "mu_v=0.05")
    assert code == 0, err
    assert "negative slope" in out and "mode coupling" in out


@pytest.mark.parametrize(("setting", "name"), [
    ("mu_s=0.1", "mu_s"), ("v_s=-1", "v_s"), ("mu_v=-0.5", "mu_v"), ("mu_v=nan", "mu_v"), ("v_s=inf", "v_s"),
    ("mu_v=300", "mu_v"),
])
def test_bad_friction_input_exit_2_one_line(cli, setting, name):
    code, out, err = cli("eig", "--set", setting)
    assert code == 2 and len(err.strip().splitlines()) == 1 and f"error: {name}" in err


def test_friction_where_it_cannot_apply(cli):
    code, _, err = cli("study", "fig7_01", "--friction", "exact")
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "--friction does not apply to this command" in err and "eig" in err
    code, _, err = cli("eig", "--friction", "coulomb")
    assert code == 2 and "invalid choice" in err and len(err.strip().splitlines()) == 1
    code, _, err = cli("locus", "--param", "mu_v", "--set", "v_s=1e-2", "--set", "mu_s=0.3")
    assert code == 2 and "error: mu_v" in err and "rank-one" in err and len(err.strip().splitlines()) == 1


def test_mechanism_plot_has_a_legend_entry_for_every_colour():
    from leadscrew.mechanisms import MECHANISMS
    from leadscrew.plotting.maps import MECHANISM_COLORS

    drive = Drive(mu_s=1.3 * MU, v_s=1e-2, mu_v=0.05)
    result = stability_map(get_model("threads", drive), ("Omega", np.geomspace(0.05, 100, 30)),
                           ("kc", np.geomspace(1e4, 1e8, 20)))
    h = result.plot(style="mechanism")
    labels = [t.get_text() for t in h.axes.flat[0].get_legend().get_texts()]
    drawn = [f for f in MECHANISM_COLORS if result.has_mechanism(f).any()]
    assert drawn == [MODE_COUPLING, NEGATIVE_SLOPE]
    assert labels == [MECHANISMS[f] for f in drawn] + ["stability boundary"]  # and the boundary's key


@pytest.mark.parametrize(("setting", "name"), [("mu_v=0.5", "mu_v"), ("v_s=1e-2", "v_s")])
def test_exact_backend_refuses_velocity_dependent_friction_in_one_line(cli, setting, name):
    code, _, err = cli("simulate", "--set", setting, "--set", "mu_s=0.3", "--backend", "exact",
                       "--t-end", "0.01", "--discard", "0")
    assert code == 2 and len(err.strip().splitlines()) == 1 and f"error: {name}" in err


def test_simulate_integrates_velocity_dependent_friction_with_idas(cli):
    code, out, err = cli("simulate", "--json", "--set", "v_s=1e-2", "--set", "mu_s=0.3",
                         "--t-end", "0.01", "--discard", "0")
    assert code == 0, err
    assert json.loads(out)["backend"] == "idas"


def test_deprecated_mu_s_option_sets_the_drives(cli):
    args = ("simulate", "--json", "--set", "kc=5e5", "--set", "m=1", "--set", "c=4e-4",
            "--t-end", "0.2", "--discard", "0.1")
    code, old, err = cli(*args, "--mu-s", "0.3")
    assert code == 0 and "--mu-s is deprecated" in err and "--set mu_s=" in err
    code, new, _ = cli(*args, "--set", "mu_s=0.3")
    assert code == 0
    drop = ("wall_s",)
    assert ({k: v for k, v in json.loads(old).items() if k not in drop}
            == {k: v for k, v in json.loads(new).items() if k not in drop})


@pytest.mark.parametrize("command", [["bifurcation", "--param", "Omega:3.5:4.4:2"],
                                     ["amplitude-map", "--x", "Omega:3.5:4.4:2", "--y", "kc:1e5:2e5:2"]])
def test_sweeps_integrate_stribeck_friction_and_refuse_exact_up_front(cli, tmp_path, command):
    stribeck = ["--set", "v_s=1e-2", "--set", "mu_s=0.2834", "--set", "kc=1e5", "--t-end", "0.4",
                "--discard", "0.2", "--workers", "1", "--no-progress"]
    code, _, err = cli(*command, *stribeck, "--backend", "exact", "--out", str(tmp_path / "exact"))
    assert code == 2 and len(err.strip().splitlines()) == 1 and "error: v_s" in err
    assert not (tmp_path / "exact").exists()  # refused before the store is created
    code, out, err = cli(*command, *stribeck, "--json", "--out", str(tmp_path / "idas"))
    assert code == 0, err
    data = json.loads(out)
    if command[0] == "bifurcation":  # a stick-slip cycle of ~0.037 rad at both speeds
        assert all(p and 0.03 < max(np.abs(p)) < 0.045 for p in data["poincare"])
    else:  # at kc = 1e5: 0.0374 rad at Omega = 3.5, 0.0390 rad at 4.4 (the study's cycle)
        assert not data["failed"]
        np.testing.assert_allclose(data["amplitude_rad"][0], [0.03743, 0.03905], rtol=2e-3)


def test_optimize_takes_the_friction_law(cli):
    # with a slope the linear model depends on the sliding law: the damper sizing must use it
    import json

    argv = ["optimize", "--set", "mu_v=0.5", "--tune", "c:0:0.05", "--tune", "cc:0:5000",
            "--uncertain", "kc:6e6:6e7:log", "--json"]
    code_b, out_b, err_b = cli(*argv)
    code_e, out_e, err_e = cli(*argv, "--friction", "exact")
    assert code_b == 0 and code_e == 0, err_b + err_e
    book, exact = json.loads(out_b), json.loads(out_e)
    assert book["nominal_margin"] != pytest.approx(exact["nominal_margin"], rel=1e-6)
