"""Boustrophedon coverage of one convex cell.

Sweep lines run parallel to the edge of the cell across which the cell is narrowest (rotating
calipers: for a convex polygon the narrowest direction is perpendicular to one of its edges), so a
cell needs the fewest lines and turns. The first line is that edge, the last touches the opposite
side, and the lines in between are evenly spaced at most ``spacing`` apart. Consecutive lines are
joined along the cell's boundary (through the boundary's vertices between them), so the robot's
centre follows every side of the cell: with ``spacing`` at most twice the robot radius the cell and
the strip between it and its walls are swept. The turning points come out in up/down order
directly, and collinear and duplicate points are dropped in one linear pass (the seed sorted and
then de-duplicated in quadratic time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import numpy.typing as npt

from planners.errors import ParameterError

__all__ = ["CoveragePath", "boustrophedon", "sweep_direction", "path_length", "clean_path"]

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
    ln = np.hypot(*e.T)
    ok = ln > 1e-12
    u = np.zeros_like(e)
    u[ok] = e[ok] / ln[ok, None]
    nrm = np.stack([-u[:, 1], u[:, 0]], axis=1)  # left normal: into a CCW polygon
    depth = np.einsum("ijk,ik->ij", v[None, :, :] - v[:, None, :], nrm)
    width = np.where(ok, depth.max(axis=1), np.inf)
    # Ties (a rectangle has two pairs): prefer the longer edge, then the lower index.
    i = int(np.lexsort((np.arange(len(v)), -ln, np.round(width, 9)))[0])
    return i, float(width[i])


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
    if isinstance(spacing_m, bool) or not isinstance(spacing_m, (int, float)) or not math.isfinite(spacing_m) or spacing_m <= 0:
        raise ParameterError("spacing_m", spacing_m, "a positive number of metres")
    v = np.asarray(ring, dtype=np.float64).reshape(-1, 2)
    if len(v) < 3:
        pts = clean_path(v)
        return CoveragePath(cell, tuple(map(tuple, pts.tolist())), path_length(pts), 1, (1.0, 0.0))
    n = len(v)
    i, width = sweep_direction(v)
    u = v[(i + 1) % n] - v[i]
    u /= np.hypot(*u)
    nrm = np.array([-u[1], u[0]])
    depth = (v - v[i]) @ nrm
    lines = 1 if width <= 1e-9 else int(math.ceil(width / spacing_m - 1e-9)) + 1
    offsets = np.array([0.0]) if lines == 1 else np.linspace(0.0, width, lines)
    # The two chains from the base edge to the far side: the one on the +u side starts at the
    # base edge's end and runs forward in ring order; the -u side starts at its beginning and runs
    # backward. Both have non-decreasing depth.
    top = int(np.argmax(depth))
    plus = [(i + 1 + k) % n for k in range((top - i - 1) % n + 1)]
    minus = [(i - k) % n for k in range((i - top) % n + 1)]

    def chord(o: float) -> tuple[Points, Points]:
        d = depth - o
        a = np.arange(n)
        b = (a + 1) % n
        pts = [v[np.abs(d) <= 1e-9]]
        cross = d[a] * d[b] < 0
        if cross.any():
            t = d[a[cross]] / (d[a[cross]] - d[b[cross]])
            pts.append(v[a[cross]] + (v[b[cross]] - v[a[cross]]) * t[:, None])
        allp = np.concatenate(pts)
        s = (allp - v[i]) @ u
        lo = allp[int(np.argmin(s))]
        hi = allp[int(np.argmax(s))]
        return lo, hi

    def between(chain: list[int], o0: float, o1: float) -> Points:
        idx = [k for k in chain if o0 + 1e-9 < depth[k] < o1 - 1e-9]
        return v[idx] if idx else np.empty((0, 2))

    out: list[Points] = []
    forward = (variant & 1) == 0
    for j, o in enumerate(offsets):
        lo, hi = chord(float(o))
        if j > 0:
            side = minus if forward else plus
            out.append(between(side, float(offsets[j - 1]), float(o)))
        out.append(np.stack([lo, hi]) if forward else np.stack([hi, lo]))
        forward = not forward
    pts = clean_path(np.concatenate(out))
    if variant & 2:
        pts = pts[::-1]
    return CoveragePath(cell, tuple((float(x), float(y)) for x, y in pts), path_length(pts), lines, (float(u[0]), float(u[1])))
