"""Robust damper sizing: the damping that keeps steady sliding stable with a margin over a box.

The chapter shows that damping can stabilize or destabilize a self-locking drive
(Lemmas 7.5 and 7.6: with exactly one of c, cc zero it is unstable), so the damping
must be chosen, not just added. :func:`optimize_damping` chooses it: the tuned
coefficients maximize the worst-case decay margin over the uncertainty box, or
minimize a weighted damping cost subject to a required margin. The semi-infinite
problem is solved by scenario exchange: IPOPT solves the smooth scenario NLP of
:mod:`leadscrew.design.nlp`; a dense eigenvalue scan of the box with local
refinement (:func:`leadscrew.design.box.worst_case`) finds the worst point of the
result; it joins the scenarios until the verified worst case meets the claim.

The NLP is local and the worst-case margin is not concave in the damping (on the
support model it has one maximum at small c and another on the upper bound of c), so
the result is safeguarded: the returned design is never worse, by the verified scan,
than the start design (the best of a coarse grid) or the nominal damping (when it lies
within the bounds). A box that reaches the kinematic constraint (7.48), ``D1 <= 0``,
which no damping removes, and a problem in which no damping within the bounds reaches
a positive margin are reported as infeasible, with the best margin reachable and the
mechanism at its worst case.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import maximum_filter

from .._grid import check_range
from ..errors import ParameterError
from ..maps import MECHANISMS, stability_map
from ..models import LeadScrewModel
from ..params import Drive
from .box import UncertaintyBox, WorstCase, default_scan_points, worst_case, worst_case_map
from .nlp import ScenarioNLP, scenario_data

__all__ = ["DampingDesign", "optimize_damping", "DAMPING_COEFFICIENTS", "OBJECTIVES", "STATUSES"]

#: The damping coefficients that can be tuned (those of the models that have them).
DAMPING_COEFFICIENTS = ("c", "cc", "c1")
#: The objectives of :func:`optimize_damping`.
OBJECTIVES = ("max-margin", "min-damping")
#: The outcomes of :func:`optimize_damping` (:attr:`DampingDesign.status`).
STATUSES: dict[str, str] = {
    "converged": "the verified worst case meets the claim of the scenario NLP (and the requirement)",
    "infeasible": "no damping within the bounds reaches the required margin (for max-margin: a "
                  "positive one); the design is the best found",
    "fallback": "the scenario NLP ended at a design worse than the start design, the nominal one or "
                "an earlier iterate, which is returned instead",
    "max-iterations": "no agreement of claimed and verified margin within max_iter NLPs",
    "stalled": "the worst point was already a scenario: the NLP solution is inaccurate",
}

#: Absolute part of the agreement tolerance between claimed and verified margin [1/s].
MARGIN_ATOL = 1e-3
#: Values of u (scaled tuned coefficient) of the coarse grid that picks the start point.
_START_GRID = np.array([0.0, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 0.6, 1.0])
#: Most start designs (peaks of the coarse grid), each the start of one scenario exchange.
_STARTS = 3
#: Relative difference of verified margins below which the NLP's design is kept (scan noise).
_KEEP_RTOL = 1e-9
#: Step of the finite-difference sensitivities, as a fraction of each range.
_FD_STEP = 1e-3


@dataclass(frozen=True, eq=False)
class DampingDesign:
    """Result of :func:`optimize_damping`.

    Attributes
    ----------
    model : str
        Model name ("threads", "supports" or "3dof").
    drive : Drive
        The input drive with the recommended damping.
    objective : str
        "max-margin" or "min-damping".
    success : bool
        True when the verified worst case meets the claim (and the requirement).
    status : str
        One of :data:`STATUSES`: "converged", "infeasible" (the required margin, for
        max-margin a positive one, cannot be reached within the bounds), "fallback"
        (the NLP ended worse than the start or nominal design, returned instead),
        "max-iterations" or "stalled" (the worst point was already a scenario: the NLP
        solution is inaccurate).
    message : str
        What happened and, on failure, what to change.
    mechanism : str
        What destabilizes steady sliding at the worst case when the verified margin is
        not positive (:data:`leadscrew.maps.MECHANISMS` descriptions), else "".
    damping : dict of str to float
        Recommended damping coefficients, SI units (c [N m s/rad], cc, c1 [N s/m]).
    tune_bounds : dict of str to (float, float)
        Their bounds.
    box : UncertaintyBox
        The uncertain parameters.
    margin : float, [1/s]
        Verified worst-case decay margin: every eigenvalue, for every point of the box,
        has real part <= -margin (from the dense scan with refinement); -inf when the
        box reaches a singular mass matrix (D1 = 0, unbounded growth; None in the JSON).
    claimed_margin : float, [1/s]
        Margin of the last scenario NLP (on its scenarios only); NaN when none ran (a
        box reaching the kinematic constraint). Differs from ``margin`` after a fallback.
    worst_case : dict of str to float
        The point of the box where the verified margin is attained.
    damping_ratio : float, [-]
        Verified worst-case smallest modal damping ratio.
    required_margin : float or None, [1/s]
        The requirement of the min-damping objective.
    required_damping_ratio : float or None, [-]
    cost : float, [-]
        Weighted damping cost sum(w_i * value_i / hi_i) of the recommended design.
    nominal_damping : dict of str to float
        The input drive's damping coefficients.
    nominal_margin : float, [1/s]
        Worst-case margin of the nominal damping over the same box.
    nominal_worst_case : dict of str to float
        Where the nominal margin is attained.
    start_damping : dict of str to float
        The start design: the best, over the box's 3**d grid, of a coarse grid of
        designs (9 values per tuned coefficient, from its lower bound to its upper bound,
        denser near the lower one) and the nominal damping when it lies within the bounds.
    start_margin : float, [1/s]
        Its verified worst-case margin (dense scan); ``margin`` is never below it,
        nor below ``nominal_margin`` when the nominal damping lies within the bounds.
    iterations : int
        Number of scenario NLPs solved (all starts and phases).
    scenarios : ndarray, shape (S, d)
        Final scenario set of the exchange that gave the design (SI units, columns as
        ``box.names``).
    history_damping : ndarray, shape (iterations, t)
        Damping after each NLP (SI units, columns as ``damping``).
    history_claimed : ndarray, shape (iterations,), [1/s]
    history_margin : ndarray, shape (iterations,), [1/s]
        Verified worst-case margin after each NLP.
    history_worst : ndarray, shape (iterations, d)
        Worst point found after each NLP.
    history_objective : tuple of str, length iterations
        Objective of each NLP (min-damping runs max-margin first).
    sensitivity : dict of str to float
        Derivative of :attr:`sensitivity_of` with respect to each bound, keys ``"NAME.lo"`` and
        ``"NAME.hi"``, per unit of the parameter: forward differences of the scenario
        NLP with the final scenarios (those on a moved face move with it). Empty
        when the design is not the NLP's (fallback, kinematic constraint).
    sensitivity_of : str
        "margin" [1/s] (max-margin, or an infeasible min-damping problem) or "cost".
    scan : WorstCase
        Final dense scan of the box for the recommended design.
    nominal_scan : WorstCase
        The same for the nominal damping.
    wall_s : float, [s]
        Wall-clock time.
    """

    model: str
    drive: Drive
    objective: str
    success: bool
    status: str
    message: str
    mechanism: str
    damping: dict[str, float]
    tune_bounds: dict[str, tuple[float, float]]
    box: UncertaintyBox
    margin: float
    claimed_margin: float
    worst_case: dict[str, float]
    damping_ratio: float
    required_margin: float | None
    required_damping_ratio: float | None
    cost: float
    nominal_damping: dict[str, float]
    nominal_margin: float
    nominal_worst_case: dict[str, float]
    start_damping: dict[str, float]
    start_margin: float
    iterations: int
    scenarios: NDArray[np.float64]
    history_damping: NDArray[np.float64]
    history_claimed: NDArray[np.float64]
    history_margin: NDArray[np.float64]
    history_worst: NDArray[np.float64]
    history_objective: tuple[str, ...]
    sensitivity: dict[str, float]
    sensitivity_of: str
    scan: WorstCase = field(repr=False)
    nominal_scan: WorstCase = field(repr=False)
    wall_s: float = 0.0

    def summary(self) -> dict[str, Any]:
        """Plain-data summary (the JSON of ``leadscrew optimize``; strict JSON: NaN becomes None)."""
        out = {
            "damping": dict(self.damping),
            "margin": self.margin,
            "worst_case": dict(self.worst_case),
            "iterations": self.iterations,
            "wall_s": self.wall_s,
            "model": self.model,
            "objective": self.objective,
            "success": self.success,
            "status": self.status,
            "message": self.message,
            "mechanism": self.mechanism,
            "claimed_margin": self.claimed_margin,
            "required_margin": self.required_margin,
            "damping_ratio": self.damping_ratio,
            "required_damping_ratio": self.required_damping_ratio,
            "cost": self.cost,
            "nominal_damping": dict(self.nominal_damping),
            "nominal_margin": self.nominal_margin,
            "start_damping": dict(self.start_damping),
            "start_margin": self.start_margin,
            "tune_bounds": {k: list(v) for k, v in self.tune_bounds.items()},
            "uncertain": {k: list(v) for k, v in self.box.as_dict().items()},
            "sensitivity": dict(self.sensitivity),
            "sensitivity_of": self.sensitivity_of,
        }
        return {k: {kk: _finite(vv) for kk, vv in v.items()} if isinstance(v, dict) else _finite(v)
                for k, v in out.items()}

    def plot(self, ax: Any = None, **kwargs: Any):
        """Margin over the uncertainty box, nominal damping beside the recommended one.

        Parameters
        ----------
        ax : array of matplotlib.axes.Axes, optional
            Two axes to draw into (one for a single uncertain parameter).
        **kwargs
            Passed to :func:`leadscrew.plotting.damping.plot_margin_map`.

        Returns
        -------
        PlotHandle
        """
        from ..plotting.damping import plot_design

        return plot_design(self, ax=ax, **kwargs)


def _finite(value: Any) -> Any:
    """None for a non-finite float (strict JSON), the value otherwise."""
    if isinstance(value, float | np.floating) and not np.isfinite(value):
        return None
    return value


def _fmt(values: Mapping[str, float]) -> str:
    return ", ".join(f"{k} = {v:.6g}" for k, v in values.items())


def _mass_determinant(model: LeadScrewModel, values: Mapping[str, Any]) -> NDArray:
    """det M of the linear model at some parameter values: independent of the damping.

    For the support model it is ``r_m^2 tan^2(lam) D1`` (7.38), the quantity of the
    kinematic constraint (7.48); the other models' mass matrices are always positive.
    """
    return np.linalg.det(type(model)(model.drive.replace(**values)).second_order()[0])


def _kinematic_point(model: LeadScrewModel, box: UncertaintyBox, n: int) -> dict[str, float] | None:
    """The box point of smallest det M when the kinematic constraint D1 <= 0 is reached on the scan grid."""
    det = _mass_determinant(model, box.grid(n))
    det = np.broadcast_to(det, (n,) * box.ndim)
    k = int(np.argmin(det))
    if det.flat[k] > 0:
        return None
    idx = np.unravel_index(k, det.shape)
    return {name: float(ax[j]) for name, ax, j in zip(box.names, box.axes(n), idx, strict=True)}


def _mechanism(model: LeadScrewModel, design: Mapping[str, float], point: Mapping[str, float]) -> str:
    """What destabilizes steady sliding at one point: the stability map's mechanism flags, in words."""
    drive = model.drive.replace(**design, **point)
    k, c = float(drive.k), float(drive.c)  # every model has them; a 2 x 2 map whose first point is this one
    grid = stability_map(type(model)(drive), ("k", [k, k * (1 + 1e-9)]), ("c", [c, c + 1e-9 * max(c, 1e-6)]),
                         workers=1)
    flags = int(grid.mechanism[0, 0])
    if not flags:
        return "marginal stability: eigenvalues on the imaginary axis"
    return "; ".join(desc for flag, desc in MECHANISMS.items() if flags & flag)


