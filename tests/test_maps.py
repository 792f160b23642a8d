"""Stability maps (leadscrew.maps): verdicts, abscissa, boundaries and mechanisms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from leadscrew import Drive, ParameterError, criteria, get_model
from leadscrew.maps import (
    KINEMATIC_CONSTRAINT,
    MODE_COUPLING,
    NEGATIVE_SQUARED_FREQUENCY,
    stability_map,
)
from leadscrew.polynomials import MARGINAL, STABLE, UNSTABLE

KC = ("kc", np.geomspace(1e5, 1e8, 120))
MU = ("mu", np.linspace(0.0, 0.3, 90))


def _pointwise_check(result, model, rng, samples=60):
    """Verdict and abscissa of random grid points against eigenvalues of the linearized model."""
    ny, nx = result.shape
    checked = 0
    for i, j in zip(rng.integers(0, ny, samples), rng.integers(0, nx, samples), strict=True):
        drive = model.drive.replace(**{result.x_name: result.x[j], result.y_name: result.y[i]})
        ev = get_model(model.name, drive).linearize().to_statespace().poles()
        alpha, size = ev.real.max(), np.abs(ev).max()
        assert result.abscissa[i, j] == pytest.approx(alpha, abs=1e-6 * size)
        if abs(alpha) > 1e-6 * size:  # away from the boundary
            assert result.verdict[i, j] == (UNSTABLE if alpha > 0 else STABLE)
            checked += 1
    assert checked > samples // 2


def test_threads_map_matches_pointwise_eigenvalues():
    # second method: python-control poles of each sampled design
    model = get_model("threads", Drive(m=5.0))
    result = stability_map(model, KC, MU)
    assert result.shape == (90, 120) and result.x_log and not result.y_log
    _pointwise_check(result, model, np.random.default_rng(0))


@pytest.mark.parametrize("name, y", [("supports", ("m1", np.geomspace(0.05, 2.0, 40))),
                                     ("3dof", ("k1", np.geomspace(1e5, 1e9, 40)))])
def test_other_models_match_pointwise_eigenvalues(name, y):
    x = ("mu", np.linspace(0.0, 0.5, 50)) if name == "supports" else ("kc", np.geomspace(1e5, 1e9, 50))
    model = get_model(name, Drive(m=5.0, c=3e-4))
    _pointwise_check(stability_map(model, x, y), model, np.random.default_rng(1), samples=40)


def test_undamped_boundary_is_the_flutter_boundary():
    # closed form (7.25): along each row the unstable run is flutter_kc(mu) to one grid step
    d = Drive(m=5.0, c=0.0, cc=0.0)
    result = stability_map(get_model("threads", d), ("kc", np.geomspace(1e5, 1e8, 600)), MU)
    step = result.x[1] / result.x[0]
    assert np.all(result.verdict[~result.unstable] == MARGINAL)  # undamped: never asymptotically stable
    for mu in (0.12, 0.2, 0.28):
        lo, hi = criteria.flutter_kc(d.replace(mu=float(result.y[np.argmin(np.abs(result.y - mu))])))
        (run,) = result.unstable_runs(mu)
        assert lo <= run[0] <= lo * step and hi / step <= run[1] <= hi
    # Fig. 7.1 / physics.rst, checks: the boundary touches mu = tan(lam), nothing unstable below it
    assert not result.unstable[result.y < float(d.tan_lam)].any()
    assert np.all(result.has_mechanism(MODE_COUPLING) == result.unstable)


def test_negative_squared_frequency_line_at_m15():
    # physics.rst, checks: for m = 15 the (7.21) condition a2 > 0 appears beyond G0 = 0 (mu = 0.1784) as
    # kc grows; pointwise it equals criteria.undamped_threads(...).divergence_like
    d = Drive(m=15.0, c=0.0, cc=0.0)
    mu_g0 = brentq(lambda mu: float(d.replace(mu=mu).G0), 0.0, 0.3)
    assert mu_g0 == pytest.approx(0.1784, abs=5e-5)
    mu = ("mu", np.linspace(0.17, 0.19, 201))
    result = stability_map(get_model("threads", d), ("kc", np.geomspace(1e9, 1e12, 4)), mu)
    flag = result.has_mechanism(NEGATIVE_SQUARED_FREQUENCY)
    X, Y = np.meshgrid(result.x, result.y)
    expected = criteria.undamped_threads(d.replace(kc=X, mu=Y)).divergence_like
    assert np.array_equal(flag, expected & result.unstable)
    first = result.y[np.flatnonzero(flag[:, -1])[0]]  # kc = 1e12: a2 > 0 <=> G0 < O(k mbar / kbar)
    assert first == pytest.approx(mu_g0, abs=1e-4)


def test_kinematic_constraint_of_support_model():
    # closed form (7.48): D1 = I (m + m1) - m m1 xi0 rm^2 tan(lam) <= 0 flags the kinematic constraint
    d = Drive(m=5.0)
    result = stability_map(get_model("supports", d), ("mu", np.linspace(0.0, 9.0, 60)),
                           ("m1", np.geomspace(0.05, 5.0, 50)))
    X, Y = np.meshgrid(result.x, result.y)
    D1 = criteria.routh_hurwitz_supports(d.replace(mu=X, m1=Y)).D1
    kin = result.has_mechanism(KINEMATIC_CONSTRAINT)
    assert kin.any() and np.array_equal(kin, D1 <= 0)
    assert np.all(result.unstable[D1 < 0])


def test_export_and_plot(tmp_path):
    result = stability_map("threads", KC, MU)
    path = result.save(tmp_path / "map.npz")
    with np.load(path) as f:
        assert f["verdict"].shape == (90, 120) and f["abscissa"].shape == (90, 120)
        assert np.array_equal(f["x"], KC[1]) and str(f["y_name"]) == "mu" and str(f["x_unit"]) == "N/m"
    ds = result.to_xarray()
    assert ds["verdict"].dims == ("mu", "kc") and ds["abscissa"].attrs["units"] == "1/s"
    h = result.plot()
    assert h.axes.flat[0].get_xscale() == "log"
    h.savefig(tmp_path / "map.png")
    assert (tmp_path / "map.png").stat().st_size > 1000


@pytest.mark.parametrize("x, y, name", [
    (("kc", [1.0, 2.0]), ("kc", [1.0, 2.0]), "y"),
    (("kc", [2.0, 1.0]), MU, "x"),
    (("k1", [1e6, 1e7]), MU, "k1"),
    (("kcc", [1e6, 1e7]), MU, "kcc"),
    (KC, ("mu", [0.1, 20.0]), "mu"),
])
def test_bad_axes_are_refused(x, y, name):
    with pytest.raises(ParameterError) as exc:
        stability_map("threads", x, y)
    assert exc.value.name == name


def test_undamped_3dof_mechanism_follows_the_squared_frequencies():
    # closed form: undamped, the roots are s = +-sqrt(w) with w the roots of the cubic in
    # s^2; a complex w is a merged pair (mode coupling), Re w >= 0 means |Re s| >= |Im s|
    # (the (7.21)-type condition: a squared frequency -w with negative real part)
    model = get_model("3dof", Drive(m=5.0, c=0.0, cc=0.0, c1=0.0))
    result = stability_map(model, ("kc", np.geomspace(1e5, 1e9, 60)), ("mu", np.linspace(0.0, 0.5, 40)))
    grid = model.drive.replace(kc=result.x[None, :], mu=result.y[:, None])
    a = get_model("3dof", grid).characteristic_polynomial()
    assert set(np.unique(result.mechanism[result.unstable])) == {1, 2, 3}  # each flag, and both
    for i, j in zip(*np.nonzero(result.unstable), strict=True):
        w = np.roots(a[i, j, ::2])
        size = np.abs(w).max()
        unstable_w = w[(np.abs(w.imag) > 1e-9 * size) | (w.real > 0)]
        coupling = bool(np.any(np.abs(unstable_w.imag) > 1e-6 * size))
        negative = bool(np.any(unstable_w.real >= 0))
        assert bool(result.mechanism[i, j] & MODE_COUPLING) == coupling
        assert bool(result.mechanism[i, j] & NEGATIVE_SQUARED_FREQUENCY) == negative
