"""What every point of a simulation sweep shares: its inputs, its store, its columns.

A sweep is a spec (model, fixed drive, axes, settings and the fingerprint of the code
that computes a point); its points are simulated by :func:`simulate_point` in workers,
kept in a :class:`~.store.SweepStore` and read back as per-point columns.
"""

from __future__ import annotations

import functools
import hashlib
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import polynomials
from .._grid import check_job_size, check_parameter, check_values, is_log_spaced
from ..errors import ParameterError, SolverError
from ..loci import EigenvalueLoci, eigenvalue_loci
from ..models import LeadScrewModel, get_model
from ..params import Drive
from .executors import run_sweep, start_fork_server
from .store import SweepStore

__all__: list[str] = []

#: Values at which the linear model is evaluated for the eigenvalue panels, and per map axis.
LINEAR_POINTS = 300
LINEAR_MAP_POINTS = 120

#: Memory per sweep point while it runs (its inputs, its record, its columns), [B].
BYTES_PER_POINT = 16384

#: What each point records, with units (also the variable names of ``to_xarray``).
SCALARS = {
    "dominant_frequency_hz": ("Hz", "dominant frequency of y1 in the kept window"),
    "amplitude_rad": ("rad", "max |y1| in the kept window"),
    "mean_amplitude_rad": ("rad", "averaged amplitude of y1 (Fig. 7.15)"),
    "stick_fraction": ("1", "fraction of the kept window spent stuck"),
}


# ------------------------------------------------------------------ one point
def simulate_point(inputs: dict) -> dict:
    """Simulate one point (runs in a worker); raises SolverError when the run failed."""
    from ..simulation import simulate
    from .executors import remaining_time

    model = get_model(inputs["model"], Drive(**inputs["drive"]))
    s = inputs["settings"]
    options = dict(s["options"])
    left = remaining_time()
    if left is not None:  # the point timeout, enforced by the simulator's own wall-time budget too
        wall = options.get("max_wall_s")
        options["max_wall_s"] = max(1e-3, left if wall is None else min(wall, left))
    res = simulate(model, t_end=s["t_end"], ic=s["ic"], friction=s["friction"], rtol=s["rtol"],
                   atol=s["atol"], **options)
    if not res.success:
        raise SolverError(f"{res.message} (status {res.status})")
    summary = res.motion_summary(s["discard"])
    return {"poincare": summary["poincare"], **{k: float(summary[k]) for k in SCALARS}}


def start_workers(workers: Any, scheduler: Any) -> None:
    """Start the local pool's fork server early when the points will run in local processes.

    Called first by a sweep, so that the workers' start-up overlaps its checks and
    preparation (invalid ``workers`` are left to :func:`check_run_options`).
    """
    local = workers is None or (isinstance(workers, (int, np.integer)) and not isinstance(workers, bool)
                                and workers > 1)
    if scheduler is None and local:
        start_fork_server()


def point_settings(model: LeadScrewModel, *, t_end: float, discard: float, ic: Mapping[str, float] | None,
              friction: str, rtol: float, atol: float, options: Mapping[str, Any] | None) -> dict:
    """Validated, JSON-able simulation settings shared by every point (before any store exists)."""
    from ..simulation import check_options

    checked = check_options(model, t_end=t_end, discard=discard, ic=ic, friction=friction,
                                       rtol=rtol, atol=atol, **dict(options or {}))
    return checked


def checked_axis(model: LeadScrewModel, param: str, values: ArrayLike) -> list[float]:
    """Checked, strictly increasing values of a swept parameter."""
    check_parameter(model, param)
    v = check_values(param, values, min_size=1)
    if param in ("T0", "F0") and np.any(v != 0):
        raise ParameterError(param, "must be 0 to simulate: the stick law (docs/physics.rst) is stated for "
                             "T0 = F0 = 0")
    model.drive.replace(**{param: v})  # every value must satisfy the drive's rules
    return v.tolist()


@functools.cache
def code_fingerprint() -> str:
    """Hash of the sources that decide a point's result (models and simulator).

    Part of every sweep's spec, so a store written by other code is refused rather
    than silently mixed with new results.
    """
    from .. import models, params, simulation

    digest = hashlib.sha256()
    files = [Path(models.__file__), Path(params.__file__),
             *sorted(Path(simulation.__file__).parent.glob("*.py"))]
    for path in files:
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def sweep_spec(kind: str, model: LeadScrewModel, axes: list[tuple[str, list[float]]], settings: dict) -> dict:
    swept = {name for name, _ in axes}
    fixed = {k: float(v) for k, v in model.drive.given().items() if k not in swept}
    return {"kind": kind, "model": model.name, "drive": fixed,
            "axes": [[name, values] for name, values in axes], "settings": settings,
            "code": code_fingerprint()}


