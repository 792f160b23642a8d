"""Continuation of periodic orbits in one drive parameter, with their bifurcations located.

Natural-parameter continuation (not pseudo-arclength): the parameter is stepped from
LO to HI (in log p on a log range) with an adaptive step, the orbit at the new value is
predicted by secant extrapolation of the last two (start state and piece durations)
and corrected by the shooting Newton of :mod:`._shooting` with the mode sequence
fixed; each point is checked by a re-run of the hybrid driver. Between two accepted
points the number of multipliers outside the unit circle is compared; a change is a
bifurcation, classified on the unstable side by the multiplier that crossed (real
negative: period doubling, real positive: fold, a complex pair: torus) and located by
bisection to 1e-6 relative in the parameter. A point whose re-run does not follow the
fixed sequence, or where Newton fails, brackets a change of the mode sequence (a stick
phase appearing or vanishing, a grazing contact): it is located the same way, then
the simulated start is re-run at the first value past it (from the last orbit's start
state) and the continuation goes on on the new sequence. A fold turns the branch back:
natural-parameter continuation cannot follow it and ends there (its multiplier
approaches +1 as the step shrinks).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._grid import check_parameter, check_range
from ..errors import ParameterError
from ..models import LeadScrewModel, get_model
from ..params import UNITS, Drive
from ..simulation import check_options, default_ic
from ..simulation.flow import get_system
from ._shooting import Chain, Shooter
from .orbit import (
    PeriodicOrbit,
    _check_k,
    check_orbit_model,
    orbit_from_run,
    validated,
)

__all__ = ["continuation", "ContinuationResult"]

#: relative resolution in the parameter of a located bifurcation
LOCATE_RTOL = 1e-6
#: a failed correction next to a multiplier this close to +1 is a fold (the branch turns back)
FOLD_NEAR = 0.02
#: a piece shorter than this fraction of the period where the correction fails: the sequence changes there
GRAZE_FRACTION = 1e-3
#: folds turned (the branch followed back) per direction at most
MAX_TURNS = 2
#: fewest branch points over the range (the largest step is the range over this)
MIN_POINTS = 100


@dataclass(frozen=True, eq=False)
class ContinuationResult:
    """A branch of periodic orbits over one parameter (from :func:`continuation`).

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
        Parameter values of the points, increasing within each branch.
    branch : ndarray of int
        Branch of each point: a new one after a fold is turned (the other side, followed
        back) and after a restart past a change of the mode sequence.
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
        "multiplier": complex}``, located to 1e-6 relative.
    success : bool
        True when the branch reached the end of the range.
    message : str
        How the branch ended (where: parameter value, residual, step).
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
        """The branch (stable solid, unstable dashed) over brute-force Poincare points.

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


class _Branch:
    """The state of one continuation run."""

    def __init__(self, base: Drive, model_name: str, param: str, friction: str, mu_s: float | None) -> None:
        self.base, self.model_name, self.param = base, model_name, param
        self.friction, self.mu_s_opt = friction, mu_s
        #: (value, orbit, chain, branch id): a new id after a turned fold or a restart
        self.points: list[tuple[float, PeriodicOrbit, Chain, int]] = []
        self.branch = self.last_id = 0
        self.bifurcations: list[dict] = []

    def new_branch(self) -> None:
        self.last_id += 1
        self.branch = self.last_id

    def add(self, value: float, orbit: PeriodicOrbit, chain: Chain) -> None:
        self.points.append((float(value), orbit, chain, self.branch))

    def current(self) -> list:
        return [q for q in self.points if q[3] == self.branch]

    def model(self, p: float) -> LeadScrewModel:
        return get_model(self.model_name, self.base.replace(**{self.param: float(p)}))

    def shooter(self, model: LeadScrewModel) -> Shooter:
        mu_s = float(model.drive.mu) if self.mu_s_opt is None else float(self.mu_s_opt)
        return Shooter(get_system(model, self.friction, 1e-8, 1e-10), mu_s)

    def opts(self, model: LeadScrewModel) -> dict:
        return {"friction": self.friction, "mu_s": self.mu_s_opt}

    def correct(self, p: float, guess: Chain, k: int) -> tuple[PeriodicOrbit, Chain | None]:
        """Newton at ``p`` from ``guess`` with its sequence; the validated orbit and its chain."""
        model = self.model(p)
        shooter = self.shooter(model)
        where = f" at {self.param} = {p:.9g}"
        scale = np.maximum(np.abs(guess.x0), 1e-300)
        if self.points:
            scale = np.maximum(scale, np.abs(self.points[-1][1].y).max(axis=0)[np.argsort(model.state_order)])
        solved, msg = shooter.solve(Chain(guess.modes, guess.rows, guess.x0.copy(), guess.tau.copy()), scale)
        if solved is None:
            return PeriodicOrbit(model=model.name, drive=model.drive, state_names=model.state_names,
                                 success=False, message=f"{msg}{where}"), None
        orbit = validated(model, shooter, solved, k, self.opts(model), where=where)
        return orbit, solved.chain if orbit.success else None

    def restart(self, p: float, x0: NDArray, t_end: float,
                k_req: int | None) -> tuple[PeriodicOrbit, Chain | None]:
        """Re-run the simulated start at ``p`` from ``x0`` and shoot on its sequence."""
        model = self.model(p)
        shooter = self.shooter(model)
        t, x, z, mode, switches, start_mode, status, message = shooter.simulate(x0, t_end)
        where = f" at {self.param} = {p:.9g}"
        if status != 0:
            return PeriodicOrbit(model=model.name, drive=model.drive, state_names=model.state_names,
                                 success=False, message=f"the simulated start failed{where}: {message}"), None
        orbit = orbit_from_run(model, shooter, t, x, mode, switches, start_mode, k_req, self.opts(model),
                               where=where)
        if not orbit.success:
            return orbit, None
        inv = np.argsort(model.state_order)
        chain = _chain_of(orbit, shooter, inv)
        return orbit, chain


def _chain_of(orbit: PeriodicOrbit, shooter: Shooter, inv: NDArray) -> Chain:
    """The chain of a validated orbit (modes from its re-run)."""
    t, x, z, mode, switches, start_mode, status, message = shooter.simulate(orbit.x0[inv], orbit.period_s)
    modes = [start_mode] + [s[2] for s in switches]
    rows = [int(s[3]) for s in switches]
    return Chain(modes, rows, orbit.x0[inv].copy(), orbit.durations_s.copy())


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


def continuation(model: LeadScrewModel, param: str, lo: float, hi: float, *, log: bool = False,
                 max_points: int = 400, min_points: int = MIN_POINTS, t_end: float = 1.0,
                 ic: dict[str, float] | None = None, period_k: int | None = None, friction: str = "book",
                 mu_s: float | None = None) -> ContinuationResult:
    """Follow the stick-slip orbit a run at ``lo`` ends on, over ``param`` from ``lo`` to ``hi``.

    Natural-parameter continuation with secant predictor and adaptive step (at most the
    range over ``min_points``, halved on a failed correction, grown after easy ones);
    period doubling, fold and torus bifurcations (a multiplier through -1, +1, a complex
    pair through the unit circle) and changes of the mode sequence are located by
    bisection to 1e-6 relative; after a sequence change the simulated start is re-run
    past it and the new sequence continued. The start is the orbit of
    :func:`leadscrew.orbits.periodic_orbit` at ``lo`` (or at the first of a few values
    above it whose start settles on a cycle).

    Parameters
    ----------
    model : LeadScrewModel
        Model with a single drive (constant friction, T0 = F0 = 0); ``param`` is replaced.
    param : str
        The continued parameter, one that enters the model.
    lo, hi : float, [unit of param]
        Range (``lo < hi``; ``lo > 0`` with ``log``).
    log : bool
        Step in log ``param``.
    max_points : int
        Branch points at most.
    min_points : int
        The largest step is the range over this.
    t_end : float, [s]
        Duration of each simulated start.
    ic : dict of str to float, optional
        Initial deviations of the first start; default the chapter's.
    period_k : int, optional
        Period of the orbit to follow (1 .. 8), detected when omitted.
    friction : {"book", "exact"}
        Sliding direction of the friction law.
    mu_s : float, [-], optional
        Static friction coefficient, default ``mu``.

    Returns
    -------
    ContinuationResult

    Raises
    ------
    ParameterError
        For a parameter that does not enter the model, an invalid range (a value of the
        parameter the drive refuses included), period_k outside 1 .. 8, and drives whose
        modes are not affine.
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
    br = _Branch(model.drive, model.name, param, friction, mu_s)
    fwd = (lambda p: np.log(p)) if log else (lambda p: p)
    inv = (lambda s: float(np.exp(s))) if log else (lambda s: float(s))
    s_lo, s_hi = fwd(lo), fwd(hi)
    span = s_hi - s_lo
    h_max = span / max(min_points, 1)
    x_ic = np.zeros(2 * model.dof)
    for name, value in ic.items():
        x_ic[model.state_order[model.state_names.index(name)]] = float(value)

    # ---- the start: the first of a few values from lo whose simulated start settles on a cycle
    orbit, chain, s = None, None, s_lo
    tried = []
    for s_try in np.linspace(s_lo, s_hi, 9):
        orbit, chain = br.restart(inv(s_try), x_ic, t_end, k_req)
        if chain is not None:
            s = float(s_try)
            break
        tried.append(orbit.message)
    if chain is None:
        return _result(br, model, False, f"no stick-slip orbit to start from: {tried[0]}", start_wall, log)
    br.add(inv(s), orbit, chain)
    budget = [max_points - 1]
    messages, done = [], []
    for direction, s_end in ((1.0, s_hi), (-1.0, s_lo)):
        if abs(s_end - s) <= 1e-12 * abs(span):
            done.append(True)
            continue
        br.branch = 0  # both directions continue the start's branch
        ok, msg = _walk(br, s, chain, orbit, direction, (s_lo, s_hi), h_max, budget, t_end, (fwd, inv), model)
        done.append(ok)
        messages.append(msg)
    return _result(br, model, all(done), "; ".join(messages), start_wall, log)


