"""Linear analysis: the chapter's numbers (physics.rst, checks), the lemmas, verdicts
against eigenvalues, and the python-control / MATLAB / JSON exports."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.io import loadmat

from leadscrew import MODELS, CompliantSupports, CompliantThreads, Drive, ThreeDOF, criteria
from leadscrew.polynomials import MARGINAL, STABLE, UNSTABLE, classify
from strategies import drives

UNDAMPED = {"c": 0.0, "cc": 0.0, "c1": 0.0}


def verdict(model) -> int:
    return int(classify(model.characteristic_polynomial()))


def eigen_verdict(model, rtol=1e-7) -> int | None:
    """Verdict from eigenvalues, or None when a real part is too close to zero to tell."""
    ev = np.linalg.eigvals(model.state_matrix())
    scale = np.abs(ev).max()
    re = ev.real.max()
    if abs(re) < rtol * scale:
        return None
    return UNSTABLE if re > 0 else STABLE


# ---------------------------------------------------------------- physics.rst, checks
def test_flutter_onset_m15_undamped():
    # physics.rst, checks / Fig. 7.4: m = 15, undamped, mu = 0.218: onset at 9.65e5 (reconstruction 9.66e5)
    d = Drive(m=15.0, **UNDAMPED)
    lo, hi = criteria.flutter_kc(d)
    assert float(lo) == pytest.approx(9.66e5, rel=5e-4)
    assert verdict(CompliantThreads(d.replace(kc=0.999 * lo))) == MARGINAL
    assert verdict(CompliantThreads(d.replace(kc=1.001 * lo))) == UNSTABLE


def test_flutter_boundary_tangent_to_mu_tan_lam_at_m_k_over_I():
    # physics.rst, checks / Fig. 7.1: m = 5, the undamped flutter boundary touches mu = tan(lam)
    # at kc = m k / I = 1.60e6: there the two roots of (7.25) coincide.
    d = Drive(m=5.0, **UNDAMPED)
    lo, hi = criteria.flutter_kc(d.replace(mu=d.tan_lam * (1 + 1e-9)))
    assert float(lo) == pytest.approx(1.60e6, rel=2e-3)
    assert float(hi) == pytest.approx(float(lo), rel=1e-3)
    assert 5.0 * 1.0 / 3.12e-6 == pytest.approx(1.60e6, rel=2e-3)
    below = criteria.flutter_kc(d.replace(mu=0.95 * d.tan_lam))
    assert np.isnan(below[0])  # Lemma 7.1: no mode coupling for mu < tan(lam)


@pytest.mark.parametrize(
    ("c", "cc", "lo", "hi"),
    [  # physics.rst, checks reconstruction of Figs. 7.9, 7.11, 7.13 (m = 1)
        (4e-4, 1e2, 2.18e5, 6.64e5),
        (5e-5, 1e2, 7.14e4, 7.21e5),
        (5e-5, 10.0, 1.84e5, 7.82e5),
    ],
)
def test_damped_unstable_kc_ranges(c, cc, lo, hi):
    kc = np.geomspace(1e4, 1e6, 4001)  # spacing 0.12 %, finer than the 3 digits checked
    v = classify(CompliantThreads(Drive(m=1.0, c=c, cc=cc, kc=kc)).characteristic_polynomial())
    unstable = kc[v == UNSTABLE]
    assert unstable.min() == pytest.approx(lo, rel=3e-3)
    assert unstable.max() == pytest.approx(hi, rel=3e-3)
    # one contiguous interval
    idx = np.flatnonzero(v == UNSTABLE)
    assert np.all(np.diff(idx) == 1)


def test_undamped_natural_frequencies_m5_kc_2e7():
    # physics.rst, checks: about 148.2 and 194.6 Hz in the chapter, 147.9 and 195.0 reconstructed
    an = CompliantThreads(Drive(m=5.0, kc=2e7, **UNDAMPED)).linearize().analyze()
    assert an.verdict == "marginal"
    f = np.unique(np.round(an.frequencies_hz, 1))
    np.testing.assert_allclose(f, [147.9, 195.0], atol=0.05)
    np.testing.assert_allclose(an.damping_ratios, 0.0, atol=1e-12)


def test_mtilde1_ratio():
    # physics.rst, checks / (7.43)-(7.47): m~1 / m = -0.0115 for mu = 0.218 (chapter: about -0.012)
    assert float(criteria.mtilde1(Drive()) / Drive().m) == pytest.approx(-0.0115, abs=5e-5)


# ------------------------------------------------------------ closed-form criteria
@settings(max_examples=60, deadline=None)
@given(drives())
def test_routh_hurwitz_coefficients_are_the_characteristic_polynomial(d):
    # (7.30)-(7.32) and (7.38)-(7.40) against the polynomial from M, C, K
    p = CompliantThreads(d).characteristic_polynomial()
    np.testing.assert_allclose(criteria.routh_hurwitz_threads(d).coefficients, p, rtol=1e-9,
                               atol=1e-12 * np.abs(p).max())
    p = CompliantSupports(d).characteristic_polynomial() / (d.rm**2 * d.tan_lam**2)
    np.testing.assert_allclose(criteria.routh_hurwitz_supports(d).coefficients, p, rtol=1e-9,
                               atol=1e-12 * np.abs(p).max())


@settings(max_examples=60, deadline=None)
@given(drives(damped=False))
def test_undamped_criteria_721_722_match_verdict(d):
    # (7.21)/(7.22): unstable iff a2 > 0 or a2^2 - 4 a0 a4 < 0
    und = criteria.undamped_threads(d)
    assume(abs(und.discriminant) > 1e-6 * und.a2**2)
    expected = UNSTABLE if und.unstable else MARGINAL
    assert verdict(CompliantThreads(d)) == expected
    np.testing.assert_allclose([und.a4, -und.a2, und.a0],
                               CompliantThreads(d).characteristic_polynomial()[::2], rtol=1e-9)


@settings(max_examples=60, deadline=None)
@given(drives(damped=False), st.floats(0.01, 0.9))
def test_flutter_kc_roots_zero_the_discriminant(d, frac):
    # (7.25): the roots in kc make the discriminant of (7.22) vanish; coupling needs a
    # self-locking drive with R Omega > 0 (Lemma 7.1), so draw those
    t = d.tan_lam
    d = d.replace(R=abs(d.R), Omega=abs(d.Omega), mu=t + frac * (1 / t - t))
    lo, hi = criteria.flutter_kc(d)
    assume(np.isfinite(lo))
    for kc in (lo, hi):
        und = criteria.undamped_threads(d.replace(kc=float(kc)))
        assert abs(und.discriminant) <= 1e-7 * und.a2**2


@settings(max_examples=60, deadline=None)
@given(drives(), st.sampled_from(["threads", "supports"]))
def test_routh_hurwitz_D_conditions_equal_verdict(d, name):
    rh = (criteria.routh_hurwitz_threads if name == "threads" else criteria.routh_hurwitz_supports)(d)
    model = MODELS[name](d)
    assume(abs(rh.D5) > 1e-6 * abs(rh.D4 * rh.coefficients[3]))
    assert verdict(model) == (STABLE if rh.stable else UNSTABLE)


# --------------------------------------------------------------- the verdict
@settings(max_examples=100, deadline=None)
@given(drives(), st.sampled_from(list(MODELS)))
def test_hurwitz_verdict_equals_eigenvalue_verdict(d, name):
    model = MODELS[name](d)
    ev = eigen_verdict(model)
    assume(ev is not None)
    assert verdict(model) == ev


@settings(max_examples=60, deadline=None)
@given(drives(damped=False), st.sampled_from(list(MODELS)))
def test_undamped_models_are_at_best_marginal(d, name):
    # physics.rst, stability: an undamped system has no asymptotic stability
    model = MODELS[name](d)
    v = verdict(model)
    assert v in (MARGINAL, UNSTABLE)
    if v == MARGINAL:
        ev = np.linalg.eigvals(model.state_matrix())
        np.testing.assert_allclose(ev.real, 0.0, atol=1e-6 * np.abs(ev).max())


def test_verdict_not_flipped_by_rounding():
    # the eigenvalue real parts of an undamped model are rounding noise of either sign
    model = ThreeDOF(Drive(kc=1e5, k1=1e9, **UNDAMPED))
    ev = np.linalg.eigvals(model.state_matrix())
    assert np.abs(ev.real).max() < 1e-8 * np.abs(ev).max()
    assert model.linearize().analyze().verdict == "marginal"


# ---------------------------------------------------------------- the lemmas
@settings(max_examples=60, deadline=None)
@given(drives(damped=False), st.booleans(), st.floats(0.0, 0.999))
def test_lemma_7_1_undamped_coupling_needs_self_locking_and_R_Omega_positive(d, opposing_load, frac):
    # break one of the two necessary conditions: R Omega < 0, or mu < tan(lam) with R Omega > 0;
    # then neither coupling (7.22) nor (7.21) can occur (G0 > 0 makes a2 < 0): marginal
    if opposing_load:
        d = d.replace(R=-abs(d.R) * np.sign(d.Omega))
    else:
        d = d.replace(R=abs(d.R) * np.sign(d.Omega), mu=frac * d.tan_lam)
    und = criteria.undamped_threads(d)
    assert not und.flutter and not und.divergence_like
    assert verdict(CompliantThreads(d)) == MARGINAL


@settings(max_examples=60, deadline=None)
@given(drives())
def test_lemma_7_3_R_Omega_negative_is_stable(d):
    d = d.replace(R=-abs(d.R) * np.sign(d.Omega))
    assert verdict(CompliantThreads(d)) == STABLE
    # Remark 7.5: the same for the support model with (k1, c1) in place of (kc, cc)
    assert verdict(CompliantSupports(d)) == STABLE


@settings(max_examples=60, deadline=None)
@given(drives(), st.floats(0.0, 0.999))
def test_lemma_7_4_not_self_locking_is_stable(d, frac):
    d = d.replace(R=abs(d.R) * np.sign(d.Omega), mu=frac * d.tan_lam)
    assert verdict(CompliantThreads(d)) == STABLE
    assert verdict(CompliantSupports(d)) == STABLE


@settings(max_examples=60, deadline=None)
@given(drives(), st.floats(1.01, 3.0), st.sampled_from(["c", "cc"]))
def test_lemmas_7_5_7_6_one_damper_alone_destabilizes(d, factor, zero):
    # Lemma 7.5 (cc = 0, c != 0) and Lemma 7.6 (c = 0, cc != 0): unstable when self-locking, R Omega > 0
    mu = min(factor * d.tan_lam, 0.9 / d.tan_lam)
    assume(mu > 1.01 * d.tan_lam)
    d = d.replace(R=abs(d.R) * np.sign(d.Omega), mu=mu, **{zero: 0.0})
    rh = criteria.routh_hurwitz_threads(d)
    # the proofs' closed forms: D5 = c^2 kbar_c^2 mbar^2 (1 - mu cot lam) or cc^2 k^2 ...
    other = d.c * d.kbar_c if zero == "cc" else d.cbar_c * d.k
    d5 = other**2 * d.mbar**2 * (1 - d.mu / d.tan_lam)
    # D5 = D4 a1 - a0 a3^2 (over a positive factor): its sign is decidable in floating point
    # only where it stands above the rounding of those terms (a draw with kc = 1e8, cc = 1
    # grows at 6e-13 1/s beside 1e4 rad/s: marginal to every exact test in doubles)
    a1 = rh.coefficients[..., 3]
    assume(abs(d5) > 1e-9 * abs(float(rh.D4 * a1)))
    assert verdict(CompliantThreads(d)) == UNSTABLE
    assert float(rh.D5) == pytest.approx(d5, rel=1e-6)


# -------------------------------------------------------------- analysis object
def test_analysis_quantities_consistent():
    an = ThreeDOF().linearize().analyze()
    ev = an.eigenvalues
    np.testing.assert_allclose(an.frequencies_hz, np.abs(ev.imag) / (2 * np.pi))
    np.testing.assert_allclose(an.natural_frequencies_hz, np.abs(ev) / (2 * np.pi))
    np.testing.assert_allclose(an.damping_ratios, -ev.real / np.abs(ev))
    assert an.spectral_abscissa == ev.real.max()
    # sorted by natural frequency
    assert np.all(np.diff(np.abs(ev)) >= -1e-9 * np.abs(ev).max())


# ------------------------------------------------------------------- exports
@settings(max_examples=30, deadline=None)
@given(drives(), st.sampled_from(list(MODELS)))
def test_statespace_poles_equal_model_eigenvalues(d, name):
    lin = MODELS[name](d).linearize()
    poles = np.sort_complex(control.poles(lin.to_statespace()))
    np.testing.assert_allclose(poles, np.sort_complex(lin.eigenvalues), rtol=1e-9,
                               atol=1e-9 * np.abs(lin.eigenvalues).max())


def test_statespace_names_and_interconnect():
    sys = ThreeDOF().linearize().to_statespace()
    assert sys.state_labels == ["y1", "y2", "y3", "y4", "y5", "y6"]
    assert sys.input_labels == ["theta_i", "R", "T_d"]
    assert sys.output_labels == ["theta", "x", "N", "x1"]
    # a proportional loop on the motor angle closes through named signals
    ctrl = control.ss([], [], [], [[-0.5]], inputs=["theta"], outputs=["theta_i"], name="ctrl")
    closed = control.interconnect([sys, ctrl], inplist=["R", "T_d"], outlist=["theta", "N"],
                                  check_unused=False)
    assert closed.nstates == 6
    # static check: the DC gain from the load to the contact force is 1/r20 per newton
    # for the support model with a clamped motor (nut equation N r20 = R - m x'')
    sup = CompliantSupports().linearize().to_statespace()
    dc = control.dcgain(sup)
    assert dc[2, 1] == pytest.approx(1.0 / Drive().r20, rel=1e-9)


def test_static_gain_threads_load_to_nut_displacement():
    # closed form: a static load dR compresses the thread by dR / (r20 kc) along the normal, and
    # the screw turns by -rm xi0 dR / k (7.2); the nut moves by the sum along the axis
    d = Drive()
    dc = control.dcgain(CompliantThreads(d).linearize().to_statespace())
    dtheta = -d.rm * d.xi0 / d.k
    dx = (1.0 / (d.r20 * d.kc) + d.rm * np.sin(d.lam) * dtheta) / np.cos(d.lam)
    assert dc[0, 1] == pytest.approx(dtheta, rel=1e-9)
    assert dc[1, 1] == pytest.approx(dx, rel=1e-9)
    assert dc[2, 1] == pytest.approx(1.0 / d.r20, rel=1e-9)


@pytest.mark.parametrize("name", list(MODELS))
def test_export_mat_and_json(tmp_path, name):
    lin = MODELS[name]().linearize()
    mat = loadmat(lin.save(tmp_path / "sys.mat"))
    np.testing.assert_array_equal(mat["A"], lin.A)
    np.testing.assert_array_equal(mat["D"], lin.D)
    # names are cell arrays in MATLAB (object arrays of strings in scipy)
    assert [n.item() for n in mat["state_names"].ravel()] == list(lin.state_names)
    assert [n.item() for n in mat["output_names"].ravel()] == list(lin.output_names)
    assert float(np.ravel(mat["parameters"]["kc"][0, 0])[0]) == lin.drive.kc
    data = json.loads(lin.save(tmp_path / "sys.json").read_text())
    np.testing.assert_array_equal(np.array(data["B"]), lin.B)
    assert data["output_names"] == list(lin.output_names)
    assert data["parameters"]["lam_deg"] == 5.57
