"""Hybrid stick-slip simulator: linear limit, closed-form and second-method event times,
energy balance, regularized limit, tolerance convergence, diagnostics and the result object."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import brentq

from leadscrew import Drive, ParameterError, get_model
from leadscrew.maps import NEGATIVE_SLOPE, mechanism
from leadscrew.simulation import SimulationResult, Status, simulate
from leadscrew.simulation._dae import VelocitySlip, get_system
from leadscrew.simulation._hybrid import HybridRun, Trace

#: Fig. 7.10 of the chapter (m = 1, c = 4e-4, cc = 1e2, kc = 5e5): stick-slip limit cycle
FIG_7_10 = dict(m=1.0, c=4e-4, cc=1e2, kc=5e5)


@pytest.fixture(scope="module")
def fig710():
    return get_model("threads", Drive(**FIG_7_10))


@pytest.fixture(scope="module")
def short_run(fig710):
    return simulate(fig710, t_end=0.3)


def test_small_disturbance_follows_the_linear_model():
    # kc = 1e5 lies below the unstable range 2.18e5 .. 6.64e5 of Fig. 7.9 (physics.rst, checks): stable.
    # A disturbance far smaller than Omega never reaches stick, and each slip mode is linear in the
    # deviations, so the solution is exp(A t) y0 with the chapter's closed-form A, to the tolerance.
    model = get_model("threads", Drive(m=1.0, c=4e-4, cc=1e2, kc=1e5))
    lin = model.linearize()
    assert lin.eigenvalues.real.max() < 0
    res = simulate(model, t_end=0.05, ic={"y1dot": 0.5})
    assert res.success and not res.events
    y_lin = np.array([expm(lin.A * t) @ np.array([0, 0, 0.5, 0]) for t in res.t[::50]])
    err = np.abs(res.y[::50] - y_lin).max(axis=0) / np.abs(y_lin).max(axis=0)
    assert err.max() < 1e-6  # rtol = 1e-8 per step (atol 1e-10 against amplitudes ~1e-4), ~5 periods
    # decay: the envelope of y1 over 0.05 s shrinks at most as fast as the least damped mode allows
    peaks = np.abs(res.poincare(0.0))
    rate = lin.eigenvalues.real.max()
    assert peaks[-1] < peaks[0] * np.exp(rate * (res.t[-1] - 0.01)) * 3


def test_first_stick_time_matches_the_matrix_exponential(fig710):
    # Closed form: before the first event the motion is y(t) = exp(A t) y0 (linear slip mode); the
    # screw sticks where theta' = 0, that is y1' = -Omega. The located time differs from it by the
    # integration error (observed 8.5e-9 s at rtol 1e-8, 1.6e-10 s at 1e-10, 1.8e-11 s at 1e-11).
    A = fig710.linearize().A
    y0 = np.array([0, 0, -20.0, 0])
    rate = lambda t: (expm(A * t) @ y0)[2] + 40.0  # noqa: E731
    grid = np.linspace(0, 0.045, 4501)  # bracket on a grid: y_k+1 = exp(A dt) y_k, then brentq on expm
    step, y, vals = expm(A * (grid[1] - grid[0])), y0, []
    for _ in grid:
        vals.append(y[2] + 40.0)
        y = step @ y
    k = int(np.nonzero(np.array(vals) < 0)[0][0])
    t_exact = brentq(rate, grid[k - 1], grid[k], xtol=1e-15)
    first = simulate(fig710, t_end=0.045, rtol=1e-10, atol=1e-12).events[0]
    assert (first.from_mode, first.to_mode) == ("slip+", "stick")
    assert abs(first.time - t_exact) < 1e-9  # the requirement for mode switches


def test_stick_exit_matches_an_independent_integration(fig710, short_run):
    # Second method: physics.rst, models written out in physical coordinates for the stuck screw
    # (theta fixed, nut moving), integrated by solve_ivp at rtol 1e-12 with its event finder.
    d = fig710.drive
    lam = np.radians(d.lam_deg)
    t0 = short_run.events[0].time
    i = int(np.searchsorted(short_run.t, t0))
    theta = short_run.q[i, 0]
    s0 = [short_run.q[i, 1], short_run.v[i, 1]]

    def forces(t, s):
        delta = s[0] * np.cos(lam) - d.rm * theta * np.sin(lam)
        N = d.kc * delta + d.cc * s[1] * np.cos(lam)
        Ff = (d.k * (d.Omega * t - theta) + d.rm * N * np.sin(lam)) / (d.rm * np.cos(lam))
        return N, Ff

    def rhs(t, s):
        N, Ff = forces(t, s)
        return [s[1], (d.R - N * np.cos(lam) - Ff * np.sin(lam)) / d.m]

    def leaves(t, s):
        N, Ff = forces(t, s)
        return d.mu * abs(N) - abs(Ff)

    leaves.terminal = True
    sol = solve_ivp(rhs, (t0, t0 + 0.01), s0, rtol=1e-12, atol=1e-14, events=leaves, method="DOP853")
    exit_event = short_run.events[1]
    assert (exit_event.from_mode, exit_event.to_mode) == ("stick", "slip+")
    assert abs(exit_event.time - sol.t_events[0][0]) < 1e-9


def _energy_terms(res):
    d = res.drive
    lam = np.radians(d.lam_deg)
    th, x = res.q[:, 0], res.q[:, 1]
    w, xd = res.v[:, 0], res.v[:, 1]
    delta = x * np.cos(lam) - d.rm * th * np.sin(lam)
    ddelta = xd * np.cos(lam) - d.rm * w * np.sin(lam)
    spring = d.Omega * res.t - th
    E = 0.5 * d.I * w**2 + 0.5 * d.m * xd**2 + 0.5 * d.k * spring**2 + 0.5 * d.kc * delta**2
    sliding = d.rm * w * np.cos(lam) + xd * np.sin(lam)
    power = d.k * spring * d.Omega + d.R * xd - d.c * w**2 - d.cc * ddelta**2 - res.friction * sliding
    return E, power, res.friction * sliding


def test_energy_balance_closes_over_a_stick_slip_run(short_run):
    # Work of motor, load, dampers and friction (physics.rst, models) against the change in energy.
    res = short_run
    assert len(res.events) > 40 and (res.mode == 0).any()
    E, power, friction_power = _energy_terms(res)
    dt = np.diff(res.t)
    work = np.sum(0.5 * (power[1:] + power[:-1]) * dt)
    dissipated = np.sum(0.5 * (friction_power[1:] + friction_power[:-1]) * dt)
    # trapezoid rule on samples h ~ 7.6e-5 s apart at ~107 Hz: relative error ~ (omega h)^2 / 12
    assert abs((E[-1] - E[0]) - work) < 2e-4 * abs(dissipated)


def test_hybrid_is_the_limit_of_the_regularized_law(fig710):
    # tanh(N w / (eps N0)) -> sgn(N w) as eps -> 0: the difference in y1 over a run with stick
    # and slip shrinks with eps (roughly linearly at first, then limited by the creep in stick).
    hybrid = simulate(fig710, t_end=0.06)
    errs = []
    for eps in (1e-1, 1e-2, 1e-3):
        reg = simulate(fig710, t_end=0.06, backend="regularized", regularization=eps)
        assert reg.success
        errs.append(np.abs(np.interp(hybrid.t, reg.t, reg.y[:, 0]) - hybrid.y[:, 0]).max())
    assert errs[0] > 2 * errs[1] > 4 * errs[2]
    assert errs[2] < 3e-5  # against the 0.09 rad amplitude


def test_results_converge_as_tolerances_tighten(fig710):
    # Observed (IDAS): error in y1(0.1 s) and in the time of the last switch ~ C rtol^p with p ~ 0.8 - 1,
    # against the exact backend's closed form (the same hybrid run without integration error)
    ref = simulate(fig710, t_end=0.1, backend="exact")
    rtols = np.array([1e-5, 1e-6, 1e-7, 1e-8])
    errs = []
    for rtol in rtols:
        r = simulate(fig710, t_end=0.1, rtol=rtol, atol=rtol * 1e-2, backend="idas")
        assert len(r.events) == len(ref.events)
        errs.append(abs(r.y[-1, 0] - ref.y[-1, 0]) + abs(r.events[-1].time - ref.events[-1].time))
    errs = np.array(errs)
    # observed: 3.3e-6, 2.4e-7 .. 3.2e-7, 6.9e-9 .. 1.8e-8, 1.7e-8 (two machines and dependency sets):
    # each decade down to 1e-7 gains at least 5x; at 1e-8 the error, carried through 14 switches,
    # stays at that ~2e-8 floor (it grew 2.4x from 1e-7 on one machine, 1.0x on another)
    assert np.all(errs[1:3] < errs[:2] / 5) and errs[3] < 5e-8 and errs[-1] < 1e-2 * errs[0]
    order = np.polyfit(np.log10(rtols), np.log10(errs), 1)[0]
    assert 0.5 < order < 1.5  # observed 0.81 .. 0.84


def test_fig7_10_is_a_stick_slip_limit_cycle_above_the_upper_eigenfrequency(fig710):
    # Chapter, Sect. 7.4.1 and Fig. 7.9b: at kc = 5e5 the vibration frequency exceeds the damped
    # natural frequency of the higher mode (104.1 Hz here), and Fig. 7.10 shows stick (y1' = -Omega).
    res = simulate(fig710, t_end=4.0)
    assert res.success
    upper = np.abs(fig710.linearize().eigenvalues.imag).max() / (2 * np.pi)
    f = res.dominant_frequency(2.0)
    assert upper < f < 1.2 * upper
    assert 0.05 < res.stick_fraction(2.0) < 0.5
    stuck = res.y[res.mode == 0, 2]
    assert np.allclose(stuck, -fig710.drive.Omega, atol=1e-9)
    # period one: one maximum and one minimum value on the two-sided section
    for direction in (1, -1):
        p = res.poincare(2.0, direction=direction)
        assert np.ptp(p) < 1e-5
    assert res.amplitude(2.0) == pytest.approx(0.0907, abs=5e-4)


def test_fig7_14_period_doubling():
    # Chapter, Sect. 7.4.1: c = 5e-5, cc = 10 shows period-doubled motion for 1.8e5 < kc < 5.7e5
    model = get_model("threads", Drive(m=1.0, c=5e-5, cc=10.0, kc=3e5))
    res = simulate(model, t_end=4.0)
    assert res.success
    maxima = res.poincare(2.0, direction=-1)
    values = np.unique(np.round(maxima, 4))
    assert values.size == 2 and np.ptp(values) > 1e-2


def test_support_model_kinematic_constraint_stops_with_a_diagnosis():
    # Spec section 2, (7.38): D1 = I (m + m1) - m m1 xi0 rm^2 tan(lam) <= 0 leaves the
    # accelerations undetermined; here m = 15, m1 = 1e3 (G0 < 0 for mu = 0.218, Fig. 7.3).
    d = Drive(m=15.0, m1=1e3)
    D1 = d.I * (d.m + d.m1) - d.m * d.m1 * d.xi0 * d.rm**2 * d.tan_lam
    assert D1 < 0
    res = simulate(get_model("supports", d), t_end=0.01)
    assert not res.success and res.status == Status.INCONSISTENT
    # both slip modes fit the initial sliding direction (N changes sign with sigma): no unique mode
    assert "kinematic constraint" in res.message and "2 slip modes" in res.message
    assert "t = 0 s" in res.message and "y1dot=-20" in res.message
    assert res.t.size == 0 or res.t[-1] == 0.0


@pytest.mark.parametrize("name", ["supports", "3dof"])
def test_other_models_stick_and_slip(name):
    # the default drive (m = 5, kc = 2e7) with little damping is unstable and reaches stick
    model = get_model(name, Drive(c=5e-5, cc=10.0, c1=10.0))
    res = simulate(model, t_end=0.15)
    assert res.success, res.message
    rate = res.y[:, res.state_names.index(res.screw_rate_name)]
    assert np.allclose(rate[res.mode == 0], -model.drive.Omega, atol=1e-9)


def test_zeno_accumulation_is_reported(fig710):
    # the detector itself: a window of 1 s and 3 switches flags the Fig. 7.10 run
    system = get_system(fig710, "book", 1e-8, 1e-10)
    run = HybridRun(system, max_events=100, h_out=7.6e-5, zeno_count=3, zeno_window=1.0)
    trace = Trace(system.n)
    status, message = run.run(np.array([0, 0, -20.0, 0]), 0.2, trace)
    assert status == Status.ZENO and "accumulation of events" in message
    assert len(run.events) == 3


def test_max_events_returns_the_part_computed(fig710):
    res = simulate(fig710, t_end=1.0, max_events=5)
    assert res.status == Status.MAX_EVENTS and len(res.events) == 5 and not res.success
    assert res.t[-1] == pytest.approx(res.events[-1].time)


def test_static_friction_lengthens_stick(fig710):
    # the holding limit is the drive's mu_s (v_s = 0: the slip friction stays the constant mu)
    base = simulate(fig710, t_end=0.3)
    static = simulate(fig710.with_drive(fig710.drive.replace(mu_s=0.3)), t_end=0.3)
    assert static.stats["mu_s"] == 0.3 and static.backend == "exact"
    assert static.success and static.stick_fraction(0.1) > base.stick_fraction(0.1) + 0.02
    # the deprecated argument sets the drive's mu_s: the same run
    with pytest.warns(DeprecationWarning, match="drive's mu_s"):
        old = simulate(fig710, t_end=0.3, mu_s=0.3)
    assert old.drive.mu_s == 0.3 and np.array_equal(old.y, static.y)


def test_exact_sliding_velocity_is_close_to_the_books(fig710, short_run):
    # physics.rst, models: the two laws agree at steady sliding; in stick-slip they differ slightly
    exact = simulate(fig710, t_end=0.3, friction="exact")
    assert exact.success and len(exact.events) > 40
    f_book, f_exact = short_run.dominant_frequency(0.1), exact.dominant_frequency(0.1)
    assert f_exact == pytest.approx(f_book, rel=0.1)


@pytest.mark.parametrize(
    "kwargs, name",
    [({"ic": {"y1dto": 1.0}}, "ic"), ({"mu_s": 0.1}, "mu_s"), ({"friction": "viscous"}, "friction"),
     ({"backend": "euler"}, "backend"), ({"t_end": -1.0}, "t_end")],
)
def test_invalid_options_name_the_parameter(fig710, kwargs, name):
    with pytest.raises(ParameterError) as err:
        simulate(fig710, **kwargs)
    assert err.value.name == name


def test_unknown_initial_condition_suggests_the_closest_name(fig710):
    with pytest.raises(ParameterError, match="did you mean 'y1dot'"):
        simulate(fig710, ic={"y1dto": 1.0})


def test_bearing_torque_is_refused_clearly():
    with pytest.raises(ParameterError, match="T0"):
        simulate(get_model("threads", Drive(T0=0.01)), t_end=0.01)


def test_result_pickles_saves_and_summarizes(short_run, tmp_path):
    res = pickle.loads(pickle.dumps(short_run))
    assert isinstance(res, SimulationResult)
    np.testing.assert_array_equal(res.y, short_run.y)
    s = res.summary(0.1)
    assert set(s) >= {"dominant_frequency_hz", "amplitude_rad", "poincare", "stick_fraction", "n_events"}
    json.dumps(s)
    path = res.save(tmp_path / "run.npz")
    data = np.load(path)
    np.testing.assert_array_equal(data["t_s"], res.t)
    assert json.loads(str(data["meta"]))["model"] == "threads"


def test_plots_return_handles(short_run):
    for kind in ("time", "phase", "spectrum"):
        handle = short_run.plot(kind)
        assert handle.lines and handle.figure is not None


def test_cli_json_and_bad_ic(capsys):
    from leadscrew.cli import main

    args = ["simulate", "--set", "m=1", "--set", "c=4e-4", "--set", "kc=5e5", "--t-end", "0.3",
            "--discard", "0.1", "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"dominant_frequency_hz", "amplitude_rad", "poincare", "stick_fraction", "n_events",
                        "wall_s"}
    assert out["n_events"] > 40
    assert main(["simulate", "--ic", "y1dto=1"]) == 2
    assert "did you mean 'y1dot'" in capsys.readouterr().err


@pytest.mark.parametrize("name, friction", [("threads", "book"), ("supports", "exact"), ("3dof", "book")])
def test_affine_mode_maps_satisfy_the_models_equations(name, friction):
    # Second method: the NumPy maps (z = Mx x + c, x' = A x + b) against the model's own equations at
    # random states and times, in physical coordinates: equations_of_motion() (its symbolic solve) in
    # slip, the residual with the friction force F_f = mu (F_f / (mu N)) N and w' = 0 in stick.
    model = get_model(name, Drive(c=5e-5, cc=10.0, c1=10.0))
    system = get_system(model, friction, 1e-8, 1e-10)
    n, T = system.n, system.T
    eom, res = model.equations_of_motion(), model.residual()
    rng = np.random.default_rng(7)
    for _ in range(3):
        x, t = rng.normal(size=2 * n) * 10.0, float(rng.uniform(0, 4))
        q_ss, v_ss = model.steady_sliding(t)
        q, v = q_ss + T * x[:n], v_ss + T * x[n:]
        for sigma in (1.0, -1.0):
            z = system.consistent_z("slip", x, sigma)
            a, N = (np.asarray(c).ravel() for c in eom(t, q, v, np.zeros(3), sigma))
            scale = np.abs(np.concatenate([a, N])).max()
            np.testing.assert_allclose(z, np.concatenate([a, N]), rtol=1e-9, atol=1e-9 * scale)
            A, b = system.rate_map("slip", sigma)
            np.testing.assert_allclose(A @ x + b, np.concatenate([x[n:], a / T]), rtol=1e-9,
                                       atol=1e-9 * np.abs(a / T).max())
        a, N, Ff = (z := system.consistent_z("stick", x, 0.0))[:n], z[n], z[n + 1]
        r = np.asarray(res(t, q, v, a, N, np.zeros(3), Ff / (system.mu * N))).ravel()
        assert np.abs(r).max() < 1e-9 * (abs(N) + abs(Ff) + np.abs(a).max())
        assert abs(system.L @ a) < 1e-9 * np.abs(a).max()
    Lw, w0 = system.sliding_map()
    x = rng.normal(size=2 * n)
    assert Lw @ x + w0 == pytest.approx(system.sliding_velocity(x)[0], rel=1e-12)


def test_buffered_integrator_equals_a_plain_call(fig710):
    # Second method: the CasADi integrator called the ordinary way (DM in, DM out) on the same inputs.
    system = get_system(fig710, "book", 1e-8, 1e-10)
    x = np.array([0.01, -0.02, -20.0, 5.0])
    z = system.consistent_z("slip", x, 1.0)
    f = system.rates(x[:, None], z[:, None])[:, 0]
    X, Z, steps = system.solve("slip", 16, x, z, 1e-3, 1.0)
    out = system.integrator("slip", 16)(x0=x, z0=z, p=np.concatenate([[1e-3, 1.0], f]))
    tau = np.arange(1, 17) / 16
    np.testing.assert_allclose(X, np.asarray(out["xf"]) + 1e-3 * tau * f[:, None], rtol=0, atol=1e-14)
    np.testing.assert_allclose(Z, np.asarray(out["zf"]), rtol=0, atol=1e-10)
    assert steps > 0


#: Points of the Fig. 7.9 sweep (m = 1, kc over geomspace(1e4, 1e6, 25), t_end 4 s, default ic) that
#: failed or stalled before: (c, cc, kc, kind). Unstable range at c = 4e-4, cc = 1e2: 2.18e5 .. 6.64e5
#: (physics.rst, checks); the decaying runs near its ends are stable.
FIG_7_9_POINTS = [
    (4e-4, 1e2, 1e4, "decayed"),  # IDA_TOO_MUCH_WORK at t ~ 0.7 s on the decayed motion
    (4e-4, 1e2, 2.15443e5, "decaying"),  # just below the lower boundary
    (4e-4, 1e2, 6.81292e5, "decaying"),  # just above the upper boundary
    (4e-4, 1e2, 3.16228e5, "stick-slip"),
    (5e-5, 10.0, 1.21153e4, "decaying"),  # 357681 IDAS steps (2.4 s) before, IDA_CONV_FAIL at t ~ 3.8 s later
]


@pytest.mark.parametrize("backend", ["idas", "exact"])
@pytest.mark.parametrize("c, cc, kc, kind", FIG_7_9_POINTS)
def test_fig7_9_sweep_points_succeed_within_a_step_budget(c, cc, kc, kind, backend):
    model = get_model("threads", Drive(m=1.0, c=c, cc=cc, kc=kc))
    res = simulate(model, t_end=4.0, backend=backend)
    assert res.success, res.message
    ev = model.linearize().eigenvalues
    if kind == "stick-slip":
        assert ev.real.max() > 0 and len(res.events) > 100 and res.stick_fraction(2.0) > 0.05
        return
    # stable (linear eigenvalues, second method): no switch, a cost like that of any smooth run; the
    # stalled runs took 2e5 - 8e5 steps, these take 3e3 - 4e4 (~16 periods of the fastest mode per call)
    assert ev.real.max() < 0 and not res.events
    assert backend == "exact" or res.stats["steps"] < 60_000
    if kind == "decayed":
        # y1 ~ 1e-17 after 2 s (decay rate 50.7 1/s from 0.04 rad): no frequency; JSON prints null
        assert res.decayed(2.0) and np.isnan(res.dominant_frequency(2.0)) and res.amplitude(2.0) < 1e-12
    else:
        # still measurable: the spectral peak is a damped frequency of the linear model, within half the
        # 0.5 Hz bin of the 2 s window (observed 0.002 Hz off the least damped mode near the boundaries;
        # 0.08 Hz off the upper mode at cc = 10, which decays by e^-15 over the window)
        assert not res.decayed(2.0)
        f_lin = np.abs(ev.imag) / (2 * np.pi)
        assert np.abs(f_lin - res.dominant_frequency(2.0)).min() < 0.25


def test_cli_prints_null_frequency_for_a_decayed_run(capsys):
    from leadscrew.cli import main

    assert main(["simulate", "--set", "m=1", "--set", "c=4e-4", "--set", "kc=1e4", "--json"]) == 0
    captured = capsys.readouterr()

    def refuse(name):
        raise AssertionError(f"{name} is not JSON")

    out = json.loads(captured.out, parse_constant=refuse)
    assert out["success"] and out["decayed"] and out["dominant_frequency_hz"] is None
    assert captured.err == ""  # no SUNDIALS "mxstep steps taken" print


@pytest.mark.parametrize("backend", ["idas", "exact"])
def test_budgets_stop_the_run_with_the_part_computed(fig710, backend):
    res = simulate(fig710, t_end=4.0, max_steps=2000, backend=backend)
    assert res.status == Status.BUDGET and not res.success and res.stats["backend"] == backend
    assert "max_steps = 2000" in res.message and "in mode" in res.message
    assert 0 < res.t[-1] < 0.2 and res.stats["steps"] > 2000  # checked after each segment call
    res = simulate(fig710, t_end=4.0, max_wall_s=1e-9, backend=backend)
    assert res.status == Status.BUDGET and "max_wall_s" in res.message and res.t[-1] < 4.0


def test_solver_failure_is_reported_without_sundials_prints(fig710, capsys):
    # rtol 1e-12 is below what IDAS reaches in double precision here: its error test fails
    res = simulate(fig710, t_end=0.3, rtol=1e-12, atol=1e-14, backend="idas")
    assert res.status == Status.SOLVER_FAILED and "IDAS failed in mode slip+" in res.message
    assert res.t.size > 0 and res.t[-1] > 0  # the part computed is returned
    assert capsys.readouterr().err == ""


def test_solver_messages_are_held_and_the_stream_restored_on_an_exception(capsys):
    # IDAS prints through sys.stderr; the hold is scoped: dropped on failure, passed on after success
    import sys

    from leadscrew.simulation._dae import _held_solver_messages

    stream = sys.stderr
    with pytest.raises(RuntimeError), _held_solver_messages():
        print("mxstep steps taken", file=sys.stderr)
        raise RuntimeError("IDA_TOO_MUCH_WORK")
    assert sys.stderr is stream and capsys.readouterr().err == ""
    with _held_solver_messages():
        print("a note", file=sys.stderr)
    assert sys.stderr is stream and capsys.readouterr().err == "a note\n"


# ------------------------------------------------------------ velocity-dependent friction
#: The Table 7.1 drive with kc = 1e5 (below the mode-coupling band: stable with mu'_ss = 0) and a
#: Stribeck law mu_s = 1.3 mu, v_s = 1e-2 m/s at Omega = 4.4 rad/s (v_ss = 2.29e-2 m/s, mu'_ss = -0.158
#: s/m): unstable by negative slope, lambda = 40.71 + 555.5j /s (docs/physics.rst, physics-friction)
STRIBECK = dict(mu_s=1.3 * 0.218, v_s=1e-2, kc=1e5, Omega=4.4)


def _mode_ic(model, pick):
    """The real part of the eigenvector of the eigenvalue ``pick`` selects, y1dot = 1: a pure mode."""
    w, V = np.linalg.eig(model.linearize().A)
    i = pick(w)
    v = V[:, i] / V[model.state_names.index("y1dot"), i]
    return w[i], {name: float(np.real(v[j])) for j, name in enumerate(model.state_names)}


def _envelope_rate(res, t0, t1):
    """Least-squares slope [1/s] of log |y1dot| at its peaks in [t0, t1] s."""
    y = np.abs(res.y[:, res.state_names.index("y1dot")])
    k = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    k = k[(res.t[k] >= t0) & (res.t[k] <= t1)]
    assert k.size >= 8
    return np.polyfit(res.t[k], np.log(y[k]), 1)[0]


@pytest.mark.parametrize("name, friction", [("threads", "book"), ("supports", "exact"), ("3dof", "exact")])
def test_velocity_dependent_slip_maps_satisfy_the_models_equations(name, friction):
    # the slip unknowns solved with mu(v) of the state against the model's own explicit equations (which
    # contain mu(v)), and the guard gradient against central differences
    model = get_model(name, Drive(c=5e-5, cc=10.0, c1=10.0, mu_s=0.3, v_s=0.05, mu_v=0.2), friction=friction)
    system = get_system(model, friction, 1e-8, 1e-10)
    assert system.velocity_dependent and system.mu_s == 0.3 and system.mu == pytest.approx(model.drive.mu_ss)
    n, T = system.n, system.T
    eom = model.equations_of_motion()
    rng = np.random.default_rng(3)
    for _ in range(3):
        x, t = rng.normal(size=2 * n), float(rng.uniform(0, 4))
        q_ss, v_ss = model.steady_sliding(t)
        q, v = q_ss + T * x[:n], v_ss + T * x[n:]
        for sigma in (1.0, -1.0):
            a, N = (np.asarray(c).ravel() for c in eom(t, q, v, np.zeros(3), sigma))
            flow = VelocitySlip(system, sigma, np.eye(2))
            scale = np.abs(np.concatenate([a, N])).max()
            np.testing.assert_allclose(flow.z(x), np.concatenate([a, N]), rtol=1e-9, atol=1e-9 * scale)
            grad, h = flow.guard_gradient(x), 1e-6
            fd = np.array([flow.z(x + h * e)[n] - flow.z(x - h * e)[n] for e in np.eye(2 * n)]) / (2 * h)
            np.testing.assert_allclose(grad[1], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
    # steady sliding is exactly an equilibrium of the slip mode it is in
    flow = VelocitySlip(system, system.sigma_ss, np.eye(2))
    assert np.array_equal(flow.z(np.zeros(2 * n)), system.z_ss)


def test_negative_slope_grows_at_the_linear_rate_into_stick_slip():
    model = get_model("threads", Drive(**STRIBECK))
    assert mechanism(model) == NEGATIVE_SLOPE  # stable by the chapter's rules at mu'_ss = 0
    assert get_model("threads", model.drive.without_slope()).linearize().eigenvalues.real.max() < -10
    lam, mode = _mode_ic(model, lambda w: np.argmax(w.real))
    assert lam.real == pytest.approx(40.71, abs=0.01) and lam.imag == pytest.approx(555.48, abs=0.01)
    res = simulate(model, t_end=0.5, ic={k: 1e-4 * v for k, v in mode.items()})
    assert res.success and res.backend == "idas"
    # linear phase (|y1dot| from 1e-4 to ~1e-2 rad/s of Omega = 4.4): the envelope grows at Re(lambda)
    assert _envelope_rate(res, 0.0, 0.1) == pytest.approx(lam.real, rel=0.02)
    # then stick-slip: stuck over half the time, the screw at rest (y1dot = -Omega) while stuck
    late = res.t >= 0.3
    assert res.stick_fraction(0.3) > 0.5 and len(res.events) > 20
    rate = res.y[:, res.state_names.index("y1dot")]
    assert np.allclose(rate[late & (res.mode == 0)], -model.drive.Omega, atol=1e-9)


def test_viscous_slope_damps_at_the_linear_rate():
    # exact sliding law: the slope adds |N_ss| mu_v g g^T, a positive damping; on the fast mode it
    # raises the decay rate from 25.8 /s (same drive, mu held at mu_ss) to 235.7 /s
    drive = Drive(kc=1e5, Omega=5.0, mu_v=0.5)
    rates = []
    for d in (drive, drive.without_slope()):
        model = get_model("threads", d, friction="exact")
        lam, mode = _mode_ic(model, lambda w: np.argmax(np.abs(w.imag) * (w.imag > 0)))
        res = simulate(model, t_end=0.06, ic={k: 1e-2 * v for k, v in mode.items()}, friction="exact")
        assert res.success and len(res.events) == 0
        assert res.backend == ("idas" if d.velocity_dependent else "exact")
        rates.append((lam.real, _envelope_rate(res, 0.0, 0.05 if d.velocity_dependent else 0.06)))
    (lam, fit), (lam0, fit0) = rates
    assert lam == pytest.approx(-235.66, abs=0.01) and lam0 == pytest.approx(-25.78, abs=0.01)
    assert fit == pytest.approx(lam, rel=0.02) and fit0 == pytest.approx(lam0, rel=0.02)


def test_hybrid_with_mu_v_is_the_limit_of_the_regularized_law():
    # the Stribeck stick-slip cycle: amplitude and frequency of the smooth law approach the hybrid
    # run's as the width eps [rad/s] shrinks, with errors below 0.6 eps and 0.25 eps (relative)
    model = get_model("threads", Drive(**STRIBECK))
    ref = simulate(model, t_end=0.5, ic={"y1dot": -2.2}).summary(0.3)
    errors = []
    for eps in (1e-1, 1e-2, 1e-3):
        s = simulate(model, t_end=0.5, ic={"y1dot": -2.2}, backend="regularized",
                     regularization=eps).summary(0.3)
        errors.append((abs(s["amplitude_rad"] / ref["amplitude_rad"] - 1),
                       abs(s["dominant_frequency_hz"] / ref["dominant_frequency_hz"] - 1)))
        assert errors[-1][0] < 0.6 * eps and errors[-1][1] < 0.25 * eps
    amp, freq = np.array(errors).T
    assert np.all(np.diff(amp) < 0) and np.all(np.diff(freq) < 0)
