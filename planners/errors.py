"""Typed errors of the planning library.

Every error the library raises on bad input derives from :class:`PlannerError` (a ``ValueError``)
and keeps the offending value as an attribute, so that callers can react to it and the CLI can turn
it into one readable line.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "positive_number",
    "nonnegative_number",
    "PlannerError",
    "MapError",
    "MapFormatError",
    "MapContentError",
    "StationError",
    "ParameterError",
    "RouteError",
]


class PlannerError(ValueError):
    """Root of every error raised by :mod:`planners` on bad input."""


class MapError(PlannerError):
    """A map file (or its YAML sidecar) cannot be used.

    Parameters
    ----------
    path
        The file at fault.
    problem
        What is wrong, naming the field and the value found.
    value
        The bad value itself, when there is one.
    """

    def __init__(self, path: str, problem: str, value: Any = None) -> None:
        self.path = str(path)
        self.problem = problem
        self.value = value
        super().__init__(f"{self.path}: {problem}")


class MapFormatError(MapError):
    """The file is not a readable map (missing, empty, not a PGM, truncated, bad YAML keys)."""


class MapContentError(MapError):
    """The map reads fine but cannot be planned on (no free floor, no station, ...)."""


class StationError(MapContentError):
    """A station (or the requested start) lies where the robot cannot stand."""


class ParameterError(PlannerError):
    """An option is out of range: ``name`` is the option, ``value`` what was given."""

    def __init__(self, name: str, value: Any, expected: str) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(f"{name} must be {expected}, got {value!r}")


def positive_number(name: str, value: Any, expected: str = "a positive number of metres") -> float:
    """``value`` as a float if it is a finite real number > 0, else :class:`ParameterError`.

    >>> positive_number("spacing_m", 0.8)
    0.8
    """
    import math

    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ParameterError(name, value, expected)
    return float(value)


def nonnegative_number(name: str, value: Any, expected: str = "a number of metres, 0 or more") -> float:
    """``value`` as a float if it is a finite real number >= 0, else :class:`ParameterError`.

    >>> nonnegative_number("turn_cost_m", 0)
    0.0
    """
    import math

    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise ParameterError(name, value, expected)
    return float(value)


class RouteError(PlannerError):
    """A route was asked for between points that are not both in the reachable space."""

    def __init__(self, problem: str, value: Any = None) -> None:
        self.value = value
        super().__init__(problem)
