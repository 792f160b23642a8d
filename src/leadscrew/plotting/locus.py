"""Root locus and Nyquist plots of a parameter loop, and pole-zero maps of exported systems."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ._base import PlotHandle, new_axes
from .loci import parameter_label

if TYPE_CHECKING:  # pragma: no cover
    from ..linear import LinearModel
    from ..locus import ParameterLoop

__all__ = ["plot_root_locus", "plot_nyquist", "plot_pole_zero"]


def plot_root_locus(loop: ParameterLoop, ax: Any = None, *, gains: Any = None, cmap: str = "viridis",
                    hz: bool = False) -> PlotHandle:
    """Root locus of ``loop`` with the gain shown in the parameter's units.

    The loci (python-control's ``root_locus_map``) are coloured by the gain on a
    log colour bar labelled with the parameter and its unit; open-loop poles (p = 0)
    are crosses, zeros (p -> infinity) circles, the nominal design's poles filled
    diamonds, and the imaginary-axis crossings are labelled with their p* values.

    Parameters
    ----------
    loop : ParameterLoop
    ax : matplotlib Axes, optional
    gains : array_like, [unit], optional
        Parameter values (default: a factor 1e3 either side of the nominal value). The
        view is zoomed on the nominal poles and the crossings.
    cmap : str, optional
    hz : bool, optional
        Axes in Hz instead of 1/s.

    Returns
    -------
    PlotHandle
        ``lines`` = [loci scatter, nominal poles].
    """
    from matplotlib.colors import LogNorm

    fig, axes = new_axes(ax)
    a = axes.flat[0]
    rl = loop.root_locus(gains)
    f = 1 / (2 * np.pi) if hz else 1.0
    g = np.broadcast_to(rl.gains[:, None], rl.loci.shape)
    sc = a.scatter(rl.loci.real.ravel() * f, rl.loci.imag.ravel() * f, c=g.ravel(), s=5, lw=0, cmap=cmap,
                   norm=LogNorm(rl.gains.min(), rl.gains.max()))
    fig.colorbar(sc, ax=a, label=f"gain = {parameter_label(loop.param, loop.unit)}")
    poles, zeros = np.roots(loop.a0), np.roots(loop.a1)
    a.plot(poles.real * f, poles.imag * f, "x", color="k", ms=7, label=f"{loop.param} = 0")
    a.plot(zeros.real * f, zeros.imag * f, "o", mfc="none", mec="k", ms=7, label=f"{loop.param} → ∞")
    nominal = loop.poles(loop.nominal)
    (nom,) = a.plot(nominal.real * f, nominal.imag * f, "D", color="r", ms=6,
                    label=f"nominal {loop.param} = {loop.nominal:.4g} {loop.unit}")
    c = loop.crossings()
    shown = [(w, p) for w, p in zip(c.omega, c.p_star, strict=True) if rl.gains.min() <= p <= rl.gains.max()]
    for i, (w, p) in enumerate(shown):
        a.plot([0.0, 0.0], [w * f, -w * f], "s", mfc="none", mec="m", ms=7)
        side = 1 if i % 2 == 0 else -1  # alternate half-planes so neighbouring labels do not collide
        a.annotate(f"{loop.param}* = {p:.4g} {loop.unit}", (0.0, side * w * f), xytext=(10, 6 * side - 3),
                   textcoords="offset points", color="m", fontsize=8)
    a.axvline(0.0, color="k", lw=0.8)
    a.axhline(0.0, color="k", lw=0.4)
    span = np.abs(np.concatenate([nominal, 1j * c.omega])) * f
    lim = 2.0 * span.max()
    a.set_xlim(-lim, 0.5 * lim)
    a.set_ylim(-lim, lim)
    unit = "Hz" if hz else "1/s"
    a.set_xlabel(f"Re [{unit}]")
    a.set_ylabel(f"Im [{unit}]")
    a.set_title(f"root locus in {loop.param} ({loop.model} model)", fontsize=10)
    a.legend(fontsize=8, loc="lower left")
    a.grid(True, lw=0.3)
    return PlotHandle(fig, axes, [sc, nom])


def plot_nyquist(loop: ParameterLoop, ax: Any = None, *, omega: Any = None) -> PlotHandle:
    """Nyquist plot of L(s) with its negative-real-axis crossings labelled as p* values.

    The curve is python-control's ``nyquist_response`` (positive frequencies solid,
    the mirror image dashed). A crossing at ``-1 / p*`` means that at ``p = p*`` an
    eigenvalue pair is on the imaginary axis. The axes are zoomed on the crossings
    and the point ``-1 / nominal``.

    Parameters
    ----------
    loop : ParameterLoop
    ax : matplotlib Axes, optional
    omega : array_like, [rad/s], optional
        Frequencies (default: see :meth:`ParameterLoop.nyquist`).

    Returns
    -------
    PlotHandle
        ``lines`` = [positive-frequency curve, mirror image].
    """
    fig, axes = new_axes(ax)
    a = axes.flat[0]
    resp = loop.nyquist(omega)
    z = np.asarray(loop.loop(resp.contour)).ravel()
    (l1,) = a.plot(z.real, z.imag, color="C0", lw=1.3, label=r"$L(i\omega)$, $\omega > 0$")
    (l2,) = a.plot(z.real, -z.imag, color="C0", lw=0.9, ls="--", label=r"$\omega < 0$")
    c = loop.crossings()
    pts = [-1.0 / loop.nominal] if loop.nominal > 0 else []
    for i, (w, p, b) in enumerate(zip(c.omega, c.p_star, c.boundary, strict=True)):
        x = -1.0 / p
        pts.append(x)
        a.plot([x], [0.0], "o", color="m" if b else "0.5", ms=6)
        a.annotate(f"{loop.param}* = {p:.4g} {loop.unit}\n({w / 2 / np.pi:.4g} Hz)", (x, 0.0),
                   xytext=(0, 18 if i % 2 == 0 else -30), textcoords="offset points", ha="center",
                   fontsize=8, color="m" if b else "0.4", arrowprops=dict(arrowstyle="-", color="0.5"))
    if loop.nominal > 0:
        a.plot([-1.0 / loop.nominal], [0.0], "D", color="r", ms=6,
               label=f"$-1/{loop.param}$ nominal ({loop.nominal:.4g} {loop.unit})")
    if pts:
        r = 2.0 * max(abs(p) for p in pts)
        a.set_xlim(-1.6 * r, 0.6 * r)
        a.set_ylim(-r, r)
    if c.conservative:
        a.text(0.02, 0.02, "undamped: L(iω) is real, boundaries are frequency coalescences",
               transform=a.transAxes, fontsize=8)
    a.axhline(0.0, color="k", lw=0.4)
    a.axvline(0.0, color="k", lw=0.4)
    a.set_xlabel(f"Re L [1/({loop.unit})]")
    a.set_ylabel(f"Im L [1/({loop.unit})]")
    # padded: the axes' offset text (the 1e-5 of the tick labels) sits above the top left corner
    a.set_title(f"Nyquist plot of L for {loop.param} ({loop.model} model)", fontsize=10, pad=14)
    a.legend(fontsize=8, loc="lower left")
    a.grid(True, lw=0.3)
    return PlotHandle(fig, axes, [l1, l2])


def plot_pole_zero(lin: LinearModel, ax: Any = None, *, input: str = "theta_i",
                   output: str = "x") -> PlotHandle:
    """python-control pole-zero plot of one channel of an exported linear model.

    Parameters
    ----------
    lin : LinearModel
    ax : matplotlib Axes, optional
    input : str, optional
        Input name (see ``lin.input_names``); zeros of the MIMO system need slycot,
        so one channel is shown.
    output : str, optional
        Output name (see ``lin.output_names``).

    Returns
    -------
    PlotHandle
        ``lines`` = python-control's pole and zero artists.
    """
    import control

    sys = lin.channel(input, output)
    fig, axes = new_axes(ax)
    a = axes.flat[0]
    cplt = control.pole_zero_plot(sys, ax=a)
    a.axvline(0.0, color="k", lw=0.8)
    a.set_title(f"poles and zeros of the {lin.model} model, {input} → {output} ({lin.analyze().verdict})",
                fontsize=10)
    a.grid(True, lw=0.3)
    a.set_xlabel("Re [1/s]")
    a.set_ylabel("Im [1/s]")
    return PlotHandle(fig, axes, [x for x in np.ravel(cplt.lines) if x is not None])
