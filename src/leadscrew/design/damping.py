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
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ParameterError
from ..models import LeadScrewModel
from ..params import Drive
from .box import UncertaintyBox, WorstCase, worst_case, worst_case_map
from .nlp import ScenarioNLP, scenario_data

__all__ = ["DampingDesign", "optimize_damping", "DAMPING_COEFFICIENTS", "OBJECTIVES"]

#: The damping coefficients that can be tuned (those of the models that have them).
DAMPING_COEFFICIENTS = ("c", "cc", "c1")
#: The objectives of :func:`optimize_damping`.
OBJECTIVES = ("max-margin", "min-damping")

#: Absolute part of the agreement tolerance between claimed and verified margin [1/s].
MARGIN_ATOL = 1e-3
#: Values of u (scaled tuned coefficient) of the coarse grid that picks the start point.
_START_GRID = np.array([0.0, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 0.6, 1.0])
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
        "converged", "infeasible" (the required margin cannot be reached within the
        bounds), "max-iterations" or "stalled" (the worst point was already a
        scenario: the NLP solution is inaccurate).
    message : str
        What happened and, on failure, what to change.
    damping : dict of str to float
        Recommended damping coefficients, SI units (c [N m s/rad], cc, c1 [N s/m]).
    tune_bounds : dict of str to (float, float)
        Their bounds.
    box : UncertaintyBox
        The uncertain parameters.
    margin : float, [1/s]
        Verified worst-case decay margin: every eigenvalue, for every point of the box,
        has real part <= -margin (from the dense scan with refinement).
    claimed_margin : float, [1/s]
        Margin of the last scenario NLP (on its scenarios only).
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
    iterations : int
        Number of scenario NLPs solved (all phases).
    scenarios : ndarray, shape (S, d)
        Final scenario set (SI units, columns as ``box.names``).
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
        NLP with the final scenarios (those on a moved face move with it).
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
        """Plain-data summary (the JSON of ``leadscrew optimize``)."""
        return {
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
            "claimed_margin": self.claimed_margin,
            "required_margin": self.required_margin,
            "damping_ratio": self.damping_ratio,
            "required_damping_ratio": self.required_damping_ratio,
            "cost": self.cost,
            "nominal_damping": dict(self.nominal_damping),
            "nominal_margin": self.nominal_margin,
            "tune_bounds": {k: list(v) for k, v in self.tune_bounds.items()},
            "uncertain": {k: list(v) for k, v in self.box.as_dict().items()},
            "sensitivity": dict(self.sensitivity),
            "sensitivity_of": self.sensitivity_of,
        }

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
            lo, hi = (float(v) for v in spec)
        except (TypeError, ValueError):
            raise ParameterError(name, f"a tuned range must be (lo, hi), got {spec!r}") from None
        if not (np.isfinite(lo) and np.isfinite(hi)) or lo >= hi:
            raise ParameterError(name, f"tuned range must satisfy lo < hi, got {lo:g} .. {hi:g}")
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

    def design(u):
        return {n: float(v) for n, v in zip(names, lo + span * np.asarray(u), strict=True)}

    def cost(u):
        return float(sum(w[n] * v / h for (n, v), h in zip(design(u).items(), hi, strict=True)))

    # Start point: the best design of a coarse grid against the box corners and centre.
    grids = np.meshgrid(*([_START_GRID] * len(names)), indexing="ij")
    cand = {n: lo[i] + span[i] * g for i, (n, g) in enumerate(zip(names, grids, strict=True))}
    a_map, z_map = worst_case_map(model, box, cand, n=3)
    score = a_map if min_damping_ratio is None else np.where(z_map >= min_damping_ratio, a_map, -np.inf)
    best = np.unravel_index(np.argmax(score), score.shape)
    u = np.array([g[best] for g in grids])
    a0 = float(a_map[best])

    omega_ref = float(np.median(1.0 / scenario_data(model, box, box.corners(), bounds)[-1]))
    history: list[tuple] = []
    scenarios = box.corners()

    def log(msg):
        if progress:
            print(f"optimize_damping: {msg}", file=sys.stderr, flush=True)

    def exchange(nlp, phase, u, alpha, alpha_fixed=None):
        nonlocal scenarios
        status, sol, wc = "max-iterations", None, None
        for _ in range(max_iter):
            data = scenario_data(model, box, scenarios, bounds)
            sol = nlp.solve(data, u, alpha, alpha_fixed=alpha_fixed)
            wc = worst_case(model, box, design(sol.u), n=scan_points)
            history.append((phase, lo + span * sol.u, sol.alpha, wc.margin, wc.point))
            log(f"{phase} iteration {len(history)}: damping {design(sol.u)}, claimed {sol.alpha:.6g} 1/s, "
                f"verified {wc.margin:.6g} 1/s at {dict(zip(box.names, wc.point, strict=True))} "
                f"({len(scenarios)} scenarios, IPOPT {sol.status})")
            ok_a = wc.margin >= sol.alpha - (rtol * abs(sol.alpha) + MARGIN_ATOL)
            ok_z = min_damping_ratio is None or wc.damping_ratio >= min_damping_ratio * (1 - rtol) - 1e-9
            if ok_a and ok_z:
                return "converged", sol, wc
            new = ([] if ok_a else [wc.point]) + ([] if ok_z else [wc.damping_ratio_point])
            known = box.to_unit(scenarios)
            new = [p for p in new if np.min(np.abs(known - box.to_unit(p)).max(axis=1)) > 1e-7]
            if not new:
                status = "stalled"
                break
            scenarios = np.vstack([scenarios] + [np.atleast_2d(p) for p in new])
            u, alpha = sol.u, min(sol.alpha, wc.margin)
        return status, sol, wc

    nlp_max = ScenarioNLP(model.dof, len(names), omega_ref, zeta=min_damping_ratio)
    status, sol, wc = exchange(nlp_max, "max-margin", u, a0)
    nlp, alpha_fixed, required = nlp_max, None, None
    message = ""
    if objective == "min-damping":
        required = float(min_margin)
        if wc.margin < required - (rtol * abs(required) + MARGIN_ATOL) and status == "converged":
            status = "infeasible"
            message = (f"the required margin {required:g} 1/s cannot be reached within the bounds: the best "
                       f"worst-case margin is {wc.margin:.6g} 1/s (raise the upper damping bounds or "
                       f"lower the requirement)")
        elif status == "converged":
            offset = float(sum(w[n] * lo_i / h for n, lo_i, h in zip(names, lo, hi, strict=True)))
            weight = np.array([w[n] for n in names])
            nlp = ScenarioNLP(model.dof, len(names), omega_ref, cost=weight * span / hi, cost_offset=offset,
                              zeta=min_damping_ratio)
            alpha_fixed = required
            status, sol, wc = exchange(nlp, "min-damping", sol.u, required, alpha_fixed=required)
    if not message:
        message = {
            "converged": f"verified worst-case margin {wc.margin:.6g} 1/s agrees with the claimed "
                         f"{sol.alpha:.6g} 1/s",
            "max-iterations": f"no agreement after {max_iter} iterations per phase (raise max_iter)",
            "stalled": "the worst point is already a scenario but the NLP claims more than it gives "
                       "(IPOPT: " + sol.status + "); the design is the last one",
        }[status]
    sens = _sensitivity(model, box, bounds, nlp, scenarios, sol, alpha_fixed)
    nominal = {n: float(getattr(model.drive, n)) for n in names}
    nominal_scan = worst_case(model, box, nominal, n=scan_points)
    rec = design(sol.u)
    return DampingDesign(
        model=model.name, drive=model.drive.replace(**rec), objective=objective,
        success=status == "converged", status=status, message=message, damping=rec, tune_bounds=bounds,
        box=box, margin=float(wc.margin), claimed_margin=float(sol.alpha),
        worst_case={n: float(v) for n, v in zip(box.names, wc.point, strict=True)},
        damping_ratio=float(wc.damping_ratio), required_margin=required,
        required_damping_ratio=min_damping_ratio, cost=cost(sol.u), nominal_damping=nominal,
        nominal_margin=float(nominal_scan.margin),
        nominal_worst_case={n: float(v) for n, v in zip(box.names, nominal_scan.point, strict=True)},
        iterations=len(history), scenarios=scenarios,
        history_damping=np.array([h[1] for h in history]), history_claimed=np.array([h[2] for h in history]),
        history_margin=np.array([h[3] for h in history]), history_worst=np.array([h[4] for h in history]),
        history_objective=tuple(h[0] for h in history), sensitivity=sens,
        sensitivity_of="margin" if alpha_fixed is None else "cost", scan=wc, nominal_scan=nominal_scan,
        wall_s=time.perf_counter() - start,
    )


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
