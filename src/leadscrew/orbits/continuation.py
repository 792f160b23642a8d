"""Continuation of periodic orbits in one drive parameter, with their bifurcations located.

Pseudo-arclength continuation (Keller's). The unknowns are ``u = (x0, tau, s)``: the
start state and piece durations of the shooting chain of :mod:`._shooting` (mode
sequence fixed) and the parameter coordinate ``s`` (p, or log p on a log range), all
scaled (x0 by the orbit's largest deviation per state, tau by the period, s by the
range). A step from a branch point ``u_k`` with unit tangent ``t_k`` predicts
``u_k + h t_k`` and corrects by Newton on the shooting residual plus the arclength
condition ``t_k . (u - u_pred) = 0``; the tangent is the null vector of ``[R_u | R_s]``,
its sign kept by the orientation ``sign det [R_u R_s; t]``. ``R_u`` is the shooting's
exact Jacobian; ``R_s`` (the drive parameter changes the modes' equations) is
the derivative of the quadratic through the residuals, at the point's chain, of the
Shooters of the point and of the two before it (second order in the steps, and free:
those Shooters exist), or where their parameter values are too close, at a branch's
first point and after a failed step, a central difference with Shooters at
``p (1 +- 1e-6)`` (relative 1e-6: truncation and rounding errors both near 1e-10
relative). In the corrector it is held fixed (a chord), and every Newton iterate at a
new parameter value has the Shooter of that value. Once the Newton update of the
parameter is below a tenth of the parameter's advance over the step, the parameter is
held there and a parameter-fixed Newton finishes the point: on the branch exactly and
off the arclength hyperplane by at most that tenth. Away from folds this happens on the
first iterate, at the predicted parameter value (one Shooter per point); near a fold the
parameter moves in the corrector. The step grows after quick convergence and is halved
after a failure; the parameter's advance per step is at most the range over
``min_points`` and the whole step at most four times that.

Folds are passed (the branch turns back in the parameter): the tangent's s-component
changes sign, i.e. the determinant of the shooting Jacobian ``R_u`` (``t_s = det R_u /
det [R_u R_s; t]`` by Cramer's rule, the denominator of fixed sign along the branch),
where a real multiplier goes through +1. The fold is located by bisection along the
arclength on that sign and its value is the vertex of the parabola through the last
three points (1e-6 relative). Between two points the number of multipliers outside
the unit circle is compared; a change that is not a fold is a bifurcation, classified
on the unstable side by the multiplier that crossed (real negative: period doubling,
real positive: fold, a complex pair: torus) and located by bisection in the parameter
with a parameter-fixed Newton to 1e-6 relative. A step that fails even when short, as
a piece shrinks to nothing, a re-run leaves the fixed sequence, the start stops being a
downward crossing of the section (a maximum of y1 vanishing) or Newton fails, brackets a
change of the mode sequence (a stick phase appearing or vanishing, a grazing contact),
located by bisection in the parameter with the parameter-fixed Newton; past it a stable
orbit's simulated start is re-run (from the last orbit's start state) and the
continuation goes on on the new sequence, an unstable orbit (which a long run would
leave) is re-run over one period only and shot on the sequence that run follows.

Branch switching: at a located period doubling (a multiplier through -1) the period-1
chain is doubled and an arclength step, the parameter free, is taken from it along the
eigenvector of the Poincare map's Jacobian for the multiplier nearest -1 (a few step
lengths, both signs; R_s recomputed at every iterate, since at the branch point the
extended Jacobian is regular only through it). The doubled orbit has no component along
that direction, so the step cannot fall back on it; the orbit found is accepted when its
two halves differ (relative 1e-6), and that period-2 branch is continued both ways,
never across the bifurcation, until it ends: back at the period doubling (its halves
within 1e-3), at a sequence change or at the end of the range. Period-2 branches are
not switched again.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._grid import check_parameter, check_range
from ..errors import ParameterError
from ..models import LeadScrewModel, get_model
from ..params import UNITS, Drive
from ..simulation import check_options, default_ic
from ..simulation.flow import get_system
from ._shooting import Chain, Shooter, Solved
from .orbit import (
    DISTINCT,
    MAX_PERIOD_K,
    PeriodicOrbit,
    _check_k,
    check_orbit_model,
    orbit_from_run,
    validated,
)

__all__ = ["continuation", "ContinuationResult"]

#: relative resolution in the parameter of a located bifurcation
LOCATE_RTOL = 1e-6
#: fewest branch points over the range (the largest parameter advance per step is the range over this)
MIN_POINTS = 100
#: relative step in the parameter of the central difference of the residual
FD_REL = 1e-6
#: a secant of the residual needs the two parameter values this far apart (relative)
SECANT_MIN = 1e-7
#: the parameter is held once its Newton update is below this fraction of its advance over the step
PIN = 0.1
#: largest arclength step in units of the largest parameter advance
ARC_MAX = 16.0
#: smallest step (relative to the largest) before a failure is taken as a change of the sequence
H_MIN = 1e-3
#: Newton iterates of the arclength corrector (each at its own parameter value) at most
MAX_ARC_ITER = 10
#: the arclength Newton has converged when its update of s (scaled by the range) is below this
ARC_TOL = 1e-10
#: a period-2 branch followed back to its period doubling ends where its halves are this close
SPLIT_END = 1e-3
#: arclength steps (scaled units) from a period doubling along the period-2 direction tried in turn
SWITCH_STEPS = (1e-3, 3e-3, 3e-4)


@dataclass(frozen=True, eq=False)
class ContinuationResult:
    """Branches of periodic orbits over one parameter (from :func:`continuation`).

    Attributes
    ----------
    model : str
        Model name.
    drive : Drive
        The drive at the start of the branch.
    param : str
        The continued parameter.
    unit : str
        Its unit.
    values : ndarray, [unit of param]
        Parameter values of the points, branch by branch, each branch in arclength
        order (not monotone in the parameter where the branch passes a fold).
    branch : ndarray of int
        Branch of each point: 0 the branch of the start; a new one after a restart
        past a change of the mode sequence and for each period-2 branch switched to.
    period_s : ndarray, [s]
        Periods.
    amplitude_rad : ndarray, [rad]
        max |y1| on each orbit.
    poincare : tuple of tuple of float, [rad]
        y1 at y1' = 0 (both directions, one period) per point.
    multipliers : tuple of ndarray
        Nontrivial Floquet multipliers per point, largest modulus first.
    stable : ndarray of bool
        Whether each orbit is stable.
    sequence : tuple of tuple of str
        Mode sequence per point.
    period_k : ndarray of int
        Returns to the section per period.
    bifurcations : tuple of dict
        ``{"type": "period-doubling" | "fold" | "torus" | "sequence-change", "value": p,
        "multiplier": complex}``, located to 1e-6 relative, in increasing ``value``; a
        period doubling also has ``"period_s"`` (of the orbit there) and
        ``"branch_switched"`` (with ``"to_branch"``, the id of the period-2 branch, when
        True).
    success : bool
        True when the branch of the start reached the ends of the range (or ended at a
        sequence change past which nothing is left to continue).
    message : str
        How each walk ended (where: parameter value, residual, step).
    wall_s : float, [s]
        Wall time.
    log : bool
        Whether the steps were taken in log p.
    """

    model: str
    drive: Drive
    param: str
    unit: str
    values: NDArray
    branch: NDArray
    period_s: NDArray
    amplitude_rad: NDArray
    poincare: tuple
    multipliers: tuple
    stable: NDArray
    sequence: tuple
    period_k: NDArray
    bifurcations: tuple
    success: bool
    message: str
    wall_s: float
    log: bool = False

    def summary(self) -> dict[str, Any]:
        """The branch as plain data (``leadscrew continuation --json``).

        Returns
        -------
        dict
            ``{"param": P, "points": [{P: value, "period_s", "amplitude_rad", "poincare",
            "multipliers", "stable", "sequence"}, ...], "bifurcations": [{"type", "value",
            "multiplier": [re, im]}, ...]}``.
        """
        pts = []
        for i, v in enumerate(self.values):
            pts.append({self.param: float(v), "period_s": float(self.period_s[i]),
                        "amplitude_rad": float(self.amplitude_rad[i]),
                        "poincare": [float(p) for p in self.poincare[i]],
                        "multipliers": [[float(z.real), float(z.imag)] for z in self.multipliers[i]],
                        "stable": bool(self.stable[i]), "sequence": list(self.sequence[i])})
        bif = [{"type": b["type"], "value": float(b["value"]),
                "multiplier": [float(np.real(b["multiplier"])), float(np.imag(b["multiplier"]))]}
               for b in self.bifurcations]
        return {"param": self.param, "points": pts, "bifurcations": bif}

    def plot(self, ax: Any = None, *, brute: Any = None, title: str | None = None):
        """The branches (stable solid, unstable dashed) over brute-force Poincare points.

        Parameters
        ----------
        ax : array of two matplotlib Axes, optional
            Axes to draw into; a new figure when omitted.
        brute : BifurcationResult, optional
            A :func:`leadscrew.sweeps.bifurcation` of the same family, drawn underneath.
        title : str, optional
            Figure title.

        Returns
        -------
        PlotHandle
        """
        from ..plotting.orbits import plot_branch

        return plot_branch(self, ax=ax, brute=brute, title=title)


@dataclass
class _Point:
    """A converged branch point with its Shooter, scales and unit tangent."""

    s: float
    orbit: PeriodicOrbit
    solved: Solved
    shooter: Shooter
    sc: NDArray  # scales of (x0, tau, s): the orbit's largest deviation per state, the period, the range
    t: NDArray  # unit tangent in u / sc
    Rs: NDArray  # d residual / d s, the residual scaled by sc[:2n]
    sigma: float  # arclength coordinate (walk order)
    orient: float  # sign of det [R_u R_s; t] (scaled), the same along a branch
    back: list  # (s, Shooter) of the points before (for R_s)
    exact: bool = False  # R_s from the central difference

    @property
    def chain(self) -> Chain:
        return self.solved.chain

    def w(self) -> NDArray:
        return np.concatenate([self.chain.x0, self.chain.tau, [self.s]]) / self.sc


class _Branch:
    """The state of one continuation run."""

    def __init__(self, base: Drive, model_name: str, param: str, friction: str, mu_s: float | None,
                 axis: tuple, bounds: tuple[float, float]) -> None:
        self.base, self.model_name, self.param = base, model_name, param
        self.friction, self.mu_s_opt = friction, mu_s
        self.fwd, self.inv = axis
        #: the range in the parameter coordinate s (p, or log p)
        self.bounds = bounds
        self.span = bounds[1] - bounds[0]
        #: (value, orbit, branch id, arclength coordinate)
        self.points: list[tuple[float, PeriodicOrbit, int, float]] = []
        self.branch = self.last_id = 0
        self.bifurcations: list[dict] = []
        #: located period doublings to switch at: (bifurcation, solved chain on the unstable side, its s,
        #: returns per period)
        self.flips: list[tuple[dict, Solved, float, int]] = []

    def new_branch(self) -> None:
        self.last_id += 1
        self.branch = self.last_id

    def add(self, s: float, orbit: PeriodicOrbit, sigma: float) -> None:
        self.points.append((self.inv(s), orbit, self.branch, float(sigma)))

    def model(self, s: float) -> LeadScrewModel:
        return get_model(self.model_name, self.base.replace(**{self.param: self.inv(s)}))

    def shooter(self, model: LeadScrewModel) -> Shooter:
        mu_s = float(model.drive.mu_s) if self.mu_s_opt is None else float(self.mu_s_opt)
        return Shooter(get_system(model, self.friction, 1e-8, 1e-10), mu_s)

    def opts(self) -> dict:
        return {"friction": self.friction, "mu_s": self.mu_s_opt}

    def where(self, s: float) -> str:
        return f" at {self.param} = {self.inv(s):.9g}"

    def finish(self, s: float, shooter: Shooter, chain: Chain, scale: NDArray,
               k: int) -> tuple[PeriodicOrbit, Solved | None]:
        """Parameter-fixed Newton at ``s`` from ``chain``: the validated orbit and its solved chain."""
        model = shooter.sys.model
        solved, msg = shooter.solve(Chain(chain.modes, chain.rows, chain.x0.copy(), chain.tau.copy()), scale)
        if solved is not None and shooter.rate(solved.chain.modes[0], solved.chain.x0)[shooter.sec] >= 0:
            solved, msg = None, ("the start is no longer a downward crossing of the section y1' = 0 "
                                 "(the maximum of y1 there vanishes)")
        if solved is None:
            return PeriodicOrbit(model=model.name, drive=model.drive, state_names=model.state_names,
                                 success=False, message=f"{msg}{self.where(s)}"), None
        orbit = validated(model, shooter, solved, k, self.opts(), where=self.where(s))
        return orbit, solved if orbit.success else None

    def correct(self, s: float, guess: Chain, k: int, scale: NDArray) -> tuple[PeriodicOrbit, Solved | None]:
        """Parameter-fixed Newton at ``s`` from ``guess`` with its sequence."""
        return self.finish(s, self.shooter(self.model(s)), guess, scale, k)

    def restart(self, s: float, x0: NDArray, t_end: float,
                k_req: int | None) -> tuple[PeriodicOrbit, Solved | None, Shooter]:
        """Re-run the simulated start at ``s`` from ``x0`` and shoot on its sequence."""
        model = self.model(s)
        shooter = self.shooter(model)
        t, x, z, mode, switches, start_mode, status, message = shooter.simulate(x0, t_end)
        if status != 0:
            fail = PeriodicOrbit(model=model.name, drive=model.drive, state_names=model.state_names,
                                 success=False,
                                 message=f"the simulated start failed{self.where(s)}: {message}")
            return fail, None, shooter
        orbit = orbit_from_run(model, shooter, t, x, mode, switches, start_mode, k_req, self.opts(),
                               where=self.where(s))
        if not orbit.success:
            return orbit, None, shooter
        inv = np.argsort(model.state_order)
        scale = _scale_of(orbit.x0[inv], list(orbit.y[:, inv]))
        return (*self.finish(s, shooter, _chain_of(orbit, shooter, inv), scale, orbit.period_k), shooter)

    def rerun_one_period(self, s: float, prev: PeriodicOrbit, k: int) -> tuple[PeriodicOrbit, Solved | None,
                                                                                   Shooter]:
        """Shoot at ``s`` on the sequence one period of the hybrid driver from ``prev``'s start follows."""
        model = self.model(s)
        shooter = self.shooter(model)
        inv = np.argsort(model.state_order)
        x0 = prev.x0[inv]
        t, x, z, mode, switches, start_mode, status, message = shooter.simulate(x0, 1.5 * prev.period_s)
        idx = shooter.down_crossings(t, x, mode)
        idx = idx[t[idx] > 0.5 * prev.period_s / k]
        fail = PeriodicOrbit(model=model.name, drive=model.drive, state_names=model.state_names,
                             success=False,
                             message=f"one period of the hybrid driver from the last orbit{self.where(s)} "
                                     f"does not return to the section {k} time(s): {message}")
        if status != 0 or idx.size < k:
            return fail, None, shooter
        try:
            chain = shooter.chain_from_run(t, x, mode, switches, start_mode, 0, int(idx[k - 1]))
        except ValueError:
            return fail, None, shooter
        if len(chain.modes) < 2:
            return replace(fail, message=f"no mode switch left on the cycle{self.where(s)}"), None, shooter
        return (*self.finish(s, shooter, chain, _scale_of(x0, list(x)), k), shooter)


