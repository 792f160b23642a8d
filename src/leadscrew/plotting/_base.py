"""The handle every plot returns, and figure creation and saving in one place."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["PlotHandle", "new_axes", "save_figure"]


@dataclass(frozen=True)
class PlotHandle:
    """What a plot function returns: the figure, its axes and the drawn artists.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
    axes : numpy.ndarray of matplotlib.axes.Axes
        Always an array (possibly 0-d for a single axes); ``axes.flat`` iterates.
    lines : list
        The main artists drawn (lines, collections, images), in drawing order.
    """

    figure: Any
    axes: Any
    lines: list = field(default_factory=list)

    def savefig(self, path: str | Path, **kwargs: Any) -> Path:
        """Save the figure (PNG by default at 150 dpi); returns the path.

        Parameters
        ----------
        path : str or Path
            Output file; its suffix chooses the format.
        **kwargs
            Passed to :func:`save_figure`.
        """
        return save_figure(self.figure, path, **kwargs)


def new_axes(ax: Any = None, *, nrows: int = 1, ncols: int = 1, figsize: tuple[float, float] | None = None,
             **subplot_kw: Any):
    """Return ``(figure, axes_array)``: the given axes, or a new figure of nrows x ncols.

    Uses matplotlib's object API only (no pyplot state), so it is safe in scripts,
    servers and worker processes.

    Parameters
    ----------
    ax : matplotlib.axes.Axes or array of Axes, optional
        Axes to draw into; a new figure is made when omitted.
    nrows, ncols : int, optional
        Grid of the new figure's axes.
    figsize : tuple of float, optional
        Size of the new figure in inches; scaled from the grid when omitted.
    **subplot_kw
        Passed to :meth:`matplotlib.figure.Figure.subplots`.
    """
    import numpy as np
    from matplotlib.figure import Figure

    if ax is not None:
        axes = np.asarray(ax, dtype=object)
        return axes.flat[0].figure, axes
    fig = Figure(figsize=figsize or (6.4 * ncols ** 0.8, 4.2 * nrows ** 0.8), layout="constrained")
    axes = np.asarray(fig.subplots(nrows, ncols, squeeze=False, **subplot_kw), dtype=object)
    return fig, axes if axes.size > 1 else axes.reshape(())


def save_figure(fig: Any, path: str | Path, *, dpi: int = 150, **kwargs: Any) -> Path:
    """Save ``fig`` to ``path`` (parent folders created).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        Output file; its suffix chooses the format.
    dpi : int, optional
        Resolution of raster formats.
    **kwargs
        Passed to :meth:`matplotlib.figure.Figure.savefig`.

    Returns
    -------
    Path
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, **kwargs)
    return path
