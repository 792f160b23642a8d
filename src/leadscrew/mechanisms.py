"""The mechanisms by which steady sliding loses stability, as flags.

Every unstable point of a stability map (:mod:`leadscrew.maps`), the design report and
the damper sizing name their mechanism by these bits; a point can carry several.
"""

from __future__ import annotations

__all__ = ["MECHANISMS", "MODE_COUPLING", "NEGATIVE_SQUARED_FREQUENCY", "KINEMATIC_CONSTRAINT"]

#: Two modes' frequencies merge and one pair grows: flutter, the mode-coupling
#: instability ((7.22) for the thread model, (7.36) for the support model).
MODE_COUPLING = 1
#: A coefficient of the characteristic polynomial is not positive: a squared frequency
#: has a negative real part (the damped form of a2 > 0 in (7.21)).
NEGATIVE_SQUARED_FREQUENCY = 2
#: D1 <= 0 in the support model: the kinematic constraint (7.48).
KINEMATIC_CONSTRAINT = 4

#: Flag -> description, in the order of the flags.
MECHANISMS: dict[int, str] = {
    MODE_COUPLING: "mode coupling (7.22 / 7.36): two modes merge, flutter",
    NEGATIVE_SQUARED_FREQUENCY: "(7.21)-type: a squared frequency with negative real part",
    KINEMATIC_CONSTRAINT: "kinematic constraint (7.48): D1 <= 0",
}
