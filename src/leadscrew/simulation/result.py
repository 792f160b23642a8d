"""The result of a simulation and its analysis: Poincare section, spectrum, amplitude, stick time."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import ParameterError
from ..params import Drive, unknown_name_error
from . import hermite

__all__ = ["SimulationResult", "Event"]


class Event(NamedTuple):
    """One mode switch: time [s], the mode left and the mode entered ("slip+", "slip-", "stick")."""

    time: float
    from_mode: str
    to_mode: str


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A nonlinear simulation of one drive (from :func:`leadscrew.simulation.simulate`).

    ``t`` is non-decreasing; at each mode switch the switching instant appears twice,
    once with the mode left and once with the mode entered (the friction force may
    jump there). Picklable; :meth:`summary` gives the small numbers.

    Attributes
    ----------
    model : str
        Model name ("threads", "supports", "3dof").
    drive : Drive
        The simulated drive.
    state_names : tuple of str
        Names of the columns of ``y`` (the model's deviation coordinates).
    t : ndarray, shape (M,)
        Sample times [s].
    y, ydot : ndarray, shape (M, n_states)
        Deviations from steady sliding (the chapter's y) and their rates [rad, rad/s
        or m, m/s; rates per s].
    q, v, a : ndarray, shape (M, n)
        Physical coordinates (``coordinates``), rates and accelerations.
    N : ndarray, shape (M,)
        Normal contact force [N].
    friction : ndarray, shape (M,)
        Thread friction force F_f [N] (``mu sigma N`` in slip, the stick force when stuck).
    mode : ndarray of int8, shape (M,)
        +1 slip+, -1 slip- (the slip mode sigma), 0 stick.
    events : tuple of Event
        The mode switches (time [s], from, to).
    stats : dict
        Solver statistics (integrator calls, steps, segments) and options.
    success : bool
        True when the run reached ``t_end``.
    status : int
        0 success, 1 max_events reached, -1 solver failure, -2 kinematic-constraint
        inconsistency, -3 accumulation of events.
    message : str
        What happened; on failure when, in which mode and at which state.
    wall_s : float
        Wall time of the run [s].
    """

    model: str
    drive: Drive
    coordinates: tuple[str, ...]
    state_names: tuple[str, ...]
    t: NDArray
    y: NDArray
    ydot: NDArray
    q: NDArray
    v: NDArray
    a: NDArray
    N: NDArray
    friction: NDArray
    mode: NDArray
    events: tuple[Event, ...]
    stats: dict = field(repr=False)
    success: bool = True
    status: int = 0
    message: str = ""
    wall_s: float = 0.0
    backend: str = "hybrid"

    def __repr__(self) -> str:
        return (f"SimulationResult(model={self.model!r}, t_end={self.t[-1] if self.t.size else 0:.4g} s, "
                f"samples={self.t.size}, events={len(self.events)}, success={self.success}, "
                f"message={self.message!r})")

    # ------------------------------------------------------------- helpers
    @property
    def screw_rate_name(self) -> str:
        """Name of the deviation of theta' (the default Poincare section variable)."""
        return "y2" if self.model == "3dof" else "y1dot"

    def _index(self, name: str) -> int:
        if name not in self.state_names:
            raise unknown_name_error(name, self.state_names, "state")
        return self.state_names.index(name)

    def _kept(self, discard: float) -> NDArray:
        if not discard >= 0:
            raise ParameterError("discard", f"must be >= 0 s, got {discard!r}")
        return self.t >= discard

    # ------------------------------------------------------------ analysis
    def poincare(self, discard: float = 2.0, section: tuple[str, float] | None = None, *,
                 of: str = "y1", direction: int = 0) -> NDArray:
        """Two-sided Poincare section: ``of`` at every crossing of the section (both directions).

        Parameters
        ----------
        discard : float, [s]
            Crossings before this time are dropped (transient).
        section : (str, float), optional
            State name and level; default ``(y1dot, 0.0)`` (``("y2", 0)`` for 3-DOF),
            the chapter's y1' = 0.
        of : str, optional
            The state whose values are returned (default y1 [rad]).
        direction : {0, 1, -1}, optional
            0 both directions (two-sided); +1 only upward, -1 only downward crossings
            (for y1' = 0: -1 gives the maxima of y1, +1 the minima).

        Returns
        -------
        ndarray, shape (n_crossings,)
            Values at the crossings, in time order (cubic Hermite interpolation
            between samples).
        """
        name, level = section if section is not None else (self.screw_rate_name, 0.0)
        j, k = self._index(name), self._index(of)
        t, y, yd = self.t, self.y, self.ydot
        f = y[:, j] - level
        keep = (t[1:] > t[:-1]) & (t[:-1] >= discard)
        cross = keep & (np.sign(f[:-1]) != np.sign(f[1:])) & (f[1:] != 0)
        if direction:
            cross &= np.sign(f[1:]) == np.sign(direction)
        i = np.nonzero(cross)[0]
        h = t[i + 1] - t[i]
        s = hermite.roots(y[i, j], y[i + 1, j], yd[i, j], yd[i + 1, j], h, level)
        return hermite.interpolate(s, h, y[i, k], y[i + 1, k], yd[i, k], yd[i + 1, k])

    def spectrum(self, discard: float = 2.0, *, of: str = "y1") -> tuple[NDArray, NDArray]:
        """Amplitude spectrum of ``of`` over the kept window (Hann window, uniform resampling).

        Returns
        -------
        f_hz : ndarray, shape (K,)
            Frequencies [Hz].
        amplitude : ndarray, shape (K,)
            Single-sided amplitude (units of ``of``), mean removed.
        """
        k = self._index(of)
        keep = self._kept(discard)
        t, y = self.t[keep], self.y[keep, k]
        if t.size < 8 or t[-1] - t[0] <= 0:
            return np.zeros(0), np.zeros(0)
        dt = np.median(np.diff(t)[np.diff(t) > 0])
        tu = np.arange(t[0], t[-1], dt)
        yu = np.interp(tu, t, y)
        yu = yu - yu.mean()
        win = np.hanning(tu.size)
        X = np.fft.rfft(yu * win)
        return np.fft.rfftfreq(tu.size, dt), 2 * np.abs(X) / win.sum()

    def dominant_frequency(self, discard: float = 2.0, *, of: str = "y1") -> float:
        """Frequency of the largest spectral peak [Hz] (parabolic interpolation on log amplitude)."""
        f, A = self.spectrum(discard, of=of)
        if f.size < 3 or not np.any(A[1:] > 0):
            return float("nan")
        i = 1 + int(np.argmax(A[1:]))
        if 1 < i < f.size - 1 and np.all(A[i - 1:i + 2] > 0):
            la, lb, lc = np.log(A[i - 1:i + 2])
            den = la - 2 * lb + lc
            off = 0.5 * (la - lc) / den if den != 0 else 0.0
            return float(f[i] + off * (f[1] - f[0]))
        return float(f[i])

    def amplitude(self, discard: float = 2.0) -> float:
        """Largest |y1| in the kept window [rad]."""
        keep = self._kept(discard)
        return float(np.max(np.abs(self.y[keep, 0]))) if keep.any() else float("nan")

    def mean_amplitude(self, discard: float = 1.0) -> float:
        """Averaged amplitude of y1 (Fig. 7.15) [rad]: mean |y1| at its extrema (y1' = 0) after discard.

        Falls back to :meth:`amplitude` when y1 has no extremum in the window.
        """
        peaks = self.poincare(discard)
        return float(np.mean(np.abs(peaks))) if peaks.size else self.amplitude(discard)

    def stick_fraction(self, discard: float = 2.0) -> float:
        """Fraction of the kept time spent stuck [-]."""
        t = self.t
        dt = np.diff(t)
        lo = np.maximum(t[:-1], discard)
        span = np.clip(t[1:] - lo, 0.0, dt)
        total = span.sum()
        return float(span[self.mode[:-1] == 0].sum() / total) if total > 0 else float("nan")

    def summary(self, discard: float = 2.0) -> dict[str, Any]:
        """The numbers of the CLI's JSON (and the sweeps) for one kept window."""
        return {
            "dominant_frequency_hz": self.dominant_frequency(discard),
            "amplitude_rad": self.amplitude(discard),
            "mean_amplitude_rad": self.mean_amplitude(discard),
            "poincare": self.poincare(discard).tolist(),
            "stick_fraction": self.stick_fraction(discard),
            "n_events": len(self.events),
            "wall_s": self.wall_s,
            "success": self.success,
            "status": self.status,
            "message": self.message,
        }

    # --------------------------------------------------------------- output
    def plot(self, kind: str = "time", ax: Any = None, *, discard: float = 0.0, **kw: Any):
        """Plot time histories, the phase portrait (y1' vs y1) or the spectrum.

        Parameters
        ----------
        kind : {"time", "phase", "spectrum"}
        ax : matplotlib axes, optional
        discard : float, [s]
            Leave out samples before this time.

        Returns
        -------
        PlotHandle
        """
        from ..plotting import simulation as plots

        funcs = {"time": plots.plot_time, "phase": plots.plot_phase, "spectrum": plots.plot_spectrum}
        if kind not in funcs:
            raise ParameterError("kind", f"must be one of {', '.join(funcs)}, got {kind!r}")
        return funcs[kind](self, ax=ax, discard=discard, **kw)

    def save(self, path: str | Path) -> Path:
        """Write the arrays and the metadata to ``path`` (.npz); returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {"model": self.model, "drive": self.drive.as_dict(), "state_names": self.state_names,
                "coordinates": self.coordinates, "success": self.success, "status": self.status,
                "message": self.message, "wall_s": self.wall_s, "backend": self.backend,
                "stats": self.stats}
        ev = np.array([e.time for e in self.events])
        np.savez_compressed(
            path, t_s=self.t, y=self.y, ydot=self.ydot, q=self.q, v=self.v, a=self.a, N_N=self.N,
            friction_N=self.friction, mode=self.mode, event_time_s=ev,
            event_from=np.array([e.from_mode for e in self.events], dtype="U6"),
            event_to=np.array([e.to_mode for e in self.events], dtype="U6"),
            meta=np.array(json.dumps(meta, default=float)),
        )
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")
