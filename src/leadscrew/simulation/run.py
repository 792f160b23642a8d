"""The front door :func:`simulate`: options, initial conditions and the backends."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ParameterError
from ..models import LeadScrewModel
from ..params import unknown_name_error
from ._dae import FRICTION_LAWS, get_system
from ._hybrid import integrate_hybrid
from ._regularized import integrate_regularized
from .result import Event, SimulationResult

__all__ = ["simulate", "BACKENDS", "default_ic"]

BACKENDS = ("hybrid", "regularized")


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
    friction: str = "book",
    mu_s: float | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_events: int = 100_000,
    backend: str = "hybrid",
    regularization: float = 1e-3,
    max_steps: int = 10_000_000,
    max_wall_s: float | None = 600.0,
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
    friction : {"book", "exact"}
        Sliding direction: the screw rotation sgn(theta') (the chapter's choice) or
        the relative sliding velocity of the thread (spec section 2).
    mu_s : float, [-], optional
        Static friction coefficient, ``mu_s >= mu``; default ``mu``.
    rtol, atol : float
        IDAS relative and absolute tolerances (absolute on the deviation coordinates).
    max_events : int
        Stop (status 1) after this many mode switches.
    backend : {"hybrid", "regularized"}
        Exact stick-slip switching, or the smooth friction law (cross-check).
    regularization : float
        Width eps of the smooth law tanh(N w / (eps |N_0|)) [units of the sliding
        velocity: rad/s for ``"book"``, m/s for ``"exact"``]; regularized backend only.
    max_steps : int
        Budget of IDAS steps of a hybrid run (the Fig. 7.10 run takes ~1e5): when it is
        spent the run stops (status 2, :attr:`Status.BUDGET`) with a message saying
        when and where, and the part computed is returned.
    max_wall_s : float or None, [s]
        Wall-time budget of a hybrid run, checked after every IDAS call (each covers
        at most ~16 periods of the fastest mode); None for no limit.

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
        name is suggested) or a drive with T0 or F0 nonzero.
    """
    from .._simopts import check_simulation_options

    check_simulation_options(model, t_end=t_end, ic=ic, friction=friction, rtol=rtol, atol=atol, mu_s=mu_s,
                             backend=backend, regularization=regularization, max_events=max_events,
                             max_steps=max_steps, max_wall_s=max_wall_s)
    d = model.drive
    if d.shape != ():
        raise ParameterError("drive", "simulate() needs a single drive, not a batch")
    for name in ("T0", "F0"):
        if getattr(d, name) != 0:
            raise ParameterError(
                name, f"must be 0 for simulate(), got {getattr(d, name):g}: the stick law of spec section 2 "
                "is stated for T0 = F0 = 0 (a bearing or guide that can stick on its own needs its own mode)")
    if not (np.isfinite(t_end) and t_end > 0):
        raise ParameterError("t_end", f"must be a positive number of seconds, got {t_end!r}")
    if friction not in FRICTION_LAWS:
        raise ParameterError("friction", f"must be one of {', '.join(FRICTION_LAWS)}, got {friction!r}")
    if backend not in BACKENDS:
        raise ParameterError("backend", f"must be one of {', '.join(BACKENDS)}, got {backend!r}")
    mu_s = float(d.mu) if mu_s is None else float(mu_s)
    if not mu_s >= d.mu:
        raise ParameterError("mu_s", f"must be >= mu = {d.mu:g}, got {mu_s:g}")
    for name, value in (("rtol", rtol), ("atol", atol), ("regularization", regularization)):
        if not (np.isfinite(value) and value > 0):
            raise ParameterError(name, f"must be positive, got {value!r}")
    if int(max_events) < 1:
        raise ParameterError("max_events", f"must be at least 1, got {max_events!r}")
    if int(max_steps) < 1:
        raise ParameterError("max_steps", f"must be at least 1, got {max_steps!r}")
    if max_wall_s is not None and not max_wall_s > 0:
        raise ParameterError("max_wall_s", f"must be a positive time in s or None, got {max_wall_s!r}")
    ic = default_ic(model) if ic is None else ic
    n = model.dof
    order = model.state_order
    x0 = np.zeros(2 * n)
    for name, value in ic.items():
        if name not in model.state_names:
            raise unknown_name_error(name, model.state_names, f"state of the {model.name!r} model")
        x0[order[model.state_names.index(name)]] = float(value)

    system = get_system(model, friction, rtol, atol)
    h_out = system.h_out
    if backend == "hybrid":
        raw = integrate_hybrid(system, x0, float(t_end), mu_s=mu_s, max_events=int(max_events), h_out=h_out,
                               max_steps=int(max_steps),
                               max_wall_s=np.inf if max_wall_s is None else float(max_wall_s))
    else:
        raw = integrate_regularized(system, x0, float(t_end), eps=float(regularization), h_out=h_out,
                                    max_wall_s=np.inf if max_wall_s is None else float(max_wall_s))
    return _result(model, system, raw, backend, dict(friction=friction, mu_s=mu_s, rtol=rtol, atol=atol))


def _result(model: LeadScrewModel, system: Any, raw: dict, backend: str, options: dict) -> SimulationResult:
    n, order = system.n, list(model.state_order)
    t, x, z, mode = raw["t"], raw["x"], raw["z"], raw["mode"]
    xdot = system.rates(x.T, z.T).T
    T = system.T
    q = system.q0 + t[:, None] * system.v_ss + T * x[:, :n]
    v = system.v_ss + T * x[:, n:]
    N = z[:, n]
    friction = np.where(mode == 0, z[:, n + 1], system.mu * mode * N) if backend == "hybrid" else z[:, n + 1]
    return SimulationResult(
        model=model.name, drive=model.drive, coordinates=model.coordinates, state_names=model.state_names,
        t=t, y=x[:, order], ydot=xdot[:, order], q=q, v=v, a=z[:, :n], N=N, friction=friction,
        mode=mode.astype(np.int8), events=tuple(Event(*e) for e in raw["events"]),
        stats={**raw["stats"], **options, "samples": int(t.size)},
        success=raw["status"] == 0, status=int(raw["status"]), message=raw["message"],
        wall_s=float(raw["wall_s"]), backend=backend,
    )
