"""The visiting tour: the orders of the cells, and dead-end pockets spliced into the path of the cell
they hang off.

A *pocket* is what lies behind a bridge of the cell graph, seen from the start: a room behind its
door, a closet behind the room, a wing behind its one entrance. Every tour enters a pocket and
leaves it through that door, so the only choice is where. The nearest-entry order
(:func:`greedy_order`) visits the rooms along a corridor one after the other and walks the corridor
between their doors once more, for much of its transit. The corridor's own coverage path passes
every one of those doors, so here the corridor is cut where its path passes a door, and the room's
tour goes in between: out of the corridor's path, through the door, the room, back to the same
point, on along the path.

Algorithm:

1. A depth-first search from the start cell finds the bridges (an edge is a bridge when no back
   edge from below it reaches above it; two soft edges between the same cells are two edges, so
   never a bridge). Each bridge's lower cell roots a *block*: the cells reached from it without
   crossing another bridge downwards. The start cell roots the top block.
2. The tour of a block, from where it is entered: the top block in nearest-entry order; a block of
   one cell by the path with the least way there and back; a wing (a block of several cells) by
   the cheapest of three orders there and back (see :func:`spliced_tour`). Each cell's path is cut
   at the points nearest to the doors of the blocks hanging off it (in order along the path), and
   each of those blocks' tours goes in at its cut, depth first, to any depth.

The pipeline gives every dead end (a block of one cell, whatever hangs off it) a closed path from
its door as well, so that a room, the passage to it, or a corridor with rooms along it is left
where it was entered.

The result is a list of :class:`Visit` s: a cell, its path's variant, and the piece of that path
driven on this visit. A cell with no pocket is one visit with its whole path.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.cells import Decomposition, Edge
from planners.errors import ParameterError
from planners.geometry import nearest_on_points
from planners.roadmap import EntrySearch, RoadMap

__all__ = [
    "Visit",
    "Pockets",
    "dfs_order",
    "greedy_order",
    "spliced_tour",
    "untangle",
    "splice_left_behind",
    "cut_at",
    "cuts_at",
]

XY = tuple[float, float]


@dataclass(frozen=True)
class Visit:
    cell: int
    variant: int
    points: tuple[XY, ...]
    """The piece of the cell's coverage path (variant ``variant``) driven on this visit."""


@dataclass(frozen=True)
class Pockets:
    """The blocks of a set of cells, seen from the start cell (see the module's docstring)."""

    decomposition: Decomposition
    start_cell: int
    block_of: Mapping[int, int]
    """Cell -> the cell that roots its block."""
    hangs: Mapping[int, tuple[int, int]]
    """Root of every block but the top one -> (the cell it hangs off, the id of its door: the soft
    edge between them)."""
    members: Mapping[int, tuple[int, ...]]
    """Root -> the cells of its block, in the order given."""
    children: Mapping[int, tuple[int, ...]]
    """Cell -> the roots of the blocks that hang off it."""

    @classmethod
    def of(cls, dec: Decomposition, cells: Sequence[int], start_cell: int) -> Pockets:
        """The blocks of ``cells`` (connected, containing ``start_cell``). Iterative (Tarjan's
        bridges), so that deep chains of cells do not hit Python's recursion limit."""
        inside = set(cells)
        adj = {c: [(n, e.id) for n, e in dec.neighbours(c) if n in inside] for c in inside}
        disc: dict[int, int] = {start_cell: 0}
        low: dict[int, int] = {start_cell: 0}
        parent: dict[int, tuple[int, int]] = {}
        order = [start_cell]
        stack: list[tuple[int, int, int]] = [(start_cell, -1, 0)]  # (cell, edge it was reached by, next neighbour)
        while stack:
            c, via, i = stack[-1]
            if i < len(adj[c]):
                stack[-1] = (c, via, i + 1)
                n, e = adj[c][i]
                if e == via:
                    continue
                if n in disc:
                    low[c] = min(low[c], disc[n])
                else:
                    disc[n] = low[n] = len(disc)
                    parent[n] = (c, e)
                    order.append(n)
                    stack.append((n, e, 0))
            else:
                stack.pop()
                if c in parent:
                    p = parent[c][0]
                    low[p] = min(low[p], low[c])
        block_of: dict[int, int] = {}
        hangs: dict[int, tuple[int, int]] = {}
        for c in order:  # parents come before their children
            p, e = parent.get(c, (-1, -1))
            if c == start_cell or low[c] > disc[p]:  # (p, c) is a bridge: c roots a block
                block_of[c] = c
                if c != start_cell:
                    hangs[c] = (p, e)
            else:
                block_of[c] = block_of[p]
        members: dict[int, list[int]] = {}
        for c in cells:
            members.setdefault(block_of[c], []).append(c)
        children: dict[int, list[int]] = {}
        for root in sorted(hangs):
            children.setdefault(hangs[root][0], []).append(root)
        return cls(
            dec,
            start_cell,
            block_of,
            hangs,
            {k: tuple(v) for k, v in members.items()},
            {k: tuple(v) for k, v in children.items()},
        )

    def door(self, root: int) -> Edge:
        """The door of the block rooted at ``root`` (not the top block)."""
        return self.decomposition.edges[self.hangs[root][1]]

    def dead_end_door(self, cell: int) -> Edge | None:
        """The door of ``cell`` when it is a block of its own: a dead end, whose only way out is
        that door, whatever hangs off it."""
        if cell in self.hangs and len(self.members[cell]) == 1:
            return self.door(cell)
        return None


