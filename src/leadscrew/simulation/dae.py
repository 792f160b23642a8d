"""The models' equations of motion as CasADi DAEs in deviation coordinates, per friction mode.

Everything here is built from :meth:`LeadScrewModel.residual` (the equations are never
rewritten). The differential states are the deviations from steady sliding stacked as
``x = (y_q, y_v)`` (positions, then rates; ``q = q_ss(t) + T y_q``), so that tolerances
act on the chapter's coordinates. The algebraic unknowns ``z`` are the accelerations
``a`` and the normal force ``N`` [N] and, when stuck, the stick friction ``F_f`` [N]:

* slip: ``z = (a, N)``, residual ``res(t, q, v, a, N, 0, sigma) = 0`` with the slip
  mode ``sigma = +1`` or ``-1`` a parameter (friction ``mu * sigma * N``);
* stick: ``z = (a, N, F_f)``, the residual with the friction force ``F_f`` as an
  unknown plus the constraint that the sliding velocity stays zero (its rate is zero);
* regularized: ``z = (a, N)`` with the smooth ``sigma = tanh(N w / (eps |N_0|))``.

Time is scaled, ``t = t0 + H tau`` with ``tau`` in [0, 1], so one integrator object
serves every segment (start ``t0`` and horizon ``H`` [s] are parameters). The DAEs
are index 1: ``z`` follows from ``x`` by a linear solve (:meth:`System.consistent_z`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..errors import ParameterError
from ..models import LeadScrewModel

__all__ = ["System", "get_system", "FRICTION_LAWS"]

#: Sliding direction of the friction law: the book's (screw rotation) or the exact one.
FRICTION_LAWS = ("book", "exact")


def _velocity_map(model: LeadScrewModel, friction: str) -> NDArray:
    """Row L with sliding velocity w = L @ v (v the physical rates).

    ``book``: w = theta' [rad/s]. ``exact``: w = rm theta' cos(lam) + (x' - x1') sin(lam)
    [m/s] (spec section 2), with x and x1 from the model's output map.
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


