"""Sweep regions: the thin cells along a ragged or curved wall swept with the cell beside them.

A wall scanned at the pixel steps in and out by a pixel or two, and a curved or slanted one is a
staircase of pixels. Each step is a reflex vertex of the configuration space, each gets a cut, and
the cut runs along the wall: the room's cell gets strips a few pixels thin beside it. The floor
behind such a strip is the robot's to sweep (it is a band along the wall), but a strip of its own
is a visit of its own: its own lines and turns, and the way there and back.

Here each thin cell (narrower than :data:`THIN_FRACTION` of the line spacing) joins a convex cell
beside it when the two together stay *monotone* in that cell's sweep direction: every line
parallel to it meets the region in one piece (the lines may start at an edge or at a corner).
The region is then swept as one (:func:`planners.coverage.monotone_coverage`): its lines run on
into the strips, its joins walk the steps, and its first and last lines walk the sides within
:data:`HUG_FRACTION` of the spacing of them. Two kinds of strip stay cells of their own, because
half the joins would pass them by (a join runs along each side every other time): one that
leaves a side along the lines, deeper inside the region than that and longer than it, and one at
the lines' ends that is shorter than a spacing (no line need run into it) and larger than
:data:`SMALL_FRACTION` of a spacing squared. A thin cell that touches the region by less than
half its length (a door's passage) stays too. Strips beside strips join on later rounds
(:data:`ROUNDS`). A region whose paths would leave it is split again.

The result is a coarser :class:`~planners.cells.Decomposition` over the same space (its cells
need not be convex) that the coverage, the tour and the detours work on. Routes keep to the convex
cells (:attr:`planners.roadmap.RoadMap.router`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon
from shapely.geometry.polygon import orient

from planners.cells import Cell, Decomposition, Edge, EdgeKind
from planners.coverage import CellCoverage, _corners, is_monotone, monotone_coverage

__all__ = ["Regions", "sweep_regions", "THIN_FRACTION", "HUG_FRACTION", "SMALL_FRACTION", "ROUNDS"]

XY = tuple[float, float]

THIN_FRACTION = 0.3
"""A cell is thin when the narrowest rectangle around it is less than this share of the line
spacing wide (0.24 m for the default robot: the strips of a ragged wall, 1 to 4 pixels at
0.05 m/px)."""

HUG_FRACTION = 0.3
"""How deep into a region (a share of the spacing) its first and last lines walk its sides."""

SMALL_FRACTION = 0.3
"""A thin cell at the lines' ends joins even when no line need run into it if its area is at most
this share of the spacing squared (0.19 m2 for the default robot: the chamfer an octagon's corner
leaves, a pixel's bump); half the joins walk it."""

ROUNDS = 10
"""Rounds of joining at most: a strip beside a strip beside the room joins on the second."""


@dataclass(frozen=True, eq=False)
class Regions:
    decomposition: Decomposition
    """The regions as cells (ids in the order of their first member), with the soft edges between
    regions and every hard edge of the convex cells."""
    members: tuple[tuple[int, ...], ...]
    """Per region, the convex cells in it (the one the others joined first)."""
    directions: Mapping[int, XY]
    """Per region of more than one cell, the direction of its lines."""
    coverage: Mapping[int, CellCoverage]
    """Per region of more than one cell, its open paths (no loops)."""
    hug_m: float = 0.0
    """How deep into a region its first and last lines walk its sides (``hug`` of
    :func:`planners.coverage.monotone_coverage`)."""

    @property
    def joined(self) -> int:
        """Convex cells that joined a region."""
        return sum(len(m) - 1 for m in self.members)


def _widths(shapes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The width and the length of the narrowest rectangle around each cell."""
    if not len(shapes):
        return np.zeros(0), np.zeros(0)
    rects = shapely.minimum_rotated_rectangle(shapes)
    xy, idx = shapely.get_coordinates(shapely.get_exterior_ring(rects), return_index=True)
    first = np.searchsorted(idx, np.arange(len(shapes)))
    a, b, c = xy[first], xy[first + 1], xy[np.minimum(first + 2, len(xy) - 1)]
    s1, s2 = np.hypot(*(b - a).T), np.hypot(*(c - b).T)
    return np.minimum(s1, s2), np.maximum(s1, s2)


def _ring(poly: Polygon) -> np.ndarray | None:
    if not isinstance(poly, Polygon) or poly.is_empty or len(poly.interiors):
        return None
    return np.asarray(orient(poly, sign=1.0).exterior.coords, dtype=np.float64)[:-1]


def _depths(ring: np.ndarray, u: XY) -> tuple[float, float]:
    d = ring[:, 1] * u[0] - ring[:, 0] * u[1]
    return float(d.min()), float(d.max())


def _long_flat(v: np.ndarray, u: XY, hug_m: float) -> bool:
    """Whether the ring ``v`` has a side along ``u`` longer than ``hug_m`` deeper than ``hug_m``
    from both its first and its last line: the joins run along each side every other time, so the
    floor behind such a side would be swept by half of them only. (Within ``hug_m`` of the first
    or the last line, that line walks the side.)"""
    e = np.roll(v, -1, axis=0) - v
    ln = np.hypot(e[:, 0], e[:, 1])
    flat = np.abs(e[:, 0] * u[1] - e[:, 1] * u[0]) <= 1e-9 * np.maximum(ln, 1.0)
    d = v[:, 1] * u[0] - v[:, 0] * u[1]
    lo, hi = float(d.min()), float(d.max())
    inner = flat & (d > lo + hug_m + 1e-9) & (d < hi - hug_m - 1e-9) & (ln > hug_m + 1e-9)
    return bool(inner.any())


def _inside(poly: Polygon, cov: CellCoverage) -> bool:
    room = poly.buffer(1e-7)
    return all(room.covers(LineString(cov.points(v))) for v in (0, 1) if len(cov.points(v)) >= 2)


def sweep_regions(
    dec: Decomposition, cells: set[int], spacing_m: float, direction: Callable[[int], XY], *, small: bool = False
) -> Regions:
    """Join the thin cells of ``cells`` to the convex cells beside them (see the module's
    docstring). ``direction(cell)``: a convex cell's sweep direction, asked for the cells beside
    a thin one. Cells outside ``cells`` stay as they are. ``small``: let the small cells at the
    lines' ends join too (:data:`SMALL_FRACTION`; an octagon's chamfers)."""
    thin_m = THIN_FRACTION * spacing_m
    hug_m = HUG_FRACTION * spacing_m
    small_m2 = SMALL_FRACTION * spacing_m**2 if small else -1.0
    shapes = dec.tree.geometries  # every cell's polygon, built once
    widths, lengths = _widths(shapes)
    areas = shapely.area(shapes)
    thin = {c for c in cells if widths[c] < thin_m}
    beside = {n for t in thin for n, _ in dec.neighbours(t)} - thin
    region_of: dict[int, int] = {}
    poly: dict[int, Polygon] = {}
    ring: dict[int, np.ndarray] = {}
    span: dict[int, tuple[float, float]] = {}
    u_of: dict[int, XY] = {}
    members: dict[int, list[int]] = {}
    for c in sorted(beside & cells):
        region_of[c] = c
        poly[c] = shapes[c]
        ring[c] = np.asarray(dec.cells[c].polygon, dtype=np.float64)
        u_of[c] = direction(c)
        span[c] = _depths(ring[c], u_of[c])
        members[c] = [c]
    pending = sorted(thin, key=lambda c: (widths[c], c))
    for _ in range(ROUNDS):
        left: list[int] = []
        for t in pending:
            shared: dict[int, float] = {}
            for n, e in dec.neighbours(t):
                g = region_of.get(n)
                if g is not None:
                    shared[g] = shared.get(g, 0.0) + e.length_m
            for g in sorted(shared, key=lambda g: (-shared[g], g)):
                if shared[g] < 0.5 * lengths[t]:
                    break  # a passage (a door's, say) rather than a strip along the region's side
                u = u_of[g]
                t_lo, t_hi = _depths(np.asarray(dec.cells[t].polygon, dtype=np.float64), u)
                lo, hi = span[g]
                if t_lo >= lo - 1e-9 and t_hi <= hi + 1e-9 and t_hi - t_lo < spacing_m - 1e-9 and areas[t] > small_m2:
                    continue  # at the lines' ends, a strip no line runs into: half the joins miss it
                union = shapely.union(poly[g], shapes[t], grid_size=None)
                v = _ring(union)
                if v is None:
                    continue
                v = _corners(v)
                if not is_monotone(v, u) or _long_flat(v, u, hug_m):
                    continue
                poly[g], ring[g] = union, v
                span[g] = (min(lo, t_lo), max(hi, t_hi))
                region_of[t] = g
                members[g].append(t)
                break
            else:
                left.append(t)
        if len(left) == len(pending):
            break
        pending = left
    coverage: dict[int, CellCoverage] = {}
    for g, m in list(members.items()):
        if len(m) == 1:
            continue
        cov = monotone_coverage(ring[g], spacing_m, u_of[g], hug=(hug_m, hug_m))
        if cov is None or not _inside(poly[g], cov):
            for t in m[1:]:
                del region_of[t]
            members[g] = [g]
            continue
        coverage[g] = cov
    if not coverage:
        return Regions(dec, tuple((c.id,) for c in dec.cells), {}, {}, hug_m)
    return _coarse(dec, region_of, members, poly, u_of, coverage, hug_m)


def _coarse(
    dec: Decomposition,
    region_of: dict[int, int],
    members: dict[int, list[int]],
    poly: dict[int, Polygon],
    u_of: dict[int, XY],
    coverage: dict[int, CellCoverage],
    hug_m: float,
) -> Regions:
    """The regions as a :class:`Decomposition`: one cell per region, in the order of its first
    member; every convex cell not in a region a region of its own."""
    head = [c.id for c in dec.cells if region_of.get(c.id, c.id) == c.id]
    new_id = {c: i for i, c in enumerate(head)}
    owner = [new_id[region_of.get(c.id, c.id)] for c in dec.cells]
    soft: dict[tuple[int, int], list[tuple[XY, XY]]] = {}
    hard: list[tuple[XY, XY, int]] = []
    for e in dec.edges:
        if e.kind is EdgeKind.HARD:
            hard.append((e.a, e.b, owner[e.cells[0]]))
            continue
        ca, cb = owner[e.cells[0]], owner[e.cells[1]]
        if ca != cb:
            soft.setdefault((min(ca, cb), max(ca, cb)), []).append((e.a, e.b))
    edges: list[Edge] = []
    by_cell: list[list[int]] = [[] for _ in head]
    for pair in sorted(soft):
        for a, b in _joined(soft[pair]):
            eid = len(edges)
            edges.append(Edge(eid, a, b, EdgeKind.SOFT, pair))
            by_cell[pair[0]].append(eid)
            by_cell[pair[1]].append(eid)
    for a, b, c in hard:
        eid = len(edges)
        edges.append(Edge(eid, a, b, EdgeKind.HARD, (c,)))
        by_cell[c].append(eid)
    out: list[Cell] = []
    directions: dict[int, XY] = {}
    cov: dict[int, CellCoverage] = {}
    for i, c in enumerate(head):
        m = members.get(c, [c])
        if len(m) == 1:
            old = dec.cells[c]
            out.append(Cell(i, old.polygon, tuple(by_cell[i]), old.area_m2, old.centroid))
            continue
        p = orient(poly[c], sign=1.0)
        ring = tuple((float(x), float(y)) for x, y in _corners(np.asarray(p.exterior.coords, dtype=np.float64)[:-1]))
        cen = p.centroid
        out.append(Cell(i, ring, tuple(by_cell[i]), float(p.area), (float(cen.x), float(cen.y))))
        directions[i] = u_of[c]
        k = coverage[c]
        cov[i] = CellCoverage(i, k.p0, k.p1, k.lines, k.direction)
    regions = tuple(tuple(members.get(c, [c])) for c in head)
    coarse = Decomposition(tuple(out), tuple(edges), dec.reflex_vertices, dec.cuts, dec.faces)
    return Regions(coarse, regions, directions, cov, hug_m)


def _joined(segs: list[tuple[XY, XY]]) -> list[tuple[XY, XY]]:
    """Collinear pieces of one border that touch, joined: one door, one edge (two edges between
    the same two cells would hide a bridge from the tour's pockets)."""
    out = list(segs)
    merged = True
    while merged and len(out) > 1:
        merged = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                s = _join(out[i], out[j])
                if s is not None:
                    out[i] = s
                    del out[j]
                    merged = True
                    break
            if merged:
                break
    return out


def _join(s: tuple[XY, XY], t: tuple[XY, XY]) -> tuple[XY, XY] | None:
    (a, b), (c, d) = s, t
    for p, q, r, w in ((a, b, c, d), (b, a, c, d), (a, b, d, c), (b, a, d, c)):
        # q is the shared point: p - q - w in a straight line
        if math.isclose(q[0], r[0], abs_tol=1e-9) and math.isclose(q[1], r[1], abs_tol=1e-9):
            cross = (q[0] - p[0]) * (w[1] - q[1]) - (q[1] - p[1]) * (w[0] - q[0])
            dot = (q[0] - p[0]) * (w[0] - q[0]) + (q[1] - p[1]) * (w[1] - q[1])
            scale = math.hypot(q[0] - p[0], q[1] - p[1]) * math.hypot(w[0] - q[0], w[1] - q[1])
            if abs(cross) <= 1e-9 * max(scale, 1e-12) and dot > 0:
                return (p, w)
    return None
