"""Road map over cells and soft edges: shortest routes and the order in which cells are visited.

Nodes are cells and soft edges, as in the seed. A route between two points is found in two steps:

1. A* over points on the soft edges (their ends and points at most ``sample_spacing_m`` apart),
   two points being joined when they lie on the borders of one cell (a cell is convex, so the
   straight line between them stays inside). This picks the channel: the cells and the soft edges
   (portals) between them.
2. The funnel algorithm pulls the string through the portals of the channel: the shortest path
   inside the channel, which touches obstacle corners and never crosses a wall.

Visiting orders: :meth:`RoadMap.dfs_order` is the seed's depth-first order (children in cell-id
order); :meth:`RoadMap.greedy_order` goes each time to the nearest entry (by road-map distance) of
a cell not yet covered, choosing which end of its coverage path to enter by, and is the default.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import LineString, Point, Polygon

from planners.cells import Decomposition, EdgeKind
from planners.errors import RouteError

__all__ = ["Route", "RoadMap", "geodesic_length", "funnel"]

XY = tuple[float, float]


@dataclass(frozen=True)
class Route:
    points: tuple[XY, ...]
    length_m: float
    cells: tuple[int, ...]
    """The channel: the cells the route passes, in order."""


def _tri(a: XY, b: XY, c: XY) -> float:
    """Twice the signed area of (a, b, c): positive when c is left of a -> b."""
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def funnel(start: XY, goal: XY, portals: Sequence[tuple[XY, XY]]) -> list[XY]:
    """Shortest path from ``start`` to ``goal`` through ``(left, right)`` portals in order.

    Left and right are as seen by a traveller crossing the portal. The "simple stupid funnel"
    (Mononen): the apex moves to a funnel side as soon as the other side crosses it.

    >>> funnel((0, 0), (2, 2), [((1, 0.5), (1, 0))])
    [(0, 0), (1, 0.5), (2, 2)]
    """
    ports: list[tuple[XY, XY]] = [(start, start), *portals, (goal, goal)]
    path: list[XY] = [start]
    apex, left, right = start, ports[0][0], ports[0][1]
    apex_i = left_i = right_i = 0
    i = 1
    while i < len(ports):
        pl, pr = ports[i]
        # Tighten the right side (it must stay right of, i.e. clockwise from, the left side).
        if _tri(apex, right, pr) >= 0:
            if apex == right or _tri(apex, left, pr) < 0:
                right, right_i = pr, i
            else:
                path.append(left)
                apex, apex_i = left, left_i
                left = right = apex
                left_i = right_i = apex_i
                i = apex_i + 1
                continue
        if _tri(apex, left, pl) <= 0:
            if apex == left or _tri(apex, right, pl) > 0:
                left, left_i = pl, i
            else:
                path.append(right)
                apex, apex_i = right, right_i
                left = right = apex
                left_i = right_i = apex_i
                i = apex_i + 1
                continue
        i += 1
    if path[-1] != goal:
        path.append(goal)
    out = [path[0]]
    for p in path[1:]:
        if p != out[-1]:
            out.append(p)
    return out


def _length(points: Sequence[XY]) -> float:
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(points, points[1:]))


class RoadMap:
    """Routes and visiting orders over a :class:`~planners.cells.Decomposition`."""

    def __init__(self, decomposition: Decomposition, *, sample_spacing_m: float = 1.0) -> None:
        self.decomposition = d = decomposition
        soft = [e for e in d.edges if e.kind is EdgeKind.SOFT]
        xy: list[npt.NDArray[np.float64]] = []
        node_edge: list[int] = []
        for e in soft:
            n = max(3, int(math.ceil(e.length_m / sample_spacing_m)) + 1)
            t = np.linspace(0.0, 1.0, n)[:, None]
            a, b = np.asarray(e.a), np.asarray(e.b)
            xy.append(a + (b - a) * t)
            node_edge.extend([e.id] * n)
        self.node_xy = np.concatenate(xy) if xy else np.empty((0, 2))
        self.node_edge = np.asarray(node_edge, dtype=np.int64)
        cell_nodes: list[list[int]] = [[] for _ in d.cells]
        for k, eid in enumerate(node_edge):
            for c in d.edges[eid].cells:
                cell_nodes[c].append(k)
        self.cell_nodes = [np.asarray(ns, dtype=np.int64) for ns in cell_nodes]
        self._node_list = self.node_xy.tolist()
        self._components = self._label_components()

    # ------------------------------------------------------------------ graph basics

    def _label_components(self) -> list[int]:
        comp = [-1] * len(self.decomposition.cells)
        for s in range(len(comp)):
            if comp[s] != -1:
                continue
            comp[s] = s
            stack = [s]
            while stack:
                c = stack.pop()
                for nb, _ in self.decomposition.neighbours(c):
                    if comp[nb] == -1:
                        comp[nb] = s
                        stack.append(nb)
        return comp

    def connected(self, a: int, b: int) -> bool:
        return self._components[a] == self._components[b]

    def component(self, cell: int) -> list[int]:
        """The cells reachable from ``cell`` through soft edges, ascending."""
        c = self._components[cell]
        return [i for i, k in enumerate(self._components) if k == c]

    def locate(self, point: XY, *, what: str = "point", tolerance_m: float = 1e-6) -> int:
        """The cell that holds ``point``; :class:`RouteError` when no cell does."""
        c = self.decomposition.locate(point, tolerance_m)
        if c is None:
            raise RouteError(f"{what} ({point[0]:.3f}, {point[1]:.3f}) m is outside the reachable configuration space", point)
        return c

    # ------------------------------------------------------------------ routes

    def _search(
        self,
        start: XY,
        start_cell: int,
        goal_cost: Callable[[int], float | None],
        heuristic: Callable[[npt.NDArray[np.int64]], npt.NDArray[np.float64]] | None,
        stop: Callable[[float], bool] | None = None,
    ) -> tuple[dict[int, float], dict[int, int], list[tuple[float, int]]]:
        """A* / Dijkstra over soft-edge points from ``start`` inside ``start_cell``.

        ``goal_cost(k)`` gives the cost from point ``k`` to the goal through one of its cells (or
        None). Returns the costs, parents, and the goal candidates found, best first.
        """
        g: dict[int, float] = {}
        parent: dict[int, int] = {}
        heap: list[tuple[float, float, int]] = []
        seeds = self.cell_nodes[start_cell]
        if len(seeds):
            dist = np.hypot(*(self.node_xy[seeds] - np.asarray(start)).T)
            h = heuristic(seeds) if heuristic is not None else np.zeros(len(seeds))
            for k, dk, hk in zip(seeds.tolist(), dist.tolist(), h.tolist()):
                if dk < g.get(k, math.inf):
                    g[k] = dk
                    parent[k] = -1
                    heap.append((dk + hk, dk, k))
        heapq.heapify(heap)
        done: set[int] = set()
        goals: list[tuple[float, int]] = []
        best = math.inf
        edges = self.decomposition.edges
        while heap:
            f, gk, k = heapq.heappop(heap)
            if k in done or gk > g.get(k, math.inf):
                continue
            if f >= best or (stop is not None and stop(gk)):
                break
            done.add(k)
            gc = goal_cost(k)
            if gc is not None and gk + gc < best:
                best = gk + gc
                goals.append((best, k))
            eid = int(self.node_edge[k])
            pk = self._node_list[k]
            for c in edges[eid].cells:
                nodes = self.cell_nodes[c]
                nodes = nodes[self.node_edge[nodes] != eid]
                if not len(nodes):
                    continue
                d = np.hypot(self.node_xy[nodes, 0] - pk[0], self.node_xy[nodes, 1] - pk[1]) + gk
                h = heuristic(nodes) if heuristic is not None else None
                for i, (j, dj) in enumerate(zip(nodes.tolist(), d.tolist())):
                    if dj < g.get(j, math.inf):
                        g[j] = dj
                        parent[j] = k
                        heapq.heappush(heap, (dj + (float(h[i]) if h is not None else 0.0), dj, j))
        goals.sort()
        return g, parent, goals

    def route(self, a: XY, b: XY) -> Route:
        """The shortest route from ``a`` to ``b`` through the cells (both inside them)."""
        a = (float(a[0]), float(a[1]))
        b = (float(b[0]), float(b[1]))
        ca = self.locate(a, what="route start")
        cb = self.locate(b, what="route goal")
        if ca == cb or set(self._cells_at(a)) & set(self._cells_at(b)):
            return Route((a, b) if a != b else (a,), math.hypot(b[0] - a[0], b[1] - a[1]), (ca,))
        if not self.connected(ca, cb):
            raise RouteError(f"no route from ({a[0]:.3f}, {a[1]:.3f}) to ({b[0]:.3f}, {b[1]:.3f}) m: not connected", (a, b))
        goal_cells = set(self._cells_at(b))
        bx = np.asarray(b)
        edges = self.decomposition.edges

        def goal_cost(k: int) -> float | None:
            if goal_cells.intersection(edges[int(self.node_edge[k])].cells):
                p = self._node_list[k]
                return math.hypot(p[0] - b[0], p[1] - b[1])
            return None

        def heuristic(nodes: npt.NDArray[np.int64]) -> npt.NDArray[np.float64]:
            return np.hypot(*(self.node_xy[nodes] - bx).T)

        start_cells = self._cells_at(a)
        best: tuple[float, int, dict[int, int]] | None = None
        for sc in start_cells:
            _, parent, goals = self._search(a, sc, goal_cost, heuristic)
            if goals and (best is None or goals[0][0] < best[0]):
                best = (goals[0][0], goals[0][1], parent)
        if best is None:
            raise RouteError(f"no route from ({a[0]:.3f}, {a[1]:.3f}) to ({b[0]:.3f}, {b[1]:.3f}) m", (a, b))
        _, k, parent = best
        chain = []
        while k != -1:
            chain.append(int(self.node_edge[k]))
            k = parent[k]
        chain.reverse()
        channel_edges = [e for i, e in enumerate(chain) if i == 0 or chain[i - 1] != e]
        return self._pull(a, b, start_cells, goal_cells, channel_edges)

    def _cells_at(self, p: XY) -> list[int]:
        tree = self.decomposition._tree  # type: ignore[attr-defined]
        return sorted(int(i) for i in tree.query(Point(p), predicate="dwithin", distance=1e-6))

    def _pull(self, a: XY, b: XY, start_cells: Iterable[int], goal_cells: set[int], chain: list[int]) -> Route:
        edges = self.decomposition.edges
        cells_of = [set(edges[e].cells) for e in chain]
        seq: list[int] = []
        prev = next(iter(set(start_cells) & cells_of[0]), None) if chain else None
        if prev is None:
            prev = self.locate(a)
        seq.append(prev)
        portals: list[tuple[XY, XY]] = []
        for i, e in enumerate(chain):
            nxt = edges[e].other(prev)
            edge = edges[e]
            cx, cy = self.decomposition.cells[nxt].centroid
            if _tri(edge.a, edge.b, (cx, cy)) > 0:
                portals.append((edge.a, edge.b))
            else:
                portals.append((edge.b, edge.a))
            seq.append(nxt)
            prev = nxt
        pts = funnel(a, b, portals)
        return Route(tuple(pts), _length(pts), tuple(seq))

    # ------------------------------------------------------------------ visiting orders

    def dfs_order(self, start_cell: int) -> list[int]:
        """The seed's order: depth first from ``start_cell``, children in cell-id order."""
        order = [start_cell]
        seen = {start_cell}
        stack = [iter(sorted({n for n, _ in self.decomposition.neighbours(start_cell)}))]
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                stack.pop()
                continue
            if nxt in seen:
                continue
            seen.add(nxt)
            order.append(nxt)
            stack.append(iter(sorted({n for n, _ in self.decomposition.neighbours(nxt)})))
        return order

    def greedy_order(
        self,
        start: XY,
        entries: Mapping[int, npt.NDArray[np.float64]],
        exits: Mapping[int, npt.NDArray[np.float64]],
    ) -> list[tuple[int, int]]:
        """Nearest-entry-first order over the cells of ``entries``, as ``(cell, variant)`` pairs.

        ``entries[c][v]`` and ``exits[c][v]`` are where variant ``v`` of cell ``c``'s coverage path
        starts and ends. Each step is a Dijkstra from the current point that stops once nothing
        nearer than the best entry found can remain, so most steps look only at neighbouring cells.
        """
        todo = set(entries)
        here = (float(start[0]), float(start[1]))
        cell_here = self.locate(here, what="start")
        out: list[tuple[int, int]] = []
        while todo:
            c, v, _ = self.nearest_entry(here, cell_here, todo, entries)
            out.append((c, v))
            todo.discard(c)
            ex = exits[c][v]
            here, cell_here = (float(ex[0]), float(ex[1])), c
        return out

    def nearest_entry(
        self, here: XY, cell_here: int, todo: set[int], entries: Mapping[int, npt.NDArray[np.float64]]
    ) -> tuple[int, int, float]:
        """The cell of ``todo`` whose entry is nearest to ``here`` by road map: (cell, variant, cost)."""
        edges = self.decomposition.edges
        found: list[tuple[float, int, int]] = []
        if cell_here in todo:
            dd = np.hypot(*(entries[cell_here] - np.asarray(here)).T)
            v = int(np.argmin(dd))
            found.append((float(dd[v]), cell_here, v))
        bound = found[0][0] if found else math.inf
        via: dict[int, tuple[int, int]] = {}

        def goal_cost(k: int) -> float | None:
            out = math.inf
            p = self.node_xy[k]
            for c in edges[int(self.node_edge[k])].cells:
                if c in todo:
                    dd = np.hypot(*(entries[c] - p).T)
                    v = int(np.argmin(dd))
                    if dd[v] < out:
                        out = float(dd[v])
                        via[k] = (c, v)
            return out if via.get(k) is not None and math.isfinite(out) else None

        _, _, goals = self._search(here, cell_here, goal_cost, None, stop=lambda gk: gk >= bound)
        found.extend((cost, *via[k]) for cost, k in goals)
        if not found:
            raise RouteError("no cell left to visit is reachable from here", here)
        cost, c, v = min(found)
        return c, v, cost


def geodesic_length(polygon: Polygon, a: XY, b: XY) -> float:
    """Length of the true shortest path from ``a`` to ``b`` inside ``polygon`` (visibility graph).

    Quadratic in the number of vertices: a reference for tests and benchmarks, not for planning.
    """
    verts = [a, b]
    for ring in [polygon.exterior, *polygon.interiors]:
        verts.extend(tuple(c) for c in list(ring.coords)[:-1])
    pts = np.asarray(verts, dtype=np.float64)
    n = len(pts)
    ii, jj = np.triu_indices(n, 1)
    lines = shapely.linestrings(np.stack([pts[ii], pts[jj]], axis=1))
    shapely.prepare(polygon)
    ok = shapely.covers(polygon, lines)
    w = np.hypot(*(pts[ii] - pts[jj]).T)
    adj: list[list[tuple[int, float]]] = [[] for _ in range(n)]
    for i, j, o, wt in zip(ii.tolist(), jj.tolist(), ok.tolist(), w.tolist()):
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
