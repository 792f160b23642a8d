"""The models' equations of motion as CasADi DAEs in deviation coordinates, per friction mode.

Internal module (nothing here is public API). Everything is built from
:meth:`LeadScrewModel.residual` (the equations are never rewritten); the NumPy side's
coefficients from :meth:`LeadScrewModel.residual_in_parameters`, the same equations with
the drive parameters as an input, once per model class. The differential
states are the deviations from steady sliding stacked as ``x = (y_q, y_v)``
(positions, then rates; ``q = q_ss(t) + T y_q``), so that tolerances act on the
chapter's coordinates. The algebraic unknowns ``z`` are the accelerations ``a`` and
the normal force ``N`` [N] and, when stuck, the stick friction ``F_f`` [N]:

* slip: ``z = (a, N)``, residual ``res(t, q, v, a, N, 0, sigma) = 0`` with the slip
  mode ``sigma = +1`` or ``-1`` a parameter (friction ``mu(v) * sigma * N``, the drive's
  law of the physics page, :ref:`physics-friction`);
* stick: ``z = (a, N, F_f)``, the residual with the friction force ``F_f`` as an
  unknown plus the constraint that the sliding velocity stays zero (its rate is zero);
* regularized: ``z = (a, N)`` with the smooth ``sigma = tanh(N w / (eps |N_0|))``
  (friction ``mu(v) tanh(...) N``).

With T0 = F0 = 0 and constant friction the residual is affine in ``(x, t, a, N)`` and bilinear in
``(sigma, N)``; in deviation coordinates it does not depend on ``t`` (steady sliding
is a solution at every time; checked to rounding when a :class:`System` is built).
IDAS therefore gets the model's residual at ``t = 0``, on ``q = q_ss(0) + T y_q``:
at the motor angle ``Omega t`` of a long run the rounding noise of its terms reached
the absolute tolerance of the accelerations, and IDAS stalled (IDA_TOO_MUCH_WORK) on
a decayed, steady motion. The NumPy side (guards, rates, consistent ``z``) uses the
residual's exact coefficients, taken once, relative to steady sliding (``a = 0``,
``N = N_ss``): ``r = Rx x + Rz (z - z_ss) + g (F_f - mu sigma_ss N_ss)``, so a state
at steady sliding is exactly an equilibrium there.

With a velocity-dependent friction coefficient (``Drive.velocity_dependent``) the slip
residual is not affine in ``x``: IDAS integrates the model's residual with mu(v) inside,
and the NumPy side takes the coefficients of the frictionless part and of ``g`` from
the same model at the constant ``mu_ss`` (steady sliding is the same) and puts the
state's ``mu(v)`` into the friction column: for a given ``x`` the slip unknowns still
follow from one linear solve (:meth:`System.consistent_z`, :class:`VelocitySlip`). At
zero sliding speed ``mu(0)`` is a constant, so the stick law's tests stay affine; the
stick mode (``F_f`` an unknown) is affine as before.

Time is scaled, ``t = t0 + H tau`` with ``tau`` in [0, 1], so one integrator object
per output count serves every segment (horizon ``H`` [s] a parameter). The DAEs are index 1: ``z``
follows from ``x`` by an exact affine map (:meth:`System.consistent_z`).
"""

from __future__ import annotations

import contextlib
import io
import sys
from functools import cache

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..errors import ParameterError
from ..models import LeadScrewModel
from ..params import PARAMETER_NAMES

__all__: list[str] = []

#: Sliding direction of the friction law: the book's (screw rotation) or the exact one.
FRICTION_LAWS = ("book", "exact")


