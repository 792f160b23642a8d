"""Hybrid stick-slip integration: modes, mode switches and event location, on IDAS or in closed form.

Internal module (the public entry is :func:`leadscrew.simulation.simulate`). One driver,
:class:`HybridRun`, holds the mode logic; a segment propagator advances a mode and
locates the first guard zero: :class:`IdasPropagator` (below) or
:class:`._exact.ExactPropagator` (the affine modes in closed form). A run is a
sequence of segments, each in one mode: slip with ``sigma = +1`` or ``-1`` (friction
``mu sigma N``, ``sigma = sgn(N w)``, w the sliding velocity) or stick (``w = 0`` held
by the friction force ``F_f`` [N], an algebraic unknown). A segment is advanced by
propagator calls over predicted horizons (``_law.HORIZON`` times the last segment of that
mode, doubled while no switch occurs, at most ``MAX_OUTPUTS`` output intervals per call)
with a dense output grid (spacing ``h <= 0.05 / |lambda|_max``). The decisions (the
stick law, the mode entered at a guard zero, the grid and the horizons) are compiled
functions (:mod:`._law`): the exact propagator chains its segments in compiled code
(``ExactPropagator.chain``) with the same functions, and hands each switch to the
driver's bookkeeping (:meth:`HybridRun.record_switch`: events, chattering,
``max_events``). In deviation
coordinates every mode of the chapter's models is affine, so the consistent algebraic
unknowns, the state rate and the guards are exact affine maps of ``x`` taken once
from the DAE (``System.affine_z``) and evaluated in NumPy; a slip mode with a
velocity-dependent friction coefficient mu(v) is not, and is evaluated at each state
(``_dae.VelocitySlip``, IDAS only). On IDAS, the first sign change of a
guard on the grid, or an earlier dip below zero between two non-negative samples (the
interior minimum of the guard's interpolant, :func:`_first_dip`), is located by
safeguarded Newton iteration on the cubic Hermite
interpolant of the states (values and rates at the grid points); an affine guard
along that interpolant is the Hermite interpolant of its own values and rates. The
interpolation error in time is about ``(omega h)^4 / (384 omega)``, below 1e-10 s, so
no extra integrator call is needed, except where a guard crosses at a shallow angle (near
a tangency the error is that over the guard's relative slope: ``IdasPropagator._refine``
then re-locates the zero on IDAS's solution); the run restarts from the located state.
CasADi's own integrator events are not used.

Guards: in slip ``sgn(w0) w`` (the sliding velocity reaches zero) and ``sgn(N0) N``
(the contact force changes sign, which flips sigma); in stick
``mu_s |N| - F_f`` and ``mu_s |N| + F_f``, with the drive's breakaway coefficient
``mu_s`` (the physics page, :ref:`physics-friction`). At ``w = 0`` the next mode follows the
stick law (stick while ``|F_f*| <= mu_s |N|``, else slip in the direction in which
the state accelerates); a switch with no consistent mode or with two consistent slip
modes (the kinematic-constraint paradox) stops the run, as does a slip mode whose
accelerations are not determined by the state, an accumulation of
switches, a solver failure and the step or wall-time budget. A phase shorter than
``GRAZE / |lambda|_max`` between two switches back to the mode it left is a grazing
contact, not two events (:func:`fold_grazes`), on both propagators alike.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache

import numpy as np
from numpy.typing import NDArray

from . import _hermite as hermite
from . import _law as law
from ._dae import AffineMode, System, VelocitySlip
from ._exact import ExactPropagator
from .result import MODE_NAMES, Status

__all__: list[str] = []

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
    #: the mode code stored per sample (+1, -1, 0)
    code: int = field(init=False, compare=False, repr=False)
    #: "slip+", "slip-" or "stick"
    name: str = field(init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        # attributes, not properties: the driver books their values at every switch
        object.__setattr__(self, "code", int(self.sigma))
        object.__setattr__(self, "name", MODE_NAMES[self.code])

    @property
    def index(self) -> int:
        """The mode number of the compiled decisions (:data:`._law.MODE_INDEX`)."""
        return MODE_NUMBERS[self]


@cache
def _mode(kind: str, sigma: float, sN: float) -> Mode:
    """The (one) Mode object of (kind, sigma, sN): the driver compares and hashes modes per switch."""
    return Mode(kind, sigma, sN)


#: the modes by number (:data:`._law.MODE_INDEX`), and the numbers by mode
MODES = tuple(_mode(*m) for m in law.MODE_INDEX)
MODE_NUMBERS = {m: i for i, m in enumerate(MODES)}


def _state_text(system: System, x: NDArray) -> str:
    names = system.model.state_names
    order = system.model.state_order
    return ", ".join(f"{names[i]}={x[order[i]]:.6g}" for i in range(len(names)))


class Trace:
    """Samples collected so far, in one row-major buffer grown when full.

    Row ``i < size``: the time [s], the state (2n), the algebraic unknowns (n + 2: a, N,
    F_f; F_f = 0 in slip) and the mode code. The exact backend writes its samples
    into the buffer in place.

    Parameters
    ----------
    n : int
        Degrees of freedom.
    capacity : int
        Rows allocated at first.
    """

    def __init__(self, n: int, capacity: int = 1024) -> None:
        self.n = n
        self.buf = np.empty((capacity, 3 * n + 4))
        self.size = 0

    def reserve(self, k: int) -> None:
        """Room for ``k`` more rows (the buffer grows by half, or to fit)."""
        need = self.size + k
        if need > self.buf.shape[0]:
            buf = np.empty((max(need, self.buf.shape[0] * 3 // 2), self.buf.shape[1]))
            buf[: self.size] = self.buf[: self.size]
            self.buf = buf

    def add(self, t: NDArray, x: NDArray, z: NDArray, code: int) -> None:
        """Append samples: times (k,), states (k, 2n), algebraic unknowns (k, nz <= n + 2) of one mode."""
        k, n, nz = t.size, self.n, z.shape[1]
        self.reserve(k)
        rows = self.buf[self.size: self.size + k]
        rows[:, 0] = t
        rows[:, 1: 2 * n + 1] = x
        rows[:, 2 * n + 1: 2 * n + 1 + nz] = z
        rows[:, 2 * n + 1 + nz:] = 0.0
        rows[:, -1] = code
        self.size += k

    def add_row(self, t: float, x: NDArray, z: NDArray, code: int) -> None:
        """Append one sample: time, state (2n,), algebraic unknowns (nz <= n + 2,)."""
        if self.size == self.buf.shape[0]:
            self.reserve(1)
        row, n, nz = self.buf[self.size], self.n, z.size
        row[0] = t
        row[1: 2 * n + 1] = x
        row[2 * n + 1: 2 * n + 1 + nz] = z
        row[2 * n + 1 + nz:] = 0.0
        row[-1] = code
        self.size += 1

    def last(self) -> tuple[float, NDArray, NDArray]:
        """The last sample: time, state (2n,) and algebraic unknowns (n + 2,) (views)."""
        row, n = self.buf[self.size - 1], self.n
        return float(row[0]), row[1: 2 * n + 1], row[2 * n + 1: 3 * n + 3]

    def arrays(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """``t`` (M,), ``x`` (M, 2n), ``z`` (M, n + 2) = (a, N, F_f) padded with 0, ``mode`` (M,).

        ``x`` and ``z`` are views of the buffer.
        """
        rows, n = self.buf[: self.size], self.n
        return (rows[:, 0].copy(), rows[:, 1: 2 * n + 1], rows[:, 2 * n + 1: 3 * n + 3],
                rows[:, -1].astype(np.int8))


class HybridRun:
    """One hybrid run (state of the segment loop); see :func:`integrate_hybrid`.

    The stick law's holding limit is the drive's ``mu_s`` (``system.mu_s``); ``mu_s``
    overrides it for callers of the flow's derivatives (``_exact.flow_jacobian``).
    """

    def __init__(self, system: System, *, max_events: int, h_out: float, mu_s: float | None = None,
                 zeno_count: int = 20, zeno_window: float = 1e-7, max_steps: int = 10**7,
                 max_wall_s: float = np.inf,
                 propagator: IdasPropagator | ExactPropagator | None = None,
                 progress: Callable[[float], None] | None = None) -> None:
        self.sys = system
        self.n = system.n
        self.propagator = IdasPropagator(system) if propagator is None else propagator
        self.mu_s = system.mu_s if mu_s is None else mu_s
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
        self._recent: deque[float] = deque(maxlen=zeno_count)
        #: slip+ and slip- have accelerations determined by the state (:meth:`_check_slip`)
        self.slip_ok = np.array([system.determinant_ratio(s) > 1e-9 for s in (1.0, -1.0)])

    # ----------------------------------------------------------- mode logic
    def _slip(self, sigma: float, N: float) -> Mode:
        """Slip mode sigma with the sign of its consistent normal force N."""
        return _mode("slip", sigma, -1.0 if N < 0 else 1.0)

    def _check_slip(self, mode: Mode, x: NDArray, t: float) -> Mode:
        ok = (self.sys.determinant_ratio(mode.sigma, x) > 1e-9 if self.sys.velocity_dependent
              else self.slip_ok[0 if mode.sigma > 0 else 1])  # a constant with constant friction
        if not ok:
            ratio = self.sys.determinant_ratio(mode.sigma, x)
            raise Stop(Status.INCONSISTENT,
                       f"kinematic constraint: in mode {mode.name} the accelerations are not determined "
                       f"by the state (det d res/d(a, N) relative to the frictionless one = {ratio:.3g} "
                       f"<= 0, (7.38), (7.48)); at t = {t:.9g} s, state {_state_text(self.sys, x)}")
        return mode

    def rest_map(self) -> tuple[NDArray, NDArray]:
        """``(R, r0)``: at zero sliding velocity ``R @ x + r0`` = N and w' of slip+, of slip-, and N,
        F_f* of stick, the inputs of :func:`._law.stick_law` (one affine map)."""
        if self._rest_map is None:
            sys, n = self.sys, self.n
            rows, consts = [], []
            for kind, par in (("slip", 1.0), ("slip", -1.0)):
                Mx, c = sys.affine_z(kind, par)
                rows += [Mx[n], sys.L @ Mx[:n]]
                consts += [c[n], sys.L @ c[:n]]
            Mx, c = sys.affine_z("stick", 0.0)
            self._rest_map = (np.vstack(rows + [Mx[n], Mx[n + 1]]), np.array(consts + [c[n], c[n + 1]]))
        return self._rest_map

    def decide_at_rest(self, x: NDArray, t: float, *, exit_dir: float = 0.0) -> Mode:
        """Next mode where the sliding velocity is zero (the stick law, :func:`._law.stick_law`).

        ``exit_dir`` != 0: leaving stick in that direction (the stick test is skipped).
        """
        if exit_dir == 0.0:
            return self._after(MODES[0], 0, x, t)  # as where the sliding velocity of slip reaches zero
        return self._after(MODES[4], 0 if exit_dir > 0 else 1, x, t)

    def _after(self, mode: Mode, row: int, x: NDArray, t: float) -> Mode:
        """The mode entered where guard ``row`` of ``mode`` fires at ``(t, x)`` (:func:`._law.next_mode`)."""
        R, r0 = self.rest_map()
        v = R @ x + r0
        m = law.next_mode(mode.index, row, v, self.mu_s)
        if m >= 0:
            new = MODES[m]
            return self._check_slip(new, x, t) if new.kind == "slip" else new
        where = f"at t = {t:.9g} s, state {_state_text(self.sys, x)}"
        if m == law.PARADOX:
            raise Stop(Status.INCONSISTENT, "kinematic constraint: both slip directions are consistent at "
                       f"zero sliding velocity (Painleve paradox) {where}")
        if m == law.NO_MODE:
            N, Ff = v[4], v[5]
            raise Stop(Status.INCONSISTENT,
                       f"kinematic constraint: no consistent mode (stick needs |F_f*| = {abs(Ff):.6g} N "
                       f"> mu_s |N| = {self.mu_s * abs(N):.6g} N and neither slip direction "
                       f"accelerates away) {where}")
        what = ("no slip mode in the direction of F_f*" if m == law.NO_SLIP_IN_DIRECTION
                else "both slip directions")
        raise Stop(Status.INCONSISTENT,
                   f"kinematic constraint at the end of stick: {what} consistent {where}")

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

    def _maps(self, mode: Mode) -> tuple[NDArray, ...] | VelocitySlip:
        """Affine maps of a mode: ``(A, b, Mz, cz, G, g0)`` with the state rate ``f = A x + b``,
        the consistent ``z = Mz x + cz`` and the guards ``g = G x + g0``; for a slip mode
        with mu(v) a :class:`._dae.VelocitySlip` instead.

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
                if sys.velocity_dependent:
                    maps = self._mode_maps[mode] = VelocitySlip(sys, mode.sigma, coef[:, :2])
                    return maps
                Ff = (np.zeros(2 * n), 0.0)
            else:
                m = self.mu_s * mode.sN
                coef = np.array([[0.0, m, -1.0], [0.0, m, 1.0]])
                Ff = (Mx[n + 1], c[n + 1])
            P = np.vstack([Lw, Mx[n], Ff[0]])
            A, b = sys.rate_map(mode.kind, mode.sigma)
            maps = self._mode_maps[mode] = (A, b, Mx, c, coef @ P, coef @ np.array([w0, c[n], Ff[1]]))
        return maps

    def record_switch(self, t: float, old: Mode, new: Mode, row: int, x: NDArray) -> None:
        """Book a mode switch at ``(t, x)`` by guard ``row``; stop on chattering or at ``max_events``."""
        self.events.append((t, old.name, new.name))
        self.switches.append((t, old, new, row, x))
        self.stats["segments"] += 1
        recent = self._recent
        recent.append(t)
        if len(recent) == self.zeno_count and t - recent[0] < self.zeno_window:
            raise Stop(Status.ZENO,
                       f"accumulation of events (Zeno-like chattering): {self.zeno_count} mode "
                       f"switches within {t - recent[0]:.3g} s, last {old.name} -> {new.name} "
                       f"at t = {t:.9g} s, state {_state_text(self.sys, x)}")
        if len(self.events) >= self.max_events:
            raise Stop(Status.MAX_EVENTS,
                       f"max_events = {self.max_events} mode switches reached at t = {t:.9g} s "
                       f"in mode {new.name}; raise max_events to continue")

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
    def run(self, x0: NDArray, t_end: float, trace: Trace) -> tuple[int, str]:
        """Integrate from ``x0`` at t = 0 to ``t_end`` [s], appending samples to ``trace``.

        Returns the status code and the message.
        """
        start = time.perf_counter()
        h_out, stats = self.h_out, self.stats
        chain = getattr(self.propagator, "chain", None)
        t, x = 0.0, np.asarray(x0, dtype=float)
        H_pred = np.full(2, 64 * h_out)  # first horizons of slip and stick, then HORIZON x the last one
        H_max = MAX_OUTPUTS * h_out
        # the grid (spacing between h_out / 2 and h_out) and the switches; grown if needed
        trace.reserve(int(min(1.5 * t_end / h_out, 1e7)) + 4096)
        try:
            mode = self.start_mode = self.initial_mode(x, t)
            maps = self._maps(mode)
            z = _consistent(maps, x)
            trace.add_row(t, x, z, mode.code)
            seg_start = t
            H = H_pred[int(mode.kind == "stick")]
            while t < t_end * (1 - 1e-15):
                if chain is not None:  # segments in compiled code, with the same decisions (._law)
                    row, mode, t_prev, t, H, seg_start = chain(self, mode, t, H, seg_start, t_end, H_pred,
                                                               trace)
                    maps = self._maps(mode)
                    _, x, z = trace.last()
                    z = z[: self.sys.n + (2 if mode.kind == "stick" else 1)]
                    if row is None:
                        self._budget(mode, t, x, start)
                        continue
                else:
                    H, K = law.grid(H, t, t_end, H_max, h_out)
                    row = self.propagator.advance(mode, maps, t, x, z, H, K, stats, trace)
                    t_prev = t
                    t, x, z = trace.last()
                    z = z[: self.sys.n + (2 if mode.kind == "stick" else 1)]
                    if row is None:
                        H = 2 * H
                        self._budget(mode, t, x, start)
                        continue
                new = self._after(mode, row, x, t)
                H_new = law.horizon_after(H, t, t_prev, seg_start, new != mode, h_out)
                if new != mode:
                    self.record_switch(t, mode, new, row, x.copy())
                    H_pred[int(mode.kind == "stick")] = H_new
                    seg_start = t
                    mode = new
                    maps = self._maps(mode)
                    z = _consistent(maps, x)
                    trace.add_row(t, x, z, mode.code)
                    H = H_pred[int(mode.kind == "stick")]
                else:
                    H = H_new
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
                K: int, stats: dict, trace: Trace) -> int | None:
        """Integrate ``mode`` from ``(x, z)`` at ``t`` [s] over ``H`` [s] with ``K`` output intervals.

        Appends the samples after ``t`` to ``trace`` up to the first guard crossing,
        which is the last sample, and returns the guard's row (None when no guard
        crosses: then the samples end at ``t + H``). The crossing is the first sign
        change of a guard on the grid, located by safeguarded Newton iteration on the
        cubic Hermite interpolant of the states.
        """
        flow = maps if isinstance(maps, VelocitySlip) else AffineMode(*maps)
        f = flow.rate(x)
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
        Gv = flow.guards(X, Z)
        g0 = flow.guards(x[:, None], z[:, None])[:, 0]
        bad = np.flatnonzero(Gv.min(axis=0) < 0)
        k_neg = int(bad[0]) if bad.size else K
        dip = _first_dip(flow, x, f, g0, X, Gv, h, k_neg)
        if dip is None and not bad.size:
            trace.add(tg, X.T, Z.T, mode.code)
            return None
        # bracket [k-1, k] (k = 0: the segment start); the zero is in its fraction [0, s_end]
        k, row, s_end, g_end = (k_neg, -1, 1.0, 0.0) if dip is None else dip
        if k == 0:
            xa, ta, fa, ga = x, t, f, g0
        else:
            xa, ta, ga = X[:, k - 1], float(tg[k - 1]), Gv[:, k - 1]
            fa = flow.rate(xa)
        xb, gb = X[:, k], Gv[:, k]
        fb = flow.rate(xb)
        if row < 0:  # a sign change: the guard that crosses first (linear estimate)
            rows = [r for r in (0, 1) if gb[r] < 0]
            row = min(rows, key=lambda r: ga[r] / (ga[r] - gb[r]) if ga[r] > gb[r] else 0.0)
        # the affine guard along the cubic Hermite interpolant of the state is the Hermite
        # interpolant of its values and rates: locate its root there (for N with mu(v), the
        # Hermite interpolant of its values and rates, within the interpolation error). For a
        # dip, the interpolant on [0, s_end] (s_end its minimum, g_end < 0 there, zero slope)
        ra, rb = flow.guard_gradient(xa)[row] @ fa, flow.guard_gradient(xb)[row] @ fb
        if dip is None:
            s = hermite.root_bracketed(max(ga[row], 0.0), gb[row], ra * h, rb * h, 1e-14 / h)
        else:
            s = s_end * hermite.root_bracketed(ga[row], g_end, ra * h * s_end, 0.0, 1e-14 / (h * s_end))
        te = ta + s * h
        xe = hermite.interpolate(s, h, xa, xb, fa, fb)
        if isinstance(flow, AffineMode):
            za = z if k == 0 else Z[:, k - 1]
            te, xe = self._refine(mode, flow, row, ta, xa, za, fa, te, xe, h, stats)
        ze = flow.z(xe)
        trace.add(np.append(tg[:k], te), np.vstack([X[:, :k].T, xe]), np.vstack([Z[:, :k].T, ze]), mode.code)
        return row

    def _refine(self, mode: Mode, flow: AffineMode, row: int, ta: float, xa: NDArray, za: NDArray,
                fa: NDArray, te: float, xe: NDArray, h: float, stats: dict) -> tuple[float, NDArray]:
        """A switch located on the interpolant, re-located on IDAS's solution where it is shallow.

        The guard's interpolation error, ``|G A^3 f| h^4 / 384`` (the fourth derivative
        of an affine mode's state is ``A^3 f``), over its rate ``G f`` is the error in
        time of the located zero: ~(omega h)^4 / 384 / |lambda|_max unless the guard
        crosses at a shallow angle, near a tangency. Where it exceeds
        ``max(REFINE, REFINE_RTOL rtol) / |lambda|_max`` (far above IDAS's own error in
        time, so ordinary crossings are left alone), Newton steps on the guard of the state integrated
        from the bracket's start (one short IDAS call each) move the zero onto IDAS's
        solution.
        """
        G, g0, A = flow.G[row], flow.g0[row], flow.A
        fe = flow.rate(xe)
        slope = float(G @ fe)
        err = abs(float(G @ (A @ (A @ (A @ fe))))) * h ** 4 / 384
        limit = max(REFINE, REFINE_RTOL * self.sys.rtol) / self.sys.lam_max  # [s]
        if not (err > limit * abs(slope) and te > ta):
            return te, xe
        for i in range(REFINE_STEPS):
            X, _, steps = self.sys.solve(mode.kind, 1, xa, za, te - ta, mode.sigma, fa)
            stats["integrator_calls"] += 1
            stats["steps"] += steps
            xe = X[:, 0]  # the state at te: (te, xe) stay a pair whatever ends the loop
            slope = float(G @ flow.rate(xe))
            step = -(float(G @ xe) + g0) / slope if slope != 0 else 0.0
            if abs(step) < 1e-3 * limit or i == REFINE_STEPS - 1 or te + step <= ta:
                break
            te += step
        return te, xe


