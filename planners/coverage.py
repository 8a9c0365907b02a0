"""Boustrophedon coverage of one convex cell.

Sweep lines run parallel to one edge of the cell: by default the edge across which the cell is
narrowest (rotating calipers: for a convex polygon the narrowest direction is perpendicular to one
of its edges), so that the cell needs the fewest lines and turns; with a turn cost, the edge whose
path is shortest, each turn counted as that many metres (the planner's choice: rounding the number
of lines up per cell makes the narrowest direction often the longer one). The first line is that
edge, the last touches the opposite side; one line runs through every vertex of the cell and the
others are spread evenly between them, at most ``spacing`` apart. Consecutive lines are joined
along the boundary, through its vertices, on the side where the previous line ended.

A cell entered and left through one door (a room) can also be swept by a closed path that starts
and ends at that door (:meth:`_Sweep.loop`): one side is the way back, the lines stop half a
spacing short of it.

What is swept, with ``spacing`` at most twice the robot radius ``r``: every point of the cell is
within ``spacing / 2`` of the path (a line through each vertex keeps the cell's sides straight
between neighbouring lines). The strip between the cell and its walls is swept along the first and
last lines and along every other stretch of the sides; at the ends of lines that stop at a wall,
one pocket of ``(2 - pi / 2) r**2`` (0.07 m2 at r = 0.4 m) stays between every second pair of line
ends: a small share of the floor, which walking those stretches too (there and back along the
wall) would buy with much more path.

Turning points come out in up/down order directly; repeated and collinear points are dropped in one
linear pass (the seed sorted and then de-duplicated in quadratic time).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Collection, Container, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from planners import _native
from planners.cells import Decomposition, Edge
from planners.errors import ParameterError, nonnegative_number, positive_number
from planners.geometry import (
    XY,
    Points,
    along,
    clean_path,
    clean_xy,
    nearest_on_points,
    nearest_on_polyline,
    norm,
    on_line,
    path_length,
    polyline_length,
)

__all__ = [
    "CoveragePath",
    "CellCoverage",
    "cell_coverage",
    "rectangle_coverage",
    "rectangle_directions",
    "is_rectangle",
    "boustrophedon",
    "sweep_direction",
    "monotone_coverage",
    "monotone_base",
    "is_monotone",
    "open_direction",
    "share_lines",
    "Lines",
]


@dataclass(frozen=True)
class CoveragePath:
    """The coverage path of one cell."""

    cell: int
    points: tuple[XY, ...]
    length_m: float
    lines: int
    """Number of sweep lines."""
    direction: XY
    """Unit vector along the sweep lines."""

    @property
    def start(self) -> XY:
        return self.points[0]

    @property
    def end(self) -> XY:
        return self.points[-1]


def sweep_direction(ring: Points) -> tuple[int, float]:
    """The edge index whose direction gives the narrowest width, and that width (metres)."""
    v = np.asarray(ring, dtype=np.float64)
    e = np.roll(v, -1, axis=0) - v
    ln = np.hypot(e[:, 0], e[:, 1])
    ok = ln > 1e-12
    safe = np.where(ok, ln, 1.0)
    nx, ny = -e[:, 1] / safe, e[:, 0] / safe  # left normal: into a CCW polygon
    depth = (v[None, :, 0] - v[:, None, 0]) * nx[:, None] + (v[None, :, 1] - v[:, None, 1]) * ny[:, None]
    width = np.where(ok, depth.max(axis=1), np.inf)
    # Ties (a rectangle has two pairs): prefer the longer edge, then the lower index.
    i = int(np.lexsort((np.arange(len(v)), -ln, np.round(width, 9)))[0])
    return i, float(width[i])


def _chain(v: Points, depth: Points, idx: list[int]) -> tuple[Points, Points]:
    """Depths (strictly increasing) and points of one side chain of the polygon."""
    d = depth[idx]
    keep = np.ones(len(idx), bool)
    keep[1:] = d[1:] > d[:-1] + 1e-12  # a convex side rises monotonically; drop flat repeats
    return d[keep], v[np.asarray(idx)[keep]]


def _at(depths: Points, pts: Points, o: Points) -> Points:
    return np.column_stack([np.interp(o, depths, pts[:, 0]), np.interp(o, depths, pts[:, 1])])


def _even_lines(width: float, spacing_m: float) -> Points:
    """Depths of the fewest lines from 0 to ``width``, evenly spread, at most ``spacing_m`` apart."""
    return np.linspace(0.0, width, int(math.ceil(width / spacing_m - 1e-9)) + 1)


def _offsets(depth: Points, width: float, spacing_m: float) -> Points:
    """Depths of the sweep lines: through every vertex of the cell, and evenly between them so
    that no two neighbours are more than ``spacing_m`` apart.

    A line through each vertex keeps every side straight between two neighbouring lines, so no
    corner of the cell pokes out between them (a rectangle has lines only at 0 and its width plus
    the even ones between).
    """
    if width <= 1e-9:
        return np.array([0.0])
    inner = (depth > 1e-9) & (depth < width - 1e-9)
    if not inner.any():  # a rectangle, a triangle on its base: even lines only
        return _even_lines(width, spacing_m)
    marks = np.unique(np.clip(np.round(depth[inner], 9), 0.0, width))
    marks = marks[(marks > 1e-9) & (marks < width - 1e-9)]
    # A vertex within a hair of an even line would only add a needless line.
    stops = np.concatenate([[0.0], marks, [width]])
    out = [np.array([0.0])]
    for a, b in itertools.pairwise(stops):
        n = int(math.ceil((b - a) / spacing_m - 1e-9))
        out.append(np.linspace(a, b, n + 1)[1:])
    return np.concatenate(out)


def is_rectangle(v: Points | Sequence[XY]) -> bool:
    """Whether the ring has four corners at right angles (to 1e-6 of its sides: the corners of a
    building at an angle, where two cuts or walls meet, are rounded to 1e-7 m by the noding)."""
    if len(v) != 4:
        return False
    p = [(float(x), float(y)) for x, y in v]
    e = [(p[(i + 1) % 4][0] - p[i][0], p[(i + 1) % 4][1] - p[i][1]) for i in range(4)]
    ln = [math.hypot(x, y) for x, y in e]
    return all(
        ln[i] > 1e-9
        and abs(e[i][0] * e[(i + 1) % 4][0] + e[i][1] * e[(i + 1) % 4][1]) <= 1e-6 * ln[i] * ln[(i + 1) % 4]
        for i in range(4)
    )


_Costs = tuple[Points, npt.NDArray[np.int64], Points]
"""Per edge of a ring: the paths' length, the line count, the shorter end line (:func:`_direction_costs_of`)."""

_COSTS: dict[tuple[bytes, float], _Costs] = {}
""":func:`_direction_costs` of the last rings asked for: the sweep regions ask for a cell's
direction, and its coverage then for the same costs."""


