"""Cell decomposition: the reachable configuration space cut into few convex cells.

Algorithm
---------
1. Every reflex vertex (interior angle above 180 degrees) of the outline and of the holes gets one
   cut: the extension of one of its two edges into the interior, up to the first outline edge or
   earlier cut it meets. Of the two extensions the shorter is taken, and vertices are cut in order
   of that length, so that short cuts across corridors and doors come first and a vertex that an
   earlier cut already split into convex angles is skipped. Afterwards no vertex is reflex, so every
   face of the outline plus the cuts is convex.
2. The faces are merged greedily, the pair with the longest shared border first, while their union
   stays convex (a corridor cut at every door becomes one cell again, its doors T-junctions on its
   side). The result has a few times fewer cells than reflex vertices.
3. The borders are noded into :class:`Edge` s: an edge between two cells is ``SOFT``, an edge with
   one cell is ``HARD`` (an obstacle). Collinear pieces of one border are one edge.

Cell ids are in reading order of their centroids (top row first, left to right), the order the
seed's DFS visits children in.
"""

from __future__ import annotations

import enum
import heapq
import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple, cast

import numpy as np
import numpy.typing as npt
import shapely
from shapely import STRtree
from shapely.geometry import LineString, MultiLineString, Point, Polygon
from shapely.geometry.polygon import orient

from planners import _native

__all__ = ["EdgeKind", "Edge", "Cell", "Decomposition", "decompose", "is_convex"]

XY = tuple[float, float]

_EPS = 1e-9


class EdgeKind(enum.Enum):
    HARD = "hard"
    """On an obstacle: the robot's centre cannot cross it."""
    SOFT = "soft"
    """Shared with a neighbouring cell: an entrance."""


class Edge(NamedTuple):
    """A piece of a cell's border: on a wall (hard) or shared with a neighbour (soft). A named
    tuple (immutable, as the cells): a building has tens of thousands of them, built in a third of
    a frozen dataclass's time."""

    id: int
    a: XY
    b: XY
    kind: EdgeKind
    cells: tuple[int, ...]
    """The cell of a hard edge, the two cells of a soft one (ascending)."""

    @property
    def length_m(self) -> float:
        return math.hypot(self.b[0] - self.a[0], self.b[1] - self.a[1])

    @property
    def midpoint(self) -> XY:
        return ((self.a[0] + self.b[0]) / 2, (self.a[1] + self.b[1]) / 2)

    def other(self, cell: int) -> int:
        """The neighbour across a soft edge."""
        return self.cells[1] if self.cells[0] == cell else self.cells[0]


class Cell(NamedTuple):
    """A convex cell (a named tuple, as :class:`Edge`)."""

    id: int
    polygon: tuple[XY, ...]
    """Exterior ring, counter-clockwise, first point not repeated, no collinear vertices."""
    edges: tuple[int, ...]
    """Ids of the edges on its border."""
    area_m2: float
    centroid: XY

    def shape(self) -> Polygon:
        return Polygon(self.polygon)


@dataclass(frozen=True, eq=False)
class Decomposition:
    cells: tuple[Cell, ...]
    edges: tuple[Edge, ...]
    reflex_vertices: int
    cuts: int
    faces: int
    """Faces before merging."""

    @cached_property
    def tree(self) -> STRtree:
        """An STR-tree of the cells' polygons, whose geometries are the cells in id order."""
        # Every cell's polygon built in one call: a Polygon apiece is slow on a whole building.
        sizes = [len(c.polygon) for c in self.cells]
        coords = np.asarray([p for c in self.cells for p in c.polygon], dtype=np.float64).reshape(-1, 2)
        if not sizes:
            return STRtree([])
        rings = shapely.linearrings(coords, indices=np.repeat(np.arange(len(sizes)), sizes))
        return STRtree(np.asarray(shapely.polygons(rings), dtype=np.object_))

    @cached_property
    def _neighbours(self) -> list[list[tuple[int, Edge]]]:
        nbrs: list[list[tuple[int, Edge]]] = [[] for _ in self.cells]
        for cell in self.cells:
            nbrs[cell.id] = [
                (self.edges[e].other(cell.id), self.edges[e]) for e in cell.edges if self.edges[e].kind is EdgeKind.SOFT
            ]
        return nbrs

    @property
    def soft_edges(self) -> tuple[Edge, ...]:
        return tuple(e for e in self.edges if e.kind is EdgeKind.SOFT)

    def neighbours(self, cell: int) -> list[tuple[int, Edge]]:
        """``(neighbour id, soft edge)`` pairs of a cell, in edge order (a new list)."""
        return list(self._neighbours[cell])

    def locate(self, point: XY, tolerance_m: float = 1e-6) -> int | None:
        """The id of the cell that covers ``point`` (the lowest id on a shared border), or None."""
        hits = self.tree.query(Point(point), predicate="dwithin", distance=tolerance_m)
        return int(min(hits)) if len(hits) else None