def _chain_of(orbit: PeriodicOrbit, shooter: Shooter, inv: NDArray) -> Chain:
    """The chain of a validated orbit (modes from its re-run)."""
    t, x, z, mode, switches, start_mode, status, message = shooter.simulate(orbit.x0[inv], orbit.period_s)
    modes = [start_mode] + [s[2] for s in switches]
    rows = [int(s[3]) for s in switches]
    return Chain(modes, rows, orbit.x0[inv].copy(), orbit.durations_s.copy())


def _scale_of(x0: NDArray, states: list[NDArray] | None = None) -> NDArray:
    """Per-state scale (stacked order) of a chain: its largest deviation at the switches, floored."""
    s = np.abs(x0) if states is None else np.abs(np.array(states)).max(axis=0)
    return np.maximum(s, 1e-9 * max(float(s.max()), 1e-300))


def _unstable_count(mult: NDArray) -> int:
    return int(np.sum(np.abs(mult) > 1.0))


def _kind(mult: NDArray) -> tuple[str, complex]:
    """The type of a stability change from the multipliers on its unstable side.

    The multiplier that crossed is the one outside the unit circle closest to it (the
    largest if none is outside): real negative, period doubling; real positive, fold; a
    complex pair, torus.
    """
    out = mult[np.abs(mult) > 1.0]
    z = complex(out[np.argmin(np.abs(out))] if out.size else mult[0])
    if abs(z.imag) > 1e-9 * max(abs(z), 1.0):
        return "torus", z
    return ("period-doubling" if z.real < 0 else "fold"), z


