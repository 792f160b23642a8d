"""The design report: its answers for the default drive checked against independent computations.

The default drive (Table 7.1 with m = 5 kg, kc = 2e7 N/m, cc = 100 N s/m) is unstable in the
thread model by mode coupling of its two modes near 140 and 200 Hz (README, physics.rst, checks).
Every number the report's ``summary.json`` states is recomputed here by a second route: the
eigenvalues of the state matrix, the chapter's closed-form criteria, the exact verdict on
either side of each boundary, a direct call of the damper sizing and a dense eigenvalue scan.
"""

from __future__ import annotations

import ast
import base64
import json
import re
from pathlib import Path

import numpy as np
import pytest

from leadscrew import Drive, criteria, get_model, polynomials
from leadscrew.design import optimize_damping
from leadscrew.maps import MECHANISMS, MODE_COUPLING
from leadscrew.mechanisms import NEGATIVE_SLOPE
from leadscrew.report import (
    DEFAULT_REQUIRED_MARGIN,
    DEFAULT_TUNE_BOUNDS,
    default_tuning,
    default_uncertainty,
    design_report,
    fmt,
    html,
)
from leadscrew.report._narrative import explain_mechanism
from leadscrew.report.design import _criteria, _mode_numbers, _undamped


def _strict_json(text: str):
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def report():
    return design_report(get_model("threads"))


@pytest.fixture(scope="module")
def summary(report):
    return _strict_json(report.to_json())


def _verdict(drive: Drive) -> int:
    return int(polynomials.classify(get_model("threads", drive).characteristic_polynomial()))


def test_verdict_frequencies_and_damping_ratios_are_the_eigenvalues(summary):
    model = get_model("threads")
    ev = np.linalg.eigvals(model.state_matrix())  # second route: eigenvalues of A, not the analysis object
    upper = np.sort_complex(ev[ev.imag > 0])
    upper = upper[np.argsort(np.abs(upper))]
    assert summary["verdict"] == "unstable" and summary["will_chatter"] is True
    assert _verdict(model.drive) == polynomials.UNSTABLE
    modes = summary["modes"]
    assert [m["mode"] for m in modes] == [1, 2]
    np.testing.assert_allclose([m["frequency_hz"] for m in modes], np.abs(upper.imag) / (2 * np.pi),
                               rtol=1e-9)
    np.testing.assert_allclose([m["damping_ratio"] for m in modes], -upper.real / np.abs(upper), rtol=1e-9)
    assert summary["spectral_abscissa_per_s"] == pytest.approx(ev.real.max(), rel=1e-9)
    # README / issue: the two lower modes near 140 and 200 Hz; measured 141.53 and 201.19 Hz
    assert modes[0]["frequency_hz"] == pytest.approx(141.53, abs=0.01)
    assert modes[1]["frequency_hz"] == pytest.approx(201.19, abs=0.01)
    assert [m["growing"] for m in modes] == [False, True]
    assert summary["spectral_abscissa_per_s"] == pytest.approx(91.677, abs=1e-3)


def test_undamped_frequencies_are_the_checked_values(summary):
    # physics.rst, checks: m = 5, kc = 2e7, undamped: 147.9 and 195.0 Hz (chapter: about 148.2 and 194.6)
    f = [m["natural_frequency_hz"] for m in summary["undamped_modes"]]
    assert f == pytest.approx([147.9, 195.0], abs=0.06)
    assert summary["mechanism"]["criteria"]["undamped_verdict"] == "marginal"