def cut_at(points: Sequence[XY], target: XY) -> tuple[int, float, XY]:
    """Where the polyline ``points`` comes nearest to ``target``: (index of the segment, distance
    along the polyline, the point). The first of equally near points."""
    if len(points) < 2:
        return 0, 0.0, (float(points[0][0]), float(points[0][1]))
    if len(points) <= _SHORT:
        i, t, foot, _ = nearest_on_points(points, float(target[0]), float(target[1]))
        along = sum(math.dist(points[k], points[k + 1]) for k in range(i))
        return i, along + t * math.dist(points[i], points[i + 1]), foot
    return _cuts(points, [target])[0]


_SHORT = 64
"""Points up to which a polyline is searched in plain floats (a few numpy calls cost as much)."""


def cuts_at(points: Sequence[XY], targets: Sequence[XY]) -> list[tuple[int, float, XY]]:
    """:func:`cut_at` for every one of ``targets`` (a corridor's path and the doors along it: all
    of them in one numpy pass)."""
    if len(targets) < 2 or len(points) < 2:
        return [cut_at(points, q) for q in targets]
    return _cuts(points, targets)


def _cuts(points: Sequence[XY], targets: Sequence[XY]) -> list[tuple[int, float, XY]]:
    """:func:`cuts_at` in one numpy pass (a polyline of two points or more)."""
    pts = np.asarray(points, dtype=np.float64)
    tg = np.asarray(targets, dtype=np.float64)
    a, ab = pts[:-1], np.diff(pts, axis=0)
    den = np.maximum((ab * ab).sum(axis=1), 1e-24)
    # (segments, targets): where on each segment each target's foot is, and how far.
    t = np.clip(
        ((tg[None, :, 0] - a[:, None, 0]) * ab[:, None, 0] + (tg[None, :, 1] - a[:, None, 1]) * ab[:, None, 1])
        / den[:, None],
        0.0,
        1.0,
    )
    fx, fy = a[:, None, 0] + ab[:, None, 0] * t, a[:, None, 1] + ab[:, None, 1] * t
    j = np.argmin(np.hypot(fx - tg[None, :, 0], fy - tg[None, :, 1]), axis=0)  # the first of equally near
    seg = np.hypot(ab[:, 0], ab[:, 1])
    before = np.concatenate([[0.0], np.cumsum(seg)])
    k = np.arange(len(tg))
    tj = t[j, k]
    return [
        (int(i), float(before[i] + s * seg[i]), (float(x), float(y)))
        for i, s, x, y in zip(j.tolist(), tj.tolist(), fx[j, k].tolist(), fy[j, k].tolist(), strict=True)
    ]


def _nearest_there_and_back(here: XY, back: XY, paths: Sequence[Sequence[XY]]) -> int:
    """Of a cell's paths, the one with the least straight way from ``here`` to its start and
    from its end to ``back``."""
    ways = [math.dist(here, p[0]) + math.dist(p[-1], back) for p in paths]
    return ways.index(min(ways))


