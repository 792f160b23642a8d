"""The `info`, `eig` and `export` commands and the CLI's handling of bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from leadscrew import CompliantSupports, CompliantThreads, Drive, ThreeDOF


def test_eig_json_interface(cli):
    code, out, err = cli("eig", "--model", "3dof", "--set", "kc=1e6", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert set(data) == {"model", "friction", "parameters", "eigenvalues", "spectral_abscissa", "verdict",
                         "mechanism", "frequencies_hz", "damping_ratios"}
    assert data["model"] == "3dof" and data["parameters"]["kc"] == 1e6
    assert data["parameters"]["lam_deg"] == 5.57
    ev = ThreeDOF(Drive(kc=1e6)).linearize().eigenvalues
    np.testing.assert_allclose(np.array(data["eigenvalues"]) @ [1, 1j], ev, rtol=1e-12)
    assert data["verdict"] == ThreeDOF(Drive(kc=1e6)).linearize().analyze().verdict
    assert len(data["frequencies_hz"]) == len(data["damping_ratios"]) == 6


def test_eig_undamped_marginal(cli):
    # physics.rst, checks: m = 5, kc = 2e7 undamped, frequencies 147.9 and 195.0 Hz, marginal
    code, out, _ = cli("eig", "--set", "c=0", "--set", "cc=0", "--json")
    data = json.loads(out)
    assert data["verdict"] == "marginal"
    np.testing.assert_allclose(sorted(set(np.round(data["frequencies_hz"], 1))), [147.9, 195.0])


def test_info_text_and_json(cli):
    code, out, _ = cli("info", "--model", "threads", "--set", "m=15", "--set", "c=0",
                       "--set", "cc=0", "--json")
    data = json.loads(out)
    assert data["derived"]["self_locking"] is True
    assert data["criteria"]["undamped_flutter_kc"][0] == pytest.approx(9.66e5, rel=5e-4)
    code, out, _ = cli("info", "--model", "supports")
    verdict = CompliantSupports().linearize().analyze().verdict
    assert code == 0 and "self-locking" in out and f"is {verdict.upper()}" in out


def test_design_file(cli, tmp_path):
    path = tmp_path / "d.toml"
    Drive(m=1.0, kc=3e5, c=4e-4).save(path)
    code, out, _ = cli("eig", "--design", str(path), "--set", "cc=100", "--json")
    data = json.loads(out)
    # Fig. 7.9 drive inside its unstable range 2.18e5 .. 6.64e5 (physics.rst, checks)
    assert data["verdict"] == "unstable" and data["parameters"]["m"] == 1.0


@pytest.mark.parametrize("fmt", ["mat", "json"])
def test_export(cli, tmp_path, fmt):
    out_file = tmp_path / f"sys.{fmt}"
    code, out, err = cli("export", "--model", "threads", "--format", fmt, "-o", str(out_file))
    assert code == 0, err
    if fmt == "json":
        data = json.loads(out_file.read_text())
        np.testing.assert_array_equal(np.array(data["A"]), CompliantThreads().linearize().A)
        assert data["input_names"] == ["theta_i", "R", "T_d"]
    else:
        from scipy.io import loadmat

        np.testing.assert_array_equal(loadmat(out_file)["C"], CompliantThreads().linearize().C)


@pytest.mark.parametrize(
    ("setting", "name", "rule"),
    [
        ("m=0", "m", "positive"),
        ("I=-3e-6", "I", "positive"),
        ("kc=0", "kc", "positive"),
        ("k1=-1", "k1", "positive"),
        ("rm=0", "rm", "positive"),
        ("k=0", "k", "positive"),
        ("cc=-1", "cc", "non-negative"),
        ("c1=-1", "c1", "non-negative"),
        ("lam_deg=95", "lam_deg", "(0, 90)"),
        ("mu=11", "mu", "cot(lam)"),
        ("R=0", "R", "undefined"),
        ("Omega=0", "Omega", "undefined"),
        ("kc=nan", "kc", "finite"),
        ("m=inf", "m", "finite"),
        ("kcc=1", "kcc", "did you mean 'kc'"),
        ("kc=abc", "kc", "must be a number"),
        ("kc", "--set", "NAME=VALUE"),
    ],
)
def test_invalid_input_exit_2_one_line(cli, setting, name, rule):
    code, out, err = cli("eig", "--set", setting)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert name in lines[0] and rule in lines[0]
    assert "Traceback" not in err


def test_invalid_model_and_missing_design(cli, tmp_path):
    code, _, err = cli("eig", "--model", "4dof")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "4dof" in err
    code, _, err = cli("eig", "--design", str(tmp_path / "none.toml"))
    assert code == 2 and "does not exist" in err


def test_console_entry_point_no_traceback():
    # the installed script, as a user runs it
    exe = [sys.executable, "-m", "leadscrew"]
    bad = subprocess.run([*exe, "eig", "--set", "mu=20"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "mu" in bad.stderr
    good = subprocess.run([*exe, "eig", "--json"], capture_output=True, text=True)
    assert good.returncode == 0 and json.loads(good.stdout)["verdict"] == "unstable"


def test_closed_pipe_is_quiet():
    # `leadscrew info --json | head -1`: the reader is gone; no BrokenPipeError traceback.
    # The read end is closed before the child starts, so its first write fails for sure.
    read_end, write_end = os.pipe()
    os.close(read_end)
    proc = subprocess.run([sys.executable, "-m", "leadscrew", "info", "--model", "3dof", "--json"],
                          stdout=write_end, stderr=subprocess.PIPE)
    os.close(write_end)
    assert proc.returncode == 141
    assert proc.stderr == b""


_HEAVY = ("casadi", "numba", "scipy", "control", "matplotlib")


def _modules_after(code: str) -> set[str]:
    """Top-level packages a fresh interpreter has imported after running ``code``."""
    probe = f"import sys\n{code}\nprint(' '.join(sorted({{m.split('.')[0] for m in sys.modules}})))"
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return set(proc.stdout.split())


@pytest.mark.parametrize("argv", [["--help"], ["--version"], ["map", "--help"], ["simulate", "--help"]])
def test_help_imports_nothing_heavy(argv):
    # issue 17, item 9: the parser is built without CasADi, Numba, SciPy, python-control or Matplotlib
    code = f"from leadscrew.cli import main\ntry:\n    main({argv!r})\nexcept SystemExit:\n    pass"
    loaded = _modules_after(code)
    assert "leadscrew" in loaded
    assert not loaded & set(_HEAVY), sorted(loaded & set(_HEAVY))


def test_import_leadscrew_is_light_and_names_load_on_use():
    assert not _modules_after("import leadscrew") & set(_HEAVY)
    import leadscrew
    from leadscrew.models import get_model
    from leadscrew.params import Drive as ParamsDrive

    assert leadscrew.Drive is ParamsDrive and leadscrew.get_model is get_model
    assert set(leadscrew.__all__) >= {"Drive", "DEFAULTS", "UNITS", "MODELS", "ThreeDOF", "LinearModel"}


def test_version(cli):
    import leadscrew

    code, out, _ = cli("--version")
    assert code == 0 and out.strip() == f"leadscrew {leadscrew.__version__}" == "leadscrew 0.2.0"


def test_repeated_constants_agree():
    # the CLI repeats a few constants so that its parser imports no heavy module
    from leadscrew.certify import MAX_BOXES
    from leadscrew.cli import _common, certify, optimize
    from leadscrew.design import OBJECTIVES
    from leadscrew.models import FRICTION_LAWS, MODELS

    assert _common.MODEL_NAMES == tuple(MODELS) and _common.FRICTION_LAWS == FRICTION_LAWS
    assert optimize.OBJECTIVES == tuple(OBJECTIVES) and certify.MAX_BOXES == MAX_BOXES


def test_set_of_unused_parameter_is_refused(cli):
    code, out, err = cli("eig", "--model", "threads", "--set", "m1=2")
    lines = err.strip().splitlines()
    assert code == 2 and out == "" and len(lines) == 1
    assert lines[0].startswith("leadscrew: error: m1") and "threads" in lines[0]
    assert all(p in lines[0] for p in CompliantThreads.parameters)
    code, out, err = cli("eig", "--model", "supports", "--set", "m1=2", "--json")
    assert code == 0 and json.loads(out)["parameters"]["m1"] == 2.0


def test_design_file_of_unused_parameter_warns(cli, tmp_path):
    path = tmp_path / "d.toml"
    Drive(m1=2.0, kc=3e5).save(path)  # a file for every model: the thread model leaves m1 out
    code, out, err = cli("eig", "--model", "threads", "--design", str(path), "--json")
    assert code == 0 and json.loads(out)["parameters"]["kc"] == 3e5
    assert err.startswith("leadscrew: warning: the threads model does not use m1 ")
    Drive(kc=3e5).save(path)  # the defaults of the other models' parameters: nothing to say
    code, _, err = cli("eig", "--model", "threads", "--design", str(path))
    assert code == 0 and err == ""


@pytest.mark.parametrize("command", ["info", "eig"])
def test_linear_commands_do_not_load_casadi(command):
    code = ("import contextlib, io\nfrom leadscrew.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            f"    assert main([{command!r}, '--model', '3dof']) == 0")
    loaded = _modules_after(code)
    assert "numpy" in loaded and not loaded & {"casadi", "matplotlib"}


def test_info_derived_quantities_have_units(cli):
    from leadscrew.params import DERIVED

    code, out, _ = cli("info", "--model", "3dof")
    derived = out.split("Derived:\n")[1].split("\n3-DOF")[0].splitlines()
    assert code == 0 and len(derived) == len(DERIVED) + 1  # and the self-locking line
    for name, (unit, _) in DERIVED.items():
        line = next(ln for ln in derived if ln.split()[0] == name)
        assert f"[{unit}]" in line, line
    assert "  xi0      = " in out and "[-]  (mu_ss s - tan lam)" in out and "zeta [-]" in out
    code, out, _ = cli("info", "--json")
    assert json.loads(out)["derived_units"]["N0"] == "N"
    code, out, _ = cli("locus", "--param", "mu")
    assert code == 0 and "(nominal 0.218 [-])" in out and " [-] at " in out


def _help_texts(parser, path=("leadscrew",)):
    """(where, text) of every description and help text of ``parser`` and its subcommands."""
    import argparse

    yield path, parser.format_help()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _help_texts(sub, (*path, name))


def test_help_has_no_rest_markup():
    import re

    from leadscrew.cli import build_parser

    markup = re.compile(r"`|:(func|math|data|class|meth|ref|mod|attr|doc):|\.\. \w+::")
    texts = list(_help_texts(build_parser()))
    assert len(texts) > 15
    for where, text in texts:
        assert not markup.search(text), (where, markup.search(text).group())


@pytest.mark.parametrize("backend", ["exact", "regularized"])
def test_simulate_reports_progress(cli, monkeypatch, backend):
    # issue 17, item 9: how far a long run has come, on stderr, unless --json or --no-progress
    from leadscrew.cli import simulate as cli_simulate

    monkeypatch.setattr(cli_simulate, "PROGRESS_INTERVAL_S", {"terminal": 0.0, "file": 0.0})
    argv = ("simulate", "--t-end", "0.1", "--discard", "0", "--backend", backend)
    code, out, err = cli(*argv)
    lines = err.splitlines()
    assert code == 0 and "dominant frequency" in out and len(lines) >= 2
    assert all(ln.startswith("leadscrew simulate: t = ") and " of 0.1 s (" in ln for ln in lines)
    assert "(100 %)" in lines[-1]
    times = [float(ln.split("t = ")[1].split()[0]) for ln in lines]
    assert times == sorted(times)
    for quiet in ("--json", "--no-progress"):
        code, _, err = cli(*argv, quiet)
        assert code == 0 and err == ""