def _split(orbit: PeriodicOrbit) -> float:
    """How far the two halves of a period-2k orbit's Poincare values differ (relative; inf if odd)."""
    p = np.asarray(orbit.poincare, dtype=float)
    if p.size % 2:
        return float("inf")
    half = p.size // 2
    return float(np.max(np.abs(p[:half] - p[half:]), initial=0.0) / max(float(np.abs(p).max()), 1e-300))


# ---------------------------------------------------------------------- tangents and steps
def _param_derivative(br: _Branch, chain: Chain, s: float, scale: NDArray) -> NDArray:
    """d residual / d s by a central difference with Shooters at p (1 +- FD_REL)."""
    p = br.inv(s)
    s_plus, s_minus = br.fwd(p * (1 + FD_REL)), br.fwd(p * (1 - FD_REL))
    r_plus = br.shooter(br.model(s_plus)).residual(chain, scale, jacobian=False)[0]
    r_minus = br.shooter(br.model(s_minus)).residual(chain, scale, jacobian=False)[0]
    return (r_plus - r_minus) / (s_plus - s_minus)


def _point(br: _Branch, s: float, orbit: PeriodicOrbit, solved: Solved, shooter: Shooter,
           prev: _Point | None, sigma: float, direction: float = 1.0, *, exact: bool = False) -> _Point:
    """A branch point with its tangent, oriented like ``prev``'s, or with ``direction`` of s without one.

    R_s is the derivative at ``s`` of the quadratic through the residuals, at this
    point's chain, of the Shooters of this point and of the two before it (or the
    secant with the one before), where their parameter values are well apart (the
    closest pair at least a twentieth of the widest and SECANT_MIN relative apart);
    else, or when ``exact``, the central difference of :func:`_param_derivative`.
    """
    chain = solved.chain
    n2 = chain.x0.size
    samples = orbit.y[:, np.argsort(shooter.sys.model.state_order)]
    sc = np.concatenate([_scale_of(chain.x0, list(samples) + solved.states),
                         np.full(chain.tau.size, float(chain.tau.sum())), [br.span]])
    r, J, _ = shooter.residual(chain, sc[:n2])
    back = [(prev.s, prev.shooter)] + prev.back[:1] if prev is not None else []
    Rs = None
    if not exact:
        nodes = [(s, r)] + [(sb, sh.residual(chain, sc[:n2], jacobian=False)[0]) for sb, sh in back]
        Rs = _nodes_derivative(nodes, abs(br.fwd(br.inv(s) * (1 + SECANT_MIN)) - s))
    if Rs is None:
        Rs = _param_derivative(br, chain, s, sc[:n2])
    A = np.hstack([J * sc[None, :-1], (Rs * sc[-1])[:, None]])
    t = np.linalg.svd(A)[2][-1]
    orient = float(np.sign(np.linalg.det(np.vstack([A, t[None, :]]))))
    want = prev.orient if prev is not None and prev.t.size == t.size else orient * np.sign(t[-1] * direction)
    if orient != want:
        t, orient = -t, -orient
    return _Point(s, orbit, solved, shooter, sc, t, Rs, sigma, orient, back, exact)


