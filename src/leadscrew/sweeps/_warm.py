"""What the local pool's fork server loads before it forks a worker (internal module).

:class:`~.executors.LocalExecutor` starts its workers from a fork server that imports
this module first (:data:`~.executors.PRELOAD`). Importing it imports the point function
of the simulation sweeps and everything it needs (NumPy, SciPy, CasADi, Numba, the
models and the simulator), then runs :func:`warm`: one short simulation on each
stick-slip backend, which loads the simulator's compiled kernels from Numba's cache and
the IDAS plugin of CasADi. A forked worker inherits all of it, so the ~0.5 s of imports
and the ~0.25 s of kernel loading are paid once per process, in the fork server, and
not again in every worker. Nothing here decides a result: a worker that finds something
not loaded loads it itself.
"""

from __future__ import annotations

from ._points import simulate_point

__all__: list[str] = []


def warm() -> None:
    """Run :func:`simulate_point` once per backend on a short run (the kernels load on first use).

    Failures are ignored: the warm-up only saves time, and an import error of the fork
    server would otherwise stop every worker (a point reports its own errors).
    """
    for backend in ("exact", "idas"):
        try:
            simulate_point({"model": "threads", "drive": {"kc": 1e5},
                            "settings": {"t_end": 0.01, "discard": 0.0, "ic": None, "friction": "book",
                                         "rtol": 1e-8, "atol": 1e-10, "options": {"backend": backend}}})
        except Exception:  # noqa: BLE001, S112 - only a matter of speed
            continue


warm()