def _walk(br: _Branch, s: float, chain: Chain, orbit: PeriodicOrbit, d: float, bounds: tuple[float, float],
          h_max: float, budget: list, t_end: float, axis, model: LeadScrewModel) -> tuple[bool, str]:
    """Continue from ``s`` in direction ``d`` to the end of ``bounds``; whether it got there, and how.

    At a fold the branch is turned (:func:`_turn`) and followed back, unstable, until it
    ends; it is not restarted from a simulation after that (a run would leave it).
    """
    fwd, inv = axis
    param = br.param
    k = orbit.period_k
    h = h_max / 4
    history: list[tuple[float, Chain]] = [(s, chain)]
    last_orbit = orbit
    restarts, turns = 0, 0
    s_end = bounds[1] if d > 0 else bounds[0]
    while budget[0] > 0:
        if d * (s_end - s) <= 1e-12 * h_max:
            return True, f"reached {param} = {inv(s_end):.6g}"
        s_new = s + d * h
        if d * (s_new - s_end) > 0:
            s_new = s_end
        guess = _predict(history, s_new)
        orbit_new, chain_new = br.correct(inv(s_new), guess, k)
        if chain_new is None:
            if h > h_max * 1e-3:
                h /= 4
                continue
            # the sequence changes (or Newton fails) between s and s_new: locate, then restart past it
            s_a, s_b, last = _bisect_failure(br, history, s, s_new, k, inv)
            prev = min(br.current(), key=lambda q: abs(q[0] - inv(s_a)))[1]
            j = int(np.argmin(prev.durations_s))
            lead = complex(prev.multipliers[0]) if prev.multipliers.size else 0j
            # a multiplier at +1 with every piece of finite length: the branch turns back (a fold)
            # a piece shrinking to nothing: a stick phase vanishes or a contact grazes (the sequence changes)
            fold = abs(lead - 1) < FOLD_NEAR and prev.durations_s[j] > GRAZE_FRACTION * prev.period_s
            kind = "fold" if fold else "sequence-change"
            br.bifurcations.append({"type": kind, "value": inv(s_a), "multiplier": lead,
                                    "from": list(prev.sequence), "reason": last.message,
                                    "shortest_piece": (prev.sequence[j], float(prev.durations_s[j]))})
            if kind == "fold" and turns < MAX_TURNS:
                turned = _turn(br, inv(s_a), d, k)
                if turned is not None:
                    v2, orbit_t, chain_t = turned
                    br.bifurcations[-1]["turned"] = True
                    br.new_branch()
                    d, turns = -d, turns + 1
                    s_end = bounds[1] if d > 0 else bounds[0]
                    s, chain, last_orbit = fwd(v2), chain_t, orbit_t
                    br.add(v2, orbit_t, chain_t)
                    budget[0] -= 1
                    history = [(s, chain)]
                    h = min(h_max / 4, 4 * abs(s - s_a))  # the branch's scale: its distance from the fold
                    continue
            if turns:
                return False, (f"the branch, turned at a fold, ends at {param} = {inv(s_a):.9g} (step "
                               f"{h:.3g}): {last.message}")
            if restarts >= 20:
                return False, f"too many sequence changes; last at {param} = {inv(s_a):.9g}: {last.message}"
            restarts += 1
            s_next = s_b + d * 1e-3 * h_max
            if d * (s_next - s_end) > 0:
                return True, f"reached {param} = {inv(s_end):.6g} (sequence change at {inv(s_a):.9g})"
            x_start = prev.x0[np.argsort(model.state_order)]
            orbit_r, chain_r = br.restart(inv(s_next), x_start, t_end, None)
            if chain_r is None:
                return False, (f"the branch ends at {param} = {inv(s_a):.9g} (step {h:.3g}): {last.message}; "
                               f"the start re-run at {inv(s_next):.9g} finds no orbit: {orbit_r.message}")
            br.bifurcations[-1]["to"] = list(orbit_r.sequence)
            br.new_branch()
            s, chain, k, last_orbit = s_next, chain_r, orbit_r.period_k, orbit_r
            br.add(inv(s), orbit_r, chain)
            budget[0] -= 1
            history = [(s, chain)]
            h = h_max / 4
            continue
        if _unstable_count(last_orbit.multipliers) != _unstable_count(orbit_new.multipliers):
            b = _locate(br, history, s, s_new, k, inv, last_orbit)
            if b is not None:
                br.bifurcations.append(b)
        s, chain, last_orbit = s_new, chain_new, orbit_new
        br.add(inv(s), orbit_new, chain)
        budget[0] -= 1
        history = (history + [(s, chain)])[-2:]
        h = min(h * 1.5, h_max)
    return False, f"max_points reached at {param} = {inv(s):.9g}"


