"""Smooth-friction backend: sgn(N w) replaced by tanh(N w / (eps |N_0|)), one IDAS call, no events.

The friction force is ``mu(|v|) tanh(N w / (eps |N_0|)) N``: the model's residual with
its friction law mu(v) (constant with the chapter's defaults) and the smooth sign.

The cross-check of the hybrid simulator: as the regularization width ``eps`` (in
units of the sliding velocity, rad/s for the book's law) shrinks, its solution
approaches the hybrid one (stick becomes a very slow creep, |w| of order eps).
Internal module (the public entry is :func:`leadscrew.simulation.simulate`).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ._dae import System
from .result import Status

__all__: list[str] = []


#: Output intervals per IDAS call (the callers' rule: a call spans at most this many h_out).
CHUNK_OUTPUTS = 2048


def integrate_regularized(system: System, x0: NDArray, t_end: float, *, eps: float, h_out: float,
                          max_wall_s: float = np.inf,
                          progress: Callable[[float], None] | None = None) -> dict:
    """Integrate the regularized DAE from deviation state ``x0`` (stacked order) to ``t_end`` [s].

    Returns the same dictionary as ``_hybrid.integrate_hybrid``;
    the mode of a sample is 0 (stick) where |w| <= eps, else sgn(N w). The run goes
    in calls of at most :data:`CHUNK_OUTPUTS` output intervals of ``h_out`` (the
    system is autonomous in the deviation coordinates), so memory grows with the
    output only, and stops (status BUDGET) once ``max_wall_s`` [s] is spent.
    """
    from .._grid import check_job_size

    start = time.perf_counter()
    n = system.n
    w0 = float(system.sliding_velocity(x0)[0])
    z0 = system.consistent_z("slip", x0, float(np.sign(w0 * system.N_ss) or 1.0))
    n_samples = t_end / h_out + 1
    check_job_size(n_samples, 8 * 4 * (x0.size + z0.size + 2), f"a regularized run of {t_end:g} s sampled "
                   f"every {h_out:.3g} s", label="t_end",
                   hint="simulate a shorter time, or continue a run from its last state in pieces")
    status, message = Status.SUCCESS, f"reached t_end = {t_end:g} s (regularized, eps = {eps:g})"
    ts, xs, zs = [np.zeros(1)], [x0[None, :]], [z0[None, :]]
    t, x, z, steps = 0.0, x0, z0, 0
    calls = 0
    H_max = CHUNK_OUTPUTS * h_out
    while t < t_end * (1 - 1e-15):
        H = min(H_max, t_end - t)
        K = 8
        while H > K * h_out:
            K *= 2
        try:
            X, Z, k_steps = system.solve("regularized", K, x, z, H, eps)
        except RuntimeError as exc:
            status = Status.SOLVER_FAILED
            message = (f"IDAS failed (regularized, eps = {eps:g}) on [{t:.9g}, {t + H:.9g}] s: "
                       f"{str(exc).strip().splitlines()[-1]}")
            break
        calls += 1
        steps += int(k_steps)
        ts.append(t + H * np.arange(1, K + 1) / K)
        xs.append(X.T.copy())
        zs.append(Z.T.copy())
        t, x, z = float(ts[-1][-1]), X[:, -1].copy(), Z[:, -1].copy()
        if progress is not None:
            progress(t)
        if t < t_end * (1 - 1e-15) and time.perf_counter() - start > max_wall_s:
            status = Status.BUDGET
            message = (f"wall-time budget max_wall_s = {max_wall_s:g} s spent at t = {t:.6g} s of "
                       f"t_end = {t_end:g} s (regularized, eps = {eps:g}); the part computed is returned")
            break
    t, x, z = np.concatenate(ts), np.vstack(xs), np.vstack(zs)
    w = system.sliding_velocity(x.T)
    N = z[:, n]
    sigma = np.tanh(N * w / (eps * system.N0))
    zz = np.zeros((t.size, n + 2))
    zz[:, : n + 1] = z
    zz[:, n + 1] = system.friction_coefficient(x.T)[0] * sigma * N
    mode = np.where(np.abs(w) <= eps, 0, np.sign(N * w)).astype(np.int8)
    return {"t": t, "x": x, "z": zz, "mode": mode, "events": [],
            "stats": {"integrator_calls": calls, "steps": int(steps)},
            "status": status, "message": message, "wall_s": time.perf_counter() - start}
