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
        return _conjugates_folded(lam, np.zeros(N, dtype=np.int64), E * d[None, :, None] / d[None, None, :],
                                  tol)
    terms: list[tuple[complex, int, NDArray]] = []
    _split(Mb.astype(complex), np.eye(N, dtype=complex), np.eye(N, dtype=complex), tol, terms)
    mu = np.array([t[0] for t in terms])
    E = np.array([t[2] for t in terms]) * d[None, :, None] / d[None, None, :]
    return _conjugates_folded(mu, np.array([t[1] for t in terms], dtype=np.int64), E, tol)


def _conjugates_folded(mu: NDArray, pw: NDArray, E: NDArray, tol: float) -> tuple[NDArray, NDArray, NDArray]:
    """The terms with each conjugate pair folded into one: ``Re(E e + conj(E) conj(e)) = Re(2 E e)``.

    ``M`` is real, so its terms come in conjugate pairs up to rounding; a pair (exponents
    within ``tol``, same power, coefficient matrices conjugate to 1e-9 of the largest) is
    kept once, with the exponent of positive imaginary part and twice the mean
    coefficient. Every use of the terms takes the real part of their sum, which halves the
    work of evaluating a guard or a state along a segment.
    """
    scale = np.abs(E).max()
    keep, used = [], np.zeros(mu.size, dtype=bool)
    for i in np.argsort(-mu.imag, kind="stable"):
        if used[i]:
            continue
        used[i] = True
        if mu[i].imag > tol:
            partner = [j for j in range(mu.size) if not used[j] and pw[j] == pw[i]
                       and abs(mu[j] - np.conj(mu[i])) <= tol
                       and np.abs(E[j] - np.conj(E[i])).max() <= 1e-9 * scale]
            if partner:
                j = partner[0]
                used[j] = True
                keep.append((0.5 * (mu[i] + np.conj(mu[j])), pw[i], E[i] + np.conj(E[j])))
                continue
        keep.append((mu[i], pw[i], E[i]))
    return (np.array([k[0] for k in keep]), np.array([k[1] for k in keep], dtype=np.int64),
            np.array([k[2] for k in keep]))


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

    def exponential(self, tau: float) -> NDArray:
        """``exp(M tau)`` (2n + 1, 2n + 1) of the augmented ``M = [[A, b], [0, 0]]`` after ``tau`` [s].

        ``(x(tau), 1) = exp(M tau) (x0, 1)``: its upper left block is :meth:`transition`.
        """
        phi = np.exp(self.mu * tau) * tau ** self.pw.astype(float)
        return np.real(np.tensordot(phi, self.E, axes=1))

    def transition(self, tau: float) -> NDArray:
        """State transition matrix ``d x(tau) / d x0 = exp(A tau)`` (2n, 2n) after ``tau`` [s] in the mode."""
        return self.exponential(tau)[: self.nx, : self.nx]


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
    from ._hybrid import HybridRun, Trace

    run = HybridRun(system, mu_s=mu_s, max_events=max_events, h_out=system.h_out,
                    propagator=ExactPropagator(system))
    trace = Trace(system.n)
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


