"""Periodic orbits of drives with velocity-dependent friction mu(v): IDAS forward sensitivities."""

from __future__ import annotations

import json

import numpy as np
import pytest

from leadscrew import Drive, get_model
from leadscrew.orbits import continuation, periodic_orbit
from leadscrew.orbits._shooting import Chain, Shooter
from leadscrew.orbits.orbit import RESIDUAL_OK
from leadscrew.simulation import simulate
from leadscrew.simulation._dae import get_system
from poincare import return_map_jacobian

FIG_7_10 = dict(m=1.0, c=4e-4, cc=1e2, kc=5e5)
MU = 0.218
#: the drive of studies/fig_stribeck_stick_slip.py: sticks 68 % of the time at 43 Hz
STRIBECK = dict(mu=MU, mu_s=1.3 * MU, v_s=1e-2, mu_v=0.05, kc=1e5, Omega=4.0)


@pytest.fixture(scope="module")
def stribeck():
    model = get_model("threads", Drive(**STRIBECK))
    shooter = Shooter(get_system(model, "book", 1e-8, 1e-10), float(model.drive.mu_s))
    return model, shooter, periodic_orbit(model, t_end=1.0)


def _start_chain(shooter: Shooter, model, t_end: float = 1.0) -> Chain:
    """The chain between the last two downward section crossings of a simulated start."""
    x0 = np.zeros(2 * model.dof)
    x0[model.state_order[model.state_names.index("y1dot")]] = -model.drive.Omega / 2
    t, x, _, mode, switches, start_mode, status, message = shooter.simulate(x0, t_end)
    assert status == 0, message
    i = shooter.down_crossings(t, x, mode)
    return shooter.chain_from_run(t, x, mode, switches, start_mode, int(i[-2]), int(i[-1])), x[t > t_end / 2]


def test_idas_sensitivities_match_the_closed_form_on_an_affine_drive():
    # second method: the same chain solved with every piece on IDAS (forward sensitivities) and in
    # closed form (exp(A tau)); constant friction, so both apply
    model = get_model("threads", Drive(**FIG_7_10))
    system = get_system(model, "book", 1e-8, 1e-10)
    exact = Shooter(system, float(model.drive.mu))
    idas = Shooter(system, float(model.drive.mu), engine="idas")
    assert exact.engine == "exact" and idas.engine == "idas"
    chain, tail = _start_chain(exact, model)
    scale = exact.scale(tail)
    a, msg_a = exact.solve(Chain(chain.modes, chain.rows, chain.x0.copy(), chain.tau.copy()), scale)
    b, msg_b = idas.solve(Chain(chain.modes, chain.rows, chain.x0.copy(), chain.tau.copy()), scale)
    assert a is not None and b is not None, (msg_a, msg_b)
    np.testing.assert_allclose(b.chain.x0 / scale, a.chain.x0 / scale, rtol=0, atol=1e-8)
    np.testing.assert_allclose(b.chain.tau, a.chain.tau, rtol=1e-8)
    assert b.chain.tau.sum() == pytest.approx(a.chain.tau.sum(), rel=1e-9)
    np.testing.assert_allclose(b.multipliers, a.multipliers, rtol=0, atol=1e-6)
    assert abs(b.trivial - 1) < 1e-8
    # and a single piece's transition matrix, IDAS against exp(A tau)
    mode = chain.modes[-1]
    xe_a, Phi_a, f_a = exact.pieces.piece(mode, a.states[-2], float(a.chain.tau[-1]))
    xe_b, Phi_b, f_b = idas.pieces.piece(mode, a.states[-2], float(a.chain.tau[-1]))
    np.testing.assert_allclose(xe_b / scale, xe_a / scale, rtol=0, atol=1e-9)
    np.testing.assert_allclose(Phi_b, Phi_a, rtol=0, atol=1e-9 * np.abs(Phi_a).max())
    np.testing.assert_allclose(f_b, f_a, rtol=0, atol=1e-9 * np.abs(f_a).max())


