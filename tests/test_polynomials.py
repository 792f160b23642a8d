"""Exact stability tests and roots of batched polynomials (leadscrew.polynomials)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from leadscrew import _rootfinding, get_model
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
from matching import root_set_distance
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
    assert root_set_distance(roots(a), z) < 1e-5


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
    # physics.rst, stability: an undamped system is at best marginally stable; Lemma 7.1: with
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


def test_characteristic_polynomial_from_entries_matches_stacked_matrices():
    # second method: the models expand the entries at their own shapes; the stacked (..., n, n)
    # matrices and numpy.poly of each state matrix must give the same polynomial. The Coulomb
    # torque T0 enters no entry of M, C, K (nor does kc in the support model), so those batch
    # axes come from broadcasting alone
    from leadscrew import Drive

    grid = Drive(m=5.0).replace(kc=np.geomspace(1e5, 1e8, 4)[None, :], T0=np.array([[0.0], [0.01]]))
    for name in MODELS:
        model = get_model(name, grid)
        a = model.characteristic_polynomial()
        assert a.shape == (2, 4, 2 * model.dof + 1)
        np.testing.assert_allclose(a, characteristic_polynomial(*model.mck()), rtol=1e-13)
        expected = np.real([[np.poly(A) for A in row] for row in model.state_matrix()])
        np.testing.assert_allclose(a / a[..., :1], expected, rtol=1e-7)


def test_marginal_within_tolerance_of_flutter_boundary():
    # closed form: on the undamped flutter boundary (7.25) the discriminant vanishes -> marginal
    from leadscrew import Drive, criteria

    d = Drive(m=5.0, c=0.0, cc=0.0)
    lo, hi = criteria.flutter_kc(d)
    a = get_model("threads", d.replace(kc=np.array([lo * (1 - 1e-12), lo * 0.99, lo * 1.01]))
                  ).characteristic_polynomial()
    assert classify(a).tolist() == [MARGINAL, MARGINAL, UNSTABLE]


def _smooth_family(rng, pairs, rows, points):
    """Polynomials whose conjugate root pairs move smoothly along each row of a grid.

    Returns the coefficients (rows, points, 2 pairs + 1) and the roots, at least 0.1
    apart (relative to their magnitude, which spans two decades).
    """
    while True:
        mag = 10.0 ** rng.uniform(-1, 1, pairs)
        zeta = rng.uniform(-0.3, 0.9, pairs)
        path = rng.uniform(-0.3, 0.3, (pairs, 2))  # log-magnitude and damping drift over the grid
        t = np.linspace(0, 1, points)[None, :, None] + 0.5 * np.linspace(0, 1, rows)[:, None, None]
        w = mag * np.exp(path[:, 0] * t)
        zt = np.clip(zeta + path[:, 1] * t, -0.95, 0.95)
        z = w * (-zt + 1j * np.sqrt(1 - zt**2))
        z = np.concatenate([z, z.conj()], axis=-1)
        gaps = np.abs(z[..., :, None] - z[..., None, :]) / np.abs(z[..., :, None])
        gaps[..., np.arange(2 * pairs), np.arange(2 * pairs)] = np.inf
        if gaps.min() > 0.1:
            break
    a = np.array([np.real(np.poly(zz)) for zz in z.reshape(-1, 2 * pairs)]).reshape(rows, points, -1)
    return a, z


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 4), st.integers(0, 2**32 - 1))
@example(pairs=3, seed=4399)  # two factors 10 % apart: the first stopping rule left 5e-11
def test_roots_along_a_grid_match_the_built_in_roots(pairs, seed):
    # property: the warm-started factorization gives the built-in roots of smooth families
    # (separated by 10 %: accuracy ~ eps / gap), and it is what solves them, not the fallback
    rng = np.random.default_rng(seed)
    a, z = _smooth_family(rng, pairs, rows=6, points=80)
    scale = np.abs(z).max(axis=-1)
    assert np.all(root_set_distance(roots(a), z) <= 1e-9 * scale)
    assert spectral_abscissa(a) == pytest.approx(z.real.max(axis=-1), abs=1e-9 * scale.max())
    _, _, eigen_points = _rootfinding.grid_roots(np.ascontiguousarray(a), 1e-12)
    assert eigen_points <= 0.01 * a[..., 0].size


def test_roots_certificate_hands_hard_points_to_the_eigenvalue_solver():
    # second method: numpy.roots. In an unordered batch the warm start is useless, near a
    # double root Bairstow stalls: both must end in the fallback, with correct roots
    rng = np.random.default_rng(7)
    a = np.abs(rng.normal(size=(1, 300, 7))) + 0.1
    z, _, eigen_points = _rootfinding.grid_roots(a, 1e-12)
    ref = np.array([np.roots(p) for p in a[0]])
    assert eigen_points > 30
    assert np.all(root_set_distance(z[0], ref) <= 1e-8 * np.abs(ref).max(axis=-1))
    # two modes merging at t = 0 (double pair +-i): accuracy ~ sqrt(eps) there, as any root finder
    t = np.linspace(-1e-3, 1e-3, 201)
    w2 = 1.0 + t
    quartic = np.stack([np.ones_like(t), 0 * t, 1 + w2, 0 * t, w2], axis=-1)  # (s^2 + 1)(s^2 + w2)
    one = np.ones_like(t)
    expected = np.stack([1j * one, -1j * one, 1j * np.sqrt(w2), -1j * np.sqrt(w2)], axis=-1)
    assert np.all(root_set_distance(roots(quartic), expected) <= 1e-7)


def test_roots_of_odd_degree_and_degenerate_polynomials():
    # closed forms: (s + 1)(s^2 + s + 1) and (s + 2)^3 (triple root: accuracy ~ eps^(1/3))
    cubic = np.array([[1.0, 2.0, 2.0, 1.0], [1.0, 6.0, 12.0, 8.0]])
    z = roots(cubic)
    assert root_set_distance(z[0], [-1.0, -0.5 + 0.75**0.5 * 1j, -0.5 - 0.75**0.5 * 1j]) < 1e-12
    assert root_set_distance(z[1], [-2.0, -2.0, -2.0]) < 1e-4
    # not finite, or a vanishing constant coefficient: NaN, not an exception
    bad = roots(np.array([[1.0, np.nan, 1.0], [1.0, 1.0, 0.0], [1.0, 2.0, 1.0]]))
    assert np.all(np.isnan(bad[:2])) and root_set_distance(bad[2], [-1.0, -1.0]) < 1e-7


def test_hurwitz_margin_closed_forms():
    # closed forms of the Lienard-Chipart quantities of low degrees (normalized polynomial:
    # leading and constant coefficients one, the others scaled by rho = |a_n / a_0|^(1/n))
    # cubic s^3 + a s^2 + b s + c: Delta_2 = a b - c, relative (a b - c) / (a b + c)
    a, b, c = 3.0, 2.0, 8.0
    rho = 8.0 ** (1 / 3)
    coeffs = [1.0, a / rho, b / rho**2, 1.0]
    expected = min(min(coeffs), (a * b - c) / (a * b + c))
    assert float(hurwitz_margin([1.0, a, b, c])) == pytest.approx(expected, rel=1e-14)
    # quartic: Delta_3 = a1 a2 a3 - a0 a3^2 - a1^2 a4 for a0 s^4 + ... + a4
    q = np.array([1.0, 1.0, 3.0, 1.0, 1.0])
    d3 = [q[1] * q[2] * q[3], -q[0] * q[3] ** 2, -q[1] ** 2 * q[4]]
    assert float(hurwitz_margin(q)) == pytest.approx(min(1.0, sum(d3) / sum(map(abs, d3))), rel=1e-14)
    # undamped s^4 + 3 s^2 + 1: w^2 + 3 w + 1 has discriminant 5, relative 5 / 13
    assert float(hurwitz_margin([1.0, 0.0, 3.0, 0.0, 1.0])) == pytest.approx(5 / 13, rel=1e-14)
    assert classify([1.0, 0.0, 3.0, 0.0, 1.0]) == MARGINAL