#: a switch located on the interpolant is re-located on IDAS's solution when its time error is estimated
#: above max(REFINE, REFINE_RTOL rtol) / |lambda|_max [s] (IdasPropagator._refine)
REFINE, REFINE_RTOL = 1e-9, 100.0
#: IDAS calls of that re-location at most (Newton from the interpolant's zero: 2-3 suffice)
REFINE_STEPS = 5
#: a guard's Hermite interpolant dipping below zero between non-negative samples is a double crossing
#: when its minimum is below -DIP_RTOL times the interval's guard data (values and rates times h)
DIP_RTOL = 1e-12


def _first_dip(flow, x: NDArray, f: NDArray, g0: NDArray, X: NDArray, Gv: NDArray, h: float,
               k_neg: int) -> tuple[int, int, float, float] | None:
    """The first double crossing of a guard between two non-negative grid samples before ``k_neg``.

    A guard that dips below zero and comes back within one output interval changes
    no sign on the grid (a short stick phase or a grazing contact, which the exact
    backend's search finds). Candidates: the intervals next to a discrete local
    minimum of a guard's samples (a smooth guard's interior minimum lies in one of
    those), tested with the cubic Hermite interpolant of its values and rates
    (:func:`._hermite.minimum`). Returns ``(k, row, s_min, g_min)``: the interval
    ``[k - 1, k]`` of the samples (k = 0: from the start ``x``), the guard, the
    fraction of the interval at the interpolant's minimum and its value there; or None.
    """
    if k_neg == 0:
        return None
    best = None
    rates = None
    if isinstance(flow, AffineMode):  # the guards' rates at every sample at once, for the bound below
        S = np.hstack([x[:, None], X[:, :k_neg]])
        rates = np.abs(flow.G @ (flow.A @ S + flow.b[:, None])) * h
    for r in (0, 1):
        g = np.concatenate([[g0[r]], Gv[r, :k_neg]])  # sample i + 1 is X[:, i]
        low = np.ones(g.size, dtype=bool)
        low[1:] &= g[1:] <= g[:-1]
        low[:-1] &= g[:-1] <= g[1:]
        ends = np.unique(np.concatenate([np.flatnonzero(low), np.flatnonzero(low) + 1]))
        ends = ends[(ends >= 1) & (ends < g.size)]
        if rates is not None:
            # the interpolant on [j - 1, j] is at least min(g) - 4/27 (|d_a| + |d_b|) (its rate weights
            # s (1 - s)^2 and s^2 (1 - s) are at most 4/27): only there can it dip below zero (twice the
            # bound, so that the rates' rounding here cannot drop an interval the test below keeps)
            d = rates[r]
            near = np.minimum(g[ends - 1], g[ends]) <= 2 * (4 / 27) * (d[ends - 1] + d[ends])
            ends = ends[near]
        for j in ends:  # interval [j - 1, j] of g = [X index j - 2, j - 1]
            if best is not None and j - 1 >= best[0]:
                break
            ga, gb = g[j - 1], g[j]
            if not (ga > 0 and gb >= 0):
                continue
            xa = x if j == 1 else X[:, j - 2]
            fa = f if j == 1 else flow.rate(xa)
            xb = X[:, j - 1]
            fb = flow.rate(xb)
            da = float(flow.guard_gradient(xa)[r] @ fa) * h
            db = float(flow.guard_gradient(xb)[r] @ fb) * h
            s, gmin = hermite.minimum(ga, gb, da, db)
            if gmin < -DIP_RTOL * (abs(ga) + abs(gb) + abs(da) + abs(db)):
                best = (j - 1, r, s, gmin)
                break
    return best


