"""Nonlinear parameter sweeps: Poincare bifurcation diagrams and amplitude maps.

Every point of these sweeps is a full stick-slip simulation
(:func:`leadscrew.simulation.simulate`), so they run through the resumable engine of
:mod:`leadscrew.executors`: all local cores by default or a Dask cluster, each finished
point written at once to the output directory, a re-run computing only what is missing.

* :func:`bifurcation`: one parameter (Figs. 7.9, 7.11, 7.13): the two-sided Poincare
  points (section y1' = 0), dominant frequency and amplitude at each value, beside the
  eigenvalues of the linear model.
* :func:`amplitude_map`: two parameters (Fig. 7.15), with bifurcation diagrams along a
  row and a column of the grid (Fig. 7.16).
* :func:`load_sweep`: either result back from its output directory, without computing.
"""

from __future__ import annotations

import functools
import hashlib
import json
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import polynomials
from .errors import ParameterError, SolverError
from .executors import run_sweep
from .models import LeadScrewModel, get_model
from .params import UNITS, Drive
from .store import SweepStore

if TYPE_CHECKING:  # pragma: no cover
    from .sweep import EigenSweep

__all__ = ["BifurcationResult", "AmplitudeMap", "bifurcation", "amplitude_map", "load_sweep"]

#: Values at which the linear model is evaluated for the eigenvalue panels, and per map axis.
_LINEAR_POINTS = 300
_LINEAR_MAP_POINTS = 120

#: What each point records, with units (also the variable names of ``to_xarray``).
_SCALARS = {
    "dominant_frequency_hz": ("Hz", "dominant frequency of y1 in the kept window"),
    "amplitude_rad": ("rad", "max |y1| in the kept window"),
    "mean_amplitude_rad": ("rad", "averaged amplitude of y1 (Fig. 7.15)"),
    "stick_fraction": ("1", "fraction of the kept window spent stuck"),
}


# ------------------------------------------------------------------ one point
def _simulate_point(inputs: dict) -> dict:
    """Simulate one point (runs in a worker); raises SolverError when the run failed."""
    from .simulation import simulate

    model = get_model(inputs["model"], Drive(**inputs["drive"]))
    s = inputs["settings"]
    res = simulate(model, t_end=s["t_end"], ic=s["ic"], friction=s["friction"], rtol=s["rtol"],
                   atol=s["atol"], **s["options"])
    if not res.success:
        raise SolverError(f"{res.message} (status {res.status})")
    summary = res.summary(s["discard"])
    return {"poincare": summary["poincare"], **{k: float(summary[k]) for k in _SCALARS}}


def _settings(model: LeadScrewModel, *, t_end: float, discard: float, ic: Mapping[str, float] | None,
              friction: str, rtol: float, atol: float, options: Mapping[str, Any] | None) -> dict:
    """Validated, JSON-able simulation settings shared by every point."""
    if not (np.isfinite(t_end) and t_end > 0):
        raise ParameterError("t_end", f"must be a positive time in s, got {t_end!r}")
    if not (0 <= discard < t_end):
        raise ParameterError("discard", f"must satisfy 0 <= discard < t_end = {t_end:g} s, got {discard!r}")
    if ic is not None:
        unknown = sorted(set(ic) - set(model.state_names))
        if unknown:
            raise ParameterError("ic", f"unknown state {unknown[0]!r}; the {model.name!r} model's states are "
                                 f"{', '.join(model.state_names)}")
        ic = {k: float(v) for k, v in ic.items()}
    return {"t_end": float(t_end), "discard": float(discard), "ic": ic, "friction": friction,
            "rtol": float(rtol), "atol": float(atol), "options": dict(options or {})}


def _axis(model: LeadScrewModel, param: str, values: ArrayLike) -> list[float]:
    """Checked, strictly increasing values of a swept parameter."""
    from .sweep import check_parameter  # imported here: workers need none of it (nor SciPy's optimize)

    check_parameter(model, param)
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size < 1 or np.any(np.diff(v) <= 0):
        raise ParameterError(param, "sweep values must be a 1-D strictly increasing array")
    model.drive.replace(**{param: v})  # every value must satisfy the drive's rules
    return v.tolist()