def _turn(br: _Branch, p_f: float, d: float, k: int) -> tuple[float, PeriodicOrbit, Chain] | None:
    """The other branch at a fold reached in direction ``d``: a point on it, or None.

    Near a fold the two branches are ``u_f +- c sqrt(|p_f - p|) v``; the chain at a point
    of the approached branch reflected through the one at the fold is the guess on the
    other branch at the same parameter value, where Newton converges (the Jacobian is
    regular there). Tried at 3e-5, 3e-4 and 3e-3 relative from the fold.
    """
    v_f, o_f, c_f, _ = min(br.current(), key=lambda q: abs(q[0] - p_f))

    def same(c: Chain) -> bool:
        return len(c.modes) == len(c_f.modes) and all(a is b for a, b in zip(c.modes, c_f.modes, strict=True))

    side = [q for q in br.current() if d * (q[0] - v_f) < 0 and same(q[2])]
    scale = np.maximum(np.abs(c_f.x0), 1e-300)
    for rel in (3e-5, 3e-4, 3e-3):
        if not side:
            return None
        target = v_f - d * rel * abs(v_f)
        v2, o2, c2, _ = min(side, key=lambda q: abs(q[0] - target))
        if abs(v2 - v_f) < 0.3 * rel * abs(v_f):
            continue
        guess = Chain(c_f.modes, c_f.rows, 2 * c_f.x0 - c2.x0, 2 * c_f.tau - c2.tau)
        if np.any(guess.tau <= 0):
            continue
        orbit, chain = br.correct(v2, guess, k)
        if chain is None or np.max(np.abs(chain.x0 - c2.x0) / scale) < 1e-6:
            continue  # no orbit, or back on the approached branch
        return v2, orbit, chain
    return None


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