def _consistent(maps: tuple[NDArray, ...] | VelocitySlip, x: NDArray) -> NDArray:
    """Consistent algebraic unknowns at ``x`` from a mode's maps (:meth:`HybridRun._maps`)."""
    return maps.z(x) if isinstance(maps, VelocitySlip) else maps[2] @ x + maps[3]


def integrate_hybrid(system: System, x0: NDArray, t_end: float, *, max_events: int,
                     h_out: float, max_steps: int = 10**7, max_wall_s: float = np.inf,
                     backend: str = "idas", progress: Callable[[float], None] | None = None) -> dict:
    """Run the hybrid simulation from deviation state ``x0`` (stacked order) to ``t_end`` [s].

    The stick law holds up to the drive's ``mu_s`` (``system.mu_s``).

    ``backend`` picks the segment propagator: "idas" (:class:`IdasPropagator`) or
    "exact" (:class:`._exact.ExactPropagator`, affine modes in closed form).

    Returns a dict: ``t`` (M,), ``x`` (M, 2n), ``z`` (M, n + 2) = (a, N, F_f), ``mode``
    (M,) codes, ``events``, ``stats``, ``status``, ``message``, ``wall_s``.
    """
    start = time.perf_counter()
    propagator = ExactPropagator(system) if backend == "exact" else IdasPropagator(system)
    run = HybridRun(system, max_events=max_events, h_out=h_out, max_steps=max_steps,
                    max_wall_s=max_wall_s, propagator=propagator, progress=progress)
    trace = Trace(system.n)
    status, message = run.run(x0, t_end, trace)
    t, x, z, mode = trace.arrays()
    events, grazes = fold_grazes(run.events, t, mode, GRAZE / system.lam_max)
    stats = {**run.stats, "grazes": len(grazes), "graze_times_s": grazes}
    return {"t": t, "x": x, "z": z, "mode": mode, "events": events, "stats": stats,
            "status": status, "message": message, "wall_s": time.perf_counter() - start}