@functools.cache
def _code_fingerprint() -> str:
    """Hash of the sources that decide a point's result (models and simulator).

    Part of every sweep's spec, so a store written by other code is refused rather
    than silently mixed with new results.
    """
    from . import models, params, simulation

    digest = hashlib.sha256()
    files = [Path(models.__file__), Path(params.__file__),
             *sorted(Path(simulation.__file__).parent.glob("*.py"))]
    for path in files:
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _spec(kind: str, model: LeadScrewModel, axes: list[tuple[str, list[float]]], settings: dict) -> dict:
    swept = {name for name, _ in axes}
    fixed = {k: float(v) for k, v in model.drive.as_dict().items() if k not in swept}
    return {"kind": kind, "model": model.name, "drive": fixed,
            "axes": [[name, values] for name, values in axes], "settings": settings,
            "code": _code_fingerprint()}


def _points(spec: dict) -> list[dict]:
    """The full inputs of every point, the last axis varying fastest."""
    grids = np.meshgrid(*[np.asarray(v) for _, v in spec["axes"]], indexing="ij")
    names = [name for name, _ in spec["axes"]]
    return [{"model": spec["model"], "drive": {**spec["drive"], **dict(zip(names, combo, strict=True))},
             "settings": spec["settings"]}
            for combo in zip(*(g.ravel().tolist() for g in grids), strict=True)]


def _compute(spec: dict, out_dir: str | Path | None, *, workers: int | None, scheduler: Any,
             retry_failed: bool, timeout_s: float | None, progress: bool) -> tuple[list, Path | None]:
    """Run (or resume) the sweep of ``spec``; records in point order and the kept directory."""
    desc = f"{spec['kind']} {' x '.join(name for name, _ in spec['axes'])}"
    run = {"workers": workers, "scheduler": scheduler, "retry_failed": retry_failed, "timeout_s": timeout_s,
           "progress": progress, "desc": desc}
    if out_dir is None:
        with tempfile.TemporaryDirectory(prefix="leadscrew-sweep-") as tmp:
            return run_sweep(_simulate_point, _points(spec), SweepStore(tmp, spec), **run), None
    return run_sweep(_simulate_point, _points(spec), SweepStore(out_dir, spec), **run), Path(out_dir)


def _columns(records: Sequence) -> dict[str, Any]:
    """Per-point arrays from records (None = not computed): scalars NaN where failed."""
    out: dict[str, Any] = {k: np.full(len(records), np.nan) for k in _SCALARS}
    poincare, errors = [], []
    for i, rec in enumerate(records):
        if rec is None or not rec.ok:
            poincare.append(np.zeros(0))
            errors.append("not computed (interrupted; run again to resume)" if rec is None else rec.error)
            continue
        for k in _SCALARS:
            out[k][i] = rec.result[k]
        poincare.append(np.asarray(rec.result["poincare"], dtype=float))
        errors.append(None)
    out["poincare"], out["errors"] = poincare, errors
    return out


def _fine(values: NDArray, n: int) -> NDArray:
    """``n`` values spanning ``values`` (log-spaced over a wide positive range)."""
    lo, hi = float(values[0]), float(values[-1])
    if lo == hi:
        lo, hi = lo * 0.99, hi * 1.01
    return np.geomspace(lo, hi, n) if lo > 0 and hi / lo > 20 else np.linspace(lo, hi, n)


def _linear_sweep(model: LeadScrewModel, param: str, values: NDArray) -> EigenSweep:
    """Eigenvalues of the linear model on a fine grid spanning ``values``."""
    from .sweep import sweep

    return sweep(model, param, _fine(values, _LINEAR_POINTS))