def is_convex(poly: Polygon, tol: float = 1e-9) -> bool:
    """Whether a polygon equals its convex hull (up to ``tol`` of area, relative).

    >>> is_convex(Polygon([(0, 0), (2, 0), (2, 2), (1, 1), (0, 2)]))
    False
    """
    if poly.is_empty or len(poly.interiors):
        return False
    hull = poly.convex_hull.area
    return hull - poly.area <= tol * max(hull, 1.0) + 1e-12


# --------------------------------------------------------------------------- cuts


def _rings(polygon: Polygon) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """The rings with the interior on their left (exterior CCW, holes CW), no repeated point, those
    of three points or more, all in one array: the points, and for each point the index of the
    one before and after it on its ring."""
    p = orient(polygon, sign=1.0)
    coords, ring = shapely.get_coordinates(shapely.get_rings(p), return_index=True)
    last = np.append(ring[1:] != ring[:-1], True)  # each ring's closing point
    coords, ring = coords[~last], ring[~last]
    keep = np.ones(len(coords), bool)
    keep[1:] = (ring[1:] != ring[:-1]) | np.any(np.abs(np.diff(coords, axis=0)) > _EPS, axis=1)
    coords, ring = coords[keep], ring[keep]
    start = np.flatnonzero(np.append(True, ring[1:] != ring[:-1]))
    size = np.diff(np.append(start, len(ring)))
    big = np.repeat(size >= 3, size)
    coords, ring = coords[big], ring[big]
    size = size[size >= 3]
    first = np.repeat(np.cumsum(size) - size, size)  # each point's ring's first point
    n = np.repeat(size, size)
    at = np.arange(len(coords)) - first
    return coords, first + (at - 1) % n, first + (at + 1) % n


