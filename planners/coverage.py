"""Boustrophedon coverage of one convex cell.

Sweep lines run parallel to the edge of the cell across which the cell is narrowest (rotating
calipers: for a convex polygon the narrowest direction is perpendicular to one of its edges), so a
cell needs the fewest lines and turns. The first line is that edge, the last touches the opposite
side; one line runs through every vertex of the cell and the others are spread evenly between
them, at most ``spacing`` apart. Consecutive lines are joined along the boundary, through its
vertices, on the side where the previous line ended.

What is swept, with ``spacing`` at most twice the robot radius ``r``: every point of the cell is
within ``spacing / 2`` of the path (a line through each vertex keeps the cell's sides straight
between neighbouring lines). The strip between the cell and its walls is swept along the first and
last lines and along every other stretch of the sides; at the ends of lines that stop at a wall,
one pocket of ``(2 - pi / 2) r**2`` (0.07 m2 at r = 0.4 m) stays between every second pair of line
ends. On the bundled map that is 0.3 % of the floor; walking those stretches too would cost about
14 % more path (1,105 m of wall, there and back).

Turning points come out in up/down order directly; repeated and collinear points are dropped in one
linear pass (the seed sorted and then de-duplicated in quadratic time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import numpy.typing as npt

from planners.errors import ParameterError, positive_number

__all__ = ["CoveragePath", "CellCoverage", "cell_coverage", "boustrophedon", "sweep_direction", "path_length", "clean_path"]

XY = tuple[float, float]
Points = npt.NDArray[np.float64]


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


def path_length(points: Points | Sequence[XY]) -> float:
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(p) < 2:
        return 0.0
    return float(np.hypot(*np.diff(p, axis=0).T).sum())


def clean_path(points: Points, tol: float = 1e-9) -> Points:
    """Drop repeated points and points in the middle of a straight run, in O(n).

    >>> clean_path(np.array([[0, 0], [0, 0], [1, 0], [2, 0], [2, 1.0]])).tolist()
    [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]]
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(p) == 0:
        return p
    keep = np.ones(len(p), bool)
    keep[1:] = np.hypot(*np.diff(p, axis=0).T) > tol
    p = p[keep]
    if len(p) < 3:
        return p
    a, b, c = p[:-2], p[1:-1], p[2:]
    ab, bc = b - a, c - b
    cross = ab[:, 0] * bc[:, 1] - ab[:, 1] * bc[:, 0]
    dot = (ab * bc).sum(axis=1)
    scale = np.hypot(*ab.T) * np.hypot(*bc.T)
    straight = (np.abs(cross) <= tol * np.maximum(scale, tol)) & (dot > 0)
    keep = np.ones(len(p), bool)
    keep[1:-1] = ~straight
    return p[keep]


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


def _offsets(depth: Points, width: float, spacing_m: float) -> Points:
    """Depths of the sweep lines: through every vertex of the cell, and evenly between them so
    that no two neighbours are more than ``spacing_m`` apart.

    A line through each vertex keeps every side straight between two neighbouring lines, so no
    corner of the cell pokes out between them (a rectangle has lines only at 0 and its width plus
    the even ones between).
    """
    if width <= 1e-9:
        return np.array([0.0])
    marks = np.unique(np.clip(np.round(depth, 9), 0.0, width))
    marks = marks[(marks > 1e-9) & (marks < width - 1e-9)]
    # A vertex within a hair of an even line would only add a needless line.
    stops = np.concatenate([[0.0], marks, [width]])
    out = [np.array([0.0])]
    for a, b in zip(stops[:-1], stops[1:]):
        n = int(math.ceil((b - a) / spacing_m - 1e-9))
        out.append(np.linspace(a, b, n + 1)[1:])
    return np.concatenate(out)