def _abscissa(spec: dict, xp: str, xs: NDArray, yp: str, ys: NDArray) -> NDArray:
    """Spectral abscissa [1/s] of the linear model over the grid (ys.size, xs.size), batched."""
    batch = _model(spec, **{xp: xs[None, :], yp: ys[:, None]})
    return polynomials.spectral_abscissa(batch.characteristic_polynomial())


def _model(spec: dict, **assign: Any) -> LeadScrewModel:
    return get_model(spec["model"], Drive(**{**spec["drive"], **assign}))


def _jsonable(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)


# ----------------------------------------------------------------- bifurcation
@dataclass(frozen=True, eq=False)
class BifurcationResult:
    """A one-parameter sweep of stick-slip simulations (result of :func:`bifurcation`).

    Attributes
    ----------
    model : str
        Model name ("threads", "supports" or "3dof").
    drive : Drive
        The drive; ``param`` holds its first swept value, the rest are the fixed values.
    param : str
        The swept parameter; ``unit`` is its unit.
    unit : str
    values : ndarray, shape (n,), [unit]
        Swept values, increasing.
    poincare : tuple of ndarray, length n, [rad]
        y1 at every crossing of the section y1' = 0 (both directions) in the kept
        window, per value (ragged; empty where the point failed).
    dominant_frequency_hz : ndarray, shape (n,), [Hz]
        Dominant frequency of y1 in the kept window; NaN where failed.
    amplitude_rad : ndarray, shape (n,), [rad]
        max |y1| in the kept window; NaN where failed.
    mean_amplitude_rad : ndarray, shape (n,), [rad]
        The averaged amplitude of Fig. 7.15; NaN where failed.
    stick_fraction : ndarray, shape (n,), [-]
        Fraction of the kept window spent stuck; NaN where failed.
    errors : tuple of (str or None), length n
        Why a point failed ("Type: message"), None where it succeeded.
    linear : EigenSweep
        Eigenvalues of the linear model on a fine grid over the same range.
    settings : dict
        Simulation settings (t_end [s], discard [s], ic, friction, rtol, atol, options).
    out_dir : Path or None
        The store the points came from (None for a temporary one).
    """

    model: str
    drive: Drive
    param: str
    unit: str
    values: NDArray[np.float64]
    poincare: tuple[NDArray[np.float64], ...]
    dominant_frequency_hz: NDArray[np.float64]
    amplitude_rad: NDArray[np.float64]
    mean_amplitude_rad: NDArray[np.float64]
    stick_fraction: NDArray[np.float64]
    errors: tuple[str | None, ...]
    linear: EigenSweep = field(repr=False)
    settings: dict = field(default_factory=dict)
    out_dir: Path | None = None

    @property
    def success(self) -> NDArray[np.bool_]:
        """True where the point succeeded, shape (n,)."""
        return np.array([e is None for e in self.errors])

    @property
    def failed(self) -> list[dict[str, Any]]:
        """``[{"value": v, "error": "..."}]`` for every failed point."""
        return [{"value": float(v), "error": e} for v, e in zip(self.values, self.errors, strict=True)
                if e is not None]

    def distinct_points(self, rtol: float = 2e-3) -> NDArray[np.int_]:
        """Number of distinct Poincare values at each parameter value, shape (n,).

        A period-1 cycle whose y1 has one maximum and one minimum gives 2, a
        period-doubled one 4, a chaotic motion many; 0 where the point failed or never
        crossed the section.

        Parameters
        ----------
        rtol : float, [-]
            Values closer than ``rtol`` times the amplitude count as one.
        """
        out = np.zeros(self.values.size, dtype=int)
        for i, p in enumerate(self.poincare):
            if p.size:
                gaps = np.diff(np.sort(p)) > rtol * max(self.amplitude_rad[i], np.finfo(float).tiny)
                out[i] = 1 + int(gaps.sum())
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain data, the stable JSON of ``leadscrew bifurcation --json`` (NaN as null)."""
        return {
            "param": self.param,
            "values": self.values.tolist(),
            "poincare": [p.tolist() for p in self.poincare],
            "dominant_frequency_hz": [_jsonable(f) for f in self.dominant_frequency_hz],
            "amplitude_rad": [_jsonable(a) for a in self.amplitude_rad],
            "failed": self.failed,
        }

    def to_xarray(self):
        """The result as an :class:`xarray.Dataset`, units in each variable's attrs.

        Dimensions: the parameter's name (the swept values), ``crossing`` (Poincare points, padded
        with NaN; ``n_crossings`` counts them), ``<param>_linear`` and ``branch`` for
        the eigenvalues of the linear model.
        """
        import xarray as xr

        n_max = max((p.size for p in self.poincare), default=0)
        pc = np.full((self.values.size, n_max), np.nan)
        for i, p in enumerate(self.poincare):
            pc[i, :p.size] = p
        dim, lin = self.param, f"{self.param}_linear"
        data = {
            "poincare_y1": ((dim, "crossing"), pc,
                            {"units": "rad", "long_name": "y1 at y1' = 0 (two-sided Poincare section)"}),
            "n_crossings": (dim, np.array([p.size for p in self.poincare]), {"units": "1"}),
            **{k: (dim, getattr(self, k), {"units": u, "long_name": d})
               for k, (u, d) in _SCALARS.items()},
            "error": (dim, np.array([e or "" for e in self.errors], dtype=object),
                      {"long_name": "error of a failed point, empty when it succeeded"}),
            "eigenvalue_real": ((lin, "branch"), self.linear.real_parts,
                                {"units": "1/s", "long_name": "real part of the eigenvalues"}),
            "eigenfrequency_hz": ((lin, "branch"), self.linear.frequencies_hz,
                                  {"units": "Hz", "long_name": "damped eigenfrequency |Im| / 2 pi"}),
        }
        coords = {dim: (dim, self.values, {"units": self.unit, "long_name": self.param}),
                  lin: (lin, self.linear.values, {"units": self.unit})}
        return xr.Dataset(data, coords=coords, attrs={
            "model": self.model, "param": self.param, "drive": json.dumps(self.drive.as_dict()),
            "settings": json.dumps(self.settings), "source": "leadscrew.bifurcation"})

    def plot(self, ax: Any = None, **kwargs: Any):
        """The three panels of Figs. 7.9, 7.11, 7.13.

        (a) Poincare bifurcation diagram, y1 against the parameter; (b) dominant
        frequency (black) against the damped eigenfrequencies (dashed grey); (c) real
        parts of the eigenvalues.

        Parameters
        ----------
        ax : array of 3 matplotlib Axes, optional
            Axes for the panels; a new figure when omitted.
        **kwargs
            Passed to :func:`leadscrew.plotting.bifurcation.plot_bifurcation`.

        Returns
        -------
        PlotHandle
        """
        from .plotting.bifurcation import plot_bifurcation

        return plot_bifurcation(self, ax=ax, **kwargs)


def bifurcation(model: LeadScrewModel, param: str, values: ArrayLike, *, t_end: float = 4.0,
                discard: float = 2.0, ic: Mapping[str, float] | None = None, friction: str = "book",
                rtol: float = 1e-8, atol: float = 1e-10, out_dir: str | Path | None = None,
                workers: int | None = None, scheduler: Any = None, retry_failed: bool = False,
                timeout_s: float | None = None, progress: bool = True,
                options: Mapping[str, Any] | None = None) -> BifurcationResult:
    """Simulate the drive at every value of one parameter (Figs. 7.9, 7.11, 7.13).

    Parameters
    ----------
    model : LeadScrewModel
        Model with a single drive; the other parameters stay at its values.
    param : str
        Parameter to sweep, one of ``model.parameters``.
    values : array_like, shape (n,), [unit of param]
        Strictly increasing values.
    t_end : float, [s]
        Simulated time of every run (the chapter: 4 s).
    discard : float, [s]
        Transient discarded before the Poincare points, frequency and amplitude are
        taken (the chapter: 2 s).
    ic : mapping of str to float, optional
        Initial deviation from steady sliding by state name (``y1`` [rad], ``y1dot``
        [rad/s], ...; see ``model.state_names``); the simulator's default (the
        chapter's y1' = -Omega/2) when omitted.
    friction : {"book", "exact"}
        Sliding direction of the friction law (see :func:`leadscrew.simulation.simulate`).
    rtol, atol : float
        Integrator tolerances.
    out_dir : str or Path, optional
        Directory of the point store: re-running with it resumes, computing only
        what is missing. A temporary store (lost afterwards) when omitted.
    workers : int, optional
        Local processes (default all cores; 1 = this process).
    scheduler : str or distributed.Client, optional
        Dask scheduler address (``tcp://host:8786``) or client, instead of local processes.
    retry_failed : bool
        Simulate again the points stored as failed (e.g. after a simulator fix).
    timeout_s : float, optional, [s]
        Wall-time limit of one point: a longer simulation is recorded as failed
        (``PointTimeout``) and the sweep goes on (local workers only).
    progress : bool
        Progress bar on stderr.
    options : mapping, optional
        Further keyword arguments of :func:`~leadscrew.simulation.simulate`.

    Returns
    -------
    BifurcationResult
        A point whose simulation raised or reported ``success=False`` is kept with
        its error (``.failed``); the others are unaffected.

    Raises
    ------
    ParameterError
        For an unknown or unused parameter, values that break a rule of the drive,
        invalid settings, or an ``out_dir`` that holds a different sweep.
    KeyboardInterrupt
        On Ctrl-C; the finished points are in ``out_dir``.

    Notes
    -----
    Worker processes are spawned, so a script that calls this with ``workers > 1``
    must do so under ``if __name__ == "__main__":`` (as for any use of
    :mod:`multiprocessing`); the points themselves run
    ``leadscrew.bifurcation``'s own point function, never code of the script.
    """
    settings = _settings(model, t_end=t_end, discard=discard, ic=ic, friction=friction, rtol=rtol,
                         atol=atol, options=options)
    spec = _spec("bifurcation", model, [(param, _axis(model, param, values))], settings)
    records, kept = _compute(spec, out_dir, workers=workers, scheduler=scheduler, retry_failed=retry_failed,
                             timeout_s=timeout_s, progress=progress)
    return _bifurcation_result(spec, records, kept)


def _bifurcation_result(spec: dict, records: Sequence, out_dir: Path | None) -> BifurcationResult:
    (param, vals), = spec["axes"]
    values = np.asarray(vals, dtype=float)
    model = _model(spec, **{param: values[0]})
    return _line_result(model, param, values, _columns(records), spec["settings"], out_dir)


def _line_result(model: LeadScrewModel, param: str, values: NDArray, cols: dict, settings: dict,
                 out_dir: Path | None) -> BifurcationResult:
    return BifurcationResult(
        model=model.name, drive=model.drive, param=param, unit=UNITS[param], values=values,
        poincare=tuple(cols["poincare"]), errors=tuple(cols["errors"]),
        **{k: np.asarray(cols[k], dtype=float) for k in _SCALARS},
        linear=_linear_sweep(model, param, values), settings=settings, out_dir=out_dir,
    )


# --------------------------------------------------------------- amplitude map
@dataclass(frozen=True, eq=False)
class AmplitudeMap:
    """Stick-slip simulations over a grid of two parameters (result of :func:`amplitude_map`).

    Arrays are indexed ``[iy, ix]``: rows follow ``y_values``, columns ``x_values``.

    Attributes
    ----------
    model : str
    drive : Drive
        The fixed parameters (x and y at their first values).
    x_param, y_param : str
        The two swept parameters; ``x_unit``, ``y_unit`` their units.
    x_unit, y_unit : str
    x_values : ndarray, shape (nx,), [x_unit]
    y_values : ndarray, shape (ny,), [y_unit]
    mean_amplitude_rad : ndarray, shape (ny, nx), [rad]
        The averaged amplitude of y1 of Fig. 7.15; NaN where failed.
    amplitude_rad : ndarray, shape (ny, nx), [rad]
        max |y1| in the kept window.
    dominant_frequency_hz : ndarray, shape (ny, nx), [Hz]
    stick_fraction : ndarray, shape (ny, nx), [-]
    poincare : ndarray of object, shape (ny, nx)
        Each entry an ndarray of the Poincare points y1 [rad] at y1' = 0.
    errors : ndarray of object, shape (ny, nx)
        Error text of a failed point, None where it succeeded.
    spectral_abscissa : ndarray, shape (ny, nx), [1/s]
        Largest real part of the linear model's eigenvalues (> 0: steady sliding unstable).
    linear_x_values, linear_y_values : ndarray, shape (mx,), (my,), [x_unit], [y_unit]
        A finer grid over the same ranges, for the stability boundary of the plot.
    linear_abscissa : ndarray, shape (my, mx), [1/s]
        The spectral abscissa on that grid.
    settings : dict
    out_dir : Path or None
    """

    model: str
    drive: Drive
    x_param: str
    y_param: str
    x_unit: str
    y_unit: str
    x_values: NDArray[np.float64]
    y_values: NDArray[np.float64]
    mean_amplitude_rad: NDArray[np.float64]
    amplitude_rad: NDArray[np.float64]
    dominant_frequency_hz: NDArray[np.float64]
    stick_fraction: NDArray[np.float64]
    poincare: NDArray[np.object_] = field(repr=False)
    errors: NDArray[np.object_] = field(repr=False)
    spectral_abscissa: NDArray[np.float64] = field(repr=False)
    linear_x_values: NDArray[np.float64] = field(repr=False)
    linear_y_values: NDArray[np.float64] = field(repr=False)
    linear_abscissa: NDArray[np.float64] = field(repr=False)
    settings: dict = field(default_factory=dict)
    out_dir: Path | None = None

    @property
    def failed(self) -> list[dict[str, Any]]:
        """``[{"x": x, "y": y, "error": "..."}]`` for every failed point."""
        return [{"x": float(self.x_values[j]), "y": float(self.y_values[i]), "error": self.errors[i, j]}
                for i, j in zip(*np.nonzero(self.errors != None), strict=True)]  # noqa: E711

    def _line(self, index: tuple, param: str, values: NDArray, **fixed: float) -> BifurcationResult:
        model = get_model(self.model, self.drive.replace(**fixed, **{param: values[0]}))
        cols = {k: getattr(self, k)[index] for k in _SCALARS}
        cols["poincare"] = list(self.poincare[index])
        cols["errors"] = list(self.errors[index])
        return _line_result(model, param, values, cols, self.settings, self.out_dir)

    def row(self, i: int) -> BifurcationResult:
        """Bifurcation diagram in ``x_param`` along row ``i`` (y = ``y_values[i]``), Fig. 7.16a.

        Parameters
        ----------
        i : int
            Row index into ``y_values``.
        """
        return self._line((i, slice(None)), self.x_param, self.x_values, **{self.y_param: self.y_values[i]})

    def column(self, j: int) -> BifurcationResult:
        """Bifurcation diagram in ``y_param`` along column ``j`` (x = ``x_values[j]``), Fig. 7.16b.

        Parameters
        ----------
        j : int
            Column index into ``x_values``.
        """
        return self._line((slice(None), j), self.y_param, self.y_values, **{self.x_param: self.x_values[j]})

    def to_dict(self) -> dict[str, Any]:
        """Plain data, the JSON of ``leadscrew amplitude-map --json`` (NaN as null)."""
        def grid(a):
            return [[_jsonable(v) for v in row] for row in a]

        return {
            "x_param": self.x_param, "y_param": self.y_param,
            "x_values": self.x_values.tolist(), "y_values": self.y_values.tolist(),
            "mean_amplitude_rad": grid(self.mean_amplitude_rad), "amplitude_rad": grid(self.amplitude_rad),
            "dominant_frequency_hz": grid(self.dominant_frequency_hz), "failed": self.failed,
        }

    def to_xarray(self):
        """The map as an :class:`xarray.Dataset` on dims (``y_param``, ``x_param``), units in attrs.

        Poincare points are padded with NaN along ``crossing``.
        """
        import xarray as xr

        dims = (self.y_param, self.x_param)
        n_max = max((p.size for p in self.poincare.flat), default=0)
        pc = np.full(self.poincare.shape + (n_max,), np.nan)
        for idx, p in np.ndenumerate(self.poincare):
            pc[idx][:p.size] = p
        data = {
            **{k: (dims, getattr(self, k), {"units": u, "long_name": d}) for k, (u, d) in _SCALARS.items()},
            "poincare_y1": (dims + ("crossing",), pc,
                            {"units": "rad", "long_name": "y1 at y1' = 0 (two-sided Poincare section)"}),
            "spectral_abscissa": (dims, self.spectral_abscissa, {
                "units": "1/s", "long_name": "largest real part of the linear eigenvalues"}),
            "error": (dims, np.vectorize(lambda e: e or "", otypes=[object])(self.errors),
                      {"long_name": "error of a failed point, empty when it succeeded"}),
        }
        coords = {self.x_param: (self.x_param, self.x_values, {"units": self.x_unit}),
                  self.y_param: (self.y_param, self.y_values, {"units": self.y_unit})}
        return xr.Dataset(data, coords=coords, attrs={
            "model": self.model, "drive": json.dumps(self.drive.as_dict()),
            "settings": json.dumps(self.settings), "source": "leadscrew.amplitude_map"})

    def plot(self, ax: Any = None, *, row: int | None = None, column: int | None = None, **kwargs: Any):
        """The map of Fig. 7.15 (log axes, colour = averaged amplitude [rad]).

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw into; a new figure when omitted.
        row, column : int, optional
            Grid row / column to mark dashed (the lines of :meth:`plot_lines`).
        **kwargs
            Passed to :func:`leadscrew.plotting.bifurcation.plot_amplitude_map`.

        Returns
        -------
        PlotHandle
        """
        from .plotting.bifurcation import plot_amplitude_map

        return plot_amplitude_map(self, ax=ax, row=row, column=column, **kwargs)

    def plot_lines(self, row: int, column: int, ax: Any = None, **kwargs: Any):
        """Poincare bifurcation diagrams along ``row`` and ``column`` (Fig. 7.16a, b).

        Parameters
        ----------
        row, column : int
            Grid row (``x_param`` varies) and column (``y_param`` varies).
        ax : array of 2 matplotlib Axes, optional
            Axes to draw into; a new figure when omitted.
        **kwargs
            Passed to :func:`leadscrew.plotting.bifurcation.plot_poincare_lines`.

        Returns
        -------
        PlotHandle
        """
        from .plotting.bifurcation import plot_poincare_lines

        return plot_poincare_lines([self.row(row), self.column(column)], ax=ax, **kwargs)


def amplitude_map(model: LeadScrewModel, x: tuple[str, ArrayLike], y: tuple[str, ArrayLike], *,
                  t_end: float = 4.0, discard: float = 1.0, ic: Mapping[str, float] | None = None,
                  friction: str = "book", rtol: float = 1e-8, atol: float = 1e-10,
                  out_dir: str | Path | None = None, workers: int | None = None, scheduler: Any = None,
                  retry_failed: bool = False, timeout_s: float | None = None, progress: bool = True,
                  options: Mapping[str, Any] | None = None) -> AmplitudeMap:
    """Simulate the drive over a grid of two parameters (Fig. 7.15).

    Parameters
    ----------
    model : LeadScrewModel
        Model with a single drive; the other parameters stay at its values.
    x, y : (str, array_like)
        Parameter name and strictly increasing values [its unit] of each axis, e.g.
        ``("c", np.geomspace(1e-5, 1e-3, 12))`` [N m s/rad].
    t_end : float, [s]
        Simulated time (Fig. 7.15: 4 s).
    discard : float, [s]
        Transient discarded (Fig. 7.15: the first second).
    ic : mapping of str to float, optional
        Initial deviation by state name [rad, rad/s]; Fig. 7.15 starts from
        y1' = y2' = -Omega/10.
    friction, rtol, atol, out_dir, workers, scheduler, retry_failed, progress, options
        As in :func:`bifurcation`.
    timeout_s : float, optional, [s]
        Wall-time limit of one point, as in :func:`bifurcation`.

    Returns
    -------
    AmplitudeMap
    """
    (xp, xv), (yp, yv) = x, y
    if xp == yp:
        raise ParameterError("y", f"the two axes must be different parameters, both are {xp!r}")
    settings = _settings(model, t_end=t_end, discard=discard, ic=ic, friction=friction, rtol=rtol,
                         atol=atol, options=options)
    spec = _spec("amplitude_map", model, [(yp, _axis(model, yp, yv)), (xp, _axis(model, xp, xv))], settings)
    records, kept = _compute(spec, out_dir, workers=workers, scheduler=scheduler, retry_failed=retry_failed,
                             timeout_s=timeout_s, progress=progress)
    return _map_result(spec, records, kept)


def _map_result(spec: dict, records: Sequence, out_dir: Path | None) -> AmplitudeMap:
    (yp, yv), (xp, xv) = spec["axes"]
    xs, ys = np.asarray(xv, dtype=float), np.asarray(yv, dtype=float)
    shape = (ys.size, xs.size)
    cols = _columns(records)
    poincare = np.empty(shape, dtype=object)
    errors = np.empty(shape, dtype=object)
    for k, (p, e) in enumerate(zip(cols["poincare"], cols["errors"], strict=True)):
        poincare.flat[k], errors.flat[k] = p, e
    fx, fy = _fine(xs, _LINEAR_MAP_POINTS), _fine(ys, _LINEAR_MAP_POINTS)
    return AmplitudeMap(
        model=spec["model"], drive=Drive(**{**spec["drive"], xp: xs[0], yp: ys[0]}), x_param=xp, y_param=yp,
        x_unit=UNITS[xp], y_unit=UNITS[yp], x_values=xs, y_values=ys,
        **{k: cols[k].reshape(shape) for k in _SCALARS}, poincare=poincare, errors=errors,
        spectral_abscissa=_abscissa(spec, xp, xs, yp, ys), linear_x_values=fx, linear_y_values=fy,
        linear_abscissa=_abscissa(spec, xp, fx, yp, fy), settings=spec["settings"], out_dir=out_dir,
    )


# ------------------------------------------------------------------------ load
def load_sweep(out_dir: str | Path) -> BifurcationResult | AmplitudeMap:
    """Read a bifurcation sweep or amplitude map back from its directory (no simulation).

    Parameters
    ----------
    out_dir : str or Path
        The sweep's output directory.

    Notes
    -----
    Points not computed yet (an interrupted sweep) appear as failed with the error
    "not computed"; run the sweep again with the same directory to finish it.

    Raises
    ------
    ParameterError
        ``out_dir`` holds no sweep of this module.
    """
    spec = SweepStore.read_spec(out_dir)
    build = {"bifurcation": _bifurcation_result, "amplitude_map": _map_result}.get(spec.get("kind"))
    if build is None:
        raise ParameterError("out_dir", f"{out_dir} holds a {spec.get('kind')!r} sweep, not a bifurcation "
                             "or an amplitude map")
    store = SweepStore(out_dir, spec)
    return build(spec, [store.get(p) for p in _points(spec)], Path(out_dir))
