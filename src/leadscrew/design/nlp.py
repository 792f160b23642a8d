"""The scenario NLP of damper sizing in CasADi: Lienard-Chipart constraints of shifted polynomials.

For one scenario (a point of the uncertainty box) the model's matrices are numbers
except the damping matrix, which is affine in the tuned coefficients,
``C = C_base + sum_i u_i C_i`` with ``u`` the tuned values scaled to [0, 1]. With
``s = w0 z`` (``w0`` a frequency scale of the scenario) and the matrices divided so that
the undamped polynomial has leading and constant coefficient one, the eigenvalues
satisfy ``Re(lambda) <= -alpha`` exactly when ``q(z) = p(z - alpha / w0)`` is Hurwitz,
where ``det((z-a)^2 M + (z-a) C + K) = det(z^2 M + z (C - 2 a M) + (K - a C + a^2 M))``.
The Lienard-Chipart conditions of ``q`` (all coefficients and the Hurwitz minors
Delta_{N-1}, Delta_{N-3}, ... non-negative) are smooth polynomial constraints in
``(u, alpha)``; each minor is divided by the product of its row norms (its Hadamard
bound) so that all constraints live on a scale of one. A minimum damping ratio
``zeta`` is the sector condition: ``p(z e^{-i psi})``, ``psi = arcsin(zeta)``, has all
roots in the left half plane, which for a real ``p`` is the Hurwitz property of the
real polynomial ``|p(z e^{-i psi})|^2`` of degree 2N.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..models import LeadScrewModel
from .box import UncertaintyBox

__all__ = ["lienard_chipart", "scenario_data", "ScenarioNLP", "NLPSolution"]

#: Regularization of the row norms of the Hurwitz minors (their rows never vanish in
#: a damped model; this only keeps the derivatives finite if one does).
_EPS = 1e-24
#: Smallest constraint size used for scaling (see :meth:`ScenarioNLP.solve`).
_SCALE_MIN = 1e-8


def lienard_chipart(a: list) -> list:
    """Lienard-Chipart quantities of a polynomial (coefficients highest first, a[0] > 0).

    Parameters
    ----------
    a : list of casadi.SX
        Coefficients ``a[0] .. a[N]``, highest power first.

    Returns
    -------
    list of casadi.SX
        ``a[1] .. a[N]`` and the relative Hurwitz minors Delta_{N-1}, Delta_{N-3}, ...
        down to Delta_2 or Delta_3 (each divided by its Hadamard bound). All are positive exactly when the
        polynomial is Hurwitz.
    """
    N = len(a) - 1
    H = ca.SX.zeros(N, N)
    for i in range(N):
        for j in range(N):
            idx = 2 * j - i + 1
            if 0 <= idx <= N:
                H[i, j] = a[idx]
    out = list(a[1:])
    for k in range(N - 1, 1, -2):  # Delta_1 = a[1] is already among the coefficients
        sub = H[:k, :k]
        bound = 1
        for i in range(k):
            bound = bound * ca.sqrt(ca.sumsqr(sub[i, :]) + _EPS)
        out.append(ca.det(sub) / bound)
    return out


def scenario_data(model: LeadScrewModel, box: UncertaintyBox, points: NDArray,
                  tune: dict[str, tuple[float, float]]) -> NDArray:
    """Numeric data of the scenarios: normalized M, K and the affine pieces of C.

    Parameters
    ----------
    model : LeadScrewModel
    box : UncertaintyBox
    points : ndarray, shape (S, d)
        Scenario parameter values (SI units).
    tune : dict of str to (float, float)
        Tuned damping coefficients and their bounds (SI units); ``u = 0`` is the lower
        and ``u = 1`` the upper bound.

    Returns
    -------
    ndarray, shape (n*n*(3 + t) + 1, S)
        Per scenario (columns): M', K', C_base', C_1' .. C_t' (row-major) and 1/w0 [s].
    """
    points = np.atleast_2d(points)
    fixed = {name: points[:, i] for i, name in enumerate(box.names)}

    def damping(values):
        M, C, K, _ = model.with_drive(model.drive.replace(**fixed, **values)).second_order()
        return M, C, K

    lo = {k: v[0] for k, v in tune.items()}
    M, C_base, K = damping(lo)
    pieces = []
    for name, (_, b) in tune.items():
        C_hi = damping({**lo, name: b})[1]
        pieces.append(C_hi - C_base)
    n = M.shape[-1]
    det_M, det_K = np.linalg.det(M), np.linalg.det(K)
    w0 = (det_K / det_M) ** (1.0 / (2 * n))
    kappa = det_K ** (1.0 / n)
    scale_m = (w0**2 / kappa)[:, None, None]
    scale_c = (w0 / kappa)[:, None, None]
    blocks = [M * scale_m, K / kappa[:, None, None], C_base * scale_c] + [P * scale_c for P in pieces]
    flat = [B.reshape(len(points), n * n) for B in blocks]
    return np.concatenate(flat + [(1.0 / w0)[:, None]], axis=1).T


@dataclass(frozen=True)
class NLPSolution:
    """One IPOPT solve of the scenario NLP.

    Attributes
    ----------
    u : ndarray, shape (t,)
        Tuned coefficients scaled to [0, 1] of their bounds.
    alpha : float, [1/s]
        Margin variable (fixed for the min-damping objective).
    objective : float
        Objective value: ``-alpha`` [1/s] or the damping cost [-].
    success : bool
    status : str
        IPOPT's return status.
    """

    u: NDArray[np.float64]
    alpha: float
    objective: float
    success: bool
    status: str


class ScenarioNLP:
    """The scenario problem for a fixed model size and tuned set; one IPOPT solver per scenario count.

    Parameters
    ----------
    dof : int
        Degrees of freedom n of the model (characteristic polynomial of degree 2n).
    n_tune : int
        Number of tuned coefficients t.
    omega_ref : float, [1/s]
        Scale of the margin variable (alpha = omega_ref * a).
    cost : ndarray, shape (t,), optional
        Linear cost ``cost @ u`` to minimize; None maximizes the margin instead.
    cost_offset : float, optional
        Constant added to the cost (the cost of the lower bounds).
    zeta : float, optional
        Required smallest damping ratio [-] (sector constraint), or None.
    ipopt : dict, optional
        Extra IPOPT options (the defaults are those of a warm start: ``mu_init = 1e-4``,
        ``bound_push = bound_frac = 1e-6``).
    """

    def __init__(self, dof: int, n_tune: int, omega_ref: float, *, cost: NDArray | None = None,
                 cost_offset: float = 0.0, zeta: float | None = None, ipopt: dict | None = None) -> None:
        self.dof, self.n_tune, self.omega_ref = dof, n_tune, float(omega_ref)
        self.cost = None if cost is None else np.asarray(cost, dtype=float)
        self.cost_offset = float(cost_offset)
        self.zeta = zeta
        # A warm start: the start design is a good one and alpha0 its margin. IPOPT's default
        # barrier mu_init = 0.1 outweighs the objective (alpha / omega_ref ~ 0.3): its first
        # steps drove alpha to -2700 1/s, where every constraint is slack, and the iterates
        # left the start's basin (support model: from c = 5e-4, -391 1/s, to the local
        # optimum c = 0.05, -623 1/s). A small barrier and bound push keep the solve local.
        self.ipopt = {"print_level": 0, "tol": 1e-10, "acceptable_tol": 1e-7, "max_iter": 500,
                      "mu_init": 1e-4, "bound_push": 1e-6, "bound_frac": 1e-6,
                      "sb": "yes", **(ipopt or {})}
        self._scenario = self._scenario_function()
        self._solvers: dict[int, ca.Function] = {}

    @property
    def data_length(self) -> int:
        """Rows of the data of one scenario (see :func:`scenario_data`)."""
        return self.dof**2 * (3 + self.n_tune) + 1

    def _scenario_function(self) -> ca.Function:
        n, t = self.dof, self.n_tune
        u, alpha, d = ca.SX.sym("u", t), ca.SX.sym("alpha"), ca.SX.sym("d", self.data_length)

        def block(i):
            return ca.reshape(d[i * n * n:(i + 1) * n * n], n, n).T  # row-major blocks

        M, K, C = block(0), block(1), block(2)
        for i in range(t):
            C = C + u[i] * block(3 + i)
        a = alpha * d[-1]
        z = ca.SX.sym("z")
        q = ca.det(z**2 * M + z * (C - 2 * a * M) + (K - a * C + a**2 * M))
        g = lienard_chipart(ca.vertsplit(ca.poly_coeff(q, z)))
        if self.zeta is not None:
            p = ca.vertsplit(ca.poly_coeff(ca.det(z**2 * M + z * C + K), z))[::-1]  # lowest first
            psi = float(np.arcsin(self.zeta))
            re = [p[k] * np.cos(k * psi) for k in range(len(p))]
            im = [-p[k] * np.sin(k * psi) for k in range(len(p))]
            prod = [0] * (2 * len(p) - 1)
            for i in range(len(p)):
                for j in range(len(p)):
                    prod[i + j] = prod[i + j] + re[i] * re[j] + im[i] * im[j]
            g += lienard_chipart(prod[::-1])
        self.n_constraints = len(g)
        g = ca.vertcat(*g)
        # Size of each constraint's gradient in the solver's variables (u, alpha / omega_ref).
        jac = ca.jacobian(g, ca.vertcat(u, alpha)) @ ca.diag(ca.vertcat(ca.DM.ones(t), self.omega_ref))
        self._gradient_norm = ca.Function("gradient_norm", [u, alpha, d], [ca.sqrt(ca.sum2(jac**2))])
        return ca.Function("scenario", [u, alpha, d], [g])

    def _solver(self, n_scen: int) -> ca.Function:
        if n_scen not in self._solvers:
            t = self.n_tune
            x = ca.SX.sym("x", t + 1)
            L, m = self.data_length, self.n_constraints
            P = ca.SX.sym("P", (L + m) * n_scen)  # per scenario: data, then constraint scales
            alpha = self.omega_ref * x[t]
            blocks = [P[j * (L + m):(j + 1) * (L + m)] for j in range(n_scen)]
            g = [b[L:] * self._scenario(x[:t], alpha, b[:L]) for b in blocks]
            f = -x[t] if self.cost is None else ca.dot(ca.DM(self.cost), x[:t]) + self.cost_offset
            problem = {"x": x, "p": P, "f": f, "g": ca.vertcat(*g)}
            self._solvers[n_scen] = ca.nlpsol("damping", "ipopt", problem,
                                              {"ipopt": self.ipopt, "print_time": False})
        return self._solvers[n_scen]

    def solve(self, data: NDArray, u0: NDArray, alpha0: float, *,
              u_bounds: tuple[NDArray, NDArray] | None = None,
              alpha_fixed: float | None = None) -> NLPSolution:
        """Solve the scenario NLP with IPOPT.

        Parameters
        ----------
        data : ndarray, shape (L, S)
            Scenario data from :func:`scenario_data`.
        u0 : ndarray, shape (t,)
            Start point of the scaled tuned coefficients.
        alpha0 : float, [1/s]
            Start value of the margin.
        u_bounds : (ndarray, ndarray), optional
            Bounds of u instead of [0, 1] (for sensitivities).
        alpha_fixed : float, [1/s], optional
            Fixes the margin (the min-damping objective).

        Returns
        -------
        NLPSolution
        """
        t = self.n_tune
        solver = self._solver(data.shape[1])
        lo_u, hi_u = (np.zeros(t), np.ones(t)) if u_bounds is None else u_bounds
        if alpha_fixed is None:
            lo_a, hi_a = -np.inf, np.inf
        else:
            lo_a = hi_a = alpha_fixed / self.omega_ref
            alpha0 = alpha_fixed
        x0 = np.concatenate([np.clip(u0, lo_u, hi_u), [alpha0 / self.omega_ref]])
        # Constant constraint scales: the relative minors of well-separated modes can be
        # far below one; dividing each by the norm of its gradient at the start point makes
        # it about the distance to its zero set (signs unchanged), so IPOPT's tolerances
        # mean the same for all. (Its value would not do: the start is often on the zero
        # set of the active constraint, which then got a scale of 1e8.)
        g0 = np.array(self._gradient_norm.map(data.shape[1])(x0[:t], x0[t] * self.omega_ref, data))
        scales = 1.0 / np.clip(g0, _SCALE_MIN, 1.0 / _SCALE_MIN)
        sol = solver(x0=x0, p=np.vstack([data, scales]).T.reshape(-1), lbx=np.concatenate([lo_u, [lo_a]]),
                     ubx=np.concatenate([hi_u, [hi_a]]), lbg=0.0, ubg=np.inf)
        stats = solver.stats()
        x = np.array(sol["x"]).ravel()
        return NLPSolution(u=np.clip(x[:t], lo_u, hi_u), alpha=float(x[t] * self.omega_ref),
                           objective=float(sol["f"]), success=bool(stats["success"]),
                           status=str(stats["return_status"]))
