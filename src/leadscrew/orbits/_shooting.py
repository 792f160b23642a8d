"""Shooting for periodic orbits of the hybrid stick-slip system with the mode sequence held fixed.

Internal module (the public entry is :func:`leadscrew.orbits.periodic_orbit`).

An orbit starts on the Poincare section ``y1' = 0`` crossed downwards (``y1'' < 0``: a
maximum of the screw angle deviation y1; there the screw turns at the motor speed,
``theta' = Omega``, so the point is always in slip, never in stick, where ``y1' =
-Omega``). It is a chain of pieces ``p = 0..m`` in modes ``mode_p``: piece ``p < m``
ends where its guard ``row_p`` vanishes (a mode switch), the last one (in the mode of
the first) ends back on the section. The unknowns are the start state ``x0`` (2n) and
the durations ``tau_0..tau_m``; the equations are

* ``x0`` on the section: ``e_sec . x0 = 0`` (fixes the phase);
* each switch on its guard: ``g_p[row_p](x_{p+1}) = 0`` (m equations);
* periodicity: ``x_{m+1} - x0 = 0`` (2n equations),

a square system solved by Newton's method with the exact Jacobian: ``d x_{p+1} / d x_p``
is the transition matrix of the piece and ``d x_{p+1} / d tau_p`` its state rate, the
guard's row enters through its gradient at the switch state. The pieces come from
:mod:`._pieces`, by the engine of the drive: with constant friction and T0 = F0 = 0
every mode is affine, ``x' = A x + b``, and a piece is the closed form of
:class:`leadscrew.simulation._exact.ModeFlow` (engine "exact"); with a
velocity-dependent friction coefficient mu(v) (``v_s > 0`` or ``mu_v > 0``) the slip
modes are not, and every piece is integrated by IDAS with forward sensitivities
(engine "idas"). The guards of slip are the sliding velocity (affine) and the normal
force, which with mu(v) is a nonlinear function of the state
(:class:`~leadscrew.simulation._dae.VelocitySlip` gives it and its exact gradient); the
guards of stick stay affine (``mu(0)`` is a constant).

A converged chain is only a candidate: the hybrid driver is run from ``x0`` over the
period (the exact backend for affine modes; otherwise IDAS at the tight tolerances
:data:`REFERENCE_RTOL`, :data:`REFERENCE_ATOL`, with the section crossings located on
the cubic Hermite interpolant of its samples and added to them) and must pass the same
mode sequence and return to ``x0``; its end state gives the periodicity residual.

The Floquet multipliers: the monodromy matrix is the product, in time order, of the
pieces' transition matrices and the saltation matrices of the switches
(:func:`leadscrew.simulation._exact.saltation`, with the rates of the two modes and the
guard's gradient at the switch state). It maps the flow direction
``f(x0)`` to itself (the trivial multiplier 1). The Jacobian of the Poincare map is
the monodromy projected along ``f(x0)`` onto the section and restricted to it (the
section coordinates: every state but y1'); its eigenvalues are the nontrivial
multipliers, with the trivial one removed exactly rather than by picking an
eigenvalue near 1. A stick phase holds y1' = -Omega whatever the variation: its
saltation matrix is singular (rank 2n - 1) and the multipliers include an exact zero
per collapsed direction. Those zeros are genuine (a variation along them dies in one
period), they are not the trivial multiplier, which is 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..simulation.flow import (
    ExactPropagator,
    HybridRun,
    IdasPropagator,
    Mode,
    System,
    Trace,
    VelocitySlip,
    get_system,
    hermite,
    saltation,
)
from ._pieces import ClosedFormPieces, IdasPieces

__all__: list[str] = []

#: periodicity residual (relative, per state) accepted as converged
NEWTON_TOL = 1e-12
#: Newton iterations at most
MAX_NEWTON = 40
#: Newton has converged at the pieces' noise when its residual is below FLOOR x the tolerance and the
#: full step no longer lowers it by the factor NOISE_DROP (near a solution a Newton step squares the
#: error): IDAS pieces at rtol 1e-12 leave ~1e-11 of noise, where more steps only draw other noise
FLOOR = 1e3
NOISE_DROP = 0.5
#: a multiplier of modulus below this (relative to 1) counts as collapsed by a stick phase
ZERO_MULTIPLIER = 1e-9
#: IDAS tolerances of the re-run that checks an orbit of the "idas" engine (relative; absolute on the
#: deviation states [rad, rad/s; m, m/s]); the simulated start runs at the system's own
REFERENCE_RTOL, REFERENCE_ATOL = 1e-12, 1e-14
#: that re-run's output spacing is the system's ``h_out`` over this: the driver locates a switch on the
#: cubic Hermite interpolant of its samples, whose error with mu(v) (steep near zero sliding speed) is
#: far above the linear estimate; on the Stribeck drive of studies/fig_stribeck_stick_slip.py the
#: slip -> stick switch moves by 7e-8 s at h_out and by 6e-13 s at h_out / 100 (residual 3.6e-5 and
#: 1.9e-10, at the same cost: IDAS's steps do not depend on the output grid)
REFERENCE_REFINE = 100
#: engines of the pieces' derivatives
ENGINES = ("exact", "idas")


@dataclass
class Chain:
    """A fixed mode sequence with a state on the section and the pieces' durations."""

    modes: list[Mode]
    rows: list[int]  # guard row ending piece p (len m = len(modes) - 1)
    x0: NDArray
    tau: NDArray  # (m + 1,) durations [s]