def points(spec: dict) -> list[dict]:
    """The full inputs of every point, the last axis varying fastest."""
    grids = np.meshgrid(*[np.asarray(v) for _, v in spec["axes"]], indexing="ij")
    names = [name for name, _ in spec["axes"]]
    return [{"model": spec["model"], "drive": {**spec["drive"], **dict(zip(names, combo, strict=True))},
             "settings": spec["settings"]}
            for combo in zip(*(g.ravel().tolist() for g in grids), strict=True)]


def compute(spec: dict, out_dir: str | Path | None, *, workers: int | None, scheduler: Any,
             retry_failed: bool, timeout_s: float | None, progress: bool) -> tuple[list, Path | None]:
    """Run (or resume) the sweep of ``spec``: records in point order, the kept directory and
    how many records were reused from earlier runs."""
    desc = f"{spec['kind']} {' x '.join(name for name, _ in spec['axes'])}"
    check_run_options(workers=workers, timeout_s=timeout_s)
    n = 1
    for _, values in spec["axes"]:
        n *= len(values)
    check_job_size(n, BYTES_PER_POINT, f"a sweep of {n} simulations", label="axes",
                   hint="use fewer values, or sweep sub-ranges into separate output directories")
    run = {"workers": workers, "scheduler": scheduler, "retry_failed": retry_failed, "timeout_s": timeout_s,
           "progress": progress, "desc": desc}

    def go(directory: str | Path) -> tuple[list, int]:
        with SweepStore(directory, spec) as store:
            records = run_sweep(simulate_point, points(spec), store, **run)
            reused = sum(r is not None and r.run_id != store.run_id for r in records)
        return records, reused

    if out_dir is None:
        with tempfile.TemporaryDirectory(prefix="leadscrew-sweep-") as tmp:
            records, reused = go(tmp)
            return records, None, reused
    records, reused = go(out_dir)
    return records, Path(out_dir), reused


def check_run_options(*, workers: Any, timeout_s: Any) -> None:
    """The rules of a sweep's run options (before its store exists)."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, (int, np.integer))
                                or workers < 1):
        raise ParameterError("workers", f"must be a whole number of at least 1, got {workers!r}")
    if timeout_s is not None:
        try:
            t = float(timeout_s)
        except (TypeError, ValueError):
            t = float("nan")
        if not (t > 0):
            raise ParameterError("timeout_s", "the point timeout must be a positive time in s, "
                                 f"got {timeout_s!r}")


def columns(records: Sequence) -> dict[str, Any]:
    """Per-point arrays from records (None = not computed): scalars NaN where failed."""
    out: dict[str, Any] = {k: np.full(len(records), np.nan) for k in SCALARS}
    poincare, errors = [], []
    for i, rec in enumerate(records):
        if rec is None or not rec.ok:
            poincare.append(np.zeros(0))
            errors.append("not computed (interrupted; run again to resume)" if rec is None else rec.error)
            continue
        for k in SCALARS:
            out[k][i] = rec.result[k]
        poincare.append(np.asarray(rec.result["poincare"], dtype=float))
        errors.append(None)
    out["poincare"], out["errors"] = poincare, errors
    return out


def fine(values: NDArray, n: int) -> NDArray:
    """``n`` values spanning ``values`` (log-spaced over a wide positive range)."""
    lo, hi = float(values[0]), float(values[-1])
    if lo == hi:
        lo, hi = lo * 0.99, hi * 1.01
    return np.geomspace(lo, hi, n) if is_log_spaced(values) else np.linspace(lo, hi, n)


def linear_loci(model: LeadScrewModel, param: str, values: NDArray) -> EigenvalueLoci:
    """Eigenvalues of the linear model on a fine grid spanning ``values``."""

    return eigenvalue_loci(model, param, fine(values, LINEAR_POINTS))


def abscissa(spec: dict, xp: str, xs: NDArray, yp: str, ys: NDArray) -> NDArray:
    """Spectral abscissa [1/s] of the linear model over the grid (ys.size, xs.size), batched."""
    batch = model_of(spec, **{xp: xs[None, :], yp: ys[:, None]})
    return polynomials.spectral_abscissa(batch.characteristic_polynomial())


def model_of(spec: dict, **assign: Any) -> LeadScrewModel:
    return get_model(spec["model"], Drive(**{**spec["drive"], **assign}))


