"""The pieces of the scenario exchange (design/exchange.py), each alone.

The rules are checked on hand-made verified worst cases and with a stand-in NLP that
returns a fixed design, so no IPOPT solve is involved; the exchange's verification is
the real dense scan of the box.
"""

from __future__ import annotations

import numpy as np
import pytest

from leadscrew import Drive, criteria, get_model
from leadscrew.design import UncertaintyBox, worst_case_map
from leadscrew.design.box import WorstCase
from leadscrew.design.exchange import (
    MARGIN_ATOL,
    Acceptance,
    Candidate,
    ExchangeRun,
    ScenarioExchange,
    TunedDamping,
)
from leadscrew.design.nlp import NLPSolution

TUNE = {"c": (0.0, 0.05), "cc": (0.0, 5000.0)}
BOX = {"mu": (0.15, 0.3), "kc": (1e5, 1e7, True)}
SCAN_POINTS = 9


def scan(margin, point=(0.2, 1e6), damping_ratio=0.1, damping_ratio_point=None) -> WorstCase:
    """A verified worst case made by hand (no grid)."""
    point = np.asarray(point, dtype=float)
    zpoint = point if damping_ratio_point is None else np.asarray(damping_ratio_point, dtype=float)
    return WorstCase(float(margin), point, float(damping_ratio), zpoint, (), np.empty(0), np.empty(0))


def solution(u, alpha) -> NLPSolution:
    return NLPSolution(u=np.asarray(u, dtype=float), alpha=float(alpha), objective=-float(alpha),
                       success=True, status="Solve_Succeeded")


class FixedNLP:
    """Stands in for ScenarioNLP: always the same design and claim; records the scenario counts."""

    def __init__(self, u, alpha):
        self.u, self.alpha, self.scenario_counts = np.asarray(u, dtype=float), float(alpha), []

    def solve(self, data, u0, alpha0, *, u_bounds=None, alpha_fixed=None):
        self.scenario_counts.append(data.shape[1])
        return solution(self.u, self.alpha if alpha_fixed is None else alpha_fixed)


@pytest.fixture(scope="module")
def threads():
    return get_model("threads", Drive(m=5.0))


@pytest.fixture(scope="module")
def box(threads):
    return UncertaintyBox.from_mapping(BOX, threads)


def make_exchange(model, box, acceptance=None, **kwargs) -> ScenarioExchange:
    return ScenarioExchange(model, box, TunedDamping(TUNE, {"c": 1.0, "cc": 1.0}), acceptance or Acceptance(),
                            scan_points=SCAN_POINTS, **kwargs)


def run_of(u, claimed, verified, phase="max-margin", status="converged", alpha_fixed=None) -> ExchangeRun:
    return ExchangeRun(status, solution(u, claimed), verified, np.empty((0, 2)), None, phase, alpha_fixed)


# -- the tolerance rule, the requirements and the ranking --------------------------------------

def test_tolerance_is_relative_plus_absolute():
    acc = Acceptance(rtol=0.01)
    assert acc.tolerance(50.0) == pytest.approx(0.5 + MARGIN_ATOL)
    assert acc.tolerance(-200.0) == pytest.approx(2.0 + MARGIN_ATOL)  # of |alpha|
    assert acc.tolerance(0.0) == MARGIN_ATOL
    # a verified margin reaches a claim when it is at most the tolerance below it
    assert acc.reaches(50.0 - 0.5 - MARGIN_ATOL + 1e-9, 50.0)
    assert not acc.reaches(50.0 - 0.5 - MARGIN_ATOL - 1e-6, 50.0)
    assert acc.reaches(80.0, 50.0)  # above the claim is always fine


def test_required_margin_is_reached_within_its_tolerance():
    acc = Acceptance(rtol=0.01, required_margin=30.0)
    assert acc.reaches(29.7) and not acc.reaches(29.6)  # 30 - 0.301 = 29.699
    assert acc.feasible(scan(29.7)) and not acc.feasible(scan(29.6))
    # max-margin: no requirement, every margin (even -inf) reaches it
    assert Acceptance().reaches(-np.inf)


def test_damping_ratio_requirement_has_the_relative_slack():
    acc = Acceptance(rtol=0.01, min_damping_ratio=0.05)
    assert acc.meets_damping_ratio(scan(10.0, damping_ratio=0.05 * 0.99))
    assert not acc.meets_damping_ratio(scan(10.0, damping_ratio=0.05 * 0.99 - 1e-6))
    assert Acceptance().meets_damping_ratio(scan(10.0, damping_ratio=-1.0))  # none required
    assert not acc.feasible(scan(100.0, damping_ratio=0.01))


