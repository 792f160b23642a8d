"""Figures of leadscrew results.

Numerics never import this package at module level; each result's ``plot`` method
imports the matching module here when called. Every plot function takes an optional
``ax`` (or ``axes``) to draw into and returns a :class:`PlotHandle`.
"""

from ._base import PlotHandle, new_axes, save_figure

__all__ = ["PlotHandle", "new_axes", "save_figure"]