def _velocity_map(model: LeadScrewModel, friction: str) -> NDArray:
    """Row L with sliding velocity w = L @ v (v the physical rates).

    ``book``: w = theta' [rad/s]. ``exact``: w = rm theta' cos(lam) + (x' - x1') sin(lam)
    [m/s] (the physics page, 'Sliding direction'), with x and x1 from the model's output map.
    """
    n = model.dof
    if friction == "book":
        L = np.zeros(n)
        L[model.coordinates.index("theta")] = 1.0
        return L
    d = model.drive
    q = ca.SX.sym("q", n)
    out = model.output_function()(q, ca.SX.zeros(n), ca.SX.zeros(n), 0.0)
    J = np.array(ca.DM(ca.jacobian(out, q)))
    names = model.output_names
    lam = np.radians(d.lam_deg)
    x1 = J[names.index("x1")] if "x1" in names else np.zeros(n)
    return d.rm * np.cos(lam) * J[names.index("theta")] + np.sin(lam) * (J[names.index("x")] - x1)


@cache
def _coefficient_function(model_type: type[LeadScrewModel], friction: str) -> ca.Function:
    """``(p, q0, v_ss, T) -> (J, r_c, Jf, cf, Jp)``: the exact coefficients of a model class's residual.

    Built once per model class and friction law from
    :meth:`~leadscrew.models.LeadScrewModel.residual_in_parameters` at T0 = F0 = 0 (the
    drive parameters ``p`` in ``PARAMETER_NAMES`` order, the steady sliding ``q0``,
    ``v_ss`` and the scale ``T`` inputs), so that a drive's coefficients are one
    evaluation, not a new CasADi graph (~3 ms each: a sweep builds one per point). On
    ``q = q0 + v_ss t + T x[:n]``, ``v = v_ss + T x[n:]`` the residual ``r`` is affine
    in ``w = (x, t, a, N)`` at ``sigma = 0`` (``r0``) and linear in ``sigma``:
    ``J = d r0/d w``, ``r_c = r0(w = 0)``, ``Jf = d(d r/d sigma)/d w``,
    ``cf = d r/d sigma (w = 0)``, and ``Jp`` the derivative of the residual in the
    physical ``(t, q)`` (the scale of the time-invariance check).
    """
    res = model_type.residual_in_parameters(friction=friction, fixed={"T0": 0.0, "F0": 0.0})
    n = len(model_type.coordinates)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    q0, v_ss, T = ca.SX.sym("q0", n), ca.SX.sym("v_ss", n), ca.SX.sym("T", n)
    x, t, sigma = ca.SX.sym("x", 2 * n), ca.SX.sym("t"), ca.SX.sym("sigma")
    a, N = ca.SX.sym("a", n), ca.SX.sym("N")
    r = res(t, q0 + v_ss * t + T * x[:n], v_ss + T * x[n:], a, N, ca.DM.zeros(3), sigma, p)
    r0 = ca.substitute(r, sigma, ca.SX(0.0))  # frictionless; friction enters as g F_f, F_f = mu sigma N
    w = ca.vertcat(x, t, a, N)
    if not (ca.is_linear(r0, w) and ca.is_linear(r, sigma)):
        raise ParameterError("model", f"the {model_type.name!r} residual must be affine in the state and "
                             "bilinear in (sigma, N) for simulate() (T0 = F0 = 0)")
    zero = ca.SX.zeros(w.shape[0])
    dr = ca.jacobian(r, sigma)  # mu N g
    qp, vp = ca.SX.sym("qp", n), ca.SX.sym("vp", n)
    rp = res(t, qp, vp, a, N, ca.DM.zeros(3), 0.0, p)
    outputs = [ca.substitute(ca.jacobian(r0, w), w, zero), ca.substitute(r0, w, zero),
               ca.substitute(ca.jacobian(dr, w), w, zero), ca.substitute(dr, w, zero),
               ca.jacobian(rp, ca.vertcat(t, qp))]
    return ca.Function("coefficients", [p, q0, v_ss, T], outputs)


