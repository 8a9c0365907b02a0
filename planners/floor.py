"""What a disc robot can reach and sweep of a map, by the project's definitions (the same as the
mission judge's), and what cuts floor off from it.

- :func:`disc_floor`: the reachable and the coverable pixels;
- :func:`floor_report`: the floor the plan cannot sweep, the passages narrower than the robot
  that cut it off, and the unreachable share.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from typing import Sequence

import cv2
import numpy as np
import numpy.typing as npt
import shapely

from planners.cspace import START_SEARCH_M, ConfigSpace
from planners.errors import positive_number
from planners.maps import GridMap
from planners.raster import beyond, within

__all__ = ["disc_floor", "swept_mask", "floor_report", "FloorReport", "Passage", "PASSAGE_MIN_M2", "UNREACHABLE_WARN"]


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
    _, labels = cv2.connectedComponents(space.astype(np.uint8), connectivity=8)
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


def swept_mask(grid: GridMap, coverable: npt.NDArray[np.bool_], path: Sequence[tuple[float, float]], radius_m: float,
               exact: npt.NDArray[np.bool_] | None = None) -> npt.NDArray[np.bool_]:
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
    out = sure.astype(bool) & coverable
    if exact is not None:
        out |= near.astype(bool) & coverable & ~exact
    rows, cols = np.nonzero(near.astype(bool) & coverable & ~out)
    if len(rows) and len(pts) >= 2:
        centres = grid.pixel_to_world(cols, rows)
        tree = shapely.STRtree(shapely.linestrings(np.stack([pts[:-1], pts[1:]], axis=1)))
        hit = tree.query(shapely.points(centres), predicate="dwithin", distance=radius_m + 1e-9)
        ok = np.zeros(len(rows), bool)
        ok[np.unique(hit[0])] = True
        out[rows[ok], cols[ok]] = True
    return out


@dataclass(frozen=True)
class Passage:
    """A passage too narrow for the robot, with floor behind it that the plan cannot sweep."""

    at_m: tuple[float, float]
    """Its narrowest point (where the walls on either side are farthest apart)."""
    clear_width_m: float
    """The clear width there, to a pixel: the free pixels across it."""
    floor_m2: float
    """The free floor behind it that the robot cannot sweep."""


@dataclass(frozen=True)
class FloorReport:
    """What the robot cannot reach of a map's free floor, by the project's definitions."""

    free_m2: float
    coverable_m2: float
    """By :func:`disc_floor`: the floor a disc of the robot's radius sweeps from the stations."""
    plan_coverable_m2: float
    """The floor within the robot radius of the plan's reachable space (it works on the square
    around the disc, which reaches less along slanted walls and through slanted doors)."""
    passages: tuple[Passage, ...]
    """The passages narrower than the robot, largest floor behind first; only those with at
    least :data:`PASSAGE_MIN_M2` behind them."""

    @property
    def unreachable_share(self) -> float:
        """Free floor that is not coverable, over free floor."""
        return 1.0 - self.coverable_m2 / self.free_m2 if self.free_m2 > 0 else 0.0


PASSAGE_MIN_M2 = 1.0
"""Floor behind a narrow passage that is worth a line of the report."""

UNREACHABLE_WARN = 0.05
"""An unreachable share above this deserves a warning."""


def _gap_px(free: npt.NDArray[np.bool_], row: int, col: int, d2: int) -> int:
    """The free pixels across the gap at a pixel ``d2`` square pixels from the nearest wall pixel:
    from that wall pixel, straight through the pixel, to the first wall pixel beyond."""
    h, w = free.shape
    d = math.sqrt(d2)
    k = int(math.ceil(d)) + 1
    best: tuple[int, int] | None = None
    for dr in range(-k, k + 1):
        for dc in range(-k, k + 1):
            if dr * dr + dc * dc == d2:
                r, c = row + dr, col + dc
                if not (0 <= r < h and 0 <= c < w) or not free[r, c]:
                    best = (r, c)
                    break
        if best is not None:
            break
    if best is None:
        return max(int(round(2 * d - 1)), 0)
    ur, uc = (row - best[0]) / d, (col - best[1]) / d
    step = 1
    while True:
        r, c = int(round(best[0] + ur * step)), int(round(best[1] + uc * step))
        if not (0 <= r < h and 0 <= c < w) or not free[r, c]:
            return step - 1
        step += 1