class System:
    """Symbolic DAEs, consistent algebraic states and integrators of one model.

    Parameters
    ----------
    model : LeadScrewModel
        A single (not batched) drive's model.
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
        n = self.n = model.dof
        self.model, self.friction, self.rtol, self.atol = model, friction, rtol, atol
        self.mu = float(d.mu)
        self.T = np.asarray(model.deviation_scale(), dtype=float)
        q0, self.v_ss = (np.asarray(a, dtype=float) for a in model.steady_sliding(0.0))
        self.q0 = q0
        self.L = _velocity_map(model, friction)
        #: reference normal force at steady sliding [N] (scale of the regularization)
        self.N0 = abs(float(d.N0))
        lam = float(np.max(np.abs(model.linearize().eigenvalues)))
        #: output spacing [s]: 0.05 / (largest |eigenvalue| at steady sliding), at most 1e-4 s
        self.h_out = min(0.05 / lam, 1e-4)
        #: IDAS's first step [s]: a tenth of the BDF1 estimate sqrt(2 rtol) / |lambda|_max (the
        #: default, 1e-3 of the horizon in the absence of a start rate, costs ~5 more steps per call)
        self.h0 = 0.1 * np.sqrt(2 * rtol) / lam

        res = model.residual()
        x, t, sigma = ca.SX.sym("x", 2 * n), ca.SX.sym("t"), ca.SX.sym("sigma")
        a, N, Ff = ca.SX.sym("a", n), ca.SX.sym("N"), ca.SX.sym("Ff")
        q = ca.DM(q0) + ca.DM(self.v_ss) * t + ca.DM(self.T) * x[:n]
        v = ca.DM(self.v_ss) + ca.DM(self.T) * x[n:]
        r = res(t, q, v, a, N, ca.DM.zeros(3), sigma)
        w = ca.dot(ca.DM(self.L), v)
        wdot = ca.dot(ca.DM(self.L), a)
        # the residual is bilinear in (sigma, N) through F_f = mu sigma N: d res / d F_f
        if self.mu > 0:
            gF = ca.jacobian(ca.jacobian(r, sigma), N) / self.mu
        else:
            gF = ca.SX.zeros(r.shape[0])
        r0 = ca.substitute(r, sigma, ca.SX(0.0))
        self._sym = {"x": x, "t": t, "sigma": sigma}
        eps = ca.SX.sym("eps")
        self._z = {
            "slip": (ca.vertcat(a, N), r, sigma),
            "stick": (ca.vertcat(a, N, Ff), ca.vertcat(r0 + Ff * gF, wdot), sigma),
            "regularized": (
                ca.vertcat(a, N),
                ca.substitute(r, sigma, ca.tanh(N * w / (eps * self.N0))),
                eps,
            ),
        }
        self._zc = {}
        #: (kind, par) -> (Mx, Mt, c) with z = Mx x + Mt t + c, where z is affine in (x, t)
        self._affine: dict[tuple[str, float], tuple[NDArray, NDArray, NDArray]] = {}
        xt = ca.vertcat(x, t)
        for kind in ("slip", "stick"):  # the regularized z is implicit: IDAS finds it (calc_ic)
            z, alg, par = self._z[kind]
            zc = -ca.solve(ca.jacobian(alg, z), ca.substitute(alg, z, ca.SX.zeros(z.shape[0])))
            self._zc[kind] = ca.Function(f"zc_{kind}", [x, t, par], [zc])
            if ca.is_linear(zc, xt):
                for p in ((1.0, -1.0) if kind == "slip" else (0.0,)):
                    zp = ca.substitute(zc, par, ca.SX(p))
                    M = np.array(ca.evalf(ca.substitute(ca.jacobian(zp, xt), xt, ca.DM.zeros(xt.shape[0]))))
                    c = np.array(ca.evalf(ca.substitute(zp, xt, ca.DM.zeros(xt.shape[0])))).ravel()
                    self._affine[(kind, p)] = (M[:, : 2 * n], M[:, 2 * n], c)
        self._segments: dict[tuple[str, int], _Segment] = {}
        det = ca.det(ca.jacobian(r, self._z["slip"][0]))
        self._det = ca.Function("det", [x, t, sigma], [det])
        #: det d res/d(a, N) does not depend on the state (linear models): cache it per sigma
        self._det_const = not ca.depends_on(det, xt)
        self._det_cache: dict[float, float] = {}

    # --------------------------------------------------------------- numerics
    def affine_z(self, kind: str, par: float) -> tuple[NDArray, NDArray, NDArray] | None:
        """``(Mx, Mt, c)`` with consistent ``z = Mx x + Mt t + c`` in mode (kind, par), or None.

        The chapter's models are linear in the deviations in each mode, so this exact
        affine form (from the symbolic DAE) replaces a CasADi call per evaluation.
        """
        return self._affine.get((kind, float(par)))

    def consistent_z(self, kind: str, x: NDArray, t: float, par: float) -> NDArray:
        """Algebraic unknowns consistent with the state ``x`` at time ``t`` [s]."""
        aff = self._affine.get((kind, float(par)))
        if aff is not None:
            Mx, Mt, c = aff
            return Mx @ x + Mt * t + c
        return np.asarray(self._zc[kind](x, t, par)).ravel()

    def rate_map(self, kind: str, par: float) -> tuple[NDArray, NDArray, NDArray] | None:
        """``(A, At, b)`` with ``dx/dt = A x + At t + b`` in mode (kind, par), or None if not affine."""
        aff = self._affine.get((kind, float(par)))
        if aff is None:
            return None
        Mx, Mt, c = aff
        n, T = self.n, self.T[:, None]
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:] = Mx[:n] / T
        zero = np.zeros(n)
        return A, np.concatenate([zero, Mt[:n] / self.T]), np.concatenate([zero, c[:n] / self.T])

    def sliding_map(self) -> tuple[NDArray, float]:
        """``(Lw, w0)`` with the sliding velocity ``w = Lw @ x + w0``."""
        return np.concatenate([np.zeros(self.n), self.L * self.T]), float(self.L @ self.v_ss)

    def _determinant(self, x: NDArray, t: float, sigma: float) -> float:
        if not self._det_const:
            return float(self._det(x, t, sigma))
        if sigma not in self._det_cache:
            self._det_cache[sigma] = float(self._det(x, t, sigma))
        return self._det_cache[sigma]

    def determinant_ratio(self, x: NDArray, t: float, sigma: float) -> float:
        """det d res/d(a, N) in slip mode ``sigma`` over the frictionless one.

        Not positive: the accelerations are not determined by the state in that mode
        (the kinematic constraint of spec section 2, (7.38) for the support model).
        """
        return self._determinant(x, t, sigma) / self._determinant(x, t, 0.0)

    def sliding_velocity(self, x: NDArray) -> NDArray:
        """Sliding velocity w for states ``x`` of shape (2n,) or (2n, K)."""
        v = self.v_ss[:, None] + self.T[:, None] * np.reshape(x, (2 * self.n, -1))[self.n:]
        return self.L @ v

    def rates(self, x: NDArray, z: NDArray) -> NDArray:
        """dx/dt [per s] from states and algebraic unknowns, shapes (2n, K)."""
        return np.concatenate([x[self.n:], z[: self.n] / self.T[:, None]], axis=0)

    # ------------------------------------------------------------ integrators
    def integrator(self, kind: str, n_out: int) -> ca.Function:
        """IDAS integrator of mode ``kind`` with ``n_out`` equally spaced outputs.

        Use :meth:`solve`.
        """
        return self._segment(kind, n_out).F

    def _segment(self, kind: str, n_out: int) -> _Segment:
        key = (kind, n_out)
        seg = self._segments.get(key)
        if seg is None:
            seg = self._segments[key] = _Segment(_build_integrator(self, kind, n_out), 2 * self.n,
                                                  self._z[kind][0].shape[0], n_out)
        return seg

    def solve(self, kind: str, n_out: int, x: NDArray, z: NDArray, t0: float, H: float,
              par: float, f: NDArray | None = None) -> tuple[NDArray, NDArray, dict]:
        """Integrate mode ``kind`` from ``(x, z)`` at ``t0`` over ``H`` [s].

        Returns states (2n, n_out) and algebraic unknowns (nz, n_out) at
        ``t0 + H k / n_out``, k = 1..n_out, and the IDAS statistics. ``f``: the
        state rate at the start if known. Raises RuntimeError when IDAS fails.
        """
        if f is None:
            f = self.rates(x[:, None], z[:, None])[:, 0]
        seg = self._segment(kind, n_out)
        U, Z, stats = seg.run(t0, H, par, x, f, z)
        return U + (H * seg.tau)[None, :] * f[:, None], Z, stats


class _Segment:
    """An IDAS integrator evaluated through a CasADi function buffer on fixed NumPy arrays.

    A plain call of a CasADi Function from Python converts every argument and result
    (tens of microseconds each, more than a short IDAS run); the buffer reads and
    writes the arrays in place.
    """

    def __init__(self, F: ca.Function, nx: int, nz: int, n_out: int) -> None:
        self.F = F
        self.x0, self.z0, self.p = np.zeros(nx), np.zeros(nz), np.zeros(3 + nx)
        self.xf, self.zf = np.zeros(nx * n_out), np.zeros(nz * n_out)
        self.shape_x, self.shape_z = (nx, n_out), (nz, n_out)
        self.tau = np.arange(1, n_out + 1) / n_out
        self.buffer, self.eval = F.buffer()
        for i, a in enumerate((self.x0, self.z0, self.p)):
            self.buffer.set_arg(i, memoryview(a))
        self.buffer.set_res(0, memoryview(self.xf))
        self.buffer.set_res(1, memoryview(self.zf))

    def run(self, t0: float, H: float, par: float, x: NDArray, f: NDArray,
            z: NDArray) -> tuple[NDArray, NDArray, dict]:
        """``u`` (nx, n_out; a view of the buffer), algebraic unknowns (nz, n_out), IDAS statistics."""
        p = self.p
        p[0], p[1], p[2] = t0, H, par
        p[3:] = f
        self.x0[:] = x
        self.z0[:] = z
        self.eval()
        return (self.xf.reshape(self.shape_x, order="F"), self.zf.reshape(self.shape_z, order="F").copy(),
                self.buffer.stats())


def _build_integrator(system: System, kind: str, n_out: int) -> ca.Function:
    """IDAS on ``u = x - (t - t0) f_s``, the state less the linear drift of its start rate.

    With ``f_s`` (the rate at the start ``t0``, a parameter) the start values
    ``u = x_s, u' = 0`` are consistent, so IDAS needs no IDACalcIC (which CasADi would
    start from a zero state derivative and which fails on large rates) when ``z0`` is
    consistent; the regularized DAE, whose ``z`` is implicit, still calls it for ``z``.
    Near the start ``u`` is close to ``x``, so the error weights ``rtol |u| + atol``
    are those of the state itself.
    """
    z, alg, par = system._z[kind]
    x, t = system._sym["x"], system._sym["t"]
    n = system.n
    nx = 2 * n
    tau, p, u = ca.SX.sym("tau"), ca.SX.sym("p", 3 + nx), ca.SX.sym("u", nx)
    fs = p[3:]
    rate = ca.vertcat(x[n:], z[:n] / ca.DM(system.T))
    sub, val = [x, t, par], [u + p[1] * tau * fs, p[0] + p[1] * tau, p[2]]
    rate_u, alg_u = ca.substitute([rate, alg], sub, val)
    dae = {"x": u, "z": z, "p": p, "t": tau, "ode": p[1] * (rate_u - fs), "alg": alg_u}
    opts = {
        "abstol": system.atol, "reltol": system.rtol, "calc_ic": kind == "regularized",
        "max_num_steps": 200000, "disable_internal_warnings": True, "suppress_algebraic": True,
    }
    # horizons of an n_out-point integrator are at most n_out h_out (the callers' rule)
    opts["step0"] = min(system.h0 / (n_out * system.h_out), 0.1)
    grid = np.arange(1, n_out + 1) / n_out
    return ca.integrator(f"idas_{kind}_{n_out}", "idas", dae, 0.0, grid, opts)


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