def test_the_stribeck_orbit_and_the_brute_force_run(stribeck):
    model, _, orbit = stribeck
    assert orbit.success, orbit.message
    assert orbit.parameters["engine"] == "idas" and "idas derivatives" in orbit.message
    assert orbit.residual < 1e-9 < RESIDUAL_OK["idas"]  # 1.9e-10 measured on this drive
    assert orbit.sequence == ("slip+", "stick", "slip+") and orbit.period_k == 1
    assert abs(orbit.trivial_multiplier - 1) < 1e-8
    assert orbit.stable and orbit.stick_collapsed == 1
    # second method: the 4 s brute-force IDAS run settles on the same cycle (its switches are located
    # on the Hermite interpolant of its samples, off by ~1e-7 s each)
    res = simulate(model, t_end=4.0)
    assert res.backend == "idas" and res.success
    starts = [e.time for e in res.events if e.to_mode == "stick"]
    assert orbit.period_s == pytest.approx(starts[-1] - starts[-2], rel=1e-5)
    stuck = orbit.durations_s[list(orbit.sequence).index("stick")] / orbit.period_s
    assert stuck == pytest.approx(res.summary(2.0)["stick_fraction"], abs=2e-3)
    p = np.array(res.poincare(3.9))
    np.testing.assert_allclose(sorted(orbit.poincare)[::2], [p.min(), p.max()], rtol=1e-5)


def test_newton_on_idas_pieces_stops_at_their_noise_floor(stribeck, monkeypatch):
    # IDAS pieces at rtol 1e-12 leave ~1e-11 of noise in the residual, above the 1e-12 tolerance: once
    # the full Newton step no longer halves a residual below 1e3 x tol, Newton is done. A line search
    # there only drew other noise: 19 residuals (16 of them at the floor) before, 4 now (measured)
    model, shooter, orbit = stribeck
    assert orbit.newton_iterations <= 3, orbit.message
    chain, tail = _start_chain(shooter, model)
    calls = []
    residual = Shooter.residual
    monkeypatch.setattr(Shooter, "residual", lambda self, *a, **k: calls.append(1) or residual(self, *a, **k))
    solved, msg = shooter.solve(chain, shooter.scale(tail))
    assert solved is not None and msg.startswith("converged"), msg
    assert solved.newton_residual < 1e-9 and len(calls) <= 6


def test_stribeck_multipliers_match_finite_differences_of_the_simulated_poincare_map(stribeck):
    # second method: central differences of the return map of IDAS runs of the hybrid driver (which
    # locates the switches itself), in the section coordinates
    model, shooter, orbit = stribeck
    inv = np.argsort(model.state_order)
    J = return_map_jacobian(shooter, orbit.x0[inv], orbit.period_s, np.abs(orbit.y).max(axis=0)[inv], 1e-5,
                            reference=True)
    fd = np.linalg.eigvals(J)
    fd = fd[np.argsort(-np.abs(fd), kind="stable")]
    np.testing.assert_allclose(np.sort_complex(fd), np.sort_complex(orbit.multipliers), rtol=0, atol=1e-4)


def test_a_slip_piece_transition_matrix_matches_central_differences(stribeck):
    model, shooter, orbit = stribeck
    assert shooter.engine == "idas"
    mode = shooter.run.initial_mode(orbit.x0[np.argsort(model.state_order)], 0.0)
    x = orbit.x0[np.argsort(model.state_order)]
    tau = float(orbit.durations_s[-1])  # the last slip piece (about 7 ms, mu(v) along its falling branch)
    xe, Phi, f = shooter.pieces.piece(mode, x, tau)
    scale = np.abs(orbit.y).max(axis=0)[np.argsort(model.state_order)]
    fd = np.zeros_like(Phi)
    for j in range(x.size):
        h = 1e-4 * scale[j]
        e = np.zeros(x.size)
        e[j] = h
        fd[:, j] = (shooter.pieces.piece(mode, x + e, tau, jacobian=False)[0]
                    - shooter.pieces.piece(mode, x - e, tau, jacobian=False)[0]) / (2 * h)
    # per column, relative to the column's size in the scaled coordinates
    Ps, Fs = Phi * scale[None, :] / scale[:, None], fd * scale[None, :] / scale[:, None]
    np.testing.assert_allclose(Fs, Ps, rtol=0, atol=1e-6 * np.abs(Ps).max())
    # d x(tau) / d tau is the end rate, the rate of the mode at the end state
    np.testing.assert_allclose(f, shooter.rate(mode, xe), rtol=1e-9, atol=1e-9 * np.abs(f).max())
    dt = 1e-4 * tau
    ft = (shooter.pieces.piece(mode, x, tau + dt, jacobian=False)[0]
          - shooter.pieces.piece(mode, x, tau - dt, jacobian=False)[0]) / (2 * dt)
    np.testing.assert_allclose(ft, f, rtol=0, atol=1e-6 * np.abs(f).max())


