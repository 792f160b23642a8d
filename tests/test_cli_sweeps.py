"""``leadscrew bifurcation`` and ``leadscrew amplitude-map``: stable JSON, SIGKILL/Ctrl-C and resume.

The sweeps use the real simulator on the Fig. 7.9 drive (m = 1, c = 4e-4, cc = 1e2) in
the unstable range of kc, shortened to 1 s runs (see test_bifurcation.py for why).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from leadscrew.cli import main

N = 48  # points: enough that a kill after the first stored ones lands mid-sweep (a point takes ~0.05 s)
SWEEP = ["bifurcation", "--model", "threads", "--set", "m=1", "--set", "c=4e-4", "--set", "cc=100",
         "--param", f"kc:3e5:5e5:{N}", "--t-end", "1.0", "--discard", "0.5", "--ic", "y1dot=-20"]
KEYS = {"param", "values", "poincare", "dominant_frequency_hz", "amplitude_rad", "failed"}


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "leadscrew", *args]


def _stored(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in (out / "points").glob("*.json")}


def _start_and_stop_after(out: Path, k: int, sig: int) -> tuple[int, str]:
    """Start the sweep, send ``sig`` once ``k`` points are stored; exit status and stderr."""
    proc = subprocess.Popen(_cli(*SWEEP, "--out", str(out), "--workers", "2", "--json", "--no-progress"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=_default_sigint)
    deadline = time.monotonic() + 120
    while len(_stored(out)) < k and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(sig)
    code = proc.wait(timeout=60)
    # the pool workers exit by themselves once their parent is gone (they hold stderr open)
    deadline = time.monotonic() + 20
    while _group_alive(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    orphans = _group_alive(proc.pid)
    if orphans:
        os.killpg(proc.pid, signal.SIGKILL)
    assert not orphans, "worker processes outlived their killed parent"
    return code, proc.stderr.read().decode()


def _default_sigint() -> None:
    # A shell without job control starts background jobs with SIGINT ignored, and Python then
    # keeps ignoring it; the child must get the default disposition, as in a terminal.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("full")
    done = subprocess.run(_cli(*SWEEP, "--out", str(out), "--workers", "2", "--json", "--no-progress"),
                          capture_output=True, text=True, timeout=300, check=True)
    return json.loads(done.stdout)


def test_json_is_the_stable_interface(uninterrupted):
    assert set(uninterrupted) == KEYS and uninterrupted["param"] == "kc"
    assert len(uninterrupted["values"]) == N and uninterrupted["values"][0] == 3e5
    assert len(uninterrupted["poincare"]) == N and all(len(p) > 10 for p in uninterrupted["poincare"])
    # 3e5 .. 5e5 lies in the unstable range of Fig. 7.9: a stick-slip cycle at 85 .. 110 Hz
    # (between the damped eigenfrequencies at 3e5 and above the upper one, 104 Hz, at 5e5)
    assert all(80 < f < 115 for f in uninterrupted["dominant_frequency_hz"])
    assert uninterrupted["failed"] == []


def test_sigkill_then_resume_computes_no_finished_point_again(tmp_path, uninterrupted):
    out = tmp_path / "killed"
    code, _ = _start_and_stop_after(out, 2, signal.SIGKILL)
    assert code == -signal.SIGKILL
    before = _stored(out)
    assert 2 <= len(before) < N          # killed mid-sweep, with points on disk
    first_run = {json.loads(b)["run_id"] for b in before.values()}
    assert len(first_run) == 1

    done = subprocess.run(_cli(*SWEEP, "--out", str(out), "--workers", "2", "--json", "--no-progress"),
                          capture_output=True, text=True, timeout=300, check=True)
    after = _stored(out)
    # the points stored before the kill are untouched (same bytes, same run id) ...
    assert all(after[name] == data for name, data in before.items())
    # ... and exactly the missing ones were computed by the second run
    new = [name for name, data in after.items() if json.loads(data)["run_id"] not in first_run]
    assert len(after) == N and sorted(new) == sorted(set(after) - set(before))
    # the result equals the uninterrupted run's exactly
    assert json.loads(done.stdout) == uninterrupted


def test_ctrl_c_stops_cleanly_and_keeps_what_finished(tmp_path, uninterrupted):
    out = tmp_path / "interrupted"
    code, err = _start_and_stop_after(out, 1, signal.SIGINT)
    stored = _stored(out)
    assert 1 <= len(stored) < N
    # exit status 130 and one line saying what is kept (the workers ignore SIGINT: one handler)
    assert code == 130
    assert f"interrupted: {len(stored)} of {N} points are stored in {out}" in err
    done = subprocess.run(_cli(*SWEEP, "--out", str(out), "--workers", "1", "--json", "--no-progress"),
                          capture_output=True, text=True, timeout=300, check=True)
    assert json.loads(done.stdout) == uninterrupted


def test_another_sweep_in_the_same_directory_exits_2(tmp_path, capsys):
    out = tmp_path / "one"
    args = ["bifurcation", "--set", "m=1", "--param", "kc:3e5:4e5:2", "--t-end", "0.3", "--discard", "0.1",
            "--out", str(out), "--workers", "1", "--no-progress"]
    assert main(args) == 0
    assert main([a if a != "0.3" else "0.4" for a in args]) == 2
    assert "holds a different sweep (differs in settings.t_end)" in capsys.readouterr().err
    assert main(["bifurcation", "--param", "kc:3e5:4e5", "--out", str(out)]) == 2
    assert "expects NAME:LO:HI:N[:log]" in capsys.readouterr().err


def test_amplitude_map_json_and_figures(tmp_path, capsys):
    fig, lines = tmp_path / "map.png", tmp_path / "lines.png"
    code = main(["amplitude-map", "--set", "m=5", "--set", "kc=2e7", "--x", "c:1e-5:1e-4:2:log",
                 "--y", "cc:1:10:2:log", "--t-end", "0.3", "--discard", "0.1", "--ic", "y1dot=-4",
                 "--ic", "y2dot=-4", "--out", str(tmp_path / "pts"), "--workers", "2", "--no-progress",
                 "-o", str(fig), "--row", "10", "--column", "1e-5", "--lines", str(lines), "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["x_param"] == "c" and data["y_values"] == pytest.approx([1.0, 10.0])
    assert len(data["mean_amplitude_rad"]) == 2 and len(data["mean_amplitude_rad"][0]) == 2
    assert fig.stat().st_size > 10_000 and lines.stat().st_size > 10_000