def _heading(pt: _Point, d: float) -> _Point:
    """``pt`` with its tangent (and orientation) reversed for ``d`` = -1."""
    return pt if d > 0 else replace(pt, t=-pt.t, orient=-pt.orient)


def _refreshed(br: _Branch, pt: _Point) -> _Point:
    """``pt`` with R_s from the central difference and the tangent from it (same orientation)."""
    ref = replace(pt, back=[])
    new = _point(br, pt.s, pt.orbit, pt.solved, pt.shooter, ref, pt.sigma, exact=True)
    return replace(new, back=pt.back)


def _nodes_derivative(nodes: list[tuple[float, NDArray]], tol: float) -> NDArray | None:
    """d r / d s at the first node from the polynomial through the nodes (2 or 3); None if too close.

    A node whose residual is not finite (the chain cannot be integrated with that
    node's drive, e.g. an IDAS piece that fails there) ends the list at it.
    """
    bad = [i for i, (_, r) in enumerate(nodes) if not np.all(np.isfinite(r))]
    nodes = nodes[:bad[0]] if bad else nodes
    while len(nodes) >= 2:
        ss = np.array([q[0] for q in nodes])
        gaps = np.abs(ss[:, None] - ss[None, :])[np.triu_indices(len(nodes), 1)]
        if gaps.min() > max(tol, 0.05 * gaps.max()):
            break
        nodes = nodes[:-1]
    if len(nodes) < 2:
        return None
    (s0, r0), (s1, r1) = nodes[:2]
    if len(nodes) == 2:
        return (r0 - r1) / (s0 - s1)
    s2, r2 = nodes[2]
    return (r0 * (2 * s0 - s1 - s2) / ((s0 - s1) * (s0 - s2)) + r1 * (s0 - s2) / ((s1 - s0) * (s1 - s2))
            + r2 * (s0 - s1) / ((s2 - s0) * (s2 - s1)))


def _det_sign(shooter: Shooter, solved: Solved, sc: NDArray) -> float:
    """Sign of the determinant of the shooting Jacobian (scaled): it changes at a fold."""
    _, J, _ = shooter.residual(solved.chain, sc[:-1 - solved.chain.tau.size])
    return float(np.sign(np.linalg.det(J * sc[None, :-1])))