class System:
    """Exact affine DAEs, consistent algebraic states and IDAS integrators of one model.

    Parameters
    ----------
    model : LeadScrewModel
        A single (not batched) drive's model with T0 = F0 = 0; the speed in its
        friction law ``mu(v)`` is that of its own :attr:`~LeadScrewModel.friction`.
    friction : {"book", "exact"}
        Sliding direction of the friction law.
    rtol, atol : float
        IDAS tolerances (relative; absolute on the deviation coordinates [rad, rad/s
        or m, m/s] and the algebraic unknowns).
    """

    def __init__(self, model: LeadScrewModel, friction: str, rtol: float, atol: float) -> None:
        if friction not in FRICTION_LAWS:
            raise ParameterError("friction", f"must be one of {FRICTION_LAWS}, got {friction!r}")
        d = model.drive
        self.n = model.dof
        self.model, self.friction, self.rtol, self.atol = model, friction, rtol, atol
        #: friction coefficient at steady sliding mu_ss [-] (the chapter's mu for constant friction)
        self.mu = float(d.mu_ss)
        #: holding limit of the stick law, the drive's breakaway coefficient mu_s [-]
        self.mu_s = float(d.mu_s)
        #: whether the slip friction mu(v) depends on the state (then the slip modes are not affine)
        self.velocity_dependent = bool(d.velocity_dependent)
        #: friction coefficient at zero sliding speed mu(0) [-] (mu_s with a Stribeck term, else mu)
        self.mu_rest = float(d.mu_at(0.0)) if self.velocity_dependent else self.mu
        self.T = np.asarray(model.deviation_scale(), dtype=float)
        q0, self.v_ss = (np.asarray(a, dtype=float) for a in model.steady_sliding(0.0))
        self.q0 = q0
        self.L = _velocity_map(model, friction)
        #: the friction law's sliding speed on the deviation rates, v = Lm_x @ x + v0 [m/s]
        Lm = np.asarray(model.sliding_row(), dtype=float)
        self.Lm_x, self.v0 = np.concatenate([np.zeros(self.n), Lm * self.T]), float(Lm @ self.v_ss)
        # mu(v) enters only the friction column: the other coefficients are those at mu_ss
        self._coefficients(model.with_drive(d.without_slope()) if self.velocity_dependent else model)
        lam = self.lam_max = float(np.max(np.abs(np.linalg.eigvals(model.state_matrix()))))
        #: output spacing [s]: 0.05 / (largest |eigenvalue| at steady sliding), at most 1e-4 s
        self.h_out = min(0.05 / lam, 1e-4)
        #: IDAS's first step [s]: a tenth of the BDF1 estimate sqrt(2 rtol) / |lambda|_max (the
        #: default, 1e-3 of the horizon in the absence of a start rate, costs ~5 more steps per call)
        self.h0 = 0.1 * np.sqrt(2 * rtol) / lam
        #: (kind, par) -> (Mx, c) with consistent z = Mx x + c
        self._affine: dict[tuple[str, float], tuple[NDArray, NDArray]] = {}
        self._det: dict[tuple[float, float], float] = {}
        self._segments: dict[tuple[str, int], _Segment] = {}

    def _coefficients(self, model: LeadScrewModel) -> None:
        """Exact coefficients ``Rx, Rz, g`` and the steady-sliding reference ``z_ss`` of the residual."""
        n, mu, d = self.n, self.mu, model.drive
        if d.T0 != 0 or d.F0 != 0:
            raise ParameterError("model", f"the {model.name!r} residual must be affine in the state and "
                                 "bilinear in (sigma, N) for simulate() (T0 = F0 = 0)")
        p = np.array([float(getattr(d, name)) for name in PARAMETER_NAMES])
        J, r_c, Jf, cf, Jp = (np.array(v) for v in _coefficient_function(type(model), model.friction)(
            p, self.q0, self.v_ss, self.T))
        r_c, cf = r_c.ravel(), cf.ravel()
        if np.any(Jf[:, :-1] != 0) or np.any(cf != 0):
            raise ParameterError("model", f"the {model.name!r} friction force must be mu sigma N")
        g = Jf[:, -1] / mu if mu > 0 else np.zeros(n + 1)
        Rx, Rt, Rz = J[:, : 2 * n], J[:, 2 * n], J[:, 2 * n + 1:]
        # time invariance in deviation coordinates: d r/dt = (explicit) + (d r/d q) v_ss cancels
        scale = np.abs(Jp) @ np.concatenate([[1.0], np.abs(self.v_ss)])
        if np.any(np.abs(Rt) > 1e-9 * scale + 1e-300):
            raise ParameterError("model", f"steady sliding of the {model.name!r} model is not a solution at "
                                 f"every time (d res/dt = {Rt} in deviation coordinates)")
        # steady sliding: a = 0, N = N_ss, friction mu sigma_ss N_ss with sigma_ss = sgn(N_ss w_ss)
        w_ss = float(self.L @ self.v_ss)
        for s in (1.0, -1.0):
            N_ss = float(np.linalg.solve(Rz + mu * s * np.outer(g, _unit(n + 1, n)), -r_c)[n])
            if np.sign(N_ss * w_ss) == s:
                break
        else:
            raise ParameterError("model", f"no slip mode is consistent with steady sliding (w = {w_ss:g})")
        self.sigma_ss, self.N_ss = s, N_ss
        self.z_ss = _unit(n + 1, n) * N_ss
        gap = r_c + Rz @ self.z_ss + g * mu * s * N_ss
        if np.any(np.abs(gap) > 1e-9 * (np.abs(r_c) + np.abs(Rz) @ np.abs(self.z_ss)) + 1e-300):
            raise ParameterError("model", f"steady sliding of the {model.name!r} model does not have zero "
                                 f"acceleration (residual {gap})")
        self.Rx, self.Rz, self.g = Rx, Rz, g
        #: reference normal force at steady sliding [N] (scale of the regularization)
        self.N0 = abs(N_ss)

    # --------------------------------------------------------------- numerics
    def affine_z(self, kind: str, par: float) -> tuple[NDArray, NDArray]:
        """``(Mx, c)`` with the consistent algebraic unknowns ``z = Mx x + c`` in mode (kind, par).

        ``kind`` "slip" (``par`` = sigma = +1 or -1; z = (a, N)) or "stick" (z = (a, N, F_f)).
        A slip mode of a velocity-dependent drive is affine only at zero sliding speed,
        where ``mu = mu(0)``: its map there (the stick law's tests use it).
        """
        key = (kind, float(par))
        aff = self._affine.get(key)
        if aff is None:
            n, mu, g, Rx, Rz = self.n, self.mu, self.g, self.Rx, self.Rz
            s_ss, N_ss = self.sigma_ss, self.N_ss
            if kind == "slip":
                Mx, c = self._slip_affine(self.mu_rest, par)
            else:
                Jz = np.zeros((n + 2, n + 2))
                Jz[: n + 1, : n + 1], Jz[: n + 1, n + 1], Jz[n + 1, :n] = Rz, g, self.L
                Mx = -np.linalg.solve(Jz, np.vstack([Rx, np.zeros(2 * n)]))
                c = np.concatenate([self.z_ss, [mu * s_ss * N_ss]])  # steady sliding is a stuck equilibrium
            aff = self._affine[key] = (Mx, c)
        return aff

    def _slip_affine(self, mu: float, sigma: float) -> tuple[NDArray, NDArray]:
        """``(Mx, c)`` of slip mode ``sigma`` with the friction coefficient held at ``mu`` [-].

        From ``Rx x + Rz (z - z_ss) + g (mu sigma N - mu_ss sigma_ss N_ss) = 0``.
        """
        n, g = self.n, self.g
        Jz = self.Rz + mu * sigma * np.outer(g, _unit(n + 1, n))
        Mx = -np.linalg.solve(Jz, self.Rx)
        c = self.z_ss - np.linalg.solve(Jz, g * (mu * sigma - self.mu * self.sigma_ss) * self.N_ss)
        return Mx, c

    def friction_coefficient(self, x: NDArray) -> tuple[NDArray, NDArray]:
        """The slip friction coefficient mu(|v|) [-] of states ``x`` (2n,) or (2n, K), and its gradient.

        Returns
        -------
        mu : ndarray (K,)
            ``mu(|v|)`` with ``v`` the friction law's sliding speed [m/s] (:attr:`Lm_x`).
        grad : ndarray (K, 2n)
            ``d mu / d x`` (zero for constant friction).
        """
        X = np.reshape(x, (2 * self.n, -1))
        if not self.velocity_dependent:
            return np.full(X.shape[1], self.mu), np.zeros((X.shape[1], 2 * self.n))
        v = self.Lm_x @ X + self.v0
        d = self.model.drive
        speed = np.abs(v)
        return d.mu_at(speed), (d.dmu_at(speed) * np.sign(v))[:, None] * self.Lm_x[None, :]

    def consistent_z(self, kind: str, x: NDArray, par: float) -> NDArray:
        """Algebraic unknowns consistent with the state ``x`` (2n,) in mode (kind, par).

        A slip mode of a velocity-dependent drive solves its equations with the
        friction coefficient ``mu(v)`` of ``x`` (:meth:`friction_coefficient`).
        """
        if kind == "slip" and self.velocity_dependent:
            Mx, c = self._slip_affine(float(self.friction_coefficient(x)[0][0]), par)
        else:
            Mx, c = self.affine_z(kind, par)
        return Mx @ x + c

    def rate_map(self, kind: str, par: float) -> tuple[NDArray, NDArray]:
        """``(A, b)`` with the state rate ``dx/dt = A x + b`` in mode (kind, par)."""
        Mx, c = self.affine_z(kind, par)
        n, T = self.n, self.T
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:] = Mx[:n] / T[:, None]
        return A, np.concatenate([np.zeros(n), c[:n] / T])

    def sliding_map(self) -> tuple[NDArray, float]:
        """``(Lw, w0)`` with the sliding velocity ``w = Lw @ x + w0``."""
        return np.concatenate([np.zeros(self.n), self.L * self.T]), float(self.L @ self.v_ss)

    def determinant_ratio(self, sigma: float, x: NDArray | None = None) -> float:
        """det d res/d(a, N) in slip mode ``sigma`` over the frictionless one.

        A constant with constant friction; with ``mu(v)`` it is taken at the friction
        coefficient of the state ``x`` (2n,) (at mu_ss when ``x`` is None). Not
        positive: the accelerations are not determined by the state in that mode (the
        kinematic constraint (7.38), (7.48) of the support model).
        """
        mu = (float(self.friction_coefficient(x)[0][0]) if self.velocity_dependent and x is not None
              else self.mu)
        key = (sigma, mu)
        ratio = self._det.get(key)
        if ratio is None:
            n = self.n
            Jz = self.Rz + mu * sigma * np.outer(self.g, _unit(n + 1, n))
            ratio = float(np.linalg.det(Jz) / np.linalg.det(self.Rz))
            if not self.velocity_dependent:
                self._det[key] = ratio
        return ratio

    def sliding_velocity(self, x: NDArray) -> NDArray:
        """Sliding velocity w for states ``x`` of shape (2n,) or (2n, K)."""
        v = self.v_ss[:, None] + self.T[:, None] * np.reshape(x, (2 * self.n, -1))[self.n:]
        return self.L @ v

    def rates(self, x: NDArray, z: NDArray) -> NDArray:
        """dx/dt [per s] from states and algebraic unknowns, shapes (2n, K)."""
        return np.concatenate([x[self.n:], z[: self.n] / self.T[:, None]], axis=0)

    # ------------------------------------------------------------ integrators
    def dae(self, kind: str) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """``(x, z, par, alg)``: symbols and algebraic residual of mode ``kind`` for IDAS.

        ``par`` is sigma for "slip" (unused for "stick") and the width eps for
        "regularized". The model's residual is evaluated at t = 0 (it is time-invariant
        in deviation coordinates, checked in ``__init__``), on the physical coordinates
        ``q = q_ss(0) + T y_q``, ``v = v_ss + T y_v``: near stick they are small, so its
        rounding noise is far below the tolerances; at the motor angle ``Omega t`` of a
        long run it was not.
        """
        n = self.n
        res = self.model.residual()
        x, par = ca.SX.sym("x", 2 * n), ca.SX.sym("par")
        z = ca.SX.sym("z", n + 2 if kind == "stick" else n + 1)
        a, N = z[:n], z[n]
        q = ca.DM(self.q0) + ca.DM(self.T) * x[:n]
        v = ca.DM(self.v_ss) + ca.DM(self.T) * x[n:]
        if kind == "slip":
            alg = res(0.0, q, v, a, N, ca.DM.zeros(3), par)
        elif kind == "stick":
            r0 = res(0.0, q, v, a, N, ca.DM.zeros(3), 0.0)
            alg = ca.vertcat(r0 + ca.DM(self.g) * z[n + 1], ca.dot(ca.DM(self.L), a))
        else:
            w = ca.dot(ca.DM(self.L), v)
            alg = res(0.0, q, v, a, N, ca.DM.zeros(3), ca.tanh(N * w / (par * self.N0)))
        return x, z, par, alg

    def integrator(self, kind: str, n_out: int) -> ca.Function:
        """IDAS integrator of mode ``kind`` with ``n_out`` equally spaced outputs (see :meth:`solve`)."""
        return self._segment(kind, n_out).F

    def _segment(self, kind: str, n_out: int) -> _Segment:
        key = (kind, n_out)
        seg = self._segments.get(key)
        if seg is None:
            nz = self.n + 2 if kind == "stick" else self.n + 1
            seg = self._segments[key] = _Segment(_build_integrator(self, kind, n_out), 2 * self.n, nz, n_out)
        return seg

    def solve(self, kind: str, n_out: int, x: NDArray, z: NDArray, H: float, par: float,
              f: NDArray | None = None) -> tuple[NDArray, NDArray, int]:
        """Integrate mode ``kind`` from ``(x, z)`` over ``H`` [s].

        Returns states (2n, n_out) and algebraic unknowns (nz, n_out) at ``H k / n_out``
        after the start, k = 1..n_out, and the number of IDAS steps. ``f``: the state
        rate at the start if known. Raises RuntimeError when IDAS fails.
        """
        if f is None:
            f = self.rates(x[:, None], z[:, None])[:, 0]
        seg = self._segment(kind, n_out)
        U, Z, steps = seg.run(H, par, x, f, z)
        return U + (H * seg.tau)[None, :] * f[:, None], Z, steps


