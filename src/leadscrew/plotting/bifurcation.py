"""Figures of the nonlinear sweeps: bifurcation diagrams (Figures 7.9, 7.11, 7.13), amplitude map, lines."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._grid import is_log_spaced
from ._base import PlotHandle, new_axes

__all__ = ["plot_bifurcation", "plot_amplitude_map", "plot_poincare_lines", "decaying"]

_GREY = "0.55"
#: [rad] Below this max |y1| the motion has decayed to steady sliding and has no frequency.
_MIN_AMPLITUDE = 1e-6
_SHADE = "0.92"


#: A motion whose two-sided Poincare points shrink by this factor from the first to the last
#: quarter of the kept window is a decaying transient, not a steady-state vibration.
_DECAY_RATIO = 0.8


def decaying(result: Any) -> np.ndarray:
    """Which points of a sweep are decaying transients rather than steady-state vibration.

    A point is decaying when steady sliding is linearly stable there (outside the sweep's
    unstable intervals) and its Poincare values (in time order) shrink: the mean of
    ``|y1|`` over the last quarter of them is below ``0.8`` times that over the first
    quarter (at least 8 values). Near a stability boundary steady sliding decays slowly
    (Re lambda of a few 1/s), so after the discarded transient the motion is still there
    and would otherwise look like a vibration. (Where steady sliding is unstable, a
    shrinking motion is settling on another vibration, not decaying.)

    Parameters
    ----------
    result : BifurcationResult
        The sweep (its ``poincare`` arrays, in time order).

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    out = np.zeros(len(result.poincare), dtype=bool)
    unstable = [(float(lo), float(hi)) for lo, hi in result.linear.unstable]
    for i, (v, p) in enumerate(zip(result.values, result.poincare, strict=True)):
        if any(lo <= v <= hi for lo, hi in unstable):
            continue
        q = np.abs(np.asarray(p, dtype=float))
        k = q.size // 4
        if q.size >= 8 and q[:k].mean() > 0:
            out[i] = q[-k:].mean() < _DECAY_RATIO * q[:k].mean()
    return out


def _poincare(ax: Any, result: Any, *, markersize: float = 1.5, color: str = "k") -> Any:
    """Draw the two-sided Poincare bifurcation diagram of one BifurcationResult.

    Decaying transients (:func:`decaying`) are drawn light grey and keyed; the steady-state
    points in ``color``.
    """
    fading = decaying(result)

    def points(mask):
        sel = [(v, p) for v, p, m in zip(result.values, result.poincare, mask, strict=True) if m]
        x = np.concatenate([np.full(p.size, v) for v, p in sel]) if sel else np.zeros(0)
        y = np.concatenate([p for _, p in sel]) if sel else np.zeros(0)
        return x, y

    (line,) = ax.plot(*points(~fading), ".", color=color, markersize=markersize, linestyle="none",
                      label="y1 at y1' = 0, steady state")
    if fading.any():
        ax.plot(*points(fading), ".", color="0.72", markersize=markersize, linestyle="none",
                label="decaying transient")
    bad = ~result.success
    if bad.any():
        ax.plot(result.values[bad], np.zeros(bad.sum()), "x", color="tab:red", label="failed point")
    ax.set_ylabel("y1 at y1' = 0 [rad]")
    ax.set_xscale("log" if is_log_spaced(result.values) else "linear")
    return line


def _keys(ax: Any, result: Any) -> None:
    """Legend of a Poincare panel: its point kinds and the grey band where it has one."""
    from matplotlib.patches import Patch

    handles, labels = ax.get_legend_handles_labels()
    if result.linear.unstable:
        handles.append(Patch(color=_SHADE, lw=0))
        labels.append("steady sliding unstable (linear)")
    ax.legend(handles, labels, loc="best", fontsize="small", markerscale=4)