def test_mechanism_is_mode_coupling_of_modes_1_and_2(summary):
    mech = summary["mechanism"]
    assert mech["flags"] == MODE_COUPLING and mech["names"] == [MECHANISMS[MODE_COUPLING]]
    assert mech["unstable_modes"] == [2] and mech["partner_mode"] == 1
    assert mech["frequency_hz"] == pytest.approx(201.19, abs=0.01)
    # Independent: the closed forms (7.30)-(7.34). All coefficients positive, a Hurwitz minor
    # negative: stability is lost through (7.33)-(7.34), the damped mode-coupling boundary (7.36).
    d = Drive()
    rh = criteria.routh_hurwitz_threads(d)
    assert rh.D1 > 0 and rh.D2 > 0 and rh.D3 > 0 and rh.D4 < 0
    assert mech["criteria"]["D4"] == pytest.approx(float(rh.D4), rel=1e-12)
    # kc = 2e7 lies above the undamped flutter range (7.25): undamped, the modes do not merge
    lo, hi = criteria.flutter_kc(d)
    assert mech["criteria"]["undamped_flutter_kc"] == pytest.approx([float(lo), float(hi)], rel=1e-12)
    assert float(hi) < d.kc and not criteria.undamped_threads(d).flutter
    assert "Mode coupling" in mech["explanation"] and "D4 > 0 (7.33)" in mech["explanation"]
    # the map's own classification at the design point
    assert summary["stability_map"]["design_verdict"] == polynomials.UNSTABLE
    assert summary["stability_map"]["design_mechanism"] == MODE_COUPLING
    assert summary["stability_map"]["design"] == {"kc": 2e7, "mu": 0.218}


def test_load_direction_and_self_locking(summary):
    der = summary["derived"]
    # Table 7.1: mu = 0.218 > tan(5.57 deg) = 0.0975; R Omega > 0 is the load acting along the
    # nut's motion (Lemma 7.3 of the chapter calls R Omega < 0 "opposite to the nut translation")
    assert der["self_locking"] is True and der["tan_lam"] == pytest.approx(0.09752, abs=1e-5)
    assert der["s"] == 1.0 and der["load_along_motion"] is True
    assert "in the direction of the nut's motion" in der["load_direction"]


@pytest.mark.parametrize("param, side, value", [
    ("kc", "lower", 5.50634e5),   # also the kc sweep's boundary (tests/test_sweep.py route)
    ("mu", "lower", 0.138304),
    ("cc", "upper", 1706.32),
    ("m", "lower", 2.69385),
])
def test_boundaries_are_where_the_exact_verdict_changes(summary, param, side, value):
    b = {row["param"]: row for row in summary["boundaries"]}[param]
    assert b[side] == pytest.approx(value, rel=1e-5)
    assert b[f"{side}_factor"] == pytest.approx(b[side] / b["nominal"], rel=1e-12)
    # second route: the exact verdict on either side of the reported edge (relative 1e-6)
    drive = Drive()
    inside, outside = (1 + 1e-6, 1 - 1e-6) if side == "lower" else (1 - 1e-6, 1 + 1e-6)
    assert _verdict(drive.replace(**{param: b[side] * inside})) == polynomials.UNSTABLE
    assert _verdict(drive.replace(**{param: b[side] * outside})) == polynomials.STABLE


def test_recommended_damping_and_its_margin(report, summary):
    model = get_model("threads")
    tune, box = default_tuning(model), default_uncertainty(model)
    assert tune == {"c": DEFAULT_TUNE_BOUNDS["c"], "cc": DEFAULT_TUNE_BOUNDS["cc"]}
    assert box == {"mu": (0.7 * 0.218, 1.3 * 0.218, False), "kc": (2e7 / 3, 6e7, True)}
    direct = optimize_damping(model, tune, box)  # the same problem, called directly
    damping = summary["damping"]
    assert damping["damping"] == pytest.approx(direct.damping, rel=1e-9)
    assert damping["margin"] == pytest.approx(direct.margin, rel=1e-9)
    assert damping["margin"] == pytest.approx(33.56, abs=0.01)  # measured; cc at its bound 5000
    assert damping["damping"]["cc"] == pytest.approx(5000.0)
    # independent dense scan: eigenvalues of A over a 41 x 41 grid of the box, corners included
    mu = np.linspace(*box["mu"][:2], 41)
    kc = np.geomspace(*box["kc"][:2], 41)
    grid = model.drive.replace(**damping["damping"], mu=mu[:, None], kc=kc[None, :])
    alpha = -np.linalg.eigvals(get_model("threads", grid).state_matrix()).real.max(axis=-1)
    assert alpha.min() >= damping["margin"] - 1e-6 * abs(damping["margin"])
    assert alpha.min() == pytest.approx(damping["margin"], rel=1e-3)
    assert damping["nominal_margin"] < 0  # the nominal damping is unstable somewhere in the box
    assert "cc reached the upper bound" in summary["damping_note"]
    # the certificate brackets the worst case over the whole box: proved below the dense grid
    cert = damping["certified"]
    assert cert["verdict"] == "certified"
    assert cert["margin_lower_per_s"] <= alpha.min() and cert["margin_upper_per_s"] <= alpha.min() + 1e-9
    assert cert["margin_upper_per_s"] - cert["margin_lower_per_s"] <= cert["tol_per_s"] + 1e-12


