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

__all__ = ["plot_report_loci", "plot_report_map", "plot_report_simulation", "plot_report_contact",
           "report_figures",
           "figure_png", "report_pngs"]


def _mark_design(ax: Any, value: float) -> Any:
    return ax.axvline(value, color="tab:red", ls=":", lw=1.6, label="design")


def _number_modes_at(handle: PlotHandle, loci: EigenvalueLoci, value: float) -> dict[int, int]:
    """Number and colour the modes "mode 1, 2, ..." by natural frequency at the design, as the tables do.

    Both branches of a mode (conjugate eigenvalues) and both panels get the colour ``C{k-1}``
    of its number k, so that a mode has one colour in every panel of the figure.
    Returns ``{tracked mode index: number}``.
    """
    i = int(np.argmin(np.abs(loci.values - value)))
    modes = sorted({int(m) for m in loci.mode})
    first = {m: int(np.flatnonzero(loci.mode == m)[0]) for m in modes}
    order = sorted(modes, key=lambda m: abs(loci.eigenvalues[i, first[m]]))
    number = {m: rank + 1 for rank, m in enumerate(order)}
    for j in range(loci.eigenvalues.shape[1]):
        k = number[int(loci.mode[j])]
        for line in handle.lines[2 * j:2 * j + 2]:
            line.set_color(f"C{(k - 1) % 10}")
        handle.lines[2 * j].set_label(f"mode {k}" if j == first[int(loci.mode[j])] else "_nolegend_")
    return number


def plot_report_loci(report: DesignReport) -> PlotHandle:
    """Real parts and frequencies of the eigenvalues along the stiffness (left) and mu (right).

    The modes are numbered as the report's mode table numbers them (by natural
    frequency at the design) and keep one colour per number in all four panels; a
    dotted red line marks the design, dashed black lines the stability boundaries,
    grey shading the unstable ranges, circles the coalescence points. Each column has
    a key of everything it draws.

    Parameters
    ----------
    report : DesignReport
        The report (its ``stiffness_sweep`` and ``mu_sweep``).

    Returns
    -------
    PlotHandle
        A 2 x 2 grid of axes; ``lines`` holds the branches of both loci and the design lines.
    """
    from .loci import loci_keys

    d = report.drive
    fig, axes = new_axes(nrows=2, ncols=2, figsize=(11.5, 6.8), sharex="col")
    lines: list = []
    for col, (sw, value) in enumerate(((report.stiffness_sweep, float(getattr(d, report.stiffness))),
                                       (report.mu_sweep, float(d.mu)))):
        h = sw.plot(ax=axes[:, col])
        number = _number_modes_at(h, sw, value)
        design = [_mark_design(a, value) for a in axes[:, col]]
        lines += h.lines + design
        modes = sorted(((number[int(sw.mode[j])], h.lines[2 * j]) for j in range(sw.eigenvalues.shape[1])
                        if h.lines[2 * j].get_label().startswith("mode")), key=lambda t: t[0])
        extra, extra_labels = loci_keys(sw)
        handles = [ln for _, ln in modes] + [design[0]] + extra
        labels = [ln.get_label() for _, ln in modes] + ["design"] + extra_labels
        axes[0, col].legend(handles, labels, fontsize=8, loc="best")
    axes[0, 0].set_title(f"(a) real parts against {report.stiffness}", loc="left", fontsize=10)
    axes[1, 0].set_title("(b) frequencies", loc="left", fontsize=10)
    axes[0, 1].set_title("(c) real parts against mu", loc="left", fontsize=10)
    axes[1, 1].set_title("(d) frequencies", loc="left", fontsize=10)
    fig.suptitle(f"{report.title}: eigenvalues along {report.stiffness} and mu", fontsize=11)
    return PlotHandle(fig, axes, lines)


def plot_report_map(report: DesignReport) -> PlotHandle:
    """The stability map around the design with the design marked by a star.

    The key holds the mechanisms' hatches, the exact stability boundary, the line
    mu = tan(lam) and the star.

    Parameters
    ----------
    report : DesignReport
        The report (its ``stability_map`` and ``design_index``).

    Returns
    -------
    PlotHandle
        The map's handle (:meth:`leadscrew.maps.StabilityMap.plot` with ``design=True``);
        its legend sits below the axes.
    """
    m = report.stability_map
    h = m.plot(title=f"{report.title}: stability of steady sliding", design=True)
    ax = h.axes.flat[0]
    legend = ax.get_legend()  # the map's own key (mechanisms, boundary, mu = tan(lam), design), moved below
    ax.legend(legend.legend_handles, [t.get_text() for t in legend.get_texts()], loc="upper center",
              bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize="small")
    h.figure.set_size_inches(8.0, 6.4)
    return h


