"""Hybrid stick-slip integration: modes, mode switches and event location, on IDAS or in closed form.

Internal module (the public entry is :func:`leadscrew.simulation.simulate`). One driver,
:class:`HybridRun`, holds the mode logic; a segment propagator advances a mode and
locates the first guard zero: :class:`IdasPropagator` (below) or
:class:`._exact.ExactPropagator` (the affine modes in closed form). A run is a
sequence of segments, each in one mode: slip with ``sigma = +1`` or ``-1`` (friction
``mu sigma N``, ``sigma = sgn(N w)``, w the sliding velocity) or stick (``w = 0`` held
by the friction force ``F_f`` [N], an algebraic unknown). A segment is advanced by
propagator calls over predicted horizons (``HORIZON`` times the last segment of that mode,
doubled while no switch occurs, at most ``MAX_OUTPUTS`` output intervals per call)
with a dense output grid (spacing ``h <= 0.05 / |lambda|_max``). In deviation
coordinates every mode of the chapter's models is affine, so the consistent algebraic
unknowns, the state rate and the guards are exact affine maps of ``x`` taken once
from the DAE (``System.affine_z``) and evaluated in NumPy. On IDAS, the first sign change of a
guard on the grid is located by safeguarded Newton iteration on the cubic Hermite
interpolant of the states (values and rates at the grid points); an affine guard
along that interpolant is the Hermite interpolant of its own values and rates. The
interpolation error in time is about ``(omega h)^4 / (384 omega)``, below 1e-10 s, so
no extra integrator call is needed; the run restarts from the located state.
CasADi's own integrator events are not used.

Guards: in slip ``sgn(w0) w`` (the sliding velocity reaches zero) and ``sgn(N0) N``
(the contact force changes sign, which flips sigma); in stick
``mu_s |N| - F_f`` and ``mu_s |N| + F_f``. At ``w = 0`` the next mode follows the
stick law (stick while ``|F_f*| <= mu_s |N|``, else slip in the direction in which
the state accelerates); a switch with no consistent mode or with two consistent slip
modes (the kinematic-constraint paradox) stops the run, as does a slip mode whose
accelerations are not determined by the state, an accumulation of
switches, a solver failure and the step or wall-time budget.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np
from numpy.typing import NDArray

from . import _hermite as hermite
from ._dae import System
from ._exact import ExactPropagator
from .result import MODE_NAMES, Status

__all__: list[str] = []

#: horizon of a segment's first IDAS call as a multiple of the duration of the last segment in that mode
HORIZON = 1.1
#: output intervals per IDAS call at most (2048 h_out = 102 / |lambda|_max, ~16 periods of the fastest
#: mode): a long segment (a decaying motion without switches) continues over several calls
MAX_OUTPUTS = 2048


class Stop(Exception):
    """Ends a run early with a status code (:class:`Status`) and a message."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status, self.message = status, message


@dataclass(frozen=True)
class Mode:
    """A friction mode: ``kind`` "slip" or "stick", ``sigma`` (0 when stuck), ``sN`` = sgn N."""

    kind: str
    sigma: float
    sN: float

    @property
    def code(self) -> int:
        """The mode code stored per sample (+1, -1, 0)."""
        return int(self.sigma)

    @property
    def name(self) -> str:
        """"slip+", "slip-" or "stick"."""
        return MODE_NAMES[self.code]


@cache
def _mode(kind: str, sigma: float, sN: float) -> Mode:
    """The (one) Mode object of (kind, sigma, sN): the driver compares and hashes modes per switch."""
    return Mode(kind, sigma, sN)


def _state_text(system: System, x: NDArray) -> str:
    names = system.model.state_names
    order = system.model.state_order
    return ", ".join(f"{names[i]}={x[order[i]]:.6g}" for i in range(len(names)))


