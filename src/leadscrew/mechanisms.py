"""The mechanisms by which steady sliding loses stability, as flags.

Every unstable point of a stability map (:mod:`leadscrew.maps`), the design report and
the damper sizing name their mechanism by these bits; a point can carry several.
"""

from __future__ import annotations

__all__ = ["MECHANISMS", "MECHANISM_NAMES", "MODE_COUPLING", "NEGATIVE_SQUARED_FREQUENCY",
           "KINEMATIC_CONSTRAINT", "NEGATIVE_SLOPE", "mechanism_names"]

#: Two modes' frequencies merge and one pair grows: flutter, the mode-coupling
#: instability ((7.22) for the thread model, (7.36) for the support model).
MODE_COUPLING = 1
#: A coefficient of the characteristic polynomial is not positive: a squared frequency
#: has a negative real part (the damped form of a2 > 0 in (7.21)).
NEGATIVE_SQUARED_FREQUENCY = 2
#: D1 <= 0 in the support model: the kinematic constraint (7.48).
KINEMATIC_CONSTRAINT = 4

#: The friction coefficient falls with the sliding speed (mu'_ss < 0, negative damping):
#: unstable with the slope, stable (or marginal) when the same drive is analysed with mu'_ss = 0 at
#: mu_ss (:meth:`leadscrew.params.Drive.without_slope`). A drive that is unstable with
#: mu'_ss = 0 keeps the mechanism the chapter's rules give it there instead.
NEGATIVE_SLOPE = 8

#: Flag -> description, in the order of the flags.
MECHANISMS: dict[int, str] = {
    MODE_COUPLING: "mode coupling (7.22 / 7.36): two modes merge, flutter",
    NEGATIVE_SQUARED_FREQUENCY: "(7.21)-type: a squared frequency with negative real part",
    KINEMATIC_CONSTRAINT: "kinematic constraint (7.48): D1 <= 0",
    NEGATIVE_SLOPE: "negative slope: friction falling with speed, negative damping",
}

#: Flag -> short name (as ``leadscrew eig --json`` gives it).
MECHANISM_NAMES: dict[int, str] = {
    MODE_COUPLING: "mode coupling",
    NEGATIVE_SQUARED_FREQUENCY: "negative squared frequency",
    KINEMATIC_CONSTRAINT: "kinematic constraint",
    NEGATIVE_SLOPE: "negative slope",
}


def mechanism_names(flags: int) -> list[str]:
    """Short names of the mechanisms set in a sum of flags, in the order of the flags.

    Parameters
    ----------
    flags : int
        Sum of :data:`MECHANISMS` flags (0: none, a stable point).

    Returns
    -------
    list of str
        Values of :data:`MECHANISM_NAMES`.
    """
    return [name for flag, name in MECHANISM_NAMES.items() if int(flags) & flag]
