"""Robust damper sizing: the damping that keeps steady sliding stable with a margin over a box.

The chapter shows that damping can stabilize or destabilize a self-locking drive
(Lemmas 7.5 and 7.6: with exactly one of c, cc zero it is unstable), so the damping
must be chosen, not just added. :func:`optimize_damping` chooses it: the tuned
coefficients maximize the worst-case decay margin over the uncertainty box, or
minimize a weighted damping cost subject to a required margin. The semi-infinite
problem is solved by scenario exchange (:mod:`leadscrew.design.exchange`): IPOPT solves
the smooth scenario NLP of :mod:`leadscrew.design.nlp`; a dense eigenvalue scan of the
box with local refinement (:func:`leadscrew.design.box.worst_case`) finds the worst
point of the result; it joins the scenarios until the verified worst case meets the claim.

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

from .._grid import check_range
from .._json import to_jsonable
from ..errors import ParameterError
from ..maps import MECHANISMS, stability_map
from ..models import LeadScrewModel
from ..params import Drive
from .box import UncertaintyBox, WorstCase, default_scan_points, worst_case
from .exchange import (
    Acceptance,
    Candidate,
    Choice,
    ExchangeRun,
    NLPStats,
    ScenarioExchange,
    TunedDamping,
    _fmt,
)
from .nlp import ScenarioNLP, scenario_data

__all__ = ["DampingDesign", "optimize_damping", "DAMPING_COEFFICIENTS", "OBJECTIVES", "STATUSES"]

#: The damping coefficients that can be tuned (those of the models that have them).
DAMPING_COEFFICIENTS = ("c", "cc", "c1")
#: The objectives of :func:`optimize_damping`.
OBJECTIVES = ("max-margin", "min-damping")

#: Most exchange restarts from certificates that find a point worse than the scans saw.
CERTIFY_ROUNDS = 3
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


@dataclass(frozen=True, eq=False)
class DampingDesign:
    """Result of :func:`optimize_damping`.

    The verified numbers live in the dense scans (``scan``, ``nominal_scan``,
    ``start_scan``), the numbers of the scenario NLPs in ``nlp``; the properties
    ``margin``, ``worst_case``, ``damping_ratio``, ``nominal_margin``,
    ``nominal_worst_case``, ``start_margin``, ``claimed_margin``, ``iterations``,
    ``sensitivity`` and ``sensitivity_of`` read them from there.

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
    required_margin : float or None, [1/s]
        The requirement of the min-damping objective.
    required_damping_ratio : float or None, [-]
        The required smallest modal damping ratio.
    cost : float, [-]
        Weighted damping cost sum(w_i * value_i / hi_i) of the recommended design.
    nominal_damping : dict of str to float
        The input drive's damping coefficients.
    start_damping : dict of str to float
        The start design: the best, over the box's 3**d grid, of a coarse grid of
        designs (9 values per tuned coefficient, from its lower bound to its upper bound,
        denser near the lower one) and the nominal damping when it lies within the bounds.
    scan : WorstCase
        Final dense scan of the box for the recommended design.
    nominal_scan : WorstCase
        The same for the nominal damping.
    start_scan : WorstCase
        The same for the start design.
    nlp : NLPStats
        The scenario NLPs: claimed margin, final scenarios, history, sensitivities.
    wall_s : float, [s]
        Wall-clock time.
    certificate : Certificate or None
        The certified worst-case margin bracket of the recommended design over the box
        (:func:`leadscrew.certify.certified_margin`): ``margin_lower`` proved for every
        point, ``margin_upper`` attained at ``worst_point``. None when not asked for or
        the box has more than 3 parameters.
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
    required_margin: float | None
    required_damping_ratio: float | None
    cost: float
    nominal_damping: dict[str, float]
    start_damping: dict[str, float]
    scan: WorstCase = field(repr=False)
    nominal_scan: WorstCase = field(repr=False)
    start_scan: WorstCase = field(repr=False)
    nlp: NLPStats = field(repr=False)
    wall_s: float = 0.0
    certificate: Any = field(default=None, repr=False)

    @property
    def margin(self) -> float:
        """Verified worst-case decay margin [1/s].

        Every eigenvalue, for every point of the box, has real part <= -margin (from the
        dense scan with refinement); -inf when the box reaches a singular mass matrix
        (D1 = 0, unbounded growth; None in the JSON).
        """
        return float(self.scan.margin)

    @property
    def worst_case(self) -> dict[str, float]:
        """The point of the box where the verified margin is attained, SI units."""
        return self.box.named(self.scan.point)

    @property
    def damping_ratio(self) -> float:
        """Verified worst-case smallest modal damping ratio [-]."""
        return float(self.scan.damping_ratio)

    @property
    def nominal_margin(self) -> float:
        """Worst-case margin [1/s] of the nominal damping over the same box."""
        return float(self.nominal_scan.margin)

    @property
    def nominal_worst_case(self) -> dict[str, float]:
        """Where the nominal margin is attained, SI units."""
        return self.box.named(self.nominal_scan.point)

    @property
    def start_margin(self) -> float:
        """Verified worst-case margin [1/s] of the start design.

        ``margin`` is never below it, nor below ``nominal_margin`` when the nominal
        damping lies within the bounds.
        """
        return float(self.start_scan.margin)

    @property
    def claimed_margin(self) -> float:
        """Margin [1/s] of the last scenario NLP (on its scenarios only).

        NaN when none ran (a box reaching the kinematic constraint). Differs from
        ``margin`` after a fallback.
        """
        return self.nlp.claimed_margin

    @property
    def iterations(self) -> int:
        """Number of scenario NLPs solved (all starts and phases)."""
        return self.nlp.iterations

    @property
    def sensitivity(self) -> dict[str, float]:
        """Derivative of ``sensitivity_of`` with respect to each bound, per unit of the parameter.

        Keys ``"NAME.lo"`` and ``"NAME.hi"``: forward differences of the scenario NLP
        with the final scenarios (those on a moved face move with it). Empty when the
        design is not the NLP's (fallback, kinematic constraint).
        """
        return self.nlp.sensitivity

    @property
    def sensitivity_of(self) -> str:
        """What ``sensitivity`` differentiates: "margin" [1/s] (max-margin, or an infeasible min-damping
        problem) or "cost" [-]."""
        return self.nlp.sensitivity_of

    @property
    def steady_drag(self) -> dict[str, float]:
        """Drag of each tuned damper in steady sliding at the drive's speed, SI units.

        ``c`` damps the screw's rotation against the frame: a torque ``c Omega``
        [N m]. ``cc`` damps the rate of thread compression and ``c1`` the axial
        velocity of the screw supports; both rates are zero in steady sliding, so their
        steady force is 0 [N] (they dissipate only while the drive vibrates).
        """
        omega = float(self.drive.Omega)
        return {k: (v * omega if k == "c" else 0.0) for k, v in self.damping.items()}

    @property
    def steady_power(self) -> dict[str, float]:
        """Power each tuned damper dissipates in steady sliding [W]: ``c Omega**2`` for c, 0 for cc, c1."""
        omega = float(self.drive.Omega)
        return {k: (v * omega**2 if k == "c" else 0.0) for k, v in self.damping.items()}

    @property
    def wind_up(self) -> float:
        """Steady twist of the motor-screw coupling with the recommended damping, ``|u10|`` (7.2) [rad]."""
        return float(abs(self.drive.u10))

    @property
    def nominal_wind_up(self) -> float:
        """The same with the nominal damping [rad]."""
        return float(abs(self.drive.replace(**self.nominal_damping).u10))

    @property
    def at_bound(self) -> dict[str, str]:
        """Tuned coefficients pinned on a bound of their range: ``{name: "upper" or "lower"}``.

        Within ``1e-6`` of the range (relative); a lower bound of 0 is not listed (not
        using a damper is no constraint of the design).
        """
        out = {}
        for k, v in self.damping.items():
            lo, hi = self.tune_bounds[k]
            if v >= hi * (1 - 1e-6):
                out[k] = "upper"
            elif lo > 0 and v <= lo * (1 + 1e-6):
                out[k] = "lower"
        return out

    def summary(self) -> dict[str, Any]:
        """Plain-data summary (the JSON of ``leadscrew optimize``; strict JSON: NaN becomes None).

        Returns
        -------
        dict
        """
        return to_jsonable({
            "damping": dict(self.damping),
            "margin": self.margin,
            "worst_case": self.worst_case,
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
            "certified": None if self.certificate is None else {
                k: self.certificate.summary()[k] for k in ("verdict", "margin_lower_per_s",
                                                           "margin_upper_per_s", "worst_point", "tol_per_s")},
        })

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

        panels = [(f"nominal: {_fmt(self.nominal_damping, '.3g')}", self.nominal_scan),
                  (f"recommended: {_fmt(self.damping, '.3g')}", self.scan)]
        return plot_design(self.box, panels, ax=ax, **kwargs)