class ExactPropagator:
    """Segment propagator of the hybrid driver from the closed form of each mode.

    Its :meth:`chain` runs segment after segment in compiled code
    (:func:`._guards.chain`), taking the driver's decisions through the same compiled
    functions as the driver (:mod:`._law`), and hands every mode switch back to the
    driver's bookkeeping.

    Parameters
    ----------
    system : System
        The model's affine maps.
    """

    name = "exact"
    step_name = "closed-form output intervals"
    #: segment calls per :meth:`chain` at most (the driver checks the wall-time budget in between)
    CALLS = 64

    def __init__(self, system: System) -> None:
        self.sys = system
        n = system.n
        N = 2 * n
        T = N + 1  # terms of a mode's closed form at most
        #: the Poincare section of SimulationResult.poincare: the screw rate deviation y_theta' = 0
        self.section = n + system.model.coordinates.index("theta")
        self._cross = np.empty(MAX_CROSSINGS)
        # per mode number (_law.MODE_INDEX), filled when the mode is first entered (per run: the stick
        # guards depend on mu_s); a closed form with fewer terms uses the first ``_nt`` of them
        self._Ec = np.zeros((6, T, 3 + N, N + 1), dtype=complex)
        self._Mza = np.zeros((6, N + 1, n + 2))
        self._nz = np.zeros(6, dtype=np.int64)
        self._nt = np.zeros(6, dtype=np.int64)
        self._mu = np.zeros((6, T), dtype=complex)
        self._pw = np.zeros((6, T), dtype=np.int64)
        self._ready = np.zeros(6, dtype=np.bool_)
        self._switches = np.empty((self.CALLS, 5))

    def _prepare(self, mode, maps) -> None:
        """The tables of ``mode``: guard 0, guard 1, the section variable and the states times ``E_k``."""
        i = mode.index
        if self._ready[i]:
            return
        A, b, Mz, cz, G, g0 = maps
        flow = mode_flow(self.sys, mode.kind, float(mode.sigma))
        nx, k = flow.nx, flow.mu.size
        rows = np.zeros((3 + nx, nx + 1))
        rows[:2, :nx], rows[:2, nx] = G, g0
        rows[2, self.section] = 1.0
        rows[3:, :nx] = np.eye(nx)
        self._Ec[i, :k] = np.einsum("ij,kjl->kil", rows, flow.E)
        self._mu[i, :k], self._pw[i, :k] = flow.mu, flow.pw
        self._Mza[i, :, : cz.size] = np.vstack([Mz.T, cz])
        self._nz[i], self._nt[i] = cz.size, k
        self._ready[i] = True

    def chain(self, run, mode, t: float, H: float, seg_start: float, t_end: float, H_pred: NDArray,
              trace) -> tuple:
        """Segments from the last sample of ``trace`` (in ``mode`` at ``t`` [s]) until the driver is needed.

        ``run`` (the :class:`._hybrid.HybridRun`) gives the maps, the stick law's
        inputs and the budgets, and records each mode switch
        (``run.record_switch``, which may stop the run: then the trace ends at that
        switch). ``H_pred`` (2,) [s]: the predicted horizons of slip and stick,
        updated in place.

        Returns
        -------
        tuple
            ``(row, mode, t_prev, t, H, seg_start)``: the guard whose zero ends the
            trace and that the driver must decide (None if none), the mode and
            time [s] there, the start of the last call, the next horizon and the
            start of the current segment [s].
        """
        from ._hybrid import MAX_OUTPUTS, MODES, Stop

        self._prepare(mode, run._maps(mode))
        trace.reserve(MAX_OUTPUTS + MAX_CROSSINGS + 2)  # a call fits (else the chain returns for room)
        R, r0 = run.rest_map()
        left = max(run.max_events - len(run.events) - 1, 0)  # the last switch allowed is the driver's
        status, m, t, H, seg_start, size, n_sw, steps, row, t_prev = guards.chain(
            mode.index, t, H, seg_start, t_end, run.h_out, MAX_OUTPUTS * run.h_out, H_pred, self._ready,
            self._Ec, self._Mza, self._nz, self._nt, self._mu, self._pw, R, r0, run.slip_ok, run.mu_s,
            TIME_RTOL, self.section, self._cross, trace.buf, trace.size, self.CALLS, min(left, self.CALLS),
            run.max_steps - run.stats["steps"], self._switches)
        trace.size = size
        run.stats["steps"] += steps
        n, buf = self.sys.n, trace.buf
        for te, old, new, r, at in self._switches[:n_sw].tolist():
            at = int(at)
            try:
                run.record_switch(te, MODES[int(old)], MODES[int(new)], int(r), buf[at, 1: 2 * n + 1].copy())
            except Stop:
                trace.size = at + 1
                raise
        return (row if status == guards.PENDING else None), MODES[m], t_prev, t, H, seg_start
