"""Plots of one-parameter eigenvalue sweeps: real parts and frequencies, pole clouds."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ._base import PlotHandle, new_axes

if TYPE_CHECKING:  # pragma: no cover
    from ..loci import EigenvalueLoci

__all__ = ["plot_loci", "plot_pole_cloud", "parameter_label", "loci_keys"]

_SHADE = dict(color="0.85", zorder=0, lw=0)


def parameter_label(param: str, unit: str) -> str:
    """Axis label ``name [unit]`` with the chapter's symbols for the common parameters.

    Parameters
    ----------
    param : str
        Parameter name (a :class:`~leadscrew.Drive` field).
    unit : str
        Its unit.
    """
    symbols = {"kc": r"$k_c$", "cc": r"$c_c$", "mu": r"$\mu$", "k1": r"$k_1$", "c1": r"$c_1$",
               "m1": r"$m_1$", "lam_deg": r"$\lambda$", "Omega": r"$\Omega$", "rm": r"$r_m$"}
    return f"{symbols.get(param, param)} [{unit}]"


def loci_keys(sw: EigenvalueLoci) -> tuple[list, list[str]]:
    """Legend handles and labels of what :func:`plot_loci` draws besides the branches.

    The grey shading of the unstable ranges, the dashed stability boundaries and the
    circles at coalescence points, each only when the sweep has them.

    Parameters
    ----------
    sw : EigenvalueLoci

    Returns
    -------
    handles : list of matplotlib artists
    labels : list of str
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles, labels = [], []
    if sw.unstable:
        handles.append(Patch(**{k: v for k, v in _SHADE.items() if k != "zorder"}))
        labels.append("unstable")
    if len(sw.boundaries):
        handles.append(Line2D([], [], color="k", ls="--", lw=0.8))
        labels.append("stability boundary")
    if len(sw.coalescence):
        handles.append(Line2D([], [], ls="", marker="o", mfc="none", mec="k", ms=7))
        labels.append("coalescence")
    return handles, labels


def _shade(ax: Any, sw: EigenvalueLoci) -> None:
    for lo, hi in sw.unstable:
        ax.axvspan(lo, hi, **_SHADE)


def plot_loci(sw: EigenvalueLoci, ax: Any = None, *, title: str | None = None,
               label_coalescence: bool = True) -> PlotHandle:
    """Real parts (a) and frequencies (b) of the tracked eigenvalues against the parameter.

    Each mode is one colour (its two conjugate branches coincide in both panels);
    unstable ranges are shaded grey, stability boundaries are dashed vertical lines
    and coalescence points are marked with circles.

    Parameters
    ----------
    sw : EigenvalueLoci
    ax : array of 2 Axes, optional
        Axes for the two panels; a new two-row figure if omitted.
    title : str, optional
        Figure title.
    label_coalescence : bool, optional
        Write the parameter value next to each coalescence point.

    Returns
    -------
    PlotHandle
        ``axes`` = [real-part axes, frequency axes]; ``lines`` = the branch curves.
    """
    if ax is None:
        fig, axes = new_axes(nrows=2, figsize=(6.4, 6.4), sharex=True)
    else:
        fig, axes = new_axes(ax)
    ax_re, ax_f = axes.flat[0], axes.flat[1]
    colors = [f"C{i}" for i in range(10)]
    lines = []
    x = sw.values
    for j in range(sw.eigenvalues.shape[1]):
        c = colors[int(sw.mode[j]) % 10]
        label = f"mode {sw.mode[j] + 1}" if j % 2 == 0 else None
        lines += ax_re.plot(x, sw.real_parts[:, j], color=c, lw=1.4, label=label)
        lines += ax_f.plot(x, sw.frequencies_hz[:, j], color=c, lw=1.4)
    for a in (ax_re, ax_f):
        _shade(a, sw)
        for b in sw.boundaries:
            a.axvline(b, color="k", ls="--", lw=0.8)
        if sw.log:
            a.set_xscale("log")
        a.grid(True, lw=0.3)
    ax_re.axhline(0.0, color="k", lw=0.6)
    for v, z, kind in zip(sw.coalescence, sw.coalescence_eigenvalues, sw.coalescence_kinds, strict=True):
        ax_re.plot([v], [z.real], "o", mfc="none", mec="k", ms=7)
        ax_f.plot([v], [abs(z.imag) / (2 * np.pi)], "o", mfc="none", mec="k", ms=7)
        if label_coalescence:
            ax_f.annotate(f"{kind}\n{v:.3g} {sw.unit}", (v, abs(z.imag) / (2 * np.pi)),
                          xytext=(6, 8), textcoords="offset points", fontsize=8)
    ax_re.set_ylabel(r"Re $\lambda$ [1/s]")
    ax_f.set_ylabel(r"$|$Im $\lambda| / 2\pi$ [Hz]")
    ax_f.set_xlabel(parameter_label(sw.param, sw.unit))
    ax_re.set_title("(a) real parts", loc="left", fontsize=10)
    ax_f.set_title("(b) frequencies", loc="left", fontsize=10)
    handles, labels = ax_re.get_legend_handles_labels()
    extra, extra_labels = loci_keys(sw)
    ax_re.legend(handles + extra, labels + extra_labels, fontsize=8, loc="best")
    if title:
        fig.suptitle(title, fontsize=10)
    return PlotHandle(fig, axes, lines)


