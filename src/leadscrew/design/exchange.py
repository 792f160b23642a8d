"""Scenario exchange of damper sizing: the NLP on a finite set of box points, checked by dense scans.

The robust problem asks for a margin over every point of the uncertainty box; the
scenario NLP of :mod:`leadscrew.design.nlp` sees a finite set of points only. One
*round* of the exchange solves the NLP on the current scenarios, verifies its design by
a dense scan of the box (:func:`leadscrew.design.box.worst_case`) and, where the
verified worst case misses the NLP's claim (or the damping-ratio requirement), joins
the worst point to the scenarios. A *run* repeats rounds from one start design until
claim and verification agree. The *safeguard* then compares the run's design with every
reference design (the start design, the nominal damping) and every earlier iterate, and
returns the best verified one, so the result is never worse than any of them.

The pieces, each testable alone:

* :class:`TunedDamping`: the tuned coefficients, their bounds and the cost; designs
  are scaled to ``u`` in [0, 1] of the bounds;
* :class:`Acceptance`: the tolerance rule of the agreement, the requirements and the
  ranking of verified designs;
* :class:`ScenarioExchange`: the box, the scenarios, the history of NLPs and the
  reference designs; rounds, runs, the safeguard and the sensitivities.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import maximum_filter

from ..errors import ParameterError
from ..models import LeadScrewModel
from .box import UncertaintyBox, WorstCase, kinematic_point, mass_determinant, worst_case, worst_case_map
from .nlp import NLPSolution, ScenarioNLP, scenario_data

__all__ = ["MARGIN_ATOL", "TunedDamping", "Acceptance", "Candidate", "Iterate", "ExchangeRun", "Choice",
           "NLPStats", "ScenarioExchange"]

#: Absolute part of the agreement tolerance between claimed and verified margin [1/s].
MARGIN_ATOL = 1e-3
#: Relative difference of verified margins below which the NLP's design is kept (scan noise).
_KEEP_RTOL = 1e-9
#: Values of u (scaled tuned coefficient) of the coarse grid that picks the start points.
_START_GRID = np.array([0.0, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 0.6, 1.0])
#: Most start designs (peaks of the coarse grid), each the start of one run.
_STARTS = 3
#: Step of the finite-difference sensitivities, as a fraction of each range.
_FD_STEP = 1e-3
#: Distance in unit-cube coordinates (max norm) below which a point is already a scenario.
_SAME_POINT = 1e-7


@dataclass(frozen=True)
class TunedDamping:
    """The tuned damping coefficients, their bounds and cost weights.

    A design is scaled to ``u`` in [0, 1] per coefficient: ``u = 0`` is the lower and
    ``u = 1`` the upper bound.

    Attributes
    ----------
    bounds : dict of str to (float, float)
        Tuned coefficients and their bounds, SI units (c [N m s/rad], cc, c1 [N s/m]).
    weights : dict of str to float
        Cost weight ``w_i >= 0`` [-] of each coefficient (same keys).
    """

    bounds: dict[str, tuple[float, float]]
    weights: dict[str, float]

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the tuned coefficients, in the order of ``u``."""
        return tuple(self.bounds)

    @property
    def lo(self) -> NDArray[np.float64]:
        """Lower bounds, shape (t,), SI units."""
        return np.array([self.bounds[n][0] for n in self.names])

    @property
    def span(self) -> NDArray[np.float64]:
        """Widths of the bounds, shape (t,), SI units."""
        return np.array([self.bounds[n][1] for n in self.names]) - self.lo

    @property
    def hi(self) -> NDArray[np.float64]:
        """Upper bounds, shape (t,), SI units (``lo + span``)."""
        return self.lo + self.span

    def values(self, u: ArrayLike) -> dict[str, Any]:
        """Coefficient values of scaled designs.

        Parameters
        ----------
        u : array_like, shape (..., t)
            Scaled designs.

        Returns
        -------
        dict of str to float or ndarray
            ``{name: value}``, SI units: floats for one design (``u`` of shape (t,)),
            arrays of shape ``u.shape[:-1]`` otherwise.
        """
        u = np.asarray(u, dtype=float)
        values = self.lo + self.span * u
        if u.ndim == 1:
            return {n: float(v) for n, v in zip(self.names, values, strict=True)}
        return {n: values[..., i] for i, n in enumerate(self.names)}

    def scaled(self, values: Mapping[str, float]) -> NDArray[np.float64]:
        """Inverse of :meth:`values` for one design.

        Parameters
        ----------
        values : mapping of str to float
            Coefficient values, SI units (at least the tuned names).

        Returns
        -------
        ndarray, shape (t,)
            ``u``, outside [0, 1] for values outside the bounds.
        """
        return (np.array([values[n] for n in self.names]) - self.lo) / self.span

    def contains(self, u: ArrayLike) -> bool:
        """Whether a scaled design lies within the bounds.

        Parameters
        ----------
        u : array_like, shape (t,)
            Scaled design.

        Returns
        -------
        bool
        """
        u = np.asarray(u, dtype=float)
        return bool(np.all((u >= 0) & (u <= 1)))

    def _weighted(self, x: NDArray) -> NDArray:
        """``w_i * x_i / hi_i``: the cost terms of coefficient values (or of their pieces)."""
        return np.array([self.weights[n] for n in self.names]) * x / self.hi

    def cost(self, u: ArrayLike) -> float:
        """Weighted damping cost ``sum(w_i * value_i / hi_i)`` [-] of a scaled design.

        Parameters
        ----------
        u : array_like, shape (t,)
            Scaled design.

        Returns
        -------
        float
        """
        return float(sum(self._weighted(self.lo + self.span * np.asarray(u, dtype=float))))

    def linear_cost(self) -> tuple[NDArray[np.float64], float]:
        """The cost as an affine function of ``u``, for the NLP: ``cost(u) = coefficients @ u + offset``.

        Returns
        -------
        coefficients : ndarray, shape (t,), [-]
        offset : float, [-]
            The cost of the lower bounds.
        """
        return self._weighted(self.span), float(sum(self._weighted(self.lo)))

    def at_upper_bound(self, u: ArrayLike) -> list[str]:
        """Names of the coefficients at (within 1e-6 of) their upper bound.

        Parameters
        ----------
        u : array_like, shape (t,)
            Scaled design.

        Returns
        -------
        list of str
        """
        return [n for n, v in self.values(u).items() if v >= self.bounds[n][1] * (1 - 1e-6)]


