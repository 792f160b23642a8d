"""Smooth-friction backend: sgn(N w) replaced by tanh(N w / (eps |N_0|)), one IDAS call, no events.

The cross-check of the hybrid simulator: as the regularization width ``eps`` (in
units of the sliding velocity, rad/s for the book's law) shrinks, its solution
approaches the hybrid one (stick becomes a very slow creep, |w| of order eps).
Internal module (the public entry is :func:`leadscrew.simulation.simulate`).
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from ._dae import System
from .result import Status

__all__: list[str] = []


def integrate_regularized(system: System, x0: NDArray, t_end: float, *, eps: float, h_out: float) -> dict:
    """Integrate the regularized DAE from deviation state ``x0`` (stacked order) to ``t_end`` [s].

    Returns the same dictionary as ``_hybrid.integrate_hybrid``;
    the mode of a sample is 0 (stick) where |w| <= eps, else sgn(N w).
    """
    start = time.perf_counter()
    n = system.n
    K = 8
    while t_end / K > h_out:
        K *= 2
    w0 = float(system.sliding_velocity(x0)[0])
    z0 = system.consistent_z("slip", x0, float(np.sign(w0 * system.N_ss) or 1.0))
    status, message = Status.SUCCESS, f"reached t_end = {t_end:g} s (regularized, eps = {eps:g})"
    try:
        X, Z, steps = system.solve("regularized", K, x0, z0, t_end, eps)
        t = np.concatenate([[0.0], t_end * np.arange(1, K + 1) / K])
        x = np.vstack([x0[None, :], X.T])
        z = np.vstack([z0[None, :], Z.T])
    except RuntimeError as exc:
        status = Status.SOLVER_FAILED
        message = f"IDAS failed (regularized, eps = {eps:g}) from t = 0: {str(exc).strip().splitlines()[-1]}"
        t, x, z = np.zeros(1), x0[None, :], z0[None, :]
        steps = 0
    w = system.sliding_velocity(x.T)
    N = z[:, n]
    sigma = np.tanh(N * w / (eps * system.N0))
    zz = np.zeros((t.size, n + 2))
    zz[:, : n + 1] = z
    zz[:, n + 1] = system.mu * sigma * N
    mode = np.where(np.abs(w) <= eps, 0, np.sign(N * w)).astype(np.int8)
    return {"t": t, "x": x, "z": zz, "mode": mode, "events": [],
            "stats": {"integrator_calls": 1, "steps": int(steps)},
            "status": status, "message": message, "wall_s": time.perf_counter() - start}