@dataclass
class Propagation:
    """A chain's pieces from its start: states ``x_0 .. x_{m+1}``, transition matrices (None
    when not asked for) and the rates at the pieces' ends."""

    states: list[NDArray]
    transitions: list[NDArray] | None
    rates: list[NDArray]


@dataclass
class Solved:
    """A converged chain with its switch states, monodromy and multipliers."""

    chain: Chain
    states: list[NDArray]  # x_0 .. x_{m+1}
    monodromy: NDArray
    poincare_jacobian: NDArray
    multipliers: NDArray  # nontrivial, largest modulus first
    trivial: complex
    iterations: int
    newton_residual: float


class Shooter:
    """The mode logic, section and pieces of one drive (a :class:`System`).

    ``engine`` (``"exact"`` or ``"idas"``, see :mod:`._pieces`) defaults to the
    closed form where every mode is affine and to IDAS sensitivities otherwise;
    ``"idas"`` on an affine drive is the second method of the closed form.
    """

    def __init__(self, system: System, mu_s: float, *, engine: str | None = None) -> None:
        self.sys = system
        self.mu_s = mu_s
        self.n = system.n
        affine = not system.velocity_dependent
        self.engine = engine if engine is not None else ("exact" if affine else "idas")
        if self.engine not in ENGINES or (self.engine == "exact" and not affine):
            raise ValueError(f"engine {self.engine!r}: one of {ENGINES}, 'exact' for affine modes only")
        self.pieces = ClosedFormPieces(system) if self.engine == "exact" else IdasPieces(system)
        self.run = HybridRun(system, mu_s=mu_s, max_events=10**6, h_out=system.h_out,
                             propagator=self._propagator(system))
        #: index of y1' (the screw rate deviation) in the stacked state
        self.sec = system.n + system.model.coordinates.index("theta")
        self.keep = [i for i in range(2 * self.n) if i != self.sec]
        #: (key, Propagation) of the last chain propagated (:meth:`propagate`)
        self._last: tuple[tuple, Propagation] | None = None

    # ------------------------------------------------------------ runs
    @staticmethod
    def _propagator(system: System) -> ExactPropagator | IdasPropagator:
        return IdasPropagator(system) if system.velocity_dependent else ExactPropagator(system)

    def simulate(self, x0: NDArray, t_end: float, *, max_events: int = 10**6, reference: bool = False):
        """Hybrid run: the exact backend where every mode is affine, else IDAS.

        On IDAS the section crossings (y1' = 0) are added to the samples, as the
        exact backend has them; ``reference=True`` (the re-run that checks an orbit)
        runs it at :data:`REFERENCE_RTOL` on an output grid :data:`REFERENCE_REFINE`
        times finer, else at the system's tolerances and grid.

        Returns ``(t, x, z, mode codes, switches, start mode, status, message)``.
        """
        system, h_out = self.sys, self.sys.h_out
        if reference and system.velocity_dependent:
            system = get_system(system.model, system.friction, REFERENCE_RTOL, REFERENCE_ATOL)
            h_out = system.h_out / REFERENCE_REFINE
        run = HybridRun(system, mu_s=self.mu_s, max_events=max_events, h_out=h_out,
                        propagator=self._propagator(system))
        trace = Trace(self.n)
        status, message = run.run(np.asarray(x0, dtype=float), float(t_end), trace)
        t, x, z, mode = trace.arrays()
        if system.velocity_dependent:
            t, x, z, mode = self._with_crossings(t, x, z, mode)
        return t, x, z, mode, run.switches, run.start_mode, status, message

    def _with_crossings(self, t: NDArray, x: NDArray, z: NDArray, mode: NDArray):
        """The samples of an IDAS run with its section crossings inserted (states on the Hermite
        interpolant of the samples, y1' = 0 exactly, z consistent; the crossings are in slip)."""
        n, s = self.n, x[:, self.sec]
        i = np.flatnonzero((t[1:] > t[:-1]) & (mode[1:] == mode[:-1]) & (s[:-1] != 0) & (s[1:] != 0)
                           & (np.sign(s[:-1]) != np.sign(s[1:])))
        if i.size == 0:
            return t, x, z, mode
        dx = self.sys.rates(x.T, z[:, :n].T).T
        h = t[i + 1] - t[i]
        u = hermite.roots(s[i], s[i + 1], dx[i, self.sec], dx[i + 1, self.sec], h)
        xc = hermite.interpolate(u[:, None], h[:, None], x[i], x[i + 1], dx[i], dx[i + 1])
        xc[:, self.sec] = 0.0
        zc = np.zeros((i.size, z.shape[1]))
        for k, j in enumerate(i):
            zc[k, : n + 1] = self.sys.consistent_z("slip", xc[k], float(mode[j]))
        return (np.insert(t, i + 1, t[i] + u * h), np.insert(x, i + 1, xc, axis=0),
                np.insert(z, i + 1, zc, axis=0), np.insert(mode, i + 1, mode[i]))

    def rate(self, mode: Mode, x: NDArray) -> NDArray:
        """State rate (2n,) [per s] of ``mode`` at ``x``."""
        maps = self.run._maps(mode)
        if isinstance(maps, VelocitySlip):
            return maps.rate(x)
        return maps[0] @ x + maps[1]

    def down_crossings(self, t: NDArray, x: NDArray, mode: NDArray) -> NDArray:
        """Sample indices where y1' crosses zero downwards (in slip; :meth:`simulate` samples them)."""
        s = x[:, self.sec]
        i = np.flatnonzero((s[:-1] > 0) & (s[1:] <= 0) & (mode[1:] != 0) & (t[1:] > t[:-1]))
        return i + 1

    # ------------------------------------------------------------ pieces
    def _guard(self, mode: Mode, row: int, x: NDArray) -> tuple[float, NDArray]:
        """Value and gradient (2n,) of guard ``row`` of ``mode`` at ``x`` (nonlinear for slip with mu(v))."""
        maps = self.run._maps(mode)
        if isinstance(maps, VelocitySlip):
            value = maps.guards(x[:, None], maps.z(x)[:, None])[row, 0]
            return float(value), maps.guard_gradient(x)[row]
        G, g0 = maps[4:6]
        return float(G[row] @ x + g0[row]), G[row]

    def propagate(self, chain: Chain, *, jacobian: bool = True) -> Propagation:
        """The chain's pieces from ``x0``: switch states, transition matrices and end rates.

        The last chain propagated is kept (by value): a converged chain is used by the
        states and multipliers of :meth:`solve`, then by the continuation's tangent and
        fold test, each of which would otherwise propagate it again. Without ``jacobian``
        the transition matrices may be absent (IDAS pieces then skip their
        sensitivities).
        """
        key = (tuple(chain.modes), tuple(chain.rows), chain.x0.tobytes(), chain.tau.tobytes())
        last = self._last
        if last is not None and last[0] == key and (last[1].transitions is not None or not jacobian):
            return last[1]
        x = chain.x0.copy()
        states, transitions, rates = [x], [], []
        for p, mode in enumerate(chain.modes):
            x, Phi, f = self.pieces.piece(mode, x, float(chain.tau[p]), jacobian=jacobian)
            states.append(x)
            transitions.append(Phi)
            rates.append(f)
        prop = Propagation(states, transitions if jacobian else None, rates)
        self._last = (key, prop)
        return prop

    def residual(self, chain: Chain, scale: NDArray, *, jacobian: bool = True):
        """Scaled residual (1 + m + 2n,), its Jacobian in the unknowns (x0, tau) (None without
        ``jacobian``), and the states."""
        n2, m = 2 * self.n, len(chain.modes) - 1
        nu = n2 + m + 1
        prop = self.propagate(chain, jacobian=jacobian)
        states = prop.states
        Dx = np.zeros((n2, nu))
        Dx[:, :n2] = np.eye(n2)
        r = np.zeros(1 + m + n2)
        J = np.zeros((1 + m + n2, nu))
        r[0] = chain.x0[self.sec] / scale[self.sec]
        J[0, self.sec] = 1.0 / scale[self.sec]
        for p, mode in enumerate(chain.modes):
            if jacobian:
                Dx = prop.transitions[p] @ Dx
                Dx[:, n2 + p] += prop.rates[p]
            if p < m:
                value, g = self._guard(mode, chain.rows[p], states[p + 1])
                gs = float(np.abs(g * scale).sum()) or 1.0
                r[1 + p] = value / gs
                J[1 + p] = g @ Dx / gs
        r[1 + m:] = (states[-1] - chain.x0) / scale
        if not jacobian:
            return r, None, states
        J[1 + m:] = (Dx - np.hstack([np.eye(n2), np.zeros((n2, m + 1))])) / scale[:, None]
        return r, J, states

    def newton(self, chain: Chain, scale: NDArray, *, tol: float = NEWTON_TOL,
               max_iter: int = MAX_NEWTON) -> tuple[Chain, int, float, str]:
        """Newton on the chain; returns the chain, iterations, final max-norm residual and a message."""
        n2 = 2 * self.n
        period = float(chain.tau.sum())
        col = np.concatenate([scale, np.full(chain.tau.size, period)])
        r, J, _ = self.residual(chain, scale)
        norm = float(np.abs(r).max())
        for it in range(1, max_iter + 1):
            try:
                step = -np.linalg.solve(J * col[None, :], r) * col
            except np.linalg.LinAlgError:
                return chain, it, norm, "singular Newton matrix (a multiplier at 1: a fold?)"
            lam, improved = 1.0, False
            for _ in range(12):
                trial = Chain(chain.modes, chain.rows, chain.x0 + lam * step[:n2],
                              chain.tau + lam * step[n2:])
                if np.all(trial.tau > 0):
                    r_t, J_t, _ = self.residual(trial, scale)
                    norm_t = float(np.abs(r_t).max())
                    if norm_t < tol:
                        improved = True
                        break
                    if lam == 1.0 and norm < FLOOR * tol and not norm_t < NOISE_DROP * norm:
                        # at the pieces' noise (FLOOR, NOISE_DROP): keep the better of the two and stop
                        if norm_t < norm:
                            chain, norm = trial, norm_t
                        return chain, it, norm, "converged (no further decrease at rounding level)"
                    if norm_t < norm:
                        improved = True
                        break
                lam /= 2
            if not improved:
                if norm < FLOOR * tol:
                    return chain, it, norm, "converged (no further decrease at rounding level)"
                return chain, it, norm, f"Newton stalled (step {it}, residual {norm:.3g})"
            chain, r, J, norm = trial, r_t, J_t, norm_t
            if norm < tol:
                return chain, it, norm, "converged"
        return chain, max_iter, norm, f"Newton did not converge in {max_iter} steps (residual {norm:.3g})"

    # ------------------------------------------------------------ Floquet
    def floquet(self, chain: Chain) -> tuple[NDArray, NDArray, NDArray, complex]:
        """Monodromy (product of transition and saltation matrices), Poincare Jacobian,
        nontrivial multipliers (largest modulus first) and the trivial multiplier."""
        n2, m = 2 * self.n, len(chain.modes) - 1
        M = np.eye(n2)
        prop = self.propagate(chain)
        states, transitions = prop.states, prop.transitions
        for p, mode in enumerate(chain.modes):
            M = transitions[p] @ M
            if p < m:
                xe = states[p + 1]
                g = self._guard(mode, chain.rows[p], xe)[1]
                M = saltation(self.rate(mode, xe), self.rate(chain.modes[p + 1], xe), g) @ M
        f0 = self.rate(chain.modes[0], states[0])
        e = np.zeros(n2)
        e[self.sec] = 1.0
        proj = np.eye(n2) - np.outer(f0, e) / float(e @ f0)
        P = (proj @ M)[np.ix_(self.keep, self.keep)]
        mult = np.linalg.eigvals(P)
        mult = mult[np.argsort(-np.abs(mult), kind="stable")]
        # the trivial multiplier: M f0 = lambda f0 with lambda = 1 for a periodic orbit
        trivial = complex(float(f0 @ (M @ f0)) / float(f0 @ f0))
        return M, P, mult, trivial

    def solve(self, chain: Chain, scale: NDArray) -> tuple[Solved | None, str]:
        """Newton, then the multipliers; None with the reason when Newton fails."""
        chain, it, norm, msg = self.newton(chain, scale)
        if not msg.startswith("converged"):
            return None, msg
        chain.x0[self.sec] = 0.0  # on the section exactly (Newton leaves ~1e-16 relative)
        states = self.propagate(chain).states
        M, P, mult, trivial = self.floquet(chain)
        return Solved(chain, states, M, P, mult, trivial, it, norm), msg

    # ------------------------------------------------------------ start
    def chain_from_run(self, t: NDArray, x: NDArray, mode: NDArray, switches: list, start_mode: Mode,
                       i0: int, i1: int) -> Chain:
        """The chain between two down-crossing samples ``i0 < i1`` of a run."""
        t0, t1 = float(t[i0]), float(t[i1])
        inside = [s for s in switches if t0 < s[0] < t1]
        before = [s for s in switches if s[0] <= t0]
        first = before[-1][2] if before else start_mode
        modes, rows, times = [first], [], [t0]
        for te, _old, new, row, _xe in inside:
            modes.append(new)
            rows.append(int(row))
            times.append(float(te))
        times.append(t1)
        modes.append(first)
        if modes[-2] != first:
            raise ValueError("the section crossing at the end is not in the mode of the start")
        tau = np.diff(times)
        # the last two entries: the final piece back to the section is in the first mode
        modes = modes[:-1]
        return Chain(modes, rows, x[i0].copy(), tau)

    def scale(self, x: NDArray) -> NDArray:
        """Per-state scale of an orbit's samples (the largest deviation), floored."""
        s = np.abs(x).max(axis=0)
        return np.maximum(s, 1e-9 * max(float(s.max()), 1e-300))
