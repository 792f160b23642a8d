"""Exact stability tests and roots of batched polynomials (leadscrew.polynomials)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from leadscrew import get_model
from leadscrew.polynomials import (
    MARGINAL,
    STABLE,
    UNSTABLE,
    characteristic_polynomial,
    classify,
    hurwitz_determinants,
    hurwitz_margin,
    roots,
    spectral_abscissa,
    verdict_and_margin,
)
from strategies import drives

MODELS = ("threads", "supports", "3dof")


def _poly_from_roots(re, im):
    """Real polynomial with the conjugate pairs re +- i im (highest first)."""
    z = np.concatenate([re + 1j * im, re - 1j * im])
    return np.real(np.poly(z)), z


@settings(max_examples=150, deadline=None)
@given(st.integers(1, 3), st.integers(0, 2**32 - 1))
def test_classify_matches_roots_of_random_polynomials(pairs, seed):
    # second method: the verdict follows from roots built in, kept at least 0.05 from the axis
    rng = np.random.default_rng(seed)
    re = rng.uniform(0.05, 3.0, pairs) * rng.choice([-1.0, 1.0], pairs)
    im = rng.uniform(0.0, 3.0, pairs) * rng.integers(0, 2, pairs)
    a, z = _poly_from_roots(re, im)
    gaps = np.abs(z[:, None] - z[None, :])[~np.eye(z.size, dtype=bool)]
    if gaps.min() < 0.05:  # (nearly) multiple roots: no root finder beats sqrt(eps) there
        return
    expected = STABLE if np.all(z.real < 0) else UNSTABLE
    verdict, margin = verdict_and_margin(a)
    assert int(classify(a)) == int(verdict) == expected
    assert (float(margin) > 0) == (expected == STABLE)
    # spectral abscissa: the largest real part of the built-in roots (simple roots at least 0.05
    # apart: accuracy ~ eps * |z|^n / gap, far below the tolerance)
    assert float(spectral_abscissa(a)) == pytest.approx(z.real.max(), abs=1e-6)
    assert np.sort_complex(roots(a)) == pytest.approx(np.sort_complex(z), abs=1e-5)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(MODELS), drives())
def test_classify_matches_eigenvalues_of_random_drives(name, drive):
    # second method: eigenvalues of the state matrix; skip drives within 1e-7 of the boundary
    model = get_model(name, drive)
    ev = np.linalg.eigvals(model.state_matrix())
    alpha = ev.real.max()
    if abs(alpha) < 1e-7 * np.abs(ev).max():
        return
    a = model.characteristic_polynomial()
    assert int(classify(a)) == (UNSTABLE if alpha > 0 else STABLE)
    assert float(spectral_abscissa(a)) == pytest.approx(alpha, abs=1e-6 * np.abs(ev).max())


@settings(max_examples=40, deadline=None)
@given(drives(damped=False, R=100.0, Omega=40.0))
def test_undamped_is_never_stable(drive):
    # spec section 4: an undamped system is at best marginally stable; Lemma 7.1: with
    # mu < tan(lam) the undamped compliant-thread model cannot flutter, so it is marginal
    for name in MODELS:
        assert int(classify(get_model(name, drive).characteristic_polynomial())) in (MARGINAL, UNSTABLE)
    threads = get_model("threads", drive.replace(mu=0.5 * float(drive.tan_lam)))
    assert int(classify(threads.characteristic_polynomial())) == MARGINAL


def test_closed_form_minors_match_determinants():
    # second method: batched determinants of the Hurwitz matrix (hurwitz_determinants)
    rng = np.random.default_rng(3)
    for n in (4, 6):
        a = np.abs(rng.normal(size=(2000, n + 1))) + 0.1
        delta = hurwitz_determinants(a)
        margin = hurwitz_margin(a)
        # Lienard-Chipart quantities: coefficients and Delta_{n-1}, Delta_{n-3}, ...
        lc = np.concatenate([a, delta[:, n - 2:0:-2]], axis=1)
        clear = np.abs(lc).min(axis=1) > 1e-6 * np.abs(lc).max(axis=1)
        assert np.all((margin[clear] > 0) == np.all(lc[clear] > 0, axis=1))


def test_characteristic_polynomial_matches_state_matrix():
    # second method: numpy.poly of the state matrix (monic), Table 7.1 defaults, batched kc
    for name in MODELS:
        model = get_model(name)
        a = characteristic_polynomial(*model.mck())
        expected = np.real(np.poly(model.state_matrix()))
        assert a / a[0] == pytest.approx(expected, rel=1e-7)


def test_marginal_within_tolerance_of_flutter_boundary():
    # closed form: on the undamped flutter boundary (7.25) the discriminant vanishes -> marginal
    from leadscrew import Drive, criteria

    d = Drive(m=5.0, c=0.0, cc=0.0)
    lo, hi = criteria.flutter_kc(d)
    a = get_model("threads", d.replace(kc=np.array([lo * (1 - 1e-12), lo * 0.99, lo * 1.01]))
                  ).characteristic_polynomial()
    assert classify(a).tolist() == [MARGINAL, MARGINAL, UNSTABLE]