def _mechanism(model: LeadScrewModel, design: Mapping[str, float], point: Mapping[str, float]) -> str:
    """What destabilizes steady sliding at one point: the stability map's mechanism flags, in words."""
    drive = model.drive.replace(**design, **point)
    k, c = float(drive.k), float(drive.c)  # every model has them; a 2 x 2 map whose first point is this one
    grid = stability_map(model.with_drive(drive), ("k", [k, k * (1 + 1e-9)]),
                         ("c", [c, c + 1e-9 * max(c, 1e-6)]),
                         workers=1)
    flags = int(grid.mechanism[0, 0])
    if not flags:
        return "marginal stability: eigenvalues on the imaginary axis"
    return "; ".join(desc for flag, desc in MECHANISMS.items() if flags & flag)


def _check_tune(model: LeadScrewModel, tune: Mapping[str, Any]) -> dict[str, tuple[float, float]]:
    """The tuned bounds, checked: damping coefficients of the model, ``0 <= lo < hi``."""
    tunable = tuple(n for n in DAMPING_COEFFICIENTS if n in model.parameters)
    if not tune:
        raise ParameterError("tune", f"give at least one damping coefficient to tune ({', '.join(tunable)})")
    out = {}
    for name, entry in tune.items():
        if name not in tunable:
            what = "a damping coefficient of" if name in DAMPING_COEFFICIENTS else "tunable in"
            raise ParameterError(name, f"is not {what} the {model.name!r} model; "
                                       f"tunable: {', '.join(tunable)}")
        try:
            lo, hi = entry
        except (TypeError, ValueError):
            raise ParameterError(name, f"a tuned range must be (lo, hi), got {entry!r}") from None
        lo, hi = check_range(name, lo, hi)
        if lo < 0:
            raise ParameterError(name, f"damping cannot be negative: lower bound {lo:g} < 0")
        out[name] = (lo, hi)
    return out