def _direction_costs(v: Points, spacing_m: float) -> _Costs:
    key = (np.ascontiguousarray(v, dtype=np.float64).tobytes(), float(spacing_m))
    got = _COSTS.get(key)
    if got is None:
        if len(_COSTS) >= 4096:
            _COSTS.clear()
        got = _COSTS[key] = _direction_costs_of(v, spacing_m)
    return got


def _direction_costs_of(v: Points, spacing_m: float) -> _Costs:
    """Per edge of a convex ring taken as the sweep lines' direction: the mean length of the two
    open paths (line 0 run forward or back: their joins take turns on the two sides), the number
    of lines, and the shorter of the first and the last line (inf, 0, 0 for an edge parallel to
    an earlier one, which gives the same lines and paths, or for an edge of no length).

    The same numbers as building each :class:`_Sweep` and its path, but computed per edge without
    the path: each line's length is the chord of the cell at its depth, each join the arc of one
    side between two depths.
    """
    n = len(v)
    e = np.roll(v, -1, axis=0) - v
    ln = np.hypot(e[:, 0], e[:, 1])
    lengths, lines, ends = np.full(n, np.inf), np.zeros(n, np.int64), np.zeros(n)
    arc_e = np.concatenate([[0.0], np.cumsum(np.concatenate([ln, ln]))])  # arc along the ring, twice round
    # Parallel edges (a rectangle's opposite sides) give the same lines from the other side: one each.
    ang = np.round(np.mod(np.arctan2(e[:, 1], e[:, 0]), np.pi), 9)
    ang[ang >= np.round(np.pi, 9)] = 0.0
    _, first = np.unique(np.where(ln > 1e-9, ang, np.nan), return_index=True)
    for i in sorted(j for j in first.tolist() if ln[j] > 1e-9):
        u = e[i] / ln[i]
        depth = (v - v[i]) @ np.array([-u[1], u[0]])
        depth[i] = depth[(i + 1) % n] = 0.0
        t = v @ u
        r = (np.arange(n) + i + 1) % n  # ring order from the base edge's end back to its start
        dr = depth[r]
        top = float(dr.max())
        k = int(np.argmax(dr >= top - 1e-12))  # the plus side ends at the first top vertex
        k2 = int(np.argmax(dr[::-1] >= top - 1e-12))  # the minus side at the last one
        pi, mi = r[: k + 1], r[::-1][: k2 + 1]
        pa = arc_e[i + 1 : i + 2 + k] - arc_e[i + 1]  # arc along the plus side from the base edge's end
        ma = arc_e[n + i] - arc_e[n + i - np.arange(k2 + 1)]  # ... and along the minus side, backwards
        pd, md = depth[pi], depth[mi]
        keep_p = np.concatenate([[True], pd[1:] > pd[:-1] + 1e-12])
        keep_m = np.concatenate([[True], md[1:] > md[:-1] + 1e-12])
        offsets = _offsets(depth, top, spacing_m)
        pdk, mdk = pd[keep_p], md[keep_m]
        if len(pdk) > 1:
            t_hi, a_hi = np.interp(offsets, pdk, t[pi][keep_p]), np.interp(offsets, pdk, pa[keep_p])
        else:
            t_hi, a_hi = np.full(len(offsets), t[pi[0]]), np.zeros(len(offsets))
        if len(mdk) > 1:
            t_lo, a_lo = np.interp(offsets, mdk, t[mi][keep_m]), np.interp(offsets, mdk, ma[keep_m])
        else:
            t_lo, a_lo = np.full(len(offsets), t[mi[0]]), np.zeros(len(offsets))
        chord = t_hi - t_lo
        # Join j (after line j - 1) runs along the plus side after a forward line: every other
        # join on each side, the two paths (line 0 run forward or back) taking turns.
        dp, dm = np.diff(a_hi), np.diff(a_lo)
        joins = (dp.sum() + dm.sum()) / 2
        lengths[i] = chord.sum() + joins
        lines[i] = len(offsets)
        ends[i] = min(chord[0], chord[-1])
    return lengths, lines, ends


def _loop_cut(spacing: float, gap: float) -> float:
    """How far short of a loop's corridor two neighbouring lines ``gap`` apart may stop.

    The corridor (the way back, walked along the boundary there) sweeps a band of half a spacing
    ``h``. Where the boundary runs square to the lines, their ends, not joined on that side, still
    reach every point beyond the band when they stop ``h + sqrt(h**2 - (gap / 2)**2)`` short of
    the boundary: half a spacing for lines a whole spacing apart, up to a whole one for lines
    close together (the worst point is on the band's edge, halfway between the two ends).
    """
    h = spacing / 2
    half = gap / 2
    return h + math.sqrt((h - half) * (h + half)) if half < h - 1e-9 else h


def _side_chains(depth: Points, base: int, top: float) -> tuple[list[int], list[int]]:
    """The two side chains of a ring from its base edge up to the far side, as vertex indices:
    the +u side starts at the base edge's end and runs forward in ring order, the -u side starts
    at its start and runs back; each ends at its first vertex at ``top``."""
    n = len(depth)
    k = (base + 1) % n
    plus = [k]
    while depth[k] < top - 1e-12:
        k = (k + 1) % n
        plus.append(k)
    k = base
    minus = [k]
    while depth[k] < top - 1e-12:
        k = (k - 1) % n
        minus.append(k)
    return plus, minus


def _short_ends(near: Points, far: Points, u: Points, spacing: float) -> Points:
    """Where a loop's lines from ``near`` to ``far`` stop short of its corridor (see
    :meth:`_Sweep.loop`): half a spacing where the corridor between two neighbouring lines' near
    ends is not square to them, up to a whole one for closer lines (:func:`_loop_cut`); per line
    the lesser of its two."""
    d = far - near
    ln = np.hypot(d[:, 0], d[:, 1])
    step = np.diff(near, axis=0)
    along = np.hypot(step[:, 0], step[:, 1])
    square = np.abs(step @ u) <= 1e-9 * np.maximum(along, 1.0)
    pair = [_loop_cut(spacing, g) if sq else spacing / 2 for g, sq in zip(along.tolist(), square.tolist(), strict=True)]
    cut = np.minimum([pair[0], *pair], [*pair, pair[-1]])
    return near + d * (np.minimum(cut, ln) / np.where(ln > 1e-12, ln, 1.0))[:, None]