#: a phase shorter than GRAZE / |lambda|_max [s] (1/50 of the output spacing) between two switches back
#: to the mode it left is a grazing contact (:func:`fold_grazes`)
GRAZE = 1e-3


def fold_grazes(events: list[tuple[float, str, str]], t: NDArray, mode: NDArray,
                graze_s: float) -> tuple[list[tuple[float, str, str]], list[float]]:
    """The events with grazing contacts folded: a phase shorter than ``graze_s`` [s] between two switches.

    A guard that touches zero (a double zero: the sliding velocity just reaching
    zero, the stick limit just reached) or dips below it by less than the backends
    resolve gives a phase, entered and left again, of a length that depends on
    rounding and on the integrator's interpolation error: the exact backend may
    find a stick phase of 1e-10 s where IDAS finds none. Such a phase (mode A ->
    B -> A within ``graze_s``) is one grazing contact on both backends: its two
    switches are no events and its samples carry the code of A (``mode``, changed
    in place); the start time of each is listed. The driver's own record of the
    switches (``HybridRun.switches``, for the flow's derivatives) keeps them.

    Parameters
    ----------
    events : list of (time [s], mode left, mode entered)
    t : ndarray (M,), [s]
        Sample times.
    mode : ndarray (M,)
        Sample mode codes (:data:`.result.MODE_NAMES`).
    graze_s : float, [s]
        Longest phase folded.

    Returns
    -------
    events : list
        The events without the folded pairs.
    grazes : list of float, [s]
        Start times of the folded phases.
    """
    codes = {name: code for code, name in MODE_NAMES.items()}
    kept: list[tuple[float, str, str]] = []
    grazes: list[float] = []
    for ev in events:
        if kept and ev[2] == kept[-1][1] and ev[1] == kept[-1][2] and ev[0] - kept[-1][0] < graze_s:
            t0 = kept.pop()[0]
            inside = (t >= t0) & (t <= ev[0]) & (mode == codes[ev[1]])
            mode[inside] = codes[ev[2]]
            grazes.append(t0)
        else:
            kept.append(ev)
    return kept, sorted(grazes)