@dataclass(frozen=True)
class Acceptance:
    """When a verified design agrees with the NLP, meets the requirements, and beats another.

    Attributes
    ----------
    rtol : float, [-]
        Relative part of the agreement tolerance ``rtol * |alpha| + MARGIN_ATOL`` [1/s];
        also the relative slack of the damping-ratio requirement.
    min_damping_ratio : float or None, [-]
        Required smallest modal damping ratio over the box.
    required_margin : float or None, [1/s]
        Required worst-case margin (the min-damping objective); None for max-margin.
    """

    rtol: float = 0.01
    min_damping_ratio: float | None = None
    required_margin: float | None = None

    def tolerance(self, alpha: float) -> float:
        """Agreement tolerance [1/s] of a margin: ``rtol * |alpha| + MARGIN_ATOL``.

        Parameters
        ----------
        alpha : float, [1/s]
            The margin.

        Returns
        -------
        float, [1/s]
        """
        return self.rtol * abs(alpha) + MARGIN_ATOL

    def reaches(self, margin: float, target: float | None = None) -> bool:
        """Whether a verified margin reaches a target within the tolerance of the target.

        Parameters
        ----------
        margin : float, [1/s]
            Verified worst-case margin.
        target : float, [1/s], optional
            A claimed margin; default :attr:`required_margin` (always reached when None).

        Returns
        -------
        bool
        """
        target = self.required_margin if target is None else target
        return target is None or margin >= target - self.tolerance(target)

    def meets_damping_ratio(self, scan: WorstCase) -> bool:
        """Whether a verified design meets the damping-ratio requirement (within ``rtol``).

        Parameters
        ----------
        scan : WorstCase
            The design's verified worst case.

        Returns
        -------
        bool
            True when no damping ratio is required.
        """
        zeta = self.min_damping_ratio
        return zeta is None or scan.damping_ratio >= zeta * (1 - self.rtol) - 1e-9

    def feasible(self, scan: WorstCase) -> bool:
        """Whether a verified design meets both requirements (margin and damping ratio).

        Parameters
        ----------
        scan : WorstCase
            The design's verified worst case.

        Returns
        -------
        bool
        """
        return self.reaches(scan.margin) and self.meets_damping_ratio(scan)

    def rank(self, scan: WorstCase) -> tuple[bool, float]:
        """Ranking key of verified designs: the damping-ratio requirement first, then the margin.

        Parameters
        ----------
        scan : WorstCase
            The design's verified worst case.

        Returns
        -------
        (bool, float)
            Larger is better.
        """
        return self.meets_damping_ratio(scan), scan.margin

    def worse(self, a: WorstCase, b: WorstCase) -> bool:
        """Whether design ``a`` ranks below ``b`` beyond the scan's noise (relative 1e-9 of the margin).

        Parameters
        ----------
        a, b : WorstCase
            Verified worst cases of the two designs.

        Returns
        -------
        bool
        """
        (ok_a, alpha_a), (ok_b, alpha_b) = self.rank(a), self.rank(b)
        return ok_a < ok_b or (ok_a == ok_b and alpha_a < alpha_b - _KEEP_RTOL * max(1.0, abs(alpha_b)))


