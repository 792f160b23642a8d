"""Design tools: robust damper sizing over an uncertainty box.

:func:`optimize_damping` is the front door; :mod:`.box` holds the uncertainty box and
the dense worst-case scans, :mod:`.nlp` the CasADi scenario problem and
:mod:`.exchange` the scenario exchange between them (rounds, safeguard, ranking).
"""

from .box import UncertaintyBox, WorstCase, margins, worst_case, worst_case_map
from .damping import DAMPING_COEFFICIENTS, OBJECTIVES, STATUSES, DampingDesign, optimize_damping

__all__ = [
    "optimize_damping",
    "DampingDesign",
    "DAMPING_COEFFICIENTS",
    "OBJECTIVES",
    "STATUSES",
    "UncertaintyBox",
    "WorstCase",
    "margins",
    "worst_case",
    "worst_case_map",
]
