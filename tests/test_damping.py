"""Robust damper sizing (issue 6): scenario NLP, exchange, verification, sensitivities.

Reference values come from second methods: eigenvalues of the state matrix (the
dense scans), the exact verdicts of :func:`leadscrew.polynomials.classify`, brute-force
grids over the tuned damping, and re-optimization with a moved bound.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from leadscrew import Drive, ParameterError, criteria, get_model
from leadscrew.design import UncertaintyBox, margins, optimize_damping, worst_case, worst_case_map
from leadscrew.design import damping as damping_module
from leadscrew.design.nlp import ScenarioNLP, lienard_chipart, scenario_data
from leadscrew.maps import KINEMATIC_CONSTRAINT, MECHANISMS, MODE_COUPLING
from leadscrew.polynomials import STABLE, characteristic_polynomial, classify
from leadscrew.report import default_tuning, default_uncertainty

TUNE = {"c": (0.0, 0.05), "cc": (0.0, 5000.0)}
BOX = {"mu": (0.15, 0.3), "kc": (1e5, 1e7, True)}
TUNE_3DOF = {"c": (0.0, 0.05), "cc": (0.0, 5000.0), "c1": (0.0, 5000.0)}


@pytest.fixture(scope="module")
def threads():
    return get_model("threads", Drive(m=5.0))


@pytest.fixture(scope="module")
def study(threads):
    return optimize_damping(threads, TUNE, BOX)


@pytest.fixture(scope="module")
def supports():
    """The default support-model drive of the design report (mu +-30 %, k1 within a factor 3)."""
    return get_model("supports", Drive())


@pytest.fixture(scope="module")
def supports_default(supports):
    return optimize_damping(supports, default_tuning(supports), default_uncertainty(supports))


@pytest.fixture(scope="module")
def three_dof():
    model = get_model("3dof", Drive(m=5.0, c=3e-4))
    return model, optimize_damping(model, TUNE_3DOF, BOX)


def test_damping_matrix_is_affine_in_the_tuned_coefficients():
    # physics.rst, linear: c, cc, c1 enter as rank-one affine terms, so the scenario data
    # (C_base + u_i C_i) rebuilds the model's own damping matrix at any tuned values.
    model = get_model("3dof", Drive(m=5.0))
    box = UncertaintyBox.from_mapping(BOX, model)
    tune = {"c": (1e-4, 0.05), "cc": (10.0, 5000.0), "c1": (0.0, 1e3)}
    pts = box.corners()
    data = scenario_data(model, box, pts, tune)
    u = np.array([0.3, 0.7, 0.45])
    vals = {k: lo + (hi - lo) * ui for (k, (lo, hi)), ui in zip(tune.items(), u, strict=True)}
    M, C, K, _ = get_model("3dof", model.drive.replace(mu=pts[:, 0], kc=pts[:, 1], **vals)).second_order()
    n = 3
    w0 = 1.0 / data[-1]
    kappa = np.linalg.det(K) ** (1 / n)
    blocks = data[:-1].T.reshape(len(pts), 6, n, n)
    C_rebuilt = blocks[:, 2] + np.einsum("i,sijk->sjk", u, blocks[:, 3:])
    np.testing.assert_allclose(C_rebuilt, C * (w0 / kappa)[:, None, None], rtol=1e-12, atol=1e-14)
    # normalization: undamped polynomial has leading and constant coefficient 1
    np.testing.assert_allclose(np.linalg.det(blocks[:, 0]), 1.0, rtol=1e-10)
    np.testing.assert_allclose(np.linalg.det(blocks[:, 1]), 1.0, rtol=1e-10)


@pytest.mark.parametrize("seed", range(4))
def test_lienard_chipart_agrees_with_classify(seed):
    # Second method: the exact verdict of polynomials.classify on random quartics and sextics.
    rng = np.random.default_rng(seed)
    for _ in range(50):
        deg = rng.choice([4, 6])
        roots = rng.normal(-0.3, 1.0, deg // 2) + 1j * rng.normal(0, 2, deg // 2)
        a = np.real(np.poly(np.concatenate([roots, roots.conj()])))
        lc = np.array(ca.evalf(ca.vertcat(*lienard_chipart([ca.SX(float(x)) for x in a])))).ravel()
        stable = bool(np.all(lc > 0))
        assert stable == (classify(a) == STABLE)
        assert stable == bool(np.all(roots.real < 0))


def test_shifted_constraints_switch_at_the_eigenvalue_margin(threads):
    # The LC constraints of p(z - alpha) are all positive just below the true margin
    # -max Re(lambda) (eigenvalues of A) and some is negative just above it.
    box = UncertaintyBox.from_mapping(BOX, threads)
    pts = box.corners()
    data = scenario_data(threads, box, pts, TUNE)
    nlp = ScenarioNLP(2, 2, omega_ref=500.0)
    u = np.array([0.3, 0.5])
    alpha, _ = margins(threads, {"c": 0.015, "cc": 2500.0, "mu": pts[:, 0], "kc": pts[:, 1]})
    for j in range(len(pts)):
        below = np.array(nlp._scenario(u, alpha[j] * (1 - 1e-4), data[:, j])).ravel()
        above = np.array(nlp._scenario(u, alpha[j] * (1 + 1e-4) + 1e-6, data[:, j])).ravel()
        assert np.all(below > 0) and np.any(above < 0), j


def test_max_margin_verified_equals_claimed(study):
    # issue 6: the independent dense scan (with refinement) agrees with the NLP within 1%.
    assert study.success and study.status == "converged"
    assert study.margin == pytest.approx(study.claimed_margin, rel=0.01)
    # recomputed from scratch: a denser scan and the eigenvalues at the reported worst case
    dense = worst_case(get_model("threads", Drive(m=5.0)), study.box, study.damping, n=81)
    assert dense.margin >= study.margin * 0.99
    alpha, _ = margins(get_model("threads", Drive(m=5.0)), {**study.damping, **study.worst_case})
    assert float(alpha) == pytest.approx(study.margin, rel=1e-9)
    # measured for this problem: c = 0.01727, cc = 2067, alpha = 56.70 1/s, attained (a tie of
    # the max-min solution) at the corners (mu, kc) = (0.15, 1e5) and (0.3, 1e7)
    assert study.margin == pytest.approx(56.70, rel=2e-3)
    assert study.damping == pytest.approx({"c": 0.01727, "cc": 2067.0}, rel=2e-3)


def test_brute_force_grid_finds_no_better_design(threads, study):
    # issue 6: a grid over (c, cc) with a box scan that includes the corners finds no
    # worst-case margin better than the optimizer's by more than 2%.
    c = np.linspace(0.0, 0.05, 26)
    cc = np.linspace(0.0, 5000.0, 26)
    alpha, _ = worst_case_map(threads, study.box, {"c": c[:, None], "cc": cc[None, :]}, n=9)
    assert alpha.max() <= study.margin * 1.02
    assert alpha.max() > 0.8 * study.margin  # the grid is fine enough to come close


def test_lemmas_7_5_and_7_6_one_damping_zero_is_unstable(threads, study):
    # Lemmas 7.5, 7.6: self-locking (mu >= 0.15 > tan(lam) = 0.0975) with exactly one of
    # c, cc zero is unstable at every point of the box: best case alpha < 0.
    for design in ({"c": 0.0, "cc": study.damping["cc"]}, {"c": study.damping["c"], "cc": 0.0}):
        wc = worst_case(threads, study.box, design, n=15, refine=0)
        assert wc.grid_margin.max() < 0


def test_nominal_table_7_1_damping_is_unstable_over_the_box(study):
    # c = 2e-4, cc = 100 is unstable at kc = 2e7 > 6.6e5 (Fig. 7.9 range for m = 1; physics.rst, checks),
    # and over this box the worst case is at the corner mu = 0.3, kc = 1e7.
    assert study.nominal_margin < 0
    assert study.nominal_worst_case == pytest.approx({"mu": 0.3, "kc": 1e7})


def test_min_damping_meets_the_requirement_at_lower_cost(threads, study):
    res = optimize_damping(threads, TUNE, BOX, objective="min-damping", min_margin=30.0)
    assert res.success
    assert res.margin >= 30.0 * 0.99
    assert res.margin == pytest.approx(30.0, rel=0.01)  # the requirement is active at the optimum
    assert res.cost < study.cost
    assert res.sensitivity_of == "cost"
    # brute force: no grid design is cheaper and meets the requirement (2% slack in the cost)
    c = np.linspace(0.0, 0.05, 26)[:, None]
    cc = np.linspace(0.0, 5000.0, 26)[None, :]
    alpha, _ = worst_case_map(threads, res.box, {"c": c, "cc": cc}, n=9)
    cost = c / 0.05 + cc / 5000.0
    assert np.all(cost[alpha >= 30.0] >= res.cost * 0.98)


def test_infeasible_requirement_reports_the_best_margin(threads, study):
    res = optimize_damping(threads, TUNE, BOX, objective="min-damping", min_margin=100.0)
    assert not res.success and res.status == "infeasible"
    assert res.margin == pytest.approx(study.margin, rel=0.01)
    assert "cannot be reached" in res.message and f"{res.margin:.6g}" in res.message


def test_sensitivity_to_an_active_tuned_bound_matches_reoptimization(threads):
    # With c <= 0.01 the bound is active (the unconstrained optimum has c = 0.0173); the
    # forward difference of the scenario NLP equals re-optimization with the moved bound.
    res = optimize_damping(threads, {"c": (0.0, 0.01), "cc": (0.0, 5000.0)}, BOX)
    moved = optimize_damping(threads, {"c": (0.0, 0.0101), "cc": (0.0, 5000.0)}, BOX)
    assert res.damping["c"] == pytest.approx(0.01)
    fd = (moved.claimed_margin - res.claimed_margin) / 1e-4
    assert res.sensitivity["c.hi"] > 0
    assert res.sensitivity["c.hi"] == pytest.approx(fd, rel=0.05)
    assert res.sensitivity["cc.lo"] == pytest.approx(0.0, abs=1e-6)  # inactive bound


def test_three_dof_tuning_c_cc_c1(three_dof):
    _, res = three_dof
    assert res.success
    assert res.margin == pytest.approx(res.claimed_margin, rel=0.01)
    assert res.margin > 0 > res.nominal_margin
    assert res.nlp.history_damping.shape == (res.iterations, 3)


def test_three_dof_brute_force_grid_finds_no_better_design(three_dof):
    # issue 6 for the 6-state model: a 21 x 21 x 6 grid over (c, cc, c1) with a 9 x 9 box scan
    # (corners included) finds no worst-case margin better than the optimizer's by more than 2%.
    model, res = three_dof
    c = np.linspace(0.0, 0.05, 21)[:, None, None]
    cc = np.linspace(0.0, 5000.0, 21)[None, :, None]
    c1 = np.linspace(0.0, 5000.0, 6)[None, None, :]
    alpha, _ = worst_case_map(model, res.box, {"c": c, "cc": cc, "c1": c1}, n=9)
    assert alpha.max() <= res.margin * 1.02
    assert alpha.max() > 0.8 * res.margin  # the grid comes close (measured: 50.07 vs 53.46 1/s)
    # measured: c = 0.01837, cc = 2157, c1 = 5000 (its upper bound), alpha = 53.46 1/s
    assert res.margin == pytest.approx(53.46, rel=2e-3)
    assert res.damping["c1"] == pytest.approx(5000.0, rel=1e-6)


def test_supports_model_tuning_c_c1():
    model = get_model("supports", Drive(m=5.0))
    box = {"mu": (0.1, 0.3), "k1": (1e6, 1e8, True)}
    res = optimize_damping(model, {"c": (0.0, 0.05), "c1": (0.0, 1e4)}, box)
    assert res.success
    assert res.margin == pytest.approx(res.claimed_margin, rel=0.01)
    c1 = np.linspace(0.0, 1e4, 21)[None, :]
    c = np.linspace(0.0, 0.05, 21)[:, None]
    alpha, _ = worst_case_map(model, res.box, {"c": c, "c1": c1}, n=9)
    assert alpha.max() <= res.margin * 1.02


def test_supports_default_box_beats_brute_force_grid(supports, supports_default):
    # The reported failure: on the report's default box for the support model the optimizer
    # returned c = 0.05, c1 = 5000 (-623 1/s), worse than the nominal damping (-483 1/s).
    # Second method: a brute-force grid over (c, c1), geometric in c (the good region is
    # c ~ 5e-4, 1 % of the range) plus c = 0, with a 9 x 9 box scan (corners included).
    res = supports_default
    c = np.concatenate([[0.0], np.geomspace(1e-6, 0.05, 40)])[:, None]
    c1 = np.concatenate([[0.0], np.geomspace(0.1, 5000.0, 30)])[None, :]
    alpha, _ = worst_case_map(supports, res.box, {"c": c, "c1": c1}, n=9)
    best = alpha.max()  # measured: -387.9 1/s at c = 5.7e-4, c1 = 5000
    assert res.margin >= best - 0.02 * abs(best)
    assert res.margin > res.nominal_margin + 90.0  # nominal: -482.6 1/s
    assert res.margin == pytest.approx(-387.40, rel=2e-3)  # measured, c = 6.705e-4, c1 = 5000
    assert res.damping["c"] == pytest.approx(6.705e-4, rel=0.02)
    # verified: the eigenvalues of A at the reported worst case give the reported margin
    alpha_wc, _ = margins(supports, {**res.damping, **res.worst_case})
    assert float(alpha_wc) == pytest.approx(res.margin, rel=1e-9)
    assert res.margin == pytest.approx(res.claimed_margin, rel=0.01)


def test_supports_narrow_peak_at_small_c_is_found(supports):
    # With c1 <= 3e4 the worst-case margin has a narrow peak near c = 1.1e-3 (between the
    # coarse start values 5e-4 and 1.5e-3) and a lower one near c = 0.018 (56.70 1/s), which
    # a single start from the best coarse design (c = 0.03) reached. The multi-start must
    # find the peak: a brute-force grid, geometric in c, finds nothing better within 2%.
    box = default_uncertainty(supports)
    res = optimize_damping(supports, {"c": (0.0, 0.05), "c1": (0.0, 3e4)}, box)
    assert res.success
    c = np.concatenate([[0.0], np.geomspace(1e-6, 0.05, 50)])[:, None]
    c1 = np.concatenate([[0.0], np.geomspace(0.1, 3e4, 30)])[None, :]
    alpha, _ = worst_case_map(supports, res.box, {"c": c, "c1": c1}, n=9)
    assert alpha.max() <= res.margin * 1.02  # measured: grid 127.7, optimizer 143.0 1/s
    assert res.margin == pytest.approx(142.97, rel=2e-3)
    assert res.damping["c"] == pytest.approx(1.063e-3, rel=0.02)


def test_no_positive_margin_within_the_bounds_is_infeasible(supports, supports_default):
    # Every design of the bounds leaves the box unstable somewhere (the grid above: best
    # -387.9 1/s): reported plainly, with the best margin and the mechanism at its worst case.
    res = supports_default
    assert not res.success and res.status == "infeasible"
    assert "no damping within the bounds keeps steady sliding stable" in res.message
    assert f"{res.margin:.6g}" in res.message and "raise the upper bounds of c1" in res.message
    # flutter: D1 > 0 (no kinematic constraint: min D1 over the box is 1.58e-5 > 0, eq. 7.38)
    # and a complex pair is the rightmost eigenvalue at the worst case
    assert res.mechanism == MECHANISMS[MODE_COUPLING]
    drive = supports.drive.replace(**res.damping, **res.worst_case)
    assert float(criteria.routh_hurwitz_supports(drive).D1) > 0
    ev = np.linalg.eigvals(get_model("supports", drive).state_matrix())
    assert abs(ev[np.argmax(ev.real)].imag) > 100.0
    # more c1 than the bound allows does stabilize the box (the hint is right): c1 <= 5e4
    wider = optimize_damping(supports, {"c": (0.0, 0.05), "c1": (0.0, 5e4)}, default_uncertainty(supports))
    assert wider.success and wider.margin > 0


def test_kinematic_constraint_in_the_box_is_infeasible_without_an_nlp():
    # I = 1e-7: D1 = I(m + m1) - m m1 xi0 r_m^2 tan(lam) (7.38) changes sign at mu ~ 0.27 < 0.3,
    # and no damping enters D1, so no damping can stabilize the box (7.48).
    model = get_model("supports", Drive(I=1e-7))
    assert float(criteria.routh_hurwitz_supports(model.drive.replace(mu=0.3)).D1) < 0
    assert float(criteria.routh_hurwitz_supports(model.drive.replace(mu=0.15)).D1) > 0
    res = optimize_damping(model, {"c": (0.0, 0.05), "c1": (0.0, 5000.0)},
                           {"mu": (0.15, 0.3), "k1": (1e7, 1e9, True)})
    assert res.status == "infeasible" and not res.success and res.iterations == 0
    assert res.mechanism == MECHANISMS[KINEMATIC_CONSTRAINT]
    assert "kinematic constraint (7.48)" in res.message and "no damping removes" in res.message
    assert res.margin == -np.inf  # growth rates are unbounded next to D1 = 0
    assert res.summary()["margin"] is None and res.sensitivity == {}
    # the worst case lies on the constrained side: D1 <= 0 there (closed form 7.38)
    drive = model.drive.replace(**res.damping, **res.worst_case)
    assert float(criteria.routh_hurwitz_supports(drive).D1) <= 1e-12


def test_never_worse_than_the_start_or_nominal_design(study, supports_default, three_dof):
    # The guarantee on every problem above: the verified margin is at least that of the
    # start design (dense scan) and of the nominal damping (inside the bounds in all three).
    for res in (study, supports_default, three_dof[1]):
        assert res.margin >= res.start_margin
        assert res.margin >= res.nominal_margin
        # the start design is verified independently: a dense scan of the box
        again = worst_case(get_model(res.model, res.drive), res.box, res.start_damping)
        assert again.margin == pytest.approx(res.start_margin, rel=1e-9)


def test_an_nlp_that_ends_worse_falls_back_to_the_start_design(monkeypatch, supports):
    # IPOPT's default barrier (mu_init = 0.1, bound push 1e-2) is the setting under which
    # the NLP left the start basin and ended at the local optimum c = 0.05, c1 = 5000
    # (-623.2 1/s). Forced back, the safeguard must return the start design instead.
    class DefaultBarrier(ScenarioNLP):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs, ipopt={"mu_init": 0.1, "bound_push": 1e-2, "bound_frac": 1e-2})

    monkeypatch.setattr(damping_module, "ScenarioNLP", DefaultBarrier)
    res = optimize_damping(supports, default_tuning(supports), default_uncertainty(supports))
    assert res.nlp.history_margin[0] == pytest.approx(-623.2, abs=0.1)  # the reported bad design
    assert res.nlp.history_damping[0] == pytest.approx([0.05, 5000.0])
    assert res.damping == res.start_damping == pytest.approx({"c": 5e-4, "c1": 5000.0})
    assert res.margin == res.start_margin > res.nominal_margin  # -390.8 > -482.6 1/s
    assert "worse than the start design" in res.message and res.sensitivity == {}
    # still no positive margin: infeasible takes precedence, the fallback is in the message
    assert res.status == "infeasible" and "returned instead" in res.message


def test_fallback_status_when_the_nlp_returns_a_poor_design(monkeypatch, threads, study):
    # Whatever the NLP returns, the design is never worse than the start design: an NLP
    # forced to the upper corner (c = 0.05, cc = 5000: 20.00 1/s by the scan) falls back to
    # the start design c = 0.015, cc = 3000 (35.40 1/s; the optimum is 56.70 1/s).
    class Corner(ScenarioNLP):
        def solve(self, *args, **kwargs):
            return dataclasses.replace(super().solve(*args, **kwargs), u=np.ones(self.n_tune))

    monkeypatch.setattr(damping_module, "ScenarioNLP", Corner)
    res = optimize_damping(threads, TUNE, BOX, max_iter=3)
    assert res.status == "fallback" and not res.success
    assert res.nlp.history_margin[-1] == pytest.approx(20.00, abs=0.01)
    assert res.damping == res.start_damping == pytest.approx({"c": 0.015, "cc": 3000.0})
    assert res.margin == res.start_margin == pytest.approx(35.40, abs=0.01)
    assert res.margin < study.margin  # a safe design, not the optimum
    assert "returned instead" in res.message and res.sensitivity == {}
    # second method: the scan of the returned design from scratch
    assert worst_case(threads, res.box, res.damping).margin == pytest.approx(res.margin, rel=1e-9)


def test_minimum_damping_ratio_is_met(threads):
    res = optimize_damping(threads, TUNE, BOX, min_damping_ratio=0.05)
    assert res.success
    assert res.damping_ratio >= 0.05 * 0.99
    # eigenvalues at the scanned worst damping-ratio point (second method)
    _, zeta = margins(threads, {**res.damping, **dict(zip(res.box.names, res.scan.damping_ratio_point,
                                                             strict=True))})
    assert float(zeta) == pytest.approx(res.damping_ratio, rel=1e-9)


def test_result_history_and_plot(study, tmp_path):
    assert study.nlp.history_claimed.shape == (study.iterations,)
    assert study.nlp.history_worst.shape == (study.iterations, 2)
    assert study.nlp.scenarios.shape[1] == 2 and len(study.nlp.scenarios) >= 5  # corners + centre at least
    assert set(study.sensitivity) == {"c.lo", "c.hi", "cc.lo", "cc.hi", "mu.lo", "mu.hi", "kc.lo", "kc.hi"}
    assert study.drive.c == study.damping["c"]
    h = study.plot()
    assert h.axes.size == 2
    assert h.savefig(tmp_path / "d.png").stat().st_size > 10_000


@pytest.mark.parametrize("tune, uncertain, name", [
    ({"c1": (0.0, 1.0)}, BOX, "c1"),                      # the threads model has no c1
    ({"kc": (1e5, 1e6)}, {"mu": (0.1, 0.2)}, "kc"),       # not a damping coefficient
    ({"c": (0.01, 0.001)}, BOX, "c"),                     # inverted tuned range
    ({"c": (-1.0, 0.001)}, BOX, "c"),                     # negative damping
    (TUNE, {"mu": (0.3, 0.15)}, "mu"),                    # inverted box
    (TUNE, {"mu": (0.2, 0.2)}, "mu"),                     # empty box
    (TUNE, {}, "uncertain"),                              # no box at all
    (TUNE, {"kc": (0.0, 1e7, True)}, "kc"),               # log axis through zero
    (TUNE, {"k1": (1e6, 1e8)}, "k1"),                     # not a parameter of the threads model
    (TUNE, {"cc": (10.0, 100.0)}, "cc"),                  # tuned and uncertain at once
    (TUNE, {"muu": (0.1, 0.2)}, "muu"),                   # unknown name
    (TUNE, {"mu": (0.1, 20.0)}, "mu"),                    # beyond mu < cot(lam)
])
def test_invalid_inputs_name_the_parameter(threads, tune, uncertain, name):
    with pytest.raises(ParameterError) as info:
        optimize_damping(threads, tune, uncertain)
    assert info.value.name == name


def test_invalid_objective_options(threads):
    with pytest.raises(ParameterError, match="min_margin"):
        optimize_damping(threads, TUNE, BOX, objective="min-damping")
    with pytest.raises(ParameterError, match="objective"):
        optimize_damping(threads, TUNE, BOX, objective="fastest")
    with pytest.raises(ParameterError) as info:
        optimize_damping(threads, TUNE, BOX, objective="min-damping", min_margin=10.0, weights={"c1": 1.0})
    assert info.value.name == "c1"
    with pytest.raises(ParameterError, match="2-DOF"):
        optimize_damping(get_model("3dof"), {"c": (0, 1)}, BOX, min_damping_ratio=0.1)


def test_characteristic_polynomial_of_shift_matches_shifted_eigenvalues(threads):
    # The shift identity used by the NLP: det((z-a)^2 M + (z-a) C + K) has the roots lambda + a.
    M, C, K = threads.mck()
    a = 37.0
    shifted = characteristic_polynomial(M, C - 2 * a * M, K - a * C + a**2 * M)
    lam = np.sort_complex(np.linalg.eigvals(threads.state_matrix()))
    np.testing.assert_allclose(np.sort_complex(np.roots(shifted)), lam + a, rtol=1e-7)


def test_a_worst_case_the_scans_miss_is_found_by_the_certificate_and_joins_the_scenarios(monkeypatch):
    # A scan blind to kc < 3e6 N/m (as a sliver between grid lines would be) overstates the
    # margin; the certificate over the whole box finds the worse point near kc = 1.06e6, which
    # joins the scenarios, and the reported bracket holds the dense minimum of the design.
    import leadscrew.design.exchange as exchange_module
    from leadscrew.design.box import UncertaintyBox, margins, worst_case

    model = get_model("threads", Drive(m=1.0, c=4e-4, cc=100.0))

    def blind(model_, box, design, n):
        return worst_case(model_, UncertaintyBox.from_mapping({"kc": (3e6, 1e7, True)}, model_), design, n=n)

    monkeypatch.setattr(exchange_module, "worst_case", blind)
    res = optimize_damping(model, {"c": (0.0, 2e-3), "cc": (0.0, 300.0)}, {"kc": (1e5, 1e7, True)},
                           scan_points=9)
    cert = res.certificate
    kc = np.geomspace(1e5, 1e7, 20001)
    dense = margins(model, {**res.damping, "kc": kc})[0]
    assert cert.verdict == "certified"
    # margin_lower is proved, margin_upper attained at a point: a dense grid cannot go below either
    assert cert.margin_lower <= dense.min() and cert.margin_upper == pytest.approx(dense.min(), abs=1e-6)
    assert cert.worst_point["kc"] == pytest.approx(kc[np.argmin(dense)], rel=2e-2)
    assert res.margin > cert.margin_upper + 1.0  # the blind scan's margin is too good
    found = res.nlp.scenarios[:, 0]
    assert np.any(np.abs(np.log(found / cert.worst_point["kc"])) < 2e-2)  # the missed point is a scenario
    assert res.summary()["certified"]["margin_upper_per_s"] == pytest.approx(cert.margin_upper)