@dataclass(frozen=True)
class Candidate:
    """A verified design the result must not be worse than.

    Attributes
    ----------
    label : str
        What it is, for messages ("the start design ...", "the NLP iterate 3").
    u : ndarray, shape (t,)
        Scaled design.
    scan : WorstCase
        Its verified worst case.
    """

    label: str
    u: NDArray[np.float64]
    scan: WorstCase


@dataclass(frozen=True)
class Iterate:
    """One solved scenario NLP and its verification.

    Attributes
    ----------
    phase : str
        Objective of the NLP ("max-margin" or "min-damping").
    u : ndarray, shape (t,)
        Scaled design of the NLP.
    claimed : float, [1/s]
        The NLP's margin (on its scenarios).
    scan : WorstCase
        The verified worst case of its design.
    """

    phase: str
    u: NDArray[np.float64]
    claimed: float
    scan: WorstCase


@dataclass(frozen=True)
class ExchangeRun:
    """The end of one run of the exchange (rounds from one start design).

    Attributes
    ----------
    status : str
        "converged", "max-iterations", "stalled" (the worst point was already a
        scenario) or "kinematic" (a point with a singular mass matrix was found).
    solution : NLPSolution
        The last NLP solution.
    scan : WorstCase
        Its verified worst case.
    scenarios : ndarray, shape (S, d)
        The scenarios at the end of the run (SI units, columns as ``box.names``).
    nlp : ScenarioNLP
        The scenario NLP solved.
    phase : str
        "max-margin" or "min-damping".
    alpha_fixed : float or None, [1/s]
        The fixed margin of a min-damping run.
    """

    status: str
    solution: NLPSolution
    scan: WorstCase
    scenarios: NDArray[np.float64]
    nlp: ScenarioNLP
    phase: str
    alpha_fixed: float | None = None


@dataclass(frozen=True)
class Choice:
    """The design the safeguard keeps after a run.

    Attributes
    ----------
    status : str
        The run's status, or "fallback" when its design was worse beyond the tolerance.
    note : str
        Why another design than the run's is returned; "" when it is the run's.
    u : ndarray, shape (t,)
        Scaled design.
    scan : WorstCase
        Its verified worst case.
    from_nlp : bool
        Whether the NLP's sensitivities describe the design (False after a fallback).
    """

    status: str
    note: str
    u: NDArray[np.float64]
    scan: WorstCase
    from_nlp: bool


@dataclass(frozen=True, eq=False)
class NLPStats:
    """The scenario NLPs behind a design: what each claimed and what the scans verified.

    Attributes
    ----------
    claimed_margin : float, [1/s]
        Margin of the last scenario NLP (on its scenarios only); NaN when none ran.
    scenarios : ndarray, shape (S, d)
        Final scenario set (SI units, columns as the box's names).
    history_objective : tuple of str, length iterations
        Objective of each NLP (min-damping runs max-margin first).
    history_damping : ndarray, shape (iterations, t)
        Damping after each NLP (SI units, columns as the tuned names).
    history_claimed : ndarray, shape (iterations,), [1/s]
        Claimed margin of each NLP.
    history_margin : ndarray, shape (iterations,), [1/s]
        Verified worst-case margin after each NLP.
    history_worst : ndarray, shape (iterations, d)
        Worst point found after each NLP.
    sensitivity : dict of str to float
        Derivative of the objective named by ``sensitivity_of`` with respect to each
        bound, keys ``"NAME.lo"`` and ``"NAME.hi"``, per unit of the parameter (see
        :meth:`ScenarioExchange.sensitivity`); empty when the design is not the NLP's.
    sensitivity_of : str
        "margin" [1/s] (max-margin, or an infeasible min-damping problem) or "cost" [-].
    """

    claimed_margin: float
    scenarios: NDArray[np.float64]
    history_objective: tuple[str, ...]
    history_damping: NDArray[np.float64]
    history_claimed: NDArray[np.float64]
    history_margin: NDArray[np.float64]
    history_worst: NDArray[np.float64]
    sensitivity: dict[str, float]
    sensitivity_of: str

    @property
    def iterations(self) -> int:
        """Number of scenario NLPs solved (all starts and phases)."""
        return len(self.history_objective)


