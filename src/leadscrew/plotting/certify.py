"""Figure of a robust-stability certificate: its box subdivision over the stability map."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..params import UNITS
from ._base import PlotHandle, new_axes
from .damping import plot_margin_map

if TYPE_CHECKING:  # pragma: no cover
    from ..certify import Certificate

__all__ = ["STATUS_COLOURS", "plot_certificate"]

#: Colour and legend text of each leaf outcome.
STATUS_COLOURS = {
    "stable": ("tab:green", "proved stable"),
    "unstable": ("magenta", "proved unstable"),
    "undecided": ("orange", "undecided (subdivision limit)"),
}


def _label(name: str) -> str:
    return f"{name} [{UNITS[name]}]"


def plot_certificate(cert: Certificate, *, ax: Any = None, n: int = 101, n_other: int = 9) -> PlotHandle:
    """The leaf boxes of a certificate coloured by outcome, over the map of the decay rate.

    The background is the decay rate ``-max Re(lambda)`` minus the certificate's
    ``alpha`` [1/s] on an n x n grid (NumPy eigenvalues; blue meets the requirement,
    red does not, the black contour is its boundary), the worst over a third uncertain
    parameter; the leaves are drawn over it, projected onto the first two parameters,
    with the witness and the worst point marked. For one parameter, the decay rate is
    a curve and the leaves are bands.

    Parameters
    ----------
    cert : Certificate
    ax : matplotlib.axes.Axes, optional
    n : int, optional
        Grid points per axis of the background map.
    n_other : int, optional
        Points of the third parameter over which the background takes the worst.

    Returns
    -------
    PlotHandle
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    model_title, axes, rate = cert.decay_map(n, n_other)
    box = cert.box
    title = (f"{model_title}: {cert.verdict} for alpha = {cert.alpha:.4g} 1/s\n"
             f"{cert.boxes} boxes, undecided {100 * cert.undecided_fraction:.3g} % of the box")
    handles = []
    if box.ndim == 1:
        fig, ax_arr = new_axes(ax)
        a = ax_arr.flat[0]
        lines = a.plot(axes[0], rate, color="k", label="decay rate - alpha (NumPy eigenvalues)")
        a.axhline(0.0, color="0.4", linewidth=0.8)
        for lo, hi, status in zip(cert.leaves_lo[:, 0], cert.leaves_hi[:, 0], cert.leaves_status,
                                  strict=True):
            a.axvspan(lo, hi, color=STATUS_COLOURS[status][0], alpha=0.3, linewidth=0)
        a.set_xscale("log" if box.log[0] else "linear")
        a.set_xlabel(_label(box.names[0]))
        a.set_ylabel("decay rate - alpha [1/s]")
        a.set_title(title, fontsize="medium")
        handles += lines
        # decay rate - alpha at each point: the witness's is -abscissa, the worst point's margin_upper
        point = [(cert.witness, "witness", None if cert.witness_abscissa is None else -cert.witness_abscissa),
                 (cert.worst_point, "worst point", cert.margin_upper)]
        for where, label, decay in point:
            if where is not None:
                x = where[box.names[0]]
                y = decay - cert.alpha
                handles += a.plot(x, y, "*" if label == "witness" else "o", color="k", markersize=10,
                                  linestyle="", label=label)
    else:
        h = plot_margin_map(axes[0], axes[1], rate, ax=ax, xlabel=_label(box.names[0]),
                            ylabel=_label(box.names[1]), xlog=bool(box.log[0]), ylog=bool(box.log[1]),
                            title=title, colorbar_label="decay rate - alpha [1/s]"
                            + (f" (worst over {box.names[2]})" if box.ndim > 2 else ""))
        fig, ax_arr, lines = h.figure, h.axes, h.lines
        a = ax_arr.flat[0]
        for lo, hi, status in zip(cert.leaves_lo, cert.leaves_hi, cert.leaves_status, strict=True):
            colour = STATUS_COLOURS[status][0]
            a.add_patch(Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], facecolor=colour,
                                  edgecolor=colour, alpha=0.25, linewidth=0.6))
        for where, label, marker in ((cert.witness, "witness", "*"), (cert.worst_point, "worst point", "o")):
            if where is not None:
                handles += a.plot(where[box.names[0]], where[box.names[1]], marker, color="gold",
                                  markeredgecolor="k", markersize=12, linestyle="", label=label, zorder=5)
        finite = np.asarray(rate)[np.isfinite(rate)]
        if finite.size and finite.min() < 0.0 < finite.max():  # the contour is drawn only where it crosses
            handles.append(Line2D([], [], color="k", linewidth=1.6, label="boundary: decay rate = alpha"))
    present = sorted(set(cert.leaves_status), key=list(STATUS_COLOURS).index)
    handles += [Patch(facecolor=STATUS_COLOURS[s][0], alpha=0.5, label=STATUS_COLOURS[s][1]) for s in present]
    a.legend(handles=handles, loc="best", fontsize="small")
    return PlotHandle(fig, ax_arr, list(lines) + handles)
