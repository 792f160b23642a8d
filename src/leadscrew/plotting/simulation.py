"""Figures of simulation results: time histories, phase portraits (as Figures 7.10, 7.12, 7.14), spectrum."""

from __future__ import annotations

from typing import Any

import numpy as np

from ._base import PlotHandle, new_axes

__all__ = ["plot_time", "plot_phase", "plot_spectrum"]


def plot_time(res: Any, ax: Any = None, *, discard: float = 0.0, **kw: Any) -> PlotHandle:
    """y1 [rad] and the normal force N [N] against time, stick intervals drawn bold.

    Parameters
    ----------
    res : SimulationResult
        The run to draw.
    ax : pair of matplotlib axes, optional
        Axes for y1 and N; default a new figure with two rows.
    discard : float, [s]
        Start of the plotted window.
    **kw
        Line properties of the y1 curve.

    Returns
    -------
    PlotHandle
        Figure, axes and lines.
    """
    fig, axes = new_axes(ax, nrows=2, figsize=(7.0, 5.0))
    a0, a1 = axes.flat[0], axes.flat[1]
    keep = res.t >= discard
    t = res.t[keep]
    lines = a0.plot(t, res.y[keep, 0], lw=0.8, **kw)
    lines += a1.plot(t, res.N[keep], lw=0.8, color="C1")
    stuck = np.where(res.mode[keep] == 0, 1.0, np.nan)
    if np.any(stuck == 1):
        lines += a0.plot(t, res.y[keep, 0] * stuck, lw=2.0, color="k", label="stick")
        a0.legend(loc="upper right")
    a0.set_ylabel("y1 [rad]")
    a1.set_ylabel("N [N]")
    a1.set_xlabel("t [s]")
    a0.set_title(f"{res.model}: time history ({len(res.events)} mode switches)")
    return PlotHandle(fig, axes, lines)


def plot_phase(res: Any, ax: Any = None, *, discard: float = 0.0, title: str | None = None,
               **kw: Any) -> PlotHandle:
    """Phase portrait y1' [rad/s] against y1 [rad] in the style of Figs. 7.10, 7.12 and 7.14.

    Stick segments lie on the line y1' = -Omega (dashed).

    Parameters
    ----------
    res : SimulationResult
        The run to draw.
    ax : matplotlib axes, optional
        Default a new figure.
    discard : float, [s]
        Leave out the transient before this time.
    title : str, optional
        Axes title; default the drive's m, c, cc, kc and the window.
    **kw
        Line properties of the trajectory (default thin black).

    Returns
    -------
    PlotHandle
        Figure, axes and lines.
    """
    fig, ax_ = new_axes(ax, figsize=(5.5, 4.5))
    a = ax_.flat[0]
    rate = res.state_names.index(res.screw_rate_name)
    keep = res.t >= discard
    kw.setdefault("lw", 0.6)
    kw.setdefault("color", "k")
    lines = a.plot(res.y[keep, 0], res.y[keep, rate], **kw)
    omega = float(res.drive.Omega)
    lines.append(a.axhline(-omega, ls="--", lw=0.6, color="0.5"))
    a.set_xlabel("y1 [rad]")
    a.set_ylabel("dy1/dt [rad/s]")
    d = res.drive
    a.set_title(title or f"m={d.m:g}, c={d.c:g}, cc={d.cc:g}, kc={d.kc:g} (t >= {discard:g} s)")
    return PlotHandle(fig, ax_, lines)


def plot_spectrum(res: Any, ax: Any = None, *, discard: float = 2.0, **kw: Any) -> PlotHandle:
    """Amplitude spectrum of y1 over the kept window, the dominant frequency marked.

    Parameters
    ----------
    res : SimulationResult
        The run to analyse (:meth:`~leadscrew.simulation.SimulationResult.spectrum`).
    ax : matplotlib axes, optional
        Default a new figure.
    discard : float, [s]
        Start of the analysed window.
    **kw
        Line properties of the spectrum.

    Returns
    -------
    PlotHandle
        Figure, axes and lines.
    """
    fig, ax_ = new_axes(ax, figsize=(6.0, 4.0))
    a = ax_.flat[0]
    f, A = res.spectrum(discard)
    lines = a.semilogy(f, np.maximum(A, 1e-12), lw=0.8, **kw)
    fd = res.dominant_frequency(discard)
    if np.isfinite(fd):
        lines.append(a.axvline(fd, ls="--", color="C3", lw=0.8, label=f"{fd:.4g} Hz"))
        a.legend()
    a.set_xlim(0, min(f[-1] if f.size else 1.0, 10 * fd if np.isfinite(fd) else 1e3))
    a.set_xlabel("f [Hz]")
    a.set_ylabel("amplitude of y1 [rad]")
    return PlotHandle(fig, ax_, lines)