class AffineMode:
    """The affine maps of a mode as the IDAS propagator evaluates them.

    Parameters
    ----------
    A, b : ndarray
        State rate ``f = A x + b`` [per s].
    Mz, cz : ndarray
        Consistent algebraic unknowns ``z = Mz x + cz``.
    G, g0 : ndarray
        Guards ``g = G x + g0`` (2 rows).
    """

    def __init__(self, A: NDArray, b: NDArray, Mz: NDArray, cz: NDArray, G: NDArray, g0: NDArray) -> None:
        self.A, self.b, self.Mz, self.cz, self.G, self.g0 = A, b, Mz, cz, G, g0

    def rate(self, x: NDArray) -> NDArray:
        """State rate at ``x`` (2n,)."""
        return self.A @ x + self.b

    def z(self, x: NDArray) -> NDArray:
        """Consistent algebraic unknowns at ``x`` (2n,)."""
        return self.Mz @ x + self.cz

    def guards(self, X: NDArray, Z: NDArray) -> NDArray:
        """Guard values (2, K) of states ``X`` (2n, K) (``Z`` is not needed)."""
        G = self.G @ X
        G += self.g0[:, None]
        return G

    def guard_gradient(self, x: NDArray) -> NDArray:
        """``d g / d x`` (2, 2n)."""
        return self.G