class _Sweep:
    """The sweep lines of one convex cell and the two side chains that join them."""

    def __init__(self, v: Points, spacing_m: float, base: int | None = None, extra: int = 0) -> None:
        """``base``: the edge the lines run parallel to (default: the narrowest direction's);
        ``extra``: lines more than the fewest, each splitting the widest stretch between two."""
        n = len(v)
        if base is None:
            i, width = sweep_direction(v)
        else:
            i = base
        u = v[(i + 1) % n] - v[i]
        u /= np.hypot(u[0], u[1])
        nrm = np.array([-u[1], u[0]])
        depth = (v - v[i]) @ nrm
        depth[i] = depth[(i + 1) % n] = 0.0
        if base is not None:
            width = float(depth.max())
        offsets = _offsets(depth, width, spacing_m)
        for _ in range(extra if len(offsets) > 1 else 0):
            stops = np.unique(
                np.concatenate([[0.0], np.round(depth[(depth > 1e-9) & (depth < width - 1e-9)], 9), [width]])
            )
            pieces = np.searchsorted(offsets, stops[1:] - 1e-9) - np.searchsorted(offsets, stops[:-1] - 1e-9)
            j = int(np.argmax((stops[1:] - stops[:-1]) / np.maximum(pieces, 1)))
            a, b, k = stops[j], stops[j + 1], int(pieces[j]) + 1
            offsets = np.sort(
                np.concatenate([offsets[(offsets < a - 1e-9) | (offsets > b - 1e-9)], np.linspace(a, b, k + 1)[:-1]])
            )
        self.spacing = spacing_m
        self.base = i
        self.u = u
        self.lines = lines = len(offsets)
        top = float(depth.max())
        plus, minus = _side_chains(depth, i, top)
        pd, pp = _chain(v, depth, plus)
        md, mp = _chain(v, depth, minus)
        self.hi = _at(pd, pp, offsets) if len(pd) > 1 else np.repeat(pp[:1], lines, axis=0)
        self.lo = _at(md, mp, offsets) if len(md) > 1 else np.repeat(mp[:1], lines, axis=0)
        # Vertices strictly between consecutive lines, per side: the joins along the boundary.
        self._chains = {
            True: (
                pp,
                np.searchsorted(pd, offsets + 1e-9, side="left"),
                np.searchsorted(pd, offsets - 1e-9, side="left"),
            ),
            False: (
                mp,
                np.searchsorted(md, offsets + 1e-9, side="left"),
                np.searchsorted(md, offsets - 1e-9, side="left"),
            ),
        }
        # Whether any vertex lies strictly between two lines (never, with a line through each
        # vertex, but for rounding): if none, the paths are built from the lines' ends alone.
        self.straight = all(not (cut[:-1] < hi[1:]).any() for _, cut, hi in self._chains.values())

    def between(self, plus_side: bool, a: int, b: int) -> Points:
        """The vertices of one side strictly between lines ``a`` and ``b = a +- 1``, from a to b."""
        pts, cut, cut_hi = self._chains[plus_side]
        j = min(a, b)
        run = pts[cut[j] : cut_hi[j + 1]]
        return run if b > a else run[::-1]

    def boustrophedon(self, first_forward: bool) -> Points:
        """The open path: line 0 from its -u end (``first_forward``) or its +u end, each join
        along the side just reached."""
        if self.straight:
            forward = np.ones(self.lines, bool)
            forward[1::2] = False
            if not first_forward:
                forward = ~forward
            ends = np.where(
                forward[:, None, None], np.stack([self.lo, self.hi], axis=1), np.stack([self.hi, self.lo], axis=1)
            )
            return clean_path(ends.reshape(-1, 2))
        out: list[Points] = []
        fwd = first_forward
        for j in range(self.lines):
            if j:
                out.append(self.between(not fwd, j - 1, j))  # the side the last line ended on
            out.append(np.stack([self.lo[j], self.hi[j]]) if fwd else np.stack([self.hi[j], self.lo[j]]))
            fwd = not fwd
        return clean_path(np.concatenate(out))

    def loop(self, plus_side: bool, reverse: bool, *, clean: bool = True) -> Points:
        """A closed path (first point = last point) over the same lines as the open path.

        One side of the cell is the way back (the *corridor*, walked from the last line to the
        first); every line between the first and the last stops short of it (:func:`_loop_cut`:
        half a spacing for lines a whole spacing apart, up to a whole one for closer lines), and
        the joins on that side run there. The loop is the open path plus about half the corridor's
        length: the lines' ends are half a spacing shorter, the corridor is walked once more. (Lines
        a whole spacing short would make the loop as long as the open path, a Hamiltonian cycle of a
        grid with an even side, but leave a pocket of the cell unswept between every other pair of
        line ends and the corridor; reaching into each costs as much as the half spacing.) With an
        odd number of lines the first one is run there and back. ``reverse`` takes the lines from
        the far side. ``clean=False``: the same polyline with its repeated and collinear points
        (the same length and shape, for comparing loops before one is kept).
        """
        n = self.lines
        near, far = (self.hi, self.lo) if plus_side else (self.lo, self.hi)
        idx = list(range(n))[::-1] if reverse else list(range(n))
        if n < 2:
            k = idx[0]
            return np.stack([near[k], far[k], near[k]])
        short = _short_ends(near, far, self.u, self.spacing)
        if self.straight:
            raw = np.concatenate([near, far, short])[self._loop_order(n, idx)]
            return _closed(raw) if clean else raw
        out: list[Points] = []
        # The corridor, from the last line's end back to the first line's.
        for p in range(n - 1, 0, -1):
            out.append(near[idx[p]][None, :])
            out.append(self.between(plus_side, idx[p], idx[p - 1]))
        out.append(self._line(idx[0], plus_side, True))
        on_far = True
        if n % 2:
            out.append(short[idx[0]][None, :])
            on_far = False
        for p in range(1, n):
            k, last = idx[p], p == n - 1
            if on_far:
                out.append(self.between(not plus_side, idx[p - 1], k))
                out.append(self._line(k, plus_side, False) if last else np.stack([far[k], short[k]]))
            else:
                out.append(np.stack([short[k], far[k]]))
            on_far = not on_far
        raw = np.concatenate(out)
        return _closed(raw) if clean else raw

    def _line(self, j: int, plus_side: bool, outward: bool) -> Points:
        """Line ``j`` from its near end to its far end (``outward``) or back; near is the
        ``plus_side`` end."""
        line = np.stack([self.hi[j], self.lo[j]] if plus_side else [self.lo[j], self.hi[j]])
        return line if outward else line[::-1]

    @staticmethod
    def _loop_order(n: int, idx: list[int]) -> list[int]:
        """:meth:`loop` without vertices between the lines, as indices into near + far + short."""
        order = [idx[p] for p in range(n - 1, -1, -1)] + [n + idx[0]]
        on_far = True
        if n % 2:
            order.append(2 * n + idx[0])
            on_far = False
        for p in range(1, n):
            k = idx[p]
            if on_far:
                order += [n + k, k if p == n - 1 else 2 * n + k]
            else:
                order += [2 * n + k, n + k]
            on_far = not on_far
        return order


