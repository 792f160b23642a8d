# ruff: noqa: E501  (the replay table keeps one case per line)
"""Replay of the input, file and store hardening audit (issue 12), so that it cannot regress.

Each case of :data:`CASES` is a command, the exit status it must end with and a
pattern its first line must match (stderr for exit 2, stdout otherwise). Invalid
input ends with exit 2 and exactly one line on stderr, never a traceback. Cases that
need a store, a second process or the Python API follow as their own tests.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from leadscrew import Drive, ParameterError, get_model
from leadscrew.sweeps.store import SweepStore, _exclusive_write

TINY = ["--t-end", "0.2", "--discard", "0.1", "--workers", "1", "--no-progress"]
BIF = ["bifurcation", "--set", "m=1", "--set", "c=4e-4", "--param", "kc:3e5:4e5:2", *TINY]


def _files(tmp: Path) -> None:
    """The design files and paths the cases refer to as {tmp}/..."""
    (tmp / "mixed.toml").write_text("kc = 1e5\n[drive]\nm = 3\n")
    (tmp / "table.toml").write_text("[foo]\nm = 3\n")
    (tmp / "good.toml").write_text("[drive]\nm = 3\nkc = 1e5\n")
    (tmp / "top.toml").write_text("m = 3\nkc = 1e5\n")
    (tmp / "date.toml").write_text("m = 2026-01-01\n")
    (tmp / "inline.toml").write_text("m = {a = 1}\n")
    (tmp / "array.toml").write_text("m = [1, 2]\n")
    (tmp / "unknown.toml").write_text("mass = 3\n")
    (tmp / "bool.toml").write_text("m = true\n")
    (tmp / "bad.toml").write_text("m = = 3\n")
    (tmp / "binary.toml").write_bytes(bytes(range(256)) * 4)
    (tmp / "deep.toml").write_text("m = " + "[" * 5000 + "]" * 5000 + "\n")
    (tmp / "big.toml").write_text("# " + "x" * (2 << 20) + "\n")
    (tmp / "a_dir.toml").mkdir()
    (tmp / "existing_dir.json").mkdir()
    (tmp / "dangling.json").symlink_to(tmp / "nowhere" / "x.json")
    (tmp / "a_file").write_text("not a directory\n")


# (item, command with {tmp}, exit status, pattern of the first line)
CASES = [
    # 1. design-file layouts
    (1, "info --json --design {tmp}/mixed.toml", 2, r"^leadscrew: error: kc: .*either at top level or in the \[drive\]"),
    (1, "info --json --design {tmp}/table.toml", 2, r"^leadscrew: error: foo: unknown table"),
    (1, "info --json --design {tmp}/unknown.toml", 2, r"^leadscrew: error: mass: unknown parameter"),
    (1, "info --json --design {tmp}/good.toml", 0, r"^\{"),
    (1, "info --json --design {tmp}/top.toml", 0, r"^\{"),
    # 2. tolerances bounded above
    (2, "simulate --json --t-end 1 --discard 0.5 --rtol 0.5", 2, r"^leadscrew: error: rtol: must lie in .* damp out"),
    (2, "simulate --json --t-end 1 --discard 0.5 --rtol 0.011", 2, r"^leadscrew: error: rtol:"),
    (2, "simulate --json --t-end 1 --discard 0.5 --atol 0.5", 2, r"^leadscrew: error: atol: must lie in"),
    (2, "simulate --json --t-end 1 --discard 0.5 --rtol 1e-20", 2, r"^leadscrew: error: rtol:"),
    # 5. invalid sweep settings: exit 2 before any store exists
    (5, "bifurcation --param kc:3e5:4e5:2 --out {tmp}/s1 --rtol -1 --no-progress", 2, r"^leadscrew: error: rtol:"),
    (5, "bifurcation --param kc:3e5:4e5:2 --out {tmp}/s1 --atol -1 --no-progress", 2, r"^leadscrew: error: atol:"),
    (5, "bifurcation --param kc:3e5:4e5:2 --out {tmp}/s1 --set T0=0.01 --no-progress", 2, r"^leadscrew: error: T0:"),
    (5, "bifurcation --param kc:3e5:4e5:2 --out {tmp}/s1 --ic y1=nan --no-progress", 2, r"^leadscrew: error: ic y1: must be finite"),
    (5, "bifurcation --param kc:3e5:4e5:2 --out {tmp}/s1 --point-timeout -1 --no-progress", 2, r"^leadscrew: error: timeout_s:"),
    (5, "bifurcation --param T0:0.1:0.2:2 --out {tmp}/s1 --no-progress", 2, r"^leadscrew: error: T0: must be 0"),
    (5, "amplitude-map --x kc:3e5:4e5:2 --y m:1:2:2 --out {tmp}/s1 --rtol -1 --no-progress", 2, r"^leadscrew: error: rtol:"),
    (5, "amplitude-map --x kc:3e5:4e5:2 --y m:1:2:2 --out {tmp}/s1 --atol -1 --no-progress", 2, r"^leadscrew: error: atol:"),
    (5, "amplitude-map --x kc:3e5:4e5:2 --y m:1:2:2 --out {tmp}/s1 --set F0=1 --no-progress", 2, r"^leadscrew: error: F0:"),
    (5, "amplitude-map --x kc:3e5:4e5:2 --y m:1:2:2 --out {tmp}/s1 --point-timeout 0 --no-progress", 2, r"^leadscrew: error: timeout_s:"),
    # 7. verdicts agree with the eigenvalues; overflowing parameters refused
    (7, "eig --set k=1e-15", 0, r"UNSTABLE"),
    (7, "eig --set kc=1e300", 2, r"^leadscrew: error: kc: magnitude must be at most"),
    (7, "eig --set c=1e300", 2, r"^leadscrew: error: c: magnitude"),
    (7, "eig --set c1=1e300 --model 3dof", 2, r"^leadscrew: error: c1: magnitude"),
    (7, "eig --set m1=1e300 --model 3dof", 2, r"^leadscrew: error: m1: magnitude"),
    # 8. output paths without a suffix
    (8, "loci --param kc --range 1e5 1e7 -n 5 -o /dev/full", 2, r"^leadscrew: error: -o: '/dev/full' has no suffix"),
    (8, "loci --param kc --range 1e5 1e7 -n 5 -o {tmp}/fig", 2, r"^leadscrew: error: -o: .* has no suffix"),
    (8, "loci --param kc --range 1e5 1e7 -n 5 -o {tmp}/fig.png --json", 0, r"^\{"),
    # 9. size limits
    (9, "loci --param kc --range 1e5 1e7 -n 1000000000", 2, r"^leadscrew: error: --range: an axis of kc: .* more than 25% of memory"),
    (9, "intervals --param kc --range 1e5 1e7 -n 1000000000", 2, r"^leadscrew: error: .*more than 25% of memory"),
    (9, "map --x kc:1e5:1e7:100000 --y m:1:10:100000", 2, r"^leadscrew: error: x, y: a 100000 x 100000 map"),
    (9, "map --x kc:1e5:1e7:1000000000 --y m:1:10:10", 2, r"^leadscrew: error: --x: .*memory"),
    (9, "bifurcation --param kc:1e5:1e6:1000000000 --out {tmp}/s9 --no-progress", 2, r"^leadscrew: error: .*memory"),
    (9, "amplitude-map --x kc:1e5:1e6:100000 --y m:1:2:100000 --out {tmp}/s9 --no-progress", 2,
     r"^leadscrew: error: axes: a sweep of 10000000000 simulations"),
    (9, "optimize --tune c:0:0.05 --uncertain kc:1e5:1e7:log --uncertain mu:0.15:0.3 --scan 1000000", 2,
     r"^leadscrew: error: --scan: .*memory"),
    # 10. regularized backend: memory guard and wall budget
    (10, "simulate --backend regularized --t-end 1e9 --discard 0", 2, r"^leadscrew: error: t_end: a regularized run"),
    (10, "simulate --json --backend regularized --t-end 300 --discard 0 --max-wall 0.5", 1, r"^\{"),
    # 11. design files that are not design files
    (11, "info --design {tmp}/a_dir.toml", 2, r"^leadscrew: error: design: .* is a directory"),
    (11, "info --design {tmp}/binary.toml", 2, r"^leadscrew: error: design: .* not a text"),
    (11, "info --design {tmp}/date.toml", 2, r"^leadscrew: error: m: must be a number in a design file, got a date"),
    (11, "info --design {tmp}/inline.toml", 2, r"^leadscrew: error: m: must be a number in a design file, got a table"),
    (11, "info --design {tmp}/bool.toml", 2, r"^leadscrew: error: m: must be a number"),
    (11, "info --design {tmp}/deep.toml", 2, r"^leadscrew: error: design: .* too deeply"),
    (11, "info --design {tmp}/bad.toml", 2, r"^leadscrew: error: design: .* not valid TOML"),
    (11, "info --design {tmp}/big.toml", 2, r"^leadscrew: error: design: .* larger than"),
    (11, "info --design {tmp}/missing.toml", 2, r"^leadscrew: error: design: .* does not exist"),
    # 12. output errors, checked before any work
    (12, "export -o {tmp}/nodir/x.json", 2, r"^leadscrew: error: -o: directory .* does not exist"),
    (12, "export -o /proc/x.json", 2, r"^leadscrew: error: -o: .* kernel file system"),
    (12, "export -o {tmp}/dangling.json", 2, r"^leadscrew: error: -o: .* dangling symbolic link"),
    (12, "export -o {tmp}/existing_dir.json", 2, r"^leadscrew: error: -o: .* existing directory"),
    (12, "export -o /dev/full.json", 2, r"^leadscrew: error: -o: .* kernel file system"),
    (12, "export -o {tmp}/x.txt", 2, r"^leadscrew: error: -o: unknown suffix '.txt'"),
    (12, "export -o {tmp}/x.json", 0, r"^wrote "),
    (12, "loci --param kc --range 1e5 1e7 -n 5 -o {tmp}/fig.xyz", 2, r"^leadscrew: error: -o: unknown suffix"),
    (12, "loci --param kc --range 1e5 1e7 -n 5 --data {tmp}/nodir/d.npz", 2, r"^leadscrew: error: --data: directory"),
    (12, "map --x kc:1e5:1e7:5 --y m:1:10:5 --data {tmp}/existing_dir.json", 2, r"^leadscrew: error: --data: unknown suffix"),
    (12, "simulate --save {tmp}/nodir/r.npz", 2, r"^leadscrew: error: --save: directory"),
    (12, "report --out {tmp}/a_file --no-simulation", 2, r"^leadscrew: error: --out: .* exists and is not a directory"),
    (12, "report --out /proc/rep --no-simulation", 2, r"^leadscrew: error: --out: .* kernel file system"),
    (12, "study fig7_01 --out {tmp}/a_file/sub", 2, r"^leadscrew: error: --out: .* is not a directory"),
    (12, "bifurcation --param kc:3e5:4e5:2 --out {tmp}/a_file --no-progress", 2, r"^leadscrew: error: --out: .* not a directory"),
    (12, "amplitude-map --x kc:3e5:4e5:2 --y m:1:2:2 --out {tmp}/s12 --lines {tmp}/l --no-progress", 2,
     r"^leadscrew: error: --lines: .* has no suffix"),
    # 14. extreme magnitudes: refused with the rule, or valid JSON
    (14, "info --set rm=1e300", 2, r"^leadscrew: error: rm: magnitude must be at most"),
    (14, "info --set rm=1e-300", 2, r"^leadscrew: error: rm: magnitude must be at least"),
    (14, "info --set lam_deg=1e-300", 2, r"^leadscrew: error: lam_deg: magnitude must be at least"),
    (14, "info --json --set k=1e300", 2, r"^leadscrew: error: k: magnitude"),
    (14, "info --json --set k=1e29", 0, r"^\{"),
    (14, "info --json --set kc=1e29 --model 3dof", 0, r"^\{"),
    (14, "info --json --set rm=1e-29", 0, r"^\{"),
    # 17. unclear or silently accepted input
    (17, "simulate --t-end 0", 2, r"^leadscrew: error: t_end: must be a positive"),
    (17, "simulate --t-end -1", 2, r"^leadscrew: error: t_end:"),
    (17, "simulate --t-end nan", 2, r"^leadscrew: error: t_end:"),
    (17, "simulate --rtol -1e-8", 2, r"^leadscrew: error: rtol:"),
    (17, "loci --param R --range -1e3 -1e2 -n 5 --json", 0, r"^\{"),
    (17, "intervals --param R --range -1e5 -1e1 -n 5 --log", 2, r"^leadscrew: error: --range: a log range"),
    (17, "info --design {tmp}/array.toml", 2, r"^leadscrew: error: m: must be a number in a design file, got an array"),
    (17, "info --design ''", 2, r"^leadscrew: error: design: needs a file name"),
    (17, "map --x kc:1e5:1e7:5 --y m:1:10:5 --workers 0", 2, r"^leadscrew: error: workers: must be a whole number"),
    (17, "amplitude-map --x kc:3e5:4e5:2 --y m:1:2:2 --out {tmp}/s17 --row nan --no-progress", 2,
     r"^leadscrew: error: --row: must be a finite number"),
    (17, "amplitude-map --x kc:3e5:4e5:2 --y m:1:2:2 --out {tmp}/s17 --column inf --no-progress", 2,
     r"^leadscrew: error: --column:"),
    (17, "amplitude-map --x kc:3e5:4e5:2 --y m:1:2:2 --out {tmp}/s17 --ic y1=inf --no-progress", 2,
     r"^leadscrew: error: ic y1: must be finite"),
    (17, "simulate --mu-s inf", 2, r"^leadscrew: error: mu_s: must be finite"),
    (17, "simulate --mu-s 0.1", 2, r"^leadscrew: error: mu_s: must be finite and >= mu"),
    (17, "simulate --ic y9=1", 2, r"^leadscrew: error: ic: unknown state 'y9' of the 'threads' model; (did you mean|valid names)"),
    (17, "simulate --discard 5", 2, r"^leadscrew: error: discard: must satisfy"),
]


def _argv(command: str, tmp: Path) -> list[str]:
    import shlex

    return shlex.split(command.replace("{tmp}", str(tmp)))


@pytest.mark.parametrize("item, command, status, pattern", CASES,
                         ids=[f"{c[0]}-{c[1][:60]}" for c in CASES])
def test_replay(cli, tmp_path, item, command, status, pattern):
    _files(tmp_path)
    argv = _argv(command, tmp_path)
    code, out, err = cli(*argv)
    assert code == status, (out, err)
    assert "Traceback" not in err
    if status == 2:
        lines = err.splitlines()
        assert len(lines) == 1, err
        assert re.search(pattern, lines[0]), lines[0]
        if "/s" in command:  # a refused sweep creates no store
            assert not any(p.name.startswith("s") and p.is_dir() for p in tmp_path.iterdir())
    else:
        first = out.splitlines()[0] if out else ""
        assert re.search(pattern, first), first
        if "--json" in command:
            json.loads(out)
        if "-o" in argv:  # the path printed or given is the path written, as given
            assert Path(argv[argv.index("-o") + 1]).is_file()


# ------------------------------------------------------------------ output errors while writing (12)
@pytest.mark.parametrize("err_no", [errno.ENOSPC, errno.EROFS, errno.EACCES])
def test_write_errors_end_as_one_line(cli, tmp_path, monkeypatch, err_no):
    from leadscrew.linear import LinearModel

    def full(self, path, **kw):
        raise OSError(err_no, os.strerror(err_no), str(path))

    monkeypatch.setattr(LinearModel, "save", full)
    code, _, err = cli("export", "-o", str(tmp_path / "x.mat"))
    assert code == 2 and len(err.splitlines()) == 1
    assert str(tmp_path / "x.mat") in err and os.strerror(err_no) in err


def test_figure_write_error_ends_as_one_line(cli, tmp_path, monkeypatch):
    import matplotlib.figure

    def full(self, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "f.png"))

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full)
    code, _, err = cli("loci", "--param", "kc", "--range", "1e5", "1e7", "-n", "5", "-o", str(tmp_path / "f.png"))
    assert code == 2 and err.count("\n") == 1 and "No space left on device" in err


# ------------------------------------------------------------------ the sweep store (3, 4, 6, 13, 18)
def _sweep(cli, out: Path, *extra: str) -> tuple[int, str, str]:
    return cli(*BIF, "--out", str(out), "--json", *extra)


def test_store_checks_records_and_recovers(cli, tmp_path):
    out = tmp_path / "s"
    code, first, err = _sweep(cli, out)
    assert code == 0, err
    a, b = sorted((out / "points").glob("*.json"))
    assert oct(a.stat().st_mode & 0o777) == oct(0o666 & ~_umask())  # not 0600
    # 3: a record copied over another is not that point's result: set aside, recomputed
    b.write_bytes(a.read_bytes())
    code, again, err = _sweep(cli, out)
    assert code == 0 and json.loads(again) == json.loads(first)
    assert f"point file {b} is not a valid record" in err and "copied" in err
    assert "reused 1 of 2 points" in err
    # 3: a hand-edited result fails its checksum
    rec = json.loads(a.read_text())
    rec["result"]["amplitude_rad"] = 1.0
    a.write_text(json.dumps(rec))
    code, again, err = _sweep(cli, out)
    assert code == 0 and json.loads(again) == json.loads(first) and "checksum" in err
    # 13: truncated, empty, binary and incomplete point files are named, set aside and recomputed
    for damage, why in [(lambda p: p.write_text(p.read_text()[:40]), "truncated"),
                        (lambda p: p.write_bytes(b""), "truncated, empty"),
                        (lambda p: p.write_bytes(bytes(range(256))), "not JSON"),
                        (lambda p: p.write_text('{"key": "x"}'), "incomplete")]:
        damage(a)
        code, again, err = _sweep(cli, out)
        assert code == 0 and json.loads(again) == json.loads(first), err
        assert str(a) in err and why in err
    assert len(list((out / "points").glob("*.corrupt"))) >= 1
    # 18: resume says how many points it reused, under --json and --no-progress too
    code, _, err = _sweep(cli, out)
    assert code == 0 and "reused 2 of 2 points" in err
    # 18: stale temporary files of a killed run are removed
    (out / "points" / ".x.json.abc.tmp").write_text("half")
    assert _sweep(cli, out)[0] == 0 and not list(out.rglob("*.tmp"))
    # 13: a truncated sweep.json is named, never a traceback
    manifest = out / "sweep.json"
    manifest.write_text(manifest.read_text()[:30])
    code, _, err = _sweep(cli, out)
    assert code == 2 and err.count("\n") == 1 and str(manifest) in err and "truncated or corrupt" in err


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_running_sweep_holds_its_directory(cli, tmp_path):
    # 4 and 18: a second sweep (identical or not) on a directory in use is refused with one line
    out = tmp_path / "busy"
    out.mkdir()
    fd = os.open(out / ".lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)  # as another process's running sweep holds it
    try:
        code, _, err = _sweep(cli, out)
    finally:
        os.close(fd)
    assert code == 2 and err.count("\n") == 1 and "in use by another sweep that is still running" in err
    assert not (out / "sweep.json").exists()
    assert _sweep(cli, out)[0] == 0  # once it is free


def test_the_manifest_is_created_exclusively(tmp_path):
    # 4: of two sweeps racing to create the manifest, one wins, the other compares
    path = tmp_path / "sweep.json"
    assert _exclusive_write(path, "first") and not _exclusive_write(path, "second")
    assert path.read_text() == "first" and not list(tmp_path.glob("*.tmp"))
    SweepStore(tmp_path / "a", {"kind": "x"}).close()
    with pytest.raises(ParameterError, match="holds a different sweep"):
        SweepStore(tmp_path / "a", {"kind": "y"})


def test_failed_points_make_the_sweep_exit_1_and_say_how_many(cli, tmp_path):
    # 5 and 6: timed-out points are stored as timeouts, counted, and the exit status says so (a 20 s run
    # takes ~50 ms on the exact backend: far beyond the 0.01 s timeout)
    code, out, err = cli(*BIF, "--t-end", "20", "--out", str(tmp_path / "t"), "--point-timeout", "0.01", "--json")
    assert code == 1
    assert "2 of 2 points failed (2 timed out)" in err
    failed = json.loads(out)["failed"]
    assert len(failed) == 2 and all(f["error"].startswith("timeout:") for f in failed)
    records = [json.loads(p.read_text()) for p in (tmp_path / "t" / "points").glob("*.json")]
    assert all(r["error"].startswith("timeout") for r in records)


def test_the_point_timeout_reaches_the_simulator():
    from leadscrew.sweeps import executors

    seen = {}

    def point(inputs):
        seen["left"] = executors.remaining_time()
        return {}

    executors.evaluate(point, {}, 5.0)
    assert 0 < seen["left"] <= 5.0 and executors.remaining_time() is None


# ------------------------------------------------------------------ extreme values (14)
@pytest.mark.parametrize("assignment", ["k=1e29", "c=1e29", "m=1e29", "I=1e29", "kc=1e29", "cc=1e29",
                                        "rm=1e-29", "lam_deg=1e-29", "k=1e-29"])
def test_extreme_valid_values_leak_no_warning(cli, assignment):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        code, out, err = cli("info", "--json", "--model", "3dof", "--set", assignment)
    assert code == 0, err
    data = json.loads(out)
    assert data["verdict"] in ("stable", "marginal", "unstable", "undetermined")


def test_verdict_never_contradicts_the_table():
    from leadscrew.linear import reconcile_verdict

    assert reconcile_verdict("marginal", np.array([26 + 1e3j, -5 + 1e4j])) == "unstable"
    assert reconcile_verdict("stable", np.array([26 + 1e3j, -5 + 1e4j])) == "undetermined"
    assert reconcile_verdict("marginal", np.array([np.nan + 0j])) == "undetermined"
    assert reconcile_verdict(None, np.array([-1 + 0j])) == "undetermined"
    assert reconcile_verdict("marginal", np.array([1e-12 + 1e3j])) == "marginal"


# ------------------------------------------------------------------ no writable home (15)
def test_no_writable_home_falls_back_to_a_temporary_cache(tmp_path, monkeypatch):
    from numba.core import config

    from leadscrew import _cache

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(config, "CACHE_DIR", config.CACHE_DIR)  # restored after the test
    tmp = _cache.setup_numba_cache([Path("/dev/null/cache")])
    assert tmp and os.environ["NUMBA_CACHE_DIR"] == tmp == config.CACHE_DIR and Path(tmp).is_dir()
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    env = {k: v for k, v in os.environ.items() if k not in ("XDG_CACHE_HOME", "NUMBA_CACHE_DIR")}
    env["HOME"] = "/dev/null"  # not a directory: nothing can be written under it
    env["LEADSCREW_CACHE_DIR"] = "/dev/null/leadscrew"
    done = subprocess.run([sys.executable, "-m", "leadscrew", "info", "--json"], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    json.loads(done.stdout)
    assert "Traceback" not in done.stderr


# ------------------------------------------------------------------ the Python API (16)
@pytest.mark.parametrize("value", [[], 1 + 2j, [1j, 2.0], {"a": 1}, 10**400, [[1.0, 2.0], [3.0]], "2e7",
                                   None, True, [True, False], np.array([], dtype=float)])
def test_drive_refuses_what_is_not_real_numbers(value):
    with pytest.raises(ParameterError, match="^kc: "):
        Drive(kc=value)


def test_api_refusals():
    with pytest.raises(ParameterError, match="^drive: must be a Drive"):
        get_model("threads", {"kc": 1e5})
    with pytest.raises(ParameterError, match="^model: "):
        get_model(["threads"])
    from leadscrew.simulation import simulate

    model = get_model("threads")
    for kwargs, name in [({"ic": {"y1": np.nan}}, "ic y1"), ({"rtol": 0.5}, "rtol"), ({"atol": -1.0}, "atol"),
                         ({"t_end": np.inf}, "t_end"), ({"mu_s": np.inf}, "mu_s"),
                         ({"max_wall_s": np.nan}, "max_wall_s")]:
        with pytest.raises(ParameterError, match=f"^{name}: "):
            simulate(model, **kwargs)
    with pytest.raises(ParameterError, match="^design: "):
        Drive.from_mapping([1, 2])


def test_api_memory_guard():
    from leadscrew import stability_map
    from leadscrew.loci import unstable_intervals

    with pytest.raises(ParameterError, match="memory"):
        unstable_intervals(get_model("threads"), "kc", 1e5, 1e7, n=10**10)
    with pytest.raises(ParameterError, match="memory"):
        stability_map(get_model("threads"), ("kc", np.geomspace(1e5, 1e7, 30000)),
                      ("m", np.linspace(1, 10, 30000)))