def _bisect_failure(br: _Branch, history, s_ok: float, s_bad: float, k: int, inv):
    """Bracket the last good value below a failed correction to LOCATE_RTOL; returns (a, b, failed orbit)."""
    hist = list(history)
    last = None
    while abs(inv(s_bad) - inv(s_ok)) > LOCATE_RTOL * abs(inv(s_ok)):
        mid = 0.5 * (s_ok + s_bad)
        orbit, chain = br.correct(inv(mid), _predict(hist, mid), k)
        if chain is None:
            s_bad, last = mid, orbit
        else:
            hist = (hist + [(mid, chain)])[-2:]
            s_ok = mid
            br.add(inv(mid), orbit, chain)
    if last is None:
        last, _ = br.correct(inv(s_bad), _predict(hist, s_bad), k)
    return s_ok, s_bad, last


def _locate(br: _Branch, history, s_a: float, s_b: float, k: int, inv, at_a: PeriodicOrbit) -> dict | None:
    """Bisection on the count of multipliers outside the unit circle; the bifurcation found.

    The multiplier reported is the one that crossed, on the unstable end of the final
    bracket (1e-6 relative wide): there its modulus is 1 to about that accuracy.
    """
    hist = list(history)
    n_a = _unstable_count(at_a.multipliers)
    mult_a, mult_b = at_a.multipliers, None
    while abs(inv(s_b) - inv(s_a)) > LOCATE_RTOL * abs(inv(s_a)):
        mid = 0.5 * (s_a + s_b)
        orbit, chain = br.correct(inv(mid), _predict(hist, mid), k)
        if chain is None:
            return None
        if _unstable_count(orbit.multipliers) == n_a:
            s_a, mult_a, hist = mid, orbit.multipliers, (hist + [(mid, chain)])[-2:]
        else:
            s_b, mult_b = mid, orbit.multipliers
    if mult_b is None:
        orbit, chain = br.correct(inv(s_b), _predict(hist, s_b), k)
        if chain is None:
            return None
        mult_b = orbit.multipliers
    unstable_side = mult_b if _unstable_count(mult_b) > n_a else mult_a
    kind, z = _kind(unstable_side)
    return {"type": kind, "value": 0.5 * (inv(s_a) + inv(s_b)), "multiplier": z}


def _result(br: _Branch, model: LeadScrewModel, success: bool, message: str, start: float,
            log: bool) -> ContinuationResult:
    pts = sorted(br.points, key=lambda q: (q[3], q[0]))
    orbits = [q[1] for q in pts]
    return ContinuationResult(
        model=model.name, drive=model.drive, param=br.param, unit=UNITS[br.param],
        values=np.array([q[0] for q in pts]), branch=np.array([q[3] for q in pts], dtype=int),
        period_s=np.array([o.period_s for o in orbits]),
        amplitude_rad=np.array([o.amplitude_rad for o in orbits]),
        poincare=tuple(tuple(o.poincare) for o in orbits), multipliers=tuple(o.multipliers for o in orbits),
        stable=np.array([o.stable for o in orbits], dtype=bool), sequence=tuple(o.sequence for o in orbits),
        period_k=np.array([o.period_k for o in orbits], dtype=int),
        bifurcations=tuple(sorted(br.bifurcations, key=lambda b: b["value"])), success=bool(success),
        message=message, wall_s=time.perf_counter() - start, log=log,
    )