def _cross(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _hits(
    o: npt.NDArray[np.float64], d: npt.NDArray[np.float64], p: npt.NDArray[np.float64], q: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """For unit rays ``o + t d`` and segments ``p + s (q - p)`` (row by row): ``t`` and ``s``.

    Parallel pairs give ``nan``.
    """
    e = q - p
    w = p - o
    denom = _cross(d, e)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = _cross(w, e) / denom
        s = _cross(w, d) / denom
    bad = np.abs(denom) <= 1e-12
    t[bad] = np.nan
    s[bad] = np.nan
    return t, s


def _first_hits(
    o: npt.NDArray[np.float64],
    d: npt.NDArray[np.float64],
    p: npt.NDArray[np.float64],
    q: npt.NDArray[np.float64],
    reach: float,
) -> npt.NDArray[np.float64]:
    """Distance along each unit ray to the first of the segments it meets (inf: none).

    Batch queries of an STR-tree of the segments' boxes with every ray clipped, first at a short
    reach (most cuts cross a corridor or a room), then four times as far for the rays that met
    nothing, and so on up to ``reach``; the exact crossing is computed in numpy. (A ray's box
    meets more segments the longer it is: short reaches first test far fewer boxes.)
    """
    tree = STRtree(np.asarray(shapely.linestrings(np.stack([p, q], axis=1)), dtype=np.object_))
    out = np.full(len(o), np.inf)
    todo = np.arange(len(o))
    for r in (*(x for x in (3.0, 12.0, 48.0) if x < reach), reach):
        if len(todo) == 0:
            break
        rays = shapely.linestrings(np.stack([o[todo], o[todo] + d[todo] * r], axis=1))
        ri, si = tree.query(rays, predicate=None)
        ri = todo[ri]
        t, s = _hits(o[ri], d[ri], p[si], q[si])
        ok = (t > 1e-7) & (t <= r) & (s >= -1e-9) & (s <= 1 + 1e-9)
        np.minimum.at(out, ri[ok], t[ok])
        todo = todo[~np.isfinite(out[todo])]
    return out


def _ccw_angle(ax: float, ay: float, bx: float, by: float) -> float:
    """Counter-clockwise angle from direction ``a`` to direction ``b`` in [0, 2 pi)."""
    ang = math.atan2(ax * by - ay * bx, ax * bx + ay * by)
    return ang if ang >= 0 else ang + 2 * math.pi


def _cut(polygon: Polygon) -> tuple[list[LineString], int]:
    """Cuts that leave no reflex vertex; and the number of reflex vertices.

    Both candidate cuts of every reflex vertex are first clipped at the outline (one batch query);
    the crossings between candidates are found in a second batch query. The sequential pass then
    only looks up, for each candidate, the earlier chosen cuts that it crosses.
    """
    r, before, after = _rings(polygon)
    seg_p, seg_q = r, r[after]
    u, w = r[before], r[after]
    turn = _cross(r - u, w - r)
    scale = np.linalg.norm(r - u, axis=1) * np.linalg.norm(w - r, axis=1)
    reflex = turn < -1e-9 * np.maximum(scale, 1e-12)
    v, u, w = r[reflex], u[reflex], w[reflex]
    nv = len(v)
    if nv == 0:
        return [], 0
    d1 = v - u
    d1 /= np.linalg.norm(d1, axis=1, keepdims=True)
    d2 = v - w
    d2 /= np.linalg.norm(d2, axis=1, keepdims=True)
    # Candidate k < nv extends the incoming edge of vertex k, candidate nv + k its outgoing edge.
    cd = np.concatenate([d1, d2])
    minx, miny, maxx, maxy = polygon.bounds
    reach = 2.0 * math.hypot(maxx - minx, maxy - miny) + 1.0
    if _native.ENABLED:  # the same cuts, in C (planners/_cells.c); from here on below in Python
        ends = np.frombuffer(
            _native.cuts(v, u, w, cd, np.ascontiguousarray(seg_p), np.ascontiguousarray(seg_q), reach, _SWEEP_ABOVE),
            np.float64,
        )
        return (
            list(np.asarray(shapely.linestrings(ends.reshape(-1, 2, 2)), dtype=np.object_)) if len(ends) else []
        ), nv
    return _cut_py(v, u, w, cd, seg_p, seg_q, reach), nv


_SWEEP_ABOVE = 2e7
"""The C cuts find the candidates' crossings by a sweep instead of a grid when the grid would visit
more boxes than this (long diagonal candidates sharing many cells): the same crossings."""


def _cut_py(
    v: npt.NDArray[np.float64],
    u: npt.NDArray[np.float64],
    w: npt.NDArray[np.float64],
    cd: npt.NDArray[np.float64],
    seg_p: npt.NDArray[np.float64],
    seg_q: npt.NDArray[np.float64],
    reach: float,
) -> list[LineString]:
    """:func:`_cut` from its candidates on, in numpy and Python: the reference of the C version
    (``planners._native.cuts``, which takes the same arguments)."""
    nv = len(v)
    co = np.concatenate([v, v])  # candidate k starts at vertex k mod nv
    tb = _first_hits(co, cd, seg_p, seg_q, reach)
    tb[~np.isfinite(tb)] = 0.0  # cannot happen inside a closed outline; such a candidate is never cut
    ends = co + cd * tb[:, None]
    # Crossings between candidates: (a, b, t along a, t along b).
    ctree = STRtree(np.asarray(shapely.linestrings(np.stack([co, ends], axis=1)), dtype=np.object_))
    ia, ib = ctree.query(shapely.linestrings(np.stack([co, ends], axis=1)), predicate=None)
    keep = (ia % nv) != (ib % nv)
    ia, ib = ia[keep], ib[keep]
    ta, sb = _hits(co[ia], cd[ia], co[ib], ends[ib])
    tb_along = sb * tb[ib]
    ok = (ta > 1e-7) & (sb >= -1e-9) & (sb <= 1 + 1e-9)
    ia, ib, ta, tb_along = ia[ok], ib[ok], ta[ok], tb_along[ok]
    srt = np.argsort(ia, kind="stable")
    ia, ib, ta, tb_along = ia[srt], ib[srt], ta[srt], tb_along[srt]
    starts = np.searchsorted(ia, np.arange(2 * nv + 1))

    order = np.lexsort((np.arange(nv), np.minimum(tb[:nv], tb[nv:])))

    # The sequential pass in plain floats: a numpy call per vertex costs more than its arithmetic.
    vl, ul, wl, cdl = v.tolist(), u.tolist(), w.tolist(), cd.tolist()
    tbl, starts_l, ib_l, ta_l, tba_l = tb.tolist(), starts.tolist(), ib.tolist(), ta.tolist(), tb_along.tolist()
    # as _key, at once
    index = dict(zip(map(tuple, np.round(v * 1e7).astype(np.int64).tolist()), range(nv), strict=True))
    incident: dict[int, list[tuple[float, float]]] = defaultdict(list)
    chosen_len = [-math.inf] * (2 * nv)  # length of the cut made from a candidate, -inf: not made
    ends_out: list[tuple[float, float, float, float]] = []
    for i in order.tolist():
        vx, vy = vl[i]
        ox, oy = wl[i][0] - vx, wl[i][1] - vy
        theta = _ccw_angle(ox, oy, ul[i][0] - vx, ul[i][1] - vy)
        resolved = False
        for cx, cy in incident.get(i, ()):
            phi = _ccw_angle(ox, oy, cx, cy)
            if 1e-9 < phi <= math.pi + 1e-9 and theta - phi <= math.pi + 1e-9:
                resolved = True
                break
        if resolved:
            continue
        best_t, best_k = math.inf, -1
        for k in (i, nv + i):
            t = tbl[k]
            for m in range(starts_l[k], starts_l[k + 1]):
                if chosen_len[ib_l[m]] >= tba_l[m] - 1e-9 and ta_l[m] < t:
                    t = ta_l[m]
            if t > 1e-7 and t < best_t:
                best_t, best_k = t, k
        if best_k < 0:
            continue
        chosen_len[best_k] = best_t
        dx, dy = cdl[best_k]
        ex, ey = vx + dx * best_t, vy + dy * best_t
        j = index.get(_key(ex, ey))
        if j is not None:
            incident[j].append((vx - ex, vy - ey))
        # Overshoot by a hair so that noding always finds the crossing.
        ends_out.append((vx, vy, vx + dx * (best_t + 1e-6), vy + dy * (best_t + 1e-6)))
    if not ends_out:
        return []
    return list(
        np.asarray(shapely.linestrings(np.asarray(ends_out, dtype=np.float64).reshape(-1, 2, 2)), dtype=np.object_)
    )


# --------------------------------------------------------------------------- faces and merging


def _key(x: float, y: float) -> tuple[int, int]:
    return (round(x * 1e7), round(y * 1e7))


def _faces(polygon: Polygon, cuts: list[LineString]) -> tuple[list[Polygon], npt.NDArray[np.float64], bool]:
    """Convex faces of the outline plus the cuts, the noded segments (S, 2, 2), and whether every
    face is a face of those segments (False when a non-convex leftover had to be triangulated)."""
    boundary = [LineString(r) for r in [polygon.exterior, *polygon.interiors]]
    noded = shapely.get_parts(shapely.unary_union(MultiLineString([*boundary, *cuts])))
    coords, index = shapely.get_coordinates(noded, return_index=True)
    same = index[1:] == index[:-1]
    segs = np.stack([coords[:-1][same], coords[1:][same]], axis=1)
    faces = [f for f in shapely.get_parts(shapely.polygonize(noded)) if f.area > 1e-10]
    if not faces:
        return [], segs, True
    arr = np.array(faces, dtype=object)
    hull, area = shapely.area(shapely.convex_hull(arr)), shapely.area(arr)
    # The faces outside the polygon are its holes (no cut enters a hole; a cut that ends on one
    # only adds a vertex on its border): the faces with a hole's box (the same floats: its
    # extreme vertices) and area. A cut that grazes a hole's vertex can run on through it and
    # split it: every other face within a hole's box is kept only when a point inside it lies
    # inside the polygon.
    holes = np.asarray(
        shapely.polygons(shapely.get_interior_ring(polygon, np.arange(len(polygon.interiors)))), dtype=np.object_
    )
    hole_area: dict[tuple[float, ...], list[float]] = defaultdict(list)
    for box, ha in zip(map(tuple, shapely.bounds(holes).tolist()), shapely.area(holes).tolist(), strict=True):
        hole_area[box].append(ha)
    inside = [
        not any(abs(fa - ha) <= 1e-9 * max(fa, 1.0) for ha in hole_area.get(tuple(box), ()))
        for box, fa in zip(shapely.bounds(arr).tolist(), area.tolist(), strict=True)
    ]
    if len(holes):
        suspects, _ = STRtree(shapely.envelope(holes)).query(arr, predicate="within")
        suspects = np.unique(suspects)
        suspects = suspects[np.asarray(inside, dtype=bool)[suspects]]
        if len(suspects):
            shapely.prepare(polygon)
            ok = shapely.contains(polygon, shapely.point_on_surface(arr[suspects])).tolist()
            for k, keep in zip(suspects.tolist(), ok, strict=True):
                inside[k] = keep
    convex = (shapely.get_num_interior_rings(arr) == 0) & (
        hull - area <= 1e-9 * np.maximum(hull, 1.0) + 1e-12
    )  # is_convex, at once
    out: list[Polygon] = []
    exact = True
    for f, ok, cvx in zip(faces, inside, convex.tolist(), strict=True):
        if not ok:
            continue
        if cvx:
            out.append(f)
        else:  # numerical leftovers: triangulate, the merge puts them together again
            exact = False
            out.extend(g for g in shapely.get_parts(shapely.constrained_delaunay_triangles(f)) if g.area > 1e-12)
    return out, segs, exact


def _face_sides(
    faces: list[Polygon], segs: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """For every noded segment ``p -> q``, the face on its left and on its right (-1: none).

    Face rings are made of the noded segments themselves, so a directed segment of a
    counter-clockwise ring has that face on its left. Matched by integer keys (1e-7 m).
    """
    if not faces or len(segs) == 0:
        return np.full(len(segs), -1, np.int64), np.full(len(segs), -1, np.int64)
    rings = shapely.get_exterior_ring(shapely.orient_polygons(np.array(faces, dtype=object)))
    coords, idx = shapely.get_coordinates(rings, return_index=True)
    same = idx[1:] == idx[:-1]
    k = np.round(coords * 1e7).astype(np.int64)
    f_keys = _rows(np.concatenate([k[:-1][same], k[1:][same]], axis=1))
    f_face = idx[:-1][same]
    # Looked up by sorting: each key (4 integers) as one opaque row, compared byte by byte.
    order = np.argsort(f_keys, kind="stable")
    f_sorted = f_keys[order]
    ks = np.round(segs.reshape(-1, 4) * 1e7).astype(np.int64)

    def face_of(q: npt.NDArray[np.void]) -> npt.NDArray[np.int64]:
        pos = np.searchsorted(f_sorted, q, side="right") - 1  # the last of equal keys
        hit = (pos >= 0) & (f_sorted[np.maximum(pos, 0)] == q)
        return np.where(hit, f_face[order[np.maximum(pos, 0)]], -1).astype(np.int64)

    return face_of(_rows(ks)), face_of(_rows(ks[:, [2, 3, 0, 1]]))


def _rows(a: npt.NDArray[np.int64]) -> npt.NDArray[np.void]:
    """Each row of a 2-D integer array as one opaque value (for sorting and matching whole rows)."""
    a = np.ascontiguousarray(a)
    return a.view(np.dtype((np.void, a.dtype.itemsize * a.shape[1]))).ravel()


def _fills(box: tuple[float, float, float, float], area: float) -> bool:
    """Whether a convex polygon of ``area`` fills its bounding ``box`` (an upright rectangle)."""
    full = (box[2] - box[0]) * (box[3] - box[1])
    return area >= full * (1 - 1e-9) - 1e-12


def _hull_area(points: list[tuple[float, float]]) -> float:
    """Area of the convex hull of ``points`` (Andrew's monotone chain)."""
    pts = sorted(set(points))
    if len(pts) < 3:
        return 0.0

    def half(seq: list[tuple[float, float]]) -> list[tuple[float, float]]:
        out: list[tuple[float, float]] = []
        for p in seq:
            while (
                len(out) >= 2
                and (out[-1][0] - out[-2][0]) * (p[1] - out[-2][1]) - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])
                <= 0
            ):
                out.pop()
            out.append(p)
        return out

    ring = half(pts)[:-1] + half(pts[::-1])[:-1]
    return abs(sum(ring[i - 1][0] * p[1] - p[0] * ring[i - 1][1] for i, p in enumerate(ring))) / 2


def _merge(
    faces: list[Polygon], left: npt.NDArray[np.int64], right: npt.NDArray[np.int64], length: npt.NDArray[np.float64]
) -> tuple[list[Polygon], list[int]]:
    """Greedy convex merging, longest shared border first: the cells and each face's cell.

    Shared border lengths come from the noded segments (summed per pair of faces), so no
    geometry is intersected; a merge is kept when the union equals its convex hull.
    """
    cells: dict[int, Polygon] = dict(enumerate(faces))
    members: dict[int, list[int]] = {i: [i] for i in range(len(faces))}
    # Most pairs do not make a convex union (two rooms' faces across a wall's cut, say). The hull
    # of their corners tells so without a union: the union is convex only if that hull is no
    # larger than the two faces together.
    face_arr = np.array(faces, dtype=object)
    coords, idx = shapely.get_coordinates(shapely.convex_hull(face_arr), return_index=True)  # no straight-run vertices
    corners: dict[int, list[tuple[float, float]]] = defaultdict(list)
    for i, xy in zip(idx.tolist(), coords.tolist(), strict=True):
        corners[i].append((xy[0], xy[1]))
    area: dict[int, float] = dict(enumerate(shapely.area(face_arr).tolist()))
    # Two upright rectangles (most faces of a building) make a convex union only when it fills
    # their bounding box: that box is the test for them, a few float operations.
    box: dict[int, tuple[float, float, float, float]] = {
        i: tuple(b) for i, b in enumerate(shapely.bounds(face_arr).tolist())
    }
    upright = {i: _fills(box[i], area[i]) for i in box}
    both = (left >= 0) & (right >= 0) & (left != right)
    shared: dict[int, dict[int, float]] = defaultdict(dict)
    for a, b, ln in zip(left[both].tolist(), right[both].tolist(), length[both].tolist(), strict=True):
        shared[a][b] = shared[a].get(b, 0.0) + ln
        shared[b][a] = shared[b].get(a, 0.0) + ln
    heap = [(-ln, a, b) for a, nb in shared.items() for b, ln in nb.items() if a < b]
    heapq.heapify(heap)
    next_id = len(faces)
    while heap:
        _, a, b = heapq.heappop(heap)
        if a not in cells or b not in cells:
            continue
        if upright[a] and upright[b]:
            ba, bb = box[a], box[b]
            hull = (max(ba[2], bb[2]) - min(ba[0], bb[0])) * (max(ba[3], bb[3]) - min(ba[1], bb[1]))
        else:
            hull = _hull_area(corners[a] + corners[b])
        if hull - (area[a] + area[b]) > 1e-9 * max(hull, 1.0) + 1e-9:
            continue
        union = shapely.union(cells[a], cells[b])
        if not isinstance(union, Polygon) or not is_convex(union):
            continue
        new = next_id
        next_id += 1
        cells[new] = union
        corners[new] = [
            (x, y) for x, y in cast(Polygon, union.convex_hull).exterior.coords
        ]  # a convex polygon's own hull
        area[new] = union.area
        box[new] = union.bounds
        upright[new] = _fills(box[new], area[new])
        members[new] = members.pop(a) + members.pop(b)
        del cells[a], cells[b]
        sa, sb = shared.pop(a, {}), shared.pop(b, {})
        merged: dict[int, float] = {}
        for k, ln in [*sa.items(), *sb.items()]:
            if k in (a, b):
                continue
            merged[k] = merged.get(k, 0.0) + ln
        shared[new] = merged
        for k, ln in merged.items():
            shared[k].pop(a, None)
            shared[k].pop(b, None)
            shared[k][new] = ln
            heapq.heappush(heap, (-ln, min(k, new), max(k, new)))
    out: list[Polygon] = []
    face_cell = [0] * len(faces)
    for cid, (k, poly) in enumerate(cells.items()):
        out.append(poly)
        for f in members[k]:
            face_cell[f] = cid
    return out, face_cell


def _drop_collinear(polys: npt.NDArray[np.object_]) -> npt.NDArray[np.object_]:
    """``shapely.simplify(polys, 0.0)``: the vertices on a straight run of their ring dropped.

    Rings whose edges are all upright (horizontal or vertical: nearly every cell of a building) in
    one numpy pass, faster than GEOS: their corners are the vertices where a horizontal edge meets a
    vertical one, and a ring that starts on a straight run starts at the last corner before it, as
    GEOS's pass does (the same coordinates, checked on every cell of the benchmarks' maps). The
    others by GEOS.
    """
    n = len(polys)
    coords, idx = shapely.get_coordinates(shapely.get_exterior_ring(polys), return_index=True)
    bounds = np.searchsorted(idx, np.arange(n + 1))
    closing = np.zeros(len(coords), bool)
    closing[bounds[1:] - 1] = True
    c, ring = coords[~closing], idx[~closing]
    size = np.diff(bounds) - 1
    first = np.cumsum(size) - size
    at = np.arange(len(c)) - np.repeat(first, size)
    nxt = np.repeat(first, size) + (at + 1) % np.repeat(np.maximum(size, 1), size)
    prv = np.repeat(first, size) + (at - 1) % np.repeat(np.maximum(size, 1), size)
    d = c[nxt] - c
    h = (d[:, 1] == 0) & (d[:, 0] != 0)
    v = (d[:, 0] == 0) & (d[:, 1] != 0)
    upright = (
        (np.add.reduceat((~(h | v)).astype(np.int64), np.minimum(first, max(len(c) - 1, 0))) == 0)
        if len(c)
        else np.zeros(n, bool)
    )
    upright &= (size >= 4) & (shapely.get_num_interior_rings(polys) == 0)
    corner = h[prv] != h
    keep = corner & upright[ring]
    kc, kr = c[keep], ring[keep]
    count = np.bincount(kr, minlength=n)
    kfirst = np.cumsum(count) - count
    kat = np.arange(len(kc)) - np.repeat(kfirst, count)
    late = np.repeat(~corner[np.minimum(first, max(len(c) - 1, 0))], count)  # starts on a straight run
    kc = kc[np.repeat(kfirst, count) + np.where(late, (kat - 1) % np.repeat(np.maximum(count, 1), count), kat)]
    out = np.empty(n, dtype=object)
    out[upright] = (
        shapely.polygons(shapely.linearrings(kc, indices=(np.cumsum(upright) - 1)[kr])) if upright.any() else []
    )
    out[~upright] = shapely.simplify(polys[~upright], 0.0)
    return out


def _owners_by_query(
    cells: Sequence[Polygon],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Fallback: node the cells' borders anew and look up the cells along every piece."""
    noded = shapely.get_parts(shapely.unary_union(MultiLineString([LineString(c.exterior.coords) for c in cells])))
    coords, index = shapely.get_coordinates(noded, return_index=True)
    same = index[1:] == index[:-1]
    segs = np.stack([coords[:-1][same], coords[1:][same]], axis=1)
    mids = shapely.points(segs.mean(axis=1))
    si, ci = STRtree(list(cells)).query(mids, predicate="dwithin", distance=1e-7)
    o0 = np.full(len(segs), -1, np.int64)
    o1 = np.full(len(segs), -1, np.int64)
    for sg, c in zip(si.tolist(), ci.tolist(), strict=True):
        if o0[sg] < 0:
            o0[sg] = c
        else:
            o1[sg] = c
    return segs, o0, o1


def _edges(
    segs: npt.NDArray[np.float64], o0: npt.NDArray[np.int64], o1: npt.NDArray[np.int64]
) -> list[tuple[XY, XY, tuple[int, ...]]]:
    """Edges from noded segments with their cells ``o0``/``o1`` (-1: none).

    Segments on one line with the same cells that touch end to end are one edge: grouped by
    (cells, direction, offset of the line), sorted along the line, runs split where a gap opens.
    """
    lo = np.minimum(o0, o1)
    hi = np.maximum(o0, o1)
    lo = np.where(lo < 0, hi, lo)
    hi = np.where(np.minimum(o0, o1) < 0, -1, hi)
    d = segs[:, 1] - segs[:, 0]
    ln = np.hypot(d[:, 0], d[:, 1])
    keep = (lo >= 0) & (lo != hi) & (ln > 1e-9)
    segs, lo, hi, d, ln = segs[keep], lo[keep], hi[keep], d[keep], ln[keep]
    flip = (d[:, 0] < -1e-12) | ((np.abs(d[:, 0]) <= 1e-12) & (d[:, 1] < 0))
    segs = np.where(flip[:, None, None], segs[:, ::-1], segs)
    u = np.where(flip[:, None], -d, d) / ln[:, None]
    ang = np.round(np.arctan2(u[:, 1], u[:, 0]) * 1e6).astype(np.int64)
    off = np.round((u[:, 0] * segs[:, 0, 1] - u[:, 1] * segs[:, 0, 0]) * 1e6).astype(np.int64)
    t0 = (segs[:, 0] * u).sum(axis=1)
    t1 = (segs[:, 1] * u).sum(axis=1)
    order = np.lexsort((t0, off, ang, hi, lo))
    segs, lo, hi, ang, off, t0, t1 = segs[order], lo[order], hi[order], ang[order], off[order], t0[order], t1[order]
    start = np.ones(len(segs), bool)
    start[1:] = (
        (lo[1:] != lo[:-1])
        | (hi[1:] != hi[:-1])
        | (ang[1:] != ang[:-1])
        | (off[1:] != off[:-1])
        | (t0[1:] > t1[:-1] + 1e-7)
    )
    first = np.nonzero(start)[0]
    last = np.append(first[1:], len(segs)) - 1
    out: list[tuple[XY, XY, tuple[int, ...]]] = []
    for (ax, ay), (bx, by), c0, c1 in zip(
        segs[first, 0].tolist(), segs[last, 1].tolist(), lo[first].tolist(), hi[first].tolist(), strict=True
    ):
        out.append(((ax, ay), (bx, by), (c0,) if c1 < 0 else (c0, c1)))
    return out


def decompose(polygon: Polygon) -> Decomposition:
    """Cut a polygon (with holes, world metres) into convex cells with hard and soft edges.

    >>> d = decompose(Polygon([(0, 0), (4, 0), (4, 3), (0, 3)]))
    >>> len(d.cells), len(d.soft_edges)
    (1, 0)
    """
    if polygon.is_empty or polygon.area <= 0:
        return Decomposition((), (), 0, 0, 0)
    polygon = orient(polygon, sign=1.0)
    cuts, n_reflex = _cut(polygon)
    faces, segs, exact = _faces(polygon, cuts)
    left, right = _face_sides(faces, segs)
    seg_len = np.hypot(*(segs[:, 1] - segs[:, 0]).T)
    merged, face_cell = _merge(faces, left, right, seg_len)
    cents = shapely.centroid(np.array(merged, dtype=object))
    cx, cy = shapely.get_x(cents), shapely.get_y(cents)
    order = sorted(range(len(merged)), key=lambda i: (round(-float(cy[i]), 6), round(float(cx[i]), 6)))
    rank = np.zeros(len(merged) + 1, np.int64)
    rank[np.asarray(order, dtype=np.int64)] = np.arange(len(merged))
    rank[-1] = -1  # face -1 (none) maps to cell -1
    polys = list(shapely.orient_polygons(_drop_collinear(np.array([merged[i] for i in order], dtype=object))))
    if exact:
        fc = np.append(np.asarray(face_cell, dtype=np.int64), len(merged))  # index -1 -> "none"
        o0, o1 = rank[fc[left]], rank[fc[right]]
    else:
        segs, o0, o1 = _owners_by_query(polys)
    raw_edges = _edges(segs, o0, o1)
    raw_edges.sort(key=lambda e: (len(e[2]) == 1, e[2], e[0], e[1]))
    edges: list[Edge] = []
    by_cell: dict[int, list[int]] = defaultdict(list)
    for a, b, own in raw_edges:
        kind = EdgeKind.SOFT if len(own) >= 2 else EdgeKind.HARD
        eid = len(edges)
        edges.append(Edge(eid, a, b, kind, own))
        for c in own:
            by_cell[c].append(eid)
    coords, idx = shapely.get_coordinates(shapely.get_exterior_ring(np.array(polys, dtype=object)), return_index=True)
    bounds = np.searchsorted(idx, np.arange(len(polys) + 1))
    xy = coords.tolist()
    areas = shapely.area(np.array(polys, dtype=object)).tolist()
    cells = []
    for i in range(len(polys)):
        ring = tuple((x, y) for x, y in xy[bounds[i] : bounds[i + 1] - 1])
        cells.append(Cell(i, ring, tuple(by_cell[i]), areas[i], (float(cx[order[i]]), float(cy[order[i]]))))
    return Decomposition(tuple(cells), tuple(edges), n_reflex, len(cuts), len(faces))