def test_simulation_is_run_for_the_unstable_drive(report, summary):
    sim = summary["simulation"]
    assert sim["success"] and sim["t_end_s"] == pytest.approx(4.0) and sim["discard_s"] == 2.0
    assert sim["initial_condition"] == {"y1dot": -20.0}  # Sect. 7.4.1: y1' = -Omega/2
    res = report.simulation
    assert sim["amplitude_rad"] == pytest.approx(np.abs(res.y[res.t >= 2.0, 0]).max(), rel=1e-12)
    assert 0 < sim["stick_fraction"] < 1
    # the dominant frequency is the largest peak of an FFT of the uniformly resampled y1 (t >= 2 s)
    t = np.linspace(2.0, 4.0, 2**14, endpoint=False)
    y = np.interp(t, res.t, res.y[:, 0])
    f = np.fft.rfftfreq(t.size, t[1] - t[0])
    peak = f[1 + np.argmax(np.abs(np.fft.rfft((y - y.mean()) * np.hanning(t.size)))[1:])]
    assert sim["dominant_frequency_hz"] == pytest.approx(peak, abs=1.0)  # FFT bin 0.5 Hz


def test_answer_in_plain_language(summary):
    a = summary["answer"]
    assert a["will_chatter"] is True
    assert a["chatter"].startswith("Yes:") and "201 Hz" in a["chatter"] and "91.7 1/s" in a["chatter"]
    assert "irregular stick-slip at 100 Hz (half the mode's)" in a["chatter"]
    assert "nut +-48 um" in a["chatter"] and "contact force up to 351 N" in a["chatter"]
    # the default drive's run is irregular (its period-1 cycle is unstable): the share of the time the
    # contact force is negative moves with the rounding of the run, the amplitudes above do not
    share = re.search(r"negative (\d+) % of the time", a["chatter"])
    assert share and 28 <= int(share.group(1)) <= 35
    assert a["why"].startswith("Friction in the self-locking threads") and "(142 and 201 Hz)" in a["why"]
    least = summary["least_damping"]["damping"]
    assert f"c = {fmt(least['c'])} N m s/rad" in a["fix"] and "cc = 5e3 N s/m (upper bound)" in a["fix"]
    assert "1.13 N m drag (45.1 W at 40 rad/s)" in a["fix"]
    assert "lead angle 12.3 deg (not self-locking)" in a["fix"] and "reverse the load" in a["fix"]
    # three short lines: the lemmas, Hurwitz minors and the undamped flutter range are in section 3
    text = " ".join(a[k] for k in ("chatter", "why", "fix"))
    assert len(text.split()) < 175  # about 170 tokens, a third of them numbers and units (was ~250 words)
    for detail in ("Lemma", "D4", "D5", "(7.", "flutter range", "worst case -"):
        assert detail not in text