def test_ranking_puts_the_damping_ratio_requirement_before_the_margin():
    acc = Acceptance(min_damping_ratio=0.05)
    meets, misses = scan(10.0, damping_ratio=0.06), scan(50.0, damping_ratio=0.01)
    assert acc.rank(meets) > acc.rank(misses)  # a smaller margin that meets the requirement wins
    assert acc.worse(misses, meets) and not acc.worse(meets, misses)
    # without a requirement only the margin counts
    assert Acceptance().worse(scan(10.0, damping_ratio=0.06), scan(50.0, damping_ratio=0.01))


def test_worse_ignores_scan_noise():
    acc = Acceptance()
    assert not acc.worse(scan(50.0 * (1 - 1e-10)), scan(50.0))  # relative 1e-9 of the margin
    assert acc.worse(scan(50.0 - 1e-6), scan(50.0))
    assert not acc.worse(scan(1e-10), scan(2e-10))  # absolute 1e-9 near zero
    assert acc.worse(scan(-np.inf), scan(-400.0))


# -- the tuned coefficients ----------------------------------------------------------------------

def test_tuned_damping_scaling_and_cost():
    tuning = TunedDamping({"c": (1e-4, 0.05), "cc": (10.0, 5000.0)}, {"c": 2.0, "cc": 0.5})
    u = np.array([0.25, 0.8])
    values = tuning.values(u)
    assert values == pytest.approx({"c": 1e-4 + 0.25 * (0.05 - 1e-4), "cc": 10.0 + 0.8 * 4990.0})
    assert tuning.scaled(values) == pytest.approx(u)
    # one cost: the result's cost(u) equals the affine form the NLP minimizes
    coefficients, offset = tuning.linear_cost()
    assert tuning.cost(u) == pytest.approx(2.0 * values["c"] / 0.05 + 0.5 * values["cc"] / 5000.0, rel=1e-14)
    assert coefficients @ u + offset == pytest.approx(tuning.cost(u), rel=1e-14)
    assert offset == pytest.approx(tuning.cost(np.zeros(2)), rel=1e-14)
    # a grid of designs: arrays per coefficient
    grid = tuning.values(np.stack(np.meshgrid([0.0, 1.0], [0.0, 0.5, 1.0], indexing="ij"), axis=-1))
    assert grid["cc"].shape == (2, 3) and grid["cc"][0, 2] == 5000.0
    assert tuning.at_upper_bound([1.0, 0.3]) == ["c"]
    assert tuning.contains([0.0, 1.0]) and not tuning.contains([1.0 + 1e-12, 0.5])


# -- one exchange step ---------------------------------------------------------------------------

def test_a_violated_worst_point_joins_the_scenarios(threads, box):
    ex = make_exchange(threads, box)
    before = ex.scenarios.copy()
    assert len(before) == 5  # the corners and the centre
    status = ex.exchange(50.0, scan(40.0, point=(0.2, 2e6)))
    assert status is None
    assert len(ex.scenarios) == 6
    np.testing.assert_array_equal(ex.scenarios[:5], before)
    np.testing.assert_array_equal(ex.scenarios[5], [0.2, 2e6])


def test_agreement_converges_and_adds_nothing(threads, box):
    ex = make_exchange(threads, box)
    assert ex.exchange(50.0, scan(49.6, point=(0.2, 2e6))) == "converged"  # within 0.501 1/s
    assert len(ex.scenarios) == 5


def test_a_missed_damping_ratio_adds_its_point(threads, box):
    ex = make_exchange(threads, box, Acceptance(min_damping_ratio=0.05))
    status = ex.exchange(50.0, scan(50.0, point=(0.2, 2e6), damping_ratio=0.01,
                                    damping_ratio_point=(0.25, 3e5)))
    assert status is None
    np.testing.assert_array_equal(ex.scenarios[-1], [0.25, 3e5])  # the margin agreed: only this point
    assert ex.violated(50.0, scan(40.0, point=(0.2, 2e6), damping_ratio=0.01,
                                  damping_ratio_point=(0.25, 3e5)))[0] == pytest.approx([0.2, 2e6])


def test_a_worst_point_that_is_already_a_scenario_stalls(threads, box):
    ex = make_exchange(threads, box)
    corner = ex.scenarios[0]
    assert ex.violated(50.0, scan(40.0, point=corner * (1 + 1e-12))) == []
    assert ex.exchange(50.0, scan(40.0, point=corner)) == "stalled"
    assert len(ex.scenarios) == 5