def floor_report(cs: ConfigSpace) -> FloorReport:
    """The free floor the plan cannot sweep, and the passages that cut it off.

    Floor behind a passage: a connected region (8-connected, at least :data:`PASSAGE_MIN_M2`) of
    free pixels farther than the robot radius from every pixel of the plan's reachable space. Its
    passage is its widest way out: the highest distance to the walls at which the pixels at least
    that far still join it to the robot's space (looked for near the region). The narrowest point
    is the pixel at that distance, on the way out and out of the robot's sweep, nearest to the
    swept floor; the clear width is the free pixels across the gap there, from its nearest wall
    pixel straight through it to the wall beyond. Regions whose way out is wider than the robot
    are left out (the plan's square footprint is at fault there, not the building): they show in
    the difference of :attr:`FloorReport.coverable_m2` and :attr:`FloorReport.plan_coverable_m2`.
    """
    grid = cs.grid
    res = grid.resolution_m_per_px
    r_px = cs.robot_radius_m / res
    px_m2 = res * res
    _, coverable = cs.disc_floor
    swept = within(cs.reachable_mask, r_px) & grid.free
    behind = grid.free & ~swept
    n, labels, stats, _ = cv2.connectedComponentsWithStats(behind.astype(np.uint8), connectivity=8)
    big = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] * px_m2 >= PASSAGE_MIN_M2 - 1e-9]
    passages = []
    # The passage of a region is its widest way out: the highest level of wall distance at which
    # pixels at least that far from the walls still join it to the robot's space. Levels are the
    # distances a pixel can have (square roots of whole numbers), from the robot radius down.
    pad = int(math.ceil(2 * r_px + 1.0 / res))
    margin = int(math.ceil(r_px)) + 2  # walls farther from the window than this do not change its levels
    h, w = grid.free.shape
    top = int(math.floor(r_px * r_px + 1e-9))
    for i in big:
        # Looked for in the region's box grown by a robot's width and a metre: a way out leads
        # to the robot's space nearby.
        x0, y0, bw, bh = (int(v) for v in stats[i, :4])
        r0, r1, c0, c1 = max(y0 - pad, 0), min(y0 + bh + pad, h), max(x0 - pad, 0), min(x0 + bw + pad, w)
        region = labels[r0:r1, c0:c1] == i
        inside = cs.reachable_mask[r0:r1, c0:c1]
        q0, q1, p0, p1 = max(r0 - margin, 0), min(r1 + margin, h), max(c0 - margin, 0), min(c1 + margin, w)
        # outside the image is wall; a window's edge inside it is not
        sub = np.pad(grid.free[q0:q1, p0:p1], ((int(q0 > 0), int(q1 < h)), (int(p0 > 0), int(p1 < w))), mode="edge")
        sub = np.pad(sub, 1, constant_values=False)
        dist = cv2.distanceTransform(sub.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        oy, ox = 1 + int(q0 > 0) + (r0 - q0), 1 + int(p0 > 0) + (c0 - p0)
        win = np.rint(dist[oy : oy + (r1 - r0), ox : ox + (c1 - c0)].astype(np.float64) ** 2)
        found = None
        for level2 in range(top, 0, -1):
            _, lab_t = cv2.connectedComponents((win >= level2).astype(np.uint8), connectivity=8)
            joined = np.intersect1d(lab_t[region & (win >= level2)], lab_t[inside])
            joined = joined[joined > 0]
            if len(joined):
                found = level2, np.isin(lab_t, joined) & (win == level2) & ~inside
                break
        area = round(float(stats[i, cv2.CC_STAT_AREA]) * px_m2, 3)
        if found is None or not found[1].any():
            continue  # walled off: no passage at all (it shows in the unreachable share)
        # The narrowest point: of that level's pixels on the way out that the robot cannot sweep,
        # the one nearest the swept floor (the door's mouth, not the rim of a room).
        out = found[1] & ~swept[r0:r1, c0:c1]
        rows, cols = np.nonzero(out if out.any() else found[1])
        near = cv2.distanceTransform((~swept[r0:r1, c0:c1]).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        k = int(np.argmin(near[rows, cols]))
        pr, pc = int(rows[k] + r0), int(cols[k] + c0)
        x, y = grid.pixel_to_world(pc, pr)[0]
        gap = _gap_px(grid.free, pr, pc, found[0])
        if gap * res <= 2 * cs.robot_radius_m + 1e-9:  # else the plan's square footprint is at fault, not the building
            passages.append(Passage((round(float(x), 3), round(float(y), 3)), round(gap * res, 3), area))
    passages.sort(key=lambda p: -p.floor_m2)
    return FloorReport(round(float(grid.free.sum()) * px_m2, 3), round(float(coverable.sum()) * px_m2, 3),
                       round(float(swept.sum()) * px_m2, 3), tuple(passages))
