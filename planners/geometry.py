"""Plane geometry shared by the stages: lengths, cleaning and nearest points of polylines, in numpy
arrays and in plain floats.

The plain-float versions add up and round as the C parts do (:func:`norm`), so that a path's
figures are the same with and without them.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

__all__ = [
    "XY",
    "Points",
    "norm",
    "path_length",
    "polyline_length",
    "clean_path",
    "clean_xy",
    "nearest_on_polyline",
    "nearest_on_points",
    "to_segment",
    "along",
    "on_line",
]

XY = tuple[float, float]
Points = npt.NDArray[np.float64]


def norm(x: float, y: float) -> float:
    """The length of ``(x, y)`` as the C parts compute it (``math.hypot`` may round otherwise): the
    rectangles' coverage paths and the road map's search."""
    return math.sqrt(x * x + y * y)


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


def nearest_on_polyline(points: Points, target: Points) -> tuple[int, float, Points]:
    """Where the polyline ``points`` (two points or more) comes nearest to ``target``: the index
    of the segment (the first of equally near ones), how far along it (0 to 1), and the point."""
    a, ab = points[:-1], np.diff(points, axis=0)
    den = np.maximum((ab * ab).sum(axis=1), 1e-24)
    t = np.clip(((target - a) * ab).sum(axis=1) / den, 0.0, 1.0)
    foot = a + ab * t[:, None]
    j = int(np.argmin(np.hypot(*(foot - target).T)))
    return j, float(t[j]), foot[j]


def nearest_on_points(pts: Sequence[XY], px: float, py: float) -> tuple[int, float, XY, float]:
    """:func:`nearest_on_polyline` in plain floats, for short polylines of tuples: the segment,
    how far along it (0 to 1), the point and its distance from ``(px, py)``."""
    best, out = math.inf, (0, 0.0, (float(pts[0][0]), float(pts[0][1])))
    for j in range(len(pts) - 1):
        (ax, ay), (bx, by) = pts[j], pts[j + 1]
        dx, dy = bx - ax, by - ay
        t = ((px - ax) * dx + (py - ay) * dy) / max(dx * dx + dy * dy, 1e-24)
        t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
        fx, fy = ax + dx * t, ay + dy * t
        d = norm(fx - px, fy - py)
        if d < best:
            best, out = d, (j, t, (fx, fy))
    return out[0], out[1], out[2], best


def polyline_length(points: Sequence[XY]) -> float:
    """:func:`path_length` in plain floats, for polylines of tuples: added up one by one, as the C
    coverage does (``sum()`` compensates its rounding from Python 3.12 on)."""
    total = 0.0
    for a, b in itertools.pairwise(points):
        total += norm(b[0] - a[0], b[1] - a[1])
    return total


def clean_xy(pts: list[XY], tol: float = 1e-9) -> list[XY]:
    """:func:`clean_path` in plain floats."""
    p = [pts[0]] + [b for a, b in itertools.pairwise(pts) if norm(b[0] - a[0], b[1] - a[1]) > tol]
    out = [p[0]]
    for a, b, c in zip(p, p[1:], p[2:], strict=False):  # each point with its two successors
        abx, aby, bcx, bcy = b[0] - a[0], b[1] - a[1], c[0] - b[0], c[1] - b[1]
        scale = norm(abx, aby) * norm(bcx, bcy)
        if not (abs(abx * bcy - aby * bcx) <= tol * max(scale, tol) and abx * bcx + aby * bcy > 0):
            out.append(b)
    if len(p) > 1:
        out.append(p[-1])
    return out


def to_segment(p: XY, a: XY, b: XY) -> float:
    """Distance from ``p`` to the segment from ``a`` to ``b``."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    den = dx * dx + dy * dy
    t = 0.0 if den <= 0 else min(1.0, max(0.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / den))
    return math.hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy)


def along(u: XY, a: XY, b: XY) -> bool:
    """Whether the segment from ``a`` to ``b`` runs along the unit vector ``u``."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    return abs(u[0] * dy - u[1] * dx) <= 1e-9 * max(math.hypot(dx, dy), 1.0)


def on_line(a: XY, b: XY, p: XY) -> bool:
    dx, dy = b[0] - a[0], b[1] - a[1]
    return abs((p[0] - a[0]) * dy - (p[1] - a[1]) * dx) <= 1e-7 * math.hypot(dx, dy)
