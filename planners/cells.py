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
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import numpy.typing as npt
import shapely
from shapely import STRtree
from shapely.geometry import LineString, MultiLineString, Point, Polygon
from shapely.geometry.polygon import orient

__all__ = ["EdgeKind", "Edge", "Cell", "Decomposition", "decompose", "is_convex"]

XY = tuple[float, float]

_EPS = 1e-9


class EdgeKind(enum.Enum):
    HARD = "hard"
    """On an obstacle: the robot's centre cannot cross it."""
    SOFT = "soft"
    """Shared with a neighbouring cell: an entrance."""


@dataclass(frozen=True)
class Edge:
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


@dataclass(frozen=True)
class Cell:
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

    def __post_init__(self) -> None:
        object.__setattr__(self, "_tree", STRtree([c.shape() for c in self.cells]))

    @property
    def soft_edges(self) -> tuple[Edge, ...]:
        return tuple(e for e in self.edges if e.kind is EdgeKind.SOFT)

    def neighbours(self, cell: int) -> list[tuple[int, Edge]]:
        """``(neighbour id, soft edge)`` pairs of a cell, in edge order."""
        return [(self.edges[e].other(cell), self.edges[e]) for e in self.cells[cell].edges if self.edges[e].kind is EdgeKind.SOFT]

    def locate(self, point: XY, tolerance_m: float = 1e-6) -> int | None:
        """The id of the cell that covers ``point`` (the lowest id on a shared border), or None."""
        tree: STRtree = self._tree  # type: ignore[attr-defined]
        hits = tree.query(Point(point), predicate="dwithin", distance=tolerance_m)
        return int(min(hits)) if len(hits) else None

    def nearest_cell(self, point: XY) -> tuple[int, float]:
        """The cell nearest to ``point`` and the distance to it, metres."""
        tree: STRtree = self._tree  # type: ignore[attr-defined]
        idx = int(tree.nearest(Point(point)))
        return idx, float(self.cells[idx].shape().distance(Point(point)))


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


def _rings(polygon: Polygon) -> list[npt.NDArray[np.float64]]:
    """Rings with the interior on their left (exterior CCW, holes CW), no repeated point."""
    p = orient(polygon, sign=1.0)
    out = []
    for ring in [p.exterior, *p.interiors]:
        c = np.asarray(ring.coords, dtype=np.float64)[:-1]
        keep = np.ones(len(c), bool)
        keep[1:] = np.any(np.abs(np.diff(c, axis=0)) > _EPS, axis=1)
        c = c[keep]
        if len(c) >= 3:
            out.append(c)
    return out