class VelocitySlip:
    """A slip mode whose friction coefficient mu(v) depends on the state (not affine).

    The same quantities as :class:`AffineMode`: the consistent ``z = (a, N)`` from the
    slip equations with ``mu(v)`` of the state (:meth:`System.consistent_z`), the rate
    from it, and the unchanged slip guards ``coef @ (w, N)``: the sliding velocity
    (affine) and the normal force (on the integrator's grid, its algebraic output).

    Parameters
    ----------
    system : System
        The model's DAEs.
    sigma : float
        Slip mode, +1 or -1.
    coef : ndarray (2, 2)
        Guard rows on ``(w, N)``: ``sgn(w0) w`` and ``sgn(N0) N``.
    """

    def __init__(self, system: System, sigma: float, coef: NDArray) -> None:
        self.sys, self.sigma, self.coef = system, float(sigma), coef
        self.Lw, self.w0 = system.sliding_map()

    def z(self, x: NDArray) -> NDArray:
        """Consistent algebraic unknowns ``(a, N)`` at ``x`` (2n,)."""
        return self.sys.consistent_z("slip", x, self.sigma)

    def rate(self, x: NDArray) -> NDArray:
        """State rate at ``x`` (2n,) [per s]."""
        return self.sys.rates(x[:, None], self.z(x)[:, None])[:, 0]

    def guards(self, X: NDArray, Z: NDArray) -> NDArray:
        """Guard values (2, K) from states ``X`` (2n, K) and algebraic unknowns ``Z`` (n + 1, K)."""
        return self.coef @ np.vstack([self.Lw @ X + self.w0, Z[self.sys.n]])

    def guard_gradient(self, x: NDArray) -> NDArray:
        """``d g / d x`` (2, 2n) at ``x``: from ``Jz dz = -(Rx + sigma N g dmu/dx) dx``."""
        sys, n = self.sys, self.sys.n
        mu, dmu = sys.friction_coefficient(x)
        z = self.z(x)
        Jz = sys.Rz + float(mu[0]) * self.sigma * np.outer(sys.g, _unit(n + 1, n))
        dz = -np.linalg.solve(Jz, sys.Rx + self.sigma * z[n] * np.outer(sys.g, dmu[0]))
        return self.coef @ np.vstack([self.Lw, dz[n]])