Order = list[tuple[int, int]]
"""Cells with the index of their path: ``(c, k)`` drives ``paths[c][k]``."""
Inner = dict[int, tuple[XY, Order]]
"""Cell -> (a point, the cells to visit from where the cell's path comes nearest to it, back to there)."""


Leg = tuple[Sequence[float], Sequence[float]]


def _shorter(rm: RoadMap, old: Sequence[Leg], new: Sequence[Leg]) -> bool:
    """Whether the legs ``new`` are shorter in all than the legs ``old``, by the road map's routes."""
    legs = [((float(a[0]), float(a[1])), (float(b[0]), float(b[1]))) for a, b in [*old, *new]]
    got = [r.length_m for r in rm.routes(legs)]
    return sum(got[len(old) :]) < sum(got[: len(old)]) - 1e-6


def _best(gain: npt.NDArray[np.float64], k: int = 3) -> list[int]:
    """The flat indices of the ``k`` largest gains over 1e-6, largest first, equal ones in order:
    what a stable argsort of ``-gain`` starts with, without sorting all of them."""
    flat = gain.ravel()
    good = np.flatnonzero(flat > 1e-6)
    if len(good) > k:
        kth = np.partition(flat[good], len(good) - k)[len(good) - k]
        good = good[flat[good] >= kth]
    best: list[int] = good[np.argsort(-flat[good], kind="stable")][:k].tolist()
    return best


def untangle(
    rm: RoadMap,
    here: XY,
    order: Order,
    paths: Mapping[int, Sequence[Sequence[XY]]],
    reverse: Mapping[int, Sequence[int | None]],
    long_m: float,
    back: XY | None = None,
    *,
    moves: int = 64,
    window: int = 40,
) -> Order:
    """Shorten the long legs of ``order`` (from ``here``, and back there to ``back`` if given).

    Nearest-entry-first leaves a few long jumps: the end of a hall's last band back to the band
    it skipped, say. For each leg longer than ``long_m``, longest first, two kinds of move:

    - *2-opt*: the cells from that leg on up to some later one are driven backwards, each by its
      reversed path (``reverse[c][k]``, the index of the reversed path; None: the cell has none, so
      no such stretch may hold it), which changes the leg into the stretch and the one out of it;
    - *swap*: the stretch just before the leg and the one just after it change places (each up to
      ``window`` cells), which changes three legs.

    Candidates are ranked by straight lines (the best three of each kind are tried), and a move is
    made only where the road map's routes of the legs it changes are shorter. At most ``moves``
    moves; a leg no move shortens is not tried again.
    """
    order = list(order)
    n = len(order)
    if n < 2:
        return order
    ent = np.array([paths[c][k][0] for c, k in order], dtype=np.float64)
    ext = np.array([paths[c][k][-1] for c, k in order], dtype=np.float64)
    can = np.array([reverse[c][k] is not None for c, k in order])
    start = np.asarray(here, dtype=np.float64)[None, :]
    end = np.asarray(back, dtype=np.float64)[None, :] if back is not None else np.empty((0, 2))
    tried: set[tuple[int, int]] = set()  # legs (from cell, to cell; -1: here or back) no move shortens

    for _ in range(moves):
        entries = np.concatenate([ent, end])  # legs i = 0 .. n (- 1): into cell i, the last one back
        prev = np.concatenate([start, ext if back is not None else ext[:-1]])
        leg = np.hypot(*(entries - prev).T)
        moved = False
        long = np.flatnonzero(leg > long_m)  # longest first, as a stable sort of all of them would give
        for i in long[np.argsort(-leg[long], kind="stable")].tolist():
            key = (order[i - 1][0] if i else -1, order[i][0] if i < n else -1)
            if key in tried or i >= n:
                continue
            # 2-opt: cells i .. j - 1 backwards (j = i + 1 .. n)
            j = np.arange(i + 1, n + 1)
            into = np.hypot(*(prev[i] - ext[j - 1]).T)
            after = np.hypot(*(entries[i] - entries[i + 1 :]).T)
            out_old, out_new = leg[i + 1 :], after
            if back is None:
                out_old, out_new = np.append(out_old, 0.0), np.append(out_new, 0.0)
            gain = np.where(np.cumprod(can[i:]).astype(bool), leg[i] + out_old - into - out_new, -np.inf)
            for t in _best(gain):
                jj = i + 1 + t
                old = [(prev[i], entries[i])] + ([(ext[jj - 1], entries[jj])] if jj < len(entries) else [])
                new = [(prev[i], ext[jj - 1])] + ([(entries[i], entries[jj])] if jj < len(entries) else [])
                if _shorter(rm, old, new):
                    # can[] holds for every cell of the stretch: its reversed path is not None
                    order[i:jj] = [(c, reverse[c][k]) for c, k in reversed(order[i:jj])]  # type: ignore[misc]
                    ent[i:jj], ext[i:jj] = ext[i:jj][::-1].copy(), ent[i:jj][::-1].copy()
                    can[i:jj] = can[i:jj][::-1]
                    moved = True
                    break
            if moved:
                break
            # swap: cells s .. i - 1 and i .. e - 1 change places
            lo, hi = max(0, i - window), min(n, i + window)
            if i > 0:
                ss = np.arange(lo, i)
                ee = np.arange(i + 1, hi + 1)
                nxt = ee < len(entries)
                e_in = np.where(nxt, ee, 0)
                old_legs = leg[ss][:, None] + leg[i] + np.where(nxt, leg[e_in], 0.0)[None, :]
                new_legs = (
                    np.hypot(*(prev[ss] - entries[i]).T)[:, None]
                    + np.hypot(*(ext[ee - 1][None, :, :] - entries[ss][:, None, :]).transpose(2, 0, 1))
                    + np.where(nxt, np.hypot(*(ext[i - 1] - entries[e_in]).T), 0.0)[None, :]
                )
                gain2 = old_legs - new_legs
                for flat in _best(gain2):
                    a_s, b_e = divmod(flat, gain2.shape[1])
                    s0, e0 = lo + a_s, i + 1 + b_e
                    old = [(prev[s0], entries[s0]), (ext[i - 1], entries[i])] + (
                        [(ext[e0 - 1], entries[e0])] if e0 < len(entries) else []
                    )
                    new = [(prev[s0], entries[i]), (ext[e0 - 1], entries[s0])] + (
                        [(ext[i - 1], entries[e0])] if e0 < len(entries) else []
                    )
                    if _shorter(rm, old, new):
                        order[s0:e0] = order[i:e0] + order[s0:i]
                        for arr in (ent, ext, can):
                            arr[s0:e0] = np.concatenate([arr[i:e0], arr[s0:i]])
                        moved = True
                        break
            if moved:
                break
            tried.add(key)
        if not moved:
            break
    return order