@dataclass
class _Trace:
    """Samples collected so far: per-chunk times (K,), states (K, 2n), algebraic unknowns
    (K, nz) and the chunk's mode code."""

    t: list
    x: list
    z: list
    mode: list

    def add(self, t, x, z, code):
        self.t.append(t)
        self.x.append(x)
        self.z.append(z)
        self.mode.append(code)

    def arrays(self, n: int) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """``t`` (M,), ``x`` (M, 2n), ``z`` (M, n + 2) = (a, N, F_f) padded with 0, ``mode`` (M,)."""
        if not self.t:
            return np.zeros(0), np.zeros((0, 2 * n)), np.zeros((0, n + 2)), np.zeros(0, np.int8)
        counts = [c.shape[0] for c in self.x]
        mode = np.repeat(np.array(self.mode, dtype=np.int8), counts)
        z = np.zeros((mode.size, n + 2))
        for stuck in (False, True):  # chunks of one kind have the same width, in time order
            chunks = [c for c, m in zip(self.z, self.mode, strict=True) if (m == 0) == stuck]
            if chunks:
                zk = np.concatenate(chunks)
                z[mode == 0 if stuck else mode != 0, : zk.shape[1]] = zk
        return np.concatenate(self.t), np.concatenate(self.x), z, mode