def test_a_point_beyond_the_kinematic_constraint_stops_the_exchange():
    # I = 1e-7: D1 (7.38) changes sign at mu ~ 0.27, outside this box (mu <= 0.2) but not at mu = 0.3.
    model = get_model("supports", Drive(I=1e-7))
    box = UncertaintyBox.from_mapping({"mu": (0.15, 0.2), "k1": (1e7, 1e9, True)}, model)
    tuning = TunedDamping({"c": (0.0, 0.05), "c1": (0.0, 5000.0)}, {"c": 1.0, "c1": 1.0})
    ex = ScenarioExchange(model, box, tuning, Acceptance(), scan_points=SCAN_POINTS)
    assert ex.kinematic is None  # D1 > 0 on the whole scan grid
    assert float(criteria.routh_hurwitz_supports(model.drive.replace(mu=0.3)).D1) < 0
    assert ex.exchange(50.0, scan(-np.inf, point=(0.3, 1e8))) == "kinematic"
    assert ex.kinematic == pytest.approx({"mu": 0.3, "k1": 1e8})
    assert len(ex.scenarios) == 5  # not joined


def test_kinematic_constraint_on_the_scan_grid_is_found_at_construction():
    model = get_model("supports", Drive(I=1e-7))
    box = UncertaintyBox.from_mapping({"mu": (0.15, 0.3), "k1": (1e7, 1e9, True)}, model)
    ex = ScenarioExchange(model, box, TunedDamping({"c": (0.0, 0.05)}, {"c": 1.0}), Acceptance(),
                          scan_points=SCAN_POINTS)
    assert ex.kinematic is not None
    assert float(criteria.routh_hurwitz_supports(model.drive.replace(**ex.kinematic)).D1) <= 0


# -- runs ----------------------------------------------------------------------------------------

def test_a_run_joins_the_worst_point_then_stalls_on_the_same_answer(threads, box):
    # The stand-in NLP claims 100 1/s for a design whose verified margin is far lower (35.4 1/s,
    # worst at the corner mu = 0.3, kc = 1e5, left out of the scenarios here): round 1 joins the
    # worst point; round 2 gets the same answer, whose worst point is now a scenario.
    ex = make_exchange(threads, box)
    ex.scenarios = ex.scenarios[[0, 1, 4]]
    nlp = FixedNLP([0.3, 0.6], 100.0)
    run = ex.run(nlp, "max-margin", np.array([0.3, 0.6]), 0.0)
    assert run.status == "stalled"
    assert nlp.scenario_counts == [3, 4]
    assert len(ex.history) == 2 and all(it.phase == "max-margin" for it in ex.history)
    assert run.scan.margin < 100.0 and len(run.scenarios) == 4
    assert run.scenarios[-1] == pytest.approx([0.3, 1e5])
    np.testing.assert_array_equal(run.scenarios[-1], ex.history[0].scan.point)
    # the verification is the dense scan of the NLP's design
    assert run.scan.margin == ex.verify([0.3, 0.6]).margin


def test_a_run_converges_when_the_claim_is_verified(threads, box):
    ex = make_exchange(threads, box)
    run = ex.run(FixedNLP([0.3, 0.6], 0.0), "max-margin", np.array([0.3, 0.6]), 0.0)
    assert run.status == "converged" and len(ex.history) == 1 and run.scan.margin > 0


def test_a_run_stops_after_max_iter_rounds(threads, box):
    ex = make_exchange(threads, box, max_iter=1)
    ex.scenarios = ex.scenarios[[0, 1, 4]]  # without the worst corner (see above)
    run = ex.run(FixedNLP([0.3, 0.6], 100.0), "max-margin", np.array([0.3, 0.6]), 0.0)
    assert run.status == "max-iterations" and len(ex.history) == 1


def test_start_designs_are_the_best_of_the_coarse_grid(threads, box):
    # Second method: the same 9 x 9 design grid scored with worst_case_map directly.
    ex = make_exchange(threads, box)
    starts = ex.start_designs()
    assert 1 <= len(starts) <= 3
    assert [a for _, a in starts] == sorted((a for _, a in starts), reverse=True)
    grid = np.array([0.0, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 0.6, 1.0])
    alpha, _ = worst_case_map(threads, box, {"c": 0.05 * grid[:, None], "cc": 5000.0 * grid[None, :]}, n=3)
    assert starts[0][1] == pytest.approx(alpha.max(), rel=1e-12)
    # the nominal design leads when it scores better (near the optimum c = 0.0173, cc = 2067),
    # and changes nothing when it scores worse (Table 7.1: c = 2e-4, cc = 100, unstable)
    u_good, u_poor = np.array([0.3454, 0.4134]), np.array([0.004, 0.02])
    led = ex.start_designs(u_good)
    assert led[0][0] == pytest.approx(u_good) and led[0][1] > starts[0][1]
    assert [u.tolist() for u, _ in led[1:]] == [u.tolist() for u, _ in starts[:2]]
    assert [(u.tolist(), a) for u, a in ex.start_designs(u_poor)] == [(u.tolist(), a) for u, a in starts]