def splice_left_behind(
    rm: RoadMap,
    here: XY,
    order: Order,
    paths: Mapping[int, Sequence[Sequence[XY]]],
    long_m: float,
    *,
    tries: int = 8,
    legs_per_try: int = 16,
) -> tuple[Order, Inner]:
    """Take the stretches that an order leaves behind and comes back for into the path of an
    earlier cell that passes them.

    A leg longer than ``long_m`` into cell ``i`` (the hall at the far end of a corridor, left
    behind when the corridor's path came back the other way) starts a stretch: up to a later such
    leg, or to the end of the order, whichever gains most by straight lines. The stretch goes into
    the path of the earlier cell that comes nearest to its first entry, at that point, there and
    back (an :data:`Inner`, as a wing's corridor takes the wing), where the road map's routes of
    the legs that changes are shorter. Each cell takes one stretch at most, and a stretch may hold
    a cell that took one. Up to ``tries`` stretches, looked for among the ``legs_per_try``
    longest legs each time."""
    order = list(order)
    inner: Inner = {}
    for _ in range(tries):
        n = len(order)
        ent = [paths[c][k][0] for c, k in order]
        ext = [paths[c][k][-1] for c, k in order]
        prev = [here] + ext[:-1]  # one more than the entries when the order is empty
        leg = [math.dist(a, b) for a, b in zip(prev, ent, strict=False)]
        long_legs = [i for i in sorted(range(1, n), key=lambda i: -leg[i]) if leg[i] > long_m][:legs_per_try]
        if not long_legs:
            break
        # every segment of every cell's path, with the index of its cell in the order (a path of
        # one point: one segment of no length)
        segs = [
            (t, p, q)
            for t, (c, k) in enumerate(order)
            if c not in inner
            for p, q in zip(paths[c][k], list(paths[c][k][1:]) or [paths[c][k][0]], strict=False)
        ]
        owner = np.array([t for t, _, _ in segs])
        a0 = np.array([p for _, p, _ in segs], dtype=np.float64).reshape(-1, 2)
        ab = np.array([q for _, _, q in segs], dtype=np.float64).reshape(-1, 2) - a0
        den = np.maximum((ab * ab).sum(axis=1), 1e-24)
        done = False
        for i in long_legs:
            mask = owner < i
            if not mask.any():
                continue
            e = np.asarray(ent[i])
            tt = np.clip(((e - a0) * ab).sum(axis=1) / den, 0.0, 1.0)
            foot = a0 + ab * tt[:, None]
            d = np.where(mask, np.hypot(*(foot - e).T), np.inf)
            s0 = int(np.argmin(d))  # the first of equally near: the earliest cell, its first segment
            host = int(owner[s0])
            q = (float(foot[s0, 0]), float(foot[s0, 1]))
            ends = [t for t in range(i + 1, n) if leg[t] > long_m] + [n]

            gain = {end: _splice_gain(i, end, q, leg, prev, ent, ext) for end in ends}
            j = max(ends, key=gain.__getitem__)
            if gain[j] <= 1e-6:
                continue
            old = [(prev[i], ent[i])] + ([(ext[j - 1], ent[j])] if j < n else [])
            new = [(q, ent[i]), (ext[j - 1], q)] + ([(prev[i], ent[j])] if j < n else [])
            if _shorter(rm, old, new):
                inner[order[host][0]] = (ent[i], order[i:j])
                order = order[:i] + order[j:]
                done = True
                break
        if not done:
            break
    return order, inner


