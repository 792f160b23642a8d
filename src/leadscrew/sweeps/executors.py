"""Where the points of a sweep run: this process, a local process pool, or a Dask cluster.

:func:`run_sweep` is the one entry point. It looks every point up in a
:class:`~leadscrew.sweeps.store.SweepStore`, sends only the missing ones to an
:class:`Executor`, and writes each result to the store the moment it arrives, so
an interrupted sweep (Ctrl-C, SIGKILL, a lost node) resumes where it stopped.

Executors
---------
* :class:`SerialExecutor`: in this process (``workers=1``).
* :class:`LocalExecutor`: a process pool on this machine (default: all cores). Workers
  are forked from a fork server (``forkserver``; ``spawn`` where there is none), never
  from this process, so CasADi and thread state of the parent are not copied mid-use.
  The fork server is a fresh interpreter, started once per process (by the first pool
  or :func:`start_fork_server`), that imports what a sweep point needs and loads the
  simulator's compiled kernels (:data:`PRELOAD`) before it forks any worker, so a
  worker starts in milliseconds instead of paying the imports and the kernel loading
  itself. Workers ignore SIGINT, so Ctrl-C is handled once, by the parent, and exit by
  themselves when the parent dies (even by SIGKILL).
* :class:`DaskExecutor`: a ``distributed`` cluster (``scheduler=ADDRESS`` of a running
  scheduler, or a :class:`distributed.Client`).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from typing import Any

from ..errors import ParameterError
from .store import PointRecord, SweepStore

__all__ = ["PointTimeout", "remaining_time", "evaluate", "Executor", "SerialExecutor", "LocalExecutor",
           "DaskExecutor", "get_executor", "start_fork_server", "run_sweep"]

PointFunction = Callable[[dict], dict]


class PointTimeout(Exception):
    """A point ran longer than the sweep's ``timeout_s``."""


#: Interval [s] after which a point timeout's alarm comes again, should the first be swallowed
#: (raised inside a gc callback or a __del__, where Python only prints an exception).
REALARM_S = 0.05

#: ``deadline``: perf_counter() time by which the point running in this thread must end.
_LOCAL = threading.local()


def remaining_time() -> float | None:
    """Seconds left of the running point's timeout, or None without one.

    The point function passes it on as the simulator's wall-time budget, so the limit
    holds even where SIGALRM cannot interrupt (native solver code, Dask threads).
    """
    deadline = getattr(_LOCAL, "deadline", None)
    return None if deadline is None else deadline - time.perf_counter()


def timeout_message(timeout_s: float, wall_s: float) -> str:
    """The error stored for a timed-out point (it starts with ``timeout``)."""
    return (f"timeout: the point ran longer than the point timeout of {timeout_s:g} s "
            f"(stopped after {wall_s:.3g} s)")