class HybridRun:
    """One hybrid run (state of the segment loop); see :func:`integrate_hybrid`."""

    def __init__(self, system: System, *, mu_s: float, max_events: int, h_out: float,
                 zeno_count: int = 20, zeno_window: float = 1e-7, max_steps: int = 10**7,
                 max_wall_s: float = np.inf,
                 propagator: IdasPropagator | ExactPropagator | None = None,
                 progress: Callable[[float], None] | None = None) -> None:
        self.sys = system
        self.n = system.n
        self.propagator = IdasPropagator(system) if propagator is None else propagator
        self.mu_s = mu_s
        self.max_events = max_events
        self.h_out = h_out
        self.zeno_count, self.zeno_window = zeno_count, zeno_window
        self.max_steps, self.max_wall_s = max_steps, max_wall_s
        self.progress = progress
        self.events: list[tuple[float, str, str]] = []
        #: the run's first mode and, per mode switch, (time [s], mode left, mode entered, guard row, state):
        #: what the flow's derivatives need (``_exact.flow_jacobian``)
        self.start_mode: Mode | None = None
        self.switches: list[tuple[float, Mode, Mode, int, NDArray]] = []
        self.stats = {"backend": self.propagator.name, "integrator_calls": 0, "steps": 0, "segments": 0}
        self._mode_maps: dict[Mode, tuple[NDArray, ...]] = {}
        self._rest_map: tuple[NDArray, NDArray] | None = None

    # ----------------------------------------------------------- mode logic
    def _slip(self, sigma: float, N: float) -> Mode:
        """Slip mode sigma with the sign of its consistent normal force N."""
        return _mode("slip", sigma, -1.0 if N < 0 else 1.0)

    def _check_slip(self, mode: Mode, x: NDArray, t: float) -> Mode:
        ratio = self.sys.determinant_ratio(mode.sigma)
        if not ratio > 1e-9:
            raise Stop(Status.INCONSISTENT,
                       f"kinematic constraint: in mode {mode.name} the accelerations are not determined "
                       f"by the state (det d res/d(a, N) relative to the frictionless one = {ratio:.3g} "
                       f"<= 0, (7.38), (7.48)); at t = {t:.9g} s, state {_state_text(self.sys, x)}")
        return mode

    def _rest_values(self, x: NDArray) -> list[float]:
        """At zero sliding velocity: N and w' of slip+, of slip-, and N, F_f* of stick (one affine map)."""
        if self._rest_map is None:
            sys, n = self.sys, self.n
            rows, consts = [], []
            for kind, par in (("slip", 1.0), ("slip", -1.0)):
                Mx, c = sys.affine_z(kind, par)
                rows += [Mx[n], sys.L @ Mx[:n]]
                consts += [c[n], sys.L @ c[:n]]
            Mx, c = sys.affine_z("stick", 0.0)
            self._rest_map = (np.vstack(rows + [Mx[n], Mx[n + 1]]), np.array(consts + [c[n], c[n + 1]]))
        R, r0 = self._rest_map
        return (R @ x + r0).tolist()

    def decide_at_rest(self, x: NDArray, t: float, *, exit_dir: float = 0.0) -> Mode:
        """Next mode where the sliding velocity is zero (the stick law).

        ``exit_dir`` != 0: leaving stick in that direction (the stick test is skipped).
        """
        Np, wdp, Nm, wdm, N, Ff = self._rest_values(x)
        # per slip mode sigma: (sliding direction sigma sgn N, its acceleration w', N)
        dp, dm = (1.0 if Np >= 0 else -1.0), (-1.0 if Nm >= 0 else 1.0)
        cand = {1.0: (dp, Np), -1.0: (dm, Nm)}
        tol = 1e-9 * (max(abs(wdp), abs(wdm)) + 1e-300)
        ap, am = dp * wdp, dm * wdm  # acceleration away from rest in each slip mode
        consistent = [s for s, a in ((1.0, ap), (-1.0, am)) if a > -tol]
        strict = [s for s, a in ((1.0, ap), (-1.0, am)) if a > tol]

        def where() -> str:
            return f"at t = {t:.9g} s, state {_state_text(self.sys, x)}"

        if exit_dir == 0.0:
            if len(strict) == 2:
                raise Stop(Status.INCONSISTENT,
                           "kinematic constraint: both slip directions are consistent at zero sliding "
                           f"velocity (Painleve paradox) {where()}")
            if abs(Ff) <= self.mu_s * abs(N):
                return _mode("stick", 0.0, -1.0 if N < 0 else 1.0)
            if not consistent:
                raise Stop(Status.INCONSISTENT,
                           f"kinematic constraint: no consistent mode (stick needs |F_f*| = {abs(Ff):.6g} N "
                           f"> mu_s |N| = {self.mu_s * abs(N):.6g} N and neither slip direction "
                           f"accelerates away) {where()}")
            sigma = consistent[0] if len(consistent) == 1 else strict[0]
            return self._check_slip(self._slip(sigma, cand[sigma][1]), x, t)
        chosen = [s for s in consistent if cand[s][0] == exit_dir]
        other = [s for s in strict if cand[s][0] != exit_dir]
        if not chosen or other:
            what = "no slip mode in the direction of F_f*" if not chosen else "both slip directions"
            raise Stop(Status.INCONSISTENT,
                       f"kinematic constraint at the end of stick: {what} consistent "
                       f"{where()}")
        return self._check_slip(self._slip(chosen[0], cand[chosen[0]][1]), x, t)

    def initial_mode(self, x: NDArray, t: float) -> Mode:
        """The mode at the start: from the sign of the sliding velocity, or the stick law at w = 0."""
        w = float(self.sys.sliding_velocity(x)[0])
        if w == 0.0:
            return self.decide_at_rest(x, t)
        modes = [self._slip(s, self.sys.consistent_z("slip", x, s)[self.n]) for s in (1.0, -1.0)]
        fit = [m for m in modes if m.sigma * m.sN == np.sign(w)]
        if len(fit) != 1:
            raise Stop(Status.INCONSISTENT,
                       f"kinematic constraint: {len(fit)} slip modes consistent with the initial sliding "
                       f"velocity w = {w:.6g} at t = {t:.9g} s, "
                       f"state {_state_text(self.sys, x)}")
        return self._check_slip(fit[0], x, t)

    def _maps(self, mode: Mode) -> tuple[NDArray, ...]:
        """Affine maps of a mode: ``(A, b, Mz, cz, G, g0)`` with the state rate ``f = A x + b``,
        the consistent ``z = Mz x + cz`` and the guards ``g = G x + g0``.

        The guards are combinations of (w, N, F_f): in slip ``sgn(w0) w`` and ``sgn(N0) N``,
        in stick ``mu_s |N| -+ F_f``.
        """
        maps = self._mode_maps.get(mode)
        if maps is None:
            sys, n = self.sys, self.n
            Mx, c = sys.affine_z(mode.kind, mode.sigma)
            Lw, w0 = sys.sliding_map()
            if mode.kind == "slip":
                coef = np.array([[mode.sigma * mode.sN, 0.0, 0.0], [0.0, mode.sN, 0.0]])
                Ff = (np.zeros(2 * n), 0.0)
            else:
                m = self.mu_s * mode.sN
                coef = np.array([[0.0, m, -1.0], [0.0, m, 1.0]])
                Ff = (Mx[n + 1], c[n + 1])
            P = np.vstack([Lw, Mx[n], Ff[0]])
            A, b = sys.rate_map(mode.kind, mode.sigma)
            maps = self._mode_maps[mode] = (A, b, Mx, c, coef @ P, coef @ np.array([w0, c[n], Ff[1]]))
        return maps

    def _after(self, mode: Mode, row: int, x: NDArray, t: float) -> Mode:
        if mode.kind == "slip":
            if row == 0:
                return self.decide_at_rest(x, t)
            return self._check_slip(_mode("slip", -mode.sigma, -mode.sN), x, t)
        return self.decide_at_rest(x, t, exit_dir=1.0 if row == 0 else -1.0)

    def _budget(self, mode: Mode, t: float, x: NDArray, start: float) -> None:
        """Report the time t [s] to ``progress``; stop when the step or wall-time budget is spent."""
        if self.progress is not None:
            self.progress(t)
        steps, wall = self.stats["steps"], time.perf_counter() - start
        if steps > self.max_steps or wall > self.max_wall_s:
            what = (f"{steps} {self.propagator.step_name} > max_steps = {self.max_steps}"
                    if steps > self.max_steps
                    else f"wall time {wall:.3g} s > max_wall_s = {self.max_wall_s:g} s")
            raise Stop(Status.BUDGET, f"budget spent ({what}) at t = {t:.9g} s in mode {mode.name}, state "
                                      f"{_state_text(self.sys, x)}; raise the budget to continue")

    # ------------------------------------------------------------ main loop
    def run(self, x0: NDArray, t_end: float, trace: _Trace) -> tuple[int, str]:
        """Integrate from ``x0`` at t = 0 to ``t_end`` [s], appending samples to ``trace``.

        Returns the status code and the message.
        """
        start = time.perf_counter()
        h_out, stats, advance = self.h_out, self.stats, self.propagator.advance
        t, x = 0.0, np.asarray(x0, dtype=float)
        recent: deque[float] = deque(maxlen=self.zeno_count)
        H_pred = {"slip": 64 * h_out, "stick": 64 * h_out}  # then HORIZON x the last one
        H_max = MAX_OUTPUTS * h_out
        try:
            mode = self.start_mode = self.initial_mode(x, t)
            maps = self._maps(mode)
            z = maps[2] @ x + maps[3]
            trace.add(np.array([t]), x[None, :], z[None, :], mode.code)
            seg_start = t
            H = H_pred[mode.kind]
            while t < t_end * (1 - 1e-15):
                H = min(H, t_end - t, H_max)
                K = 8
                while H > K * h_out:
                    K *= 2
                tg, X, Z, row = advance(mode, maps, t, x, z, H, K, stats)
                trace.add(tg, X, Z, mode.code)
                if row is None:
                    t, x, z = float(tg[-1]), X[-1], Z[-1]
                    H = 2 * H
                    self._budget(mode, t, x, start)
                    continue
                te, xe, ze = float(tg[-1]), X[-1], Z[-1]
                new = self._after(mode, row, xe, te)
                t_prev, t, x = t, te, xe
                if new != mode:
                    self.events.append((te, mode.name, new.name))
                    self.switches.append((te, mode, new, row, xe))
                    stats["segments"] += 1
                    H_pred[mode.kind] = max(HORIZON * (te - seg_start), 8 * h_out)
                    seg_start = te
                    recent.append(te)
                    if len(recent) == self.zeno_count and te - recent[0] < self.zeno_window:
                        raise Stop(Status.ZENO,
                                   f"accumulation of events (Zeno-like chattering): {self.zeno_count} mode "
                                   f"switches within {te - recent[0]:.3g} s, last {mode.name} -> {new.name} "
                                   f"at t = {te:.9g} s, state {_state_text(self.sys, x)}")
                    if len(self.events) >= self.max_events:
                        raise Stop(Status.MAX_EVENTS,
                                   f"max_events = {self.max_events} mode switches reached at t = {te:.9g} s "
                                   f"in mode {new.name}; raise max_events to continue")
                    mode = new
                    maps = self._maps(mode)
                    z = maps[2] @ x + maps[3]
                    trace.add(np.array([t]), x[None, :], z[None, :], mode.code)
                    H = H_pred[mode.kind]
                else:
                    z = ze
                    H = max(H - (te - t_prev), 8 * h_out)
                self._budget(mode, t, x, start)
        except Stop as stop:
            return stop.status, stop.message
        return Status.SUCCESS, f"reached t_end = {t_end:g} s after {len(self.events)} mode switches"