def _unit(size: int, i: int) -> NDArray:
    e = np.zeros(size)
    e[i] = 1.0
    return e


@contextlib.contextmanager
def _held_solver_messages():
    """Hold what SUNDIALS prints during one IDAS call; pass it on only if the call succeeds.

    CasADi routes SUNDIALS' error handler ("mxstep steps taken before reaching tout")
    through Python's ``sys.stderr``, not file descriptor 2, so a descriptor redirect
    cannot catch it and the ``disable_internal_warnings`` option (set) covers warnings
    only. On failure the run's own message says what failed, so the held text is
    dropped; after a successful call it is written out (nothing from elsewhere is
    lost). :func:`contextlib.redirect_stderr` restores the stream on any exception.
    """
    held = io.StringIO()
    with contextlib.redirect_stderr(held):
        yield
    if held.getvalue():
        sys.stderr.write(held.getvalue())


class _Segment:
    """An IDAS integrator evaluated through a CasADi function buffer on fixed NumPy arrays.

    A plain call of a CasADi Function from Python converts every argument and result
    (tens of microseconds each, more than a short IDAS run); the buffer reads and
    writes the arrays in place.
    """

    def __init__(self, F: ca.Function, nx: int, nz: int, n_out: int) -> None:
        self.F = F
        self.x0, self.z0, self.p = np.zeros(nx), np.zeros(nz), np.zeros(2 + nx)
        self.xf, self.zf = np.zeros(nx * n_out), np.zeros(nz * n_out)
        self.shape_x, self.shape_z = (nx, n_out), (nz, n_out)
        self.tau = np.arange(1, n_out + 1) / n_out
        self.buffer, self.eval = F.buffer()
        for i, a in enumerate((self.x0, self.z0, self.p)):
            self.buffer.set_arg(i, memoryview(a))
        self.buffer.set_res(0, memoryview(self.xf))
        self.buffer.set_res(1, memoryview(self.zf))

    def run(self, H: float, par: float, x: NDArray, f: NDArray, z: NDArray) -> tuple[NDArray, NDArray, int]:
        """``u`` (nx, n_out; a view of the buffer), algebraic unknowns (nz, n_out), IDAS steps."""
        p = self.p
        p[0], p[1] = H, par
        p[2:] = f
        self.x0[:] = x
        self.z0[:] = z
        with _held_solver_messages():
            self.eval()
        return (self.xf.reshape(self.shape_x, order="F"), self.zf.reshape(self.shape_z, order="F").copy(),
                self.buffer.stats()["nsteps"])


