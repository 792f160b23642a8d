"""The sweep engine: store, resume, failures, interrupts, and equal results on every executor.

The simulator is not the subject here, so the points run a cheap closed-form function
(``_square``); the real simulator is swept in test_bifurcation.py and test_cli_sweeps.py.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import platform
import signal
import subprocess
import sys
import time

import pytest

from leadscrew import ParameterError
from leadscrew.sweeps.executors import LocalExecutor, SerialExecutor, get_executor, run_sweep
from leadscrew.sweeps.store import SweepStore, point_key

SPEC = {"kind": "test", "fixed": {"a": 1.5}, "axis": [0.0, 1.0, 2.0]}


def _square(inputs: dict) -> dict:
    """x^2 + a, failing (ValueError) for negative x and for x = 13."""
    x = inputs["x"]
    if x < 0 or x == 13:
        raise ValueError(f"x must be non-negative, got {x}")
    return {"y": x * x + inputs["a"], "pid": os.getpid()}


def _lenient(inputs: dict) -> dict:
    """x^2 + a for every x."""
    return {"y": inputs["x"] ** 2 + inputs["a"], "pid": os.getpid()}


def _hangs_at_five(inputs: dict) -> dict:
    if inputs["x"] == 5:
        time.sleep(60)
    return _square(inputs)


def _interrupt_at_three(inputs: dict) -> dict:
    if inputs["x"] == 3:
        raise KeyboardInterrupt
    return _square(inputs)


def _points(xs):
    return [{"x": float(x), "a": 1.5} for x in xs]


def test_point_key_is_order_independent_and_input_sensitive():
    # canonical JSON: the same inputs in another order hash equal; a change of one ulp gives another key
    assert point_key({"x": 1.0, "a": 2.0}) == point_key({"a": 2.0, "x": 1.0})
    assert point_key({"x": 1.0}) != point_key({"x": 1.0 + 2**-52})
    assert len(point_key({"x": 1.0})) == 64


def test_store_round_trip_and_no_temporary_files(tmp_path):
    store = SweepStore(tmp_path, SPEC)
    rec = store.put({"x": 2.0}, result={"y": [1.0, math.pi]}, wall_s=0.25)
    back = store.get({"x": 2.0})
    assert back == rec and back.result == {"y": [1.0, math.pi]} and back.ok
    assert store.get({"x": 3.0}) is None
    assert [p.name for p in tmp_path.rglob(".*.tmp")] == []   # temp files renamed into place
    err = store.put({"x": -1.0}, error="ValueError: negative")
    assert not err.ok and store.records()[err.key].error == "ValueError: negative"


def test_store_refuses_a_different_sweep_and_names_the_difference(tmp_path):
    SweepStore(tmp_path, SPEC)
    SweepStore(tmp_path, dict(SPEC))  # the same sweep reopens
    with pytest.raises(ParameterError, match=r"different sweep \(differs in fixed\.a\)"):
        SweepStore(tmp_path, {**SPEC, "fixed": {"a": 2.0}})
    with pytest.raises(ParameterError, match="holds no sweep"):
        SweepStore.read_spec(tmp_path / "nothing")


def test_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path):
    xs = [0, 1, -2, 3, 13, 4]
    recs = run_sweep(_square, _points(xs), SweepStore(tmp_path, SPEC), workers=1, progress=False)
    # closed form x^2 + 1.5 for the good points; the two bad ones carry their message
    assert [r.result["y"] if r.ok else None for r in recs] == [1.5, 2.5, None, 10.5, None, 17.5]
    assert recs[2].error == "ValueError: x must be non-negative, got -2.0"
    assert recs[4].error == "ValueError: x must be non-negative, got 13.0"


def test_resume_computes_only_missing_points(tmp_path):
    first = run_sweep(_square, _points(range(3)), SweepStore(tmp_path, SPEC), workers=1, progress=False)
    before = {p.name: p.read_bytes() for p in (tmp_path / "points").iterdir()}
    store = SweepStore(tmp_path, SPEC)
    recs = run_sweep(_square, _points(range(7)), store, workers=1, progress=False)
    # the three stored points keep the first run's id and bytes; exactly four were computed now
    assert [r.run_id for r in recs[:3]] == [first[0].run_id] * 3
    assert sum(r.run_id == store.run_id for r in recs) == 4
    assert all((tmp_path / "points" / name).read_bytes() == data for name, data in before.items())
    assert [r.result["y"] for r in recs] == [x * x + 1.5 for x in range(7)]


def test_retry_failed_recomputes_only_the_failed_points(tmp_path):
    first = run_sweep(_square, _points([1, 13, 2]), SweepStore(tmp_path, SPEC), workers=1, progress=False)
    assert [r.ok for r in first] == [True, False, True]
    store = SweepStore(tmp_path, SPEC)
    plain = run_sweep(_lenient, _points([1, 13, 2]), store, workers=1, progress=False)
    assert not plain[1].ok  # without the option a stored failure stays
    again = run_sweep(_lenient, _points([1, 13, 2]), store, workers=1, retry_failed=True, progress=False)
    assert [r.result["y"] for r in again] == [2.5, 170.5, 5.5]
    assert [r.run_id == store.run_id for r in again] == [False, True, False]


@pytest.mark.parametrize("workers", [1, 2])
def test_a_hanging_point_times_out_and_the_sweep_goes_on(tmp_path, workers):
    t0 = time.perf_counter()
    recs = run_sweep(_hangs_at_five, _points([4, 5, 6]), SweepStore(tmp_path, SPEC), workers=workers,
                     timeout_s=0.5, progress=False)
    assert recs[1].timed_out
    assert recs[1].error.startswith("timeout: the point ran longer than the point timeout of 0.5 s")
    assert [recs[0].result["y"], recs[2].result["y"]] == [17.5, 37.5]
    assert time.perf_counter() - t0 < 20   # far below the 60 s the point would take
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)  # no alarm left behind in this process


def test_a_timeout_swallowed_once_comes_again():
    # the alarm's exception is lost where Python only prints it (a gc callback, a __del__): as if so,
    # this point catches the first one and sleeps on; the re-armed alarm ends it within REALARM_S
    from leadscrew.sweeps.executors import REALARM_S, PointTimeout, evaluate

    def swallows_the_first(inputs):
        try:
            time.sleep(10)
        except PointTimeout:
            pass
        time.sleep(10)
        return {}

    result, error, wall = evaluate(swallows_the_first, {}, 0.2)
    assert result is None and error.startswith("timeout: the point ran longer than the point timeout of 0.2")
    assert wall < 0.2 + 10 * REALARM_S  # not the 10 s of the second sleep
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


def test_interrupt_keeps_finished_points(tmp_path):
    store = SweepStore(tmp_path, SPEC)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(_interrupt_at_three, _points(range(6)), store, workers=1, progress=False)
    # points 0, 1, 2 finished before the interrupt at x = 3 and are on disk
    assert sorted(r.inputs["x"] for r in store.records().values()) == [0.0, 1.0, 2.0]
    recs = run_sweep(_square, _points(range(6)), SweepStore(tmp_path, SPEC), workers=1, progress=False)
    assert [r.result["y"] for r in recs] == [x * x + 1.5 for x in range(6)]


def test_local_pool_uses_other_processes_and_equals_serial(tmp_path):
    pts = _points([5, -1, 0, 2, 7, 13, 1, 3])
    serial = run_sweep(_square, pts, SweepStore(tmp_path / "s", SPEC), workers=1, progress=False)
    pooled = run_sweep(_square, pts, SweepStore(tmp_path / "p", SPEC), workers=2, progress=False)
    strip = [(r.key, r.result and r.result["y"], r.error) for r in serial]
    assert strip == [(r.key, r.result and r.result["y"], r.error) for r in pooled]
    assert {r.result["pid"] for r in pooled if r.ok} - {os.getpid()}  # computed in worker processes
    # the files on disk hold exactly these records
    on_disk = {k: json.loads((tmp_path / "p" / "points" / f"{k}.json").read_text())["error"]
               for k, _, _ in strip}
    assert on_disk == {k: e for k, _, e in strip}


def test_dask_local_cluster_equals_local(tmp_path):
    distributed = pytest.importorskip("distributed")
    pts = _points([4, 0, -3, 2, 9, 1])
    local = run_sweep(_square, pts, SweepStore(tmp_path / "l", SPEC), workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dask = run_sweep(_square, pts, SweepStore(tmp_path / "d", SPEC), scheduler=cluster.scheduler_address,
                         progress=False)
    assert [(r.key, r.result and r.result["y"], r.error) for r in local] == \
           [(r.key, r.result and r.result["y"], r.error) for r in dask]


def test_executor_choice_and_option_errors():
    assert isinstance(get_executor(workers=1), SerialExecutor)
    with get_executor(workers=2) as ex:
        assert isinstance(ex, LocalExecutor) and ex.workers == 2
    with pytest.raises(ParameterError, match="workers: must be a whole number of at least 1"):
        get_executor(workers=0)
    with pytest.raises(ParameterError, match="either workers"):
        get_executor(workers=2, scheduler="tcp://127.0.0.1:1")


def _worker_state(inputs: dict) -> dict:
    """Where a point runs: its process's parent and whether the simulator came preloaded."""
    from leadscrew.simulation import _guards

    return {"pid": os.getpid(), "ppid": os.getppid(), "warm": "leadscrew.sweeps._warm" in sys.modules,
            "chain_loaded": len(_guards.chain.signatures) > 0}


