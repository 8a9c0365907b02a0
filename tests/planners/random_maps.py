"""A hypothesis strategy for random rectilinear buildings, shared by the cell and road map tests."""

from __future__ import annotations

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st

from planners.cspace import ConfigSpace, build_cspace
from planners.errors import StationError
from planners.maps import grid_from_image

Case = tuple[np.ndarray, float, tuple[int, int]]


@st.composite
def rectilinear_maps(draw: st.DrawFn) -> Case:
    """A random union of rectangles carved into a wall image, some pillars and one-pixel walls.

    Returns the image, a robot radius and the start pixel (col, row): the centre of the first
    rectangle, which is always at least 10 px wide so that the robot fits.
    """
    n = draw(st.integers(40, 80))
    img = np.zeros((n, n), np.uint8)
    rects = draw(
        st.lists(
            st.tuples(st.integers(1, n - 12), st.integers(1, n - 12), st.integers(10, n // 2), st.integers(10, n // 2)),
            min_size=2,
            max_size=8,
        )
    )
    for x, y, w, h in rects:
        img[y : min(y + h, n - 1), x : min(x + w, n - 1)] = 255
    for x, y, w, h in draw(
        st.lists(
            st.tuples(st.integers(1, n - 2), st.integers(1, n - 2), st.integers(1, 5), st.integers(1, 5)), max_size=4
        )
    ):
        img[y : y + h, x : x + w] = 0
    for vertical, at, a, b in draw(
        st.lists(st.tuples(st.booleans(), st.integers(1, n - 2), st.integers(0, n), st.integers(0, n)), max_size=2)
    ):
        lo, hi = sorted((a, b))
        if vertical:
            img[lo:hi, at] = 0
        else:
            img[at, lo:hi] = 0
    x, y, w, h = rects[0]
    start = (x + (min(x + w, n - 1) - x) // 2, y + (min(y + h, n - 1) - y) // 2)
    radius = draw(st.floats(0.2, 0.4))
    return img, radius, start


def random_cspace(case: Case) -> ConfigSpace:
    img, radius, (col, row) = case
    g = grid_from_image(img)
    start = g.pixel_to_world(col, row)[0]
    try:
        cs = build_cspace(g, robot_radius_m=radius, start_m=(float(start[0]), float(start[1])))
    except StationError:
        assume(False)  # a pillar or a wall landed on the start
    return cs
