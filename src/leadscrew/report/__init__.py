"""The design report: will a drive chatter, why, and what fixes it.

:func:`design_report` runs the analyses and returns a :class:`DesignReport`
(:mod:`.design`); :mod:`.html` renders it as a self-contained page.
"""

from .design import (
    BOUNDARY_PARAMETERS,
    DEFAULT_BOX_TEXT,
    DEFAULT_TUNE_BOUNDS,
    Answer,
    BoundaryDistance,
    DesignReport,
    Mechanism,
    default_tuning,
    default_uncertainty,
    design_report,
    fmt,
    load_direction,
)

__all__ = [
    "DesignReport",
    "Mechanism",
    "BoundaryDistance",
    "Answer",
    "design_report",
    "default_uncertainty",
    "default_tuning",
    "load_direction",
    "fmt",
    "BOUNDARY_PARAMETERS",
    "DEFAULT_TUNE_BOUNDS",
    "DEFAULT_BOX_TEXT",
]