class _MonotoneSweep(_Sweep):
    """The sweep lines of a polygon that every line parallel to ``u`` meets in one piece (a
    *monotone* region: a convex cell and the thin cells along its walls, see
    :mod:`planners.regions`), and the two side chains that join them.

    Unlike :class:`_Sweep` the sides need not be convex: a side may step out and back (a run
    parallel to the lines). The lines are spread evenly, not through every vertex: a join walks
    the side's vertices between its two lines, so no corner pokes out. A line at the depth of a
    step ends at the step's inner vertex.
    """

    def __init__(
        self, v: Points, spacing_m: float, base: int, hug: tuple[float, float] = (0.0, 0.0), u: XY | None = None
    ) -> None:
        """``hug``: how deep above the first line and below the last one the side chains still
        belong to them: those lines walk the boundary there (the thin cells along the walls the
        lines run along), so that no step of it is left unswept. ``u``: the lines' direction,
        given where the base edge has no length (the lines start at a corner)."""
        n = len(v)
        if u is None:  # along the base edge
            e = v[(base + 1) % n] - v[base]
            uv = e / np.hypot(e[0], e[1])
        else:  # a base of no length: a corner
            uv = np.asarray(u, dtype=np.float64)
        nrm = np.array([-uv[1], uv[0]])
        depth = (v - v[base]) @ nrm
        depth[base] = depth[(base + 1) % n] = 0.0
        width = float(depth.max())
        offsets = _even_lines(width, spacing_m) if width > 1e-9 else np.array([0.0])
        self.spacing = spacing_m
        self.base = base
        self.u = uv
        self.lines = len(offsets)
        top = width
        plus, minus = _side_chains(depth, base, top)
        self.hi, ph = self._ends(v[plus], depth[plus], offsets, -1.0)
        self.lo, pl = self._ends(v[minus], depth[minus], offsets, 1.0)
        self.bodies: dict[int, Points] = {}
        last = self.lines - 1
        if last >= 1 and hug[0] + hug[1] < width - 1e-9:
            dp, dm = depth[plus], depth[minus]
            ep = int(np.searchsorted(dp, hug[0] + 1e-9, "right")) - 1  # last vertex within the first line's reach
            em = int(np.searchsorted(dm, hug[0] + 1e-9, "right")) - 1
            fp = int(np.searchsorted(dp, top - hug[1] - 1e-9, "left"))  # first within the last line's
            fm = int(np.searchsorted(dm, top - hug[1] - 1e-9, "left"))
            if ep > 0 or em > 0:
                self.bodies[0] = np.concatenate([v[minus][: em + 1][::-1], v[plus][: ep + 1]])
                self.lo[0], self.hi[0] = v[minus][em], v[plus][ep]
                ph[0], pl[0] = (ep + 1, ep - 1), (em + 1, em - 1)
            if fp < len(plus) - 1 or fm < len(minus) - 1:
                self.bodies[last] = np.concatenate([v[minus][fm:], v[plus][fp:][::-1]])
                self.lo[last], self.hi[last] = v[minus][fm], v[plus][fp]
                ph[last], pl[last] = (fp + 1, fp - 1), (fm + 1, fm - 1)
        self._walk = {True: (v[plus], ph), False: (v[minus], pl)}
        self._chains = {}
        self.straight = False

    def boustrophedon(self, first_forward: bool) -> Points:
        out: list[Points] = []
        fwd = first_forward
        for j in range(self.lines):
            if j:
                out.append(self.between(not fwd, j - 1, j))
            body = self.bodies.get(j)
            if body is None:
                body = np.stack([self.lo[j], self.hi[j]])
            out.append(body if fwd else body[::-1])
            fwd = not fwd
        return clean_path(np.concatenate(out))

    def _line(self, j: int, plus_side: bool, outward: bool) -> Points:
        """:meth:`_Sweep._line`; the first and last lines walk the boundary as the open paths'
        do (:attr:`bodies`)."""
        body = self.bodies.get(j)
        if body is None:
            return super()._line(j, plus_side, outward)
        if plus_side:
            body = body[::-1]
        return body if outward else body[::-1]

    def _ends(self, pts: Points, d: Points, offsets: Points, inner: float) -> tuple[Points, list[tuple[int, int]]]:
        """Each line's end on a chain, and the chain vertices just after and just before it.
        ``inner``: +1 where the inner vertex is the one furthest along ``u`` (the -u side), -1
        where it is the one least along."""
        proj = pts @ self.u
        ends = np.empty((len(offsets), 2))
        at: list[tuple[int, int]] = []
        for j, t in enumerate(offsets.tolist()):
            lo = int(np.searchsorted(d, t - 1e-9, "left"))
            hi = int(np.searchsorted(d, t + 1e-9, "right"))
            if hi > lo:  # vertices at this depth: the step's inner one
                k = lo + int(np.argmax(proj[lo:hi] * inner))
                ends[j] = pts[k]
                at.append((k + 1, k - 1))
            else:
                k = min(max(lo, 1), len(pts) - 1)
                a, b = pts[k - 1], pts[k]
                f = (t - d[k - 1]) / (d[k] - d[k - 1])
                ends[j] = a + (b - a) * f
                at.append((k, k - 1))
        return ends, at

    def between(self, plus_side: bool, a: int, b: int) -> Points:
        pts, at = self._walk[plus_side]
        if b > a:
            return pts[at[a][0] : at[b][1] + 1]
        return pts[at[b][0] : at[a][1] + 1][::-1]


def open_direction(ring: Sequence[XY] | Points, spacing_m: float, turn_cost_m: float) -> XY:
    """The direction of the lines of a convex cell's open paths, as :func:`cell_coverage` with
    ``turn_cost_m`` chooses it (without the paths)."""
    if is_rectangle(ring):
        return rectangle_directions(ring, spacing_m, turn_cost_m)[0]
    v = _corners(np.asarray(ring, dtype=np.float64).reshape(-1, 2))
    length, lines, _ = _direction_costs(v, spacing_m)
    i = int(np.argmin(length + turn_cost_m * (lines - 1)))
    e = v[(i + 1) % len(v)] - v[i]
    n = float(np.hypot(e[0], e[1]))
    return (float(e[0] / n), float(e[1] / n))


def monotone_base(v: Points, u: XY) -> int | None:
    """The edge of the ring ``v`` that monotone lines parallel to ``u`` start from (an edge along
    ``u`` at the least depth), or None when some line parallel to ``u`` would meet the polygon in
    more than one piece."""
    ux, uy = float(u[0]), float(u[1])
    depth = v[:, 1] * ux - v[:, 0] * uy  # along the left normal of u
    e = np.roll(v, -1, axis=0) - v
    ln = np.hypot(e[:, 0], e[:, 1])
    along = (np.abs(e[:, 0] * uy - e[:, 1] * ux) <= 1e-9 * np.maximum(ln, 1.0)) & (e[:, 0] * ux + e[:, 1] * uy > 0)
    low = float(depth.min())
    cand = np.nonzero(along & (np.abs(depth - low) <= 1e-9))[0]
    if len(cand) != 1:
        return None
    i = int(cand[0])
    return i if _unimodal(np.roll(depth, -(i + 1))) else None  # from the base edge's end round to its start


def is_monotone(v: Points, u: XY) -> bool:
    """Whether every line parallel to ``u`` meets the polygon of the counter-clockwise ring ``v``
    in one piece (its lines may start at an edge or at a corner)."""
    if monotone_base(v, u) is not None:
        return True
    d = v[:, 1] * u[0] - v[:, 0] * u[1]
    low = np.nonzero(d <= d.min() + 1e-9)[0]
    return len(low) == 1 and _unimodal(np.roll(d, -int(low[0])))


