"""Resumable sweeps of stick-slip simulations: bifurcation diagrams and amplitude maps.

Every point is a full simulation, run through :mod:`.executors` (local cores or a Dask
cluster) and kept in a :class:`~.store.SweepStore`, so an interrupted sweep resumes
where it stopped.
"""

from .amplitude import AmplitudeMap, amplitude_map
from .diagram import BifurcationResult, bifurcation
from .executors import DaskExecutor, Executor, LocalExecutor, SerialExecutor, get_executor, run_sweep
from .load import load_sweep
from .store import PointRecord, SweepStore

__all__ = [
    "bifurcation",
    "amplitude_map",
    "load_sweep",
    "BifurcationResult",
    "AmplitudeMap",
    "run_sweep",
    "get_executor",
    "Executor",
    "SerialExecutor",
    "LocalExecutor",
    "DaskExecutor",
    "SweepStore",
    "PointRecord",
]
