"""Exceptions raised by leadscrew.

Every error says what to change: the parameter, the rule it broke and, where it
helps, the value that would satisfy it.
"""

from __future__ import annotations

__all__ = ["LeadscrewError", "ParameterError", "SolverError"]


class LeadscrewError(Exception):
    """Base class of all errors raised by leadscrew."""


class ParameterError(LeadscrewError, ValueError):
    """A drive parameter or a user option violates a rule of the models.

    Parameters
    ----------
    name : str
        The offending parameter or option, as the user spells it.
    rule : str
        One sentence stating the rule and, where useful, the value seen.
    """

    def __init__(self, name: str, rule: str) -> None:
        self.name = name
        self.rule = rule
        super().__init__(f"{name}: {rule}")


class SolverError(LeadscrewError, RuntimeError):
    """A numerical solver failed; the message says where and why."""
