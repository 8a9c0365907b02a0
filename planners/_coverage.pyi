"""Types of the C coverage of a rectangle (``_coverage.c``); :func:`planners.coverage._rectangle_coverage_py`
is its reference."""

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

_XY = tuple[float, float]

def rectangle(
    ring: Sequence[Sequence[float]] | npt.NDArray[np.float64],
    spacing: float,
    turn_cost: float,
    doors: Sequence[tuple[_XY, _XY]],
    shared: int,
    /,
) -> tuple[tuple[_XY, ...], tuple[_XY, ...], _XY, tuple[tuple[_XY, ...], ...], int, _XY, float, tuple[float, ...]]:
    """(p0, p1, direction, loops, loop_lines, loop_direction, length, loop_lengths)."""