def _arc_step(br: _Branch, pt: _Point, h: float, k: int, *, pin_s: float | None = None, pin: float = PIN,
              fresh: bool = False) -> tuple[PeriodicOrbit, Solved | None, Shooter | None, float, int]:
    """The branch point at arclength ``h`` from ``pt`` along its tangent (pseudo-arclength Newton).

    Returns the orbit, its solved chain (None on failure), its Shooter, its parameter
    coordinate and the Newton iterates taken. With ``pin_s`` the parameter is held
    there (the end of the range) and only the parameter-fixed Newton runs. With
    ``fresh`` R_s is the central difference at every iterate instead of ``pt``'s (a
    chord): off a branch point along its new branch the Jacobian is regular only through
    the change of R_s.
    """
    chain0, sc, t = pt.chain, pt.sc, pt.t
    n2 = chain0.x0.size
    w_pred = pt.w() + h * t
    x0, tau, s = w_pred[:n2] * sc[:n2], w_pred[n2:-1] * sc[n2:-1], float(w_pred[-1] * sc[-1])
    if pin_s is not None:
        s = float(pin_s)
    fail = (PeriodicOrbit(model=br.model_name, drive=br.base, state_names=pt.orbit.state_names,
                          success=False,
                          message=f"the arclength Newton diverged (step {h:.3g}){br.where(s)}"),
            None, None, s, 0)
    Rw = pt.Rs * sc[-1]
    it = 0
    while it < MAX_ARC_ITER:
        it += 1
        if not np.all(tau > 0):
            return (replace(fail[0], message=f"a piece of the chain shrinks to nothing (step {h:.3g}): the "
                            f"sequence changes ahead{br.where(s)}"), *fail[1:])
        if not (np.all(np.isfinite(x0)) and np.isfinite(s)):
            return fail
        shooter = br.shooter(br.model(s))
        chain = Chain(chain0.modes, chain0.rows, x0, tau)
        if pin_s is not None:
            break
        r, J, _ = shooter.residual(chain, sc[:n2])
        if fresh:
            Rw = _param_derivative(br, chain, s, sc[:n2]) * sc[-1]
        w = np.concatenate([x0, tau, [s]]) / sc
        A = np.vstack([np.hstack([J * sc[None, :-1], Rw[:, None]]), t[None, :]])
        try:
            dw = np.linalg.solve(A, -np.concatenate([r, [t @ (w - w_pred)]]))
        except np.linalg.LinAlgError:
            return fail
        ds = dw[-1] * sc[-1]
        if it == 1 and abs(ds) <= pin * abs(s - pt.s):
            # the parameter is held at its prediction: a parameter-fixed Newton step with this Jacobian,
            # then the parameter-fixed Newton finishes
            try:
                du = -np.linalg.solve(J * sc[None, :-1], r) * sc[:-1]
            except np.linalg.LinAlgError:
                break
            if np.all(tau + du[n2:] > 0):
                chain = Chain(chain0.modes, chain0.rows, x0 + du[:n2], tau + du[n2:])
            break
        x0, tau = x0 + dw[:n2] * sc[:n2], tau + dw[n2:-1] * sc[n2:-1]
        if abs(dw[-1]) <= ARC_TOL and np.abs(dw).max() <= 1e3 * ARC_TOL:
            chain = Chain(chain0.modes, chain0.rows, x0, tau)
            break  # converged: the parameter is held here (off by ARC_TOL of the range at most)
        s += ds
    else:
        return fail
    orbit, solved = br.finish(s, shooter, chain, sc[:n2], k)
    iters = it + (solved.iterations if solved is not None else 0)
    return orbit, solved, shooter, s, iters


def _seed(pt: _Point) -> list[tuple[float, Chain]]:
    """History for the secant predictor of a parameter-fixed bisection: ``pt`` and a point on its tangent."""
    c = pt.chain
    n2 = c.x0.size
    ts = pt.t[-1]
    if abs(ts) < 1e-12:
        return [(pt.s, c)]
    d = 1e-3 * pt.sc[-1]
    du = -d * pt.t[:-1] * pt.sc[:-1] / (ts * pt.sc[-1])
    back = Chain(c.modes, c.rows, c.x0 + du[:n2], c.tau + du[n2:])
    return [(pt.s - d, back), (pt.s, c)] if np.all(back.tau > 0) else [(pt.s, c)]


def _predict(history: list[tuple[float, Chain]], s_new: float) -> Chain:
    """Secant predictor of the chain at ``s_new`` from the last two points (same sequence)."""
    s1, c1 = history[-1]
    if len(history) < 2 or len(history[-2][1].tau) != len(c1.tau):
        return c1
    s0, c0 = history[-2]
    w = (s_new - s1) / (s1 - s0)
    tau = c1.tau + w * (c1.tau - c0.tau)
    if np.any(tau <= 0):
        return c1
    return Chain(c1.modes, c1.rows, c1.x0 + w * (c1.x0 - c0.x0), tau)


# ---------------------------------------------------------------------- location
def _bisect_failure(br: _Branch, pt: _Point, s_bad: float, k: int, d_sigma: float):
    """Bracket the last good value before a failed step to LOCATE_RTOL (parameter-fixed Newton).

    Returns ``(a, b, failed orbit, last good orbit)``; the good bisection points join the branch.
    """
    hist = _seed(pt)
    s_ok, last, good = pt.s, None, pt.orbit
    scale = pt.sc[:pt.chain.x0.size]
    while abs(br.inv(s_bad) - br.inv(s_ok)) > LOCATE_RTOL * abs(br.inv(s_ok)):
        mid = 0.5 * (s_ok + s_bad)
        orbit, solved = br.correct(mid, _predict(hist, mid), k, scale)
        if solved is None:
            s_bad, last = mid, orbit
        else:
            hist = (hist + [(mid, solved.chain)])[-2:]
            s_ok, good = mid, orbit
            br.add(mid, orbit, pt.sigma + d_sigma * abs(mid - pt.s) / (br.span * max(abs(pt.t[-1]), 1e-12)))
    if last is None:
        last, _ = br.correct(s_bad, _predict(hist, s_bad), k, scale)
    return s_ok, s_bad, last, good


def _locate(br: _Branch, pt: _Point, new: _Point, k: int) -> tuple[dict, tuple | None] | None:
    """Bisection in the parameter on the count of multipliers outside the unit circle.

    Returns the bifurcation and, for a period doubling, ``(solved on the unstable side, its s)``.
    The multiplier reported is the one that crossed, on the unstable end of the final bracket
    (1e-6 relative wide): there its modulus is 1 to about that accuracy.
    """
    hist = _seed(pt)
    s_a, s_b = pt.s, new.s
    n_a = _unstable_count(pt.orbit.multipliers)
    at_a, at_b = (pt.orbit, pt.solved), (new.orbit, new.solved)
    scale = pt.sc[:pt.chain.x0.size]
    while abs(br.inv(s_b) - br.inv(s_a)) > LOCATE_RTOL * abs(br.inv(s_a)):
        mid = 0.5 * (s_a + s_b)
        orbit, solved = br.correct(mid, _predict(hist, mid), k, scale)
        if solved is None:
            return None
        if _unstable_count(orbit.multipliers) == n_a:
            s_a, at_a, hist = mid, (orbit, solved), (hist + [(mid, solved.chain)])[-2:]
        else:
            s_b, at_b = mid, (orbit, solved)
    b_unstable = _unstable_count(at_b[0].multipliers) > n_a
    (orbit_u, solved_u), s_u = (at_b, s_b) if b_unstable else (at_a, s_a)
    kind, z = _kind(orbit_u.multipliers)
    bif = {"type": kind, "value": 0.5 * (br.inv(s_a) + br.inv(s_b)), "multiplier": z}
    if kind != "period-doubling":
        return bif, None
    bif["period_s"] = float(orbit_u.period_s)
    return bif, (solved_u, s_u)