def plot_pole_cloud(sw: EigenvalueLoci, ax: Any = None, *, hz: bool = False, cmap: str = "viridis",
                    size: float = 6.0, zoom: bool = True) -> PlotHandle:
    """Every eigenvalue of a sweep in the complex plane, coloured by the parameter value.

    The imaginary axis is drawn; the eigenvalues on it at the stability boundaries
    are marked and labelled with the boundary value, so one sees which mode enters
    the right half-plane and where.

    Parameters
    ----------
    sw : EigenvalueLoci
    ax : matplotlib Axes, optional
    hz : bool, optional
        Divide both axes by 2 pi (Hz instead of 1/s).
    cmap : str, optional
        Colour map of the parameter.
    size : float, optional
        Marker size [points^2].
    zoom : bool, optional
        When there are stability boundaries, limit the view to 2.5 times their
        largest frequency, where the crossing modes are (default True).

    Returns
    -------
    PlotHandle
        ``lines`` = [the scatter collection]; the colour bar is labelled with the
        parameter's unit.
    """
    from matplotlib.colors import LogNorm, Normalize

    fig, axes = new_axes(ax)
    a = axes.flat[0]
    f = 1 / (2 * np.pi) if hz else 1.0
    ev = sw.eigenvalues * f
    vals = np.broadcast_to(sw.values[:, None], ev.shape)
    norm = LogNorm(sw.values[0], sw.values[-1]) if sw.log else Normalize(sw.values[0], sw.values[-1])
    sc = a.scatter(ev.real.ravel(), ev.imag.ravel(), c=vals.ravel(), s=size, cmap=cmap, norm=norm,
                   lw=0)
    fig.colorbar(sc, ax=a, label=parameter_label(sw.param, sw.unit))
    a.axvline(0.0, color="k", lw=0.8)
    a.axhline(0.0, color="k", lw=0.4)
    for v, z in zip(sw.boundaries, sw.boundary_eigenvalues, strict=True):
        for zz in (z, np.conj(z)):
            a.plot([zz.real * f], [zz.imag * f], "o", mfc="none", mec="r", ms=8)
        a.annotate(f"{v:.4g} {sw.unit}", (z.real * f, z.imag * f), xytext=(8, 4),
                   textcoords="offset points", color="r", fontsize=8)
    if zoom and sw.boundaries.size:
        ylim = 2.5 * np.abs(sw.boundary_eigenvalues.imag).max() * f
        inside = np.abs(ev.imag) <= ylim
        a.set_ylim(-ylim, ylim)
        re = ev.real[inside]
        pad = 0.05 * (re.max() - re.min() + 1e-300)
        a.set_xlim(min(re.min(), 0.0) - pad, max(re.max(), 0.0) + pad)
    unit = "Hz" if hz else "1/s"
    a.set_xlabel(f"Re [{unit}]")
    a.set_ylabel(f"Im [{unit}]")
    a.set_title(f"eigenvalues of the {sw.model} model over {sw.param}", fontsize=10)
    a.grid(True, lw=0.3)
    return PlotHandle(fig, axes, [sc])