def _shade_unstable(ax: Any, intervals: Sequence[tuple[float, float]]) -> None:
    for lo, hi in intervals:
        ax.axvspan(lo, hi, color=_SHADE, zorder=0, linewidth=0)


def plot_bifurcation(result: Any, ax: Any = None, *, markersize: float = 1.5, title: str | None = None
                     ) -> PlotHandle:
    """Figs. 7.9, 7.11, 7.13: Poincare diagram, frequencies, real parts of the eigenvalues.

    The dominant frequency is drawn where the motion has not decayed (max |y1| above
    1e-6 rad).

    Parameters
    ----------
    result : BifurcationResult
    ax : array of 3 matplotlib Axes, optional
        Axes for panels (a), (b), (c); a new figure when omitted.
    markersize : float
        Size of the Poincare points [pt].
    title : str, optional
        Figure title (suptitle of a new figure).

    Returns
    -------
    PlotHandle
        ``lines``: the Poincare points, the dominant-frequency line, then the
        eigenfrequency and real-part curves.
    """
    fig, axes = new_axes(ax, nrows=3, figsize=(7.0, 8.5), sharex=True)
    a, b, c = axes.flat
    lin = result.linear
    for axx in (a, b, c):
        _shade_unstable(axx, lin.unstable)
    lines = [_poincare(a, result, markersize=markersize)]
    _keys(a, result)
    a.set_title("(a) two-sided Poincaré bifurcation diagram", fontsize="medium")

    fading = decaying(result)
    vibrating = (result.amplitude_rad > _MIN_AMPLITUDE) & ~fading
    (dom,) = b.plot(result.values, np.where(vibrating, result.dominant_frequency_hz, np.nan), "k.-",
                    markersize=3, linewidth=0.8, label="dominant frequency of y1 (steady state)")
    lines.append(dom)
    if fading.any():
        lines += b.plot(result.values[fading], result.dominant_frequency_hz[fading], "o", mfc="none",
                        mec="0.6", markersize=3, linestyle="none", label="frequency of a decaying transient")
    freq = lin.frequencies_hz  # conjugate branches coincide
    for k in range(freq.shape[1]):
        lines += b.plot(lin.values, freq[:, k], "--", color=_GREY, linewidth=1.0,
                        label="damped eigenfrequencies" if k == 0 else None)
    b.set_ylabel("frequency [Hz]")
    b.legend(loc="best", fontsize="small")
    b.set_title("(b) frequency of the steady-state vibration", fontsize="medium")

    for k in range(lin.real_parts.shape[1]):
        lines += c.plot(lin.values, lin.real_parts[:, k], "-", color="k", linewidth=1.0,
                        label="Re λ of the modes" if k == 0 else None)
    c.axhline(0.0, color=_GREY, linewidth=0.8)
    c.legend(loc="best", fontsize="small")
    c.set_ylabel("Re λ [1/s]")
    c.set_xlabel(f"{result.param} [{result.unit}]")
    c.set_title("(c) real parts of the eigenvalues of the linear model", fontsize="medium")
    if result.values.size > 1:
        c.set_xlim(result.values[0], result.values[-1])
    if title and ax is None:
        fig.suptitle(title)
    return PlotHandle(fig, axes, lines)


