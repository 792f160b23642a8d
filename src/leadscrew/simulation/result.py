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
from . import _hermite as hermite

__all__ = ["SimulationResult", "Event", "Status", "MODE_NAMES"]

#: Mode codes stored per sample: the slip mode sigma (+1, -1), or 0 when stuck.
MODE_NAMES = {1: "slip+", -1: "slip-", 0: "stick"}

#: A motion whose kept window varies by at most this many absolute tolerances (atol) has
#: decayed: what is left is integration error, with no frequency to measure.
DECAYED_ATOLS = 100.0


class Status:
    """Termination codes of a run (:attr:`SimulationResult.status`).

    Attributes
    ----------
    SUCCESS : int
        0: ``t_end`` reached.
    MAX_EVENTS : int
        1: ``max_events`` mode switches reached.
    BUDGET : int
        2: the step budget ``max_steps`` or the wall-time budget ``max_wall_s`` spent.
    SOLVER_FAILED : int
        -1: IDAS failed.
    INCONSISTENT : int
        -2: a kinematic-constraint inconsistency (no or more than one consistent mode).
    ZENO : int
        -3: an accumulation of mode switches (Zeno-like chattering).
    """

    SUCCESS = 0
    MAX_EVENTS = 1
    BUDGET = 2
    SOLVER_FAILED = -1
    INCONSISTENT = -2
    ZENO = -3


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
    coordinates : tuple of str
        Names of the physical coordinates, the columns of ``q``, ``v`` and ``a``
        ("theta" [rad], "x", "x1" [m]).
    state_names : tuple of str
        Names of the columns of ``y`` (the model's deviation coordinates).
    t : ndarray, shape (M,), [s]
        Sample times.
    y, ydot : ndarray, shape (M, n_states)
        Deviations from steady sliding (the chapter's y) and their rates [rad, rad/s
        or m, m/s; rates per s].
    q, v, a : ndarray, shape (M, n)
        Physical coordinates (``coordinates``) [rad or m], their rates [per s] and
        accelerations [per s^2].
    N : ndarray, shape (M,), [N]
        Normal contact force.
    friction : ndarray, shape (M,), [N]
        Thread friction force F_f (``mu sigma N`` in slip, the stick force when stuck).
    mode : ndarray of int8, shape (M,)
        +1 slip+, -1 slip- (the slip mode sigma), 0 stick (:data:`MODE_NAMES`).
    events : tuple of Event
        The mode switches (time [s], from, to).
    stats : dict
        Solver statistics (``backend``, integrator calls, steps: IDAS steps or
        closed-form output intervals, segments, samples) and the options of the run
        (friction, mu_s, rtol, atol); on the exact and IDAS backends also ``grazes``
        and ``graze_times_s`` [s], the grazing contacts (phases too short to be
        events, see docs/physics.rst "Grazing contacts in a simulation") and when
        they begin.
    success : bool
        True when the run reached ``t_end``.
    status : int
        A :class:`Status` code: 0 success, 1 max_events reached, 2 step or wall-time
        budget spent, -1 solver failure, -2 kinematic-constraint inconsistency, -3
        accumulation of events.
    message : str
        What happened; on failure when, in which mode and at which state.
    wall_s : float, [s]
        Wall time of the run.
    backend : str
        The backend that ran: "exact" (affine modes in closed form, located mode
        switches), "idas" (the same mode logic on IDAS) or "regularized" (smooth
        friction law).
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
    backend: str = "exact"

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

        Parameters
        ----------
        discard : float, [s]
            Samples before this time are left out (transient).
        of : str, optional
            The state analysed (default y1 [rad]).

        Returns
        -------
        f_hz : ndarray, shape (K,), [Hz]
            Frequencies.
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

    def decayed(self, discard: float = 2.0, *, of: str = "y1") -> bool:
        """True when the motion of ``of`` has decayed to steady sliding in the kept window.

        Decayed means that ``of`` varies by at most ``DECAYED_ATOLS`` = 100 absolute
        tolerances of the run (peak to peak): what is left is integration error.

        Parameters
        ----------
        discard : float, [s]
            Samples before this time are left out (transient).
        of : str, optional
            The state tested (default y1 [rad]).
        """
        keep = self._kept(discard)
        values = self.y[keep, self._index(of)]
        floor = DECAYED_ATOLS * float(self.stats.get("atol", 0.0))
        return bool(values.size) and float(np.ptp(values)) <= floor

    def dominant_frequency(self, discard: float = 2.0, *, of: str = "y1") -> float:
        """Frequency of the largest peak of :meth:`spectrum` [Hz] (parabolic interpolation on log amplitude).

        A motion that still decays in the kept window (stable steady sliding) gives
        the frequency of its decaying oscillation (the peak is broadened by the decay);
        one that has decayed to the integration error (:meth:`decayed`) has no
        frequency: NaN (printed as null by ``leadscrew simulate --json``).

        Parameters
        ----------
        discard : float, [s]
            Samples before this time are left out (transient).
        of : str, optional
            The state analysed (default y1 [rad]).
        """
        if self.decayed(discard, of=of):
            return float("nan")
        return self._peak_frequency(discard, of)

    def _peak_frequency(self, discard: float, of: str) -> float:
        """The peak of :meth:`spectrum` [Hz] (NaN without one), decayed or not."""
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
        """Largest |y1| in the kept window [rad] (NaN when the window holds no sample).

        Parameters
        ----------
        discard : float, [s]
            Samples before this time are left out (transient).
        """
        keep = self._kept(discard)
        return float(np.max(np.abs(self.y[keep, 0]))) if keep.any() else float("nan")

    def mean_amplitude(self, discard: float = 1.0) -> float:
        """Averaged amplitude of y1 (Fig. 7.15) [rad]: mean |y1| at its extrema (y1' = 0) after discard.

        Falls back to :meth:`amplitude` when y1 has no extremum in the window.

        Parameters
        ----------
        discard : float, [s]
            Extrema before this time are left out (transient).
        """
        peaks = self.poincare(discard)
        return float(np.mean(np.abs(peaks))) if peaks.size else self.amplitude(discard)

    def stick_fraction(self, discard: float = 2.0) -> float:
        """Fraction of the kept time spent stuck [-] (NaN for an empty window).

        Parameters
        ----------
        discard : float, [s]
            Time before this is left out (transient).
        """
        t = self.t
        dt = np.diff(t)
        lo = np.maximum(t[:-1], discard)
        span = np.clip(t[1:] - lo, 0.0, dt)
        total = span.sum()
        return float(span[self.mode[:-1] == 0].sum() / total) if total > 0 else float("nan")

    def summary(self, discard: float = 2.0) -> dict[str, Any]:
        """The numbers of the CLI's JSON (and the sweeps) for one kept window.

        Parameters
        ----------
        discard : float, [s]
            Start of the kept window (the transient before it is left out).

        Returns
        -------
        dict
            The keys of :meth:`motion_summary`, then ``n_events``, ``wall_s`` [s],
            ``success``, ``status``, ``message``; then
            ``contact_force_min_N``, ``contact_force_max_N`` [N],
            ``flank_reversal_fraction`` [-] (:meth:`contact_force_range`,
            :meth:`flank_reversal_fraction`), ``amplitude_about_mean_rad`` [rad],
            ``nut_amplitude_m`` [m] (:meth:`amplitude_about_mean`,
            :meth:`nut_amplitude`), ``regularity`` ("period-k", "irregular",
            "decayed" or "no maxima"), ``period`` (k or None) and ``distinct_maxima``
            (:meth:`regularity`).
        """
        return {
            **self.motion_summary(discard),
            "n_events": len(self.events),
            "wall_s": self.wall_s,
            "success": self.success,
            "status": self.status,
            "message": self.message,
            **self._contact_and_regularity(discard),
        }

    def motion_summary(self, discard: float = 2.0) -> dict[str, Any]:
        """The numbers of the motion in one kept window, the first keys of :meth:`summary`.

        What a sweep point stores (the rest of :meth:`summary` is not computed).

        Parameters
        ----------
        discard : float, [s]
            Start of the kept window, as in :meth:`summary`.

        Returns
        -------
        dict
            ``dominant_frequency_hz`` [Hz] (NaN when :meth:`decayed`),
            ``amplitude_rad``, ``mean_amplitude_rad`` [rad], ``poincare`` (list of y1
            [rad] at y1' = 0), ``stick_fraction`` [-] and ``decayed``.
        """
        # each analysis once (dominant_frequency and mean_amplitude repeat decayed and poincare)
        peaks, decayed, amplitude = self.poincare(discard), self.decayed(discard), self.amplitude(discard)
        return {
            "dominant_frequency_hz": float("nan") if decayed else self._peak_frequency(discard, "y1"),
            "amplitude_rad": amplitude,
            "mean_amplitude_rad": float(np.mean(np.abs(peaks))) if peaks.size else amplitude,
            "poincare": peaks.tolist(),
            "stick_fraction": self.stick_fraction(discard),
            "decayed": decayed,
        }

    # --------------------------------------------------------------- output
    def plot(self, kind: str = "time", ax: Any = None, *, discard: float = 0.0, **kw: Any):
        """Plot time histories, the phase portrait (y1' vs y1) or the spectrum.

        Parameters
        ----------
        kind : {"time", "phase", "spectrum"}
            Which figure: :func:`~leadscrew.plotting.simulation.plot_time`,
            :func:`~leadscrew.plotting.simulation.plot_phase` or
            :func:`~leadscrew.plotting.simulation.plot_spectrum`.
        ax : matplotlib axes, optional
            Axes to draw on (a pair for "time"); default a new figure.
        discard : float, [s]
            Leave out samples before this time.
        **kw
            Passed on to the plot function (line properties; ``title`` for "phase").

        Returns
        -------
        PlotHandle
            Figure, axes and lines.
        """
        from ..plotting import simulation as plots

        funcs = {"time": plots.plot_time, "phase": plots.plot_phase, "spectrum": plots.plot_spectrum}
        if kind not in funcs:
            raise ParameterError("kind", f"must be one of {', '.join(funcs)}, got {kind!r}")
        return funcs[kind](self, ax=ax, discard=discard, **kw)

    def save(self, path: str | Path) -> Path:
        """Write the arrays and the metadata to a compressed NumPy archive.

        Parameters
        ----------
        path : str or Path
            File name; ``.npz`` is appended when missing (NumPy's rule).

        Returns
        -------
        Path
            The file written. Arrays carry their unit in the name (``t_s``, ``N_N``,
            ``friction_N``, ``event_time_s``); ``meta`` holds the JSON metadata.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {"model": self.model, "drive": self.drive.given(), "state_names": self.state_names,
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

    # ---------------------------------- contact force, nut motion, regularity
    def _window(self, discard: float) -> tuple[NDArray, NDArray]:
        """Sample indices of the kept window and the time each sample stands for [s] (left rule)."""
        t = self.t
        dt = np.diff(t)
        lo = np.maximum(t[:-1], discard)
        return np.flatnonzero(self._kept(discard)), np.clip(t[1:] - lo, 0.0, dt)

    def contact_force_range(self, discard: float = 2.0) -> tuple[float, float]:
        """Smallest and largest normal contact force N in the kept window [N].

        The models assume a bilateral thread contact without backlash: N < 0 means the
        nut bears on the other flank of the thread (or, with backlash, lifts off), which
        the models do not describe (docs/physics.rst, "Assumptions").

        Parameters
        ----------
        discard : float, [s]
            Samples before this time are left out (transient).

        Returns
        -------
        (float, float), [N]
            ``(min N, max N)``; NaN for an empty window.
        """
        keep = self._kept(discard)
        if not keep.any():
            return float("nan"), float("nan")
        n = self.N[keep]
        return float(n.min()), float(n.max())

    def flank_reversal_fraction(self, discard: float = 2.0) -> float:
        """Fraction of the kept time with a negative contact force, N < 0 [-].

        Time-weighted like :meth:`stick_fraction` (each sample stands for the time to
        the next one); NaN for an empty window.

        Parameters
        ----------
        discard : float, [s]
            Time before this is left out (transient).
        """
        _, span = self._window(discard)
        total = span.sum()
        return float(span[self.N[:-1] < 0].sum() / total) if total > 0 else float("nan")

    def _time_mean(self, values: NDArray, discard: float) -> float:
        """Time average of a sampled quantity over the kept window (left rule)."""
        _, span = self._window(discard)
        total = span.sum()
        return float((span * values[:-1]).sum() / total) if total > 0 else float("nan")

    def amplitude_about_mean(self, discard: float = 2.0) -> float:
        """Largest deviation of y1 from its time average in the kept window [rad].

        A stick-slip motion does not oscillate about steady sliding: y1 has a mean
        offset (the screw lags while stuck), so this is the vibration amplitude,
        whereas :meth:`amplitude` (the largest |y1|) includes the offset.

        Parameters
        ----------
        discard : float, [s]
            Samples before this time are left out (transient).
        """
        keep = self._kept(discard)
        if not keep.any():
            return float("nan")
        y1 = self.y[:, 0]
        return float(np.max(np.abs(y1[keep] - self._time_mean(y1, discard))))

    def nut_deviation(self) -> NDArray:
        """Axial nut position minus its steady translation ``rm tan(lam) Omega t`` [m], per sample.

        The nut position is the coordinate ``x`` (thread and 3-DOF models) or, for the
        support model (rigid threads), ``x1 + rm tan(lam) theta``; its steady offset is
        not subtracted.

        Returns
        -------
        ndarray, shape (M,), [m]
        """
        d = self.drive
        tl = float(d.tan_lam)
        if "x" in self.coordinates:
            x = self.q[:, self.coordinates.index("x")]
        else:
            x = self.q[:, self.coordinates.index("x1")] + float(d.rm) * tl * self.q[:, 0]
        return x - float(d.rm) * tl * float(d.Omega) * self.t

    def nut_amplitude(self, discard: float = 2.0) -> float:
        """Largest axial deviation of the nut from its mean motion in the kept window [m].

        Parameters
        ----------
        discard : float, [s]
            Samples before this time are left out (transient).
        """
        keep = self._kept(discard)
        if not keep.any():
            return float("nan")
        x = self.nut_deviation()
        return float(np.max(np.abs(x[keep] - self._time_mean(x, discard))))

    def regularity(self, discard: float = 2.0, *, rtol: float = 1e-3, max_period: int = 8) -> dict[str, Any]:
        """Period-1, period-k or irregular, from the maxima of y1 (the Poincare section y1' = 0).

        The maxima of y1 in time order (:meth:`poincare` with ``direction=-1``) repeat
        every k crossings for a period-k motion (the chapter's bifurcation diagrams,
        Figs. 7.9 and 7.14, count these points). The smallest ``k <= max_period`` with
        ``|p[i + k] - p[i]| <= tol`` for all i is the period, with
        ``tol = rtol * ptp(y1) + 100 atol``; without one the motion is irregular
        (quasi-periodic or chaotic, or not yet settled).

        Parameters
        ----------
        discard : float, [s]
            Maxima before this time are left out (transient).
        rtol : float, optional
            Tolerance relative to the peak-to-peak range of y1 in the window.
        max_period : int, optional
            The largest period classified as period-k.

        Returns
        -------
        dict
            ``regularity``: "period-k" (k an integer), "irregular", "decayed"
            (:meth:`decayed`) or "no maxima" (fewer than ``2 max_period`` maxima to
            judge: the window is too short); ``period``: k or None; ``distinct_maxima``:
            the number of values of the maxima that differ by more than ``tol``;
            ``maxima``: how many maxima the window holds.
        """
        keep = self._kept(discard)
        peaks = self.poincare(discard, direction=-1)
        out: dict[str, Any] = {"regularity": "no maxima", "period": None, "distinct_maxima": 0,
                               "maxima": int(peaks.size)}
        if self.decayed(discard):
            return out | {"regularity": "decayed"}
        if not keep.any() or peaks.size == 0:
            return out
        tol = rtol * float(np.ptp(self.y[keep, 0])) + DECAYED_ATOLS * float(self.stats.get("atol", 0.0))
        out["distinct_maxima"] = int(1 + np.sum(np.diff(np.sort(peaks)) > tol))
        if peaks.size < 2 * max_period:
            return out
        for k in range(1, max_period + 1):
            if np.max(np.abs(peaks[k:] - peaks[:-k])) <= tol:
                return out | {"regularity": f"period-{k}", "period": k}
        return out | {"regularity": "irregular"}

    def _contact_and_regularity(self, discard: float) -> dict[str, Any]:
        """The keys :meth:`summary` adds for the contact force, the nut and the regularity."""
        lo, hi = self.contact_force_range(discard)
        reg = self.regularity(discard)
        return {"contact_force_min_N": lo, "contact_force_max_N": hi,
                "flank_reversal_fraction": self.flank_reversal_fraction(discard),
                "amplitude_about_mean_rad": self.amplitude_about_mean(discard),
                "nut_amplitude_m": self.nut_amplitude(discard),
                "regularity": reg["regularity"], "period": reg["period"],
                "distinct_maxima": reg["distinct_maxima"]}