@contextmanager
def _deadline(seconds: float | None) -> Iterator[None]:
    """Raise PointTimeout in this code after ``seconds`` (main thread of a POSIX process only)."""
    if not seconds or threading.current_thread() is not threading.main_thread() \
            or not hasattr(signal, "setitimer"):
        yield
        return

    active = True

    def on_alarm(signum: int, frame: Any) -> None:
        if not active:  # a late alarm, after the point's end
            return
        # the exception surfaces wherever Python runs next; in a gc callback or a __del__ it is only
        # printed ("Exception ignored in ..."): the alarm is re-armed, so that it comes again
        signal.setitimer(signal.ITIMER_REAL, REALARM_S)
        raise PointTimeout(f"the point ran longer than {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        while True:  # a re-armed alarm may still strike here, before the first line: then again
            try:
                active = False
                signal.setitimer(signal.ITIMER_REAL, 0)
                signal.signal(signal.SIGALRM, previous)
                break
            except PointTimeout:
                continue


def evaluate(fn: PointFunction, inputs: dict, timeout_s: float | None = None
             ) -> tuple[dict | None, str | None, float]:
    """Run ``fn(inputs)``; return ``(result, error, wall_s)``, the error as ``"Type: message"``.

    Any exception of the point function is caught here, in the worker, so that a failing
    point is recorded and the sweep goes on; so is a run longer than ``timeout_s`` [s]
    (enforced with SIGALRM where the point runs in a process's main thread: in this
    process and in the local pool, not in Dask's worker threads). Interrupts and
    infrastructure failures are not caught.

    Parameters
    ----------
    fn : callable
        The point function ``fn(inputs) -> dict``.
    inputs : dict
        The point's inputs.
    timeout_s : float, optional, [s]
        Wall-time limit.
    """
    t0 = time.perf_counter()
    _LOCAL.deadline = None if not timeout_s else t0 + float(timeout_s)
    try:
        with _deadline(timeout_s):
            result = fn(inputs)
    except Exception as exc:  # noqa: BLE001 - a failing point is data, not a crash
        wall = time.perf_counter() - t0
        if timeout_s and (isinstance(exc, PointTimeout) or wall >= timeout_s):
            # the alarm may surface as a solver failure (raised inside native code) or
            # the simulator may stop at its wall budget: either way, it is a timeout
            return None, timeout_message(timeout_s, wall), wall
        return None, f"{type(exc).__name__}: {exc}", wall
    finally:
        _LOCAL.deadline = None
    wall = time.perf_counter() - t0
    if timeout_s and wall > timeout_s:
        return None, timeout_message(timeout_s, wall), wall
    return result, None, wall


class Executor(ABC):
    """Backend contract: run a picklable function over items, yield results as they finish.

    Implementers provide :meth:`imap_unordered` and, if they hold resources, :meth:`close`.
    ``imap_unordered(fn, items)`` must call ``fn(item)`` exactly once per item (``fn``
    and the items are picklable; ``fn`` does not raise for a failing item, see
    :func:`evaluate`) and yield ``(index, value)`` pairs in completion order. When the
    consumer stops iterating early (an exception such as KeyboardInterrupt, or
    ``close()`` of the generator), work not yet started must be cancelled. Results must
    not depend on the executor: the same function and items give the same values.
    """

    #: Number of points computed at the same time.
    workers: int

    @abstractmethod
    def imap_unordered(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        """Yield ``(index, fn(items[index]))`` as each call finishes.

        Parameters
        ----------
        fn : callable
            Picklable function of one item.
        items : sequence
            Picklable items.
        """

    def close(self) -> None:  # noqa: B027 - most executors hold nothing to release
        """Release processes and connections."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SerialExecutor(Executor):
    """Run every item in this process, one after the other."""

    workers = 1

    def imap_unordered(self, fn, items):
        for i, item in enumerate(items):
            yield i, fn(item)


#: What the fork server imports before it forks a worker (``_warm``: a sweep point's modules and
#: the simulator's compiled kernels). Only a matter of speed: a worker imports whatever its task needs.
PRELOAD = ("leadscrew.sweeps._warm",)

#: Held while the fork server starts (this process's environment is set for it meanwhile).
_SERVER_START = threading.Lock()

#: glibc malloc settings of the fork server and so of its workers (other C libraries ignore them;
#: a value the user set is kept). A worker makes the same large allocations point after point (a
#: 4 s run's trace and result arrays, ~10 MB); by default glibc maps each one anew and returns it
#: at its free, so that every point page-faults its memory in again: ~2300 faults and ~3 ms of a
#: Fig. 7.10 point of ~11 ms. Allocations up to 32 MB (the largest threshold glibc accepts) come
#: from the heap, whose top is given back only beyond 256 MB free; larger ones are still mapped.
MALLOC_ENV = {"MALLOC_MMAP_THRESHOLD_": str(32 * 2**20), "MALLOC_TRIM_THRESHOLD_": str(256 * 2**20)}

#: (read end, write end) of a pipe whose write end only this process holds (made at the first pool):
#: the workers see its end of file when this process is gone, however it ended.
_ALIVE: list[Any] = []


def _pool_context() -> multiprocessing.context.BaseContext:
    """The fork server context with :data:`PRELOAD` (``spawn`` on platforms without a fork server)."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(PRELOAD))
    return ctx


def start_fork_server() -> None:
    """Start the local pool's fork server now, in the background; nothing where there is none.

    It takes ~0.5 s to preload (:data:`PRELOAD`), so a sweep starts it before its own
    preparation (checks, store, linear model), which then overlaps it. Later pools of
    this process reuse it; it exits with the process. It starts with the malloc
    settings of :data:`MALLOC_ENV`.
    """
    if _pool_context().get_start_method() != "forkserver":
        return
    from multiprocessing import forkserver

    # The server must import the parent's leadscrew, not the one of its default path: CPython
    # before 3.12.8 ignores the sys.path multiprocessing passes it (gh-117378), so it gets this
    # process's sys.path by PYTHONPATH while it starts (its workers take sys.path from the parent).
    env = {**{k: v for k, v in MALLOC_ENV.items() if k not in os.environ},
           "PYTHONPATH": os.pathsep.join(p or os.getcwd() for p in sys.path)}
    with _SERVER_START:
        before = {k: os.environ.get(k) for k in env}
        os.environ.update(env)
        try:
            forkserver.ensure_running()
        finally:
            for k, v in before.items():
                if v is None:
                    del os.environ[k]
                else:
                    os.environ[k] = v


def _alive_reader() -> Any:
    """The read end of this process's alive pipe (the workers' way to notice that it died)."""
    if not _ALIVE:
        _ALIVE.extend(multiprocessing.Pipe(duplex=False))
    return _ALIVE[0]


def _init_worker(alive: Any, package: str) -> None:
    """Leave Ctrl-C to the parent, and exit when the parent is gone (even after SIGKILL).

    ``alive``: the read end of the parent's alive pipe (:func:`_alive_reader`). A worker
    of the fork server is not the parent's child, so its own parent process tells
    nothing; the pipe's end of file does, the moment the parent's last descriptor closes.
    ``package``: the parent's ``leadscrew/__init__.py``; a worker whose fork server
    imported another copy refuses to start (its results would be of other code).
    """
    import leadscrew

    if os.path.realpath(leadscrew.__file__) != package:
        raise RuntimeError(f"this worker's leadscrew is {leadscrew.__file__}, the sweep's is {package}")
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(alive,), daemon=True).start()


def _exit_with_parent(alive: Any) -> None:
    # a worker of a killed parent would otherwise wait forever on the task queue
    try:
        while True:
            alive.recv_bytes()  # nothing is ever sent: this returns only by EOFError
    except (EOFError, OSError):
        os._exit(1)


class LocalExecutor(Executor):
    """A pool of ``workers`` processes on this machine, forked from a fork server.

    Parameters
    ----------
    workers : int, optional
        Number of processes; default ``os.cpu_count()``.

    Notes
    -----
    The fork server (one per process, started with the first pool and kept for the
    next) preloads :data:`PRELOAD`; this sets the fork server preload of
    :mod:`multiprocessing` for the whole process.
    """

    def __init__(self, workers: int | None = None) -> None:
        import leadscrew

        self.workers = workers or os.cpu_count() or 1
        start_fork_server()
        self._pool = ProcessPoolExecutor(max_workers=self.workers, initializer=_init_worker,
                                         initargs=(_alive_reader(), os.path.realpath(leadscrew.__file__)),
                                         mp_context=_pool_context())

    def imap_unordered(self, fn, items):
        futures = {self._pool.submit(fn, item): i for i, item in enumerate(items)}
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    yield futures[fut], fut.result()
        finally:
            for fut in pending:
                fut.cancel()

    def close(self) -> None:
        """Cancel what has not started and let the workers exit without waiting for them.

        A worker's exit (the interpreter's teardown of CasADi and Numba) takes ~0.5 s;
        the caller goes on meanwhile (a diagram computes its linear loci). The
        processes end by themselves once their queue is closed, and the interpreter
        joins them at exit.
        """
        self._pool.shutdown(wait=False, cancel_futures=True)


class DaskExecutor(Executor):
    """The workers of a Dask ``distributed`` cluster.

    Parameters
    ----------
    scheduler : str or distributed.Client
        Address of a running scheduler (``tcp://host:8786``), or a connected client
        (left open on :meth:`close`; a client made here is closed).
    """

    def __init__(self, scheduler: Any) -> None:
        from distributed import Client

        if isinstance(scheduler, Client):
            self._client, self._own = scheduler, False
        else:
            try:
                self._client, self._own = Client(scheduler, timeout="20s"), True
            except OSError as exc:
                raise ParameterError("scheduler", f"cannot connect to a Dask scheduler at {scheduler!r}: "
                                     f"{exc}") from None
        self.workers = max(1, sum(w.get("nthreads", 1)
                                  for w in self._client.scheduler_info()["workers"].values()))

    def imap_unordered(self, fn, items):
        from distributed import as_completed

        futures = self._client.map(fn, list(items), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for fut in as_completed(futures):
                yield index[fut.key], fut.result()
        finally:
            self._client.cancel([f for f in futures if not f.done()])

    def close(self) -> None:
        if self._own:
            self._client.close()


def get_executor(*, workers: int | None = None, scheduler: Any = None) -> Executor:
    """The executor for these options.

    Parameters
    ----------
    workers : int, optional
        Local processes; default all cores; ``1`` runs in this process.
    scheduler : str or distributed.Client, optional
        A Dask cluster to use instead of local processes (``workers`` then must be None).
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ParameterError("workers", f"must be a whole number of at least 1, got {workers!r}")
    if scheduler is not None:
        if workers is not None:
            raise ParameterError("workers", "give either workers (local pool) or scheduler (Dask), not both")
        return DaskExecutor(scheduler)
    if workers == 1:
        return SerialExecutor()
    return LocalExecutor(workers)


class _Task:
    """Picklable ``inputs -> evaluate(fn, inputs, timeout_s)`` (a module-level ``fn`` travels by name)."""

    def __init__(self, fn: PointFunction, timeout_s: float | None) -> None:
        self.fn, self.timeout_s = fn, timeout_s

    def __call__(self, inputs: dict) -> tuple[dict | None, str | None, float]:
        return evaluate(self.fn, inputs, self.timeout_s)


def run_sweep(fn: PointFunction, points: Sequence[dict], store: SweepStore, *, workers: int | None = None,
              scheduler: Any = None, retry_failed: bool = False, timeout_s: float | None = None,
              progress: bool = True, desc: str = "sweep") -> list[PointRecord]:
    """Compute every point not yet in ``store``; return all records in the order of ``points``.

    Parameters
    ----------
    fn : callable
        Module-level function ``fn(inputs: dict) -> dict`` of JSON-able results; it
        raises to signal a failed point (recorded with its error; the sweep goes on).
    points : sequence of dict
        The full, JSON-able inputs of each point (they are hashed to key the store).
    store : SweepStore
        Where finished points are written, each as soon as it arrives.
    workers : int, optional
        Local processes (default all cores; 1 = this process).
    scheduler : str or distributed.Client, optional
        Dask scheduler address or client, instead of local processes.
    retry_failed : bool, optional
        Compute again the points stored as failed (after a fix, or a lost worker).
    timeout_s : float, optional, [s]
        A point running longer fails with ``PointTimeout`` and the sweep goes on
        (this process and local pool only, see :func:`evaluate`).
    progress : bool, optional
        Show a progress bar on stderr (tqdm).
    desc : str, optional
        Label of the progress bar.

    Returns
    -------
    list of PointRecord
        One per point. Points found in the store are not computed again (failed ones
        only with ``retry_failed``).

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C, after cancelling the points not started; everything finished
        is in the store and a re-run resumes from there.
    """
    from tqdm.auto import tqdm

    records: list[PointRecord | None] = [store.get(p) for p in points]
    todo = [i for i, r in enumerate(records) if r is None or (retry_failed and not r.ok)]
    bar = tqdm(total=len(points), initial=len(points) - len(todo), desc=desc, unit="pt",
               disable=not progress, file=sys.stderr, dynamic_ncols=True)
    try:
        if todo:
            with get_executor(workers=workers, scheduler=scheduler) as ex:
                task = _Task(fn, timeout_s)
                for j, (result, error, wall_s) in ex.imap_unordered(task, [points[i] for i in todo]):
                    i = todo[j]
                    records[i] = store.put(points[i], result=result, error=error, wall_s=wall_s)
                    bar.update()
    except KeyboardInterrupt:
        tqdm.write(f"interrupted: {sum(r is not None for r in records)} of {len(points)} points are stored "
                   f"in {store.out_dir}; run again with the same output directory to resume", file=sys.stderr)
        raise
    finally:
        bar.close()
    return records  # type: ignore[return-value]
