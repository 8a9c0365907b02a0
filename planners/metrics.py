"""Measures of a plan and a mission, for the summary, the reports, the tests and the benchmarks: the
swept share of the coverable floor on the map's pixel grid (:class:`CoverageJudge`), the floor the
plan cannot sweep and the passages that cut it off (:func:`floor_report`), and exact shortest paths
inside the free space (:func:`geodesic_length`, :class:`Geodesics`), the reference the road map's
routes are measured against.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import Polygon

from planners.cspace import ConfigSpace
from planners.floor import swept_mask
from planners.geometry import XY
from planners.raster import within

__all__ = [
    "CoverageJudge",
    "floor_report",
    "FloorReport",
    "Passage",
    "PASSAGE_MIN_M2",
    "UNREACHABLE_WARN",
    "geodesic_length",
    "Geodesics",
]


class CoverageJudge:
    """Swept floor over coverable floor, on the map's pixel grid, by the project's definitions
    (:func:`planners.floor.disc_floor`, the same as the mission judge's).

    Coverable: every free pixel whose centre is within the robot radius of a pixel the robot's
    disc can reach from a station. Swept: every coverable pixel whose centre is within the robot
    radius of the driven path. Pixels surely inside are found by drawing the path thinner than
    the disc; the rest near the path are decided exactly.
    """

    def __init__(self, cspace: ConfigSpace) -> None:
        self.grid = cspace.grid
        self.r_m = cspace.robot_radius_m
        _, self.coverable = cspace.disc_floor
        self.total = int(self.coverable.sum())

    def swept(self, path: Sequence[XY]) -> npt.NDArray[np.bool_]:
        return swept_mask(self.grid, self.coverable, path, self.r_m)

    def ratio(self, path: Sequence[XY]) -> float:
        if self.total == 0:
            return 1.0
        return float(self.swept(path).sum()) / self.total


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
    return FloorReport(
        round(float(grid.free.sum()) * px_m2, 3),
        round(float(coverable.sum()) * px_m2, 3),
        round(float(swept.sum()) * px_m2, 3),
        tuple(passages),
    )


def geodesic_length(polygon: Polygon, a: XY, b: XY) -> float:
    """Length of the true shortest path from ``a`` to ``b`` inside ``polygon`` (visibility graph).

    Quadratic in the number of vertices: a reference for tests and benchmarks, not for planning.
    """
    verts: list[tuple[float, ...]] = [a, b]
    for ring in [polygon.exterior, *polygon.interiors]:
        verts.extend(tuple(c) for c in list(ring.coords)[:-1])
    pts = np.asarray(verts, dtype=np.float64)
    n = len(pts)
    ii, jj = np.triu_indices(n, 1)
    lines = np.asarray(shapely.linestrings(np.stack([pts[ii], pts[jj]], axis=1)), dtype=np.object_)
    shapely.prepare(polygon)
    ok = shapely.covers(polygon, lines)
    w = np.hypot(*(pts[ii] - pts[jj]).T)
    adj: list[list[tuple[int, float]]] = [[] for _ in range(n)]
    for i, j, o, wt in zip(ii.tolist(), jj.tolist(), ok.tolist(), w.tolist(), strict=True):
        if o:
            adj[i].append((j, wt))
            adj[j].append((i, wt))
    dist = [math.inf] * n
    dist[0] = 0.0
    heap = [(0.0, 0)]
    while heap:
        d, i = heapq.heappop(heap)
        if i == 1:
            return d
        if d > dist[i]:
            continue
        for j, wt in adj[i]:
            if d + wt < dist[j]:
                dist[j] = d + wt
                heapq.heappush(heap, (d + wt, j))
    return math.inf


class Geodesics:
    """Exact shortest paths inside a polygon with holes, for many queries: a visibility graph over
    its reflex vertices only (a shortest path bends nowhere else), built once.

    Building tests the pairs of reflex vertices that a shortest path could join (tangent at both)
    for visibility, vectorised; each query then adds its two ends and runs a Dijkstra. A reference
    for benchmarks, like :func:`geodesic_length`.
    """

    def __init__(self, polygon: Polygon) -> None:
        from shapely.geometry.polygon import orient

        poly = orient(polygon, 1.0)  # exterior counter-clockwise, holes clockwise: free space on the left
        pts, before, after = [], [], []
        for ring in [poly.exterior, *poly.interiors]:
            v = np.asarray(ring.coords)[:-1]
            if len(v) < 3:
                continue
            prev, nxt = np.roll(v, 1, axis=0), np.roll(v, -1, axis=0)
            cross = (v[:, 0] - prev[:, 0]) * (nxt[:, 1] - v[:, 1]) - (v[:, 1] - prev[:, 1]) * (nxt[:, 0] - v[:, 0])
            reflex = cross < -1e-12  # a right turn: the free space bends around it
            pts.append(v[reflex])
            before.append(prev[reflex])
            after.append(nxt[reflex])
        self.polygon = polygon
        shapely.prepare(polygon)
        self.nodes = np.concatenate(pts) if pts else np.empty((0, 2))
        self._before = np.concatenate(before) if before else np.empty((0, 2))
        self._after = np.concatenate(after) if after else np.empty((0, 2))
        n = len(self.nodes)
        self._adj: list[list[tuple[int, float]]] = [[] for _ in range(n)]
        if n >= 2:
            ii, jj = np.triu_indices(n, 1)
            # A shortest path turns at a reflex vertex only around it: both of the vertex's
            # neighbours lie on one side of the line it leaves along. Other pairs are never used.
            keep = self._tangent(ii, self.nodes[jj]) & self._tangent(jj, self.nodes[ii])
            ii, jj = ii[keep], jj[keep]
            ok = self._visible(self.nodes[ii], self.nodes[jj])
            w = np.hypot(*(self.nodes[ii] - self.nodes[jj]).T)
            for i, j, wt in zip(ii[ok].tolist(), jj[ok].tolist(), w[ok].tolist(), strict=True):
                self._adj[i].append((j, wt))
                self._adj[j].append((i, wt))

    def _tangent(self, idx: npt.NDArray[np.int64], other: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        """Whether the line from node ``idx`` to ``other`` has both of the node's neighbours on one side."""
        v = self.nodes[idx]
        d = other - v
        p, q = self._before[idx] - v, self._after[idx] - v
        s1 = d[:, 0] * p[:, 1] - d[:, 1] * p[:, 0]
        s2 = d[:, 0] * q[:, 1] - d[:, 1] * q[:, 0]
        tangent: npt.NDArray[np.bool_] = s1 * s2 >= -1e-12
        return tangent

    def _visible(self, a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        out = np.zeros(len(a), bool)
        step = 200_000  # lines at a time: bounded memory
        for k in range(0, len(a), step):
            lines = shapely.linestrings(np.stack([a[k : k + step], b[k : k + step]], axis=1))
            out[k : k + step] = shapely.covers(self.polygon, lines)
        return out

    def length(self, a: XY, b: XY) -> float:
        """The length of the shortest path from ``a`` to ``b`` inside the polygon (inf: none)."""
        pa, pb = np.asarray([a], np.float64), np.asarray([b], np.float64)
        if self._visible(pa, pb)[0]:
            return float(math.hypot(b[0] - a[0], b[1] - a[1]))
        n = len(self.nodes)
        if n == 0:
            return math.inf
        every = np.arange(n)
        from_a = self._tangent(every, np.repeat(pa, n, axis=0))
        to_b = self._tangent(every, np.repeat(pb, n, axis=0))
        from_a[from_a] = self._visible(np.repeat(pa, int(from_a.sum()), axis=0), self.nodes[from_a])
        to_b[to_b] = self._visible(self.nodes[to_b], np.repeat(pb, int(to_b.sum()), axis=0))
        da = np.hypot(*(self.nodes - pa).T)
        db = np.hypot(*(self.nodes - pb).T)
        dist = np.where(from_a, da, np.inf).tolist()
        goal = np.where(to_b, db, np.inf).tolist()
        heap = [(d, i) for i, d in enumerate(dist) if d < math.inf]
        heapq.heapify(heap)
        best = math.inf
        done = [False] * n
        while heap:
            d, i = heapq.heappop(heap)
            if d >= best:
                break
            if done[i]:
                continue
            done[i] = True
            best = min(best, d + goal[i])
            for j, wt in self._adj[i]:
                if d + wt < dist[j]:
                    dist[j] = d + wt
                    heapq.heappush(heap, (d + wt, j))
        return best