def test_the_normal_force_guard_gradient_with_mu_of_v():
    # in the supports model the normal force follows from the accelerations, so with mu(v) its slip
    # guard is nonlinear in the state (in the threads model it is the contact force, affine): the
    # gradient used by the Newton and the saltation matrices against central differences
    model = get_model("supports", Drive(**STRIBECK))
    shooter = Shooter(get_system(model, "book", 1e-8, 1e-10), float(model.drive.mu_s))
    x = np.zeros(2 * model.dof)
    x[shooter.sec] = 0.5
    x[0] = 1e-3
    mode = shooter.run.initial_mode(x, 0.0)
    value, grad = shooter._guard(mode, 1, x)
    fd = np.zeros_like(grad)
    for j in range(x.size):
        h = 1e-6 * max(abs(x[j]), 1e-2)
        e = np.zeros(x.size)
        e[j] = h
        fd[j] = (shooter._guard(mode, 1, x + e)[0] - shooter._guard(mode, 1, x - e)[0]) / (2 * h)
    assert value > 0
    np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-9 * np.abs(grad).max())
    other = x.copy()
    other[shooter.sec] = -1.0  # another screw rate, another mu(v): another gradient
    assert np.abs(grad - shooter._guard(mode, 1, other)[1]).max() > 1e-4 * np.abs(grad).max()


@pytest.mark.slow
def test_continuation_of_the_stribeck_orbit_in_omega(stribeck):
    # about 5 s: ~14 points, each a Newton on IDAS pieces and a checking re-run
    model, _, orbit = stribeck
    # mu_s left out: the stick law's holding limit is the drive's breakaway coefficient mu_s = mu(0)
    res = continuation(model, "Omega", 3.9, 4.1, min_points=10, max_points=30)
    assert res.success, res.message
    values = np.asarray(res.values)
    assert values.size >= 10 and values[0] == pytest.approx(3.9) and values[-1] == pytest.approx(4.1)
    assert all(seq == ("slip+", "stick", "slip+") for seq in res.sequence) and not res.bifurcations
    # the multipliers are continuous along the branch: the leading pair follows a quadratic in Omega
    # to 1e-4 (it moves by ~0.09 over the range), all of it stable
    lead = np.array([m[0] for m in res.multipliers])
    assert np.all(np.abs(lead) < 1) and np.all(res.stable)
    for part in (lead.real, np.abs(lead.imag)):
        fit = np.polyval(np.polyfit(values, part, 2), values)
        assert np.abs(fit - part).max() < 1e-4
    assert np.abs(lead[-1] - lead[0]) > 0.05
    # the point nearest Omega = 4 is the orbit a simulated start finds there (with the drive's mu_s:
    # the 68 % stick phase holds with mu_s = 0.2834, not with mu = 0.218)
    j = int(np.argmin(np.abs(values - 4.0)))
    ref = orbit if values[j] == 4.0 else periodic_orbit(get_model("threads", model.drive.replace(
        Omega=float(values[j]))), t_end=1.0)
    assert ref.success, ref.message
    np.testing.assert_allclose(np.sort_complex(res.multipliers[j]), np.sort_complex(ref.multipliers),
                               atol=1e-7)
    assert res.period_s[j] == pytest.approx(ref.period_s, rel=1e-9)


def test_orbit_command_on_a_stribeck_drive(cli):
    argv = [f"--set={k}={v!r}" for k, v in STRIBECK.items()]
    code, out, err = cli("orbit", "--model", "threads", *argv, "--json")
    assert code == 0, err
    data = json.loads(out)
    assert data["success"], data["message"]
    assert data["sequence"] == ["slip+", "stick", "slip+"] and data["residual"] < 1e-9
    assert data["frequency_hz"] == pytest.approx(43.14, rel=1e-3)