def _locate_fold(br: _Branch, pt: _Point, h: float, k: int, d_sigma: float) -> dict:
    """The fold between ``pt`` and the point at arclength ``h``: bisection along the arclength on the
    sign of det R_u, the fold value the vertex of the parabola through the last three points. The
    point closest to the fold joins the branch."""
    sign_a = _det_sign(pt.shooter, pt.solved, pt.sc)
    tried: list[tuple[float, float, PeriodicOrbit]] = [(0.0, pt.s, pt.orbit)]  # (arclength, s, orbit)
    lo, hi, orbit_hi = 0.0, h, None
    vertex = None
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        orbit, solved, shooter, s, _ = _arc_step(br, pt, mid, k, pin=0.0)
        if solved is None:
            break
        sigma = float(pt.t @ (np.concatenate([solved.chain.x0, solved.chain.tau, [s]]) / pt.sc - pt.w()))
        tried.append((sigma, s, orbit))
        if _det_sign(shooter, solved, pt.sc) == sign_a:
            lo = mid
        else:
            hi, orbit_hi = mid, orbit
        near = sorted(tried[1:], key=lambda q: abs(q[0] - 0.5 * (lo + hi)))[:3]
        if len(near) == 3:
            sg, ss = np.array([q[0] for q in near]), np.array([q[1] for q in near])
            c2, c1, c0 = np.polyfit(sg - sg.mean(), ss, 2)
            if c2 != 0:
                vertex = c0 - c1 ** 2 / (4 * c2)
                best = ss[np.argmax(ss * np.sign(-c2))]
                if abs(br.inv(vertex) - br.inv(best)) <= 0.1 * LOCATE_RTOL * abs(br.inv(vertex)) and \
                        hi - lo <= 1e-4 * h:
                    break
    closest = [q for q in tried if q[2] is orbit_hi] or tried[-1:]
    mult = closest[0][2].multipliers
    real = mult[(np.abs(mult.imag) < 1e-9) & (mult.real > 0)]
    z = complex(real[np.argmin(np.abs(real - 1))]) if real.size else complex(mult[0])
    sigma, extreme, orbit = max(tried, key=lambda q: q[1] * np.sign(pt.t[-1]))
    if orbit is not pt.orbit:
        br.add(extreme, orbit, pt.sigma + d_sigma * sigma)
    value = br.inv(vertex if vertex is not None else extreme)
    return {"type": "fold", "value": float(value), "multiplier": z}


# ---------------------------------------------------------------------- walks
def _walk(br: _Branch, pt: _Point, d_sigma: float, h_max: float, budget: list, t_end: float,
          model: LeadScrewModel, *, origin: _Point | None = None) -> tuple[bool, str]:
    """Continue from ``pt`` along its tangent until the branch leaves the range or ends; how it ended.

    ``h_max`` is the largest parameter advance per step in scaled units (1 / min_points).
    On a switched (period-2) branch (``origin``: the doubled orbit at its period
    doubling) a point whose halves have merged is refused, a step is at most half the
    distance to ``origin`` (never across it, onto the same orbit shifted by a period),
    and the walk ends where the halves are within SPLIT_END (back at the period doubling).
    """
    param, inv = br.param, br.inv
    s_lo, s_hi = br.bounds
    k = pt.orbit.period_k
    h = _first_step(pt, h_max)
    restarts = 0
    end_failed = False  # the parameter-fixed Newton found no orbit at the end of the range
    switched = origin is not None

    def near_origin() -> bool:  # still on the sequence of the doubled orbit
        return origin is not None and origin.t.size == pt.t.size
    while budget[0] > 0:
        ts = float(pt.t[-1])
        s_end = s_hi if ts > 0 else s_lo
        if abs(pt.s - s_end) <= 1e-12 * br.span:
            return True, f"reached {param} = {inv(s_end):.6g}"
        h = min(h, ARC_MAX * h_max, h_max / abs(ts) if ts else np.inf)
        if near_origin():
            h = min(h, 0.5 * float(np.linalg.norm(pt.w() - origin.w() * origin.sc / pt.sc)))
        pin_s = None
        if ts and (pt.s + h * ts * br.span - s_end) * np.sign(ts) >= 0:
            to_end = (s_end - pt.s) / (ts * br.span)
            h, pin_s = (0.5 * to_end, None) if end_failed else (to_end, s_end)
        orbit, solved, shooter, s, iters = _arc_step(br, pt, h, k, pin_s=pin_s)
        if solved is not None and switched and _split(orbit) <= DISTINCT:
            solved = None  # fell onto the doubled period-1 orbit
        if solved is None:
            if pin_s is not None:  # no orbit at the end of the range: approach it by halves
                end_failed = True
                continue
            if not pt.exact and not any(w in orbit.message for w in ("admissible", "downward", "shrinks")):
                pt = _refreshed(br, pt)  # Newton failed, not the sequence: first a tangent from an exact R_s
                continue
            if h > H_MIN * h_max:
                h /= 2
                continue
            # the sequence changes (or Newton fails) between s and the step: locate, then continue past it
            s_bad = pt.s + h * ts * br.span if ts else s
            s_a, s_b, last, prev = _bisect_failure(br, pt, s_bad, k, d_sigma)
            j = int(np.argmin(prev.durations_s))
            lead = complex(prev.multipliers[0]) if prev.multipliers.size else 0j
            bif = {"type": "sequence-change", "value": inv(s_a), "multiplier": lead,
                   "from": list(prev.sequence), "reason": last.message,
                   "shortest_piece": (prev.sequence[j], float(prev.durations_s[j]))}
            br.bifurcations.append(bif)
            if restarts >= 20:
                return False, f"too many sequence changes; last at {param} = {inv(s_a):.9g}: {last.message}"
            restarts += 1
            s_next = s_b + np.sign(s_bad - pt.s) * 1e-3 * h_max * br.span
            if (s_next - s_lo) * (s_next - s_hi) > 0:
                return True, f"reached {param} = {inv(s_end):.6g} (sequence change at {inv(s_a):.9g})"
            if prev.stable:
                x_start = prev.x0[np.argsort(model.state_order)]
                orbit_r, solved_r, shooter_r = br.restart(s_next, x_start, t_end, None)
            else:  # a long run would leave an unstable orbit: one period of it only
                orbit_r, solved_r, shooter_r = br.rerun_one_period(s_next, prev, k)
            if solved_r is None:
                return False, (f"the branch ends at {param} = {inv(s_a):.9g} (step {h:.3g}): {last.message}; "
                               f"past it at {inv(s_next):.9g}: {orbit_r.message}")
            bif["to"], bif["from_branch"] = list(orbit_r.sequence), br.branch
            br.new_branch()
            bif["to_branch"] = br.branch
            pt = _point(br, s_next, orbit_r, solved_r, shooter_r, None, 0.0, np.sign(s_bad - pt.s))
            k = orbit_r.period_k
            br.add(pt.s, pt.orbit, 0.0)
            budget[0] -= 1
            h, end_failed = _first_step(pt, h_max), False
            continue
        new = _point(br, s, orbit, solved, shooter, pt, pt.sigma + d_sigma * float(np.linalg.norm(
            np.concatenate([solved.chain.x0, solved.chain.tau, [s]]) / pt.sc - pt.w())))
        if new.t[-1] * ts < 0:  # the tangent's s-component changed sign: a fold
            br.bifurcations.append(_locate_fold(br, pt, h, k, d_sigma))
        elif _unstable_count(pt.orbit.multipliers) != _unstable_count(orbit.multipliers):
            found = _locate(br, pt, new, k)
            if found is not None:
                br.bifurcations.append(found[0])
                if found[1] is not None and not switched and 2 * k <= MAX_PERIOD_K:
                    br.flips.append((found[0], found[1][0], found[1][1], k))
        br.add(new.s, orbit, new.sigma)
        budget[0] -= 1
        pt, prev_orbit = new, pt.orbit
        if near_origin() and _split(orbit) < min(SPLIT_END, _split(prev_orbit)):
            return True, f"the period-{k} branch ends at its period doubling near {param} = {inv(s):.9g}"
        if iters <= 4:
            h *= 1.5
    return False, f"max_points reached at {param} = {inv(pt.s):.9g}"


