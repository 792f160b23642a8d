"""The design report: will a drive chatter, why, and what fixes it.

:func:`design_report` (:mod:`.design`) runs the analyses and returns a
:class:`DesignReport` (:mod:`.results`), whose prose comes from :mod:`._narrative`;
:mod:`.html` renders it as a self-contained page with the figures of
:mod:`leadscrew.plotting.report`. Data flows one way: design -> results -> html.
"""

from ._format import fmt, load_direction
from .design import (
    BOUNDARY_PARAMETERS,
    DEFAULT_BOX_TEXT,
    DEFAULT_REQUIRED_MARGIN,
    DEFAULT_TUNE_BOUNDS,
    FIX_PARAMETERS,
    default_tuning,
    default_uncertainty,
    design_report,
    least_damping_weights,
)
from .results import Answer, BoundaryDistance, DesignReport, Fix, Mechanism

__all__ = [
    "DesignReport",
    "Mechanism",
    "BoundaryDistance",
    "Fix",
    "Answer",
    "design_report",
    "default_uncertainty",
    "default_tuning",
    "load_direction",
    "fmt",
    "BOUNDARY_PARAMETERS",
    "DEFAULT_TUNE_BOUNDS",
    "DEFAULT_BOX_TEXT",
    "DEFAULT_REQUIRED_MARGIN",
    "FIX_PARAMETERS",
    "least_damping_weights",
]