def _boustrophedon_pair(v: Points, spacing_m: float) -> tuple[Points, Points, int, Points]:
    """Paths of variants 0 and 1 (first line run from its -u or its +u end), lines, direction."""
    n = len(v)
    i, width = sweep_direction(v)
    u = v[(i + 1) % n] - v[i]
    u /= np.hypot(u[0], u[1])
    nrm = np.array([-u[1], u[0]])
    depth = (v - v[i]) @ nrm
    depth[i] = depth[(i + 1) % n] = 0.0
    offsets = _offsets(depth, width, spacing_m)
    lines = len(offsets)
    # Two side chains from the base edge up to the far side: the +u side starts at the base
    # edge's end and runs forward in ring order, the -u side starts at its start and runs back.
    top = float(depth.max())
    k = (i + 1) % n
    plus = [k]
    while depth[k] < top - 1e-12:
        k = (k + 1) % n
        plus.append(k)
    k = i
    minus = [k]
    while depth[k] < top - 1e-12:
        k = (k - 1) % n
        minus.append(k)
    pd, pp = _chain(v, depth, plus)
    md, mp = _chain(v, depth, minus)
    hi = _at(pd, pp, offsets) if len(pd) > 1 else np.repeat(pp[:1], lines, axis=0)
    lo = _at(md, mp, offsets) if len(md) > 1 else np.repeat(mp[:1], lines, axis=0)
    # Vertices strictly between consecutive lines, per side: the joins along the boundary.
    p_cut = np.searchsorted(pd, offsets + 1e-9, side="left")
    m_cut = np.searchsorted(md, offsets + 1e-9, side="left")
    p_cut_hi = np.searchsorted(pd, offsets - 1e-9, side="left")
    m_cut_hi = np.searchsorted(md, offsets - 1e-9, side="left")

    def assemble(first_forward: bool) -> Points:
        # Line j runs from lo to hi when forward; the join after it follows the side it ended on.
        fwd = np.ones(lines, bool)
        fwd[1::2] = False
        if not first_forward:
            fwd = ~fwd
        ends = np.where(fwd[:, None, None], np.stack([lo, hi], axis=1), np.stack([hi, lo], axis=1))
        if lines == 1:
            return clean_path(ends[0])
        # Joins: chain vertices strictly between consecutive lines, on the side just reached.
        jp = [pp[p_cut[j - 1] : p_cut_hi[j]] if fwd[j - 1] else mp[m_cut[j - 1] : m_cut_hi[j]] for j in range(1, lines)]
        if not any(len(x) for x in jp):
            return clean_path(ends.reshape(-1, 2))
        out: list[Points] = [ends[0]]
        for j in range(1, lines):
            out.append(jp[j - 1])
            out.append(ends[j])
        return clean_path(np.concatenate(out))

    return assemble(True), assemble(False), lines, u


@dataclass(frozen=True, eq=False)
class CellCoverage:
    """The coverage of one cell: the two distinct paths (variants 0 and 1) as arrays.

    Variants 2 and 3 are 0 and 1 run backwards; :meth:`path` builds any of the four.
    """

    cell: int
    p0: Points
    p1: Points
    lines: int
    direction: XY

    def _pts(self, variant: int) -> Points:
        p = self.p1 if variant & 1 else self.p0
        return p[::-1] if variant & 2 else p

    def start(self, variant: int) -> XY:
        p = self._pts(variant)[0]
        return (float(p[0]), float(p[1]))

    def end(self, variant: int) -> XY:
        p = self._pts(variant)[-1]
        return (float(p[0]), float(p[1]))

    def length_m(self, variant: int) -> float:
        return path_length(self.p1 if variant & 1 else self.p0)

    def path(self, variant: int) -> CoveragePath:
        pts = self._pts(variant)
        return CoveragePath(self.cell, tuple(map(tuple, pts.tolist())), path_length(pts), self.lines, self.direction)

    def __getitem__(self, variant: int) -> CoveragePath:
        return self.path(variant)


def cell_coverage(ring: Sequence[XY] | Points, spacing_m: float, *, cell: int = 0) -> CellCoverage:
    """Boustrophedon paths of a convex cell (counter-clockwise ring, metres), all variants."""
    positive_number("spacing_m", spacing_m)
    v = np.asarray(ring, dtype=np.float64).reshape(-1, 2)
    if len(v) < 3:
        pts = clean_path(v)
        return CellCoverage(cell, pts, pts, 1, (1.0, 0.0))
    p0, p1, lines, u = _boustrophedon_pair(v, float(spacing_m))
    return CellCoverage(cell, p0, p1, lines, (float(u[0]), float(u[1])))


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
