"""The `intervals`, `loci` (formerly `sweep`), `locus`, `nyquist` and `poles` commands."""

from __future__ import annotations

import json

import numpy as np
import pytest

FIG_7_9 = ["--set", "m=1", "--set", "c=4e-4", "--set", "cc=100"]




def test_intervals_json_is_the_stable_interface(cli):
    code, out, err = cli("intervals", "--model", "threads", "--param", "kc", "--range", "1e4", "1e6",
                         "--log", *FIG_7_9, "--json")
    assert code == 0, err
    data = json.loads(out)
    assert set(data) == {"param", "unstable"} and data["param"] == "kc"
    # physics.rst, checks: 2.18e5 .. 6.64e5 N/m
    assert np.allclose(data["unstable"], [[2.18e5, 6.64e5]], rtol=2e-3)


def test_intervals_reaching_the_range_end_end_there(cli):
    code, out, _ = cli("intervals", "--param", "kc", "--range", "1e4", "1e8", "--log",
                       "--set", "m=15", "--set", "c=0", "--set", "cc=0", "--json")
    (iv,) = json.loads(out)["unstable"]
    assert code == 0 and iv[1] == 1e8 and iv[0] == pytest.approx(9.66e5, rel=5e-4)  # Fig. 7.4


@pytest.mark.parametrize("argv", [
    ["intervals", "--param", "kc", "--range", "1e6", "1e4"],              # inverted range
    ["intervals", "--param", "kc", "--range", "0", "1e4", "--log"],       # log needs LO > 0
    ["intervals", "--param", "kcc", "--range", "1e4", "1e6"],             # unknown name
    ["intervals", "--model", "supports", "--param", "kc", "--range", "1e4", "1e6"],  # not in model
    ["intervals", "--param", "kc"],                                       # --range missing
    ["loci", "--param", "kc", "--range", "1e4", "1e6", "-n", "1"],
    ["locus", "--model", "supports", "--param", "mu"],                    # not rank-one affine
    ["nyquist", "--param", "T0"],
    ["poles", "--channel", "theta_i:y"],
    ["loci", "--param", "kc", "--range", "1e4", "1e6", "--data", "x.csv"],
])
def test_bad_input_exits_2_with_one_line(cli, argv):
    code, out, err = cli(*argv)
    assert code == 2
    assert err.startswith("leadscrew: error:") and len(err.strip().splitlines()) == 1


def test_loci_json_data_and_figure(cli, tmp_path):
    fig, data = tmp_path / "s.png", tmp_path / "s.npz"
    code, out, err = cli("loci", "--param", "kc", "--range", "1e4", "1e8", "--log", "-n", "120",
                         "--set", "mu=0.15", "--set", "cc=2e3", "--set", "c=4e-4", "--json",
                         "-o", str(fig), "--data", str(data))
    assert code == 0, err
    s = json.loads(out)
    assert s["unit"] == "N/m" and s["n"] == 120
    # Fig. 7.8: the lower mode is overdamped below about 1.96e5 N/m (chapter)
    assert s["coalescence"][0]["kind"] == "real axis"
    assert s["coalescence"][0]["value"] == pytest.approx(1.96e5, rel=3e-3)
    arrays = np.load(data)
    assert arrays["eigenvalues"].shape == (120, 4) and json.loads(str(arrays["units"]))["values"] == "N/m"
    assert fig.stat().st_size > 10_000


def test_locus_and_nyquist_json(cli, tmp_path):
    code, out, err = cli("nyquist", "--param", "kc", *FIG_7_9, "--set", "kc=4e5", "--json")
    assert code == 0, err
    s = json.loads(out)
    p = [c["p_star"] for c in s["crossings"] if c["boundary"]]
    assert np.allclose(p, [2.18e5, 6.64e5], rtol=2e-3)  # physics.rst, checks
    assert s["margins"]["stable"] is False
    code, out, err = cli("locus", "--param", "cc", *FIG_7_9, "--set", "kc=4e5", "--json",
                         "--data", str(tmp_path / "l.npz"))
    s = json.loads(out)
    assert code == 0 and s["unit"] == "N s/m" and s["margins"]["lower"] is None  # JSON null, not NaN
    assert np.load(tmp_path / "l.npz")["loci"].shape == (400, 4)


def test_poles_json(cli):
    code, out, err = cli("poles", "--model", "3dof", "--json")
    assert code == 0, err
    s = json.loads(out)
    assert len(s["poles"]) == 6 and s["channel"] == "theta_i:x"
    code, out, err = cli("poles", "--model", "3dof", "--param", "k1", "--range", "1e5", "1e9",
                         "--log", "-n", "60", "--json")
    assert code == 0 and len(json.loads(out)["boundaries"]) == 1


def test_sweep_is_the_deprecated_name_of_loci(cli):
    # the 0.1 command name still works for one release: same JSON, and a warning on stderr
    argv = ["--param", "kc", "--range", "1e4", "1e6", "--log", "-n", "60", *FIG_7_9, "--json"]
    code_new, out_new, err_new = cli("loci", *argv)
    code_old, out_old, err_old = cli("sweep", *argv)
    assert code_new == code_old == 0
    assert json.loads(out_old) == json.loads(out_new)
    assert err_new == "" and "deprecated" in err_old and "loci" in err_old
