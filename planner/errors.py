"""Errors raised by the planning core.

Each class also inherits the builtin it means, so callers may catch either (BoTorch / aiohttp style).
Messages name the field, the value received and the unit or shape expected.
"""

from __future__ import annotations


class PlannerError(Exception):
    """Root of every error the planning core raises on purpose."""


class InvalidScenarioError(PlannerError, ValueError):
    """A scenario, parameter set or input array is malformed or inconsistent.

    Attributes
    ----------
    field:
        Dotted name of the offending field (e.g. ``"sectors[1].entry_enu_m"``), or ``""``.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}" if field else message)


class InfeasibleRequestError(PlannerError, ValueError):
    """The request cannot be satisfied (e.g. the budget is shorter than the straight line)."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}" if field else message)


class NoFeasiblePathError(PlannerError):
    """No path satisfying the safety constraints was found within the search budget."""


class SortieTooLongError(NoFeasiblePathError):
    """Paths otherwise safe whose sorties outlast the air-time budget: ``factors`` (uav_id -> budget / sortie
    time, < 1) say by how much each such UAV's length budget should shrink."""

    def __init__(self, message: str, factors: dict[str, float]) -> None:
        self.factors = factors
        super().__init__(message)


def require(condition: bool, field: str, message: str) -> None:
    """Raise :class:`InvalidScenarioError` for ``field`` unless ``condition`` holds."""
    if not condition:
        raise InvalidScenarioError(field, message)
