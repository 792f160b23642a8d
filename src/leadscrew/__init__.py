"""leadscrew: friction-induced vibration of lead screw drives.

Models, linear stability analysis and python-control export for the drives of
Chapter 7 of Vahid-Araghi & Golnaraghi, *Friction-Induced Vibration in Lead Screw
Drives* (Springer, 2011).
"""

from .errors import LeadscrewError, ParameterError, SolverError
from .linear import LinearModel, ModalAnalysis
from .models import MODELS, CompliantSupports, CompliantThreads, LeadScrewModel, ThreeDOF, get_model
from .params import DEFAULTS, UNITS, Drive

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
]

__version__ = "0.1.0"
