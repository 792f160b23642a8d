"""Parameter loops L = a1/a0: root locus, Nyquist crossings and margins (leadscrew.locus)."""

from __future__ import annotations

import numpy as np
import pytest

from leadscrew import Drive, ParameterError, criteria, get_model
from leadscrew.loci import unstable_intervals
from leadscrew.locus import parameter_loop
from matching import match_roots

FIG_7_9 = dict(m=1.0, c=4e-4, cc=1e2, kc=4e5)  # physics.rst, checks: unstable for 2.18e5 < kc < 6.64e5

AFFINE = [
    ("threads", "kc"), ("threads", "cc"), ("threads", "mu"), ("threads", "m"), ("threads", "c"),
    ("supports", "k1"), ("supports", "c1"), ("supports", "m1"),
    ("3dof", "kc"), ("3dof", "k1"), ("3dof", "mu"), ("3dof", "m1"),
]


@pytest.mark.parametrize(("model_name", "param"), AFFINE)
def test_root_locus_equals_direct_eigenvalues(model_name, param):
    # physics.rst, linear: the root locus of L in the gain p is exactly the eigenvalue locus in p
    drive = Drive(c=3e-4)
    model = get_model(model_name, drive)
    loop = parameter_loop(model, param)
    p0 = float(getattr(drive, param))
    gains = p0 * np.geomspace(0.2, 1.5, 25)  # mu stays below cot(lam)
    rl = loop.root_locus(gains)
    direct = np.linalg.eigvals(get_model(model_name, drive.replace(**{param: gains})).state_matrix())
    for loci, ev in zip(rl.loci, direct, strict=True):
        # the two are independent computations (companion roots vs. Hessenberg QR)
        assert np.max(np.abs(match_roots(loci, ev) - ev) / np.maximum(np.abs(ev), 1.0)) < 1e-7
    # and a0 + p a1 is the model's characteristic polynomial, coefficient by coefficient
    poly = get_model(model_name, drive.replace(**{param: gains})).characteristic_polynomial()
    np.testing.assert_allclose(loop.polynomial(gains), poly, rtol=1e-9, atol=1e-12 * np.abs(poly).max())


def test_nyquist_crossings_equal_interval_edges():
    model = get_model("threads", Drive(**FIG_7_9))
    loop = parameter_loop(model, "kc")
    c = loop.crossings()
    edges = np.ravel(unstable_intervals(model, "kc", 1e4, 1e6, log=True))
    # second method: the exact verdict bisected in kc (leadscrew.loci), to 1e-6
    np.testing.assert_allclose(c.p_star, edges, rtol=1e-6)
    assert c.boundary.all() and not c.conservative
    # L(i w) = -1 / p* at the crossing frequencies
    L = np.array([complex(loop.loop(1j * w)) for w in c.omega])
    np.testing.assert_allclose(L, -1.0 / c.p_star, rtol=1e-6)
    # the Nyquist response passes through those points
    resp = loop.nyquist()
    z = np.asarray(loop.loop(resp.contour)).ravel()
    for p in c.p_star:
        assert np.min(np.abs(z - (-1.0 / p))) < 1e-3 / p


def test_nyquist_crossing_in_cc_matches_interval():
    model = get_model("threads", Drive(**FIG_7_9))
    loop = parameter_loop(model, "cc")
    (iv,) = unstable_intervals(model, "cc", 1.0, 1e4, log=True)
    assert iv[0] == 1.0  # Lemma 7.5: small cc with c != 0 is unstable down to the range end
    assert loop.crossings().p_star[loop.crossings().boundary] == pytest.approx([iv[1]], rel=1e-6)


def test_margins_read_as_distance_to_flutter():
    loop = parameter_loop(get_model("threads", Drive(**FIG_7_9)), "kc")
    mg = loop.margins()
    assert not mg.stable  # kc = 4e5 lies inside 2.18e5 .. 6.64e5 (physics.rst, checks)
    assert (mg.lower, mg.upper) == pytest.approx((2.18e5, 6.64e5), rel=2e-3)
    assert mg.upper_factor == pytest.approx(mg.upper / 4e5)
    # a stable design at kc = 1e5 can grow by the factor 2.18e5 / 1e5 before flutter
    mg = parameter_loop(get_model("threads", Drive(**{**FIG_7_9, "kc": 1e5})), "kc").margins()
    assert mg.stable and mg.upper_factor == pytest.approx(2.181, rel=1e-3)


def test_undamped_loop_is_conservative_and_margin_is_closed_form():
    drive = Drive(m=15.0, c=0.0, cc=0.0, kc=5e5)
    loop = parameter_loop(get_model("threads", drive), "kc")
    assert loop.crossings().conservative
    mg = loop.margins()
    # Fig. 7.4: flutter at the root of (7.25), 9.66e5; unstable beyond (7.21), so no upper boundary
    assert mg.upper == pytest.approx(float(criteria.flutter_kc(drive)[0]), rel=1e-6)
    assert np.isnan(mg.lower)


@pytest.mark.parametrize(("model_name", "param", "match"), [
    ("supports", "mu", "not enter .* as a rank-one affine term.*sweep"),
    ("threads", "lam_deg", "rank-one affine.*sweep"),
    ("threads", "R", "does not change"),
    ("threads", "k1", "does not enter the 'threads' model"),
])
def test_non_affine_parameters_are_refused_clearly(model_name, param, match):
    with pytest.raises(ParameterError, match=match):
        parameter_loop(get_model(model_name), param)


def test_plots_label_gain_in_units():
    loop = parameter_loop(get_model("threads", Drive(**FIG_7_9)), "kc")
    h = loop.plot_locus()
    colorbar_axes = h.figure.axes[-1]
    assert "[N/m]" in colorbar_axes.get_ylabel()
    texts = [t.get_text() for t in loop.plot_nyquist().axes.flat[0].texts]
    assert any("kc* = 2.181e+05 N/m" in t for t in texts) and any("6.644e+05" in t for t in texts)
