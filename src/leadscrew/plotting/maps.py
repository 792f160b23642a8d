"""Stability maps in the chapter's idiom: hatched or black-and-white regions, boundaries.

* ``style="hatch"`` (Figs. 7.1, 7.3): white background, the unstable region hatched,
  one hatch per mechanism (mode coupling ``////``, the (7.21)-type condition ``\\\\``,
  kinematic constraint ``xx``, negative friction slope ``||``), the boundary drawn as
  the zero contour of the exact Hurwitz quantity (:attr:`StabilityMap.margin`) and the
  line mu = tan(lam) when mu is an axis.
* ``style="bw"`` (Figs. 7.5, 7.7, 7.17b, 7.18): black stable, white unstable, the
  boundary red.
* ``style="mechanism"``: the unstable region filled with one colour per mechanism
  (:data:`MECHANISM_COLORS`; where two act, both are drawn translucent).

Every style keys every colour, hatch and line it draws in its legend. On request a map
also carries labelled contours of the growth rate (the spectral abscissa
:attr:`StabilityMap.abscissa`, in 1/s; ``contours=``) and a star at the design point,
the drive's own values of the two axes (``design=True``, as the command line draws).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ._base import PlotHandle, new_axes

if TYPE_CHECKING:  # pragma: no cover
    from ..maps import StabilityMap

__all__ = ["plot_map", "plot_map_grid", "axis_label"]

#: Axis symbols of the parameters (mathtext), as the chapter writes them.
SYMBOLS = {
    "kc": r"$k_c$", "cc": r"$c_c$", "mu": r"$\mu$", "k1": r"$k_1$", "c1": r"$c_1$", "m": "$m$",
    "m1": "$m_1$", "k": "$k$", "c": "$c$", "I": "$I$", "lam_deg": r"$\lambda$", "rm": "$r_m$",
    "R": "$R$", "Omega": r"$\Omega$", "T0": "$T_0$", "F0": "$F_0$",
    "mu_s": r"$\mu_s$", "v_s": "$v_s$", "mu_v": r"$\mu_v$",
}

_HATCHES = {1: "////", 2: "\\\\\\\\", 4: "xx", 8: "||"}

#: Fill colour of each mechanism flag in ``style="mechanism"``.
MECHANISM_COLORS = {1: "tab:blue", 2: "tab:orange", 4: "tab:purple", 8: "tab:red"}

_STYLES = ("hatch", "bw", "mechanism")

#: Colour of the growth-rate contours and their labels, by style (seen on black and white in ``bw``).
CONTOUR_COLORS = {"hatch": "tab:blue", "bw": "tab:cyan", "mechanism": "0.2"}

#: Number of growth-rate contour levels when ``contours=True``.
DEFAULT_CONTOUR_LEVELS = 7


def axis_label(name: str) -> str:
    """Symbol and unit of a parameter, e.g. ``$k_c$ [N/m]``.

    Parameters
    ----------
    name : str
        Parameter name (:data:`leadscrew.params.PARAMETER_NAMES`).
    """
    from ..params import UNITS

    unit = UNITS[name]
    return SYMBOLS.get(name, name) + ("" if unit == "-" else f" [{unit}]")


def _tan_lam_line(result: StabilityMap, ax: Any, color: str) -> list:
    """The line mu = tan(lam) (dashed) where mu is an axis."""
    names = (result.x_name, result.y_name)
    if "mu" not in names:
        return []
    if "lam_deg" in names:
        lam = result.x if result.x_name == "lam_deg" else result.y
        mu = np.tan(np.radians(lam))
        xy = (lam, mu) if result.x_name == "lam_deg" else (mu, lam)
        return ax.plot(*xy, "--", color=color, lw=1.2, label=r"$\mu = \tan\lambda$")
    t = float(np.tan(np.radians(result.drive.lam_deg)))
    line = ax.axhline if result.y_name == "mu" else ax.axvline
    return [line(t, color=color, ls="--", lw=1.2, label=r"$\mu = \tan\lambda$")]


def _growth_contours(result: StabilityMap, ax: Any, contours: bool | int | Sequence[float],
                     color: str) -> tuple[list, list]:
    """Labelled contours of the spectral abscissa [1/s] and their legend key (none if nothing is drawn)."""
    from matplotlib.lines import Line2D

    rate = np.ma.masked_invalid(result.abscissa)
    if rate.count() == 0 or float(rate.min()) == float(rate.max()):
        return [], []
    if contours is True:
        levels: Any = DEFAULT_CONTOUR_LEVELS
    elif isinstance(contours, (int, np.integer)):
        levels = int(contours)
    else:
        levels = np.unique(np.asarray(contours, dtype=float))
    cs = ax.contour(result.x, result.y, rate, levels=levels, colors=color, linewidths=0.9,
                    linestyles="solid")
    if not len(cs.levels):
        return [], []
    ax.clabel(cs, fmt=lambda v: f"{v:.3g}", fontsize="x-small", colors=color)
    key = Line2D([], [], color=color, lw=0.9, label=r"growth rate $\max\,\mathrm{Re}\,\lambda$ [1/s]")
    return [cs], [key]


def _design_star(result: StabilityMap, ax: Any) -> list:
    """A star at the drive's values of the two axes, keyed with them."""
    px, py = (float(np.asarray(getattr(result.drive, n))) for n in (result.x_name, result.y_name))
    inside = (min(result.x[0], result.x[-1]) <= px <= max(result.x[0], result.x[-1])
              and min(result.y[0], result.y[-1]) <= py <= max(result.y[0], result.y[-1]))
    label = f"design point ({result.x_name} = {px:.4g}, {result.y_name} = {py:.4g})"
    return ax.plot([px], [py], marker="*", ms=15, mfc="gold", mec="k", mew=0.9, ls="none", zorder=5,
                   clip_on=not inside, label=label if inside else label + ", outside the map")