def _splice_gain(
    i: int, j: int, q: XY, leg: Sequence[float], prev: Sequence[XY], ent: Sequence[XY], ext: Sequence[XY]
) -> float:
    """What :func:`splice_left_behind` gains by straight lines when the stretch of entries ``i``
    to ``j`` (exclusive; ``len(leg)``: to the end) goes into a path at ``q``."""
    n = len(leg)
    old = leg[i] + (leg[j] if j < n else 0.0)
    return old - math.dist(q, ent[i]) - math.dist(ext[j - 1], q) - (math.dist(prev[i], ent[j]) if j < n else 0.0)


def _extend(piece: list[XY], points: Sequence[XY]) -> None:
    for p in points:
        if p != piece[-1]:
            piece.append(p)


def spliced_tour(
    rm: RoadMap,
    start: XY,
    pockets: Pockets,
    paths: Mapping[int, Sequence[Sequence[XY]]],
    offered: Mapping[int, Sequence[int]],
    *,
    long_m: float = math.inf,
) -> list[Visit]:
    """The tour of the cells of ``pockets`` from ``start`` (in its start cell): see the module's
    docstring. ``paths[c][k]`` is the polyline of variant ``offered[c][k]`` of cell ``c``'s
    coverage path.

    A block of one cell (a room, a dead-end corridor) is left where it was entered, so of its
    variants the one with the least straight way from there to its start and from its end back is
    taken. A larger block (a wing) is left where it was entered too, so of three orders the one
    with the least transit there and back is taken: its cells in nearest-entry order; its root
    (the cell at its door: the corridor into the wing, say) last; or its root with the other cells
    in between, where the root's path comes nearest to the first of them (the corridor swept on
    the way in and on the way out). The top block needs no way back: nearest-entry order.

    ``long_m``: the orders of the top block and of the wings are then :func:`untangle` d, every
    leg longer than that a candidate for a move, and what the top block's order leaves behind
    over legs twice as long is spliced into an earlier cell's path (:func:`splice_left_behind`).
    """
    out: list[Visit] = []

    def greedy(here: XY, cells: Sequence[int], limit: int | None = None) -> Order:
        # A block is bounded by bridges: the shortest way between two of its cells stays inside.
        return greedy_order(
            rm,
            here,
            {c: [p[0] for p in paths[c]] for c in cells},
            {c: [p[-1] for p in paths[c]] for c in cells},
            within=set(pockets.members[pockets.block_of[cells[0]]]),
            limit=limit,
        )

    def legs(here: XY, order: Order, inner: Inner, back: XY) -> list[tuple[XY, XY]]:
        """The transits of ``order`` from ``here`` and back, as (from, to) pairs."""
        out, at = [], here
        for c, k in order:
            pts = paths[c][k]
            out.append((at, pts[0]))
            if c in inner:
                target, sub = inner[c]
                q = cut_at(pts, target)[2]
                out += legs(q, sub, {}, q)
            at = pts[-1]
        out.append((at, back))
        return out

    def wing_order(root: int, here: XY) -> tuple[Order, Inner]:
        cs = pockets.members[root]
        rest = [c for c in cs if c != root]
        nearest = greedy(here, cs)
        last = greedy(here, rest)
        c, k = last[-1]
        last.append((root, _nearest_there_and_back(paths[c][k][-1], here, paths[root])))
        k_root = _nearest_there_and_back(here, here, paths[root])
        first = last[0]
        target = paths[first[0]][first[1]][0]
        q = cut_at(paths[root][k_root], target)[2]
        # From there the same first cell as from the door means the same order after it.
        inside = last[:-1] if greedy(q, rest, limit=1) == last[:1] else greedy(q, rest)
        if long_m < math.inf:
            nearest = untangle(rm, here, nearest, paths, reverse, long_m, back=here)
            last = untangle(rm, here, last, paths, reverse, long_m, back=here)
            inside = untangle(rm, q, inside, paths, reverse, long_m, back=q)
        candidates: list[tuple[Order, Inner]] = [
            (nearest, {}),
            (last, {}),
            ([(root, k_root)], {root: (target, inside)}),
        ]
        ways = [legs(here, o, inner, here) for o, inner in candidates]
        routes = iter(rm.routes([leg for w in ways for leg in w]))  # all three in one batch
        costs = [sum(next(routes).length_m for _ in w) for w in ways]
        return candidates[costs.index(min(costs))]

    def cells_tour(order: Order, inner: Inner) -> Iterator[tuple[int, XY]]:
        """Appends the visits of ``order`` to ``out``; yields (child block, where its tour starts)
        where a pocket's tour goes in, and goes on once it is done."""
        for c, k in order:
            pts = [(float(x), float(y)) for x, y in paths[c][k]]
            v = offered[c][k]
            cuts: list[tuple[float, int, XY, int, Order]] = []
            children = pockets.children.get(c, ())
            doors = [pockets.door(ch).midpoint for ch in children]
            for child, (i, along, q) in zip(children, cuts_at(pts, doors), strict=True):
                cuts.append((along, i, q, child, []))
            if c in inner:
                target, sub = inner[c]
                i, along, q = cut_at(pts, target)
                cuts.append((along, i, q, -1, sub))
            cuts.sort(key=lambda x: x[:2])
            piece: list[XY] = [pts[0]]
            seg, visits = 0, 0
            for _, i, q, child, sub in cuts:
                _extend(piece, pts[seg + 1 : i + 1] + [q])
                seg = i
                if len(piece) > 1:  # a cut at the very start leaves nothing before it
                    out.append(Visit(c, v, tuple(piece)))
                    visits += 1
                if child >= 0:
                    yield child, q
                else:
                    yield from cells_tour(sub, inner)  # a stretch may hold a cell with a stretch of its own
                piece = [q]
            _extend(piece, pts[seg + 1 :])
            if len(piece) > 1 or not visits:  # a one-point path is still a visit
                out.append(Visit(c, v, tuple(piece)))

    def reversed_index(c: int, k: int) -> int | None:
        v = offered[c][k]
        if paths[c][k][0] == paths[c][k][-1]:
            return k  # closed: the same legs either way
        back = v ^ 2 if v < 4 else -1
        return offered[c].index(back) if back in offered[c] else None

    reverse = {c: [reversed_index(c, k) for k in range(len(paths[c]))] for c in paths}

    def block_tour(root: int, here: XY) -> Iterator[tuple[int, XY]]:
        if root == pockets.start_cell:
            order = greedy(here, pockets.members[root])
            inner: Inner = {}
            if long_m < math.inf:
                order = untangle(rm, here, order, paths, reverse, long_m)
                order, inner = splice_left_behind(rm, here, order, paths, 2 * long_m)
            return cells_tour(order, inner)
        if len(pockets.members[root]) == 1:
            return cells_tour([(root, _nearest_there_and_back(here, here, paths[root]))], {})
        return cells_tour(*wing_order(root, here))

    # Depth first over the blocks with a stack of its own: pockets nest as deep as the map makes
    # them (a chain of rooms, each behind the last), deeper than Python's recursion limit.
    stack = [block_tour(pockets.start_cell, start)]
    while stack:
        step = next(stack[-1], None)
        if step is None:
            stack.pop()
        else:
            stack.append(block_tour(*step))
    return out


