"""Nonlinear stick-slip simulation of the chapter's models (its Section 7.4).

``simulate(model, ...)`` runs the hybrid simulator (slip+, slip-, stick, with located
mode switches), exactly in closed form where every mode is affine or on CasADi's IDAS,
or the smooth-friction cross-check, and returns a
:class:`SimulationResult` with the Poincare section, spectrum, amplitude and stick
fraction of the motion.
"""

from ._options import check_options, nonlinear_parameter
from .result import MODE_NAMES, Event, SimulationResult, Status
from .run import BACKENDS, default_ic, simulate

__all__ = [
    "simulate", "check_options", "nonlinear_parameter", "SimulationResult", "Event", "Status", "MODE_NAMES",
    "BACKENDS", "default_ic",
]