def _check_tune(model: LeadScrewModel, tune: Mapping[str, Any]) -> dict[str, tuple[float, float]]:
    tunable = tuple(n for n in DAMPING_COEFFICIENTS if n in model.parameters)
    if not tune:
        raise ParameterError("tune", f"give at least one damping coefficient to tune ({', '.join(tunable)})")
    out = {}
    for name, spec in tune.items():
        if name not in tunable:
            what = "a damping coefficient of" if name in DAMPING_COEFFICIENTS else "tunable in"
            raise ParameterError(name, f"is not {what} the {model.name!r} model; "
                                       f"tunable: {', '.join(tunable)}")
        try:
            lo, hi = spec
        except (TypeError, ValueError):
            raise ParameterError(name, f"a tuned range must be (lo, hi), got {spec!r}") from None
        lo, hi = check_range(name, lo, hi)
        if lo < 0:
            raise ParameterError(name, f"damping cannot be negative: lower bound {lo:g} < 0")
        out[name] = (lo, hi)
    return out


def optimize_damping(model: LeadScrewModel, tune: Mapping[str, tuple[float, float]],
                     uncertain: Mapping[str, tuple], *, objective: str = "max-margin",
                     min_margin: float | None = None, weights: Mapping[str, float] | None = None,
                     min_damping_ratio: float | None = None, scan_points: int | None = None,
                     max_iter: int = 25, rtol: float = 0.01, progress: bool = False) -> DampingDesign:
    """Damping coefficients that keep steady sliding stable with a margin over an uncertainty box.

    Parameters
    ----------
    model : LeadScrewModel
        The model; its drive supplies every parameter that is neither tuned nor uncertain,
        and its damping values are the nominal design shown for comparison.
    tune : mapping of str to (float, float)
        Damping coefficients to choose, a subset of those of the model among
        ``c`` [N m s/rad], ``cc`` [N s/m] and ``c1`` [N s/m], with bounds
        ``0 <= lo < hi``.
    uncertain : mapping of str to (float, float[, bool])
        Uncertain model parameters with their ranges (SI units, ``lam_deg`` in degrees),
        ``lo < hi``; the optional flag scans the axis logarithmically.
    objective : {"max-margin", "min-damping"}, optional
        Maximize the worst-case decay margin alpha [1/s], or minimize the damping cost
        ``sum(w_i * value_i / hi_i)`` subject to ``alpha >= min_margin``.
    min_margin : float, [1/s], optional
        Required worst-case decay margin (min-damping objective only).
    weights : mapping of str to float, optional
        Cost weights ``w_i >= 0`` of the tuned coefficients (default 1 each).
    min_damping_ratio : float, [-], optional
        Required smallest modal damping ratio over the box, in [0, 1) (2-DOF models).
    scan_points : int, optional
        Points per axis of the box scans (default about 2500 points in all).
    max_iter : int, optional
        Most scenario NLPs per phase.
    rtol : float, optional
        The verified worst-case margin must be within ``rtol * |claimed| + 1e-3`` 1/s of
        the claimed one.
    progress : bool, optional
        Print one line per iteration on stderr.

    Returns
    -------
    DampingDesign

    Raises
    ------
    ParameterError
        For a tuned name the model does not have, an empty or inverted range, a name
        both tuned and uncertain, an unknown objective or a missing ``min_margin``.

    Notes
    -----
    The scenario NLP is local, and the worst-case margin need not be concave in the
    damping. The start design is the best of a coarse grid of designs (and the nominal
    damping when it lies within the bounds) over the 3**d grid of the box; a scenario
    exchange runs from it and from the next best peaks of that grid (up to three in all),
    and the best verified result is kept. The returned design is never worse, by the
    verified dense scan, than that start design, the nominal damping within the bounds
    and every iterate: when the NLP ends worse beyond the tolerance, the better design is
    returned with status "fallback" and a message saying so. When no design reaches a
    positive margin (max-margin) or the required one (min-damping), the status is
    "infeasible", with the best margin found and the
    mechanism at its worst case; a box that reaches the kinematic constraint (7.48),
    ``D1 <= 0``, which no damping removes, is infeasible without an NLP.

    Examples
    --------
    >>> from leadscrew import Drive, get_model
    >>> from leadscrew.design import optimize_damping
    >>> res = optimize_damping(get_model("threads", Drive(m=5.0)),
    ...                        {"c": (0.0, 0.05), "cc": (0.0, 5000.0)},
    ...                        {"mu": (0.15, 0.3), "kc": (1e5, 1e7, True)})
    >>> res.margin > 0
    True
    """
    start = time.perf_counter()
    bounds = _check_tune(model, tune)
    box = UncertaintyBox.from_mapping(uncertain, model)
    both = sorted(set(bounds) & set(box.names))
    if both:
        raise ParameterError(both[0], "cannot be both tuned and uncertain")
    if objective not in OBJECTIVES:
        raise ParameterError("objective", f"must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    if objective == "min-damping":
        if min_margin is None or not np.isfinite(min_margin):
            raise ParameterError("min_margin", "the min-damping objective needs a required margin [1/s]")
    elif min_margin is not None:
        raise ParameterError("min_margin", "is only used by the min-damping objective")
    w = {name: 1.0 for name in bounds}
    for name, value in (weights or {}).items():
        if name not in bounds:
            raise ParameterError(name, f"has a weight but is not tuned (tuned: {', '.join(bounds)})")
        if not np.isfinite(value) or value < 0:
            raise ParameterError(name, f"weight must be a non-negative number, got {value!r}")
        w[name] = float(value)
    if min_damping_ratio is not None:
        if not 0 <= min_damping_ratio < 1:
            raise ParameterError("min_damping_ratio", f"must lie in [0, 1), got {min_damping_ratio!r}")
        if model.dof > 2:
            raise ParameterError("min_damping_ratio", "is supported for the 2-DOF models only "
                                                      "(its sector test has degree 4n)")

    names = tuple(bounds)
    lo = np.array([bounds[n][0] for n in names])
    span = np.array([bounds[n][1] for n in names]) - lo
    hi = lo + span
    scan_n = default_scan_points(box.ndim) if scan_points is None else scan_points

    def design(u):
        return {n: float(v) for n, v in zip(names, lo + span * np.asarray(u), strict=True)}

    def cost(u):
        return float(sum(w[n] * v / h for (n, v), h in zip(design(u).items(), hi, strict=True)))

    def point(wc):
        return {n: float(v) for n, v in zip(box.names, wc.point, strict=True)}

    def log(msg):
        if progress:
            print(f"optimize_damping: {msg}", file=sys.stderr, flush=True)

    def tol(alpha):  # agreement tolerance of a margin [1/s]
        return rtol * abs(alpha) + MARGIN_ATOL

    def meets_zeta(wc):
        return min_damping_ratio is None or wc.damping_ratio >= min_damping_ratio * (1 - rtol) - 1e-9

    def key(wc):  # ranking of verified designs: the damping-ratio requirement first, then the margin
        return (meets_zeta(wc), wc.margin)

    def worse(a, b):  # a is worse than b beyond the refinement's noise
        return key(a)[0] < key(b)[0] or (key(a)[0] == key(b)[0]
                                         and a.margin < b.margin - _KEEP_RTOL * max(1.0, abs(b.margin)))

    # The nominal damping and the start design, both verified by the dense scan.
    nominal = {n: float(getattr(model.drive, n)) for n in names}
    u_nominal = (np.array([nominal[n] for n in names]) - lo) / span
    nominal_inside = bool(np.all((u_nominal >= 0) & (u_nominal <= 1)))
    nominal_scan = worst_case(model, box, nominal, n=scan_n)
    starts = _start_designs(model, box, lo, span, names, u_nominal if nominal_inside else None,
                            min_damping_ratio)
    u = u_start = starts[0][0]
    start_scan = worst_case(model, box, design(u), n=scan_n)
    log(f"start design {design(u)}: worst case {start_scan.margin:.6g} 1/s "
        f"(nominal damping {nominal_scan.margin:.6g} 1/s)")
    # References of the never-worse guarantee: (label, u, verified worst case).
    pool = [("the start design (best of the coarse grid)", u_start, start_scan)]
    if nominal_inside:
        pool.append(("the nominal damping", u_nominal, nominal_scan))

    history: list[tuple] = []
    scenarios = box.corners()
    kinematic = _kinematic_point(model, box, scan_n)

    def exchange(nlp, phase, u, alpha, alpha_fixed=None):
        nonlocal scenarios, kinematic
        status, sol, wc = "max-iterations", None, None
        for _ in range(max_iter):
            data = scenario_data(model, box, scenarios, bounds)
            sol = nlp.solve(data, u, alpha, alpha_fixed=alpha_fixed)
            wc = worst_case(model, box, design(sol.u), n=scan_n)
            history.append((phase, sol.u, sol.alpha, wc))
            log(f"{phase} iteration {len(history)}: damping {design(sol.u)}, claimed {sol.alpha:.6g} 1/s, "
                f"verified {wc.margin:.6g} 1/s at {point(wc)} ({len(scenarios)} scenarios, "
                f"IPOPT {sol.status})")
            ok_a = wc.margin >= sol.alpha - tol(sol.alpha)
            if ok_a and meets_zeta(wc):
                return "converged", sol, wc
            new = ([] if ok_a else [wc.point]) + ([] if meets_zeta(wc) else [wc.damping_ratio_point])
            known = box.to_unit(scenarios)
            new = [p for p in new if np.min(np.abs(known - box.to_unit(p)).max(axis=1)) > 1e-7]
            if not new:
                status = "stalled"
                break
            det = [_mass_determinant(model, dict(zip(box.names, p, strict=True))) for p in new]
            if min(det) <= 0:  # a sliver of the kinematic constraint between the grid points
                kinematic = dict(zip(box.names, map(float, new[int(np.argmin(det))]), strict=True))
                status = "kinematic"
                break
            scenarios = np.vstack([scenarios] + [np.atleast_2d(p) for p in new])
            u, alpha = sol.u, min(sol.alpha, wc.margin)
        return status, sol, wc

    def iterates(phase=None):
        return [(f"the NLP iterate {k + 1}", h[1], h[3]) for k, h in enumerate(history)
                if phase is None or h[0] == phase]

    def safeguard(status, sol, wc, phase, feasible=None):
        """The best verified design: the final NLP one, a reference or an earlier iterate.

        Returns (status, note, u, worst case, whether the NLP's sensitivities apply). The
        status becomes "fallback" when the final NLP design is worse beyond the tolerance.
        """
        if feasible is None:  # max-margin: the best verified margin
            best = max(pool + iterates(phase), key=lambda c: key(c[2]))
            if not worse(wc, best[2]):
                return status, "", sol.u, wc, True
            failed = key(wc)[0] < key(best[2])[0] or wc.margin < best[2].margin - tol(best[2].margin)
        else:  # min-damping: the cheapest design that meets the requirement
            best = min([c for c in pool + iterates(phase) if feasible(c[2])], key=lambda c: cost(c[1]))
            if feasible(wc) and cost(sol.u) <= cost(best[1]) + 1e-12:
                return status, "", sol.u, wc, True
            failed = not feasible(wc) or cost(sol.u) > cost(best[1]) * (1 + rtol) + 1e-9
        if not failed:  # within the tolerance: the exchange's status holds, the better design is returned
            note = (f"{best[0]}, {_fmt(design(best[1]))}, is verified slightly better than the last one "
                    f"({best[2].margin:.6g} vs {wc.margin:.6g} 1/s) and is returned")
            return status, note, best[1], best[2], True
        note = (f"the scenario NLP ended at {_fmt(design(sol.u))} with verified worst-case margin "
                f"{wc.margin:.6g} 1/s (exchange {status}), worse than {best[0]}, {_fmt(design(best[1]))} "
                f"at {best[2].margin:.6g} 1/s, which is returned instead")
        log(note)
        return "fallback", note, best[1], best[2], False

    sol, nlp, alpha_fixed, message, mechanism, from_nlp = None, None, None, "", "", False
    required = None if objective == "max-margin" else float(min_margin)
    if kinematic is None:
        omega_ref = float(np.median(1.0 / scenario_data(model, box, box.corners(), bounds)[-1]))
        nlp = ScenarioNLP(model.dof, len(names), omega_ref, zeta=min_damping_ratio)
        runs = []
        for u0, a0 in starts:  # one scenario exchange from each peak of the coarse grid
            scenarios = box.corners()
            runs.append((*exchange(nlp, "max-margin", u0, a0), scenarios))
            if kinematic is not None:
                break
        status, sol, wc, scenarios = max(runs, key=lambda r: key(r[2]))
        if kinematic is None:
            status, message, u, wc, from_nlp = safeguard(status, sol, wc, "max-margin")
    if (required is not None and kinematic is None and wc.margin >= required - tol(required)
            and meets_zeta(wc)):
        offset = float(sum(w[n] * lo_i / h for n, lo_i, h in zip(names, lo, hi, strict=True)))
        weight = np.array([w[n] for n in names])
        nlp = ScenarioNLP(model.dof, len(names), omega_ref, cost=weight * span / hi, cost_offset=offset,
                          zeta=min_damping_ratio)
        alpha_fixed = required
        pool = [("the max-margin design", u, wc)]
        status, sol, wc = exchange(nlp, "min-damping", u, required, alpha_fixed=required)
        if kinematic is None:
            status, message, u, wc, from_nlp = safeguard(
                status, sol, wc, "min-damping",
                feasible=lambda c: c.margin >= required - tol(required) and meets_zeta(c))
    if kinematic is not None:  # no damping removes it: the best verified design so far
        _, u, wc = max(pool + iterates(), key=lambda c: key(c[2]))
        from_nlp, status = False, "infeasible"
        mechanism = _mechanism(model, design(u), kinematic)
        best = (f"growth rates are unbounded near D1 = 0, so the worst-case margin is -inf for every damping "
                f"(returned: {_fmt(design(u))})" if wc.margin == -np.inf else
                f"the best worst-case margin found is {wc.margin:.6g} 1/s, at {_fmt(design(u))}")
        message = (f"the box reaches the kinematic constraint (7.48), D1 <= 0, at {_fmt(kinematic)} "
                   f"(mechanism there: {mechanism}), which no damping removes: D1 = I(m + m1) - m m1 xi0 "
                   f"r_m^2 tan(lam) contains no damping coefficient. Narrow the box in mu or change the "
                   f"masses, the inertia or the lead angle; {best}")
    else:
        base = {
            "converged": f"verified worst-case margin {wc.margin:.6g} 1/s agrees with the claimed "
                         f"{sol.alpha:.6g} 1/s",
            "max-iterations": f"no agreement after {max_iter} iterations per phase (raise max_iter)",
            "stalled": f"the worst point is already a scenario but the NLP claims more than it gives "
                       f"(IPOPT: {sol.status})",
        }.get(status, "")
        message = "; ".join(m for m in (base, message) if m)
        if wc.margin <= 0 or (required is not None and wc.margin < required - tol(required)):
            if wc.margin <= 0:
                mechanism = _mechanism(model, design(u), point(wc))
            at_hi = [n for n, v in design(u).items() if v >= bounds[n][1] * (1 - 1e-6)]
            hint = f"raise the upper bounds of {', '.join(at_hi)}" if at_hi else "widen the tuned bounds"
            if required is None:
                what = "no damping within the bounds keeps steady sliding stable over the whole box"
            else:
                what = f"the required margin {required:g} 1/s cannot be reached within the bounds"
                hint += ", lower the requirement"
            message = (f"{what}: the best worst-case margin is {wc.margin:.6g} 1/s, at {_fmt(design(u))}, "
                       f"attained at {_fmt(point(wc))}" + (f" ({mechanism})" if mechanism else "")
                       + f"; {hint} or narrow the box"
                       + ("" if status == "converged" else f". Note: {message}"))
            status = "infeasible"
    sens = _sensitivity(model, box, bounds, nlp, scenarios, sol, alpha_fixed) if from_nlp else {}
    rec = design(u)
    return DampingDesign(
        model=model.name, drive=model.drive.replace(**rec), objective=objective,
        success=status == "converged", status=status, message=message, mechanism=mechanism, damping=rec,
        tune_bounds=bounds, box=box, margin=float(wc.margin),
        claimed_margin=float(sol.alpha) if sol is not None else float("nan"), worst_case=point(wc),
        damping_ratio=float(wc.damping_ratio), required_margin=required,
        required_damping_ratio=min_damping_ratio, cost=cost(u), nominal_damping=nominal,
        nominal_margin=float(nominal_scan.margin), nominal_worst_case=point(nominal_scan),
        start_damping=design(u_start), start_margin=float(start_scan.margin),
        iterations=len(history), scenarios=scenarios,
        history_damping=np.array([lo + span * h[1] for h in history]).reshape(-1, len(names)),
        history_claimed=np.array([h[2] for h in history]),
        history_margin=np.array([h[3].margin for h in history]),
        history_worst=np.array([h[3].point for h in history]).reshape(-1, box.ndim),
        history_objective=tuple(h[0] for h in history), sensitivity=sens,
        sensitivity_of="margin" if alpha_fixed is None else "cost", scan=wc, nominal_scan=nominal_scan,
        wall_s=time.perf_counter() - start,
    )


def _start_designs(model, box, lo, span, names, u_nominal, min_damping_ratio) -> list[tuple[NDArray, float]]:
    """Start designs (scaled) and their coarse margins, best first: the peaks of a coarse design grid.

    The grid has :data:`_START_GRID` values per tuned coefficient, each design scored by
    its worst case over the box's 3**d grid; the starts are the best :data:`_STARTS`
    local maxima (no two neighbours), and the nominal design leads when it scores best.
    """
    grids = np.meshgrid(*([_START_GRID] * len(names)), indexing="ij")
    values = {n: lo[i] + span[i] * g for i, (n, g) in enumerate(zip(names, grids, strict=True))}
    a_map, z_map = worst_case_map(model, box, values, n=3)
    score = a_map if min_damping_ratio is None else np.where(z_map >= min_damping_ratio, a_map, -np.inf)
    peak = score >= maximum_filter(score, size=3, mode="nearest")
    chosen: list[NDArray] = []
    for k in np.argsort(-score, axis=None, kind="stable"):
        idx = np.array(np.unravel_index(k, score.shape))
        if len(chosen) == _STARTS:
            break
        if (not chosen or peak.flat[k] and np.isfinite(score.flat[k])) and \
                all(np.abs(idx - c).max() > 1 for c in chosen):
            chosen.append(idx)
    out = [(np.array([g[tuple(c)] for g in grids]), float(a_map[tuple(c)])) for c in chosen]
    if u_nominal is not None:
        nominal = {n: lo[i] + span[i] * u_nominal[i] for i, n in enumerate(names)}
        a_nom, z_nom = worst_case_map(model, box, nominal, n=3)
        if (min_damping_ratio is None or z_nom >= min_damping_ratio) and a_nom > out[0][1]:
            out = [(np.asarray(u_nominal, dtype=float), float(a_nom))] + out[:_STARTS - 1]
    return out


def _sensitivity(model, box, bounds, nlp, scenarios, sol, alpha_fixed) -> dict[str, float]:
    """d(objective)/d(bound) by forward differences of the scenario NLP (see DampingDesign)."""
    names = tuple(bounds)
    lo = np.array([bounds[n][0] for n in names])
    span = np.array([bounds[n][1] for n in names]) - lo
    def value(s):  # the margin [1/s] for max-margin, else the cost
        if not s.success:
            return np.nan
        return s.alpha if alpha_fixed is None else s.objective

    base = value(sol)
    data = scenario_data(model, box, scenarios, bounds)
    out: dict[str, float] = {}
    t = len(names)
    for i, n in enumerate(names):
        for which in ("lo", "hi"):
            lb, ub = np.zeros(t), np.ones(t)
            (lb if which == "lo" else ub)[i] += _FD_STEP
            s = nlp.solve(data, sol.u, sol.alpha, u_bounds=(lb, ub), alpha_fixed=alpha_fixed)
            out[f"{n}.{which}"] = float((value(s) - base) / (_FD_STEP * span[i]))
    for k, n in enumerate(box.names):
        for which, b in (("lo", box.lo[k]), ("hi", box.hi[k])):
            step = (b * np.expm1(_FD_STEP * np.log(box.hi[k] / box.lo[k])) if box.log[k]
                    else _FD_STEP * (box.hi[k] - box.lo[k]))
            on_face = np.isclose(scenarios[:, k], b, rtol=1e-9, atol=0.0)
            if not on_face.any():
                out[f"{n}.{which}"] = 0.0
                continue
            moved = scenarios.copy()
            moved[on_face, k] = b + step
            s = nlp.solve(scenario_data(model, box, moved, bounds), sol.u, sol.alpha, alpha_fixed=alpha_fixed)
            out[f"{n}.{which}"] = float((value(s) - base) / step)
    return out
