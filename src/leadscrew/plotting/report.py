"""Figures of the design report (:mod:`leadscrew.report`): loci, map, stick-slip run, damper sizing.

Each plot function takes a :class:`~leadscrew.report.DesignReport` and returns a
:class:`PlotHandle`; :func:`report_pngs` draws all of them as PNG images for the page of
:mod:`leadscrew.report.html`. Like the rest of :mod:`leadscrew.plotting`, this module
imports no analysis: it reads the results the report carries.
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING, Any

import numpy as np

from ._base import PlotHandle, new_axes

if TYPE_CHECKING:  # pragma: no cover
    from ..loci import EigenvalueLoci
    from ..report import DesignReport

__all__ = ["plot_report_loci", "plot_report_map", "plot_report_simulation", "report_figures",
           "figure_png", "report_pngs"]


def _mark_design(ax: Any, value: float) -> Any:
    return ax.axvline(value, color="tab:red", ls=":", lw=1.6, label="design")


def _number_modes_at(handle: PlotHandle, loci: EigenvalueLoci, value: float) -> None:
    """Label the branches "mode 1, 2, ..." by their natural frequency at the design, as the tables do."""
    i = int(np.argmin(np.abs(loci.values - value)))
    upper = [j for j in range(loci.eigenvalues.shape[1]) if j % 2 == 0]  # the plot labels every other branch
    order = sorted(upper, key=lambda j: abs(loci.eigenvalues[i, j]))
    for rank, j in enumerate(order):
        handle.lines[2 * j].set_label(f"mode {rank + 1}")


def plot_report_loci(report: DesignReport) -> PlotHandle:
    """Real parts and frequencies of the eigenvalues along the stiffness (left) and mu (right).

    The branches are numbered as the report's mode table numbers them (by natural
    frequency at the design); a dotted red line marks the design.

    Parameters
    ----------
    report : DesignReport
        The report (its ``stiffness_sweep`` and ``mu_sweep``).

    Returns
    -------
    PlotHandle
        A 2 x 2 grid of axes; ``lines`` holds the branches of both loci and the design lines.
    """
    d = report.drive
    fig, axes = new_axes(nrows=2, ncols=2, figsize=(11.5, 6.8), sharex="col")
    lines: list = []
    for col, (sw, value) in enumerate(((report.stiffness_sweep, float(getattr(d, report.stiffness))),
                                       (report.mu_sweep, float(d.mu)))):
        h = sw.plot(ax=axes[:, col])
        _number_modes_at(h, sw, value)
        lines += h.lines + [_mark_design(a, value) for a in axes[:, col]]
        axes[0, col].legend(fontsize=8, loc="best")
    axes[0, 0].set_title(f"(a) real parts against {report.stiffness}", loc="left", fontsize=10)
    axes[1, 0].set_title("(b) frequencies", loc="left", fontsize=10)
    axes[0, 1].set_title("(c) real parts against mu", loc="left", fontsize=10)
    axes[1, 1].set_title("(d) frequencies", loc="left", fontsize=10)
    fig.suptitle(f"{report.title}: eigenvalues along {report.stiffness} and mu (grey: unstable)", fontsize=11)
    return PlotHandle(fig, axes, lines)


def plot_report_map(report: DesignReport) -> PlotHandle:
    """The stability map around the design with the design marked by a star.

    Parameters
    ----------
    report : DesignReport
        The report (its ``stability_map`` and ``design_index``).

    Returns
    -------
    PlotHandle
        The map's handle (:meth:`leadscrew.maps.StabilityMap.plot`) with the star appended
        to ``lines``; the legend sits below the axes.
    """
    m = report.stability_map
    h = m.plot(title=f"{report.title}: stability of steady sliding", legend_loc="upper left")
    ax = h.axes.flat[0]
    iy, ix = report.design_index
    (star,) = ax.plot([m.x[ix]], [m.y[iy]], marker="*", ms=17, color="gold", mec="k", ls="", label="design",
                      zorder=5)
    handles, labels = ax.get_legend_handles_labels()
    legend = ax.get_legend()
    if legend is not None:
        handles = list(legend.legend_handles) + handles[-1:]
        labels = [t.get_text() for t in legend.get_texts()] + labels[-1:]
    ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize="small")
    h.figure.set_size_inches(8.0, 6.4)
    return PlotHandle(h.figure, h.axes, [*h.lines, star])


def plot_report_simulation(report: DesignReport) -> PlotHandle:
    """Phase portrait and spectrum of the report's stick-slip run, after the discarded transient.

    Parameters
    ----------
    report : DesignReport
        A report with a simulation (``report.simulation`` is not None).

    Returns
    -------
    PlotHandle
        Two axes: the phase portrait and the spectrum of y1.

    Raises
    ------
    ValueError
        When the report has no simulation.
    """
    sim = report.simulation
    if sim is None:
        raise ValueError(f"the report has no stick-slip run: {report.simulation_note}")
    fig, axes = new_axes(ncols=2, figsize=(11.5, 4.4))
    phase = sim.plot("phase", ax=axes.flat[0], discard=report.discard, lw=0.3,
                     title=f"phase portrait, t >= {report.discard:g} s (stick: dashed line)")
    spectrum = sim.plot("spectrum", ax=axes.flat[1], discard=report.discard)
    axes.flat[1].set_title(f"spectrum of y1, t >= {report.discard:g} s", fontsize=10)
    return PlotHandle(fig, axes, phase.lines + spectrum.lines)


def report_figures(report: DesignReport) -> dict[str, PlotHandle]:
    """The report's figures by name: "loci", "map", "simulation" (if run), "damping" (if sized).

    Parameters
    ----------
    report : DesignReport
        The report.

    Returns
    -------
    dict of str to PlotHandle
        In the order the page shows them; "damping" is
        :meth:`leadscrew.design.DampingDesign.plot`.
    """
    figs = {"loci": plot_report_loci(report), "map": plot_report_map(report)}
    if report.simulation is not None:
        figs["simulation"] = plot_report_simulation(report)
    if report.damping is not None:
        figs["damping"] = report.damping.plot()
    return figs


def figure_png(fig: Any, *, dpi: int = 100) -> bytes:
    """A matplotlib figure as PNG bytes.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    dpi : int, optional
        Resolution.

    Returns
    -------
    bytes
        The PNG file's content.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def report_pngs(report: DesignReport, *, dpi: int = 100) -> dict[str, bytes]:
    """:func:`report_figures` drawn as PNG images, by the same names.

    Parameters
    ----------
    report : DesignReport
        The report.
    dpi : int, optional
        Resolution.

    Returns
    -------
    dict of str to bytes
    """
    return {name: figure_png(h.figure, dpi=dpi) for name, h in report_figures(report).items()}
