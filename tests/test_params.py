"""The Drive parameter object: defaults, derived quantities, validation, files."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

from leadscrew import DEFAULTS, Drive, ParameterError
from strategies import drives


def test_defaults_are_table_7_1():
    # Table 7.1 of the chapter
    d = Drive()
    table = {"rm": 5.18e-3, "lam_deg": 5.57, "I": 3.12e-6, "k": 1.0, "c": 20e-5, "T0": 0.0,
             "R": 100.0, "mu": 0.218, "Omega": 40.0, "F0": 0.0}
    for name, value in table.items():
        assert getattr(d, name) == value


def test_derived_quantities_closed_form():
    d = Drive()
    lam = np.radians(5.57)
    # self-locking: 0.218 > tan(5.57 deg) = 0.0975 (chapter, Sect. 7.2.2)
    assert d.self_locking and np.isclose(d.tan_lam, 0.0975, atol=5e-5)
    assert d.s == 1.0
    # (7.3) and the shorthands of physics.rst, drive
    assert np.isclose(d.xi0, (0.218 - np.tan(lam)) / (1 + 0.218 * np.tan(lam)), rtol=1e-15)
    assert np.isclose(d.xi0, d.r10 / d.r20, rtol=1e-14)
    assert np.isclose(d.kbar_c, 5.18e-3**2 * np.sin(lam) ** 2 * 2e7, rtol=1e-15)
    assert np.isclose(d.mbar, 5.18e-3**2 * np.tan(lam) ** 2 * 5.0, rtol=1e-15)
    # steady sliding (7.2): u10 = (-c Omega - rm xi0 R) / k with T0 = F0 = 0
    assert np.isclose(d.u10, -20e-5 * 40 - 5.18e-3 * d.xi0 * 100.0, rtol=1e-14)
    assert np.isclose(d.N0 * d.r20, 100.0, rtol=1e-15)
    assert np.isclose(d.u20, 100.0 / 1e8, rtol=1e-15)


def test_g0_vanishes_at_mu_0_1784_for_m_15():
    # physics.rst, checks / Fig. 7.3: m = 15 gives G0 = 0 at mu ~ 0.178 (reconstruction 0.1784)
    from scipy.optimize import brentq

    mu0 = brentq(lambda mu: Drive(m=15.0, mu=mu).G0, 0.1, 0.3, xtol=1e-12)
    assert round(mu0, 4) == 0.1784


def test_replace_and_equality():
    d = Drive().replace(kc=1e6, m=15.0)
    assert d.kc == 1e6 and d.m == 15.0 and d.mu == DEFAULTS["mu"]
    assert d == Drive(kc=1e6, m=15.0)
    assert d != Drive()


def test_batched_drive_broadcasts_and_indexes():
    kc = np.geomspace(1e4, 1e6, 5)
    mu = np.linspace(0.1, 0.3, 3)[:, None]
    d = Drive(kc=kc, mu=mu)
    assert d.shape == (3, 5)
    assert d.xi0.shape == (3, 1) and d.kbar_c.shape == (5,)
    one = d[1, 2]
    assert one.shape == () and one.kc == kc[2] and one.mu == mu[1, 0]


@pytest.mark.parametrize(
    ("changes", "name", "fragment"),
    [
        ({"m": 0.0}, "m", "positive"),
        ({"I": -1.0}, "I", "positive"),
        ({"kc": -5.0}, "kc", "positive"),
        ({"rm": 0.0}, "rm", "positive"),
        ({"c": -1e-5}, "c", "non-negative"),
        ({"lam_deg": 90.0}, "lam_deg", "(0, 90)"),
        ({"lam_deg": 0.0}, "lam_deg", "(0, 90)"),
        ({"mu": 10.3}, "mu", "cot(lam)"),
        ({"R": 0.0}, "R", "undefined"),
        ({"Omega": 0.0}, "Omega", "undefined"),
        ({"kc": float("nan")}, "kc", "finite"),
        ({"k1": float("inf")}, "k1", "finite"),
        ({"F0": 150.0}, "F0", "|R|"),
    ],
)
def test_validation_names_parameter_and_rule(changes, name, fragment):
    with pytest.raises(ParameterError) as info:
        Drive(**changes)
    assert info.value.name == name
    assert fragment in str(info.value)


def test_unknown_name_suggests_closest():
    with pytest.raises(ParameterError, match="did you mean 'kc'"):
        Drive().replace(kcc=1.0)
    with pytest.raises(ParameterError, match="did you mean 'lam_deg'"):
        Drive(lam=5.0)


def test_batched_validation_rejects_any_bad_element():
    with pytest.raises(ParameterError, match="mu"):
        Drive(mu=np.array([0.2, 11.0]))


def test_toml_round_trip_exact(tmp_path):
    d = Drive(kc=1.2345678901234567e5, mu=0.1 + 0.2, cc=1e-3 / 3)
    path = tmp_path / "drive.toml"
    d.save(path)
    assert Drive.load(path) == d
    assert "[N/m]" in path.read_text()


def test_toml_partial_file_and_errors(tmp_path):
    path = tmp_path / "part.toml"
    path.write_text("m = 15.0\nkc = 1e6\n")
    d = Drive.load(path)
    assert d.m == 15.0 and d.kc == 1e6 and d.mu == DEFAULTS["mu"]
    path.write_text("[drive]\nmuu = 0.2\n")
    with pytest.raises(ParameterError, match="did you mean 'mu'"):
        Drive.load(path)
    path.write_text("m = = 1")
    with pytest.raises(ParameterError, match="not valid TOML"):
        Drive.load(path)
    with pytest.raises(ParameterError, match="does not exist"):
        Drive.load(tmp_path / "missing.toml")


@settings(max_examples=50, deadline=None)
@given(drives())
def test_toml_round_trip_random(tmp_path_factory, d):
    path = tmp_path_factory.mktemp("toml") / "d.toml"
    d.save(path)
    assert Drive.load(path) == d


def test_given_rebuilds_a_drive_whose_breakaway_coefficient_follows_mu():
    # mu_s follows mu unless given; a drive rebuilt from given() (sweep specs, certificates)
    # must keep following it, or a sweep over mu above the default would break mu_s >= mu
    d = Drive(mu=0.25)
    assert "mu_s" not in d.given() and d.mu_s == 0.25
    rebuilt = Drive(**d.given())
    assert rebuilt == d and rebuilt.replace(mu=0.3).mu_s == 0.3
    pinned = Drive(mu=0.2, mu_s=0.26)
    assert Drive(**pinned.given()).replace(mu=0.25).mu_s == 0.26