# -- the safeguard: never worse than a reference or an earlier iterate ---------------------------

def test_safeguard_keeps_a_better_nlp_design(threads, box):
    ex = make_exchange(threads, box)
    ex.references.append(Candidate("the start design", np.array([0.1, 0.1]), scan(40.0)))
    choice = ex.safeguard(run_of([0.3, 0.6], 45.0, scan(45.0)))
    assert (choice.status, choice.note, choice.from_nlp) == ("converged", "", True)
    assert choice.u == pytest.approx([0.3, 0.6]) and choice.scan.margin == 45.0


def test_safeguard_falls_back_to_a_better_reference(threads, box):
    ex = make_exchange(threads, box)
    ex.references.append(Candidate("the start design", np.array([0.1, 0.1]), scan(40.0)))
    choice = ex.safeguard(run_of([0.3, 0.6], 45.0, scan(20.0)))
    assert choice.status == "fallback" and not choice.from_nlp
    assert choice.u == pytest.approx([0.1, 0.1]) and choice.scan.margin == 40.0
    assert "worse than the start design" in choice.note and "returned instead" in choice.note


def test_safeguard_within_the_tolerance_keeps_the_status(threads, box):
    # 39.9 is below 40 by less than the tolerance 0.401 1/s: the better reference is
    # returned, but the run's status and its sensitivities stand.
    ex = make_exchange(threads, box)
    ex.references.append(Candidate("the start design", np.array([0.1, 0.1]), scan(40.0)))
    choice = ex.safeguard(run_of([0.3, 0.6], 40.0, scan(39.9)))
    assert choice.status == "converged" and choice.from_nlp
    assert choice.u == pytest.approx([0.1, 0.1]) and "slightly better" in choice.note


def test_safeguard_considers_earlier_iterates_of_the_phase(threads, box):
    ex = make_exchange(threads, box)
    ex.references.append(Candidate("the start design", np.array([0.1, 0.1]), scan(10.0)))
    ex.run(FixedNLP([0.3, 0.6], 0.0), "max-margin", np.array([0.3, 0.6]), 0.0)  # iterate 1, ~35 1/s
    ex.run(FixedNLP([1.0, 1.0], 0.0), "min-damping", np.array([1.0, 1.0]), 0.0)  # other phase: ignored
    best = ex.best("max-margin")
    assert best.label == "the NLP iterate 1"
    choice = ex.safeguard(run_of([0.0, 0.0], 30.0, scan(-50.0)))
    assert choice.status == "fallback" and choice.u == pytest.approx([0.3, 0.6])
    assert ex.best().scan.margin == max(it.scan.margin for it in ex.history)


def test_min_damping_safeguard_returns_the_cheapest_feasible_design(threads, box):
    ex = make_exchange(threads, box, Acceptance(required_margin=30.0))
    ex.references.append(Candidate("the max-margin design", np.array([0.4, 0.5]), scan(56.0)))
    cheap = ex.safeguard(run_of([0.2, 0.3], 30.0, scan(29.8), phase="min-damping", alpha_fixed=30.0))
    assert cheap.status == "converged" and cheap.u == pytest.approx([0.2, 0.3])  # feasible and cheaper
    missed = ex.safeguard(run_of([0.1, 0.1], 30.0, scan(20.0), phase="min-damping", alpha_fixed=30.0))
    assert missed.status == "fallback" and missed.u == pytest.approx([0.4, 0.5])  # the only feasible one


def test_min_damping_run_starts_from_the_max_margin_design(threads, box):
    ex = make_exchange(threads, box, Acceptance(required_margin=20.0))
    ex.references.append(Candidate("the start design", np.array([0.1, 0.1]), scan(10.0)))
    start = ex.safeguard(run_of([0.3, 0.6], 35.0, ex.verify([0.3, 0.6])))
    nlp = FixedNLP([0.3, 0.6], 0.0)
    run = ex.min_damping(nlp, start)
    assert [c.label for c in ex.references] == ["the max-margin design"]
    assert run.phase == "min-damping" and run.alpha_fixed == 20.0 and run.solution.alpha == 20.0
    stats = ex.stats(run, {})
    assert stats.sensitivity_of == "cost" and stats.iterations == 1
    assert stats.history_damping == pytest.approx(np.array([[0.3 * 0.05, 0.6 * 5000.0]]))
    assert stats.claimed_margin == 20.0 and stats.history_worst.shape == (1, 2)


def test_stats_without_an_nlp(threads, box):
    stats = make_exchange(threads, box).stats(None, {})
    assert np.isnan(stats.claimed_margin) and stats.iterations == 0
    assert stats.history_damping.shape == (0, 2) and stats.history_worst.shape == (0, 2)
    assert stats.sensitivity_of == "margin" and len(stats.scenarios) == 5