def _build_integrator(system: System, kind: str, n_out: int) -> ca.Function:
    """IDAS on ``u = x - (t - t0) f_s``, the state less the linear drift of its start rate.

    With ``f_s`` (the rate at the start ``t0``, a parameter) the start values
    ``u = x_s, u' = 0`` are consistent, so IDAS needs no IDACalcIC (which CasADi would
    start from a zero state derivative and which fails on large rates) when ``z0`` is
    consistent; the regularized DAE, whose ``z`` is implicit, still calls it for ``z``.
    Near the start ``u`` is close to ``x``, so the error weights ``rtol |u| + atol``
    are those of the state itself. Parameters ``p = (H, par, f_s)``.
    """
    x, z, par, alg = system.dae(kind)
    n = system.n
    nx = 2 * n
    tau, p, u = ca.SX.sym("tau"), ca.SX.sym("p", 2 + nx), ca.SX.sym("u", nx)
    fs = p[2:]
    rate = ca.vertcat(x[n:], z[:n] / ca.DM(system.T))
    rate_u, alg_u = ca.substitute([rate, alg], [x, par], [u + p[0] * tau * fs, p[1]])
    dae = {"x": u, "z": z, "p": p, "t": tau, "ode": p[0] * (rate_u - fs), "alg": alg_u}
    # absolute tolerances: atol on the states, N and F_f; on the accelerations (physical, T times those of
    # the deviations) atol |lambda|_max T, the rate change of atol over the fastest time scale. z is not in
    # the error test: this keeps Newton's test on the accelerations, whose rounding noise from the
    # coordinates of the residual reaches ~1e-11 rad/s^2, at a resolution the states' tolerance implies
    atol_z = np.full(z.shape[0], system.atol)
    atol_z[:n] *= system.lam_max * system.T
    opts = {
        "abstolv": np.concatenate([np.full(nx, system.atol), atol_z]).tolist(),
        "abstol": system.atol, "reltol": system.rtol, "calc_ic": kind == "regularized",
        "max_num_steps": MAX_STEPS_PER_CALL if kind != "regularized" else 10 * MAX_STEPS_PER_CALL,
        "disable_internal_warnings": True, "suppress_algebraic": True,
    }
    # horizons of an n_out-point integrator are at most n_out h_out (the callers' rule)
    opts["step0"] = min(system.h0 / (n_out * system.h_out), 0.1)
    grid = np.arange(1, n_out + 1) / n_out
    return ca.integrator(f"idas_{kind}_{n_out}", "idas", dae, 0.0, grid, opts)


#: IDAS steps allowed in one call (a call spans at most MAX_OUTPUTS h_out, ~16 periods of the fastest
#: mode, which takes ~10^3 steps at rtol 1e-8: far more means the solver is stalling)
MAX_STEPS_PER_CALL = 100_000


def _drive_key(model: LeadScrewModel) -> tuple:
    return (type(model).__name__,) + tuple(sorted(model.drive.as_dict().items()))


_SYSTEMS: dict[tuple, System] = {}


def get_system(model: LeadScrewModel, friction: str, rtol: float, atol: float) -> System:
    """The :class:`System` of a model, cached per model class, drive and options.

    Building the DAEs and IDAS objects costs far more than a short run, so repeated
    :func:`~leadscrew.simulation.simulate` calls on the same design reuse them.
    """
    key = _drive_key(model) + (friction, float(rtol), float(atol))
    system = _SYSTEMS.get(key)
    if system is None:
        if len(_SYSTEMS) >= 64:
            _SYSTEMS.pop(next(iter(_SYSTEMS)))
        system = _SYSTEMS[key] = System(model, friction, rtol, atol)
    return system
