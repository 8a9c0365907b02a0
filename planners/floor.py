"""What a disc robot can reach and sweep of a map, by the project's definitions (the same as the
mission judge's).

- :func:`disc_floor`: the reachable and the coverable pixels;
- :func:`swept_mask`: the pixels a path sweeps.

:func:`planners.metrics.floor_report` tells what of the floor the plan cannot sweep.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np
import numpy.typing as npt
import shapely

from planners.errors import positive_number
from planners.maps import GridMap
from planners.raster import beyond, within

__all__ = ["disc_floor", "swept_mask", "START_SEARCH_M"]

START_SEARCH_M = 1.0
"""A station too close to a wall starts the robot at the nearest free point within this distance."""


def disc_floor(grid: GridMap, robot_radius_m: float) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    """The floor a disc of ``robot_radius_m`` can reach and can sweep, by the project's
    definitions (the same as the mission judge's): ``(reachable, coverable)``.

    - reachable: pixels whose centre is more than the radius from every wall pixel's centre, in
      the 8-connected components that hold the reachable pixel nearest a station (within
      :data:`START_SEARCH_M` of it);
    - coverable: free pixels whose centre is at most the radius from a reachable pixel's centre.

    The plan itself works on a square around the disc (:mod:`planners.cspace`), which reaches
    less at the corners of walls and along walls at an angle to it; this is what its coverage is
    measured against.
    """
    res = grid.resolution_m_per_px
    r_px = positive_number("robot_radius_m", robot_radius_m) / res
    space = beyond(grid.free, r_px)
    _, cc = cv2.connectedComponents(space.astype(np.uint8), connectivity=8)
    labels = np.asarray(cc, dtype=np.int32)  # CV_32S
    keep: set[int] = set()
    reach = int(math.ceil(START_SEARCH_M / res))
    for col, row in grid.world_to_index(np.asarray(grid.stations_m, dtype=np.float64).reshape(-1, 2)):
        r0, c0 = max(int(row) - reach, 0), max(int(col) - reach, 0)
        rows, cols = np.nonzero(space[r0 : max(int(row) + reach + 1, 0), c0 : max(int(col) + reach + 1, 0)])
        if len(rows) == 0:
            continue
        d2 = (cols + c0 - col) ** 2 + (rows + r0 - row) ** 2
        i = int(np.argmin(d2))  # ties: the first in row-major order, as over the whole image
        if d2[i] * res**2 <= START_SEARCH_M**2 + 1e-9:
            keep.add(int(labels[rows[i] + r0, cols[i] + c0]))
    lut = np.zeros(int(labels.max()) + 1, bool)
    lut[sorted(keep)] = True
    reachable = lut[labels] & space
    return reachable, within(reachable, r_px) & grid.free


def swept_mask(
    grid: GridMap,
    coverable: npt.NDArray[np.bool_],
    path: Sequence[tuple[float, float]],
    radius_m: float,
    exact: npt.NDArray[np.bool_] | None = None,
) -> npt.NDArray[np.bool_]:
    """The pixels of ``coverable`` whose centre is at most ``radius_m`` from the polyline ``path``.

    Pixels surely inside are found by drawing the path thinner than the disc (cv2 widens a line by
    about a pixel: 1.5 px short of the radius); the rest near the path are decided exactly, or,
    with ``exact``, only those of that mask (the others near the path count as swept)."""
    pts = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    r_px = radius_m / grid.resolution_m_per_px
    sure = np.zeros(grid.free.shape, np.uint8)
    near = np.zeros(grid.free.shape, np.uint8)
    px = np.round(grid.world_to_pixel(pts) * 8).astype(np.int32)
    inner = max(1, int(2 * math.floor(r_px - 2.0)) + 1)
    outer = int(2 * math.ceil(r_px + 1.0)) + 1
    cv2.polylines(sure, [px], False, 1, inner, cv2.LINE_8, 3)
    cv2.polylines(near, [px], False, 1, outer, cv2.LINE_8, 3)
    out: npt.NDArray[np.bool_] = sure.astype(bool) & coverable
    if exact is not None:
        out |= near.astype(bool) & coverable & ~exact
    rows, cols = np.nonzero(near.astype(bool) & coverable & ~out)
    if len(rows) and len(pts) >= 2:
        centres = grid.pixel_to_world(cols, rows)
        tree = shapely.STRtree(np.asarray(shapely.linestrings(np.stack([pts[:-1], pts[1:]], axis=1)), dtype=np.object_))
        hit = tree.query(shapely.points(centres), predicate="dwithin", distance=radius_m + 1e-9)
        ok = np.zeros(len(rows), bool)
        ok[np.unique(hit[0])] = True
        out[rows[ok], cols[ok]] = True
    return out