def _first_step(pt: _Point, h_max: float) -> float:
    """A walk's first step: a quarter of the largest parameter advance along ``pt``'s tangent."""
    return h_max / 4 / max(abs(float(pt.t[-1])), 1 / ARC_MAX)


def _doubled(chain: Chain, x0: NDArray) -> Chain:
    """The chain run twice from ``x0``; its last piece and the first (one segment, cut) merge."""
    tau = chain.tau
    return Chain(list(chain.modes) + list(chain.modes[1:]), list(chain.rows) * 2, x0,
                 np.concatenate([tau[:-1], [tau[-1] + tau[0]], tau[1:]]))


def _switch(br: _Branch, solved: Solved, s_u: float, k: int) -> tuple[_Point | None, _Point | str]:
    """A point on the period-2k branch born at a period doubling and the doubled orbit there, or None
    and why not.

    The period-k chain at the bifurcation (``solved``, at ``s_u``) is doubled (a solution
    of the period-2k system there too, where its shooting Jacobian is singular). The
    direction of the new branch: the start state along the eigenvector of the Poincare
    map's Jacobian for the multiplier nearest -1 (zero on the section coordinate y1'),
    the durations from the shooting Jacobian (least squares), the parameter not at all.
    An arclength step along it (the parameter free, Newton on the shooting residual
    plus ``t . (u - u_pred) = 0``) cannot fall back on the doubled orbit, whose
    component along ``t`` is zero; a few step lengths and both signs are tried.
    """
    chain1 = solved.chain
    shooter = br.shooter(br.model(s_u))
    lam, vec = np.linalg.eig(solved.poincare_jacobian)
    e = np.zeros(chain1.x0.size)
    e[shooter.keep] = np.real(vec[:, int(np.argmin(np.abs(lam + 1)))])
    chain2 = _doubled(chain1, chain1.x0.copy())
    scale = _scale_of(chain1.x0, solved.states)
    orbit2, solved2 = br.finish(s_u, shooter, chain2, scale, 2 * k)
    if solved2 is None:
        return None, f"the doubled period-{k} orbit does not solve{br.where(s_u)}: {orbit2.message}"
    pt = _point(br, s_u, orbit2, solved2, shooter, None, 0.0)
    n2 = e.size
    _, J, _ = shooter.residual(solved2.chain, pt.sc[:n2])
    Jw = J * pt.sc[None, :-1]
    dx = e / pt.sc[:n2]
    dtau = np.linalg.lstsq(Jw[:, n2:], -Jw[:, :n2] @ dx, rcond=None)[0]
    t = np.concatenate([dx, dtau, [0.0]])
    pt = replace(pt, t=t / np.linalg.norm(t))
    for h in SWITCH_STEPS:
        for sign in (1.0, -1.0):
            orbit, solved_h, shooter_h, s, _ = _arc_step(br, pt, sign * h, 2 * k, pin=0.0, fresh=True)
            if solved_h is not None and _split(orbit) > DISTINCT:
                return _point(br, s, orbit, solved_h, shooter_h, None, 0.0), pt
    return None, (f"no period-{2 * k} orbit distinct from the doubled period-{k} one found by arclength "
                  f"steps of {', '.join(f'{h:g}' for h in SWITCH_STEPS)} from the period "
                  f"doubling{br.where(s_u)}")


