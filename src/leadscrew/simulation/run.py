"""The front door :func:`simulate`: options, initial conditions and the backends."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit

from ..models import LeadScrewModel
from ._dae import get_system
from ._hybrid import integrate_hybrid
from ._options import BACKENDS, check_backend, check_options, nonlinear_parameter
from ._regularized import integrate_regularized
from .result import Event, SimulationResult

__all__ = ["simulate", "BACKENDS", "default_ic", "resolve_backend"]

def resolve_backend(model: LeadScrewModel, backend: str) -> str:
    """The backend that runs: "auto" resolved, the deprecated "hybrid" mapped to "idas".

    Parameters
    ----------
    model : LeadScrewModel
        The model with a single drive.
    backend : str
        One of :data:`BACKENDS`, or "hybrid" (deprecated: a DeprecationWarning).

    Returns
    -------
    str
        "exact", "idas" or "regularized".

    Raises
    ------
    ParameterError
        For an unknown backend (the valid ones are named) and for "exact" on a drive
        whose modes are not affine (the parameter that makes them nonlinear is named).
    """
    if backend == "hybrid":
        warnings.warn('backend="hybrid" is deprecated: it is now called "idas" (the same hybrid stick-slip '
                      'simulator on IDAS); "hybrid" will be removed in the next release',
                      DeprecationWarning, stacklevel=3)
        backend = "idas"
    check_backend(model, backend)
    if backend == "auto":
        return "idas" if nonlinear_parameter(model) is not None else "exact"
    return backend


def default_ic(model: LeadScrewModel) -> dict[str, float]:
    """The chapter's initial condition (Sect. 7.4.1): screw rate deviation -Omega/2, the rest zero.

    Parameters
    ----------
    model : LeadScrewModel
        The model (its name picks the state: ``y1dot``, or ``y2`` for the 3-DOF model).

    Returns
    -------
    dict of str to float
        ``{state name: -Omega / 2}`` [rad/s].
    """
    return model.default_ic()


def simulate(
    model: LeadScrewModel,
    *,
    t_end: float = 4.0,
    ic: dict[str, float] | None = None,
    friction: str | None = None,
    mu_s: float | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_events: int = 100_000,
    backend: str = "auto",
    regularization: float = 1e-3,
    max_steps: int = 10_000_000,
    max_wall_s: float | None = 600.0,
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """Simulate the nonlinear stick-slip dynamics of a drive (Sect. 7.4).

    Parameters
    ----------
    model : LeadScrewModel
        The model with a single drive (``model.drive``); T0 and F0 must be zero.
    t_end : float, [s]
        Simulated time.
    ic : dict of str to float, optional
        Initial deviations from steady sliding by state name (``model.state_names``,
        rad and rad/s, or m and m/s for the 3-DOF nut and support); missing ones are
        zero. Default: the chapter's ``{"y1dot": -Omega/2}``.
    friction : {"book", "exact"}, optional
        Sliding direction: the screw rotation sgn(theta') (the chapter's choice) or
        the relative sliding velocity of the thread (docs/physics.rst, 'Sliding direction').
        Default the model's own law (:attr:`LeadScrewModel.friction`, "book" unless
        built otherwise); the speed in the friction coefficient mu(v) follows the
        same law (the model is taken with it).
    mu_s : float, [-], optional
        Deprecated (a DeprecationWarning; removed in the next release): sets the
        drive's breakaway coefficient ``mu_s >= mu``, the stick law's holding limit,
        as ``model.with_drive(model.drive.replace(mu_s=...))`` does. The drive's
        ``mu_s`` is the one place for it (it also enters mu(v) when ``v_s > 0``).
    rtol, atol : float
        IDAS relative and absolute tolerances (absolute on the deviation coordinates);
        the exact backend has no truncation error (atol still sets the floor of
        :meth:`SimulationResult.decayed`).
    max_events : int
        Stop (status 1) after this many mode switches.
    backend : {"auto", "exact", "idas", "regularized"}
        "exact": the stick-slip modes propagated in closed form, with mode switches
        located by a search that proves there is none earlier (every mode must be
        affine, as with constant friction); "idas": the same mode logic on IDAS (the
        general engine); "regularized": the smooth friction law (cross-check);
        "auto" (default): "exact" where every mode is affine, "idas" otherwise (a
        drive with ``v_s > 0`` or ``mu_v > 0``, whose slip friction mu(v) depends on
        the state; the physics page, :ref:`physics-friction`).
        ``"hybrid"``, the former name of "idas", is deprecated.
    regularization : float
        Width eps of the smooth law tanh(N w / (eps |N_0|)) [units of the sliding
        velocity: rad/s for ``"book"``, m/s for ``"exact"``]; regularized backend only.
    max_steps : int
        Budget of IDAS steps of an "idas" run (the Fig. 7.10 run takes ~1e5), of
        output intervals searched for guard zeros of an "exact" one (~5e4): when it
        is spent the run stops (status 2, :attr:`Status.BUDGET`) with a message
        saying when and where, and the part computed is returned.
    max_wall_s : float or None, [s]
        Wall-time budget of a stick-slip run, checked after every segment call on
        IDAS (each covers at most ~16 periods of the fastest mode) and after at most
        64 of them on the exact backend (a few ms); None for no limit.
    progress : callable, optional
        Called with the simulated time reached [s] after every segment call, e.g. to
        show how far a long run has come.

    Returns
    -------
    SimulationResult
        Never raises on solver trouble, an inconsistent switch or chattering: the part
        computed is returned with ``success=False`` and a message saying when, in
        which mode and at which state.

    Raises
    ------
    ParameterError
        For invalid options, an unknown initial-condition name (the closest valid
        name is suggested), a drive with T0 or F0 nonzero, or ``backend="exact"`` on
        a drive whose modes are not affine.
    """
    friction = model.friction if friction is None else friction
    check_options(model, t_end=t_end, ic=ic, friction=friction, rtol=rtol, atol=atol, mu_s=mu_s,
                  backend=backend, regularization=regularization, max_events=max_events,
                  max_steps=max_steps, max_wall_s=max_wall_s)
    if mu_s is not None:
        warnings.warn("simulate(mu_s=...) is deprecated: the breakaway coefficient is the drive's mu_s "
                      "(model.with_drive(drive.replace(mu_s=...)), --set mu_s= on the command line); "
                      "the argument will be removed in the next release", DeprecationWarning, stacklevel=2)
        model = model.with_drive(model.drive.replace(mu_s=float(mu_s)))
    if model.friction != friction:  # the speed of mu(v) follows the simulated sliding law
        model = type(model)(model.drive, friction=friction)
    backend = resolve_backend(model, backend)
    ic = default_ic(model) if ic is None else ic
    n = model.dof
    order = model.state_order
    x0 = np.zeros(2 * n)
    for name, value in ic.items():  # names and values checked by check_options
        x0[order[model.state_names.index(name)]] = float(value)

    system = get_system(model, friction, rtol, atol)
    h_out = system.h_out
    if backend != "regularized":
        raw = integrate_hybrid(system, x0, float(t_end), max_events=int(max_events), h_out=h_out,
                               max_steps=int(max_steps),
                               max_wall_s=np.inf if max_wall_s is None else float(max_wall_s),
                               backend=backend, progress=progress)
    else:
        raw = integrate_regularized(system, x0, float(t_end), eps=float(regularization), h_out=h_out,
                                    max_wall_s=np.inf if max_wall_s is None else float(max_wall_s),
                                    progress=progress)
    options = dict(friction=friction, mu_s=system.mu_s, rtol=rtol, atol=atol)
    return _result(model, system, raw, backend, options)


@njit(nogil=True, cache=True)
def _outputs(t, x, z, mode, order, q0, v_ss, T, mu, regularized, y, ydot, q, v, a, N, friction):
    """The result's arrays from the samples in one pass (x, z may be strided views of a trace).

    ``y``, ``ydot``: the states and their rates (``System.rates``: the velocities, and
    the accelerations over ``T``) in the model's state order; ``q = q0 + v_ss t + T x_q``,
    ``v = v_ss + T x_v``; ``a``, ``N``: from ``z``; ``friction``: ``F_f`` where stuck (or
    regularized), else ``mu sigma N``.
    """
    n = T.size
    xdot = np.empty(2 * n)
    for i in range(t.size):
        for j in range(n):
            xdot[j] = x[i, n + j]
            xdot[n + j] = z[i, j] / T[j]
            q[i, j] = q0[j] + t[i] * v_ss[j] + T[j] * x[i, j]
            v[i, j] = v_ss[j] + T[j] * x[i, n + j]
            a[i, j] = z[i, j]
        for j in range(2 * n):
            y[i, j] = x[i, order[j]]
            ydot[i, j] = xdot[order[j]]
        N[i] = z[i, n]
        friction[i] = z[i, n + 1] if mode[i] == 0 or regularized else mu * mode[i] * z[i, n]


def _result(model: LeadScrewModel, system: Any, raw: dict, backend: str, options: dict) -> SimulationResult:
    n, M = system.n, raw["t"].size
    t, mode = raw["t"], raw["mode"].astype(np.int8)
    y, ydot, q, v, a = (np.empty((M, k)) for k in (2 * n, 2 * n, n, n, n))
    N, friction = np.empty(M), np.empty(M)
    _outputs(t, raw["x"], raw["z"], mode, np.asarray(model.state_order, dtype=np.int64), system.q0,
             system.v_ss, system.T, system.mu, backend == "regularized", y, ydot, q, v, a, N, friction)
    if system.velocity_dependent and backend != "regularized":  # slip friction mu(v) sigma N
        slip = mode != 0
        friction[slip] = system.friction_coefficient(raw["x"][slip].T)[0] * mode[slip] * N[slip]
    return SimulationResult(
        model=model.name, drive=model.drive, coordinates=model.coordinates, state_names=model.state_names,
        t=t, y=y, ydot=ydot, q=q, v=v, a=a, N=N, friction=friction,
        mode=mode, events=tuple(Event(*e) for e in raw["events"]),
        stats={**raw["stats"], "backend": backend, **options, "samples": int(t.size)},
        success=raw["status"] == 0, status=int(raw["status"]), message=raw["message"],
        wall_s=float(raw["wall_s"]), backend=backend,
    )