def test_cost_of_every_recommended_design(report, summary):
    d = report.drive
    xi0 = (d.mu * d.s - d.tan_lam) / (1 + d.mu * d.s * d.tan_lam)  # (7.3)
    for key, design in (("damping", report.damping), ("least_damping", report.least_damping)):
        out = summary[key]
        c = out["damping"]["c"]
        assert out["steady_drag"] == {"c": pytest.approx(c * 40.0, rel=1e-12), "cc": 0.0}
        assert out["steady_power_W"]["c"] == pytest.approx(c * 40.0**2, rel=1e-12)
        assert out["steady_power_total_W"] == pytest.approx(c * 1600.0, rel=1e-12)
        # the wind-up is the steady deviation u10 (7.2) of the screw angle: (-c Omega - rm xi0 R) / k
        assert out["wind_up_rad"] == pytest.approx(abs(-c * 40.0 - d.rm * xi0 * d.R) / d.k, rel=1e-12)
        assert out["nominal_wind_up_rad"] == pytest.approx(abs(-2e-4 * 40.0 - d.rm * xi0 * d.R), rel=1e-12)
        assert out["at_bound"] == {"cc": "upper"} and design.at_bound == {"cc": "upper"}
    # the numbers: c ~ 150 x nominal, ~1.2 N m and ~48 W, wind-up 0.07 -> 1.25 rad
    big = summary["damping"]
    assert big["steady_drag"]["c"] == pytest.approx(1.19, abs=0.01)
    assert big["steady_power_W"]["c"] == pytest.approx(47.7, abs=0.1)
    assert big["nominal_wind_up_rad"] == pytest.approx(0.0691, abs=1e-4)
    assert big["wind_up_rad"] == pytest.approx(1.254, abs=1e-3)
    # the least damping reaches the stated margin with less drag than the largest margin
    least = summary["least_damping"]
    assert summary["required_margin_per_s"] == 10.0 and least["margin"] >= 10.0 * (1 - 1e-3)
    assert least["objective"] == "min-damping" and least["steady_drag"]["c"] < big["steady_drag"]["c"]
    page = html.render_html(report, dict.fromkeys(("loci", "map", "simulation", "contact", "damping"), b"x"))
    assert "cc on its bound." in page and "steady drag torque c Omega" in page


def _alpha(**change) -> float:
    drive = Drive().replace(**change)
    return float(-np.linalg.eigvals(get_model("threads", drive).state_matrix()).real.max())


def test_single_changes_reach_the_margin_not_the_boundary(summary):
    fixes = {f["param"]: f for f in summary["fixes"]}
    assert {"lam_deg", "mu", "m", "cc", "kc", "k", "R", "Omega"} <= set(fixes)
    for name in ("lam_deg", "mu", "m", "cc", "kc", "k"):
        f = fixes[name]
        # second route: eigenvalues of A at the quoted value and a little short of it
        assert _alpha(**{name: f["value"]}) >= 10.0 - 1e-6
        short = f["nominal"] * (f["value"] / f["nominal"]) ** 0.99
        assert _alpha(**{name: short}) < 10.0
    bounds = {b["param"]: b for b in summary["boundaries"]}
    assert fixes["mu"]["value"] < bounds["mu"]["lower"]  # further than the bare boundary
    # a lead that is not self-locking (tan(lam) >= mu), and the load reversed (Lemma 7.3)
    assert np.tan(np.radians(fixes["lam_deg"]["value"])) >= 0.218 * (1 - 1e-6)
    assert fixes["R"]["value"] == -100.0 and fixes["R"]["margin"] == pytest.approx(_alpha(R=-100.0))
    assert fixes["Omega"]["value"] == -40.0 and fixes["Omega"]["margin"] >= 10.0
    moves = [abs(np.log(f["factor"])) for f in summary["fixes"] if f["factor"] > 0]
    assert moves == sorted(moves)


def test_growing_uses_the_verdicts_tolerance(summary):
    # the undamped drive is marginal: round-off real parts (~1e-13 1/s) are not "growing"
    assert summary["mechanism"]["criteria"]["undamped_verdict"] == "marginal"
    assert [m["growing"] for m in summary["undamped_modes"]] == [False, False]
    assert [m["growing"] for m in summary["modes"]] == [False, True]