def continuation(model: LeadScrewModel, param: str, lo: float, hi: float, *, log: bool = False,
                 max_points: int = 400, min_points: int = MIN_POINTS, t_end: float = 1.0,
                 ic: dict[str, float] | None = None, period_k: int | None = None, friction: str = "book",
                 mu_s: float | None = None, switch_branches: bool = True) -> ContinuationResult:
    """Follow the stick-slip orbit a run at ``lo`` ends on, over ``param`` from ``lo`` to ``hi``.

    Pseudo-arclength continuation with a tangent predictor and adaptive step (the
    parameter's advance at most the range over ``min_points``, the step halved on a
    failed correction, grown after easy ones), through folds. Folds, period doubling
    and torus bifurcations (a multiplier through +1, -1, a complex pair through the
    unit circle) and changes of the mode sequence are located to 1e-6 relative; past
    a sequence change the new sequence is continued. At a period doubling the period-2
    branch is found and continued too (``switch_branches``). The start is the orbit of
    :func:`leadscrew.orbits.periodic_orbit` at ``lo`` (or at the first of a few values
    above it whose start settles on a cycle), continued both ways.

    Parameters
    ----------
    model : LeadScrewModel
        Model with a single drive (T0 = F0 = 0; constant friction or mu(v)); ``param`` is replaced.
    param : str
        The continued parameter, one that enters the model.
    lo, hi : float, [unit of param]
        Range (``lo < hi``; ``lo > 0`` with ``log``).
    log : bool
        Continue in log ``param``.
    max_points : int
        Branch points at most (all branches).
    min_points : int
        The largest parameter advance per step is the range over this.
    t_end : float, [s]
        Duration of each simulated start.
    ic : dict of str to float, optional
        Initial deviations of the first start; default the chapter's.
    period_k : int, optional
        Period of the orbit to follow (1 .. 8), detected when omitted.
    friction : {"book", "exact"}
        Sliding direction of the friction law.
    mu_s : float, [-], optional
        Static friction coefficient (the stick limit), default the drive's ``mu_s``
        (which is ``mu`` unless given).
    switch_branches : bool
        At each period doubling of the start's branches, switch to the period-2
        branch and continue it.

    Returns
    -------
    ContinuationResult
        Points branch by branch in arclength order.

    Raises
    ------
    ParameterError
        For a parameter that does not enter the model, an invalid range (a value of the
        parameter the drive refuses included), period_k outside 1 .. 8, and drives with
        T0 or F0 nonzero.
    """
    start_wall = time.perf_counter()
    check_parameter(model, param)
    lo, hi = check_range(param, lo, hi, log=log, label="range")
    for v in (lo, hi):  # the drive's own rules (positivity, ...)
        try:
            model.drive.replace(**{param: v})
        except ParameterError as exc:
            raise ParameterError("range", f"{param} = {v:g} is outside its validity: {exc.rule}") from None
    check_orbit_model(model, friction=friction, mu_s=mu_s)
    k_req = _check_k(period_k)
    if not (isinstance(max_points, (int, np.integer)) and max_points >= 2):
        raise ParameterError("max_points", f"must be a whole number of at least 2, got {max_points!r}")
    ic = default_ic(model) if ic is None else ic
    check_options(model, t_end=t_end, ic=ic, friction=friction, mu_s=mu_s)
    fwd = (lambda p: float(np.log(p))) if log else (lambda p: float(p))
    inv = (lambda s: float(np.exp(s))) if log else (lambda s: float(s))
    s_lo, s_hi = fwd(lo), fwd(hi)
    br = _Branch(model.drive, model.name, param, friction, mu_s, (fwd, inv), (s_lo, s_hi))
    h_max = 1.0 / max(min_points, 1)
    x_ic = np.zeros(2 * model.dof)
    for name, value in ic.items():
        x_ic[model.state_order[model.state_names.index(name)]] = float(value)

    # ---- the start: the first of a few values from lo whose simulated start settles on a cycle
    start, tried = None, []
    for s_try in np.linspace(s_lo, s_hi, 9):
        orbit, solved, shooter = br.restart(float(s_try), x_ic, t_end, k_req)
        if solved is not None:
            start = _point(br, float(s_try), orbit, solved, shooter, None, 0.0)
            break
        tried.append(orbit.message)
    if start is None:
        return _result(br, model, False, f"no stick-slip orbit to start from: {tried[0]}", start_wall, log)
    br.add(start.s, start.orbit, 0.0)
    budget = [max_points - 1]
    messages, done = [], []
    for d in (1.0, -1.0):
        br.branch = 0  # both directions continue the start's branch
        ok, msg = _walk(br, _heading(start, d), d, h_max, budget, t_end, model)
        done.append(ok)
        messages.append(msg)
    if switch_branches:
        for bif, solved, s_u, k in br.flips:
            if budget[0] <= 0:
                break
            pt, origin = _switch(br, solved, s_u, k)
            bif["branch_switched"] = pt is not None
            if pt is None:
                messages.append(origin)
                continue
            br.new_branch()
            bif["to_branch"] = br.branch
            br.add(pt.s, pt.orbit, 0.0)
            budget[0] -= 1
            for d in (1.0, -1.0):
                br.branch = bif["to_branch"]
                ok, msg = _walk(br, _heading(pt, d), d, h_max, budget, t_end, model, origin=origin)
                messages.append(f"period-{pt.orbit.period_k} branch from {inv(s_u):.9g}: {msg}")
    return _result(br, model, all(done), "; ".join(messages), start_wall, log)


def _result(br: _Branch, model: LeadScrewModel, success: bool, message: str, start: float,
            log: bool) -> ContinuationResult:
    pts = sorted(br.points, key=lambda q: (q[2], q[3]))
    orbits = [q[1] for q in pts]
    return ContinuationResult(
        model=model.name, drive=model.drive, param=br.param, unit=UNITS[br.param],
        values=np.array([q[0] for q in pts]), branch=np.array([q[2] for q in pts], dtype=int),
        period_s=np.array([o.period_s for o in orbits]),
        amplitude_rad=np.array([o.amplitude_rad for o in orbits]),
        poincare=tuple(tuple(o.poincare) for o in orbits), multipliers=tuple(o.multipliers for o in orbits),
        stable=np.array([o.stable for o in orbits], dtype=bool), sequence=tuple(o.sequence for o in orbits),
        period_k=np.array([o.period_k for o in orbits], dtype=int),
        bifurcations=tuple(sorted(br.bifurcations, key=lambda b: b["value"])), success=bool(success),
        message=message, wall_s=time.perf_counter() - start, log=log,
    )
