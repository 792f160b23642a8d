"""The front door :func:`simulate`: options, initial conditions and the backends."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..models import LeadScrewModel
from ._dae import get_system
from ._hybrid import integrate_hybrid
from ._options import BACKENDS, check_options
from ._regularized import integrate_regularized
from .result import Event, SimulationResult

__all__ = ["simulate", "BACKENDS", "default_ic", "resolve_backend"]

#: Parameters of a friction law that make the modes nonlinear in the state (none of the chapter's
#: constant-friction drives has them): the exact backend refuses a drive where one is nonzero.
NONLINEAR_FRICTION = ("v_s", "mu_v")


def nonlinear_parameter(model: LeadScrewModel) -> str | None:
    """The drive parameter that makes the modes non-affine, or None when every mode is affine.

    Parameters
    ----------
    model : LeadScrewModel
        The model with a single drive.

    Returns
    -------
    str or None
        The first of :data:`NONLINEAR_FRICTION` the drive has with a nonzero value.
    """
    for name in NONLINEAR_FRICTION:
        if getattr(model.drive, name, 0) != 0:
            return name
    return None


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
    if backend not in BACKENDS:
        raise ParameterError("backend", f"must be one of {', '.join(BACKENDS)}, got {backend!r}")
    nonlinear = nonlinear_parameter(model)
    if backend == "exact" and nonlinear is not None:
        value = getattr(model.drive, nonlinear)
        raise ParameterError(nonlinear, f"{nonlinear} = {value:g} makes the friction modes nonlinear in the "
                             "state: the exact backend needs affine modes "
                             "(use --backend idas or auto)")
    if backend == "auto":
        return "idas" if nonlinear is not None else "exact"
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
    friction: str = "book",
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
    friction : {"book", "exact"}
        Sliding direction: the screw rotation sgn(theta') (the chapter's choice) or
        the relative sliding velocity of the thread (docs/physics.rst, 'Sliding direction').
    mu_s : float, [-], optional
        Static friction coefficient, ``mu_s >= mu``; default ``mu``.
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
        "auto" (default): "exact" where every mode is affine, "idas" otherwise.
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
        Wall-time budget of a stick-slip run, checked after every segment call (each
        covers at most ~16 periods of the fastest mode); None for no limit.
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
    check_options(model, t_end=t_end, ic=ic, friction=friction, rtol=rtol, atol=atol, mu_s=mu_s,
                  backend=backend, regularization=regularization, max_events=max_events,
                  max_steps=max_steps, max_wall_s=max_wall_s)
    d = model.drive
    backend = resolve_backend(model, backend)
    mu_s = float(d.mu) if mu_s is None else float(mu_s)
    ic = default_ic(model) if ic is None else ic
    n = model.dof
    order = model.state_order
    x0 = np.zeros(2 * n)
    for name, value in ic.items():  # names and values checked by check_options
        x0[order[model.state_names.index(name)]] = float(value)

    system = get_system(model, friction, rtol, atol)
    h_out = system.h_out
    if backend != "regularized":
        raw = integrate_hybrid(system, x0, float(t_end), mu_s=mu_s, max_events=int(max_events), h_out=h_out,
                               max_steps=int(max_steps),
                               max_wall_s=np.inf if max_wall_s is None else float(max_wall_s),
                               backend=backend, progress=progress)
    else:
        raw = integrate_regularized(system, x0, float(t_end), eps=float(regularization), h_out=h_out,
                                    max_wall_s=np.inf if max_wall_s is None else float(max_wall_s),
                                    progress=progress)
    return _result(model, system, raw, backend, dict(friction=friction, mu_s=mu_s, rtol=rtol, atol=atol))


def _result(model: LeadScrewModel, system: Any, raw: dict, backend: str, options: dict) -> SimulationResult:
    n, order = system.n, list(model.state_order)
    t, x, z, mode = raw["t"], raw["x"], raw["z"], raw["mode"]
    xdot = system.rates(x.T, z.T).T
    T = system.T
    q = system.q0 + t[:, None] * system.v_ss + T * x[:, :n]
    v = system.v_ss + T * x[:, n:]
    N = z[:, n]
    stuck_or_regularized = (mode == 0) | (backend == "regularized")
    friction = np.where(stuck_or_regularized, z[:, n + 1], system.mu * mode * N)
    return SimulationResult(
        model=model.name, drive=model.drive, coordinates=model.coordinates, state_names=model.state_names,
        t=t, y=x[:, order], ydot=xdot[:, order], q=q, v=v, a=z[:, :n], N=N, friction=friction,
        mode=mode.astype(np.int8), events=tuple(Event(*e) for e in raw["events"]),
        stats={**raw["stats"], "backend": backend, **options, "samples": int(t.size)},
        success=raw["status"] == 0, status=int(raw["status"]), message=raw["message"],
        wall_s=float(raw["wall_s"]), backend=backend,
    )