def plot_map(result: StabilityMap, ax: Any = None, *, style: str = "hatch", boundary: bool = True,
             tan_lam: bool = True, legend: bool = True, legend_loc: str = "lower left",
             title: str | None = None, contours: bool | int | Sequence[float] = False,
             design: bool = False) -> PlotHandle:
    """Draw a stability map.

    Parameters
    ----------
    result : StabilityMap
        The map (:func:`leadscrew.maps.stability_map`).
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure if omitted.
    style : {"hatch", "bw", "mechanism"}, optional
        Hatched unstable regions by mechanism, black stable / white unstable, or
        unstable regions coloured by mechanism.
    boundary : bool, optional
        Draw the stability boundary (zero contour of the Hurwitz margin).
    tan_lam : bool, optional
        Draw mu = tan(lam) when mu is an axis.
    legend : bool, optional
        Add a legend with a key for every colour, hatch and line drawn.
    legend_loc : str, optional
        Matplotlib legend location.
    title : str, optional
        Axes title.
    contours : bool or int or sequence of float, optional
        Labelled contours of the growth rate, the spectral abscissa [1/s]: True for
        :data:`DEFAULT_CONTOUR_LEVELS` levels, an int for that many, or the levels
        themselves [1/s]. Default False: none.
    design : bool, optional
        Star the design point, the drive's values of the two axes.

    Returns
    -------
    PlotHandle
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from ..mechanisms import MECHANISMS
    from ..polynomials import UNSTABLE

    if style not in _STYLES:
        from ..errors import ParameterError

        raise ParameterError("style", f"must be one of {', '.join(_STYLES)}, got {style!r}")
    fig, axes = new_axes(ax)
    ax = axes.flat[0]
    x, y = result.x, result.y
    unstable = (result.verdict == UNSTABLE).astype(float)
    artists: list = []
    handles: list = []
    if style == "bw":
        artists.append(ax.pcolormesh(x, y, unstable, cmap="gray", vmin=0, vmax=1, shading="nearest",
                                     rasterized=True))
        if (unstable == 0).any():
            handles.append(Patch(facecolor="black", edgecolor="k", label="stable"))
        if unstable.any():
            handles.append(Patch(facecolor="white", edgecolor="k", label="unstable"))
    elif style == "mechanism":
        for flag, color in MECHANISM_COLORS.items():
            mask = ((result.mechanism & flag) != 0).astype(float)
            if not mask.any():
                continue
            artists.append(ax.contourf(x, y, mask, levels=[0.5, 1.5], colors=[color], alpha=0.55))
            handles.append(Patch(facecolor=color, alpha=0.55, edgecolor="none", label=MECHANISMS[flag]))
        rest = unstable * (result.mechanism == 0)
        if rest.any():
            artists.append(ax.contourf(x, y, rest, levels=[0.5, 1.5], colors=["0.6"], alpha=0.55))
            handles.append(Patch(facecolor="0.6", alpha=0.55, edgecolor="none", label="unstable"))
    else:
        for flag, hatch in _HATCHES.items():
            mask = ((result.mechanism & flag) != 0).astype(float)
            if not mask.any():
                continue
            artists.append(ax.contourf(x, y, mask, levels=[0.5, 1.5], colors="none", hatches=[hatch]))
            ax.contour(x, y, mask, levels=[0.5], colors="0.3", linewidths=0.6)
            handles.append(Patch(facecolor="white", edgecolor="k", hatch=hatch, label=MECHANISMS[flag]))
        rest = unstable * (result.mechanism == 0)
        if rest.any():
            artists.append(ax.contourf(x, y, rest, levels=[0.5, 1.5], colors="none", hatches=[".."]))
            handles.append(Patch(facecolor="white", edgecolor="k", hatch="..", label="unstable"))
    if contours is not False:  # below the boundary, which is their zero level
        drawn, keys = _growth_contours(result, ax, contours, CONTOUR_COLORS[style])
        artists += drawn
        handles += keys
    if boundary and np.nanmin(result.margin) < 0 < np.nanmax(result.margin):
        color = "tab:red" if style == "bw" else "k"
        artists.append(ax.contour(x, y, result.margin, levels=[0.0], colors=color, linewidths=1.4,
                                  zorder=3))
        handles.append(Line2D([], [], color=color, lw=1.4, label="stability boundary"))
    if tan_lam:
        handles += _tan_lam_line(result, ax, "0.6" if style == "bw" else "k")
    if design:
        star = _design_star(result, ax)
        artists += star
        handles += star
    if result.x_log:
        ax.set_xscale("log")
    if result.y_log:
        ax.set_yscale("log")
    ax.set_xlim(x[0], x[-1])
    ax.set_ylim(y[0], y[-1])
    ax.set_xlabel(axis_label(result.x_name))
    ax.set_ylabel(axis_label(result.y_name))
    if title:
        ax.set_title(title)
    if legend and handles:
        ax.legend(handles=handles, loc=legend_loc, fontsize="small", framealpha=0.9)
    return PlotHandle(fig, axes, artists)


def plot_map_grid(results: Sequence[Sequence[StabilityMap]], *, row_labels: Sequence[str] = (),
                  col_labels: Sequence[str] = (), style: str = "bw",
                  figsize: tuple[float, float] | None = None, **kwargs: Any) -> PlotHandle:
    """A grid of maps sharing axes, like the 3 x 3 panels of Fig. 7.18.

    Parameters
    ----------
    results : sequence of sequences of StabilityMap
        ``results[i][j]`` is drawn in row i, column j.
    row_labels, col_labels : sequence of str, optional
        Text at the left of each row and above each column.
    style : {"bw", "hatch"}, optional
        As in :func:`plot_map`.
    figsize : (float, float), optional
        Figure size [in].
    **kwargs
        Passed to :func:`plot_map` (``boundary``, ``tan_lam``, ``legend``, ``contours``, ...);
        in the ``bw`` style, whose panels share their keys, only the first panel has a legend.

    Returns
    -------
    PlotHandle
        ``axes`` has shape (nrows, ncols).
    """
    nrows, ncols = len(results), len(results[0])
    fig, axes = new_axes(nrows=nrows, ncols=ncols, figsize=figsize or (3.3 * ncols, 3.0 * nrows),
                         sharex=True, sharey=True)
    axes = np.asarray(axes, dtype=object).reshape(nrows, ncols)
    artists: list = []
    for i in range(nrows):
        for j in range(ncols):
            first = i == j == 0
            legend = kwargs.get("legend", True) and (first or style != "bw")
            h = plot_map(results[i][j], axes[i, j], style=style, **{**kwargs, "legend": legend})
            artists += h.lines
            ax = axes[i, j]
            if i < nrows - 1:
                ax.set_xlabel("")
            if j > 0:
                ax.set_ylabel("")
            if i == 0 and j < len(col_labels):
                ax.set_title(col_labels[j], fontsize="medium")
            if j == ncols - 1 and i < len(row_labels):
                ax.annotate(row_labels[i], xy=(1.04, 0.5), xycoords="axes fraction", rotation=-90,
                            va="center", ha="left", fontsize="medium")
    return PlotHandle(fig, axes, artists)