class ScenarioExchange:
    """Scenario exchange over an uncertainty box: scenarios, NLP history and reference designs.

    Parameters
    ----------
    model : LeadScrewModel
        Model and the fixed parameters.
    box : UncertaintyBox
        The uncertain parameters.
    tuning : TunedDamping
        The tuned coefficients.
    acceptance : Acceptance
        Tolerance, requirements and ranking.
    scan_points : int
        Points per axis of the verifying scans.
    max_iter : int, optional
        Most rounds per run.
    log : callable, optional
        Called with one line of progress per round and per fallback.

    Attributes
    ----------
    scenarios : ndarray, shape (S, d)
        Current scenarios (SI units), at first the box's corners and centre.
    history : list of Iterate
        Every NLP solved, in order.
    references : list of Candidate
        Designs the result must not be worse than (besides the iterates).
    kinematic : dict of str to float or None
        A point of the box where the mass matrix is singular (the kinematic constraint
        (7.48), ``D1 <= 0``), found on the scan grid or between its points; None when
        none was found.
    """

    def __init__(self, model: LeadScrewModel, box: UncertaintyBox, tuning: TunedDamping,
                 acceptance: Acceptance, *, scan_points: int, max_iter: int = 25,
                 log: Callable[[str], None] | None = None) -> None:
        self.model, self.box, self.tuning, self.acceptance = model, box, tuning, acceptance
        self.scan_points, self.max_iter = scan_points, max_iter
        self._log = log or (lambda message: None)
        self.scenarios = box.corners()
        self.history: list[Iterate] = []
        self.references: list[Candidate] = []
        self.kinematic = kinematic_point(model, box, scan_points)

    def note(self, message: str) -> None:
        """Report a step of the exchange to its progress log (if any).

        Parameters
        ----------
        message : str
            One line.
        """
        self._log(message)

    def verify(self, u: ArrayLike) -> WorstCase:
        """The verified worst case of a scaled design: dense scan of the box with refinement.

        Parameters
        ----------
        u : array_like, shape (t,)
            Scaled design.

        Returns
        -------
        WorstCase
        """
        return worst_case(self.model, self.box, self.tuning.values(u), n=self.scan_points)

    def start_designs(self, u_nominal: NDArray | None = None) -> list[tuple[NDArray, float]]:
        """Start designs (scaled) and their coarse margins [1/s], best first: peaks of a coarse grid.

        The grid has :data:`_START_GRID` values per tuned coefficient, each design scored
        by its worst case over the box's 3**d grid (designs that miss the damping-ratio
        requirement score -inf); the starts are the best :data:`_STARTS` local maxima (no
        two neighbours), and the nominal design leads when it scores best.

        Parameters
        ----------
        u_nominal : ndarray, shape (t,), optional
            The nominal design, scaled, when it lies within the bounds.

        Returns
        -------
        list of (ndarray, float)
        """
        zeta = self.acceptance.min_damping_ratio
        grids = np.meshgrid(*([_START_GRID] * len(self.tuning.names)), indexing="ij")
        grid_u = np.stack(grids, axis=-1)
        a_map, z_map = worst_case_map(self.model, self.box, self.tuning.values(grid_u), n=3)
        score = a_map if zeta is None else np.where(z_map >= zeta, a_map, -np.inf)
        peak = score >= maximum_filter(score, size=3, mode="nearest")
        chosen: list[NDArray] = []
        for k in np.argsort(-score, axis=None, kind="stable"):
            idx = np.array(np.unravel_index(k, score.shape))
            if len(chosen) == _STARTS:
                break
            if (not chosen or peak.flat[k] and np.isfinite(score.flat[k])) and \
                    all(np.abs(idx - c).max() > 1 for c in chosen):
                chosen.append(idx)
        out = [(grid_u[tuple(c)], float(a_map[tuple(c)])) for c in chosen]
        if u_nominal is not None:
            a_nom, z_nom = worst_case_map(self.model, self.box, self.tuning.values(u_nominal), n=3)
            if (zeta is None or z_nom >= zeta) and a_nom > out[0][1]:
                out = [(np.asarray(u_nominal, dtype=float), float(a_nom))] + out[:_STARTS - 1]
        return out

    def violated(self, claimed: float, scan: WorstCase) -> list[NDArray]:
        """The points where a verified design misses its claim or the damping-ratio requirement.

        Parameters
        ----------
        claimed : float, [1/s]
            The NLP's margin.
        scan : WorstCase
            The verified worst case of its design.

        Returns
        -------
        list of ndarray, each shape (d,)
            The worst point (when the verified margin misses the claim) and the point of
            the smallest damping ratio (when that misses the requirement), SI units,
            without those that are already scenarios.
        """
        new = (([] if self.acceptance.reaches(scan.margin, claimed) else [scan.point])
               + ([] if self.acceptance.meets_damping_ratio(scan) else [scan.damping_ratio_point]))
        known = self.box.to_unit(self.scenarios)
        return [p for p in new if np.min(np.abs(known - self.box.to_unit(p)).max(axis=1)) > _SAME_POINT]

    def exchange(self, claimed: float, scan: WorstCase) -> str | None:
        """Join the violated points of a verified design to the scenarios.

        Parameters
        ----------
        claimed : float, [1/s]
            The NLP's margin.
        scan : WorstCase
            The verified worst case of its design.

        Returns
        -------
        str or None
            "converged" when the verified design agrees with the claim and meets the
            damping-ratio requirement; "stalled" when every violated point is already a
            scenario; "kinematic" when one has a singular mass matrix (it becomes
            :attr:`kinematic`, the scenarios are unchanged); None when points were joined.
        """
        if self.acceptance.reaches(scan.margin, claimed) and self.acceptance.meets_damping_ratio(scan):
            return "converged"
        new = self.violated(claimed, scan)
        if not new:
            return "stalled"
        det = [mass_determinant(self.model, self.box.named(p)) for p in new]
        if min(det) <= 0:  # a sliver of the kinematic constraint between the grid points
            self.kinematic = self.box.named(new[int(np.argmin(det))])
            return "kinematic"
        self.scenarios = np.vstack([self.scenarios] + [np.atleast_2d(p) for p in new])
        return None

    def round(self, nlp: ScenarioNLP, phase: str, u: NDArray, alpha: float,
              alpha_fixed: float | None = None) -> tuple[str | None, NLPSolution, WorstCase]:
        """One round: the NLP on the current scenarios, its verification and the exchange.

        Parameters
        ----------
        nlp : ScenarioNLP
            The scenario NLP.
        phase : str
            Its objective, recorded in the history.
        u : ndarray, shape (t,)
            Start design, scaled.
        alpha : float, [1/s]
            Start margin.
        alpha_fixed : float, [1/s], optional
            Fixed margin (the min-damping objective).

        Returns
        -------
        status : str or None
            As :meth:`exchange`.
        solution : NLPSolution
        scan : WorstCase
            The verified worst case of the NLP's design.
        """
        data = scenario_data(self.model, self.box, self.scenarios, self.tuning.bounds)
        sol = nlp.solve(data, u, alpha, alpha_fixed=alpha_fixed)
        scan = self.verify(sol.u)
        self.history.append(Iterate(phase, sol.u, sol.alpha, scan))
        self._log(f"{phase} iteration {len(self.history)}: damping {self.tuning.values(sol.u)}, claimed "
                  f"{sol.alpha:.6g} 1/s, verified {scan.margin:.6g} 1/s at {self.box.named(scan.point)} "
                  f"({len(self.scenarios)} scenarios, IPOPT {sol.status})")
        return self.exchange(sol.alpha, scan), sol, scan

    def run(self, nlp: ScenarioNLP, phase: str, u: NDArray, alpha: float,
            alpha_fixed: float | None = None) -> ExchangeRun:
        """Rounds from one start design until the claim is verified (at most ``max_iter``).

        Each round starts from the previous design, with the smaller of its claimed and
        verified margins.

        Parameters
        ----------
        nlp : ScenarioNLP
            The scenario NLP.
        phase : str
            "max-margin" or "min-damping".
        u : ndarray, shape (t,)
            Start design, scaled.
        alpha : float, [1/s]
            Start margin.
        alpha_fixed : float, [1/s], optional
            Fixed margin (the min-damping objective).

        Returns
        -------
        ExchangeRun
        """
        status, sol, scan = "max-iterations", None, None
        for _ in range(self.max_iter):
            step, sol, scan = self.round(nlp, phase, u, alpha, alpha_fixed)
            if step is not None:
                status = step
                break
            u, alpha = sol.u, min(sol.alpha, scan.margin)
        return ExchangeRun(status, sol, scan, self.scenarios, nlp, phase, alpha_fixed)

    def max_margin(self, nlp: ScenarioNLP, starts: list[tuple[NDArray, float]]) -> ExchangeRun:
        """One max-margin run from each start design, each from the corners; the best by the ranking.

        Stops early when a run finds the kinematic constraint. The scenarios become
        those of the best run.

        Parameters
        ----------
        nlp : ScenarioNLP
            The max-margin scenario NLP.
        starts : list of (ndarray, float)
            Scaled start designs and their start margins [1/s] (:meth:`start_designs`).

        Returns
        -------
        ExchangeRun
        """
        runs = []
        for u0, alpha0 in starts:
            self.scenarios = self.box.corners()
            runs.append(self.run(nlp, "max-margin", u0, alpha0))
            if self.kinematic is not None:
                break
        best = max(runs, key=lambda r: self.acceptance.rank(r.scan))
        self.scenarios = best.scenarios
        return best

    def min_damping(self, nlp: ScenarioNLP, start: Choice) -> ExchangeRun:
        """The min-damping run from the max-margin design, which becomes the only reference.

        Parameters
        ----------
        nlp : ScenarioNLP
            The min-damping scenario NLP (its margin fixed at the requirement).
        start : Choice
            The max-margin design; it must be :meth:`Acceptance.feasible`.

        Returns
        -------
        ExchangeRun
        """
        required = self.acceptance.required_margin
        self.references = [Candidate("the max-margin design", start.u, start.scan)]
        return self.run(nlp, "min-damping", start.u, required, alpha_fixed=required)

    def candidates(self, phase: str | None = None) -> list[Candidate]:
        """The references and the iterates (of one phase, or all), references first.

        Parameters
        ----------
        phase : str, optional
            Keep only the iterates of this phase.

        Returns
        -------
        list of Candidate
        """
        return self.references + [Candidate(f"the NLP iterate {k + 1}", it.u, it.scan)
                                  for k, it in enumerate(self.history) if phase is None or it.phase == phase]

    def best(self, phase: str | None = None) -> Candidate:
        """The best verified design so far by :meth:`Acceptance.rank` (the first of equals).

        Parameters
        ----------
        phase : str, optional
            Consider only the iterates of this phase (and the references).

        Returns
        -------
        Candidate
        """
        return max(self.candidates(phase), key=lambda c: self.acceptance.rank(c.scan))

    def safeguard(self, run: ExchangeRun) -> Choice:
        """The best verified design after a run: its own, a reference or an earlier iterate.

        Max-margin: the best by :meth:`Acceptance.rank`; the run's design is kept unless
        :meth:`Acceptance.worse`. Min-damping: the cheapest :meth:`Acceptance.feasible`
        design; the run's design is kept when it is feasible and not dearer. Another
        design is returned with the run's status when the run's is worse only within the
        tolerance (the agreement tolerance of the margin, ``rtol`` of the cost), else
        with status "fallback".

        Parameters
        ----------
        run : ExchangeRun
            The run (its phase chooses the rule).

        Returns
        -------
        Choice
        """
        acc, cost, sol, scan = self.acceptance, self.tuning.cost, run.solution, run.scan
        if run.phase == "max-margin":
            best = self.best(run.phase)
            if not acc.worse(scan, best.scan):
                return Choice(run.status, "", sol.u, scan, True)
            failed = (acc.rank(scan)[0] < acc.rank(best.scan)[0]
                      or not acc.reaches(scan.margin, best.scan.margin))
        else:
            feasible = [c for c in self.candidates(run.phase) if acc.feasible(c.scan)]
            best = min(feasible, key=lambda c: cost(c.u))
            if acc.feasible(scan) and cost(sol.u) <= cost(best.u) + 1e-12:
                return Choice(run.status, "", sol.u, scan, True)
            failed = not acc.feasible(scan) or cost(sol.u) > cost(best.u) * (1 + acc.rtol) + 1e-9
        if not failed:  # within the tolerance: the run's status holds, the better design is returned
            note = (f"{best.label}, {_fmt(self.tuning.values(best.u))}, is verified slightly better than the "
                    f"last one ({best.scan.margin:.6g} vs {scan.margin:.6g} 1/s) and is returned")
            return Choice(run.status, note, best.u, best.scan, True)
        note = (f"the scenario NLP ended at {_fmt(self.tuning.values(sol.u))} with verified worst-case "
                f"margin {scan.margin:.6g} 1/s (exchange {run.status}), worse than {best.label}, "
                f"{_fmt(self.tuning.values(best.u))} at {best.scan.margin:.6g} 1/s, which is returned "
                f"instead")
        self._log(note)
        return Choice("fallback", note, best.u, best.scan, False)

    def sensitivity(self, run: ExchangeRun) -> dict[str, float]:
        """Derivatives of the run's objective with respect to every bound, by forward differences.

        The objective is the margin [1/s] of a max-margin run, the cost [-] of a
        min-damping one. Each tuned bound moves by :data:`_FD_STEP` of its range; each
        box bound moves the same fraction (of the log range on a log axis), and the run's
        scenarios on that face move with it (derivative 0 when none lies on it). The NLP
        is re-solved from the run's solution.

        Parameters
        ----------
        run : ExchangeRun
            The final run.

        Returns
        -------
        dict of str to float
            Keys ``"NAME.lo"``, ``"NAME.hi"`` for the tuned and then the uncertain
            parameters, per unit of the parameter; NaN where a solve fails or the moved face
            breaks a rule of the drive.
        """
        nlp, sol, alpha_fixed, scenarios = run.nlp, run.solution, run.alpha_fixed, run.scenarios
        box = self.box

        def value(s):
            if not s.success:
                return np.nan
            return s.alpha if alpha_fixed is None else s.objective

        base = value(sol)
        data = scenario_data(self.model, box, scenarios, self.tuning.bounds)
        out: dict[str, float] = {}
        t, span = len(self.tuning.names), self.tuning.span
        for i, n in enumerate(self.tuning.names):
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
                try:
                    moved_data = scenario_data(self.model, box, moved, self.tuning.bounds)
                except ParameterError:  # the moved face breaks a rule of the drive (mu <= mu_s, ...)
                    out[f"{n}.{which}"] = np.nan
                    continue
                s = nlp.solve(moved_data, sol.u, sol.alpha, alpha_fixed=alpha_fixed)
                out[f"{n}.{which}"] = float((value(s) - base) / step)
        return out

    def stats(self, run: ExchangeRun | None, sensitivity: dict[str, float]) -> NLPStats:
        """The NLP statistics of the exchange for the result.

        Parameters
        ----------
        run : ExchangeRun or None
            The final run; None when no NLP ran.
        sensitivity : dict of str to float
            From :meth:`sensitivity`, or empty.

        Returns
        -------
        NLPStats
        """
        t, d = len(self.tuning.names), self.box.ndim
        return NLPStats(
            claimed_margin=float(run.solution.alpha) if run is not None else float("nan"),
            scenarios=self.scenarios,
            history_objective=tuple(it.phase for it in self.history),
            history_damping=np.array([self.tuning.lo + self.tuning.span * it.u for it in self.history]
                                     ).reshape(-1, t),
            history_claimed=np.array([it.claimed for it in self.history]),
            history_margin=np.array([it.scan.margin for it in self.history]),
            history_worst=np.array([it.scan.point for it in self.history]).reshape(-1, d),
            sensitivity=sensitivity,
            sensitivity_of="cost" if run is not None and run.alpha_fixed is not None else "margin",
        )


def _fmt(values: Mapping[str, float], digits: str = ".6g") -> str:
    """``name = value, ...`` of a design or a point."""
    return ", ".join(f"{k} = {v:{digits}}" for k, v in values.items())