@pytest.mark.skipif("forkserver" not in multiprocessing.get_all_start_methods(), reason="no fork server")
def test_local_workers_are_forked_from_a_preloaded_fork_server(tmp_path):
    recs = run_sweep(_worker_state, _points([0, 1, 2, 3]), SweepStore(tmp_path, SPEC), workers=2,
                     progress=False)
    states = [r.result for r in recs]
    # not children of this process (a fork of a threaded parent would copy its CasADi state) ...
    assert all(s["ppid"] != os.getpid() and s["pid"] != os.getpid() for s in states)
    # ... but of the fork server, which had imported the point's modules and loaded the compiled
    # chain of the exact backend before forking (the point itself loads nothing)
    assert all(s["warm"] and s["chain_loaded"] for s in states)
    assert len({s["ppid"] for s in states}) == 1


def _refault_pages(inputs: dict) -> dict:
    """Minor page faults per round of 1, 4 and 16 MB arrays (each filled, then freed), after a first."""
    import resource

    import numpy as np

    def round_() -> None:
        for n in (2**17, 2**19, 2**21):
            np.ones(n).sum()

    round_()
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(4):
        round_()
    return {"faults": (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 4}


@pytest.mark.skipif("forkserver" not in multiprocessing.get_all_start_methods()
                    or platform.libc_ver()[0] != "glibc", reason="glibc malloc settings of the fork server")
def test_workers_reuse_the_memory_of_their_previous_point(tmp_path):
    # a worker makes the same large allocations point after point (trace and result arrays); with
    # glibc's defaults each is mapped anew and faulted in again (~320 faults a round here, fewer than
    # its 5376 pages where the kernel gives huge pages), with the fork server's MALLOC_ENV it comes
    # from the heap that the one before left (0 measured)
    rec, = run_sweep(_refault_pages, _points([0]), SweepStore(tmp_path, SPEC), workers=2, progress=False)
    assert rec.result["faults"] < 30, rec.result


def test_forked_workers_simulate_exactly_as_this_process(tmp_path):
    from leadscrew.sweeps._points import simulate_point

    settings = {"t_end": 0.3, "discard": 0.1, "ic": None, "friction": "book", "rtol": 1e-8, "atol": 1e-10}
    pts = [{"model": name, "drive": drive, "settings": {**settings, "options": {"backend": backend}}}
           for name, drive in (("threads", {"m": 1.0, "c": 4e-4, "cc": 1e2, "kc": 4e5}),
                               ("supports", {"m": 5.0, "k1": 1e7}), ("3dof", {"kc": 4e5}))
           for backend in ("exact", "idas")]
    here = [simulate_point(p) for p in pts]
    pooled = run_sweep(simulate_point, pts, SweepStore(tmp_path, SPEC), workers=2, progress=False)
    assert [r.error for r in pooled] == [None] * len(pts)
    assert [r.result for r in pooled] == json.loads(json.dumps(here))  # bit for bit (as stored)
    assert any(len(h["poincare"]) > 0 for h in here)


def test_workers_exit_when_the_alive_pipe_closes():
    # a worker sees the end of file of its parent's alive pipe when the parent's write end closes
    # (the parent's exit, SIGKILL included, closes it): here a forked child watches, the parent closes
    code = ("import multiprocessing as mp, os\n"
            "from leadscrew.sweeps.executors import _exit_with_parent\n"
            "r, w = mp.Pipe(duplex=False)\n"
            "if os.fork() == 0:\n"
            "    w.close(); _exit_with_parent(r); os._exit(0)\n"
            "r.close(); w.close(); pid, status = os.wait(); print(os.waitstatus_to_exitcode(status))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "1"  # ended by _exit_with_parent, not by falling through (0)


def test_a_worker_of_another_leadscrew_copy_refuses_to_start():
    from leadscrew.sweeps.executors import _init_worker

    with pytest.raises(RuntimeError, match="this worker's leadscrew is .* the sweep's is /elsewhere"):
        _init_worker(None, "/elsewhere/leadscrew/__init__.py")


@pytest.mark.skipif("forkserver" not in multiprocessing.get_all_start_methods(), reason="no fork server")
def test_the_fork_server_preloads_the_parents_leadscrew(tmp_path):
    # a parent that found leadscrew through a sys.path entry added at run time (not PYTHONPATH): the
    # fork server, a fresh interpreter, must preload that copy too (CPython < 3.12.8 ignores the
    # sys.path multiprocessing hands it, gh-117378), or the workers would run other code
    import leadscrew

    src = os.path.dirname(os.path.dirname(os.path.realpath(leadscrew.__file__)))
    code = (f"import sys; sys.path.insert(0, {src!r}); sys.path.insert(0, {os.path.dirname(__file__)!r})\n"
            "import os, leadscrew, test_executors as t\n"
            "from leadscrew.sweeps.store import SweepStore\n"
            "from leadscrew.sweeps.executors import run_sweep\n"
            "if __name__ == '__main__':\n"
            f"    store = SweepStore({str(tmp_path)!r}, t.SPEC)\n"
            "    recs = run_sweep(t._warm_file, t._points([0, 1]), store, workers=2, progress=False)\n"
            "    print([r.result['file'] for r in recs] == [os.path.realpath(t._warm_path())] * 2, "
            "[r.error for r in recs])\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env,
                          cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[0] == "True", done.stdout


def _warm_path() -> str:
    import leadscrew.sweeps

    return os.path.join(os.path.dirname(leadscrew.sweeps.__file__), "_warm.py")


def _warm_file(inputs: dict) -> dict:
    """The file of the fork server's preloaded module (imported before this worker existed)."""
    return {"file": os.path.realpath(sys.modules["leadscrew.sweeps._warm"].__file__)}