def _unimodal(s: Points) -> bool:
    """Whether depths round a ring rise to their top, stay there, and fall back."""
    top = float(s.max())
    first = int(np.argmax(s >= top - 1e-9))
    last = len(s) - 1 - int(np.argmax(s[::-1] >= top - 1e-9))
    if (np.diff(s[: first + 1]) < -1e-9).any() or (np.diff(s[last:]) > 1e-9).any():
        return False
    return not (s[first : last + 1] < top - 1e-9).any()


def monotone_coverage(
    ring: Sequence[XY] | Points,
    spacing_m: float,
    u: XY,
    *,
    cell: int = 0,
    doors: Sequence[tuple[XY, XY]] = (),
    hug: tuple[float, float] = (0.0, 0.0),
) -> CellCoverage | None:
    """Boustrophedon paths (all variants, as :func:`cell_coverage`) of a polygon swept with lines
    parallel to ``u``, or None when it is not monotone in that direction (see
    :class:`_MonotoneSweep`). ``hug``: see :class:`_MonotoneSweep`. The caller checks that the
    paths stay inside (a monotone polygon's do, but for its closed paths' short cuts between line
    ends)."""
    v = _corners(np.asarray(ring, dtype=np.float64).reshape(-1, 2))
    if len(v) < 3:
        return None
    x, y = v[:, 0], v[:, 1]
    if float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)) < 0:
        v = v[::-1].copy()  # counter-clockwise
    base = monotone_base(v, u)
    if base is None:
        # Lines may start at a corner rather than an edge: a zero-length base edge there.
        d = v[:, 1] * u[0] - v[:, 0] * u[1]
        low = np.nonzero(d <= d.min() + 1e-9)[0]
        if len(low) != 1:
            return None
        k = int(low[0])
        v = np.insert(v, k + 1, v[k], axis=0)
        if not _unimodal(np.roll(d, -(k + 1))):
            return None
        base = k
        sweep = _MonotoneSweep(v, float(spacing_m), base, hug, u=u)
    else:
        sweep = _MonotoneSweep(v, float(spacing_m), base, hug)
    loops = tuple(_door_loop(sweep, door) for door in doors)
    direction = (float(sweep.u[0]), float(sweep.u[1]))
    return CellCoverage(
        cell,
        sweep.boustrophedon(True),
        sweep.boustrophedon(False),
        sweep.lines,
        direction,
        loops,
        sweep.lines,
        direction,
    )


def _closed(points: Points) -> Points:
    """A cleaned path whose last point is its first, exactly."""
    path = clean_path(points)
    if len(path) > 1 and np.hypot(*(path[0] - path[-1])) > 1e-9:
        path = np.concatenate([path, path[:1]])
    path[-1] = path[0]
    return path


def _door_loop(sweep: _Sweep, door: tuple[XY, XY]) -> Points:
    """Of the sweep's loops (a corridor on either side, from either end), the one with the least
    length plus way from the door's middle and back, started at its point nearest to there."""
    mid = np.array([(door[0][0] + door[1][0]) / 2, (door[0][1] + door[1][1]) / 2])
    # With an even number of lines, the loop from the far side is the same loop run backwards.
    sides = [(side, rev) for side in (False, True) for rev in ((False, True) if sweep.lines % 2 else (False,))]
    loops = [sweep.loop(side, rev, clean=False) for side, rev in sides]
    if len(loops[0]) < 2 or sweep.lines < 2:
        return sweep.loop(*sides[0])
    near = [nearest_on_polyline(lp, mid) for lp in loops]
    cost = [path_length(lp) + 2.0 * float(np.hypot(*(q - mid))) for lp, (_, _, q) in zip(loops, near, strict=True)]
    best = int(np.argmin(np.round(cost, 9)))  # equal loops: the first, whatever the rounding of their sums
    loop, (j, _, q) = loops[best], near[best]
    return _closed(np.concatenate([q[None, :], loop[j + 1 :], loop[1 : j + 1], q[None, :]]))


def _span(width: float, spacing: float, lo_shared: bool = False, hi_shared: bool = False) -> tuple[float, float, int]:
    """The first and last depth and the number of :func:`_spread`'s lines."""
    a = spacing if lo_shared else 0.0
    b = width - spacing if hi_shared else width
    if a > b:
        a = b = width / 2 if lo_shared and hi_shared else (width if lo_shared else 0.0)
    return a, b, int(math.ceil((b - a) / spacing - 1e-9)) + 1


def _spread(
    width: float, spacing: float, lo_shared: bool = False, hi_shared: bool = False, extra: int = 0
) -> list[float]:
    """Depths of the fewest sweep lines across a strip ``width`` wide, evenly spread, at most
    ``spacing`` apart (``extra`` lines more): from one side to the other, or from a spacing inside
    a side that is *shared* (a neighbour's line runs along it and sweeps half a spacing into the
    cell; the line a spacing in sweeps the rest). Where the shared sides leave no room, one line:
    on the far side, or in the middle when both sides are shared.

    >>> _spread(2.0, 0.8), _spread(2.0, 0.8, lo_shared=True), _spread(1.2, 0.8, True, True)
    ([0.0, 0.6666666666666666, 1.3333333333333333, 2.0], [0.8, 1.4, 2.0], [0.6])
    """
    a, b, n = _span(width, spacing, lo_shared, hi_shared)
    n += extra
    if n < 2:
        return [a]
    step = (b - a) / (n - 1)
    return [a + j * step for j in range(n - 1)] + [b]


def _rectangle_bases(
    p: Sequence[XY], ln: Sequence[float], spacing: float, turn_cost_m: float, shared: Collection[int]
) -> tuple[int, int]:
    """The sides of a rectangle (0 or 1) that its open paths' and its loops' lines run along:
    the shortest path, each turn counted as ``turn_cost_m`` metres."""
    # Lines along side i across side i + 1, for i = 0, 1 (the other two give the same lines):
    # from side i to side i + 2, the open paths a spacing inside those of them that are shared.
    cost = []
    for i in (0, 1):
        a, b, n = _span(ln[i + 1], spacing, i in shared, i + 2 in shared)
        cost.append(n * ln[i] + b - a + turn_cost_m * (n - 1))
    # A loop costs about the open path, plus its first or last line again when the number of
    # lines is odd (see _Sweep.loop). Loops run a line along every side (they share none).
    odd = []
    for i in (0, 1):
        n = _span(ln[i + 1], spacing)[2]
        odd.append(n * ln[i] + ln[i + 1] + turn_cost_m * (n - 1) + (ln[i] if n % 2 else 0.0))
    return (0 if cost[0] <= cost[1] else 1), (0 if odd[0] <= odd[1] else 1)


