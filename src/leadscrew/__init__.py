"""leadscrew: friction-induced vibration of lead screw drives.

Models, linear stability analysis and python-control export for the drives of
Chapter 7 of Vahid-Araghi & Golnaraghi, *Friction-Induced Vibration in Lead Screw
Drives* (Springer, 2011).

The analyses' front doors are importable from here too (``leadscrew.simulate``,
``leadscrew.stability_map``, ...); each is loaded on first use, so ``import leadscrew``
stays light.
"""

import importlib
from typing import Any

from . import (
    _cache,  # noqa: F401 - first: a writable Numba cache before Numba is imported
    _moved,
)
from .errors import LeadscrewError, ParameterError, SolverError
from .linear import LinearModel, ModalAnalysis
from .models import MODELS, CompliantSupports, CompliantThreads, LeadScrewModel, ThreeDOF, get_model
from .params import DEFAULTS, UNITS, Drive

#: Front doors of the analyses, by the module that holds each.
_LAZY = {
    "eigenvalue_loci": "leadscrew.loci",
    "unstable_intervals": "leadscrew.loci",
    "stability_map": "leadscrew.maps",
    "parameter_loop": "leadscrew.locus",
    "simulate": "leadscrew.simulation",
    "optimize_damping": "leadscrew.design",
    "design_report": "leadscrew.report",
}

__all__ = [
    "Drive",
    "DEFAULTS",
    "UNITS",
    "LeadScrewModel",
    "CompliantThreads",
    "CompliantSupports",
    "ThreeDOF",
    "MODELS",
    "get_model",
    "LinearModel",
    "ModalAnalysis",
    "LeadscrewError",
    "ParameterError",
    "SolverError",
    *_LAZY,
]

__version__ = "0.2.0"

_moved.install()


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