class IdasPropagator:
    """Segment propagator of :class:`HybridRun` on IDAS, with guards located on its dense output.

    Parameters
    ----------
    system : System
        The model's DAEs and IDAS integrators.
    """

    name = "idas"
    step_name = "IDAS steps"

    def __init__(self, system: System) -> None:
        self.sys = system

    def advance(self, mode: Mode, maps: tuple[NDArray, ...], t: float, x: NDArray, z: NDArray, H: float,
                K: int, stats: dict) -> tuple[NDArray, NDArray, NDArray, tuple | None]:
        """Integrate ``mode`` from ``(x, z)`` at ``t`` [s] over ``H`` [s] with ``K`` output intervals.

        Returns ``(tg, X, Z, row)``: sample times (k,), states (k, 2n) and algebraic
        unknowns (k, nz) after ``t`` up to the first guard crossing, which is the last
        sample, and the guard's row (None when no guard crosses: then the samples end
        at ``t + H``). The crossing is the first sign change of a guard on the grid,
        located by safeguarded Newton iteration on the cubic Hermite interpolant of the
        states.
        """
        A, b, Mz, cz, G, g0 = maps
        f = A @ x + b
        try:
            X, Z, steps = self.sys.solve(mode.kind, K, x, z, H, mode.sigma, f)
        except RuntimeError as exc:
            text = str(exc).strip().splitlines()[-1]
            raise Stop(Status.SOLVER_FAILED,
                       f"IDAS failed in mode {mode.name} on [{t:.9g}, {t + H:.9g}] s starting from "
                       f"state {_state_text(self.sys, x)}: {text}") from None
        stats["integrator_calls"] += 1
        stats["steps"] += steps
        h = H / K
        tg = t + h * np.arange(1, K + 1)
        Gv = G @ X
        Gv += g0[:, None]
        bad = np.flatnonzero(Gv.min(axis=0) < 0)
        if bad.size == 0:
            return tg, X.T, Z.T, None
        k = int(bad[0])
        # bracket [k-1, k] (k = 0: the segment start)
        if k == 0:
            xa, ta, fa, ga = x, t, f, G @ x + g0
        else:
            xa, ta, ga = X[:, k - 1], float(tg[k - 1]), Gv[:, k - 1]
            fa = A @ xa + b
        xb, gb = X[:, k], Gv[:, k]
        fb = A @ xb + b
        # the guard that crosses first (linear estimate)
        rows = [r for r in (0, 1) if gb[r] < 0]
        row = min(rows, key=lambda r: ga[r] / (ga[r] - gb[r]) if ga[r] > gb[r] else 0.0)
        # the affine guard along the cubic Hermite interpolant of the state is the Hermite
        # interpolant of its values and rates: locate its root there
        Gr = G[row]
        s = hermite.root_bracketed(max(ga[row], 0.0), gb[row], (Gr @ fa) * h, (Gr @ fb) * h, 1e-14 / h)
        te = ta + s * h
        xe = hermite.interpolate(s, h, xa, xb, fa, fb)
        ze = Mz @ xe + cz
        return (np.append(tg[:k], te), np.vstack([X[:, :k].T, xe]), np.vstack([Z[:, :k].T, ze]), row)