def rectangle_directions(
    ring: Sequence[XY] | Points, spacing_m: float, turn_cost_m: float, shared: Collection[int] = ()
) -> tuple[XY, XY]:
    """The direction of the lines of a rectangle's open paths and of its closed paths, as
    :func:`cell_coverage` with ``turn_cost_m`` and ``shared`` chooses them (without the paths)."""
    p = [(float(x), float(y)) for x, y in ring]
    ln = [norm(p[(i + 1) % 4][0] - p[i][0], p[(i + 1) % 4][1] - p[i][1]) for i in range(4)]
    bases = _rectangle_bases(p, ln, spacing_m, turn_cost_m, shared)
    (ux, uy), (lx, ly) = (((p[i + 1][0] - p[i][0]) / ln[i], (p[i + 1][1] - p[i][1]) / ln[i]) for i in bases)
    return (ux, uy), (lx, ly)


def rectangle_coverage(
    v: Points | Sequence[XY],
    spacing: float,
    turn_cost_m: float,
    doors: Sequence[tuple[XY, XY]],
    cell: int,
    shared: Collection[int] = (),
) -> CellCoverage:
    """:func:`cell_coverage` of a rectangle (:func:`is_rectangle`: all but a few cells of a
    building) with a turn cost, in plain floats: the same lines, paths and loops as
    :class:`_Sweep` builds, without a numpy call per handful of points (a few times faster: every
    cell of a building is one). The caller vouches for the ring and the arguments.

    In C (``planners/_coverage.c``) when it is built, else in Python
    (:func:`_rectangle_coverage_py`, its reference): the same points, bit for bit. A ring of other
    than four points is a :class:`ParameterError`."""
    if len(v) != 4:
        raise ParameterError("ring", len(v), "four corners: a rectangle")
    doors = [
        ((float(a[0]), float(a[1])), (float(b[0]), float(b[1]))) for a, b in doors
    ]  # both sides on the same floats
    if not _native.ENABLED:
        return _rectangle_coverage_py(v, spacing, turn_cost_m, doors, cell, shared)
    bits = sum(1 << i for i in range(4) if i in shared)
    p0, p1, u, loops, loop_lines, loop_u, length, loop_lengths = _native.rectangle(v, spacing, turn_cost_m, doors, bits)
    lengths = {0: length, 1: length}
    points = {0: p0, 1: p1}
    for k, (lp, ll) in enumerate(zip(loops, loop_lengths, strict=True)):
        lengths[4 + k] = ll
        points[4 + k] = lp
    return CellCoverage(cell, p0, p1, len(p0) // 2, u, loops, loop_lines, loop_u, lengths, points)


def _rectangle_coverage_py(
    v: Points | Sequence[XY],
    spacing: float,
    turn_cost_m: float,
    doors: Sequence[tuple[XY, XY]],
    cell: int,
    shared: Collection[int] = (),
) -> CellCoverage:
    """:func:`rectangle_coverage` in Python."""
    p = [(float(x), float(y)) for x, y in v]
    ln = [norm(p[(i + 1) % 4][0] - p[i][0], p[(i + 1) % 4][1] - p[i][1]) for i in range(4)]
    base, loop_base = _rectangle_bases(p, ln, spacing, turn_cost_m, shared)

    def lines(i: int, extra: int = 0, sides: Collection[int] = ()) -> tuple[list[XY], list[XY], XY]:
        (ax, ay), (bx, by), (cx, cy) = p[i], p[i + 1], p[(i + 2) % 4]
        ux, uy = (bx - ax) / ln[i], (by - ay) / ln[i]
        nx, ny = -uy, ux
        width = (cx - bx) * nx + (cy - by) * ny
        offsets = _spread(width, spacing, i in sides, i + 2 in sides, extra)
        return [(ax + o * nx, ay + o * ny) for o in offsets], [(bx + o * nx, by + o * ny) for o in offsets], (ux, uy)

    lo, hi, u = lines(base, sides=shared)
    p0: list[XY] = []
    for j, (a, b) in enumerate(zip(lo, hi, strict=True)):
        p0 += (a, b) if j % 2 == 0 else (b, a)
    p1: list[XY] = []  # line 0 from its other end
    for j, (a, b) in enumerate(zip(lo, hi, strict=True)):
        p1 += (b, a) if j % 2 == 0 else (a, b)
    length = polyline_length(p0)
    loops: list[list[XY]] = []
    loop_u = u
    loop_lines = len(lo)
    if doors:
        # With one line more than the fewest, closer lines stop further short of the corridor
        # (:func:`_loop_cut`), which can pay for the extra line. In a rectangle every loop over
        # the same lines is as long, and one of them passes the door's middle (on a side along
        # the lines, or on the corridor's side): the length, from the line count alone, decides.
        n0 = _span(ln[loop_base + 1], spacing)[2]
        extra = (
            1
            if n0 >= 2
            and _rectangle_loop_cost(n0 + 1, ln[loop_base], ln[loop_base + 1], spacing, turn_cost_m)
            < _rectangle_loop_cost(n0, ln[loop_base], ln[loop_base + 1], spacing, turn_cost_m) - 1e-9
            else 0
        )
        llo, lhi, loop_u = lines(loop_base, extra)
        loops = [_rectangle_loop(llo, lhi, spacing, door) for door in doors]
        loop_lines = len(llo)
    lengths = {0: length, 1: length}
    lengths.update({4 + k: polyline_length(lp) for k, lp in enumerate(loops)})
    points = {0: tuple(p0), 1: tuple(p1)}
    points.update({4 + k: tuple(lp) for k, lp in enumerate(loops)})
    # The tuples serve as the paths too: no arrays unless a path is asked for.
    return CellCoverage(
        cell,
        points[0],
        points[1],
        len(p0) // 2,
        u,
        tuple(points[4 + k] for k in range(len(loops))),
        loop_lines,
        loop_u,
        lengths,
        points,
    )


def _rectangle_loop_cost(n: int, d: float, width: float, spacing: float, turn_cost_m: float) -> float:
    """The length of a rectangle's loop over ``n >= 2`` lines of length ``d`` spread over
    ``width`` (see :meth:`_Sweep.loop`), plus its turns: the corridor and the joins, ``2 (n - 1)``
    gaps; the first and last lines whole; the others, and the first once more when ``n`` is odd,
    stopped short of the corridor."""
    gap = width / (n - 1)
    short = d - min(_loop_cut(spacing, gap), d)
    return 2 * (n - 1) * gap + 2 * d + (n - 2 + n % 2) * short + turn_cost_m * (n - 1)


def _rectangle_loop(lo: list[XY], hi: list[XY], spacing: float, door: tuple[XY, XY]) -> list[XY]:
    """:func:`_door_loop` over the lines from ``lo`` to ``hi`` of a rectangle.

    In a rectangle every line is as long, so all the loops are (the corridor is the side's length,
    the line run twice is as long from either end): the one nearest to the door wins, the first of
    those on the door itself at once.
    """
    n = len(lo)
    if n < 2:
        return [lo[0], hi[0], lo[0]]
    mx, my = (door[0][0] + door[1][0]) / 2, (door[0][1] + door[1][1]) / 2
    d = norm(hi[0][0] - lo[0][0], hi[0][1] - lo[0][1])  # every line's length
    cut = _loop_cut(spacing, norm(lo[1][0] - lo[0][0], lo[1][1] - lo[0][1]))  # all lines equally apart
    f = min(cut, d) / (d if d > 1e-12 else 1.0)
    best: tuple[float, list[XY], int, XY] | None = None
    for plus_side in (False, True):
        near, far = (hi, lo) if plus_side else (lo, hi)
        dx, dy = far[0][0] - near[0][0], far[0][1] - near[0][1]
        short = [(x + dx * f, y + dy * f) for x, y in near]
        pts = near + far + short
        for rev in (False, True) if n % 2 else (False,):
            order = _Sweep._loop_order(n, list(range(n))[::-1] if rev else list(range(n)))
            # The loop opens with the corridor, every line's near end in a row: one straight run.
            raw = [pts[order[0]]] + [pts[k] for k in order[n - 1 :]]
            j, _, q, dist = nearest_on_points(raw, mx, my)
            dist = round(dist, 9)
            if best is None or dist < best[0]:
                best = (dist, raw, j, q)
            if dist == 0.0:
                break
        if best is not None and best[0] == 0.0:
            break
    assert best is not None
    _, raw, j, q = best
    qx, qy = q
    out = [q, *raw[j + 1 :], *raw[1 : j + 1], q]
    if d <= cut + 1e-9:  # lines no longer than the cut: their short ends are their far ends
        out = clean_xy(out)
    else:  # every other vertex is a corner: only the start may fall on a neighbour
        if norm(out[1][0] - qx, out[1][1] - qy) <= 1e-9:
            del out[1]
        if len(out) > 2 and norm(out[-2][0] - qx, out[-2][1] - qy) <= 1e-9:
            del out[-2]
    out[-1] = q  # closed exactly, whatever the cleaning dropped at its end
    return out


@dataclass(frozen=True, eq=False)
class CellCoverage:
    """The coverage of one cell: the two distinct open paths (variants 0 and 1) and, per door it
    was given, a closed path that starts and ends at that door (variants 4, 5, ...).

    Variants 2 and 3 are 0 and 1 run backwards; :meth:`path` builds any of them.
    """

    cell: int
    p0: Points | tuple[XY, ...]
    """The points of variant 0: an array, or the tuple that :meth:`points` gives (a rectangle's,
    built in plain floats: many thousand small arrays fewer on a whole building)."""
    p1: Points | tuple[XY, ...]
    lines: int
    direction: XY
    loops: tuple[Points | tuple[XY, ...], ...] = ()
    loop_lines: int = 0
    loop_direction: XY = (1.0, 0.0)
    """The loops' lines and their direction, which may differ from the open paths'."""
    _lengths: dict[int, float] = field(default_factory=dict, repr=False)
    _points: dict[int, tuple[XY, ...]] = field(default_factory=dict, repr=False)
    """Variants 0, 1, 4, ... as tuples of points, once built."""

    @property
    def variants(self) -> int:
        return 4 + len(self.loops)

    def points(self, variant: int) -> tuple[XY, ...]:
        """The points of variant ``variant`` as a tuple of ``(x, y)`` floats."""
        key = variant if variant >= 4 else variant & 1
        got = self._points.get(key)
        if got is None:
            arr = np.asarray(self.loops[key - 4] if key >= 4 else (self.p1 if key else self.p0), dtype=np.float64)
            got = self._points[key] = tuple(map(tuple, arr.tolist()))
        return got[::-1] if variant in (2, 3) else got

    def _pts(self, variant: int) -> Points:
        if variant >= 4:
            return np.asarray(self.loops[variant - 4], dtype=np.float64)
        p = np.asarray(self.p1 if variant & 1 else self.p0, dtype=np.float64)
        return p[::-1] if variant & 2 else p

    def start(self, variant: int) -> XY:
        return self.points(variant)[0]

    def end(self, variant: int) -> XY:
        return self.points(variant)[-1]

    def length_m(self, variant: int) -> float:
        key = variant if variant >= 4 else variant & 1  # a path and its reverse are as long
        got = self._lengths.get(key)
        if got is None:
            got = self._lengths[key] = path_length(self._pts(variant))
        return got

    def lines_of(self, variant: int) -> int:
        """The number of sweep lines of variant ``variant`` (a loop's may differ from the open paths')."""
        return self.loop_lines if variant >= 4 else self.lines

    def path(self, variant: int) -> CoveragePath:
        direction = self.loop_direction if variant >= 4 else self.direction
        return CoveragePath(self.cell, self.points(variant), self.length_m(variant), self.lines_of(variant), direction)

    def __getitem__(self, variant: int) -> CoveragePath:
        return self.path(variant)


def _corners(v: Points) -> Points:
    """The ring without repeated vertices and vertices on a straight run (a cell from
    :func:`planners.cells.decompose` has none; a sweep along an edge needs its real ends)."""
    if len(v) < 3:
        return v
    inner = clean_path(np.concatenate([v[-1:], v, v[:1]]))[1:-1]  # the ends checked as middles too
    return inner if len(inner) >= 3 else v


def cell_coverage(
    ring: Sequence[XY] | Points,
    spacing_m: float,
    *,
    cell: int = 0,
    doors: Sequence[tuple[XY, XY]] = (),
    turn_cost_m: float | None = None,
    shared: Collection[int] = (),
) -> CellCoverage:
    """Boustrophedon paths of a convex cell (counter-clockwise ring, metres), all variants.

    ``turn_cost_m``: ``None`` runs the lines along the narrowest direction (the fewest lines and
    turns); a number tries the direction of every edge and takes the one whose path is shortest,
    counting each turn as that many metres. The narrowest direction is not always the shortest:
    3 lines along a 20 m corridor (60 m of lines) sweep what 26 lines across it do in 51 m, but
    those turn 50 times and leave a pocket of the wall's strip unswept at every other turn.

    ``doors``: segments of the cell's border (its soft edges, say); each gets a closed path that
    starts and ends at the door, for a cell that is entered and left through the same door.

    ``shared``: sides of a rectangle (side ``i`` runs from ``ring[i]`` to ``ring[i + 1]``) along
    which a neighbour's path runs a whole line of its own: the neighbour's line sweeps half a
    spacing into this cell, so the open paths, where their lines run along such a side, start a
    spacing inside it (one line fewer; see :func:`_spread`). The closed paths keep their lines on
    every side. Only with a turn cost (the rectangle's own direction choice counts the lines saved).
    """
    positive_number("spacing_m", spacing_m)
    if turn_cost_m is not None:
        nonnegative_number("turn_cost_m", turn_cost_m)
    rectangle = is_rectangle(ring)
    try:
        sides = tuple(shared)
    except TypeError:
        raise ParameterError("shared", shared, "sides 0-3 of a rectangle swept with a turn cost") from None
    if sides and (
        not rectangle
        or turn_cost_m is None
        or any(isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < 4 for i in sides)
    ):
        raise ParameterError("shared", sides, "sides 0-3 of a rectangle swept with a turn cost")
    if turn_cost_m is not None and rectangle:
        return rectangle_coverage(ring, float(spacing_m), float(turn_cost_m), doors, cell, frozenset(sides))
    v = np.asarray(ring, dtype=np.float64).reshape(-1, 2)
    if not rectangle:
        v = _corners(v)
    if len(v) < 3:
        pts = clean_path(v)
        return CellCoverage(
            cell, pts, pts, 1, (1.0, 0.0), tuple(np.concatenate([pts, pts[::-1][1:]]) for _ in doors), 1
        )
    return _polygon_coverage(v, float(spacing_m), turn_cost_m, doors, cell)


def _polygon_coverage(
    v: Points, spacing: float, turn_cost_m: float | None, doors: Sequence[tuple[XY, XY]], cell: int
) -> CellCoverage:
    """:func:`cell_coverage` of any convex ring of three corners or more."""
    if turn_cost_m is None:
        sweep = loop_sweep = _Sweep(v, spacing)
    else:
        length, lines, ends = _direction_costs(v, spacing)
        turns = turn_cost_m * (lines - 1)
        sweep = _Sweep(v, spacing, int(np.argmin(length + turns)))
        # A loop costs about the open path, plus its first or last line again when the number of
        # lines is odd (see _Sweep.loop).
        k = int(np.argmin(length + turns + np.where(lines % 2 == 1, ends, 0.0))) if doors else -1
        loop_sweep = sweep if k < 0 or k == sweep.base else _Sweep(v, spacing, k)
    loops = tuple(_door_loop(loop_sweep, door) for door in doors)
    if doors and turn_cost_m is not None:
        # With one line more, closer lines may stop further short of the corridor
        # (:func:`_loop_cut`), which can pay for the extra line: the least length plus way from
        # the door's middle and back, plus turns (for a rectangle, where that way is nil, the
        # length alone decides: :func:`_rectangle_loop_cost`).
        def cost(sw: _Sweep, lps: Sequence[Points]) -> float:
            return turn_cost_m * (sw.lines - 1) + sum(
                path_length(lp) + 2.0 * math.hypot(lp[0][0] - (a[0] + b[0]) / 2, lp[0][1] - (a[1] + b[1]) / 2)
                for lp, (a, b) in zip(lps, doors, strict=True)
            )

        more = _Sweep(v, spacing, loop_sweep.base, extra=1)
        more_loops = tuple(_door_loop(more, door) for door in doors)
        if cost(more, more_loops) < cost(loop_sweep, loops) - 1e-9:
            loop_sweep, loops = more, more_loops
    u, lu = sweep.u, loop_sweep.u
    p0 = sweep.boustrophedon(True)
    return CellCoverage(
        cell,
        p0,
        sweep.boustrophedon(False),
        sweep.lines,
        (float(u[0]), float(u[1])),
        loops,
        loop_sweep.lines,
        (float(lu[0]), float(lu[1])),
    )


def boustrophedon(
    ring: Sequence[XY] | Points,
    spacing_m: float,
    *,
    cell: int = 0,
    variant: int = 0,
) -> CoveragePath:
    """Boustrophedon path over a convex polygon (counter-clockwise ring, metres).

    ``variant`` picks one of the four equivalent paths: bit 0 starts the first line at its other
    end, bit 1 runs the whole path backwards.

    >>> p = boustrophedon([(0, 0), (4, 0), (4, 1), (0, 1)], 0.5)
    >>> p.lines, p.points[:3]
    (3, ((0.0, 0.0), (4.0, 0.0), (4.0, 0.5)))
    """
    if variant not in (0, 1, 2, 3):
        raise ParameterError("variant", variant, "0, 1, 2 or 3")
    return cell_coverage(ring, spacing_m, cell=cell).path(variant)


# --------------------------------------------------------------------------- lines shared between cells


Lines = tuple[XY, "XY | None"]
"""The direction of a cell's open paths' lines and of its closed paths' (None: it has none)."""


def share_lines(
    dec: Decomposition,
    cells: Collection[int],
    rectangles: Container[int],
    spacing: float,
    lines: Callable[[int], Lines],
    turned: Callable[[int, frozenset[int]], XY],
) -> dict[int, frozenset[int]]:
    """The sides along which rectangles leave the sweep line to the neighbour across (``shared``
    of :func:`cell_coverage`), per cell of ``cells``. ``lines(cell)``: a cell's
    directions with no side shared (asked for only where needed); ``turned(cell, sides)``: the
    direction of a rectangle's open paths with those sides shared
    (:func:`rectangle_directions`).

    Two cells on either side of a soft edge both sweep a line along it, each half a spacing into
    the other; one of them is enough. A side can be left when it is soft from end to end, at
    least a spacing long, and every neighbour across runs a whole line along that edge in each of
    its paths (its lines, open and closed, run along it: the edge is on its first or last line)
    and keeps it. Cells are taken in id order; a cell that leaves a side makes the neighbours
    across keep their lines there. A cell no neighbour relies on yet may also turn its lines to
    run along such sides, where that makes its path shorter. A line shorter than a spacing stays:
    it saves less than the way it adds between the two cells (a spacing), and leaving it sweeps
    less floor.
    """
    now: dict[int, Lines] = {}

    def of(c: int) -> Lines:
        got = now.get(c)
        if got is None:
            got = now[c] = lines(c)
        return got

    def runs_along(c: int, e: Edge) -> bool:
        """Whether every line of cell ``c``, open and closed, runs along edge ``e``."""
        u, loop_u = of(c)
        return along(u, e.a, e.b) and (loop_u is None or along(loop_u, e.a, e.b))

    out: dict[int, frozenset[int]] = {}
    keep: set[tuple[int, int]] = set()  # (cell, soft edge id): a neighbour leaves its line there to this cell
    for c in sorted(cells):
        if c not in rectangles:
            continue
        nbrs = dec.neighbours(c)
        if sum(e.length_m for _, e in nbrs) < spacing - 1e-9:
            continue  # a room behind its door, a door's passage: no side is soft from end to end
        ring = dec.cells[c].polygon
        free = not any((c, e.id) in keep for _, e in nbrs)  # may turn its lines
        sides: dict[int, list[Edge]] = {}
        for i in range(4):
            a, b = ring[i], ring[(i + 1) % 4]
            side = math.hypot(b[0] - a[0], b[1] - a[1])
            if side < spacing or not (free or along(of(c)[0], a, b)):
                continue
            across = [(n, e) for n, e in nbrs if on_line(a, b, e.a) and on_line(a, b, e.b)]
            if abs(sum(e.length_m for _, e in across) - side) > 1e-6:
                continue  # partly a wall
            if all(n in cells and (c, e.id) not in keep and runs_along(n, e) for n, e in across):
                sides[i] = [e for _, e in across]
        if not sides:
            continue
        u = turned(c, frozenset(sides))
        left = frozenset(i for i in sides if along(u, ring[i], ring[(i + 1) % 4]))
        if not left:
            continue
        now[c] = (u, of(c)[1])
        out[c] = left
        for i in left:
            keep.update((e.other(c), e.id) for e in sides[i])
    return out
