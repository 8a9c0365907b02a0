"""Road map over cells and soft edges: shortest routes, and the nearest of many entries.

Nodes are cells and soft edges, as in the seed. A route between two points is found in two steps:

1. A* over points on the soft edges (their ends and points at most ``sample_spacing_m`` apart),
   two points being joined when they lie on the borders of one cell (a cell is convex, so the
   straight line between them stays inside). This picks the channel: the cells and the soft edges
   (portals) between them.
2. The funnel algorithm pulls the string through the portals of the channel: the shortest path
   inside the channel, which touches obstacle corners and never crosses a wall.

The visiting orders (:mod:`planners.tour`) ask it for the nearest entry of the cells still to
visit: :meth:`RoadMap.nearest_entry` once, :class:`EntrySearch` step by step.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Collection, Container, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Point

from planners.cells import Decomposition, EdgeKind
from planners.errors import ParameterError, RouteError
from planners.geometry import norm, polyline_length

__all__ = ["Route", "RoadMap", "EntrySearch", "funnel"]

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


def _crosses(a: XY, b: XY, c: XY, d: XY) -> bool:
    """Whether the segments ``a b`` and ``c d`` meet (touching counts; not both on one line)."""
    d1, d2 = _tri(c, d, a), _tri(c, d, b)
    d3, d4 = _tri(a, b, c), _tri(a, b, d)
    if d1 == d2 == 0.0:
        return False  # on the border's line: left to the search
    return d1 * d2 <= 0.0 and d3 * d4 <= 0.0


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


class RoadMap:
    """Routes and visiting orders over a :class:`~planners.cells.Decomposition`.

    The search graph is plain Python lists (no per-node numpy calls): every soft edge contributes
    its midpoint if it is at most ``short_edge_m`` long, else its two ends, its midpoint and points
    at most ``sample_spacing_m`` apart.
    """

    def __init__(
        self,
        decomposition: Decomposition,
        *,
        sample_spacing_m: float = 2.0,
        short_edge_m: float = 1.0,
        router: RoadMap | None = None,
    ) -> None:
        self.decomposition = d = decomposition
        self.router = router
        """Where :meth:`route` and :meth:`routes` are searched, when not here: the road map of the
        convex cells under a decomposition whose cells are not all convex
        (:mod:`planners.regions`); this one still orders the visits."""
        xs: list[float] = []
        ys: list[float] = []
        node_edge: list[int] = []
        for e in d.edges:
            if e.kind is not EdgeKind.SOFT:
                continue
            # A short portal (a door: 0.2 m of configuration space for a 1 m door) is one point;
            # a long one (a cut across a hall) its ends and points at most the spacing apart.
            n = 1 if e.length_m <= short_edge_m else max(3, int(math.ceil(e.length_m / sample_spacing_m)) + 1)
            for i in range(n):
                t = 0.5 if n == 1 else i / (n - 1)
                xs.append(e.a[0] + (e.b[0] - e.a[0]) * t)
                ys.append(e.a[1] + (e.b[1] - e.a[1]) * t)
                node_edge.append(e.id)
        self._x, self._y, self._edge = xs, ys, node_edge
        self.node_xy = np.column_stack([xs, ys]) if xs else np.empty((0, 2))
        cell_nodes: list[list[int]] = [[] for _ in d.cells]
        for k, eid in enumerate(node_edge):
            for c in d.edges[eid].cells:
                cell_nodes[c].append(k)
        self._cell_nodes = cell_nodes
        # The same as (point, x, y, its edge) tuples: the search's inner loop unpacks them at once.
        self._cell_pts = [[(k, xs[k], ys[k], node_edge[k]) for k in nodes] for nodes in cell_nodes]
        self._edge_cells = [e.cells for e in d.edges]
        self._components = self._label_components()
        self._searched: dict[tuple[XY, XY], Route] = {}
        self.hubs: frozenset[XY] = frozenset()
        """Points that many :meth:`route` calls begin or end at (the unload stations, which the
        pipeline sets). The first such call searches from the hub to every point of the road map
        (Dijkstra, kept); the later ones only walk that tree back. As short as the searched
        routes, but for ties: of channels of equal road-map cost, each may pick one that pulls a
        few centimetres tighter than the other's."""
        self._trees: dict[XY, tuple[list[float], list[int]]] = {}
        self.box_cells = 32
        """:meth:`nearest_entry` searches towards the box of the entries (A*) when at most this many
        cells are left to choose from, else in all directions (Dijkstra); the same answer."""

    @property
    def routing(self) -> RoadMap:
        """The road map whose cells the routes go through (a :class:`Route`'s ``cells`` are
        its cells): :attr:`router`, or this one."""
        return self.router if self.router is not None else self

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
            raise RouteError(
                f"{what} ({point[0]:.3f}, {point[1]:.3f}) m is outside the reachable configuration space", point
            )
        return c

    def cells_at(self, p: XY) -> list[int]:
        tree = self.decomposition.tree
        return sorted(int(i) for i in tree.query(Point(p), predicate="dwithin", distance=1e-6))

    # ------------------------------------------------------------------ search

    def _search(
        self,
        start: XY,
        start_cells: Sequence[int],
        goal_cost: Callable[[int], float | None],
        target: XY | None,
        bound: float = math.inf,
        within: Container[int] | _Region | None = None,
        box: tuple[float, float, float, float] | None = None,
        g: dict[int, float] | None = None,
    ) -> tuple[float, int, dict[int, int]]:
        """A* (``target`` given) or Dijkstra over soft-edge points from ``start``.

        ``goal_cost(k)`` is the cost from point ``k`` to the goal, or None where the goal is not
        next to ``k``. ``within``: the cells the search may pass (besides the start cells; default
        all). ``box`` (without ``target``): A* towards several goals, all in the box ``(x0, y0, x1,
        y1)``: a goal is at least as far from a point as the box. Returns the best total, the last
        point before the goal (-1: none cheaper than ``bound``) and the parents; ``g``, when given,
        is filled with each point's cost from the start.
        """
        xs, ys, node_edge, edge_cells = self._x, self._y, self._edge, self._edge_cells
        cell_pts: Sequence[list[tuple[int, float, float, int]]] | _Region = self._cell_pts
        if within is not None:
            region = within if isinstance(within, _Region) else _Region(self, within)
            cell_pts, within = region, region.cells  # only the points that lead into the region
        tx, ty = target if target is not None else (0.0, 0.0)
        astar = target is not None
        many = not astar and box is not None
        x0, y0, x1, y1 = box if box is not None else (0.0, 0.0, 0.0, 0.0)

        def to_box(x: float, y: float) -> float:
            return norm(
                x0 - x if x < x0 else x - x1 if x > x1 else 0.0, y0 - y if y < y0 else y - y1 if y > y1 else 0.0
            )

        g = {} if g is None else g
        parent: dict[int, int] = {}
        # The cell through which each point was reached. Points of one convex cell are all joined
        # by straight lines, so a shortest path never takes two steps in a row inside one cell
        # (the triangle inequality): a point reached through a cell need not relax that cell
        # again. A corridor with a hundred doors is then relaxed once, not once per door.
        via: dict[int, int] = {}
        heap: list[tuple[float, float, int]] = []
        # The goal is checked where a point is reached, not where it is taken from the heap: the
        # best total is known early, and no point that cannot beat it (its cost so far plus the
        # straight line to the target) is pushed at all. Each point's cost to the goal is found
        # once (None where the goal is not next to it).
        gcache: dict[int, float | None] = {}
        best, best_k = bound, -1
        sx, sy = start
        for c in start_cells:
            for k, xk, yk, _ in cell_pts[c]:
                dk = norm(xk - sx, yk - sy)
                if dk < g.get(k, math.inf):
                    g[k] = dk
                    parent[k] = -1
                    via[k] = c
        for k, dk in g.items():
            if dk < best:  # else no goal through k can beat the bound
                gc = gcache[k] = goal_cost(k)
                if gc is not None and dk + gc < best:
                    best, best_k = dk + gc, k
        for k, dk in g.items():
            if dk < best:
                fk = dk + norm(xs[k] - tx, ys[k] - ty) if astar else dk + to_box(xs[k], ys[k]) if many else dk
                if fk < best:
                    heap.append((fk, dk, k))
        starts = set(start_cells)
        heapq.heapify(heap)
        done: set[int] = set()
        pop, push = heapq.heappop, heapq.heappush
        missing = -1.0
        while heap:
            f, gk, k = pop(heap)
            if f >= best:
                break
            if k in done:
                continue
            done.add(k)
            kx, ky, ke, came = xs[k], ys[k], node_edge[k], via[k]
            for c in edge_cells[ke]:
                if (
                    c == came
                    or (parent[k] == -1 and c in starts)
                    or (within is not None and c not in within and c not in starts)
                ):
                    continue
                for j, xj, yj, ej in cell_pts[c]:
                    if ej == ke or j in done:
                        continue
                    dj = gk + norm(xj - kx, yj - ky)
                    if dj >= best or dj >= g.get(j, math.inf):
                        continue
                    if astar:
                        fj = dj + norm(xj - tx, yj - ty)
                    elif many:  # to_box, inlined in the hot loop
                        fj = dj + norm(
                            x0 - xj if xj < x0 else xj - x1 if xj > x1 else 0.0,
                            y0 - yj if yj < y0 else yj - y1 if yj > y1 else 0.0,
                        )
                    else:
                        fj = dj
                    if fj < best:
                        g[j] = dj
                        parent[j] = k
                        via[j] = c
                        push(heap, (fj, dj, j))
                        gc = gcache.get(j, missing)
                        if gc == missing:
                            gc = gcache[j] = goal_cost(j)
                        if gc is not None and dj + gc < best:
                            best, best_k = dj + gc, j
        return best, best_k, parent

    def route(self, a: XY, b: XY) -> Route:
        """The shortest route from ``a`` to ``b`` through the cells (both inside them)."""
        if self.router is not None:
            return self.router.route(a, b)
        a = (float(a[0]), float(a[1]))
        b = (float(b[0]), float(b[1]))
        return self._route(a, b, self.cells_at(a), self.cells_at(b), hubs=True)

    def routes(self, legs: Sequence[tuple[XY, XY]]) -> list[Route]:
        """:meth:`route` for every ``(a, b)`` of ``legs``, the cells of all their points found
        in one query."""
        if self.router is not None:
            return self.router.routes(legs)
        pts = [(float(p[0]), float(p[1])) for leg in legs for p in leg]
        if not pts:
            return []
        tree = self.decomposition.tree
        hit_pt, hit_cell = tree.query(shapely.points(np.asarray(pts)), predicate="dwithin", distance=1e-6)
        cells: list[list[int]] = [[] for _ in pts]
        by = np.lexsort((hit_cell, hit_pt))  # by point, then cell
        for i, c in zip(hit_pt[by].tolist(), hit_cell[by].tolist(), strict=True):
            cells[i].append(c)
        return [self._route(pts[2 * i], pts[2 * i + 1], cells[2 * i], cells[2 * i + 1]) for i in range(len(legs))]

    def _direct(self, a: XY, b: XY, start_cells: list[int], goal_cells: list[int]) -> Route | None:
        """The straight route, where it is seen to be the shortest without a search; else None."""
        common = [c for c in start_cells if c in goal_cells]  # a cell or two each
        if common:
            c = min(common)
            return Route((a, b) if a != b else (a,), math.hypot(b[0] - a[0], b[1] - a[1]), (c,))
        # Neighbouring cells, the straight line crossing their shared border: that line, which
        # lies in the two convex cells, is the shortest route (most legs of a tour are such).
        for ca in start_cells:
            for cb, edge in self.decomposition._neighbours[ca]:
                if cb in goal_cells and _crosses(a, b, edge.a, edge.b):
                    return Route((a, b), math.hypot(b[0] - a[0], b[1] - a[1]), (ca, cb))
        return None

    def _route(self, a: XY, b: XY, start_cells: list[int], goal_cells: list[int], *, hubs: bool = False) -> Route:
        if not start_cells:
            self.locate(a, what="route start")
        if not goal_cells:
            self.locate(b, what="route goal")
        direct = self._direct(a, b, start_cells, goal_cells)
        if direct is not None:
            return direct
        if not self.connected(start_cells[0], goal_cells[0]):
            raise RouteError(
                f"no route from ({a[0]:.3f}, {a[1]:.3f}) to ({b[0]:.3f}, {b[1]:.3f}) m: not connected", (a, b)
            )
        if hubs and b in self.hubs:
            return self._pull(a, b, start_cells, self._to_hub(a, start_cells, b))
        if hubs and a in self.hubs:
            return self._pull(a, b, start_cells, self._to_hub(b, goal_cells, a)[::-1])
        known = self._searched.get((a, b))
        if known is not None:  # a tour's legs are asked for more than once (a wing's candidate orders)
            return known
        route = self._searched[(a, b)] = self._search_route(a, b, start_cells, goal_cells)
        return route

    def search_hubs(self) -> None:
        """Search the tree of every hub now (else it is searched on its first route). A hub
        outside the cells has none: its routes fail as any other point's would."""
        if self.router is not None:
            self.router.hubs = self.hubs
            self.router.search_hubs()
            return
        for hub in sorted(self.hubs):
            try:
                self._tree(hub)
            except RouteError:
                pass

    def _tree(self, hub: XY) -> tuple[list[float], list[int]]:
        """Each road-map point's cost from ``hub`` (inf: not reached) and its parent towards it (-1:
        none; Dijkstra)."""
        tree = self._trees.get(hub)
        if tree is None:
            cells = self.cells_at(hub)
            if not cells:
                self.locate(hub, what="hub")
            g: dict[int, float] = {}
            _, _, parent = self._search(hub, cells, lambda k: None, None, g=g)
            costs, parents = [math.inf] * len(self._x), [-2] * len(self._x)
            for k, v in g.items():
                costs[k], parents[k] = v, parent[k]
            tree = (costs, parents)
            self._trees[hub] = tree
        return tree

    def _to_hub(self, p: XY, cells: list[int], hub: XY) -> list[int]:
        """The soft edges of the shortest route from ``p`` (in ``cells``) to ``hub``, in order,
        from the hub's tree (searched on first use). Connected, not in one cell: checked."""
        g, parent = self._tree(hub)
        px, py = p
        best, k = math.inf, -1
        for c in cells:
            for j, x, y, _ in self._cell_pts[c]:
                d = g[j]
                if d < math.inf:
                    d += math.hypot(x - px, y - py)
                    if d < best:
                        best, k = d, j
        chain: list[int] = []
        while k != -1:
            e = self._edge[k]
            if not chain or chain[-1] != e:
                chain.append(e)
            k = parent[k]
        # A tie may have picked a point whose tree path comes back through one of ``cells`` (a
        # corner shared by two soft edges, ``p`` on a soft edge): the route leaves ``p``'s cells
        # by the last edge of theirs on the way, which is no longer (the cells are convex).
        mine = set(cells)
        last = max((i for i, e in enumerate(chain) if mine.intersection(self._edge_cells[e])), default=0)
        return chain[last:]

    def _search_route(self, a: XY, b: XY, start_cells: list[int], goal_cells: list[int]) -> Route:
        node_edge = self._edge
        bx, by = b
        # The points next to the goal: on the soft edges of the cells that hold it.
        to_goal = {k: math.hypot(x - bx, y - by) for c in goal_cells for k, x, y, _ in self._cell_pts[c]}
        _, k, parent = self._search(a, start_cells, to_goal.get, b)
        path: list[int] = []
        while k >= 0:
            path.append(k)
            k = parent[k]
        if not path:
            raise RouteError(f"no route from ({a[0]:.3f}, {a[1]:.3f}) to ({b[0]:.3f}, {b[1]:.3f}) m", (a, b))
        chain: list[int] = []
        for k in path:
            e = node_edge[k]
            if not chain or chain[-1] != e:
                chain.append(e)
        chain.reverse()
        return self._pull(a, b, start_cells, chain)

    def _pull(self, a: XY, b: XY, start_cells: Sequence[int], chain: list[int]) -> Route:
        edges = self.decomposition.edges
        first = set(edges[chain[0]].cells)
        prev = next((c for c in start_cells if c in first), start_cells[0])
        seq = [prev]
        portals: list[tuple[XY, XY]] = []
        for e in chain:
            edge = edges[e]
            nxt = edge.other(prev)
            if _tri(edge.a, edge.b, self.decomposition.cells[nxt].centroid) > 0:
                portals.append((edge.a, edge.b))
            else:
                portals.append((edge.b, edge.a))
            seq.append(nxt)
            prev = nxt
        pts = funnel(a, b, portals)
        return Route(tuple(pts), polyline_length(pts), tuple(seq))

    def nearest_entry(
        self,
        here: XY,
        cells_here: Sequence[int],
        todo: set[int],
        entries: Mapping[int, Sequence[XY]],
        *,
        within: Container[int] | None = None,
    ) -> tuple[int, int, float]:
        """The cell of ``todo`` whose entry is nearest to ``here`` by road map: (cell, variant, cost),
        searching ``within`` those cells (default: all; see :class:`EntrySearch`)."""
        bad = next((c for c in todo if c not in entries), None)
        if bad is not None:
            raise ParameterError("todo", bad, "cells with entries")
        return self._nearest_entry(here, cells_here, todo, entries, within)

    def _nearest_entry(
        self,
        here: XY,
        cells_here: Sequence[int],
        todo: set[int],
        entries: Mapping[int, Sequence[XY]],
        within: Container[int] | _Region | None,
    ) -> tuple[int, int, float]:
        """:meth:`nearest_entry`, unchecked, ``within`` also as a :class:`_Region`."""

        def nearest(c: int, x: float, y: float) -> tuple[float, int]:
            best_d, best_v = math.inf, -1
            for v, (ex, ey) in enumerate(entries[c]):
                dv = norm(ex - x, ey - y)
                if dv < best_d:
                    best_d, best_v = dv, v
            return best_d, best_v

        found: tuple[float, int, int] = (math.inf, -1, -1)
        for c in cells_here:
            if c in todo:
                dd, v = nearest(c, *here)
                found = min(found, (dd, c, v))
        xs, ys, node_edge, edge_cells = self._x, self._y, self._edge, self._edge_cells
        via: dict[int, tuple[int, int]] = {}

        def goal_cost(k: int) -> float | None:
            out: tuple[float, int, int] | None = None
            for c in edge_cells[node_edge[k]]:
                if c in todo:
                    dd, v = nearest(c, xs[k], ys[k])
                    if out is None or (dd, c, v) < out:
                        out = (dd, c, v)
            if out is None:
                return None
            via[k] = (out[1], out[2])
            return out[0]

        # Few cells left (the last of a block, often far away): A* towards the box of their entries.
        box = None
        if len(todo) <= self.box_cells and todo:
            ex, ey = [e[0] for c in todo for e in entries[c]], [e[1] for c in todo for e in entries[c]]
            box = (min(ex), min(ey), max(ex), max(ey))
        cost, k, _ = self._search(here, cells_here, goal_cost, None, bound=found[0], within=within, box=box)
        if k >= 0 and cost < found[0]:
            found = (cost, *via[k])
        if found[1] < 0:
            raise RouteError("no cell left to visit is reachable from here", here)
        return found[1], found[2], found[0]