# --------------------------------------------------------------------------- visiting orders


def dfs_order(decomposition: Decomposition, start_cell: int) -> list[int]:
    """The seed's order: depth first from ``start_cell``, children in cell-id order."""
    order = [start_cell]
    seen = {start_cell}
    stack = [iter(sorted({n for n, _ in decomposition.neighbours(start_cell)}))]
    while stack:
        nxt = next(stack[-1], None)
        if nxt is None:
            stack.pop()
            continue
        if nxt in seen:
            continue
        seen.add(nxt)
        order.append(nxt)
        stack.append(iter(sorted({n for n, _ in decomposition.neighbours(nxt)})))
    return order


def greedy_order(
    rm: RoadMap,
    start: XY,
    entries: Mapping[int, Sequence[XY]],
    exits: Mapping[int, Sequence[XY]],
    *,
    pocket_cells: int = 8,
    within: Collection[int] | None = None,
    limit: int | None = None,
) -> list[tuple[int, int]]:
    """Nearest-entry-first order over the cells of ``entries``, as ``(cell, variant)`` pairs,
    that leaves no pocket behind.

    ``entries[c][v]`` and ``exits[c][v]`` are where variant ``v`` of cell ``c``'s coverage path
    starts and ends; the nearest entry is the road map's (:class:`planners.roadmap.EntrySearch`).

    A *pocket* is a group of at most ``pocket_cells`` cells still to visit, next to the cell
    just covered, that no other cell still to visit touches: a room behind its door, say.
    Leaving it for later means coming back for it, so while there are pockets next to the
    robot, the nearest entry is looked for among them only; when the pockets are all that is
    left, the largest of them waits until the others are done. Plain nearest-entry-first jumps
    back to forgotten rooms, a long way each.

    ``within``: the cells the searches may pass through besides the one they start in (default:
    all; the cells of ``entries`` are added). The cells of a block between bridges, say: a
    shortest way between two of them never leaves it, and the rooms hanging off it need not be
    searched (nor the points of their doors). ``limit``: stop after that many cells (the order's
    first cells; every step depends only on where the last one ended and what is left).
    """
    if pocket_cells < 0:
        raise ParameterError("pocket_cells", pocket_cells, "0 or more")
    search = EntrySearch(rm, entries, within=within)
    todo = search.todo
    dec = rm.decomposition
    nbrs = {c: sorted({n for n, _ in dec.neighbours(c)}) for c in todo}
    here = (float(start[0]), float(start[1]))
    cells_here = rm.cells_at(here) or [rm.locate(here, what="start")]

    def pocket(first: int) -> set[int] | None:
        """The cells still to visit connected to ``first`` through such cells, if few."""
        group, stack = {first}, [first]
        while stack:
            for z in nbrs[stack.pop()]:
                if z in todo and z not in group:
                    if len(group) == pocket_cells:
                        return None
                    group.add(z)
                    stack.append(z)
        return group

    out: list[tuple[int, int]] = []
    while todo and (limit is None or len(out) < limit):
        groups: list[set[int]] = []
        near = {n for c in cells_here for n, _ in dec.neighbours(c)} if pocket_cells else set()
        for n in sorted(near & todo):
            if not any(n in g for g in groups):
                group = pocket(n)
                if group is not None:
                    groups.append(group)
        if sum(map(len, groups)) == len(todo):
            # Nothing else is left: the largest pocket goes last, and nobody comes back from it.
            groups.remove(max(groups, key=len))
        c, v, _ = search.nearest(here, cells_here, set().union(*groups))
        out.append((c, v))
        search.visited(c)
        ex = exits[c][v]
        here, cells_here = (float(ex[0]), float(ex[1])), [c]
    return out
