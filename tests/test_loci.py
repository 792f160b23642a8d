"""Eigenvalue sweeps and unstable intervals in one parameter (leadscrew.loci)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from leadscrew import Drive, ParameterError, criteria, get_model
from leadscrew.loci import eigenvalue_loci, unstable_intervals


def abscissa(model_name, drive, param, values):
    """Spectral abscissa from direct eigenvalues of the state matrix (the second method)."""
    model = get_model(model_name, drive.replace(**{param: np.asarray(values, dtype=float)}))
    return np.linalg.eigvals(model.state_matrix()).real.max(axis=-1)


# physics.rst, checks (the chapter's Figs. 7.9, 7.11, 7.13, reconstructed to 3 digits)
SPEC_DAMPED = [
    (dict(m=1.0, c=4e-4, cc=1e2), (2.18e5, 6.64e5)),
    (dict(m=1.0, c=5e-5, cc=1e2), (7.14e4, 7.21e5)),
    (dict(m=1.0, c=5e-5, cc=10.0), (1.84e5, 7.82e5)),
]


@pytest.mark.parametrize(("kw", "expected"), SPEC_DAMPED)
def test_damped_intervals_match_spec_and_direct_eigenvalues(kw, expected):
    drive = Drive(**kw)
    (iv,) = unstable_intervals(get_model("threads", drive), "kc", 1e4, 1e6, log=True)
    # physics.rst, checks states 3 digits, truncated rather than rounded (7.2225e5 is quoted as 7.21e5,
    # 7.829e5 as 7.82e5): one unit in the third digit, 3e-3 relative
    np.testing.assert_allclose(iv, expected, rtol=3e-3)
    # edges to 1e-6: direct eigenvalues change sign of the abscissa across edge*(1 -+ 1e-6)
    for edge, sign_in in zip(iv, (1, -1), strict=True):
        left, right = abscissa("threads", drive, "kc", [edge * (1 - 1e-6), edge * (1 + 1e-6)])
        assert np.sign(right) == sign_in and np.sign(left) == -sign_in


def test_m15_undamped_onset():
    # physics.rst, checks / Fig. 7.4: flutter onset 9.66e5 (chapter 9.65e5); (7.21) keeps it unstable
    drive = Drive(m=15.0, c=0.0, cc=0.0)
    ivs = unstable_intervals(get_model("threads", drive), "kc", 1e4, 1e8, log=True)
    assert len(ivs) == 1 and ivs[0][1] == 1e8  # reaches the end of the range, ends there
    assert ivs[0][0] == pytest.approx(9.66e5, rel=5e-4)
    assert ivs[0][0] == pytest.approx(float(criteria.flutter_kc(drive)[0]), rel=1e-6)


def _a2_root(drive):
    """kc at which a2 of (7.19) vanishes (closed form), NaN if never."""
    ms, t = drive.mu * drive.s, drive.tan_lam
    x = drive.mbar / t * (ms - t) - drive.I * (1 + ms * t)
    kb = drive.k * drive.mbar / x if x > 0 else np.nan
    return kb / (drive.rm**2 * np.sin(drive.lam) ** 2)


@settings(max_examples=20, deadline=None)
@given(m=st.floats(0.5, 20.0), mu=st.floats(0.11, 0.3))
def test_undamped_edges_are_closed_form_roots(m, mu):
    # Undamped: unstable iff (7.22) discriminant < 0 or (7.21) a2 > 0; every interior edge is a
    # root of (7.25) or of a2 = 0 (closed forms), to the promised relative accuracy 1e-6.
    drive = Drive(m=m, mu=mu, c=0.0, cc=0.0)
    ivs = unstable_intervals(get_model("threads", drive), "kc", 1e3, 1e9, log=True)
    roots = np.array([*criteria.flutter_kc(drive), _a2_root(drive)], dtype=float)
    edges = [e for iv in ivs for e in iv if e not in (1e3, 1e9)]
    assert ivs, "self-locking with R Omega > 0 flutters somewhere (Lemma 7.1, Fig. 7.1)"
    for e in edges:
        assert np.nanmin(np.abs(roots - e) / e) < 1e-6


def test_supports_k1_edge_matches_routh_hurwitz():
    # support model: the edge in k1 is where the closed-form condition (7.42) flips
    drive = Drive(c=3e-4)
    ivs = unstable_intervals(get_model("supports", drive), "k1", 1e5, 1e9, log=True)
    assert len(ivs) == 1
    e = ivs[0][0]
    below = criteria.routh_hurwitz_supports(drive.replace(k1=e * (1 - 1e-6)))
    above = criteria.routh_hurwitz_supports(drive.replace(k1=e * (1 + 1e-6)))
    assert below.stable and not above.stable


def test_3dof_sweep_boundaries_match_direct_eigenvalues():
    drive = Drive(c=3e-4)
    sw = eigenvalue_loci(get_model("3dof", drive), "kc", np.geomspace(1e4, 1e8, 200))
    assert sw.boundaries.size == 1
    e = sw.boundaries[0]
    left, right = abscissa("3dof", drive, "kc", [e * (1 - 1e-6), e * (1 + 1e-6)])
    assert left < 0 < right
    # the boundary eigenvalue is on the imaginary axis: |Re| tiny against |Im|
    assert abs(sw.boundary_eigenvalues[0].real) < 1e-6 * abs(sw.boundary_eigenvalues[0].imag)


def test_sweep_tracks_branches_and_marks_coalescence():
    # Fig. 7.2 (mu = 0.2, m = 5, undamped): two frequency coalescences at the roots of (7.25)
    drive = Drive(m=5.0, mu=0.2, c=0.0, cc=0.0)
    values = np.geomspace(1e4, 1e8, 300)
    sw = eigenvalue_loci(get_model("threads", drive), "kc", values)
    np.testing.assert_allclose(sw.coalescence, criteria.flutter_kc(drive), rtol=1e-6)
    assert sw.coalescence_kinds == ("mode coupling", "mode coupling")
    # every row is the spectrum of the state matrix, reordered
    direct = np.linalg.eigvals(get_model("threads", drive.replace(kc=values)).state_matrix())
    np.testing.assert_allclose(np.sort_complex(sw.eigenvalues), np.sort_complex(direct), atol=1e-9 * 1e3)
    # continuity: the largest step along a branch is a small fraction of the spectrum's size
    steps = np.abs(np.diff(sw.eigenvalues, axis=0)).max(axis=0)
    assert steps.max() < 0.1 * np.abs(sw.eigenvalues).max()
    # inside the interval the real parts split into +-a (Fig. 7.2a); outside they vanish
    inside = (values > sw.unstable[0][0] * 1.01) & (values < sw.unstable[0][1] / 1.01)
    assert np.all(sw.spectral_abscissa[inside] > 1.0)
    assert np.all(np.abs(sw.real_parts[~inside & (values < 5e5)]) < 1e-6)


def test_overdamped_lower_mode_fig_7_8():
    # Sect. 7.2.4: the lower mode is overdamped for kc below roughly 1.96e5 N/m (chapter)
    drive = Drive(m=5.0, mu=0.15, cc=2e3, c=4e-4)
    sw = eigenvalue_loci(get_model("threads", drive), "kc", np.geomspace(1e4, 1e8, 300))
    real = [v for v, k in zip(sw.coalescence, sw.coalescence_kinds, strict=True) if k == "real axis"]
    assert real[0] == pytest.approx(1.96e5, rel=3e-3)
    assert abs(sw.coalescence_eigenvalues[0].imag) < 1e-3 * abs(sw.coalescence_eigenvalues[0].real)


def test_sweep_errors_name_the_parameter():
    model = get_model("supports")
    with pytest.raises(ParameterError, match="kc: does not enter the 'supports' model"):
        eigenvalue_loci(model, "kc", [1e5, 2e5])
    with pytest.raises(ParameterError, match="did you mean 'kc'"):
        unstable_intervals(get_model("threads"), "kcc", 1e4, 1e5)
    with pytest.raises(ParameterError, match="strictly increasing"):
        eigenvalue_loci(get_model("threads"), "kc", [2e5, 1e5])
    with pytest.raises(ParameterError, match="LO < HI"):
        unstable_intervals(get_model("threads"), "kc", 1e6, 1e4)
    with pytest.raises(ParameterError, match="mu"):
        unstable_intervals(get_model("threads"), "mu", 0.1, 20.0)  # beyond cot(lam) = 10.25


def test_save_and_plot(tmp_path):
    sw = eigenvalue_loci(get_model("threads", Drive(m=1.0, c=4e-4)), "kc", np.geomspace(1e4, 1e6, 50))
    data = np.load(sw.save(tmp_path / "s.npz"))
    np.testing.assert_array_equal(data["eigenvalues"], sw.eigenvalues)
    assert str(data["unit"]) == "N/m" and data["unstable"].shape == (1, 2)
    h = sw.plot()
    assert len(h.lines) == 2 * sw.eigenvalues.shape[1]  # each branch in both panels
    assert h.axes.flat[1].get_xscale() == "log"
    assert len(sw.plot_poles().lines) == 1
