"""Pieces of a periodic orbit: one mode over a duration, with its end state, transition matrix and end rate.

Internal module (used by :mod:`._shooting`). A piece is the flow of one friction mode
(slip+, slip- or stick) from a state ``x`` over a duration ``tau`` [s]; shooting needs
its end state ``x(tau)``, its transition matrix ``d x(tau) / d x`` and its end rate
``f(x(tau)) = d x(tau) / d tau``. Two engines give them:

* ``"exact"`` (:class:`ClosedFormPieces`): where every mode is affine (constant
  friction), the closed form ``exp(M tau)`` of :class:`~leadscrew.simulation._exact.ModeFlow`;
  the transition matrix is ``exp(A tau)``.
* ``"idas"`` (:class:`IdasPieces`): where the slip modes are not affine (a velocity-
  dependent friction coefficient mu(v), the physics page, :ref:`physics-friction`),
  CasADi's IDAS with forward sensitivities. Each mode's DAE (:meth:`System.dae`, the
  model's own residual with mu(v) inside) is affine in its algebraic unknowns ``z``
  (accelerations, normal force and, stuck, the friction force) for a given state, so
  ``z(x)`` is eliminated by a symbolic linear solve and the mode is the ODE
  ``x' = f(x)``. Scaled to unit time, ``dx/ds = tau f(x)`` on ``s`` in [0, 1] with
  ``tau`` a parameter, one integrator per mode serves every piece. The transition
  matrix is the Jacobian of the integrator's end state in its start state, which
  CasADi computes by IDAS forward sensitivities (``ad_weight = 0``: forward mode;
  ``fsens_err_con``: the sensitivities are in the error test, so they are as accurate
  as the states). The end rate is ``f`` at the end state, and ``d x(tau) / d tau``
  equals it because the modes do not depend on time in deviation coordinates.

Tolerances of the IDAS pieces: relative :data:`PIECE_RTOL` = 1e-12, absolute
:data:`PIECE_ATOL` = 1e-14 on the deviation states [rad, rad/s; m, m/s]. On the
affine Fig. 7.10 drive the end states agree with the closed form to ~1e-10 and the
transition matrices to ~1e-11 (relative), the level the Newton and the Floquet
multipliers need; a piece costs ~30 ms (~5 ms without the sensitivities).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..simulation.flow import Mode, System, held_solver_messages, mode_flow

__all__: list[str] = []

#: relative tolerance of the IDAS pieces (states and forward sensitivities)
PIECE_RTOL = 1e-12
#: absolute tolerance of the IDAS pieces on the deviation states [rad, rad/s; m, m/s]
PIECE_ATOL = 1e-14
#: IDAS steps per piece at most (a piece is a fraction of a period: ~10^3 steps at PIECE_RTOL)
PIECE_MAX_STEPS = 100_000


class ClosedFormPieces:
    """Pieces of affine modes in closed form (:func:`~leadscrew.simulation._exact.mode_flow`).

    Parameters
    ----------
    system : System
        The model's affine maps (every mode affine).
    """

    name = "exact"

    def __init__(self, system: System) -> None:
        self.sys = system

    def piece(self, mode: Mode, x: NDArray, tau: float, *,
              jacobian: bool = True) -> tuple[NDArray, NDArray | None, NDArray]:
        """End state (2n,), transition matrix (2n, 2n) and end rate (2n,) after ``tau`` [s] from ``x``."""
        flow = mode_flow(self.sys, mode.kind, float(mode.sigma))
        Phi = flow.exponential(tau)  # one evaluation of the closed form gives the state and its derivative
        nx = flow.nx
        xe = Phi[:nx, :nx] @ x + Phi[:nx, nx]
        return xe, Phi[:nx, :nx] if jacobian else None, flow.A @ xe + flow.b


class IdasPieces:
    """Pieces on CasADi's IDAS, the transition matrix from its forward sensitivities.

    Parameters
    ----------
    system : System
        The model's DAEs (any friction law).
    rtol, atol : float
        IDAS tolerances (relative; absolute on the deviation states).
    """

    name = "idas"

    def __init__(self, system: System, *, rtol: float = PIECE_RTOL, atol: float = PIECE_ATOL) -> None:
        self.sys, self.rtol, self.atol = system, rtol, atol
        self._functions: dict[tuple[str, float], tuple[ca.Function, ca.Function, ca.Function]] = {}

    def _mode(self, mode: Mode) -> tuple[ca.Function, ca.Function, ca.Function]:
        """``(sensitivities, plain, rate)`` functions of a mode, built once."""
        key = (mode.kind, float(mode.sigma))
        fns = self._functions.get(key)
        if fns is None:
            sys, n = self.sys, self.sys.n
            x, z, par, alg = sys.dae(mode.kind)
            alg = ca.substitute(alg, par, ca.SX(float(mode.sigma)))
            if not ca.is_linear(alg, z):
                raise ValueError(f"the {mode.name} equations are not affine in the accelerations and forces")
            # z(x) from the residual, affine in z for a given state (mu(v) depends on the rates only)
            z_x = -ca.solve(ca.jacobian(alg, z), ca.substitute(alg, z, ca.SX.zeros(z.shape[0])))
            rate = ca.vertcat(x[n:], z_x[:n] / ca.DM(sys.T))
            tau = ca.SX.sym("tau")
            opts = {"reltol": self.rtol, "abstol": self.atol, "fsens_err_con": True, "ad_weight": 0,
                    "max_num_steps": PIECE_MAX_STEPS, "disable_internal_warnings": True}
            name = f"piece_{mode.kind}_{'p' if mode.sigma > 0 else 'm' if mode.sigma < 0 else '0'}"
            F = ca.integrator(name, "idas", {"x": x, "p": tau, "ode": tau * rate}, 0.0, 1.0, opts)
            sens = F.factory(f"{F.name()}_sens", ["x0", "p"], ["xf", "jac:xf:x0"])
            fns = self._functions[key] = (sens, F, ca.Function("rate", [x], [rate]))
        return fns

    def piece(self, mode: Mode, x: NDArray, tau: float, *,
              jacobian: bool = True) -> tuple[NDArray, NDArray | None, NDArray]:
        """End state (2n,), transition matrix (2n, 2n) and end rate (2n,) after ``tau`` [s] from ``x``.

        NaN arrays when IDAS fails (Newton then rejects the step that led there).
        """
        sens, F, rate = self._mode(mode)
        nx = 2 * self.sys.n
        try:
            with held_solver_messages():
                if jacobian:
                    out = sens(x0=x, p=tau)
                    xe, Phi = np.array(out["xf"]).ravel(), np.array(out["jac_xf_x0"])
                else:
                    xe, Phi = np.array(F(x0=x, p=tau)["xf"]).ravel(), None
        except RuntimeError:
            nan = np.full(nx, np.nan)
            return nan, np.full((nx, nx), np.nan) if jacobian else None, nan
        return xe, Phi, np.array(rate(xe)).ravel()