def _check_problem(model: LeadScrewModel, tune: Mapping[str, Any], uncertain: Mapping[str, tuple],
                   objective: str, min_margin: float | None, weights: Mapping[str, float] | None,
                   min_damping_ratio: float | None) -> tuple[TunedDamping, UncertaintyBox]:
    """The checked inputs of :func:`optimize_damping` (its Raises section)."""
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
    return TunedDamping(bounds, w), box


def _progress(message: str) -> None:
    """One line of progress on stderr."""
    print(f"optimize_damping: {message}", file=sys.stderr, flush=True)


def _run_phases(model: LeadScrewModel, exchange: ScenarioExchange, starts: list
                ) -> tuple[ExchangeRun | None, Choice | None]:
    """Max-margin runs from every start, then (min-damping, when the requirement is reachable) one more.

    Returns the last run and the safeguarded design; (None, None) when the box reaches
    the kinematic constraint on the scan grid, and a None choice when a run finds it.
    """
    if exchange.kinematic is not None:
        return None, None
    tuning, acceptance, zeta = exchange.tuning, exchange.acceptance, exchange.acceptance.min_damping_ratio
    omega_ref = float(np.median(1.0 / scenario_data(model, exchange.box, exchange.box.corners(),
                                                    tuning.bounds)[-1]))
    run = exchange.max_margin(ScenarioNLP(model.dof, len(tuning.names), omega_ref, zeta=zeta), starts)
    if exchange.kinematic is not None:
        return run, None
    choice = exchange.safeguard(run)
    if acceptance.required_margin is None or not acceptance.feasible(choice.scan):
        return run, choice
    coefficients, offset = tuning.linear_cost()
    nlp = ScenarioNLP(model.dof, len(tuning.names), omega_ref, cost=coefficients, cost_offset=offset,
                      zeta=zeta)
    run = exchange.min_damping(nlp, choice)
    return run, (None if exchange.kinematic is not None else exchange.safeguard(run))


