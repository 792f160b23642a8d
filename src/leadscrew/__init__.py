"""leadscrew: friction-induced vibration of lead screw drives.

Models, linear stability analysis and python-control export for the drives of
Chapter 7 of Vahid-Araghi & Golnaraghi, *Friction-Induced Vibration in Lead Screw
Drives* (Springer, 2011).

Everything here (``leadscrew.Drive``, ``leadscrew.get_model``, ...) and the analyses'
front doors (``leadscrew.simulate``, ``leadscrew.stability_map``, ...) are loaded on
first use, so ``import leadscrew`` stays light: the command line's ``--help`` loads
neither CasADi nor Numba nor SciPy.
"""

import importlib
from typing import Any

from . import (
    _cache,  # noqa: F401 - first: a writable Numba cache before Numba is imported
    _moved,
)
from .errors import LeadscrewError, ParameterError, SolverError

#: The package's names and the analyses' front doors, by the module that holds each.
_LAZY = {
    "Drive": "leadscrew.params",
    "DEFAULTS": "leadscrew.params",
    "UNITS": "leadscrew.params",
    "LeadScrewModel": "leadscrew.models",
    "CompliantThreads": "leadscrew.models",
    "CompliantSupports": "leadscrew.models",
    "ThreeDOF": "leadscrew.models",
    "MODELS": "leadscrew.models",
    "get_model": "leadscrew.models",
    "LinearModel": "leadscrew.linear",
    "ModalAnalysis": "leadscrew.linear",
    "eigenvalue_loci": "leadscrew.loci",
    "unstable_intervals": "leadscrew.loci",
    "stability_map": "leadscrew.maps",
    "parameter_loop": "leadscrew.locus",
    "simulate": "leadscrew.simulation",
    "optimize_damping": "leadscrew.design",
    "design_report": "leadscrew.report",
}

__all__ = [
    "LeadscrewError",
    "ParameterError",
    "SolverError",
    *_LAZY,
]

__version__ = "0.2.0"

_moved.install()


def __getattr__(name: str) -> Any:
    """Load a name of :data:`__all__` from its module on first use."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
