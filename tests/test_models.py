"""The three models: closed-form linearizations against Table 7.2, the chapter's
matrices, the AD Jacobian of the nonlinear equations and the limits between models."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from leadscrew import MODELS, CompliantSupports, CompliantThreads, Drive, ParameterError, ThreeDOF, get_model
from strategies import drives


def table_7_2(d: Drive) -> np.ndarray:
    """Rows 2, 4, 6 of the 3-DOF Jacobian, typed from Table 7.2 of the chapter."""
    sl, cl = np.sin(d.lam), np.cos(d.lam)
    r10, r20, rm, I, m, m1 = d.r10, d.r20, d.rm, d.I, d.m, d.m1
    kc, cc = d.kc, d.cc
    g2 = [-d.k / I + r10 * kc * rm**2 * sl / I, -d.c / I + r10 * cc * rm**2 * sl / I,
          -rm * r10 * kc * cl / I, -rm * r10 * cc * cl / I, rm * r10 * kc * cl / I, rm * r10 * cc * cl / I]
    g4 = [r20 * kc * rm * sl / m, r20 * cc * rm * sl / m, -r20 * kc * cl / m, -r20 * cc * cl / m,
          r20 * kc * cl / m, r20 * cc * cl / m]
    g6 = [-r20 * kc * rm * sl / m1, -r20 * cc * rm * sl / m1, r20 * kc * cl / m1, r20 * cc * cl / m1,
          -d.k1 / m1 - r20 * kc * cl / m1, -d.c1 / m1 - r20 * cc * cl / m1]
    A = np.zeros((6, 6))
    A[0, 1] = A[2, 3] = A[4, 5] = 1.0
    A[1], A[3], A[5] = g2, g4, g6
    return A


def test_3dof_state_matrix_equals_table_7_2_default():
    d = Drive()
    np.testing.assert_allclose(ThreeDOF(d).linearize().A, table_7_2(d), rtol=1e-13, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(drives())
def test_3dof_state_matrix_equals_table_7_2_random(d):
    A, ref = ThreeDOF(d).state_matrix(), table_7_2(d)
    np.testing.assert_allclose(A, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_threads_matrices_are_7_12_and_7_13():
    # (7.12)-(7.13) written out for the default drive
    d = Drive()
    ms, t, kb, cb = d.mu * d.s, d.tan_lam, d.kbar_c, d.cbar_c
    M, C, K = CompliantThreads(d).mck()
    np.testing.assert_allclose(M, np.diag([d.I, d.mbar]))
    np.testing.assert_allclose(K, [[d.k + kb - ms / t * kb, -kb + ms / t * kb],
                                   [-kb - ms * t * kb, kb + ms * t * kb]], rtol=1e-14)
    np.testing.assert_allclose(C, [[d.c + cb - ms / t * cb, -cb + ms / t * cb],
                                   [-cb - ms * t * cb, cb + ms * t * cb]], rtol=1e-14)


def test_supports_mass_matrix_determinant_is_7_38():
    # det M1 / (rm^2 tan^2 lam) = I (m + m1) - m m1 xi0 rm^2 tan lam  (7.38)
    d = Drive()
    M, _, _ = CompliantSupports(d).mck()
    D1 = d.I * (d.m + d.m1) - d.m * d.m1 * d.xi0 * d.rm**2 * d.tan_lam
    assert np.isclose(np.linalg.det(M) / (d.rm**2 * d.tan_lam**2), D1, rtol=1e-12)


@pytest.mark.parametrize("name", list(MODELS))
def test_closed_form_equals_ad_jacobian_default(name):
    model = get_model(name, Drive(T0=1e-3, F0=5.0))
    lc, la = model.linearize(), model.linearize(method="ad")
    for X in "ABCD":
        ref, val = getattr(lc, X), getattr(la, X)
        np.testing.assert_allclose(val, ref, rtol=1e-10, atol=1e-10 * max(np.abs(ref).max(), 1.0), err_msg=X)


@settings(max_examples=25, deadline=None)
@given(drives())
def test_closed_form_equals_ad_jacobian_random(d):
    for cls in MODELS.values():
        model = cls(d)
        lc, la = model.linearize(), model.linearize(method="ad")
        for X in "ABCD":
            ref, val = getattr(lc, X), getattr(la, X)
            scale = max(np.abs(ref).max(), 1e-300)
            np.testing.assert_allclose(val, ref, rtol=1e-8, atol=1e-9 * scale, err_msg=f"{cls.name} {X}")


@pytest.mark.parametrize("name", list(MODELS))
def test_steady_sliding_is_an_equilibrium(name):
    # The nonlinear equations at the closed-form steady state give zero acceleration
    # and the normal force N0 = (R - F0 s) / r20 (physics.rst, linear).
    d = Drive(T0=2e-3, F0=3.0)
    model = get_model(name, d)
    eom = model.equations_of_motion()
    for t in (0.0, 1.7):
        q, v = model.steady_sliding(t)
        a, N = eom(t, q, v, np.zeros(3), d.s)
        # rounding of k (Omega t - theta) / I with |theta| ~ Omega t sets the scale
        scale = d.k * (abs(q[0]) + 1.0) / d.I
        np.testing.assert_allclose(np.array(a).ravel(), 0.0, atol=1e-13 * scale)
        assert np.isclose(float(N), d.N0, rtol=1e-10)


@settings(max_examples=40, deadline=None)
@given(drives(mu=0.0))
def test_friction_free_matrices_are_symmetric(d):
    # Remarks 7.1, 7.2: without friction M, C, K of every model are symmetric
    # (the support model's M1 after scaling its first row, as written in (7.9)).
    for cls in MODELS.values():
        for X in cls(d).mck():
            np.testing.assert_allclose(X, np.swapaxes(X, -1, -2), rtol=1e-12, atol=1e-14 * np.abs(X).max())


def test_friction_makes_matrices_asymmetric():
    M, C, K = CompliantThreads(Drive()).mck()
    assert not np.allclose(K, K.T) and not np.allclose(C, C.T)
    M1, _, _ = CompliantSupports(Drive()).mck()
    assert not np.allclose(M1, M1.T)


def test_3dof_limit_k1_to_infinity_is_threads_model():
    # physics.rst, checks: the 3-DOF model with k1 -> infinity equals the compliant-thread model (4 digits)
    d = Drive(kc=5e5)
    e2 = CompliantThreads(d).linearize().eigenvalues
    e3 = ThreeDOF(d.replace(k1=1e13)).linearize().eigenvalues[:4]
    np.testing.assert_allclose(e3, e2, rtol=1e-4)


def test_3dof_limit_kc_to_infinity_is_supports_model():
    # physics.rst, checks: the 3-DOF model with kc -> infinity equals the support model (4 digits)
    d = Drive(k1=3e6)
    e2 = CompliantSupports(d).linearize().eigenvalues
    e3 = ThreeDOF(d.replace(kc=1e13)).linearize().eigenvalues[:4]
    np.testing.assert_allclose(e3, e2, rtol=1e-4)


def test_batched_state_matrix_equals_pointwise():
    kc = np.geomspace(1e4, 1e7, 4)
    batch = ThreeDOF(Drive(kc=kc)).state_matrix()
    for i, value in enumerate(kc):
        np.testing.assert_array_equal(batch[i], ThreeDOF(Drive(kc=value)).state_matrix())


def test_unknown_model_and_method():
    with pytest.raises(ParameterError, match="choose one of threads, supports, 3dof"):
        get_model("4dof")
    with pytest.raises(ParameterError, match="method"):
        CompliantThreads().linearize(method="numeric")


@settings(max_examples=30, deadline=None)
@given(drive=drives(), data=st.data())
def test_residual_in_parameters_is_each_drives_residual(drive, data):
    # second method: the per-drive residual (numbers built into the graph) at random arguments; the
    # parametric one takes the drive's parameters as an input (T0, F0 held at 0 as the simulator does)
    from leadscrew.params import PARAMETER_NAMES

    name = data.draw(st.sampled_from(sorted(MODELS)))
    friction = data.draw(st.sampled_from(["book", "exact"]))
    model = get_model(name, drive, friction=friction)
    res = model.residual()
    par = type(model).residual_in_parameters(friction=friction, fixed={"T0": 0.0, "F0": 0.0})
    p = [float(getattr(drive, k)) for k in PARAMETER_NAMES]
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    n = model.dof
    for _ in range(3):
        t, q, v, a = rng.normal(), rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
        N, u = 100 * rng.normal(), rng.normal(size=3)
        sigma = float(rng.choice([-1.0, 1.0]))
        want = np.array(res(t, q, v, a, N, u, sigma)).ravel()
        got = np.array(par(t, q, v, a, N, u, sigma, p)).ravel()
        scale = np.abs(want).max() + 1.0
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-13 * scale)
    # and a drive's parameters do enter: another kc changes the contact equation
    p2 = list(p)
    p2[PARAMETER_NAMES.index("kc")] *= 2
    if name != "supports":  # the support model has rigid threads: no kc
        z = np.zeros(n)
        assert not np.allclose(np.array(par(0.0, np.ones(n), z, z, 0.0, np.zeros(3), 1.0, p2)),
                               np.array(par(0.0, np.ones(n), z, z, 0.0, np.zeros(3), 1.0, p)))