def _certified(model: LeadScrewModel, exchange: ScenarioExchange, run: ExchangeRun, choice: Choice
               ) -> tuple[ExchangeRun, Choice, Any]:
    """The certified margin bracket of the chosen design; a worse point the scans missed goes on.

    When the certificate's worst point is worse than the dense scan of the design by more
    than the exchange's tolerance (a sliver between the scan's grid lines), it joins the
    scenarios and the exchange runs again from the chosen design, at most
    :data:`CERTIFY_ROUNDS` times. Returns the last run, its safeguarded choice and the
    certificate of that choice.
    """
    from ..certify import certified_margin

    def bracket(c: Choice):
        return certified_margin(model.with_drive(model.drive.replace(**exchange.tuning.values(c.u))),
                                exchange.box)

    cert = bracket(choice)
    for _ in range(CERTIFY_ROUNDS):
        missed = (cert.worst_point is not None and cert.margin_upper is not None
                  and not exchange.acceptance.reaches(cert.margin_upper, choice.scan.margin))
        if not missed:
            break
        exchange.note(f"certificate: worst case {cert.margin_upper:.6g} 1/s at {cert.worst_point}, "
                      f"below the scan's {choice.scan.margin:.6g} 1/s: a new scenario")
        point = np.array([cert.worst_point[n] for n in exchange.box.names])
        exchange.scenarios = np.vstack([exchange.scenarios, point[None, :]])
        run = exchange.run(run.nlp, run.phase, choice.u, cert.margin_upper, run.alpha_fixed)
        if exchange.kinematic is not None:
            break
        choice = exchange.safeguard(run)
        cert = bracket(choice)
    return run, choice, cert


def _kinematic_outcome(model: LeadScrewModel, exchange: ScenarioExchange) -> tuple[Choice, str, str]:
    """The best verified design so far, the message and the mechanism when the box reaches D1 <= 0."""
    best = exchange.best()
    design, kinematic = exchange.tuning.values(best.u), exchange.kinematic
    mechanism = _mechanism(model, design, kinematic)
    found = (f"growth rates are unbounded near D1 = 0, so the worst-case margin is -inf for every damping "
             f"(returned: {_fmt(design)})" if best.scan.margin == -np.inf else
             f"the best worst-case margin found is {best.scan.margin:.6g} 1/s, at {_fmt(design)}")
    message = (f"the box reaches the kinematic constraint (7.48), D1 <= 0, at {_fmt(kinematic)} "
               f"(mechanism there: {mechanism}), which no damping removes: D1 = I(m + m1) - m m1 xi0 "
               f"r_m^2 tan(lam) contains no damping coefficient. Narrow the box in mu or change the "
               f"masses, the inertia or the lead angle; {found}")
    return Choice("infeasible", "", best.u, best.scan, False), message, mechanism


def _outcome(model: LeadScrewModel, exchange: ScenarioExchange, run: ExchangeRun, choice: Choice
             ) -> tuple[str, str, str]:
    """Status, message and mechanism of a safeguarded design: "infeasible" when it misses the requirement."""
    sol, scan, status = run.solution, choice.scan, choice.status
    base = {
        "converged": f"verified worst-case margin {scan.margin:.6g} 1/s agrees with the claimed "
                     f"{sol.alpha:.6g} 1/s",
        "max-iterations": f"no agreement after {exchange.max_iter} iterations per phase (raise max_iter)",
        "stalled": f"the worst point is already a scenario but the NLP claims more than it gives "
                   f"(IPOPT: {sol.status})",
    }.get(status, "")
    message = "; ".join(m for m in (base, choice.note) if m)
    if scan.margin > 0 and exchange.acceptance.reaches(scan.margin):
        return status, message, ""
    design, point = exchange.tuning.values(choice.u), exchange.box.named(scan.point)
    mechanism = _mechanism(model, design, point) if scan.margin <= 0 else ""
    at_hi = exchange.tuning.at_upper_bound(choice.u)
    hint = f"raise the upper bounds of {', '.join(at_hi)}" if at_hi else "widen the tuned bounds"
    required = exchange.acceptance.required_margin
    if required is None:
        what = "no damping within the bounds keeps steady sliding stable over the whole box"
    else:
        what = f"the required margin {required:g} 1/s cannot be reached within the bounds"
        hint += ", lower the requirement"
    message = (f"{what}: the best worst-case margin is {scan.margin:.6g} 1/s, at {_fmt(design)}, "
               f"attained at {_fmt(point)}" + (f" ({mechanism})" if mechanism else "")
               + f"; {hint} or narrow the box" + ("" if status == "converged" else f". Note: {message}"))
    return "infeasible", message, mechanism