def test_contact_force_and_regularity_in_the_summary(report, summary):
    sim, res = summary["simulation"], report.simulation
    keep = res.t >= 2.0
    assert sim["contact_force_min_N"] == res.N[keep].min() and sim["contact_force_max_N"] == res.N[keep].max()
    assert sim["contact_force_min_N"] < 0 and sim["steady_contact_force_N"] == pytest.approx(98.38, abs=0.01)
    assert 0.25 < sim["flank_reversal_fraction"] < 0.4
    assert sim["regularity"] == "irregular" and sim["period"] is None and sim["distinct_maxima"] > 8
    assert sim["amplitude_about_mean_rad"] < sim["amplitude_rad"]
    page = html.render_html(report, dict.fromkeys(("loci", "map", "simulation", "contact", "damping"), b"x"))
    assert "The contact force reverses." in page and "bilateral contact without backlash" in page
    assert "a subharmonic" in page and "The motion is not periodic" in page
    # the irregular run has no stable periodic orbit: shooting from its end finds none, or an
    # unstable one (a multiplier outside the unit circle) that the motion only wanders near
    orbit = summary["orbit"]
    if orbit["success"]:
        assert not orbit["stable"] and np.hypot(*orbit["multipliers"][0]) > 1
        text = html._orbit_text(report.orbit)
        assert "unstable" in text
        # the multiplier a stick phase collapses to ~0 is named as such, not listed as a number
        k = report.orbit.stick_collapsed
        assert (f"and {k} of modulus ~0 (the stick phase collapses" in text) == (k > 0)
        assert text.count(",", text.index("modulus"), text.index(":", text.index("modulus"))) \
            == report.orbit.multipliers.size - k - 1
    else:
        assert orbit["period_s"] is None and "none found" in html._orbit_text(report.orbit)


def test_a_periodic_run_gets_its_orbit_and_multipliers():
    # the support model's default run is period-1 in its orbit: shooting finds it, with multipliers
    rep = design_report("supports", simulation=True)
    orbit = rep.summary()["orbit"]
    assert orbit["success"] and orbit["residual"] < 1e-10 and orbit["stable"]
    assert orbit["frequency_hz"] == pytest.approx(1 / orbit["period_s"])
    assert all(np.hypot(*m) < 1 for m in orbit["multipliers"])


def test_html_is_self_contained(report, tmp_path):
    html, js = report.save(tmp_path)
    text = html.read_text()
    assert _strict_json(js.read_text()) == report.summary()
    assert not re.search(r"(src|href)\s*=\s*[\"'](?!data:|#)", text), "external resource referenced"
    assert "<link" not in text and "@import" not in text and "url(" not in text
    images = re.findall(r'<img src="data:image/png;base64,([^"]+)"', text)
    assert len(images) == 5  # loci, map, simulation, contact force, damping
    for payload in images:
        assert base64.b64decode(payload).startswith(b"\x89PNG\r\n\x1a\n")
    assert len(re.findall(r"<img ", text)) == 5


def test_stable_drive_needs_no_fix():
    # Lemma 7.3: R Omega < 0 makes steady sliding stable; no simulation then
    rep = design_report(get_model("threads", Drive(R=-100.0)))
    s = _strict_json(rep.to_json())
    assert s["verdict"] == "stable" and s["will_chatter"] is False and s["simulation"] is None
    assert s["mechanism"]["flags"] == 0 and "Lemma 7.3" in s["mechanism"]["explanation"]
    assert s["answer"]["chatter"].startswith("No")
    assert "against the nut's motion" in s["derived"]["load_direction"]
    assert s["damping"]["margin"] > 0




def test_cli_writes_report_and_json(cli, tmp_path):
    design = tmp_path / "drive.toml"
    Drive(m=4.0).save(design)
    code, out, err = cli("report", "--design", str(design), "--no-simulation", "--json",
                         "--uncertain", "mu:0.2:0.25", "--out", str(tmp_path))
    assert code == 0, err
    data = _strict_json(out)
    assert data == _strict_json((tmp_path / "summary.json").read_text())
    assert data["parameters"]["m"]["value"] == 4.0 and data["simulation"] is None
    assert data["uncertain"] == {"mu": [0.2, 0.25, False]}
    assert (tmp_path / "report.html").stat().st_size > 100_000
    stages = [line for line in err.splitlines() if line.startswith("leadscrew report: ")]
    assert len(stages) >= 5 and "wrote" in stages[-1]
    assert "--uncertain mu:0.2:0.25" in (tmp_path / "report.html").read_text()


