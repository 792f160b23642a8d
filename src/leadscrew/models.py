"""The chapter's three lead screw models.

Each model holds a :class:`~leadscrew.params.Drive` and gives

* its nonlinear equations of motion (Sects. 7.1 and 7.5) as a CasADi residual, linear
  in the accelerations and the normal force, for the simulator and the optimizer;
* its linearization about steady sliding in closed form ((7.6)-(7.16), Table 7.2): the
  second-order matrices in the chapter's coordinates and the first-order
  state-space model, batched over array-valued drives;
* the same linearization by automatic differentiation of the nonlinear equations,
  the independent check of the closed forms.

The thread friction coefficient may depend on the sliding speed (:meth:`Drive.mu_at`,
the physics page, :ref:`physics-friction`). Its slope at steady sliding adds the
damping term ``|N_ss| mu'_ss g L^T`` to the linear model, where ``g`` is the friction
force's generalized direction and ``L`` maps the rates to the sliding speed, which
depends on the *friction law* (:data:`FRICTION_LAWS`): ``"book"``, the chapter's
``v = rm theta' / cos(lam)``, or ``"exact"``, ``v = rm theta' cos(lam) + (x' - x1')
sin(lam)``. A model carries its law (``get_model(name, drive, friction="exact")``), so
every linear entry point built on it (state matrix, characteristic polynomial, maps,
loci, root loci) uses the same law; :meth:`LeadScrewModel.linearize` can override it.
With ``mu'_ss = 0`` both laws give the chapter's matrices exactly.

CasADi is imported by the methods that build CasADi functions only, so a linear
analysis (``leadscrew info``, ``eig``, maps, loci) never loads it.

Inputs of the linear models are small deviations about steady sliding of the motor
angle ``theta_i`` [rad], the axial load ``R`` [N] and a disturbance torque on the
screw ``T_d`` [N m]. Outputs are the screw angle ``theta`` [rad], the nut
displacement ``x`` [m], the contact force ``N`` [N] and, where the model has it, the
axial screw displacement ``x1`` [m], all as deviations from steady sliding.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from . import criteria, polynomials
from .errors import ParameterError
from .linear import LinearModel
from .params import PARAMETER_NAMES, Drive

if TYPE_CHECKING:  # pragma: no cover
    import casadi as ca

__all__ = [
    "LeadScrewModel",
    "CompliantThreads",
    "CompliantSupports",
    "ThreeDOF",
    "MODELS",
    "FRICTION_LAWS",
    "get_model",
]

INPUT_NAMES = ("theta_i", "R", "T_d")
INPUT_UNITS = ("rad", "N", "N m")

#: Sliding laws of the thread friction: the chapter's (screw rotation, rigid-thread
#: speed) and the exact sliding velocity along the thread.
FRICTION_LAWS = ("book", "exact")


def _matrix(rows: list[list[Any]]) -> NDArray:
    """Stack nested lists of broadcastable arrays into an array (..., n, m)."""
    flat = np.broadcast_arrays(*(np.asarray(x, dtype=float) for row in rows for x in row))
    n, m = len(rows), len(rows[0])
    return np.stack(flat, axis=-1).reshape(flat[0].shape + (n, m))


class LeadScrewModel(ABC):
    """Base class of the three models: the contract the rest of the toolkit relies on.

    A subclass declares its generalized coordinates and implements the closed-form
    linear pieces (:meth:`second_order`, :meth:`output_map`), the nonlinear residual
    (:meth:`_residual`) and the steady-sliding trajectory (:meth:`steady_sliding`).
    Everything else (state-space matrices, AD linearization, exports) is built here
    from those pieces, once.

    Parameters
    ----------
    drive : Drive, optional
        The drive; the built-in default (Table 7.1) if omitted.
    friction : {"book", "exact"}, optional
        Sliding law of the thread friction (:data:`FRICTION_LAWS`), used by every
        linear result of the model and by its nonlinear residual; it matters only
        where the friction coefficient has a slope at steady sliding.
    """

    #: Short name used by the CLI and in files.
    name: ClassVar[str]
    #: Human-readable title.
    title: ClassVar[str]
    #: Physical generalized coordinates of the nonlinear equations.
    coordinates: ClassVar[tuple[str, ...]]
    #: Names and units of the first-order states (deviations from steady sliding).
    state_names: ClassVar[tuple[str, ...]]
    state_units: ClassVar[tuple[str, ...]]
    #: Names and units of the outputs.
    output_names: ClassVar[tuple[str, ...]]
    output_units: ClassVar[tuple[str, ...]]
    input_names: ClassVar[tuple[str, ...]] = INPUT_NAMES
    input_units: ClassVar[tuple[str, ...]] = INPUT_UNITS
    #: Parameters that enter this model (others are ignored by it).
    parameters: ClassVar[tuple[str, ...]]
    #: Whether the model has the kinematic constraint of the support model ((7.38): the
    #: mass determinant can vanish, and then no motion is consistent).
    kinematic_constraint: ClassVar[bool] = False
    #: The state that the chapter's initial condition perturbs (Sect. 7.4.1).
    perturbed_state: ClassVar[str] = "y1dot"
    #: Equation numbers of the chapter's closed-form criteria of this model, by role:
    #: ``"coefficients"`` (positive coefficients), ``"hurwitz"`` (D4 > 0, D5 > 0),
    #: ``"boundary"`` (the stability boundary) and ``"flutter"`` (undamped flutter range).
    criteria_equations: ClassVar[dict[str, str]] = {}

    def __init__(self, drive: Drive | None = None, *, friction: str = "book") -> None:
        self.drive = Drive() if drive is None else drive
        self.friction = check_friction(friction)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.drive!r}, friction={self.friction!r})"

    def with_drive(self, drive: Drive) -> LeadScrewModel:
        """The same model and friction law for another (possibly batched) drive.

        Parameters
        ----------
        drive : Drive
            The new drive.
        """
        return type(self)(drive, friction=self.friction)

    def without_slope(self) -> LeadScrewModel:
        """The model at ``mu'_ss = 0`` with the same ``mu_ss`` (:meth:`Drive.without_slope`).

        The reference for the negative-slope mechanism (:mod:`leadscrew.mechanisms`).
        """
        return self.with_drive(self.drive.without_slope())

    @property
    def dof(self) -> int:
        """Number of degrees of freedom."""
        return len(self.coordinates)

    # ----------------------------------------------------- closed-form linear
    def second_order(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Closed-form linearization M q'' + C q' + K q = F u about steady sliding.

        Returns
        -------
        M, C, K : ndarray, shape (..., n, n)
            Mass, damping and stiffness matrices in the model's deviation
            coordinates (the chapter's, see :attr:`state_names`).
        F : ndarray, shape (..., n, 3)
            Input matrix for the inputs (theta_i, R, T_d).

        The batch dimensions ``...`` are the drive's :attr:`~Drive.shape`.
        """
        M, C, K, F = self._second_order()
        return self._batched(tuple(_matrix(X) for X in (M, self._with_slope(C), K, F)))

    @abstractmethod
    def _scale(self) -> list:
        """Entries of T in q = q_ss(t) + T y (physical coordinates from the chapter's)."""

    @abstractmethod
    def _friction_row(self) -> list:
        """Generalized direction g of the friction force: each equation gets ``+ g_i F_f``
        on its left side, in physical coordinates (after eliminating N in the support model)."""

    @abstractmethod
    def _velocity_row(self) -> list:
        """L with the sliding velocity ``v = L . q'`` [m/s] (physical rates), for :attr:`friction`."""

    def sliding_row(self) -> NDArray:
        """L with the sliding speed of the friction law, ``v = L . q'`` [m/s] from the physical rates.

        Returns
        -------
        ndarray, shape (..., n)
            For :attr:`friction` (the physics page, :ref:`physics-friction`); the batch
            dimensions ``...`` are the drive's :attr:`~Drive.shape`.
        """
        return _matrix([self._velocity_row()])[..., 0, :]

    def _slope(self) -> Any:
        """|N_ss| mu'_ss [N s/m], the gain of the friction slope term."""
        return np.abs(self.drive.N0) * self.drive.dmu_ss

    def _with_slope(self, C: list) -> list:
        """Damping entries plus the friction slope term |N_ss| mu'_ss (T g)(T L)^T.

        Unchanged (the same objects) when mu'_ss = 0 everywhere, so the chapter's
        matrices stay exact and constant entries stay scalars.
        """
        if not self.drive.has_slope:
            return C
        slope, T = self._slope(), self._scale()
        g, L = self._friction_row(), self._velocity_row()
        n = len(C)
        return [[C[i][j] + slope * (T[i] * g[i]) * (T[j] * L[j]) for j in range(n)] for i in range(n)]

    def output_map(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Outputs as y = Cq q + Cv q' + Ca q'' + Du u (closed form).

        Returns
        -------
        Cq, Cv, Ca : ndarray, shape (..., p, n)
        Du : ndarray, shape (..., p, 3)
        """
        return self._batched(self._output_map())

    def _batched(self, arrays: tuple[NDArray, ...]) -> tuple[NDArray, ...]:
        shape = self.drive.shape
        return tuple(np.broadcast_to(X, shape + X.shape[-2:]) for X in arrays)

    @abstractmethod
    def _second_order(self) -> tuple[list, list, list, list]:
        """M, C, K, F as nested lists (rows) of entries that broadcast against the drive.

        C without the friction slope term (:meth:`_with_slope` adds it).

        Each entry keeps its own shape (a constant stays a scalar), which lets
        :meth:`characteristic_polynomial` skip the work on entries that do not vary.
        """

    @abstractmethod
    def _output_map(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Cq, Cv, Ca, Du as built from the drive (batch shape may be partial)."""

    #: Permutation from the stacked order (q, q') to the model's state order.
    _state_order: ClassVar[tuple[int, ...]]

    @property
    def state_order(self) -> tuple[int, ...]:
        """Permutation from the stacked order (q, q') to :attr:`state_names`."""
        return self._state_order

    def default_ic(self) -> dict[str, float]:
        """The chapter's initial condition (Sect. 7.4.1): the perturbed rate -Omega/2, the rest zero.

        Returns
        -------
        dict of str to float
            ``{perturbed_state: -Omega / 2}`` [rad/s, or m/s for a nut state].
        """
        return {self.perturbed_state: -float(self.drive.Omega) / 2}

    def routh_hurwitz(self) -> criteria.RouthHurwitz | None:
        """The chapter's closed-form Routh-Hurwitz determinants of this model, or None.

        Returns
        -------
        RouthHurwitz or None
            D1 .. D5 and the coefficients ((7.31)-(7.34) for the thread model,
            (7.38)-(7.42) for the support model); None for a model without a closed
            form, and None when the friction coefficient has a slope at steady sliding
            anywhere (``mu'_ss != 0``: the chapter's forms assume it is zero).
        """
        return None if self.drive.has_slope else self._routh_hurwitz()

    def _routh_hurwitz(self) -> criteria.RouthHurwitz | None:
        """The closed form of the model (constant friction), or None without one."""
        return None

    def closed_form_criteria(self) -> dict[str, Any]:
        """The chapter's closed-form stability numbers at this (single) drive, as plain data.

        Returns
        -------
        dict
            ``D1`` .. ``D5`` where :meth:`routh_hurwitz` exists; the undamped
            criteria (``undamped_a2``, ``undamped_discriminant``, ``undamped_flutter_kc``
            [N/m], (7.21)-(7.25)) where the model has them; empty for none, and
            empty when ``mu'_ss != 0`` (see :meth:`routh_hurwitz`).
        """
        rh = self.routh_hurwitz()
        return {} if rh is None else {f"D{i}": float(getattr(rh, f"D{i}")) for i in range(1, 6)}

    def mck(self) -> tuple[NDArray, NDArray, NDArray]:
        """Mass, damping and stiffness matrices, shape (..., n, n)."""
        M, C, K, _ = self.second_order()
        return M, C, K

    def state_matrix(self) -> NDArray:
        """First-order system matrix A (closed form), shape (..., 2n, 2n), batched.

        With the model's friction law (:attr:`friction`) for the slope term.
        """
        return self._state_space()[0]

    def characteristic_polynomial(self) -> NDArray:
        """Coefficients of det(s^2 M + s C + K), highest first, shape (..., 2n + 1).

        With the model's friction law (:attr:`friction`) for the slope term.
        """
        M, C, K, _ = self._second_order()
        return self._full_batch(polynomials.characteristic_polynomial(M, self._with_slope(C), K))

    def _polynomials(self) -> tuple[NDArray, NDArray]:
        """Characteristic polynomials with and without the friction slope term, (..., 2n + 1) each.

        The one without is the polynomial of :meth:`without_slope` (the same matrices at
        the same mu_ss); without a slope both are the same array.
        """
        a = self.characteristic_polynomial()
        if not self.drive.has_slope:
            return a, a
        M, C, K, _ = self._second_order()
        return a, self._full_batch(polynomials.characteristic_polynomial(M, C, K))

    def _full_batch(self, a: NDArray) -> NDArray:
        """Coefficients broadcast to the drive's whole batch shape (a copy where needed)."""
        shape = self.drive.shape + a.shape[-1:]
        return a if a.shape == shape else np.broadcast_to(a, shape).copy()

    def _state_space(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        M, Cd, K, F = self.second_order()
        Cq, Cv, Ca, Du = self.output_map()
        n = self.dof
        Minv = np.linalg.inv(M)
        batch = M.shape[:-2]
        A = np.zeros(batch + (2 * n, 2 * n))
        A[..., :n, n:] = np.eye(n)
        A[..., n:, :n] = -Minv @ K
        A[..., n:, n:] = -Minv @ Cd
        B = np.zeros(batch + (2 * n, F.shape[-1]))
        B[..., n:, :] = Minv @ F
        C = np.concatenate([Cq, Cv], axis=-1) + Ca @ A[..., n:, :]
        D = Du + Ca @ B[..., n:, :]
        p = list(self._state_order)
        return A[..., p, :][..., :, p], B[..., p, :], C[..., :, p], D

    def linearize(self, *, method: str = "closed-form", friction: str | None = None) -> LinearModel:
        """Linear model about steady sliding.

        Parameters
        ----------
        method : {"closed-form", "ad"}, optional
            ``"closed-form"`` uses the chapter's matrices (with the friction slope
            term); ``"ad"`` differentiates the nonlinear CasADi equations
            automatically (the independent check).
        friction : {"book", "exact"}, optional
            Sliding law of the friction slope term; default the model's
            (:attr:`friction`). Both give the same model when ``mu'_ss = 0``.

        Returns
        -------
        LinearModel
            State-space matrices with named states, inputs and outputs; convert with
            :meth:`LinearModel.to_statespace`.
        """
        if self.drive.shape != ():
            raise ParameterError("drive", "linearize() needs a single drive, not a batch")
        if friction is not None and check_friction(friction) != self.friction:
            return type(self)(self.drive, friction=friction).linearize(method=method)
        if method == "closed-form":
            A, B, C, D = self._state_space()
            M, Cd, K, _ = self.second_order()
            second = (M, Cd, K)
        elif method == "ad":
            A, B, C, D = self._ad_state_space()
            second = None
        else:
            raise ParameterError("method", f"must be 'closed-form' or 'ad', got {method!r}")
        return LinearModel(
            model=self.name,
            drive=self.drive,
            A=A,
            B=B,
            C=C,
            D=D,
            state_names=self.state_names,
            state_units=self.state_units,
            input_names=self.input_names,
            input_units=self.input_units,
            output_names=self.output_names,
            output_units=self.output_units,
            second_order=second,
        )

    # ------------------------------------------------------- nonlinear (CasADi)
    @abstractmethod
    def _residual(self, t, q, v, a, N, u, sigma) -> list:
        """Residuals of the equations of motion; linear in (a, N)."""

    @abstractmethod
    def _outputs(self, q, v, a, N) -> list:
        """Physical outputs (theta, x, N[, x1]) in absolute terms."""

    @abstractmethod
    def steady_sliding(self, t: float) -> tuple[NDArray, NDArray]:
        """Coordinates and velocities of steady sliding at a time.

        Parameters
        ----------
        t : float, [s]
            Time.

        Returns
        -------
        q, v : ndarray, shape (n,)
            The coordinates :attr:`coordinates` (rad or m) and their rates.
        """

    def deviation_scale(self) -> NDArray:
        """Diagonal of T in q = q_ss(t) + T y (maps the chapter's coordinates to physical)."""
        return np.array(self._scale())

    def residual(self) -> ca.Function:
        """Nonlinear equations of motion as a CasADi residual.

        Returns
        -------
        casadi.Function
            ``res(t, q, v, a, N, u, sigma)`` with ``t`` [s], ``q`` the coordinates
            :attr:`coordinates` (rad or m), ``v`` their rates, ``a`` their
            accelerations, ``N`` the normal contact force [N], ``u`` the input
            deviations (theta_i [rad], R [N], T_d [N m]) and ``sigma`` the slip mode
            (friction force ``mu * sigma * N`` along the thread, sigma =
            sgn(N * sliding velocity) = +1 or -1; ``mu`` is ``mu(v)`` of the drive with
            the sliding speed of the model's friction law). Its ``n + 1`` residuals are zero
            on a motion; they are linear in ``(a, N)``. The bearing torque T0 and
            the guide force F0 act against sgn(theta').
        """
        return self._residual_function("residual")

    @classmethod
    def residual_in_parameters(cls, *, friction: str = "book",
                               fixed: Mapping[str, float] | None = None) -> ca.Function:
        """:meth:`residual` of the model class with the drive parameters as an input, built once for a family.

        The same equations as :meth:`residual` with constant friction (``mu(v) = mu``):
        ``res(t, q, v, a, N, u, sigma, p)`` with ``p`` the drive parameters in
        :data:`~leadscrew.params.PARAMETER_NAMES` order (their units as in
        :class:`~leadscrew.params.Drive`). A family of drives (a sweep, a continuation)
        evaluates one function instead of building a residual per drive.

        Parameters
        ----------
        friction : {"book", "exact"}, optional
            Sliding law of the friction (:data:`FRICTION_LAWS`).
        fixed : mapping, optional
            Parameters held at a value (e.g. ``{"T0": 0.0, "F0": 0.0}``, which makes the
            residual affine in the rates); their entries of ``p`` are ignored.

        Returns
        -------
        casadi.Function
        """
        import casadi as ca

        p = ca.SX.sym("p", len(PARAMETER_NAMES))
        values = {name: p[i] for i, name in enumerate(PARAMETER_NAMES)}
        values.update(fixed or {})
        model = cls(_SymbolicDrive(**values), friction=friction)  # type: ignore[arg-type]
        return model._residual_function("residual_in_parameters", p)

    def _residual_function(self, name: str, p: Any = None) -> ca.Function:
        """The CasADi function of :meth:`_residual`; the parameter symbols ``p`` a last input if given."""
        import casadi as ca

        n = self.dof
        t, sigma, N = ca.SX.sym("t"), ca.SX.sym("sigma"), ca.SX.sym("N")
        q, v, a = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("a", n)
        u = ca.SX.sym("u", 3)
        res = ca.vertcat(*self._residual(t, q, v, a, N, u, sigma))
        inputs, names = [t, q, v, a, N, u, sigma], ["t", "q", "v", "a", "N", "u", "sigma"]
        if p is not None:
            inputs, names = [*inputs, p], [*names, "p"]
        return ca.Function(name, inputs, [res], names, ["res"])

    def equations_of_motion(self) -> ca.Function:
        """Explicit form of :meth:`residual` in a slip mode.

        Returns
        -------
        casadi.Function
            ``eom(t, q, v, u, sigma) -> (a, N)``: accelerations and normal force
            [N], solved from the residual (exactly, it is linear in them).
        """
        import casadi as ca

        n = self.dof
        res = self.residual()
        t, sigma = ca.SX.sym("t"), ca.SX.sym("sigma")
        q, v, u = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("u", 3)
        w = ca.SX.sym("w", n + 1)
        r = res(t, q, v, w[:n], w[n], u, sigma)
        J = ca.jacobian(r, w)
        r0 = ca.substitute(r, w, ca.DM.zeros(n + 1))
        sol = -ca.solve(J, r0)
        return ca.Function(
            "eom", [t, q, v, u, sigma], [sol[:n], sol[n]], ["t", "q", "v", "u", "sigma"], ["a", "N"]
        )

    def output_function(self) -> ca.Function:
        """``out(q, v, a, N)``: the absolute physical outputs (see :attr:`output_names`)."""
        import casadi as ca

        n = self.dof
        q, v, a, N = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("a", n), ca.SX.sym("N")
        return ca.Function("outputs", [q, v, a, N], [ca.vertcat(*self._outputs(q, v, a, N))])

    def _ad_state_space(self, t0: float = 0.37) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Jacobians of the nonlinear equations at steady sliding (time t0, any)."""
        import casadi as ca

        n = self.dof
        d = self.drive
        eom, out = self.equations_of_motion(), self.output_function()
        y, u = ca.SX.sym("y", 2 * n), ca.SX.sym("u", 3)
        T = self.deviation_scale()
        q_ss, v_ss = self.steady_sliding(t0)
        q = q_ss + T * y[:n]
        v = v_ss + T * y[n:]
        sigma = float(d.s)
        a, N = eom(t0, q, v, u, sigma)
        ydot = ca.vertcat(y[n:], a / T)  # steady sliding has zero acceleration
        a0, N0 = eom(t0, q_ss, v_ss, ca.DM.zeros(3), sigma)
        z0 = out(q_ss, v_ss, a0, N0)
        yout = out(q, v, a, N) - z0
        f = ca.Function("lin", [y, u], [ca.jacobian(ydot, y), ca.jacobian(ydot, u),
                                         ca.jacobian(yout, y), ca.jacobian(yout, u)])
        A, B, C, D = (np.array(X) for X in f(np.zeros(2 * n), np.zeros(3)))
        p = list(self._state_order)
        return A[p, :][:, p], B[p, :], C[:, p], D

    # ---------------------------------------------------------------- helpers
    def _sliding_velocity(self, v) -> Any:
        """Sliding velocity L . v [m/s] of the friction law, from the physical rates v."""
        return sum(Lj * v[j] for j, Lj in enumerate(self._velocity_row()))

    def _common(self):
        """Frequently used drive quantities (arrays broadcast over a batch)."""
        d = self.drive
        return d, d.lam, np.sin(d.lam), np.cos(d.lam), d.tan_lam


def check_friction(friction: str) -> str:
    """The friction law, checked against :data:`FRICTION_LAWS`.

    Parameters
    ----------
    friction : str
        ``"book"`` or ``"exact"``.

    Raises
    ------
    ParameterError
        For another value.
    """
    if friction not in FRICTION_LAWS:
        raise ParameterError("friction", f"must be one of {', '.join(FRICTION_LAWS)}, got {friction!r}")
    return friction


def _friction(d: Drive, N, sigma, v):
    """Friction force along the thread, mu(|v|) * sigma * N [N], v the sliding velocity [m/s].

    The constant ``mu * sigma * N`` (exactly the chapter's) when mu does not depend on v.
    """
    import casadi as ca

    if not d.velocity_dependent:
        return d.mu * sigma * N
    return d.mu_at(ca.fabs(v), exp=ca.exp) * sigma * N


class _SymbolicDrive(SimpleNamespace):
    """The drive of :meth:`LeadScrewModel.residual_in_parameters`: parameters as CasADi symbols."""

    velocity_dependent = False


def _lead_trig(d: Drive) -> tuple[Any, Any]:
    """``(sin(lam), cos(lam))`` for the CasADi residuals: floats of a drive, or CasADi expressions of
    the lead angle symbol of :meth:`LeadScrewModel.residual_in_parameters`."""
    if isinstance(d.lam_deg, float | int):
        lam = math.radians(d.lam_deg)
        return math.sin(lam), math.cos(lam)
    import casadi as ca

    lam = d.lam_deg * (math.pi / 180.0)
    return ca.sin(lam), ca.cos(lam)


def _screw_equation(d: Drive, t, theta, omega, alpha, N, u, sigma, vs):
    """Residual of the screw's rotational equation (all three models); vs the sliding velocity."""
    import casadi as ca

    sl, cl = _lead_trig(d)
    Ff = _friction(d, N, sigma, vs)
    torque = (
        d.k * (d.Omega * t + u[0] - theta)
        - d.c * omega
        - d.T0 * ca.sign(omega)
        + u[2]
        + d.rm * (N * sl - Ff * cl)
    )
    return d.I * alpha - torque


def _nut_equation(d: Drive, omega, ax, N, u, sigma, vs):
    """Residual of the nut's axial equation (all three models); vs the sliding velocity."""
    import casadi as ca

    sl, cl = _lead_trig(d)
    Ff = _friction(d, N, sigma, vs)
    return d.m * ax - (d.R + u[1] - d.F0 * ca.sign(omega) - N * cl - Ff * sl)


def _support_equation(d: Drive, x1, v1, a1, N, sigma, vs):
    """Residual of the screw's axial equation (support and 3-DOF models); vs the sliding velocity."""
    sl, cl = _lead_trig(d)
    Ff = _friction(d, N, sigma, vs)
    return d.m1 * a1 - (-d.k1 * x1 - d.c1 * v1 + N * cl + Ff * sl)


class CompliantThreads(LeadScrewModel):
    """2-DOF model with compliant threads (Sect. 7.1.2), the chapter's main model.

    Coordinates: screw angle ``theta`` [rad] and nut position ``x`` [m]; the chapter's
    deviation coordinates are ``y1 = theta - Omega t - u10`` and ``y2`` with
    ``x = rm tan(lam) (y2 + Omega t) + x0``, both in radians.

    Parameters
    ----------
    drive : Drive, optional
        The drive; the built-in default (Table 7.1) if omitted.
    friction : {"book", "exact"}, optional
        Sliding law of the thread friction (:data:`FRICTION_LAWS`).
    """

    name = "threads"
    title = "2-DOF, compliant threads"
    coordinates = ("theta", "x")
    state_names = ("y1", "y2", "y1dot", "y2dot")
    state_units = ("rad", "rad", "rad/s", "rad/s")
    output_names = ("theta", "x", "N")
    output_units = ("rad", "m", "N")
    parameters = ("rm", "lam_deg", "I", "k", "c", "T0", "R", "mu", "Omega", "F0", "m", "kc", "cc",
                  "mu_s", "v_s", "mu_v")
    criteria_equations = {"coefficients": "(7.31)-(7.32)", "hurwitz": "(7.33)-(7.34)", "D4": "(7.33)",
                          "D5": "(7.34)", "flutter": "(7.25)"}
    _state_order = (0, 1, 2, 3)

    def _routh_hurwitz(self) -> criteria.RouthHurwitz:
        """D1 .. D5 of the thread model, (7.31)-(7.34) (see :meth:`LeadScrewModel.routh_hurwitz`)."""
        return criteria.routh_hurwitz_threads(self.drive)

    def closed_form_criteria(self) -> dict[str, Any]:
        """D1 .. D5 and the undamped criteria (7.21)-(7.25) (:meth:`LeadScrewModel.closed_form_criteria`)."""
        if self.drive.has_slope:
            return {}
        lo, hi = criteria.flutter_kc(self.drive)
        und = criteria.undamped_threads(self.drive)
        return {**super().closed_form_criteria(), "undamped_a2": float(und.a2),
                "undamped_discriminant": float(und.discriminant),
                "undamped_flutter_kc": [float(lo), float(hi)]}

    def _second_order(self):
        d, lam, sl, cl, t = self._common()
        ms = d.mu_ss * d.s
        kb, cb = d.kbar_c, d.cbar_c
        M = [[d.I, 0.0], [0.0, d.mbar]]

        def coupled(k0, kb):
            return [
                [k0 + kb - ms / t * kb, -kb + ms / t * kb],
                [-kb - ms * t * kb, kb + ms * t * kb],
            ]

        K = coupled(d.k, kb)
        C = coupled(d.c, cb)
        F = [[d.k, 0.0, 1.0], [0.0, d.rm * t, 0.0]]
        return M, C, K, F

    def _scale(self):
        return [1.0, self.drive.rm * self.drive.tan_lam]

    def _friction_row(self):
        d, lam, sl, cl, t = self._common()
        return [d.rm * cl, sl]

    def _velocity_row(self):
        d, lam, sl, cl, t = self._common()
        return [d.rm / cl, 0.0] if self.friction == "book" else [d.rm * cl, sl]

    def _output_map(self):
        d, lam, sl, cl, t = self._common()
        z = np.zeros_like(np.asarray(d.kc * d.cc * d.rm, dtype=float))
        Cq = _matrix([[1.0, 0.0], [0.0, d.rm * t], [-d.kc * d.rm * sl, d.kc * d.rm * sl]])
        Cv = _matrix([[0.0, 0.0], [0.0, 0.0], [-d.cc * d.rm * sl, d.cc * d.rm * sl]])
        Ca = _matrix([[z, z], [z, z], [z, z]])
        Du = _matrix([[z, z, z], [z, z, z], [z, z, z]])
        return Cq, Cv, Ca, Du

    def _residual(self, t, q, v, a, N, u, sigma):
        d = self.drive
        sl, cl = _lead_trig(d)
        delta = q[1] * cl - d.rm * q[0] * sl
        ddelta = v[1] * cl - d.rm * v[0] * sl
        vs = self._sliding_velocity(v) if d.velocity_dependent else None
        return [
            _screw_equation(d, t, q[0], v[0], a[0], N, u, sigma, vs),
            _nut_equation(d, v[0], a[1], N, u, sigma, vs),
            N - (d.kc * delta + d.cc * ddelta),
        ]

    def _outputs(self, q, v, a, N):
        return [q[0], q[1], N]

    def steady_sliding(self, t):
        d, lam, sl, cl, tl = self._common()
        x0 = (d.delta0 + d.rm * sl * d.u10) / cl
        q = np.array([d.Omega * t + d.u10, d.rm * tl * d.Omega * t + x0])
        v = np.array([d.Omega, d.rm * tl * d.Omega])
        return q, v


class CompliantSupports(LeadScrewModel):
    """2-DOF model with rigid threads and axially compliant supports (Sect. 7.1.1).

    Coordinates: screw angle ``theta`` [rad] and axial screw displacement ``x1`` [m];
    the nut follows the thread, ``x = x1 + rm tan(lam) theta``, and the normal force
    is the constraint force (an algebraic unknown). Deviation coordinates:
    ``y1 = theta - Omega t - u10`` and ``y2`` with ``x1 = rm tan(lam) y2 + u20``.

    Parameters
    ----------
    drive : Drive, optional
        The drive; the built-in default (Table 7.1) if omitted.
    friction : {"book", "exact"}, optional
        Sliding law of the thread friction (:data:`FRICTION_LAWS`).
    """

    name = "supports"
    title = "2-DOF, axially compliant supports"
    coordinates = ("theta", "x1")
    state_names = ("y1", "y2", "y1dot", "y2dot")
    state_units = ("rad", "rad", "rad/s", "rad/s")
    output_names = ("theta", "x", "N", "x1")
    output_units = ("rad", "m", "N", "m")
    parameters = ("rm", "lam_deg", "I", "k", "c", "T0", "R", "mu", "Omega", "F0", "m", "m1", "k1", "c1",
                  "mu_s", "v_s", "mu_v")
    kinematic_constraint = True
    criteria_equations = {"coefficients": "(7.38)-(7.40)", "hurwitz": "(7.41)-(7.42)", "boundary": "(7.49)"}
    _state_order = (0, 1, 2, 3)

    def _routh_hurwitz(self) -> criteria.RouthHurwitz:
        """D1 .. D5 of the support model, (7.38)-(7.42) (see :meth:`LeadScrewModel.routh_hurwitz`)."""
        return criteria.routh_hurwitz_supports(self.drive)

    def _second_order(self):
        d, lam, sl, cl, t = self._common()
        mr2 = d.m * d.rm**2
        M = [
            [d.I - d.xi0 * t * mr2, -d.xi0 * t * mr2],
            [t**2 * mr2, t**2 * (d.m + d.m1) * d.rm**2],
        ]
        C = [[d.c, 0.0], [0.0, d.c1 * d.rm**2 * t**2]]
        K = [[d.k, 0.0], [0.0, d.k1 * d.rm**2 * t**2]]
        F = [[d.k, -d.rm * d.xi0, 1.0], [0.0, d.rm * t, 0.0]]
        return M, C, K, F

    def _scale(self):
        return [1.0, self.drive.rm * self.drive.tan_lam]

    def _friction_row(self):
        # N eliminated with the nut equation: the friction change acts on the screw
        # through rm (cos(lam) - xi0 sin(lam)) and cancels from the axial equation
        d, lam, sl, cl, t = self._common()
        return [d.rm * (cl - d.xi0 * sl), 0.0]

    def _velocity_row(self):
        # the nut follows the thread, x' - x1' = rm tan(lam) theta': both laws give rm theta' / cos(lam)
        d, lam, sl, cl, t = self._common()
        return [d.rm / cl, 0.0] if self.friction == "book" else [d.rm * cl + d.rm * t * sl, 0.0]

    def _output_map(self):
        d, lam, sl, cl, t = self._common()
        rt = d.rm * t
        z = np.zeros_like(np.asarray(rt * d.m, dtype=float))
        # N r20 = R - F0 s - m x'' (nut equation), x = rm tan(lam) (y1 + y2)
        Cq = _matrix([[1.0, z], [rt, rt], [z, z], [z, rt]])
        Cv = _matrix([[z, z], [z, z], [z, z], [z, z]])
        Ca = _matrix([[z, z], [z, z], [-d.m * rt / d.r20, -d.m * rt / d.r20], [z, z]])
        Du = _matrix([[z, z, z], [z, z, z], [z, 1.0 / d.r20, z], [z, z, z]])
        if d.has_slope:  # the friction change enters the nut equation: - sin(lam) |N_ss| mu'_ss v / r20
            T, L = self._scale(), self._velocity_row()
            row = [-sl * self._slope() * T[j] * L[j] / d.r20 for j in range(2)]
            Cv = _matrix([[z, z], [z, z], row, [z, z]])
        return Cq, Cv, Ca, Du

    def _residual(self, t, q, v, a, N, u, sigma):
        d = self.drive
        sl, cl = _lead_trig(d)
        rt = d.rm * sl / cl
        ax = a[1] + rt * a[0]
        vs = self._sliding_velocity(v) if d.velocity_dependent else None
        return [
            _screw_equation(d, t, q[0], v[0], a[0], N, u, sigma, vs),
            _nut_equation(d, v[0], ax, N, u, sigma, vs),
            _support_equation(d, q[1], v[1], a[1], N, sigma, vs),
        ]

    def _outputs(self, q, v, a, N):
        rt = self.drive.rm * self.drive.tan_lam
        return [q[0], q[1] + rt * q[0], N, q[1]]

    def steady_sliding(self, t):
        d = self.drive
        return np.array([d.Omega * t + d.u10, d.u20]), np.array([d.Omega, 0.0])


class ThreeDOF(LeadScrewModel):
    """3-DOF model with compliant threads and compliant supports (Sect. 7.5).

    Coordinates: screw angle ``theta`` [rad], nut position ``x`` [m] and axial screw
    displacement ``x1`` [m]. The states are the chapter's ``y1 .. y6``: deviations of
    (theta, theta', x, x', x1, x1') from steady sliding, so the state matrix has
    rows 2, 4 and 6 of Table 7.2. The chapter neglects T0 and F0 here; they enter as
    in the 2-DOF models (and do not change the linearization).

    Parameters
    ----------
    drive : Drive, optional
        The drive; the built-in default (Table 7.1) if omitted.
    friction : {"book", "exact"}, optional
        Sliding law of the thread friction (:data:`FRICTION_LAWS`).
    """

    name = "3dof"
    title = "3-DOF, compliant threads and supports"
    coordinates = ("theta", "x", "x1")
    state_names = ("y1", "y2", "y3", "y4", "y5", "y6")
    state_units = ("rad", "rad/s", "m", "m/s", "m", "m/s")
    output_names = ("theta", "x", "N", "x1")
    output_units = ("rad", "m", "N", "m")
    parameters = tuple(Drive().as_dict())
    perturbed_state = "y2"
    _state_order = (0, 3, 1, 4, 2, 5)

    def _second_order(self):
        d, lam, sl, cl, t = self._common()
        M = [[d.I, 0.0, 0.0], [0.0, d.m, 0.0], [0.0, 0.0, d.m1]]

        def coupled(k0, kcx, k1):
            # N = kcx * delta, delta = cos(lam) (x - x1) - rm sin(lam) theta; torque -rm r10 N,
            # nut force -r20 N, screw axial force +r20 N
            g = [-d.rm * sl, cl, -cl]
            rows = [-d.rm * d.r10, -d.r20, d.r20]
            base = [[k0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, k1]]
            return [[base[i][j] - rows[i] * kcx * g[j] for j in range(3)] for i in range(3)]

        K = coupled(d.k, d.kc, d.k1)
        C = coupled(d.c, d.cc, d.c1)
        F = [[d.k, 0.0, 1.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]
        return M, C, K, F

    def _scale(self):
        return [1.0, 1.0, 1.0]

    def _friction_row(self):
        d, lam, sl, cl, t = self._common()
        return [d.rm * cl, sl, -sl]

    def _velocity_row(self):
        d, lam, sl, cl, t = self._common()
        return [d.rm / cl, 0.0, 0.0] if self.friction == "book" else [d.rm * cl, sl, -sl]

    def _output_map(self):
        d, lam, sl, cl, t = self._common()
        z = np.zeros_like(np.asarray(d.kc * d.cc * d.rm, dtype=float))
        g = [-d.rm * sl, cl, -cl]
        Cq = _matrix([[1.0, z, z], [z, 1.0, z], [d.kc * g[0], d.kc * g[1], d.kc * g[2]], [z, z, 1.0]])
        Cv = _matrix([[z, z, z], [z, z, z], [d.cc * g[0], d.cc * g[1], d.cc * g[2]], [z, z, z]])
        Ca = _matrix([[z, z, z]] * 4)
        Du = _matrix([[z, z, z]] * 4)
        return Cq, Cv, Ca, Du

    def _residual(self, t, q, v, a, N, u, sigma):
        d = self.drive
        sl, cl = _lead_trig(d)
        delta = (q[1] - q[2]) * cl - d.rm * q[0] * sl
        ddelta = (v[1] - v[2]) * cl - d.rm * v[0] * sl
        vs = self._sliding_velocity(v) if d.velocity_dependent else None
        return [
            _screw_equation(d, t, q[0], v[0], a[0], N, u, sigma, vs),
            _nut_equation(d, v[0], a[1], N, u, sigma, vs),
            _support_equation(d, q[2], v[2], a[2], N, sigma, vs),
            N - (d.kc * delta + d.cc * ddelta),
        ]

    def _outputs(self, q, v, a, N):
        return [q[0], q[1], N, q[2]]

    def steady_sliding(self, t):
        d, lam, sl, cl, tl = self._common()
        x0 = d.u20 + (d.delta0 + d.rm * sl * d.u10) / cl
        q = np.array([d.Omega * t + d.u10, d.rm * tl * d.Omega * t + x0, d.u20])
        v = np.array([d.Omega, d.rm * tl * d.Omega, 0.0])
        return q, v


#: The three models by their CLI name.
MODELS: dict[str, type[LeadScrewModel]] = {
    cls.name: cls for cls in (CompliantThreads, CompliantSupports, ThreeDOF)
}


def get_model(name: str, drive: Drive | None = None, *, friction: str = "book") -> LeadScrewModel:
    """The model called ``name`` ("threads", "supports" or "3dof") for a drive.

    Parameters
    ----------
    name : {"threads", "supports", "3dof"}
        Key of :data:`MODELS`.
    drive : Drive, optional
        The drive; the built-in default (Table 7.1) if omitted.
    friction : {"book", "exact"}, optional
        Sliding law of the thread friction (:data:`FRICTION_LAWS`), carried by the
        model into every linear result.

    Returns
    -------
    LeadScrewModel

    Raises
    ------
    ParameterError
        For an unknown model name.
    """
    try:
        cls = MODELS[name]
    except KeyError:
        raise ParameterError("model", f"unknown model {name!r}; choose one of {', '.join(MODELS)}") from None
    except TypeError:
        raise ParameterError("model", f"must be one of {', '.join(MODELS)}, got {name!r:.60}") from None
    if drive is not None and not isinstance(drive, Drive):
        raise ParameterError("drive", f"must be a Drive (e.g. Drive(**values)), got {type(drive).__name__}")
    return cls(drive, friction=friction)
