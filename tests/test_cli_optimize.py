"""The ``optimize`` command: its stable JSON interface, infeasible requirements and bad input."""

from __future__ import annotations

import json

import pytest

BASE = ("optimize", "--set", "m=5", "--tune", "c:0:0.05", "--tune", "cc:0:5000",
        "--uncertain", "mu:0.15:0.3", "--uncertain", "kc:1e5:1e7:log")




def test_max_margin_json_interface(cli, tmp_path):
    fig = tmp_path / "opt.png"
    code, out, err = cli(*BASE, "--objective", "max-margin", "--json", "-o", str(fig))
    assert code == 0, err
    data = json.loads(out)
    assert {"damping", "margin", "worst_case", "iterations", "wall_s"} <= set(data)
    assert set(data["damping"]) == {"c", "cc"} and set(data["worst_case"]) == {"mu", "kc"}
    # same problem as tests/test_damping.py: alpha = 56.70 1/s, verified = claimed within 1%
    assert data["margin"] == pytest.approx(56.70, rel=2e-3)
    assert data["margin"] == pytest.approx(data["claimed_margin"], rel=0.01)
    assert data["iterations"] >= 1 and data["wall_s"] > 0
    assert fig.stat().st_size > 10_000


def test_min_damping_text_output(cli):
    code, out, err = cli(*BASE, "--objective", "min-damping", "--min-margin", "30")
    assert code == 0, err
    assert "converged" in out and "verified worst-case margin alpha = 30" in out


def test_infeasible_min_margin_is_reported(cli):
    code, out, err = cli(*BASE, "--objective", "min-damping", "--min-margin", "100", "--json")
    assert code == 1
    data = json.loads(out)
    assert data["status"] == "infeasible" and data["success"] is False
    assert data["margin"] == pytest.approx(56.70, rel=0.01)  # the best margin reachable
    assert "infeasible" in err and "100" in err


# The design report's default box for the support model (report.default_uncertainty): mu
# within +-30 % of 0.218, k1 within a factor 3 of 1e8; default tuned bounds.
SUPPORTS = ("optimize", "--model", "supports", "--tune", "c:0:0.05", "--tune", "c1:0:5000",
            "--uncertain", "mu:0.1526:0.2834", "--uncertain", "k1:3.333333333e7:3e8:log")


def test_supports_default_box_is_reported_infeasible_and_better_than_nominal(cli):
    # The reported failure: c = 0.05, c1 = 5000 at -623 1/s, worse than the nominal -483 1/s.
    # Now: the best design (brute-force grid in tests/test_damping.py: -387.9 1/s), reported
    # as infeasible because no damping within the bounds gives a positive margin.
    code, out, err = cli(*SUPPORTS, "--json")
    assert code == 1
    data = json.loads(out)
    assert {"damping", "margin", "worst_case", "iterations", "wall_s"} <= set(data)
    assert data["status"] == "infeasible" and data["success"] is False
    assert data["margin"] == pytest.approx(-387.40, rel=2e-3)
    assert data["margin"] > data["nominal_margin"] == pytest.approx(-482.64, rel=1e-3)
    assert data["margin"] >= data["start_margin"]
    assert data["damping"]["c"] == pytest.approx(6.705e-4, rel=0.02)
    assert "mode coupling" in data["mechanism"]
    assert "infeasible" in err and "no damping within the bounds" in err


def test_kinematic_constraint_prints_null_margin(cli):
    # I = 1e-7 puts D1 <= 0 (7.38, 7.48) inside the box: no damping helps, growth unbounded.
    code, out, err = cli(*SUPPORTS, "--set", "I=1e-7", "--json")
    assert code == 1
    data = json.loads(out)
    assert data["status"] == "infeasible" and data["margin"] is None and data["iterations"] == 0
    assert "kinematic constraint" in data["mechanism"] and "kinematic constraint" in err


@pytest.mark.parametrize("extra, needle", [
    (("--tune", "c1:0:10"), "c1"),                            # threads model has no c1
    (("--uncertain", "k1:1e6:1e8"), "k1"),                    # parameter not in the model
    (("--uncertain", "R:200:100"), "LO < HI"),                # inverted box
    (("--uncertain", "R:100:100"), "LO < HI"),                # empty box
    (("--uncertain", "R:100"), "NAME:LO:HI"),                 # malformed
    (("--tune", "c:0:1:log"), "log"),                         # tuned range cannot be log
    (("--uncertain", "cc:10:100"), "both tuned and uncertain"),
    (("--objective", "min-damping"), "min_margin"),           # requirement missing
    (("--set", "mu=20"), "cot"),                              # invalid drive
])
def test_invalid_input_exits_2_with_one_line(cli, extra, needle):
    code, out, err = cli(*BASE, *extra)
    assert code == 2
    assert needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
