"""Argument types and checks shared by the subcommands."""

from __future__ import annotations

import argparse
import math
import os

from cuppe_runtime.errors import CuppeError, OutputExistsError

__all__ = ["positive_float", "nonneg_int", "point", "check_output", "map_path"]


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return v


def nonneg_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return v


def point(text: str) -> tuple[float, float]:
    """An argparse type: ``X,Y`` in metres."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y (two numbers in metres, comma between)") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite point")
    return (x, y)


def check_output(path: str | None, force: bool) -> None:
    """Refuse to overwrite an existing file without ``--force`` (checked before any work is done)."""
    if path is None:
        return
    if os.path.isdir(path):
        raise CuppeError(f"{path}: is a directory, expected a file name")
    if os.path.exists(path) and not force:
        raise OutputExistsError(path)
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise CuppeError(f"{path}: the folder {parent} does not exist")


def map_path(text: str) -> str:
    """A map argument: a file, or the name of a bundled map (``institute``)."""
    if os.path.exists(text) or os.sep in text or "." in os.path.basename(text):
        return text
    import cuppe_maps

    if text in cuppe_maps.names():
        return str(cuppe_maps.bundled(text))
    return text
