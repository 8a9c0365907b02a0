"""Gaps in the sweep filled by short detours from the tour's paths.

The boustrophedon paths leave floor unswept where the robot's disc cannot reach it from their
lines: the pocket between every second pair of line ends at a wall, the corners of walls, the
floor past a wall's ragged end. :func:`fill_gaps` measures what the whole tour leaves (by the
project's definitions, :mod:`planners.floor`), and for each gap of connected unswept pixels
considers one detour: from the nearest point of a visit's path straight to the point of the
robot's space nearest the gap, and back. The detours that sweep most floor per metre are taken
first, until the tour sweeps ``target`` of the coverable floor, or their length reaches
``budget`` times the tour's, or no detour sweeps anything more. Then the tour with its detours is
measured again, and what is left of the gaps gets a round of its own, up to ``rounds`` rounds.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import replace
from typing import NamedTuple

import cv2
import numpy as np
import shapely

from planners.cells import Decomposition
from planners.cspace import ConfigSpace
from planners.errors import ParameterError
from planners.floor import swept_mask
from planners.raster import beyond
from planners.roadmap import Route
from planners.tour import Visit

__all__ = ["fill_gaps", "Filled", "FILL_TARGET", "FILL_BUDGET", "FILL_REACH_M", "FILL_ROUNDS"]

XY = tuple[float, float]

FILL_TARGET = 0.9955
"""Share of the coverable floor the detours aim for."""

FILL_BUDGET = 0.06
"""At most this share of the tour's length goes to detours: a scanned building whose walls are
all nooks needs a few per cent of them to reach the target."""

FILL_ROUNDS = 3
"""Rounds of detours: each goes for what the ones before left of the gaps."""

FILL_REACH_M = 1.2
"""A detour is at most this far from the path (there, and as far back)."""


class Filled(NamedTuple):
    visits: list[Visit]
    detour_m: float
    detours: int
    swept: float
    """The share of the coverable floor (:func:`planners.floor.disc_floor`) that the whole tour,
    detours included, sweeps (the unload trips not counted)."""


def fill_gaps(
    cs: ConfigSpace,
    cells: Decomposition,
    visits: Sequence[Visit],
    routes: Sequence[Route],
    *,
    target: float = FILL_TARGET,
    budget: float = FILL_BUDGET,
    reach_m: float = FILL_REACH_M,
    rounds: int = FILL_ROUNDS,
) -> Filled:
    """The visits with detours into the gaps of their sweep, and what the tour then sweeps
    (see the module's docstring). ``cells``: the decomposition of ``cs.polygon``, whose search
    tree finds the point of the robot's space nearest each gap. A visit's first and last points
    stay, so the routes between the visits are unchanged.

    Up to ``rounds`` rounds: a gap larger than a detour's swath keeps a rest, which the next round
    measures and goes for again, within what is left of the budget."""
    if isinstance(rounds, bool) or not isinstance(rounds, int) or rounds < 1:
        raise ParameterError("rounds", rounds, "a whole number, 1 or more")
    allowance = budget * sum(route.length_m + _length(v.points) for v, route in zip(visits, routes, strict=True))
    out = Filled(list(visits), 0.0, 0, 0.0)
    for _ in range(rounds):
        got = _fill_round(cs, cells, out.visits, routes, target, allowance - out.detour_m, reach_m)
        out = Filled(got.visits, out.detour_m + got.detour_m, out.detours + got.detours, got.swept)
        if got.detours == 0 or got.swept >= target:
            break
    return out


def _fill_round(
    cs: ConfigSpace,
    cells: Decomposition,
    visits: Sequence[Visit],
    routes: Sequence[Route],
    target: float,
    allowance_m: float,
    reach_m: float,
) -> Filled:
    """One round of :func:`fill_gaps`: detours of at most ``allowance_m`` in all, at most one per gap."""
    grid = cs.grid
    r = cs.robot_radius_m
    _, coverable = cs.disc_floor
    total = int(coverable.sum())
    tour: list[XY] = []
    for v, route in zip(visits, routes, strict=True):
        tour.extend(route.points)
        tour.extend(v.points)
    if total == 0 or len(tour) < 2:
        return Filled(list(visits), 0.0, 0, 1.0 if total == 0 else 0.0)
    # Inside the robot's space, more than a pixel from its border, the lines of a cell are at most
    # twice the radius apart and sweep every point: only the band along the walls is decided.
    band = ~beyond(grid.free, r / grid.resolution_m_per_px + 2.0)
    swept = swept_mask(grid, coverable, tour, r, exact=band)
    have = int(swept.sum())
    need = int(math.ceil(target * total)) - have
    if need <= 0:
        return Filled(list(visits), 0.0, 0, have / total)
    missed = coverable & ~swept
    n, cc, stats, centroids = cv2.connectedComponentsWithStats(missed.astype(np.uint8), connectivity=8)
    labels = np.asarray(cc, dtype=np.int32)  # CV_32S
    if n <= 1:
        return Filled(list(visits), 0.0, 0, have / total)
    # The visits' segments, to find where each detour leaves from.
    seg_visit: list[int] = []
    seg_index: list[int] = []
    ends: list[tuple[XY, XY]] = []
    for i, v in enumerate(visits):
        for k in range(len(v.points) - 1):
            a, b = v.points[k], v.points[k + 1]
            if a != b:
                seg_visit.append(i)
                seg_index.append(k)
                ends.append((a, b))
    if not ends:
        return Filled(list(visits), 0.0, 0, have / total)
    tree = shapely.STRtree(np.asarray(shapely.linestrings(np.asarray(ends, dtype=np.float64)), dtype=np.object_))
    space = cs.polygon
    shapely.prepare(space)
    ring_xy, ring_id = shapely.get_coordinates(shapely.get_rings(space), return_index=True)
    same = ring_id[1:] == ring_id[:-1]
    walls = shapely.STRtree(
        np.asarray(shapely.linestrings(np.stack([ring_xy[:-1][same], ring_xy[1:][same]], axis=1)), dtype=np.object_)
    )
    # One detour per gap, all at once: its goal is the gap's centroid, or the point of the space
    # nearest to it; it leaves from the nearest point of a visit's path.
    cxy = grid.pixel_to_world(centroids[1:, 0], centroids[1:, 1])
    centres = shapely.points(cxy)
    # (the nearest cell of the decomposition, not the whole outline, finds the nearest point fast)
    cell_tree = cells.tree
    near_cell = cell_tree.query_nearest(centres, all_matches=False)[1]
    goals = shapely.get_point(shapely.shortest_line(cell_tree.geometries[near_cell], centres), 0)
    seg_of = tree.query_nearest(goals, all_matches=False)[1]
    lines = tree.geometries[seg_of]
    leaves = shapely.line_interpolate_point(lines, shapely.line_locate_point(lines, goals))
    legs = np.asarray(
        shapely.linestrings(np.stack([shapely.get_coordinates(leaves), shapely.get_coordinates(goals)], axis=1)),
        dtype=np.object_,
    )
    d = shapely.length(legs)
    ok = (d > 1e-6) & (d <= reach_m)
    # A leg must not cross the outline (it starts inside a cell and ends on one; its midpoint is
    # tested too, for a leg through a vertex of the outline).
    idx = np.nonzero(ok)[0]
    if len(idx):
        crossing = np.unique(walls.query(legs[idx], predicate="crosses")[0])
        ok[idx[crossing]] = False
        idx = np.nonzero(ok)[0]
        mid = shapely.get_coordinates(shapely.line_interpolate_point(legs[idx], 0.5, normalized=True))
        ok[idx[~shapely.intersects_xy(space, mid[:, 0], mid[:, 1])]] = False
    # What each sweeps of its own gap: the gap's pixels within the radius of the leg.
    rows_all, cols_all = np.nonzero(missed)
    lab_all = labels[rows_all, cols_all] - 1
    use = ok[lab_all]
    xy = grid.pixel_to_world(cols_all[use], rows_all[use])
    hit = shapely.distance(legs[lab_all[use]], shapely.points(xy)) <= r + 1e-9
    gain = np.bincount(lab_all[use][hit], minlength=n - 1)
    leave_xy = shapely.get_coordinates(leaves)
    goal_xy = shapely.get_coordinates(goals)
    candidates = [
        (
            gain[j] / (2 * d[j]),
            int(seg_of[j]),
            (float(leave_xy[j, 0]), float(leave_xy[j, 1])),
            (float(goal_xy[j, 0]), float(goal_xy[j, 1])),
            int(gain[j]),
            2 * float(d[j]),
        )
        for j in np.nonzero(ok & (gain > 0))[0]
    ]
    candidates.sort(key=lambda c: -c[0])
    chosen: dict[int, list[tuple[float, XY, XY]]] = {}
    got, spent = 0, 0.0
    for _, s, leave, goal, gain_px, cost in candidates:
        if got >= need or spent + cost > allowance_m:
            break
        a, _ = ends[s]
        chosen.setdefault(s, []).append((math.hypot(leave[0] - a[0], leave[1] - a[1]), leave, goal))
        got += gain_px
        spent += cost
    if not chosen:
        return Filled(list(visits), 0.0, 0, have / total)
    out = list(visits)
    by_visit: dict[int, dict[int, list[tuple[float, XY, XY]]]] = {}
    for s, stops in chosen.items():
        by_visit.setdefault(seg_visit[s], {})[seg_index[s]] = sorted(stops)
    for i, per_seg in by_visit.items():
        pts = visits[i].points
        new: list[XY] = []
        for k, p in enumerate(pts):
            new.append(p)
            for _, leave, goal in per_seg.get(k, ()):
                new.extend([leave, goal, leave])
        out[i] = replace(visits[i], points=tuple(new))
    count = sum(len(v) for v in chosen.values())
    return Filled(out, spent, count, (have + got) / total)


def _length(points: Sequence[XY]) -> float:
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in itertools.pairwise(points))