def integrate_hybrid(system: System, x0: NDArray, t_end: float, *, mu_s: float, max_events: int,
                     h_out: float, max_steps: int = 10**7, max_wall_s: float = np.inf,
                     backend: str = "idas", progress: Callable[[float], None] | None = None) -> dict:
    """Run the hybrid simulation from deviation state ``x0`` (stacked order) to ``t_end`` [s].

    ``backend`` picks the segment propagator: "idas" (:class:`IdasPropagator`) or
    "exact" (:class:`._exact.ExactPropagator`, affine modes in closed form).

    Returns a dict: ``t`` (M,), ``x`` (M, 2n), ``z`` (M, n + 2) = (a, N, F_f), ``mode``
    (M,) codes, ``events``, ``stats``, ``status``, ``message``, ``wall_s``.
    """
    start = time.perf_counter()
    propagator = ExactPropagator(system) if backend == "exact" else IdasPropagator(system)
    run = HybridRun(system, mu_s=mu_s, max_events=max_events, h_out=h_out, max_steps=max_steps,
                    max_wall_s=max_wall_s, propagator=propagator, progress=progress)
    trace = _Trace([], [], [], [])
    status, message = run.run(x0, t_end, trace)
    t, x, z, mode = trace.arrays(system.n)
    return {"t": t, "x": x, "z": z, "mode": mode, "events": run.events, "stats": run.stats,
            "status": status, "message": message, "wall_s": time.perf_counter() - start}