def _edges(v: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges around grid values (geometric midpoints on a log axis)."""
    w = np.log(v) if log else v
    mid = 0.5 * (w[1:] + w[:-1])
    e = np.concatenate([[2 * w[0] - mid[0]], mid, [2 * w[-1] - mid[-1]]]) if v.size > 1 else w + [-0.5, 0.5]
    return np.exp(e) if log else e


def plot_amplitude_map(amap: Any, ax: Any = None, *, row: int | None = None, column: int | None = None,
                       cmap: str = "viridis", title: str | None = None) -> PlotHandle:
    """Fig. 7.15: averaged amplitude of y1 over two parameters, log axes, colour bar in rad.

    Parameters
    ----------
    amap : AmplitudeMap
    ax : matplotlib Axes, optional
    row, column : int, optional
        Grid row / column to mark with a dashed line (the lines of Fig. 7.16).
    cmap : str
        Colour map.
    title : str, optional

    Returns
    -------
    PlotHandle
        ``lines``: the colour mesh, then the linear stability boundary (contour
        Re λ_max = 0, white) when the grid has one.
    """
    fig, axes = new_axes(ax, figsize=(6.8, 5.2))
    a = axes.flat[0]
    xs, ys = amap.x_values, amap.y_values
    xlog, ylog = is_log_spaced(xs), is_log_spaced(ys)
    mesh = a.pcolormesh(_edges(xs, xlog), _edges(ys, ylog), np.ma.masked_invalid(amap.mean_amplitude_rad),
                        cmap=cmap, shading="flat")
    cbar = fig.colorbar(mesh, ax=a)
    cbar.set_label("averaged amplitude of y1 [rad]")
    lines = [mesh]
    sa = amap.linear_abscissa
    if sa.size and sa.min() < 0 < sa.max():
        lines.append(a.contour(amap.linear_x_values, amap.linear_y_values, sa, levels=[0.0], colors="w",
                               linewidths=1.2, linestyles="-"))
    bad = np.array([[e is not None for e in r] for r in amap.errors])
    keys: list = []
    if bad.any():
        iy, ix = np.nonzero(bad)
        keys += [(a.plot(xs[ix], ys[iy], "x", color="tab:red")[0], "failed point")]
    if len(lines) > 1:
        from matplotlib.lines import Line2D

        keys.append((Line2D([], [], color="w", lw=1.2), "linear stability boundary (Re λ_max = 0)"))
    if row is not None:
        keys.append((a.axhline(ys[row], color="w", linestyle="--", linewidth=1.2),
                     f"{amap.y_param} = {ys[row]:.3g} {amap.y_unit}"))
    if column is not None:
        keys.append((a.axvline(xs[column], color="w", linestyle=":", linewidth=1.5),
                     f"{amap.x_param} = {xs[column]:.3g} {amap.x_unit}"))
    if keys:  # white lines: a dark key box so that they show
        a.legend([k for k, _ in keys], [t for _, t in keys], loc="lower left", fontsize="x-small",
                 facecolor="0.3", edgecolor="0.3", labelcolor="w", framealpha=0.85)
    a.set_xscale("log" if xlog else "linear")
    a.set_yscale("log" if ylog else "linear")
    a.set_xlabel(f"{amap.x_param} [{amap.x_unit}]")
    a.set_ylabel(f"{amap.y_param} [{amap.y_unit}]")
    a.set_title(title or "averaged amplitude of y1", fontsize="medium")
    return PlotHandle(fig, axes, lines)


def plot_poincare_lines(results: Sequence[Any], ax: Any = None, *, markersize: float = 1.5,
                        titles: Sequence[str] | None = None) -> PlotHandle:
    """Fig. 7.16: Poincare bifurcation diagrams of several one-parameter results side by side.

    Parameters
    ----------
    results : sequence of BifurcationResult
    ax : array of matplotlib Axes, optional
        One per result.
    markersize : float
        Size of the Poincare points [pt].
    titles : sequence of str, optional
        One title per panel; default says which parameter is held at which value.

    Returns
    -------
    PlotHandle
    """
    fig, axes = new_axes(ax, nrows=len(results), figsize=(7.0, 3.2 * len(results)))
    lines = []
    for k, (axx, res) in enumerate(zip(np.atleast_1d(axes).flat, results, strict=True)):
        lines.append(_poincare(axx, res, markersize=markersize))
        axx.set_xlabel(f"{res.param} [{res.unit}]")
        if titles is not None:
            axx.set_title(titles[k], fontsize="medium")
        _shade_unstable(axx, res.linear.unstable)
        _keys(axx, res)
    return PlotHandle(fig, axes, lines)
