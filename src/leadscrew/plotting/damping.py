"""Figures of damper sizing: worst-case margin maps and the margin over the uncertainty box.

The functions draw the data they are given (arrays, the box and its scans); they know
nothing of the optimizer's result.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..params import UNITS
from ._base import PlotHandle, new_axes

if TYPE_CHECKING:  # pragma: no cover
    from ..design.box import UncertaintyBox, WorstCase

__all__ = ["plot_margin_map", "plot_design"]


def _label(name: str) -> str:
    return f"{name} [{UNITS[name]}]"


def plot_margin_map(x: ArrayLike, y: ArrayLike, margin: ArrayLike, *, ax: Any = None, xlabel: str = "",
                    ylabel: str = "", xlog: bool = False, ylog: bool = False, title: str | None = None,
                    marker: tuple[float, float] | None = None, marker_label: str | None = None,
                    colorbar_label: str = "decay margin alpha [1/s]", cmap: str = "RdBu",
                    limits: tuple[float, float] | None = None) -> PlotHandle:
    """A margin map: stable (alpha > 0, blue) and unstable (alpha < 0, red), with the boundary alpha = 0.

    Parameters
    ----------
    x, y : array_like, shape (nx,), (ny,)
        Axis values.
    margin : array_like, shape (nx, ny), [1/s]
        Decay margin ``-max Re(lambda)`` (``indexing="ij"``).
    ax : matplotlib.axes.Axes, optional
    xlabel, ylabel, title : str, optional
    xlog, ylog : bool, optional
        Logarithmic axes. Otherwise an axis keeps its scale: linear on new axes, or
        what the given ``ax`` was set to (``symlog`` for an axis that starts at 0, say:
        set it before the call, so that the contour labels are spaced as drawn).
    marker : (float, float), optional
        A point to mark (an optimum or a worst case).
    marker_label : str, optional
        Its legend label.
    colorbar_label : str, optional
    cmap : str, optional
        Diverging colormap, centred on alpha = 0 (a map of one sign uses "Blues" for
        stable, "Reds_r" for unstable, spread over its range).
    limits : (float, float), optional, [1/s]
        The colour scale's range (and that of the contour levels) instead of the map's
        own: several maps on one scale, so that a small spread of alpha is not drawn
        across the whole colour range. The star is drawn unclipped, and the axes are
        padded so that it lies inside them.

    Returns
    -------
    PlotHandle
    """
    from matplotlib.colors import Normalize, TwoSlopeNorm
    from matplotlib.ticker import MaxNLocator

    fig, axes = new_axes(ax)
    a = axes.flat[0]
    z = np.asarray(margin, dtype=float)
    zlo, zhi = float(np.nanmin(z)), float(np.nanmax(z))
    lo, hi = (zlo, zhi) if limits is None else (min(limits[0], zlo), max(limits[1], zhi))
    span = max(abs(lo), abs(hi), 1e-12)
    if lo < 0 < hi:
        norm = TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi)
    else:  # one sign only: spread the colours over the range, in the half of the map it belongs to
        norm = Normalize(vmin=lo, vmax=hi + 1e-9 * span)
        cmap = "Blues" if lo >= 0 else "Reds_r"
    # scales first: contour labels are placed (and spaced) in the drawn coordinates
    if xlog:
        a.set_xscale("log")
    if ylog:
        a.set_yscale("log")
    mesh = a.pcolormesh(x, y, z.T, cmap=cmap, norm=norm, shading="nearest")
    lines: list = [mesh]
    if zhi > zlo:
        levels = [v for v in MaxNLocator(7).tick_values(lo, hi) if zlo < v < zhi and v != 0.0]
        if levels:
            iso = a.contour(x, y, z.T, levels=levels, colors="0.25", linewidths=0.5)
            a.clabel(iso, fontsize="x-small", fmt="%.4g")
    if zlo < 0 < zhi:
        lines.append(a.contour(x, y, z.T, levels=[0.0], colors="k", linewidths=1.6))
    fig.colorbar(mesh, ax=a, label=colorbar_label)
    if marker is not None:
        _pad(a, np.asarray(x, dtype=float), np.asarray(y, dtype=float), xlog, ylog)
        lines += a.plot(*marker, marker="*", color="gold", markeredgecolor="k", markersize=14, linestyle="",
                        label=marker_label, clip_on=False, zorder=5)
        if marker_label:
            a.legend(loc="best", fontsize="small")
    a.set_xlabel(xlabel)
    a.set_ylabel(ylabel)
    if title:
        a.set_title(title, fontsize="medium")
    return PlotHandle(fig, axes, lines)


def _pad(a: Any, x: np.ndarray, y: np.ndarray, xlog: bool, ylog: bool, frac: float = 0.06) -> None:
    """Widen the axes by ``frac`` of their span on each side (in the drawn scale), for a marker on an edge."""
    for values, log, setter in ((x, xlog, a.set_xlim), (y, ylog, a.set_ylim)):
        lo, hi = float(values.min()), float(values.max())
        if log and lo > 0:
            r = (hi / lo) ** frac
            setter(lo / r, hi * r)
        elif hi > lo:
            d = frac * (hi - lo)
            setter(lo - d, hi + d)


def plot_design(box: UncertaintyBox, panels: Sequence[tuple[str, WorstCase]], ax: Any = None,
                **kwargs: Any) -> PlotHandle:
    """Decay margin over an uncertainty box for two designs, side by side.

    For two or more uncertain parameters the maps are over the first two (the worst
    over any others); for one, both margins are curves on one axes (the first dashed).
    The worst case of each design is marked, and its worst-case margin added to its label.

    Parameters
    ----------
    box : UncertaintyBox
        The box the scans cover (its names and log axes label the plot).
    panels : sequence of (str, WorstCase), length 2
        A label of each design (e.g. ``"nominal: c = 0.0002, cc = 100"``) and its dense
        scan of the box, left to right.
    ax : array of two matplotlib.axes.Axes (one for a single uncertain parameter), optional
    **kwargs
        Passed to :func:`plot_margin_map`; ``limits`` defaults to the range of both maps,
        so that the two designs share one colour scale (a design whose margin varies by
        a small fraction of that range over the box is labelled with its spread).

    Returns
    -------
    PlotHandle
    """
    panels = [(f"{label}\nworst-case alpha = {scan.margin:.4g} 1/s", scan) for label, scan in panels]
    if box.ndim == 1:
        fig, axes = new_axes(ax)
        a = axes.flat[0]
        lines = []
        for (label, scan), style in zip(panels, ("--", "-"), strict=True):
            lines += a.plot(scan.axes[0], scan.grid_margin, style, label=label.replace("\n", "; "))
            lines += a.plot(scan.point[0], scan.margin, "o", color=lines[-1].get_color())
        a.axhline(0.0, color="k", linewidth=0.8)
        a.set_xscale("log" if box.log[0] else "linear")
        a.set_xlabel(_label(box.names[0]))
        a.set_ylabel("decay margin alpha [1/s]")
        a.legend(fontsize="small")
        return PlotHandle(fig, axes, lines)
    fig, axes = new_axes(ax, ncols=2, figsize=(11.5, 4.6))
    lines = []
    maps = []
    for _, scan in panels:
        z = scan.grid_margin
        maps.append(z.min(axis=tuple(range(2, z.ndim))) if z.ndim > 2 else z)
    kwargs.setdefault("limits", (min(float(np.nanmin(z)) for z in maps),
                                 max(float(np.nanmax(z)) for z in maps)))
    for a, (title, scan), z in zip(axes.flat, panels, maps, strict=True):
        h = plot_margin_map(scan.axes[0], scan.axes[1], z, ax=a, xlabel=_label(box.names[0]),
                            ylabel=_label(box.names[1]), xlog=bool(box.log[0]), ylog=bool(box.log[1]),
                            title=title, marker=(scan.point[0], scan.point[1]), marker_label="worst case",
                            **kwargs)
        spread = float(np.nanmax(z) - np.nanmin(z))
        lo, hi = kwargs["limits"]
        if hi > lo and spread < 0.02 * (hi - lo):
            a.text(0.5, 0.5, f"alpha varies by only {spread:.2g} 1/s\nover the box", transform=a.transAxes,
                   ha="center", va="center", fontsize="small", bbox=dict(fc="white", ec="0.5", alpha=0.85))
        lines += h.lines
    return PlotHandle(fig, axes, lines)