def _cross(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _hits(o: npt.NDArray[np.float64], d: npt.NDArray[np.float64], p: npt.NDArray[np.float64], q: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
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
    o: npt.NDArray[np.float64], d: npt.NDArray[np.float64], p: npt.NDArray[np.float64], q: npt.NDArray[np.float64], reach: float
) -> npt.NDArray[np.float64]:
    """Distance along each unit ray to the first of the segments it meets (inf: none).

    Batch queries of an STR-tree of the segments' boxes with every ray clipped, first at a short
    reach (most cuts cross a corridor or a room) and then, for the rays that met nothing, at
    ``reach``; the exact crossing is computed in numpy.
    """
    tree = STRtree(shapely.linestrings(np.stack([p, q], axis=1)))
    out = np.full(len(o), np.inf)
    todo = np.arange(len(o))
    for r in (min(reach, 30.0), reach):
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


def _ccw_angle(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> float:
    """Counter-clockwise angle from direction ``a`` to direction ``b`` in [0, 2 pi)."""
    ang = math.atan2(float(_cross(a, b)), float(np.dot(a, b)))
    return ang if ang >= 0 else ang + 2 * math.pi


def _cut(polygon: Polygon) -> tuple[list[LineString], int]:
    """Cuts that leave no reflex vertex; and the number of reflex vertices.

    Both candidate cuts of every reflex vertex are first clipped at the outline (one batch query);
    the crossings between candidates are found in a second batch query. The sequential pass then
    only looks up, for each candidate, the earlier chosen cuts that it crosses.
    """
    rings = _rings(polygon)
    seg_p = np.concatenate(rings)
    seg_q = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
    verts, prev, nxt = [], [], []
    for r in rings:
        u = np.roll(r, 1, axis=0)
        w = np.roll(r, -1, axis=0)
        turn = _cross(r - u, w - r)
        scale = np.linalg.norm(r - u, axis=1) * np.linalg.norm(w - r, axis=1)
        reflex = turn < -1e-9 * np.maximum(scale, 1e-12)
        verts.append(r[reflex])
        prev.append(u[reflex])
        nxt.append(w[reflex])
    v = np.concatenate(verts)
    u = np.concatenate(prev)
    w = np.concatenate(nxt)
    nv = len(v)
    if nv == 0:
        return [], 0
    d1 = v - u
    d1 /= np.linalg.norm(d1, axis=1, keepdims=True)
    d2 = v - w
    d2 /= np.linalg.norm(d2, axis=1, keepdims=True)
    # Candidate k < nv extends the incoming edge of vertex k, candidate nv + k its outgoing edge.
    co = np.concatenate([v, v])
    cd = np.concatenate([d1, d2])
    minx, miny, maxx, maxy = polygon.bounds
    reach = 2.0 * math.hypot(maxx - minx, maxy - miny) + 1.0
    tb = _first_hits(co, cd, seg_p, seg_q, reach)
    tb[~np.isfinite(tb)] = 0.0  # cannot happen inside a closed outline; such a candidate is never cut
    ends = co + cd * tb[:, None]
    # Crossings between candidates: (a, b, t along a, t along b).
    ctree = STRtree(shapely.linestrings(np.stack([co, ends], axis=1)))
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

    def key(pt: npt.NDArray[np.float64]) -> tuple[int, int]:
        return (round(float(pt[0]) * 1e7), round(float(pt[1]) * 1e7))

    index = {key(v[i]): i for i in range(nv)}
    incident: dict[int, list[npt.NDArray[np.float64]]] = defaultdict(list)
    chosen_len = np.full(2 * nv, -np.inf)  # length of the cut made from a candidate, -inf: not made
    lines: list[LineString] = []
    for i in order.tolist():
        vi = v[i]
        a_out = w[i] - vi
        theta = _ccw_angle(a_out, u[i] - vi)
        resolved = False
        for c in incident.get(i, ()):
            phi = _ccw_angle(a_out, c)
            if 1e-9 < phi <= math.pi + 1e-9 and theta - phi <= math.pi + 1e-9:
                resolved = True
                break
        if resolved:
            continue
        best_t, best_k = math.inf, -1
        for k in (i, nv + i):
            t = float(tb[k])
            lo, hi = starts[k], starts[k + 1]
            if hi > lo:
                valid = chosen_len[ib[lo:hi]] >= tb_along[lo:hi] - 1e-9
                if valid.any():
                    t = min(t, float(ta[lo:hi][valid].min()))
            if t > 1e-7 and t < best_t:
                best_t, best_k = t, k
        if best_k < 0:
            continue
        chosen_len[best_k] = best_t
        d = cd[best_k]
        end = vi + d * best_t
        j = index.get(key(end))
        if j is not None:
            incident[j].append(vi - end)
        # Overshoot by a hair so that noding always finds the crossing.
        lines.append(LineString([vi, vi + d * (best_t + 1e-6)]))
    return lines, nv


# --------------------------------------------------------------------------- faces and merging


def _faces(polygon: Polygon, cuts: list[LineString]) -> list[Polygon]:
    boundary = [LineString(r) for r in [polygon.exterior, *polygon.interiors]]
    noded = shapely.unary_union(MultiLineString([*boundary, *cuts]))
    faces = [f for f in shapely.get_parts(shapely.polygonize(shapely.get_parts(noded))) if f.area > 1e-10]
    if not faces:
        return []
    pts = shapely.point_on_surface(faces)
    shapely.prepare(polygon)
    inside = shapely.covers(polygon, pts)
    out: list[Polygon] = []
    for f, ok in zip(faces, inside):
        if not ok:
            continue
        if is_convex(f):
            out.append(f)
        else:  # numerical leftovers: triangulate, the merge puts them together again
            out.extend(g for g in shapely.get_parts(shapely.constrained_delaunay_triangles(f)) if g.area > 1e-12)
    return out


def _shared_length(a: Polygon, b: Polygon) -> float:
    inter = a.boundary.intersection(b.boundary)
    return float(inter.length)


def _merge(faces: list[Polygon]) -> list[Polygon]:
    cells: dict[int, Polygon] = dict(enumerate(faces))
    tree = STRtree(faces)
    left, right = tree.query(faces, predicate="intersects")
    pairs = [(int(a), int(b)) for a, b in zip(left, right) if a < b]
    nbr: dict[int, set[int]] = defaultdict(set)
    heap: list[tuple[float, int, int]] = []
    if pairs:
        ia = np.array([p[0] for p in pairs])
        ib = np.array([p[1] for p in pairs])
        bnd = shapely.boundary(np.array(faces, dtype=object))
        lengths = shapely.length(shapely.intersection(bnd[ia], bnd[ib]))
        for (a, b), ln in zip(pairs, lengths):
            if ln > 1e-9:
                nbr[a].add(b)
                nbr[b].add(a)
                heap.append((-float(ln), a, b))
    heapq.heapify(heap)
    next_id = len(faces)
    while heap:
        _, a, b = heapq.heappop(heap)
        if a not in cells or b not in cells:
            continue
        union = shapely.union(cells[a], cells[b])
        if not isinstance(union, Polygon) or not is_convex(union):
            continue
        new = next_id
        next_id += 1
        cells[new] = union
        del cells[a], cells[b]
        around = (nbr.pop(a) | nbr.pop(b)) - {a, b}
        for k in around:
            nbr[k].discard(a)
            nbr[k].discard(b)
            ln = _shared_length(union, cells[k])
            if ln > 1e-9:
                nbr[k].add(new)
                nbr[new].add(k)
                heapq.heappush(heap, (-ln, min(k, new), max(k, new)))
    return [shapely.simplify(c, 0.0) for c in cells.values()]


# --------------------------------------------------------------------------- edges


def _edges(cells: Sequence[Polygon]) -> tuple[list[tuple[XY, XY, tuple[int, ...]]], int]:
    noded = shapely.unary_union(MultiLineString([LineString(c.exterior.coords) for c in cells]))
    segs: list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]] = []
    for line in shapely.get_parts(noded):
        c = np.asarray(line.coords)
        for i in range(len(c) - 1):
            if np.hypot(*(c[i + 1] - c[i])) > 1e-9:
                segs.append((c[i], c[i + 1]))
    if not segs:
        return [], 0
    mids = shapely.points(np.array([(p + q) / 2 for p, q in segs]))
    tree = STRtree(list(cells))
    si, ci = tree.query(mids, predicate="dwithin", distance=1e-7)
    owners: dict[int, list[int]] = defaultdict(list)
    for s, c in zip(si, ci):
        owners[int(s)].append(int(c))
    # Join collinear pieces with the same owners through vertices of degree two.
    def key(pt: npt.NDArray[np.float64]) -> tuple[int, int]:
        return (round(float(pt[0]) * 1e7), round(float(pt[1]) * 1e7))

    at: dict[tuple[int, int], list[int]] = defaultdict(list)
    for i, (p, q) in enumerate(segs):
        at[key(p)].append(i)
        at[key(q)].append(i)
    parent = list(range(len(segs)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for ids in at.values():
        if len(ids) != 2:
            continue
        i, j = ids
        if sorted(owners[i]) != sorted(owners[j]):
            continue
        di = segs[i][1] - segs[i][0]
        dj = segs[j][1] - segs[j][0]
        if abs(float(_cross(di, dj))) <= 1e-9 * float(np.linalg.norm(di) * np.linalg.norm(dj)):
            parent[find(i)] = find(j)
    groups: dict[int, list[int]] = defaultdict(list)
    for i in range(len(segs)):
        groups[find(i)].append(i)
    out = []
    for ids in groups.values():
        pts = np.array([pt for i in ids for pt in segs[i]])
        d = segs[ids[0]][1] - segs[ids[0]][0]
        proj = pts @ d
        a, b = pts[int(np.argmin(proj))], pts[int(np.argmax(proj))]
        own = tuple(sorted(set(owners[ids[0]])))
        out.append(((float(a[0]), float(a[1])), (float(b[0]), float(b[1])), own))
    return out, len(segs)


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
    faces = _faces(polygon, cuts)
    merged = _merge(faces)
    merged = [orient(c, sign=1.0) for c in merged if c.area > 1e-10]
    cents = [c.centroid for c in merged]
    order = sorted(range(len(merged)), key=lambda i: (round(-cents[i].y, 6), round(cents[i].x, 6)))
    polys = [merged[i] for i in order]
    raw_edges, _ = _edges(polys)
    raw_edges.sort(key=lambda e: (len(e[2]) == 1, e[2], e[0], e[1]))
    edges: list[Edge] = []
    by_cell: dict[int, list[int]] = defaultdict(list)
    for a, b, own in raw_edges:
        kind = EdgeKind.SOFT if len(own) >= 2 else EdgeKind.HARD
        eid = len(edges)
        edges.append(Edge(eid, a, b, kind, own))
        for c in own:
            by_cell[c].append(eid)
    cells = []
    for i, p in enumerate(polys):
        ring = tuple((float(x), float(y)) for x, y in list(p.exterior.coords)[:-1])
        c = p.centroid
        cells.append(Cell(i, ring, tuple(by_cell[i]), float(p.area), (float(c.x), float(c.y))))
    return Decomposition(tuple(cells), tuple(edges), n_reflex, len(cuts), len(faces))