def optimize_damping(model: LeadScrewModel, tune: Mapping[str, tuple[float, float]],
                     uncertain: Mapping[str, tuple], *, objective: str = "max-margin",
                     min_margin: float | None = None, weights: Mapping[str, float] | None = None,
                     min_damping_ratio: float | None = None, scan_points: int | None = None,
                     max_iter: int = 25, rtol: float = 0.01, certify: bool = True,
                     progress: bool = False) -> DampingDesign:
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
    certify : bool, optional
        Bracket the recommended design's worst-case margin with a certificate
        (:func:`leadscrew.certify.certified_margin`, boxes of 1 to 3 parameters, constant
        friction; otherwise ``certificate`` is None). Where
        it finds a point worse than the dense scan saw, that point joins the scenarios
        and the exchange goes on (at most :data:`CERTIFY_ROUNDS` times).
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
    start_time = time.perf_counter()
    tuning, box = _check_problem(model, tune, uncertain, objective, min_margin, weights, min_damping_ratio)
    acceptance = Acceptance(rtol, min_damping_ratio, None if objective == "max-margin" else float(min_margin))
    scan_n = default_scan_points(box.ndim) if scan_points is None else scan_points
    exchange = ScenarioExchange(model, box, tuning, acceptance, scan_points=scan_n, max_iter=max_iter,
                                log=_progress if progress else None)
    # The references of the never-worse guarantee: the start design and the nominal damping.
    nominal = {n: float(getattr(model.drive, n)) for n in tuning.names}
    u_nominal = tuning.scaled(nominal)
    nominal_inside = tuning.contains(u_nominal)
    nominal_scan = worst_case(model, box, nominal, n=scan_n)
    starts = exchange.start_designs(u_nominal if nominal_inside else None)
    u_start = starts[0][0]
    start = Candidate("the start design (best of the coarse grid)", u_start, exchange.verify(u_start))
    exchange.references.append(start)
    if nominal_inside:
        exchange.references.append(Candidate("the nominal damping", u_nominal, nominal_scan))
    if progress:
        _progress(f"start design {tuning.values(start.u)}: worst case {start.scan.margin:.6g} 1/s "
                  f"(nominal damping {nominal_scan.margin:.6g} 1/s)")

    run, choice = _run_phases(model, exchange, starts)
    certificate = None
    law = ("v_s", "mu_v")  # certificates need constant friction (no enclosure of mu(v) yet)
    if (certify and choice is not None and box.ndim <= 3 and not model.drive.velocity_dependent
            and not set(law) & set(box.names)):
        run, choice, certificate = _certified(model, exchange, run, choice)
    if choice is None:  # the kinematic constraint, which no damping removes
        choice, message, mechanism = _kinematic_outcome(model, exchange)
        status = choice.status
    else:
        status, message, mechanism = _outcome(model, exchange, run, choice)
    sensitivity = exchange.sensitivity(run) if choice.from_nlp else {}
    damping = tuning.values(choice.u)
    return DampingDesign(
        model=model.name, drive=model.drive.replace(**damping), objective=objective,
        success=status == "converged", status=status, message=message, mechanism=mechanism, damping=damping,
        tune_bounds=tuning.bounds, box=box, required_margin=acceptance.required_margin,
        required_damping_ratio=min_damping_ratio, cost=tuning.cost(choice.u), nominal_damping=nominal,
        start_damping=tuning.values(start.u), scan=choice.scan, nominal_scan=nominal_scan,
        start_scan=start.scan, nlp=exchange.stats(run, sensitivity), wall_s=time.perf_counter() - start_time,
        certificate=certificate,
    )
