"""Exact propagation of the affine modes: closed-form segments, guards located without misses.

Internal module (the public entry is :func:`leadscrew.simulation.simulate` with
``backend="exact"``). With constant friction and T0 = F0 = 0 every mode is affine in
the deviation coordinates, ``x' = A x + b`` (``System.rate_map``), so a segment from
``x0`` is ``(x, 1)(tau) = exp(M tau) (x0, 1)`` with the augmented matrix
``M = [[A, b], [0, 0]]``. :class:`ModeFlow` writes ``exp(M tau)`` once per mode as

    exp(M tau) = sum_k E_k exp(mu_k tau) tau^p_k

from a spectral decomposition of ``M``: its eigenvectors where they are well
conditioned, otherwise (a defective ``M``: in stick the stuck coordinate drifts at a
constant rate, a Jordan block at zero) a Schur form whose clusters of (nearly) equal
eigenvalues are split off by a Sylvester equation and written as ``exp(mu tau)``
times the polynomial of their nilpotent part. The states on the output grid, at the
mode switches and on the Poincare section are values of this closed form, and each
guard along a segment is an exponential polynomial whose zeros :mod:`._guards` finds
with a proof that none comes earlier. :class:`ExactPropagator` is the segment
propagator of the hybrid driver (:class:`._hybrid.HybridRun`), which keeps the mode
logic. The flow's derivatives for periodic orbits: :meth:`ModeFlow.transition` (the
state transition matrix ``exp(A tau)`` of a segment), :func:`saltation` (the jump
of the variations at a switch) and :func:`flow_jacobian` (their product along a run).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from math import factorial

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from . import _guards as guards
from ._dae import System

__all__: list[str] = []

#: eigenvector matrices with a larger condition number are not used (Schur with clusters instead)
COND_MAX = 1e8
#: eigenvalues closer than this times sqrt(eps |M|) form a cluster (a Jordan block perturbed by the
#: rounding of M's entries spreads its eigenvalues by about sqrt(eps |M|))
CLUSTER = 1e3
#: resolution of the located switches, relative to the time [s] (the issue's 1e-12)
TIME_RTOL = 1e-12
#: section crossings stored per segment call at most (a call spans ~16 periods of the fastest mode)
MAX_CROSSINGS = 4096


def spectral_terms(M: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """``(mu, pw, E)`` with ``exp(M tau) = sum_k E_k exp(mu_k tau) tau^pw_k`` (complex, real sum).

    Parameters
    ----------
    M : ndarray (N, N)
        A real square matrix [1/s].

    Returns
    -------
    mu : complex ndarray (K,), [1/s]
        Exponents (the eigenvalues; a cluster's mean for its polynomial terms).
    pw : int ndarray (K,)
        Powers of tau (0 but in clusters).
    E : complex ndarray (K, N, N)
        Coefficient matrices.
    """
    N = M.shape[0]
    # balanced first (a diagonal similarity): the models' matrices mix stiffnesses ~1e8 with ones
    Mb, D = sla.matrix_balance(M, permute=False)
    d = np.diag(D)
    lam, V = np.linalg.eig(Mb)
    tol = CLUSTER * np.sqrt(np.finfo(float).eps * max(np.abs(Mb).sum(axis=0).max(), 1e-300))
    close = np.abs(lam[:, None] - lam[None, :]) <= tol
    if close.sum() == N and np.linalg.cond(V) <= COND_MAX:
        W = np.linalg.inv(V)
        E = V.T[:, :, None] * W[:, None, :]
        return lam, np.zeros(N, dtype=np.int64), E * d[None, :, None] / d[None, None, :]
    terms: list[tuple[complex, int, NDArray]] = []
    _split(Mb.astype(complex), np.eye(N, dtype=complex), np.eye(N, dtype=complex), tol, terms)
    mu = np.array([t[0] for t in terms])
    E = np.array([t[2] for t in terms]) * d[None, :, None] / d[None, None, :]
    return mu, np.array([t[1] for t in terms], dtype=np.int64), E


def _split(T: NDArray, V: NDArray, W: NDArray, tol: float, terms: list) -> None:
    """Terms of ``V exp(T tau) W``: the cluster of the first eigenvalue split off, then the rest."""
    lam = np.linalg.eigvals(T)
    center = lam[np.argmax(np.sum(np.abs(lam[:, None] - lam[None, :]) <= tol, axis=1))]
    S, Q, k = sla.schur(T, output="complex", sort=lambda z: abs(z - center) <= tol)
    T11, T12, T22 = S[:k, :k], S[:k, k:], S[k:, k:]
    # S = [[I, Y], [0, I]] diag(T11, T22) [[I, -Y], [0, I]] with T11 Y - Y T22 = -T12
    Y = sla.solve_sylvester(T11, -T22, -T12) if k < S.shape[0] else np.zeros((k, 0))
    V1, W1 = V @ Q[:, :k], np.hstack([np.eye(k), -Y]) @ Q.conj().T @ W
    mu = complex(np.mean(np.diag(T11)))
    # the cluster: exp(mu tau) sum_j Nil^j tau^j / j! with Nil strictly upper triangular (the
    # spread of the diagonal about mu is rounding, see CLUSTER)
    Nil, P = np.triu(T11, 1), np.eye(k, dtype=complex)
    for j in range(k):
        if j and not np.any(P):
            break
        terms.append((mu, j, V1 @ P @ W1 / factorial(j)))
        P = P @ Nil
    if k < S.shape[0]:
        V2, W2 = V @ Q @ np.vstack([Y, np.eye(S.shape[0] - k)]), Q[:, k:].conj().T @ W
        lam2, R = np.linalg.eig(T22)
        ok = np.all(np.sum(np.abs(lam2[:, None] - lam2[None, :]) <= tol, axis=1) == 1)
        if ok and np.linalg.cond(R) <= COND_MAX:
            Ri = np.linalg.inv(R)
            for i in range(lam2.size):
                terms.append((lam2[i], 0, np.outer(V2 @ R[:, i], Ri[i] @ W2)))
        else:
            _split(T22, V2, W2, tol, terms)


class ModeFlow:
    """Closed form of one affine mode ``x' = A x + b``.

    Parameters
    ----------
    A : ndarray (2n, 2n), [1/s]
    b : ndarray (2n,), [units of x per s]
    """

    def __init__(self, A: NDArray, b: NDArray) -> None:
        nx = A.shape[0]
        M = np.zeros((nx + 1, nx + 1))
        M[:nx, :nx], M[:nx, nx] = A, b
        self.A, self.b, self.nx = A, b, nx
        self.mu, self.pw, self.E = spectral_terms(M)

    def states(self, x0: NDArray, tau: NDArray) -> NDArray:
        """Dense output: the states (M, 2n) at times ``tau`` (M,) [s] after the start at ``x0``."""
        U = np.ascontiguousarray(self.E[:, : self.nx] @ np.append(x0, 1.0))
        out = np.empty((tau.size, self.nx))
        guards.evaluate(U, self.mu, self.pw, np.ascontiguousarray(tau, dtype=float), out)
        return out

    def transition(self, tau: float) -> NDArray:
        """State transition matrix ``d x(tau) / d x0 = exp(A tau)`` (2n, 2n) after ``tau`` [s] in the mode."""
        phi = np.exp(self.mu * tau) * tau ** self.pw.astype(float)
        return np.real(np.tensordot(phi, self.E, axes=1))[: self.nx, : self.nx]


@lru_cache(maxsize=256)
def mode_flow(system: System, kind: str, sigma: float) -> ModeFlow:
    """The closed form of mode (kind, sigma) of a system, built once (``System.rate_map``)."""
    return ModeFlow(*system.rate_map(kind, sigma))


def saltation(f_minus: NDArray, f_plus: NDArray, grad: NDArray) -> NDArray:
    """Saltation matrix of a switch: variations after = ``S`` @ variations before.

    At a switch on the guard ``grad @ x + const = 0`` reached with the state rate
    ``f_minus`` and left with ``f_plus`` (the state is continuous),
    ``S = I + (f_plus - f_minus) grad^T / (grad @ f_minus)``: a variation ``dx``
    moves the switching time by ``-grad @ dx / (grad @ f_minus)``, during which the
    state moves with the other rate.

    Parameters
    ----------
    f_minus, f_plus : ndarray (2n,)
        State rates before and after the switch [per s].
    grad : ndarray (2n,)
        Gradient of the guard that fired.

    Returns
    -------
    ndarray (2n, 2n)
    """
    return np.eye(f_minus.size) + np.outer(f_plus - f_minus, grad) / float(grad @ f_minus)


def flow_jacobian(system: System, x0: NDArray, t_end: float, *, mu_s: float,
                  max_events: int = 100_000) -> tuple[NDArray, NDArray, list]:
    """Derivative of the flow map ``x0 -> x(t_end)`` of a stick-slip run, through its mode switches.

    The product, in time order, of the segments' transition matrices
    (:meth:`ModeFlow.transition`) and the switches' saltation matrices
    (:func:`saltation`, with the gradient of the guard that fired), valid while a
    small variation of ``x0`` keeps the sequence of modes.

    Parameters
    ----------
    system : System
        The model's affine maps.
    x0 : ndarray (2n,)
        Start state (deviation coordinates, stacked order: positions, then rates).
    t_end : float, [s]
        End time.
    mu_s : float, [-]
        Static friction coefficient.
    max_events : int
        Mode switches allowed.

    Returns
    -------
    D : ndarray (2n, 2n)
        ``d x(t_end) / d x0``.
    x_end : ndarray (2n,)
        The state at ``t_end``.
    switches : list
        Per switch (time [s], mode left, mode entered, guard row, state).

    Raises
    ------
    RuntimeError
        When the run does not reach ``t_end`` (its message says why).
    """
    from ._hybrid import HybridRun, _Trace

    run = HybridRun(system, mu_s=mu_s, max_events=max_events, h_out=system.h_out,
                    propagator=ExactPropagator(system))
    trace = _Trace(system.n)
    status, message = run.run(np.asarray(x0, dtype=float), float(t_end), trace)
    if status != 0:
        raise RuntimeError(message)
    D, t, mode = np.eye(2 * system.n), 0.0, run.start_mode
    for te, old, new, row, xe in run.switches:
        before, after = mode_flow(system, old.kind, old.sigma), mode_flow(system, new.kind, new.sigma)
        grad = run._maps(old)[4][row]
        S = saltation(before.A @ xe + before.b, after.A @ xe + after.b, grad)
        D = S @ before.transition(te - t) @ D
        t, mode = te, new
    D = mode_flow(system, mode.kind, mode.sigma).transition(t_end - t) @ D
    return D, trace.last()[1].copy(), run.switches


@dataclass
class _ModeData:
    """A mode's closed form with its guard, section and state coefficient rows, taken once."""

    flow: ModeFlow
    Ec: NDArray  # (K, 3 + 2n, 2n + 1): guard 0, guard 1, the Poincare section variable and the states
    Mza: NDArray  # consistent algebraic unknowns z = (x, 1) @ Mza
    code: float  # the mode code stored per sample


class ExactPropagator:
    """Segment propagator of the hybrid driver from the closed form of each mode.

    Parameters
    ----------
    system : System
        The model's affine maps.
    """

    name = "exact"
    step_name = "closed-form output intervals"

    def __init__(self, system: System) -> None:
        self.sys = system
        n = system.n
        #: the Poincare section of SimulationResult.poincare: the screw rate deviation y_theta' = 0
        self.section = n + system.model.coordinates.index("theta")
        self._data: dict = {}
        self._cross = np.empty(MAX_CROSSINGS)

    def _mode_data(self, mode, maps) -> _ModeData:
        data = self._data.get(mode)  # per run: the stick guards depend on mu_s
        if data is None:
            A, b, Mz, cz, G, g0 = maps
            flow = mode_flow(self.sys, mode.kind, float(mode.sigma))
            nx = flow.nx
            rows = np.zeros((3 + nx, nx + 1))
            rows[:2, :nx], rows[:2, nx] = G, g0
            rows[2, self.section] = 1.0
            rows[3:, :nx] = np.eye(nx)
            Ec = np.ascontiguousarray(np.einsum("ij,kjl->kil", rows, flow.E))
            data = self._data[mode] = _ModeData(flow, Ec, np.vstack([Mz.T, cz]), float(mode.code))
        return data

    def advance(self, mode, maps, t: float, x: NDArray, z: NDArray, H: float, K: int, stats: dict,
                trace) -> int | None:
        """Propagate ``x`` at ``t`` [s] in ``mode`` over at most ``H`` [s] with ``K`` output intervals.

        Appends the samples after ``t`` to ``trace`` (a :class:`._hybrid._Trace`) up to the
        first guard zero, which is the last sample, and returns the guard's row (None
        when there is none in ``(t, t + H]``: then the samples end at ``t + H``). The
        section crossings before it are samples (the section variable exactly zero
        there), so that the Poincare points are values of the closed form.
        """
        data = self._data.get(mode) or self._mode_data(mode, maps)
        flow = data.flow
        trace.reserve(K + MAX_CROSSINGS + 1)
        count, row = guards.segment(x, data.Ec, data.Mza, flow.mu, flow.pw, t, H, K,
                                    TIME_RTOL * max(t + H, H / K), self.section, self._cross, trace.buf,
                                    trace.size, data.code)
        trace.size += count
        stats["steps"] += K
        return None if row < 0 else row
