"""Typed errors of the runtime (files, processes, the bus, the command line)."""

from __future__ import annotations

from typing import Any

__all__ = ["CuppeError", "OptionError", "OutputExistsError", "UsageError"]


class CuppeError(RuntimeError):
    """Root of every error the runtime raises on bad input or a failed environment."""


class OutputExistsError(CuppeError):
    """An output file exists and ``--force`` was not given."""

    def __init__(self, path: str) -> None:
        self.path = path
        super().__init__(f"{path}: exists; pass --force to overwrite it")


class UsageError(CuppeError):
    """A flag or argument has a bad value: ``flag`` names it, ``value`` is what was given."""

    def __init__(self, flag: str, value: Any, problem: str) -> None:
        self.flag = flag
        self.value = value
        super().__init__(f"{flag}: {problem}")


class OptionError(CuppeError, ValueError):
    """A field of a runtime component's options has a bad value: ``name`` names the field,
    ``value`` is what was given, ``expected`` what it must be."""

    def __init__(self, name: str, value: Any, expected: str) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(f"{name} must be {expected}, got {value!r}")