def plot_report_simulation(report: DesignReport) -> PlotHandle:
    """Phase portrait and spectrum of the report's stick-slip run, after the discarded transient.

    The spectrum marks the dominant frequency and the growing linear mode's frequency;
    each panel has a key.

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
                     title=f"phase portrait, t >= {report.discard:g} s")
    phase.lines[0].set_label("trajectory")
    phase.lines[-1].set_label("stick: dy1/dt = -Omega")
    axes.flat[0].legend(fontsize=8, loc="center", framealpha=0.9)
    spectrum = sim.plot("spectrum", ax=axes.flat[1], discard=report.discard)
    a = axes.flat[1]
    f_mode = report.mechanism.frequency_hz
    lines = list(spectrum.lines)
    if np.isfinite(f_mode):
        lines.append(a.axvline(f_mode, ls=":", color="k", lw=1.0, label=f"growing mode {f_mode:.4g} Hz"))
    for line in lines:
        if line.get_label().endswith(" Hz") and not line.get_label().startswith("growing"):
            line.set_label(f"dominant {line.get_label()}")
    spectrum.lines[0].set_label("spectrum of y1")
    a.legend(fontsize=8, loc="upper right")
    a.set_title(f"spectrum of y1, t >= {report.discard:g} s", fontsize=10)
    return PlotHandle(fig, axes, phase.lines + lines)


def plot_report_contact(report: DesignReport, *, window: float = 0.05) -> PlotHandle:
    """The contact force N(t) and the screw-angle deviation y1(t) over the last part of the run.

    N is drawn with its steady value N0 (dashed) and zero; the time with N < 0 (the nut
    on the other thread flank, outside the models' bilateral contact without backlash)
    is shaded. y1 is drawn with its time average.

    Parameters
    ----------
    report : DesignReport
        A report with a simulation.
    window : float, [s]
        Length of the drawn window, ending at the end of the run.

    Returns
    -------
    PlotHandle
        Two axes (N, y1); ``lines`` the N and y1 curves and the reference lines.

    Raises
    ------
    ValueError
        When the report has no simulation.
    """
    sim = report.simulation
    if sim is None:
        raise ValueError(f"the report has no stick-slip run: {report.simulation_note}")
    t_end = float(sim.t[-1])
    keep = sim.t >= max(report.discard, t_end - window)
    t, n, y1 = sim.t[keep], sim.N[keep], sim.y[keep, 0]
    ms = 1e3 * (t - t[0])
    fig, axes = new_axes(nrows=2, figsize=(11.5, 5.2), sharex=True)
    a, b = axes.flat[0], axes.flat[1]
    n0 = float(report.drive.N0)
    lines = a.plot(ms, n, color="C1", lw=1.0, label="contact force N")
    lines.append(a.axhline(n0, color="k", ls="--", lw=0.8, label=f"steady N0 = {n0:.3g} N"))
    lines.append(a.axhline(0.0, color="k", lw=0.6))
    a.fill_between(ms, n, 0.0, where=n < 0, color="tab:red", alpha=0.3, lw=0, label="N < 0: other flank")
    lo, hi = sim.contact_force_range(report.discard)
    a.set_ylabel("N [N]")
    a.set_title(f"contact force: {lo:.4g} .. {hi:.4g} N after t = {report.discard:g} s, negative "
                f"{100 * sim.flank_reversal_fraction(report.discard):.3g} % of the time", loc="left",
                fontsize=10)
    a.legend(fontsize=8, loc="upper right", ncol=3)
    kept = sim.t >= report.discard
    tk, yk = sim.t[kept], sim.y[kept, 0]
    mean = float(np.sum(np.diff(tk) * yk[:-1]) / (tk[-1] - tk[0])) if tk[-1] > tk[0] else float(yk.mean())
    lines += b.plot(ms, y1, color="C0", lw=1.0, label="y1")
    lines.append(b.axhline(mean, color="C0", ls="--", lw=0.8, label=f"mean {mean:.3g} rad"))
    b.set_ylabel("y1 [rad]")
    b.set_xlabel(f"t - {t[0]:.4g} s [ms]")
    b.legend(fontsize=8, loc="upper right", ncol=2)
    for ax in (a, b):
        ax.grid(True, lw=0.3)
    return PlotHandle(fig, axes, lines)


def plot_report_damping(report: DesignReport) -> PlotHandle:
    """Worst-case decay margin over the box: the nominal damping beside the design the report leads with.

    The design is the least damping that reaches the required margin when the report has
    one, else the largest-margin damping; both panels share one colour scale
    (:func:`leadscrew.plotting.damping.plot_design`).

    Parameters
    ----------
    report : DesignReport
        A report with a damper sizing.

    Returns
    -------
    PlotHandle

    Raises
    ------
    ValueError
        When the report has no damper sizing.
    """
    from .damping import plot_design

    dd = report.damping
    if dd is None:
        raise ValueError("the report has no damper sizing")

    def values(damping: dict) -> str:
        return ", ".join(f"{k} = {v:.3g}" for k, v in damping.items())

    lead = report.least_damping
    label = (f"least damping for {report.required_margin:g} 1/s: {values(lead.damping)}" if lead is not None
             else f"largest margin: {values(dd.damping)}")
    design = lead if lead is not None else dd
    return plot_design(dd.box, [(f"nominal: {values(dd.nominal_damping)}", dd.nominal_scan),
                                (label, design.scan)])


def report_figures(report: DesignReport) -> dict[str, PlotHandle]:
    """The report's figures by name: "loci", "map", "simulation" and "contact" (if run), "damping" (if sized).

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
        figs["contact"] = plot_report_contact(report)
    if report.damping is not None:
        figs["damping"] = plot_report_damping(report)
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
