"""The ``certify`` command: its stable JSON interface, the certificate file and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from leadscrew import Drive, get_model
from leadscrew.certify import check_certificate

DAMPED = ("--set", "c=0.05", "--set", "cc=5000")
BOX = ("--uncertain", "mu:0.1526:0.2834", "--uncertain", "kc:6.6667e6:6e7:log")


def test_certified_json_interface_and_certificate_file(cli, tmp_path):
    out_file, fig = tmp_path / "cert.json", tmp_path / "cert.png"
    code, out, err = cli("certify", *DAMPED, *BOX, "--json", "--out", str(out_file), "--plot", str(fig))
    assert code == 0, err
    data = json.loads(out)
    assert {"verdict", "alpha_per_s", "witness", "witness_spectral_abscissa_per_s", "undecided_fraction",
            "boxes", "wall_s"} <= set(data)
    assert data["verdict"] == "certified" and data["witness"] is None and data["alpha_per_s"] == 0.0
    assert data["undecided_fraction"] == 0.0 and data["boxes"] >= 1
    assert check_certificate(out_file).verdict == "certified"
    assert fig.stat().st_size > 10_000


def test_violated_prints_a_witness_and_exits_1(cli):
    code, out, err = cli("certify", *BOX, "--json")
    assert code == 1
    data = json.loads(out)
    assert data["verdict"] == "violated" and set(data["witness"]) == {"mu", "kc"}
    w = data["witness"]
    ev = np.linalg.eigvals(get_model("threads", Drive(**w)).state_matrix())
    assert ev.real.max() == pytest.approx(data["witness_spectral_abscissa_per_s"], rel=1e-9)
    assert data["witness_spectral_abscissa_per_s"] >= 0


def test_margin_json(cli):
    code, out, err = cli("certify", *DAMPED, *BOX, "--margin", "--json")
    assert code == 0, err
    data = json.loads(out)
    lower, upper = data["margin_lower_per_s"], data["margin_upper_per_s"]
    assert lower <= upper <= lower + 0.01 * upper  # the default tolerance, 1 % of the margin
    # the torsional mode k / c = 20 1/s, slowest at the box's corner of highest mu and kc
    assert data["margin_upper_per_s"] == pytest.approx(20.006, abs=1e-3)
    assert data["worst_point"] == pytest.approx({"mu": 0.2834, "kc": 6e7})
    assert data["alpha_per_s"] == data["margin_lower_per_s"]


def test_text_output_with_alpha(cli):
    code, out, err = cli("certify", *DAMPED, "--uncertain", "mu:0.1:0.2834", "--alpha", "20.01")
    assert code == 1
    assert "violated for alpha = 20.01 1/s" in out and "witness mu = " in out


@pytest.mark.parametrize("args, name", [
    (("--uncertain", "mu:0.3:0.2"), "--uncertain"),
    (("--uncertain", "kc:-1:5:log"), "--uncertain"),
    (("--uncertain", "m1:1:2"), "m1"),
    (("--uncertain", "mu:0.1:0.2", "--uncertain", "kc:1e6:1e7", "--uncertain", "cc:1:2",
      "--uncertain", "c:0:1"), "uncertain"),
    (("--uncertain", "mu:0.1:0.2", "--alpha", "-1"), "alpha"),
    (("--uncertain", "mu:0.1:0.2", "--max-boxes", "0"), "--max-boxes"),
    (("--uncertain", "mu:0.1:0.2", "--tol", "0.1"), "--tol"),
    (("--uncertain", "mu:0.1:0.2", "--margin", "--alpha", "3"), "--alpha"),
    (("--uncertain", "mu:0.1:0.2", "--uncertain", "mu:0.1:0.3"), "--uncertain"),
])
def test_bad_input_exits_2_with_one_line(cli, args, name):
    code, out, err = cli("certify", *args)
    assert code == 2
    assert err.count("\n") == 1 and name in err and "Traceback" not in err
