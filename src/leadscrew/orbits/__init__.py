"""Stick-slip limit cycles as periodic orbits of the hybrid system.

:func:`periodic_orbit` finds the orbit a run ends on by shooting with its mode
sequence fixed (Newton with the exact derivatives of the affine modes, or IDAS
forward sensitivities where the friction coefficient mu(v) depends on the speed) and
gives its period, shape, mode sequence and Floquet multipliers (:class:`PeriodicOrbit`).
"""

from .continuation import ContinuationResult, continuation
from .orbit import MAX_PERIOD_K, PeriodicOrbit, periodic_orbit

__all__ = ["periodic_orbit", "PeriodicOrbit", "continuation", "ContinuationResult", "MAX_PERIOD_K"]