class EntrySearch:
    """Nearest-entry searches, step by step, over the cells of ``entries`` still to visit.

    ``entries[c][v]`` is where variant ``v`` of cell ``c``'s coverage path starts. Each search is a
    Dijkstra from the current point that stops once nothing nearer than the best entry found can
    remain, so most look only at neighbouring cells. ``within``: the cells the searches may pass
    through besides the one they start in (default: all; the cells of ``entries`` are added).
    """

    def __init__(
        self, roadmap: RoadMap, entries: Mapping[int, Sequence[XY]], *, within: Collection[int] | None = None
    ) -> None:
        ncells = len(roadmap.decomposition.cells)
        bad = next((c for c in entries if not (isinstance(c, (int, np.integer)) and 0 <= c < ncells)), None)
        if bad is not None:
            raise ParameterError("entries", bad, f"cell ids 0 .. {ncells - 1}")
        self.roadmap = roadmap
        self.entries = {c: [(float(p[0]), float(p[1])) for p in pts] for c, pts in entries.items()}
        self.todo = set(self.entries)
        """The cells not yet visited."""
        self._region = None if within is None else _Region(roadmap, {*within, *self.todo})

    def nearest(self, here: XY, cells_here: Sequence[int], among: set[int] | None = None) -> tuple[int, int, float]:
        """The cell still to visit (of ``among``, default: all) whose entry is nearest to ``here``
        by road map: (cell, variant, cost). ``cells_here``: the cells ``here`` lies in."""
        return self.roadmap._nearest_entry(here, cells_here, among or self.todo, self.entries, self._region)

    def visited(self, cell: int) -> None:
        """``cell`` is done: later searches no longer look for it."""
        self.todo.discard(cell)


class _Region:
    """A set of cells for a search that stays inside it: per cell, the road-map points on its
    soft edges into the region (a point on a door out of it is a dead end there), found when
    first asked for."""

    def __init__(self, roadmap: RoadMap, cells: Container[int]) -> None:
        self.cells: Container[int] = cells
        self._rm = roadmap
        self._nodes: dict[int, list[tuple[int, float, float, int]]] = {}

    def __getitem__(self, cell: int) -> list[tuple[int, float, float, int]]:
        got = self._nodes.get(cell)
        if got is None:
            rm, cells = self._rm, self.cells
            got = self._nodes[cell] = [
                p for p in rm._cell_pts[cell] if any(x != cell and x in cells for x in rm._edge_cells[p[3]])
            ]
        return got
