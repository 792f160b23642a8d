"""Periodic orbits (stick-slip limit cycles) of a drive: shooting, Floquet multipliers, stability."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ParameterError
from ..models import LeadScrewModel
from ..params import Drive
from ..simulation import check_options, default_ic
from ..simulation.flow import get_system
from ._shooting import ZERO_MULTIPLIER, Chain, Shooter, Solved

__all__ = ["PeriodicOrbit", "periodic_orbit", "MAX_PERIOD_K", "check_orbit_model"]

#: Longest period (in returns to the section) searched for.
MAX_PERIOD_K = 8
#: Distance (relative, per state) at which two returns to the section count as the same point
#: when the period is detected from the simulated start.
RETURN_TOL = 1e-3
#: Periodicity residual below which an orbit is reported as found, by the engine of its derivatives:
#: the closed form ("exact") against the exact backend's re-run; IDAS sensitivities ("idas", a
#: velocity-dependent mu(v)) against an IDAS re-run at rtol 1e-12 whose switches are located on the
#: Hermite interpolant of samples 100x closer than a simulation's (``_shooting.REFERENCE_REFINE``).
#: Measured with the Stribeck drive of studies/fig_stribeck_stick_slip.py: 1.9e-10 (threads model),
#: 6.3e-11 (threads, exact sliding law), 4.2e-8 (3-DOF: the re-run's absolute error ~1e-11 in the
#: support's rate, whose scale is 2e-4 m/s; the pieces close the orbit to 1e-13 there).
RESIDUAL_OK = {"exact": 1e-10, "idas": 1e-7}
#: Distance (relative, per state) beyond which two returns of an orbit are distinct points: an orbit
#: of k returns whose j-th return (j < k) is closer to its start is one of j returns, repeated.
DISTINCT = 1e-6


@dataclass(frozen=True, eq=False)
class PeriodicOrbit:
    """A periodic orbit of the hybrid stick-slip system (from :func:`periodic_orbit`).

    The orbit starts on the Poincare section y1' = 0 crossed downwards (y1'' < 0, a
    maximum of y1, where the screw turns at the motor speed, so always in slip).

    Attributes
    ----------
    model : str
        Model name.
    drive : Drive
        The drive.
    state_names : tuple of str
        Names of the columns of ``y``.
    success : bool
        True when Newton converged, the hybrid driver re-run from ``x0`` follows the
        same mode sequence and returns with ``residual`` below 1e-10 (1e-7 for the
        "idas" engine, ``leadscrew.orbits.orbit.RESIDUAL_OK``).
    message : str
        What happened; on failure where (parameter values, residual, Newton step).
    period_k : int
        Returns to the section (downwards) per period.
    period_s : float, [s]
        Period of the orbit (all ``period_k`` returns); NaN when none was found.
    frequency_hz : float, [Hz]
        ``1 / period_s``.
    sequence : tuple of str
        Mode names of the pieces from the section point ("slip+", "slip-", "stick");
        the first and the last piece are one segment cut by the section.
    durations_s : ndarray, [s]
        Duration of each piece.
    amplitude_rad : float, [rad]
        max |y1| on the orbit (at the section crossings or the segment ends, where y1
        has its extremes).
    poincare : tuple of float, [rad]
        y1 at the crossings of y1' = 0, both directions, over one period in time order.
    multipliers : ndarray of complex
        Nontrivial Floquet multipliers, largest modulus first (the eigenvalues of the
        Poincare map's Jacobian; exact zeros come from stick phases).
    trivial_multiplier : complex
        The monodromy matrix along the flow direction (1 on a periodic orbit; a check).
    stick_collapsed : int
        Multipliers of modulus below 1e-9 (or 100 times ``|trivial_multiplier - 1|``,
        the multipliers' accuracy, where that is larger: IDAS pieces): directions a
        stick phase collapses.
    stable : bool
        All nontrivial multipliers inside the unit circle.
    residual : float, [-]
        max over the states of |x(period) - x0| / (max |x| on the orbit), with x(period)
        from an independent run of the hybrid driver from ``x0``.
    newton_iterations : int
        Newton steps taken.
    x0 : ndarray
        Start state on the section, in the order of ``state_names`` [rad, rad/s; m, m/s].
    monodromy : ndarray
        Monodromy matrix (stacked state order), the product of the segments' transition
        matrices and the switches' saltation matrices.
    t : ndarray, [s]
        Sample times over one period (from the re-run).
    y : ndarray
        Samples of the states (columns ``state_names``).
    mode : ndarray of int8
        Mode codes of the samples (+1, -1 slip, 0 stick).
    parameters : dict
        The options: friction law, mu_s, t_end of the simulated start, and the
        ``engine`` of the derivatives: "exact" (closed form of affine modes) or
        "idas" (IDAS forward sensitivities, velocity-dependent friction).
    """

    model: str
    drive: Drive
    state_names: tuple[str, ...]
    success: bool
    message: str
    period_k: int = 0
    period_s: float = float("nan")
    frequency_hz: float = float("nan")
    sequence: tuple[str, ...] = ()
    durations_s: NDArray = field(default_factory=lambda: np.zeros(0))
    amplitude_rad: float = float("nan")
    poincare: tuple[float, ...] = ()
    multipliers: NDArray = field(default_factory=lambda: np.zeros(0, complex))
    trivial_multiplier: complex = complex("nan")
    stick_collapsed: int = 0
    stable: bool = False
    residual: float = float("nan")
    newton_iterations: int = 0
    x0: NDArray = field(default_factory=lambda: np.zeros(0))
    monodromy: NDArray = field(default_factory=lambda: np.zeros((0, 0)))
    t: NDArray = field(default_factory=lambda: np.zeros(0))
    y: NDArray = field(default_factory=lambda: np.zeros((0, 0)))
    mode: NDArray = field(default_factory=lambda: np.zeros(0, np.int8))
    parameters: dict = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """The numbers of the orbit (the keys of ``leadscrew orbit --json``).

        Returns
        -------
        dict
            ``period_s``, ``frequency_hz``, ``sequence``, ``amplitude_rad``,
            ``poincare``, ``multipliers`` ([re, im] pairs), ``stable``, ``residual``,
            ``success``, ``message``; NaN as None.
        """
        def num(v: float) -> float | None:
            return float(v) if np.isfinite(v) else None

        return {
            "period_s": num(self.period_s), "frequency_hz": num(self.frequency_hz),
            "sequence": list(self.sequence), "amplitude_rad": num(self.amplitude_rad),
            "poincare": [float(p) for p in self.poincare],
            "multipliers": [[float(z.real), float(z.imag)] for z in self.multipliers],
            "stable": bool(self.stable), "residual": num(self.residual),
            "success": bool(self.success), "message": self.message,
        }

    def plot(self, ax: Any = None):
        """The orbit in the y1-y1' plane (stick segments marked) and its multipliers.

        Parameters
        ----------
        ax : array of two matplotlib Axes, optional
            Axes for the phase plane and the complex plane; a new figure when omitted.

        Returns
        -------
        PlotHandle
        """
        from ..plotting.orbits import plot_orbit

        return plot_orbit(self, ax=ax)


def check_orbit_model(model: LeadScrewModel, *, friction: str = "book", mu_s: float | None = None) -> None:
    """Refuse a drive the shooting cannot treat: batched, or T0 or F0 nonzero.

    Velocity-dependent friction (``v_s``, ``mu_v``) is accepted: its slip modes are
    not affine and the pieces are integrated by IDAS with forward sensitivities.

    Parameters
    ----------
    model : LeadScrewModel
        The model with a single drive.
    friction : {"book", "exact"}
        Sliding direction of the friction law.
    mu_s : float, [-], optional
        Static friction coefficient.

    Raises
    ------
    ParameterError
        Naming the parameter (drive, T0, F0, friction or mu_s).
    """
    check_options(model, t_end=1.0, friction=friction, mu_s=mu_s)


def _check_k(period_k: int | None) -> int | None:
    if period_k is None:
        return None
    if isinstance(period_k, bool) or not float(period_k).is_integer() or not 1 <= period_k <= MAX_PERIOD_K:
        raise ParameterError("period_k", f"must be a whole number in 1 .. {MAX_PERIOD_K}, got {period_k!r}")
    return int(period_k)


def periodic_orbit(model: LeadScrewModel, *, t_end: float = 1.0, ic: dict[str, float] | None = None,
                   period_k: int | None = None, friction: str = "book",
                   mu_s: float | None = None) -> PeriodicOrbit:
    """The stick-slip limit cycle a run ends on, by shooting with its mode sequence fixed.

    A run of the hybrid driver (the exact backend where every mode is affine, else
    IDAS) from ``ic`` over ``t_end`` gives the start: its last
    downward crossings of the section y1' = 0, the period (the smallest ``k`` whose
    return comes back within 1e-3 relative, or ``period_k``; where none does, every
    ``k`` nearest return first until Newton converges) and the mode sequence between
    them. Newton's method on the periodicity condition (the start state on
    the section, each switch on its guard, the end state equal to the start; exact
    derivatives from the closed form of each affine mode, or from IDAS forward
    sensitivities where the friction coefficient mu(v) depends on the speed) refines
    it to solver precision; the hybrid driver re-run from the orbit's start must
    follow the same sequence and come back within 1e-10 (relative, per state; 1e-7
    for the IDAS engine, ``leadscrew.orbits.orbit.RESIDUAL_OK``). The Floquet
    multipliers are the eigenvalues of the Poincare map's Jacobian, from the
    monodromy matrix (transition matrices times saltation matrices) projected along
    the flow: the trivial multiplier is removed exactly and reported apart.

    Parameters
    ----------
    model : LeadScrewModel
        Model with a single drive, T0 = F0 = 0 (constant or velocity-dependent friction).
    t_end : float, [s]
        Duration of the simulated start.
    ic : dict of str to float, optional
        Initial deviations of the start by state name; default the chapter's
        ``y1dot = -Omega / 2``.
    period_k : int, optional
        Returns to the section per period, 1 .. 8; detected from the start when omitted.
    friction : {"book", "exact"}
        Sliding direction of the friction law.
    mu_s : float, [-], optional
        Static friction coefficient (the stick law's holding limit), default the
        drive's ``mu_s`` (which is ``mu`` unless given).

    Returns
    -------
    PeriodicOrbit
        ``success=False`` with a message when the start decays to steady sliding, has
        no stick-slip cycle, or Newton fails (the message says where).

    Raises
    ------
    ParameterError
        For invalid options, a period_k outside 1 .. 8, or T0 or F0 nonzero (the
        parameter is named).
    """
    check_orbit_model(model, friction=friction, mu_s=mu_s)
    k_req = _check_k(period_k)
    ic = default_ic(model) if ic is None else ic
    check_options(model, t_end=t_end, ic=ic, friction=friction, mu_s=mu_s)
    mu_s = float(model.drive.mu_s) if mu_s is None else float(mu_s)
    system = get_system(model, friction, 1e-8, 1e-10)
    shooter = Shooter(system, mu_s)
    x0 = np.zeros(2 * model.dof)
    order = model.state_order
    for name, value in ic.items():
        x0[order[model.state_names.index(name)]] = float(value)
    opts = {"friction": friction, "mu_s": mu_s, "t_end": float(t_end), "engine": shooter.engine}
    fail = _failure(model, opts)
    t, x, z, mode, switches, start_mode, status, message = shooter.simulate(x0, t_end)
    if status != 0:
        return fail(f"the simulated start failed: {message}")
    return orbit_from_run(model, shooter, t, x, mode, switches, start_mode, k_req, opts)


def _failure(model: LeadScrewModel, opts: dict):
    def fail(message: str, **kw: Any) -> PeriodicOrbit:
        return PeriodicOrbit(model=model.name, drive=model.drive, state_names=model.state_names,
                             success=False, message=message, parameters=opts, **kw)
    return fail


def detect_period(x: NDArray, idx: NDArray, scale: NDArray, k_req: int | None) -> list[tuple[int, float]]:
    """Periods to try, in returns, from the last down-crossings ``idx`` of a run, with their return distances.

    The requested ``k_req``; else the smallest ``k`` whose return comes back within
    :data:`RETURN_TOL`; else (an irregular run) every ``k`` up to :data:`MAX_PERIOD_K`,
    nearest return first: an irregular motion wanders near unstable cycles, which
    Newton may find from a rougher start.
    """
    tried = []
    for k in [k_req] if k_req else range(1, MAX_PERIOD_K + 1):
        if idx.size < k + 1:
            break
        d = float(np.max(np.abs(x[idx[-1]] - x[idx[-1 - k]]) / scale))
        if k_req is None and d < RETURN_TOL:
            return [(k, d)]
        tried.append((k, d))
    return sorted(tried, key=lambda kd: kd[1])


def orbit_from_run(model: LeadScrewModel, shooter: Shooter, t, x, mode, switches, start_mode,
                   k_req: int | None, opts: dict, where: str = "") -> PeriodicOrbit:
    """Shoot from the end of a run (arrays of :meth:`Shooter.simulate`)."""
    fail = _failure(model, opts)
    idx = shooter.down_crossings(t, x, mode)
    tail = t >= t[-1] / 2
    atol = 100 * shooter.sys.atol
    if not np.any(mode[tail] == 0) and not any(s[0] >= t[-1] / 2 for s in switches):
        if np.all(np.abs(x[tail]) <= max(atol, 1e-6 * float(np.abs(x).max()))) or \
                float(np.abs(x[-1]).max()) < 1e-3 * float(np.abs(x[tail]).max()):
            return fail(f"the start decays to steady sliding (no mode switch after t = {t[-1] / 2:g} s, "
                        f"|x| {float(np.abs(x[-1]).max()):.3g} at t = {t[-1]:g} s){where}: no stick-slip "
                        "cycle to continue from")
        return fail(f"no mode switch after t = {t[-1] / 2:g} s of the start: not a stick-slip cycle "
                    f"(growing or slowly decaying slip){where}; run a longer start (t_end)")
    if idx.size < 2:
        return fail(f"fewer than two returns to the section y1' = 0 in the start{where}; run a longer start")
    scale = shooter.scale(x[tail])
    candidates = detect_period(x, idx, scale, k_req)
    if not candidates:
        return fail(f"not enough returns to the section for period {k_req}{where}; run a longer start")
    first = None
    for k, d in candidates:
        chain, i1 = _latest_chain(shooter, t, x, mode, switches, start_mode, idx, k)
        if chain is None:
            orbit = fail(f"no two returns to the section {k} apart in the same mode in the start{where}; "
                         f"the run does not look like an orbit of {k} returns "
                         "(leave period_k out to detect it)")
        else:
            orbit = finish(model, shooter, chain, k, scale, opts, where=where,
                           note=f" (start: return distance {d:.2g} after {k} crossings at t = {t[i1]:.6g} s)")
            j = _repeats_after(shooter, orbit) if orbit.success else None
            if j is not None:
                orbit = replace(orbit, success=False, message=(
                    f"Newton converged on an orbit of {j} return(s) to the section traversed {k // j} "
                    f"times, not one of {k} returns{where} (period {orbit.period_s / (k // j):.6g} s): no "
                    f"cycle of {k} returns from this start; one that has not settled yet takes a longer "
                    "start (t_end)"))
        if orbit.success:
            return orbit
        first = first or orbit
    if len(candidates) > 1:  # the nearest return's failure, and what else was tried
        others = ", ".join(str(k) for k, _ in candidates[1:])
        first = replace(first, message=f"{first.message}; periods {others} (farther returns) did not "
                                       "converge either")
    return first


def _repeats_after(shooter: Shooter, orbit: PeriodicOrbit) -> int | None:
    """The fewest returns ``j < k`` (a divisor of the orbit's ``k``) after which its re-run is back at
    its start (within :data:`DISTINCT`): the orbit is one of ``j`` returns traversed ``k / j`` times.
    None for an orbit of ``k`` distinct returns."""
    k = orbit.period_k
    x = orbit.y[:, np.argsort(shooter.sys.model.state_order)]
    idx = shooter.down_crossings(orbit.t, x, orbit.mode)
    idx = idx[orbit.t[idx] > 0]
    scale = np.maximum(np.abs(x).max(axis=0), 1e-300)
    for j in range(1, k):
        if k % j == 0 and idx.size >= j and float(np.max(np.abs(x[idx[j - 1]] - x[0]) / scale)) < DISTINCT:
            return j
    return None


def _latest_chain(shooter: Shooter, t, x, mode, switches, start_mode, idx: NDArray,
                  k: int) -> tuple[Chain | None, int]:
    """The chain of the latest pair of down-crossings ``idx`` k returns apart in the same mode, and its end.

    A run with two loops per cycle crosses the section in slip+ and in slip-: a
    requested k = 1 starts where the modes agree.
    """
    for j in range(idx.size - 1, k - 1, -1):
        i0, i1 = int(idx[j - k]), int(idx[j])
        try:
            return shooter.chain_from_run(t, x, mode, switches, start_mode, i0, i1), i1
        except ValueError:
            continue
    return None, -1


def finish(model: LeadScrewModel, shooter: Shooter, chain: Chain, k: int, scale: NDArray, opts: dict, *,
           where: str = "", note: str = "") -> PeriodicOrbit:
    """Newton on a chain, validation by a re-run, and the result."""
    fail = _failure(model, opts)
    if len(chain.modes) < 2:
        return fail(f"no mode switch on the cycle{where}: not a stick-slip orbit")
    solved, msg = shooter.solve(chain, scale)
    if solved is None:
        return fail(f"{msg}{where}, shooting on period {k} with {len(chain.modes)} pieces{note}",
                    period_k=k, sequence=tuple(m.name for m in chain.modes))
    return validated(model, shooter, solved, k, opts, where=where, note=note)


def validated(model: LeadScrewModel, shooter: Shooter, solved: Solved, k: int, opts: dict, *,
              where: str = "", note: str = "") -> PeriodicOrbit:
    """The result of a converged chain, with the independent re-run that checks it."""
    chain = solved.chain
    period = float(chain.tau.sum())
    opts = {**opts, "engine": shooter.engine}
    tol = RESIDUAL_OK[shooter.engine]
    t, x, z, mode, switches, start_mode, status, message = shooter.simulate(chain.x0, period, reference=True)
    names = tuple(m.name for m in chain.modes)
    ran = tuple([start_mode.name] + [s[2].name for s in switches]) if start_mode else ()
    scale = np.maximum(np.abs(x).max(axis=0), 1e-300)
    residual = float(np.max(np.abs(x[-1] - chain.x0) / scale)) if status == 0 else float("nan")
    order = list(model.state_order)
    sec = shooter.sec
    # extremes of y1: at the section crossings (y1' = 0) and at the mode switches
    cross = np.flatnonzero((x[:, sec] == 0.0) & (t > 0) & (t < period * (1 - 1e-12)))
    cross = np.concatenate([[0], cross])  # x0 is on the section
    y1 = model.coordinates.index("theta")
    ends = [s[4][y1] for s in switches] + [chain.x0[y1]]
    amp = float(max(np.abs(x[cross, y1]).max(initial=0.0), np.abs(ends).max(initial=0.0)))
    mult = solved.multipliers
    # the multipliers are accurate to about the trivial one's distance from 1 (~1e-10 with IDAS pieces)
    collapsed = int(np.sum(np.abs(mult) < max(ZERO_MULTIPLIER, 100 * abs(solved.trivial - 1))))
    stable = bool(np.all(np.abs(mult) < 1.0))
    ok = status == 0 and ran == names and residual < tol
    if status != 0:
        msg = f"the re-run of the orbit failed: {message}{where}"
    elif ran != names:
        msg = (f"Newton converged on the sequence {'/'.join(names)} but the hybrid driver from its start "
               f"runs {'/'.join(ran)}: the fixed sequence is not admissible (a guard grazed or crossed "
               f"early){where}")
    elif not residual < tol:
        msg = (f"periodicity residual {residual:.3g} > {tol:g} after the re-run ({shooter.engine} "
               f"derivatives){where}")
    else:
        msg = (f"orbit with {k} return(s) to the section y1' = 0 (downwards) per period: Newton converged "
               f"in {solved.iterations} steps (residual {solved.newton_residual:.2g}, {shooter.engine} "
               f"derivatives), re-run residual {residual:.2g}{note}")
    return PeriodicOrbit(
        model=model.name, drive=model.drive, state_names=model.state_names, success=bool(ok), message=msg,
        period_k=k, period_s=period, frequency_hz=1.0 / period, sequence=names,
        durations_s=chain.tau.copy(), amplitude_rad=amp,
        poincare=tuple(float(v) for v in x[cross, y1]), multipliers=mult,
        trivial_multiplier=solved.trivial, stick_collapsed=collapsed, stable=stable, residual=residual,
        newton_iterations=solved.iterations, x0=chain.x0[order].copy(), monodromy=solved.monodromy,
        t=t, y=x[:, order], mode=mode.astype(np.int8), parameters=opts,
    )

