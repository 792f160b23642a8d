"""Certified robust stability: verdicts against dense scans and NumPy eigenvalues, margins, re-checks."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from leadscrew import Drive, get_model
from leadscrew.certify import (
    CERTIFIED,
    UNDECIDED,
    VIOLATED,
    CertificateError,
    certified_margin,
    certify,
    check_certificate,
)
from leadscrew.certify._taylor import Evaluator, _shifted_coefficients
from leadscrew.design.box import UncertaintyBox, margins
from leadscrew.errors import ParameterError
from leadscrew.plotting import PlotHandle

#: A damped drive, stable over the report's default box for every model (decay rate ~20 1/s,
#: the torsional mode k / c).
DAMPED = Drive(c=0.05, cc=5000.0, c1=5000.0)


def damped(name: str) -> Drive:
    """DAMPED, with the load reversed (s = -1, Lemma 7.3) for the support model, which no
    damping stabilizes on the default box with an overrunning load."""
    return DAMPED.replace(R=-100.0) if name == "supports" else DAMPED


#: The report's default box (report.default_uncertainty) around the default drive.
MU = (0.7 * 0.218, 1.3 * 0.218)
STIFFNESS = {"threads": "kc", "supports": "k1", "3dof": "kc"}


def default_box(name: str) -> dict:
    stiff = STIFFNESS[name]
    p = Drive().as_dict()[stiff]
    return {"mu": MU, stiff: (p / 3, 3 * p, True)}


def max_real_part(model, point: dict) -> float:
    """Largest real part of the eigenvalues of the state matrix at a point (NumPy)."""
    drive = model.drive.replace(**point)
    return float(np.linalg.eigvals(type(model)(drive).state_matrix()).real.max())


def scan(model, box: dict, n: int) -> np.ndarray:
    """Decay rate -max Re(lambda) [1/s] on an n^d grid of the box, endpoints included."""
    b = UncertaintyBox.from_mapping(box, model)
    grids = np.meshgrid(*b.axes(n), indexing="ij")
    return margins(model, dict(zip(b.names, grids, strict=True)))[0]


def sliver_box(name: str) -> dict:
    """A (mu, kc) box whose unstable part is a sliver between the lines of a 101 x 101 scan.

    With contact damping cc = 1000 N s/m the critical friction coefficient mu_c(kc) of the
    flutter boundary has a minimum mu* at some kc*. The box's kc axis (log, 0.2 decades)
    puts kc* half-way between two scan lines, and its top edge lies at mu* + eps with eps
    half the rise of mu_c to those lines: only a sliver about kc* is unstable.
    """
    model = get_model(name, Drive(cc=1000.0))

    def mu_c(log_kc):
        return brentq(lambda mu: float(margins(model, {"mu": mu, "kc": 10**log_kc})[0]), 0.02, 0.4,
                      xtol=1e-15)

    res = minimize_scalar(mu_c, bounds=(5.0, 7.5), method="bounded", options={"xatol": 1e-10})
    log_lo, span = res.x - 0.505 * 0.2, 0.2
    lines = log_lo + span * np.array([50, 51]) / 100
    eps = 0.5 * (min(mu_c(x) for x in lines) - res.fun)
    assert eps > 0
    return {"mu": (0.09, res.fun + eps), "kc": (10**log_lo, 10 ** (log_lo + span), True)}


@pytest.mark.parametrize("name", ["threads", "3dof"])
def test_sliver_missed_by_a_dense_scan_is_violated_with_a_valid_witness(name):
    box = sliver_box(name)
    model = get_model(name, Drive(cc=1000.0))
    assert scan(model, box, 101).min() > 0  # the scan calls the box stable
    cert = certify(model, box)
    assert cert.verdict == VIOLATED
    w = cert.witness
    for k, (lo, hi, _) in UncertaintyBox.from_mapping(box, model).as_dict().items():
        assert lo <= w[k] <= hi
    assert max_real_part(model, w) >= 0.0
    assert cert.witness_abscissa == pytest.approx(max_real_part(model, w), rel=1e-9, abs=1e-12)
    # the witness lies in the sliver: above the 101-point scan's mu lines, near the top edge
    assert w["mu"] > box["mu"][1] - (box["mu"][1] - box["mu"][0]) / 100


@pytest.mark.parametrize("name", ["threads", "supports", "3dof"])
def test_default_box_of_a_damped_drive_is_certified_and_rechecks(name, tmp_path):
    model = get_model(name, damped(name))
    box = default_box(name)
    cert = certify(model, box)
    assert cert.verdict == CERTIFIED and cert.witness is None and cert.undecided_fraction == 0.0
    assert set(cert.leaves_status) == {"stable"}
    assert scan(model, box, 41).min() > 0  # agrees with the eigenvalues
    again = check_certificate(cert.save(tmp_path / "cert.json"))
    assert again.verdict == CERTIFIED and set(again.leaves_status) == {"stable"}


@pytest.mark.parametrize("name", ["threads", "supports", "3dof"])
def test_default_drive_is_violated_on_its_default_box(name):
    model = get_model(name)
    cert = certify(model, default_box(name))
    assert cert.verdict == VIOLATED
    assert max_real_part(model, cert.witness) >= 0.0


def test_decay_rate_requirement_alpha():
    # decay rate 20.006 .. 20.025 1/s over mu in 0.1 .. 0.2834 (the torsional mode)
    model = get_model("threads", DAMPED)
    box = {"mu": (0.1, 0.2834)}
    rates = scan(model, box, 2001)
    assert 20.0 < rates.min() < 20.01 < rates.max()
    assert certify(model, box, alpha=20.0).verdict == CERTIFIED
    cert = certify(model, box, alpha=20.01)
    assert cert.verdict == VIOLATED
    assert max_real_part(model, cert.witness) >= -20.01


def test_three_parameter_certificate_of_the_3dof_model():
    model = get_model("3dof", DAMPED)
    box = {"mu": (0.18, 0.26), "kc": (1e7, 4e7, True), "k1": (5e7, 2e8, True)}
    cert = certify(model, box)
    assert cert.verdict == CERTIFIED
    assert scan(model, box, 9).min() > 0
    lo, hi = cert.box.to_unit(cert.leaves_lo), cert.box.to_unit(cert.leaves_hi)
    assert np.prod(hi - lo, axis=1).sum() == pytest.approx(1.0, rel=1e-12)  # the leaves tile the box


def test_undecided_at_the_subdivision_limit_reports_where():
    model = get_model("threads", Drive(cc=1000.0))
    box = {"mu": (0.09, 0.12), "kc": (1e6, 3e6, True)}  # crosses the flutter boundary
    cert = certify(model, box, max_boxes=1)
    assert cert.verdict in (UNDECIDED, VIOLATED)
    cert = certify(model, {"mu": (0.09, 0.1), "kc": (1e6, 3e6, True)}, max_boxes=2)
    assert cert.verdict == UNDECIDED and cert.witness is None
    assert 0 < cert.undecided_fraction <= 1
    summary = cert.summary()
    assert summary["boxes"] == 2 and summary["undecided_boxes"]
    for b in summary["undecided_boxes"]:
        assert 0.09 <= b["mu"][0] < b["mu"][1] <= 0.1
    assert summary["undecided_hull"]["kc"][0] >= 1e6


@pytest.mark.parametrize("name, drive", [("threads", DAMPED), ("threads", Drive()), ("supports", Drive()),
                                         ("supports", damped("supports")), ("3dof", DAMPED)])
def test_margin_bracket_contains_the_minimum_of_a_dense_scan(name, drive, tmp_path):
    model = get_model(name, drive)
    box = default_box(name)
    cert = certified_margin(model, box)
    lower, upper = cert.margin_lower, cert.margin_upper
    assert cert.verdict == CERTIFIED and cert.alpha == lower
    assert upper - lower <= max(0.01 * abs(upper), 0.1) + 1e-12
    dense = scan(model, box, 301)
    assert lower <= dense.min()
    assert dense.min() <= upper + 1e-3 * abs(upper)  # the grid's own error near an interior minimum
    assert -max_real_part(model, cert.worst_point) == pytest.approx(upper, rel=1e-9)
    check_certificate(cert.save(tmp_path / "margin.json"))


def test_margin_with_an_explicit_tolerance():
    model = get_model("threads", DAMPED)
    cert = certified_margin(model, default_box("threads"), tol=0.05)
    assert 0 < cert.margin_upper - cert.margin_lower <= 0.05 and cert.tol == 0.05


def tamper(path, edit):
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["drive"].update(cc=100.0, c=2e-4), "not proved stable"),  # an unstable drive
    (lambda d: d.update(alpha_per_s=20.1), "not proved stable"),  # a decay rate the box misses
    (lambda d: d["leaves"].pop(), "do not tile"),
    (lambda d: d["leaves"][0]["hi"].__setitem__(0, d["leaves"][0]["hi"][0] * 0.999), "do not tile"),
    (lambda d: d["box"]["mu"].__setitem__(1, 0.3), "do not tile"),
    (lambda d: d.update(margin_lower_per_s=19.99), "not the certified alpha"),
    (lambda d: d.update(margin_upper_per_s=19.9), "not margin_upper"),
    (lambda d: d.update(format="other"), "not a leadscrew certificate"),
])
def test_recheck_rejects_a_tampered_certificate(tmp_path, edit, message):
    model = get_model("threads", DAMPED)
    cert = certified_margin(model, default_box("threads"))
    path = cert.save(tmp_path / "cert.json")
    check_certificate(path)
    with pytest.raises(CertificateError, match=message):
        check_certificate(tamper(path, edit))


def test_recheck_rejects_a_false_witness(tmp_path):
    model = get_model("threads")
    box = {"mu": (0.05, 0.2834), "kc": (6.6667e6, 6e7, True)}  # stable at mu = 0.05
    cert = certify(model, box)
    path = cert.save(tmp_path / "violated.json")
    assert check_certificate(path).verdict == VIOLATED
    assert max_real_part(model, {"mu": 0.05, "kc": 2e7}) < 0
    with pytest.raises(CertificateError, match="violates nothing"):
        check_certificate(tamper(path, lambda d: d["witness"].update(mu=0.05, kc=2e7)))
    with pytest.raises(CertificateError, match="outside the box"):
        check_certificate(tamper(path, lambda d: d["witness"].update(mu=0.5)))
    path = cert.save(tmp_path / "violated.json")
    w = np.array([cert.witness[n] for n in cert.box.names])
    (at,) = [i for i, (lo, hi) in enumerate(zip(cert.leaves_lo, cert.leaves_hi, strict=True))
             if np.all((lo <= w) & (w <= hi))]

    def claim_stable(d):
        d["leaves"][at]["status"] = "stable"

    with pytest.raises(CertificateError, match="claimed stable"):
        check_certificate(tamper(path, claim_stable))


@pytest.mark.parametrize("name", ["threads", "supports", "3dof"])
def test_enclosures_contain_the_float_coefficients(name):
    # the Taylor-model range of every coefficient of p(s - alpha) over a box contains its value
    # at points of the box, computed from the model's float characteristic polynomial
    model = get_model(name)
    stiff = STIFFNESS[name]
    box = UncertaintyBox.from_mapping({"mu": (0.15, 0.28), stiff: (1e7, 5e7, True), "lam_deg": (4.0, 7.0)},
                                      model)
    alpha = 30.0
    ev = Evaluator(model, box, alpha)
    c, h = 0.5 * (box.lo + box.hi), 0.5 * (box.hi - box.lo) * (1 + 1e-12)
    ranges = [t.range() for t in _shifted_coefficients(model, ev._values(ev.box_space, c, h), alpha)]
    rng = np.random.default_rng(7)
    for x in box.to_physical(rng.random((20, 3))):
        drive = model.drive.replace(**dict(zip(box.names, x, strict=True)))
        p = type(model)(drive).characteristic_polynomial()
        shifted = np.polynomial.Polynomial(p[::-1])(np.polynomial.Polynomial([-alpha, 1.0])).coef[::-1]
        for r, v in zip(ranges, shifted, strict=True):  # up to the rounding of the float polynomial
            assert r.lower() <= v + 1e-9 * abs(v) and v - 1e-9 * abs(v) <= r.upper()


@pytest.mark.parametrize("box, match", [
    ({}, "at least one"),
    ({"mu": (0.3, 0.2)}, "LO < HI"),
    ({"mu": (0.2, 0.2)}, "LO < HI"),
    ({"kc": (-1e6, 1e7, True)}, "log range"),
    ({"m1": (0.1, 0.3)}, "does not enter"),
    ({"mu": (0.1, 0.2), "kc": (1e6, 2e6), "cc": (1, 2), "c": (0.0, 1e-3)}, "1 to 3"),
    ({"R": (-50.0, 100.0)}, "sliding direction"),
])
def test_bad_boxes_raise_parameter_error(box, match):
    with pytest.raises(ParameterError, match=match):
        certify(get_model("threads"), box)


def test_negative_alpha_and_bad_limits_raise():
    model = get_model("threads", DAMPED)
    with pytest.raises(ParameterError, match="alpha"):
        certify(model, {"mu": (0.1, 0.2)}, alpha=-1.0)
    with pytest.raises(ParameterError, match="max_boxes"):
        certify(model, {"mu": (0.1, 0.2)}, max_boxes=0)
    with pytest.raises(ParameterError, match="tol"):
        certified_margin(model, {"mu": (0.1, 0.2)}, tol=0.0)


@pytest.mark.parametrize("box", [{"mu": (0.1, 0.2834)}, default_box("threads"),
                                 {**default_box("threads"), "cc": (1000.0, 6000.0)}])
def test_plot_has_a_legend_entry_for_every_outcome(box):
    model = get_model("threads", Drive(c=0.05, cc=5000.0))
    cert = certify(model, box, alpha=20.01, max_boxes=60, exhaustive=True)
    handle = cert.plot()
    assert isinstance(handle, PlotHandle)
    labels = {t.get_text() for t in handle.axes.flat[0].get_legend().get_texts()}
    expected = {"proved stable": "stable", "proved unstable": "unstable",
                "undecided (subdivision limit)": "undecided"}
    assert {k for k, v in expected.items() if v in cert.leaves_status} <= labels
    assert "witness" in labels


@pytest.mark.parametrize(("box", "crosses"), [(default_box("threads"), True),
                                              ({"mu": (0.15, 0.16), "kc": (6.67e6, 6e7, True)}, False)])
def test_plot_keys_the_boundary_only_where_the_map_crosses_it(box, crosses):
    cert = certify(get_model("threads", Drive(c=0.05, cc=5000.0)), box, alpha=20.01, max_boxes=60,
                   exhaustive=True)
    rate = cert.decay_map()[2]
    assert (np.nanmin(rate) < 0.0 < np.nanmax(rate)) == crosses
    labels = {t.get_text() for t in cert.plot().axes.flat[0].get_legend().get_texts()}
    assert ("boundary: decay rate = alpha" in labels) == crosses


@pytest.mark.parametrize(("drive", "box", "name"), [
    (Drive(v_s=1e-2, mu_s=0.28), {"kc": (1e6, 1e7)}, "v_s"),
    (Drive(mu_v=0.1), {"kc": (1e6, 1e7)}, "mu_v"),
    (Drive(), {"v_s": (1e-3, 1e-2)}, "v_s"),
])
def test_velocity_dependent_friction_is_refused_by_name(drive, box, name):
    with pytest.raises(ParameterError, match=name):
        certify(get_model("threads", drive), box)