@pytest.mark.parametrize("extra, needle", [
    (("--uncertain", "mu:0.3:0.1"), "LO < HI"),      # inverted box
    (("--uncertain", "k1:1e6:1e8"), "k1"),           # not a parameter of the thread model
    (("--tune", "c1:0:10"), "c1"),                   # no c1 in the thread model
    (("--discard", "5"), "discard"),                 # discard >= t_end
    (("--set", "mu=20"), "cot"),                     # outside the models' validity
])
def test_cli_invalid_input_is_one_line(cli, tmp_path, extra, needle):
    code, out, err = cli("report", "--no-simulation", "--out", str(tmp_path), *extra)
    assert code == 2
    lines = [line for line in err.splitlines() if not line.startswith("leadscrew report: ")]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in err


def test_cli_help_states_the_default_bounds(cli):
    code, out, _ = cli("report", "--help")
    assert code == 0
    text = " ".join(out.split())
    for name, (lo, hi) in DEFAULT_TUNE_BOUNDS.items():
        assert f"{name} {lo:g}..{hi:g}" in text
    assert "each upper bound raised to 10 times the drive's value when that is larger" in text
    assert f"(default {DEFAULT_REQUIRED_MARGIN:g})" in text
    # what the help says is what default_tuning does: the stated bounds, or 10 x the drive's value
    assert default_tuning(get_model("threads")) == {"c": (0.0, 0.05), "cc": (0.0, 5000.0)}
    assert default_tuning(get_model("threads", Drive(c=0.01)))["c"] == (0.0, pytest.approx(0.1))
    from leadscrew.cli import report as cli_report

    assert cli_report.DEFAULT_REQUIRED_MARGIN == DEFAULT_REQUIRED_MARGIN


@pytest.mark.parametrize("name, change, sentence", [
    ("threads", {"cc": 0.0}, "so it is the damping acting through the asymmetric coupling that destabilizes "
                             "them: the Routh-Hurwitz conditions D4 > 0 (7.33) and D5 > 0 (7.34) fail."),
    ("threads", {"kc": 1e6}, "Without damping the model flutters for 5.46e5 < kc < 1.8e7 N/m (7.25), which "
                             "contains kc = 1e6 N/m."),
    ("supports", {"c1": 0.0}, "All coefficients (7.38)-(7.40) are positive; the Routh-Hurwitz conditions "
                              "D4 > 0 and D5 > 0 of (7.41)-(7.42) fail; the boundary is (7.49)."),
    ("3dof", {}, "here mu = 0.218 > tan(lam) = 0.0975 and R Omega > 0."),
])
def test_mode_coupling_quotes_the_models_own_equations(name, change, sentence):
    # the equation numbers come from model.criteria_equations and model.closed_form_criteria();
    # the 3-DOF model has no closed form, so its explanation ends with the lemmas
    model = get_model(name, Drive(**change))
    an = model.linearize().analyze()
    modes, partner = _mode_numbers(an)
    crit = _criteria(model, _undamped(model).linearize().analyze())
    assert crit.keys() >= model.closed_form_criteria().keys()
    text = explain_mechanism(model, an, MODE_COUPLING, modes, partner, crit)
    assert text.startswith("Mode coupling (flutter)") and text.endswith(sentence)


def _runtime_imports(path: Path) -> set[str]:
    """Modules a source file imports when it runs (``if TYPE_CHECKING:`` blocks left out)."""
    tree = ast.parse(path.read_text())
    skipped = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
               and getattr(node.test, "id", "") == "TYPE_CHECKING" for n in ast.walk(node)}
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and id(node) not in skipped:
            out.add("." * node.level + (node.module or ""))
    return out


def test_data_flows_one_way_from_the_analysis_to_the_page():
    src = Path(html.__file__).parent
    imports = {p.stem: _runtime_imports(p) for p in src.glob("*.py")}
    report_modules = {"design", "results", "_narrative", "_format", "html"}
    inside = {k: {m.lstrip(".") for m in v if m.startswith(".") and not m.startswith("..")} & report_modules
              for k, v in imports.items()}
    assert inside["_format"] == set()
    assert inside["results"] == {"_format", "html"}  # html only inside DesignReport.write_html
    assert inside["_narrative"] == {"_format", "results"}
    assert inside["design"] == {"_narrative", "results", "_format"}
    assert inside["html"] == {"_format"}
    plots = _runtime_imports(src.parent / "plotting" / "report.py")
    # the figures import no analysis: only their sibling plotting modules
    plots = {m for m in plots if not m.startswith("matplotlib")}
    assert plots <= {"__future__", "typing", "._base", ".loci", ".damping"}


def test_page_quotes_the_command_only_when_given(report):
    pngs = dict.fromkeys(("loci", "map", "simulation", "contact", "damping"), b"\x89PNG\r\n\x1a\n")
    assert "Reproduce with" not in html.render_html(report, pngs)
    page = html.render_html(report, pngs, command="leadscrew report --model threads --out DIR")
    assert "Reproduce with <code>leadscrew report --model threads --out DIR</code>." in page


def test_figure_names_of_0_1_warn_and_still_work():
    from matplotlib.figure import Figure

    with pytest.warns(DeprecationWarning, match=r"leadscrew\.plotting\.report\.figure_png"):
        png_data_uri = html.png_data_uri
    assert png_data_uri(Figure(figsize=(1, 1))).startswith("data:image/png;base64,iVBORw0KGgo")
    with pytest.warns(DeprecationWarning, match=r"leadscrew\.plotting\.report\.report_figures"):
        assert callable(html.report_figures)


def test_negative_slope_drive_gets_its_mechanism_and_a_speed_fix():
    # a Stribeck drive at low speed (mu_s = 1.3 mu, v_s = 1e-2 m/s, kc = 1e5 N/m, Omega = 4 rad/s):
    # stable by the chapter's rules, unstable by the slope; mu_s pinned caps the mu ranges
    drive = Drive(mu_s=0.2834, v_s=0.01, kc=1e5, Omega=4.0)
    rep = design_report(get_model("threads", drive), simulation=False)
    s = rep.summary()
    assert s["verdict"] == "unstable"
    assert rep.mechanism.flags & NEGATIVE_SLOPE and not rep.mechanism.flags & MODE_COUPLING
    assert "negative-slope mechanism" in s["answer"]["why"]
    assert max(rep.mu_sweep.values) <= drive.mu_s and rep.uncertain["mu"][1] <= drive.mu_s
    speed = [f for f in rep.fixes if f.param == "Omega"]
    assert speed and speed[0].margin >= s["required_margin_per_s"] - 1e-9
    faster = get_model("threads", drive.replace(Omega=speed[0].value)).linearize().analyze()
    assert -faster.spectral_abscissa >= s["required_margin_per_s"] * (1 - 1e-6)
    assert s["damping"]["certified"] is None  # no certificate for mu(v) yet


def test_a_stribeck_drive_gets_its_orbit_from_idas_sensitivities():
    # the drive of the Stribeck stick-slip study: 43 Hz, stuck 68 % (shooting on IDAS pieces)
    drive = Drive(mu_s=0.2834, v_s=0.01, kc=1e5, Omega=4.0)
    rep = design_report(get_model("threads", drive), simulation=True, t_end=1.0, discard=0.5)
    orbit = rep.summary()["orbit"]
    assert orbit["success"] and orbit["residual"] < 1e-7, orbit["message"]
    assert rep.orbit.parameters["engine"] == "idas" and "idas derivatives" in orbit["message"]
    assert orbit["sequence"][:2] == ["slip+", "stick"]
    # the orbit's frequency is the run's stick-slip frequency
    run_hz = rep.simulation.summary(0.5)["dominant_frequency_hz"]
    assert orbit["frequency_hz"] == pytest.approx(run_hz, rel=2e-2)
