"""The outline of a building at an angle: the direction of its walls, and its reachable region
traced, straightened and squared up to those walls, kept off the pixels the judge would call a
collision.

Slanted walls are staircases of pixels. Cut at every step, their outline would give a reflex
vertex, a cut and a sliver cell per step; :func:`straight_polygons` makes it a few straight
chords within about a pixel of the reachable pixels, laid exactly along the building's axes where
they fit, so that its rooms are rectangles at the building's angle.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import MultiPolygon, Polygon

from planners.maps import GridMap
from planners.raster import traced_rings, wall_distance_px

__all__ = [
    "wall_direction",
    "turned_outline",
    "off_walls",
    "straighten",
    "straight_polygons",
    "SNAP_DEG",
    "STRAIGHT_OUT_PX",
    "STRAIGHT_IN_PX",
]

STRAIGHT_OUT_PX, STRAIGHT_IN_PX = 1.0, 0.45
"""A building at an angle, whose walls are staircases of pixels of every length: its outline runs a
quarter pixel beyond the centres of the reachable pixels at its border, straightened by at most
these many pixels outwards (towards the walls) and inwards. Narrower, the walls' staircases stay
as notches, each a cut and a sliver cell; wider outwards, the outline would reach pixels nearer to
the walls than the judge allows (at 45 degrees: 0.7 px past the reachable centres); wider
inwards, the sweep misses the row of floor next to the walls."""

SNAP_DEG = 0.5
"""A building whose walls lie within this of the image axes is planned as an upright one."""


def wall_direction(free: npt.NDArray[np.bool_]) -> float:
    """The direction of most of a building's walls, modulo 90 degrees, as an angle of the image
    (columns right, rows down) in radians in ``[-pi/4, pi/4)``; 0 for a building whose walls run
    along the image's axes (within :data:`SNAP_DEG`).

    The outlines of the free floor are traced and straightened (Douglas-Peucker, 1.5 px); each
    straight piece of at least 10 px votes with its length for its direction, four times the angle
    on the unit circle, so that a wall and the walls square to it vote alike. The peak of the
    votes (1 degree bins, smoothed) is refined by the length-weighted mean of the votes near it,
    and, for a building at an angle, to a hundredth of a degree by the angle at which the border
    pixels of the floor, projected across both axes, pile up most sharply.
    """
    contours, _ = cv2.findContours(np.ascontiguousarray(free, dtype=np.uint8), cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
    pieces = [
        np.roll(a, -1, axis=0) - a
        for a in (cv2.approxPolyDP(c, 1.5, True).reshape(-1, 2).astype(np.float64) for c in contours if len(c) >= 4)
    ]
    if not pieces:
        return 0.0
    d = np.vstack(pieces)
    length = np.hypot(d[:, 0], d[:, 1])
    keep = length >= 10
    if not keep.any():
        return 0.0
    d, length = d[keep], length[keep]
    a4 = np.mod(np.arctan2(d[:, 1], d[:, 0]) * 4, 2 * np.pi)
    bins = 360
    votes = np.bincount((a4 / (2 * np.pi) * bins).astype(np.int64) % bins, weights=length, minlength=bins)
    kernel = np.exp(-0.5 * (np.arange(-4, 5) / 1.5) ** 2)
    smooth = np.convolve(np.r_[votes[-4:], votes, votes[:4]], kernel, mode="same")[4:-4]
    centre = (int(np.argmax(smooth)) + 0.5) / bins * 2 * np.pi
    off = np.angle(np.exp(1j * (a4 - centre)))
    near = np.abs(off) < 3 * 2 * np.pi / bins
    centre += float(np.angle(np.sum(length[near] * np.exp(1j * off[near]))))
    angle = float(np.angle(np.exp(1j * centre))) / 4  # in [-pi/4, pi/4)
    if abs(math.degrees(angle)) < SNAP_DEG:
        return 0.0
    # Refined to a hundredth of a degree: the angle at which the border pixels of the floor,
    # projected across each of the two axes, pile up most sharply (a wall is one bin then).
    rows, cols = np.nonzero(free & ~cv2.erode(free.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool))
    x, y = cols.astype(np.float64), rows.astype(np.float64)

    def sharpness(a: float) -> float:
        c, s = math.cos(a), math.sin(a)
        total = 0.0
        for proj in (x * c + y * s, -x * s + y * c):
            counts = np.bincount(np.floor(proj - proj.min()).astype(np.int64))
            total += float(np.dot(counts, counts))
        return total

    for step, span in ((math.radians(0.1), 10), (math.radians(0.01), 10)):
        angle = max((angle + k * step for k in range(-span, span + 1)), key=sharpness)
    return angle


def turned_outline(grid: GridMap, reachable: npt.NDArray[np.bool_], radius_px: float, angle: float) -> MultiPolygon:
    """The reachable pixels of a building whose walls run at ``angle`` (an image angle, radians)
    as polygons in world metres: traced, straightened within about a pixel of them
    (:data:`STRAIGHT_OUT_PX`, :data:`STRAIGHT_IN_PX`), laid along the building's axes where they
    fit, and kept off the squares of the pixels nearer to the walls than ``radius_px`` minus one
    (the judge's collision)."""
    dist = wall_distance_px(grid.free)
    unsafe = _Unsafe(grid, reachable, dist, radius_px)
    polys = straight_polygons(grid, _bridged(reachable, dist), STRAIGHT_OUT_PX, STRAIGHT_IN_PX, angle, unsafe)
    return _off_walls(grid, polys, unsafe)


def _bridged(mask: npt.NDArray[np.bool_], distance_px: npt.NDArray[np.float32]) -> npt.NDArray[np.bool_]:
    """``mask`` with one more pixel in every 2 x 2 block whose two pixels of the mask meet only at
    a corner (the one of the other two farther from the walls), so that the union of the pixel
    squares is connected wherever the mask is 8-connected."""
    out = mask.copy()
    a, b, c, d = mask[:-1, :-1], mask[:-1, 1:], mask[1:, :-1], mask[1:, 1:]
    rows, cols = np.nonzero(a & d & ~b & ~c)
    pick = distance_px[rows, cols + 1] >= distance_px[rows + 1, cols]
    out[rows[pick], cols[pick] + 1] = True
    out[rows[~pick] + 1, cols[~pick]] = True
    rows, cols = np.nonzero(b & c & ~a & ~d)
    pick = distance_px[rows, cols] >= distance_px[rows + 1, cols + 1]
    out[rows[pick], cols[pick]] = True
    out[rows[~pick] + 1, cols[~pick] + 1] = True
    return out


def straighten(ring: npt.NDArray[np.float64], out_m: float, in_m: float) -> npt.NDArray[np.int64]:
    """Indices of the points of a closed ring (interior on its left) kept as the vertices of a
    ring of straight chords: every point skipped lies at most ``out_m`` on the interior side of
    its chord (the chord passes outside it, towards the walls) and at most ``in_m`` on the other.

    Greedy sleeve fitting: from each kept point, the directions a chord may take form a cone that
    every further point narrows (a point ``rho`` away at angle ``phi`` allows ``phi -
    asin(out / rho)`` to ``phi + asin(in / rho)``); the chord ends at the last point whose own
    direction lay in the cone of the points before it, and the next chord starts there. Linear in
    the points for walls at any angle, with ragged scans straightened within the corridor.
    """
    n = len(ring)
    if n < 4:
        return np.arange(n)
    xs, ys = ring[:, 0].tolist(), ring[:, 1].tolist()
    keep = [0]
    i = 0
    two_pi = 2 * math.pi
    while True:
        lo, hi = -math.inf, math.inf
        ref: float | None = None
        last = i + 1
        ox, oy = xs[i], ys[i]
        for j in range(i + 1, n + 1):
            k = j if j < n else 0
            dx, dy = xs[k] - ox, ys[k] - oy
            rho = math.hypot(dx, dy)
            if rho <= 1e-12:
                last = j
                continue
            phi = math.atan2(dy, dx)
            if ref is None:
                ref = phi
            else:
                phi = ref + (phi - ref + math.pi) % two_pi - math.pi
            if lo <= phi <= hi:
                last = j
            a = math.asin(out_m / rho) if rho > out_m else math.pi / 2
            b = math.asin(in_m / rho) if rho > in_m else math.pi / 2
            lo = max(lo, phi - a)
            hi = min(hi, phi + b)
            if lo > hi:
                break
        if last >= n:
            break
        keep.append(last)
        i = last
    return np.asarray(keep, dtype=np.int64)


class _Unsafe:
    """The centres of the pixels nearer to the walls than the robot radius minus a pixel (the
    judge reads a point at its nearest pixel, so a path must keep out of their squares), near
    the reachable pixels, on a grid of buckets for lookups along a wall."""

    def __init__(
        self, grid: GridMap, reachable: npt.NDArray[np.bool_], distance_px: npt.NDArray[np.float32], radius_px: float
    ) -> None:
        d2 = np.rint(distance_px.astype(np.float64) ** 2)
        k = 2 * int(math.ceil(radius_px)) + 3
        near = cv2.dilate(reachable.astype(np.uint8), np.ones((k, k), np.uint8)).astype(bool)
        self.mask = near & (d2 < (radius_px - 1.0) ** 2)
        rows, cols = np.nonzero(self.mask)
        self.xy = grid.pixel_to_world(cols, rows)
        self.half = grid.resolution_m_per_px / 2
        self.cell = 8 * grid.resolution_m_per_px
        keys = np.floor(self.xy / self.cell).astype(np.int64)
        order = np.lexsort((keys[:, 1], keys[:, 0]))
        self.xy, keys = self.xy[order], keys[order]
        self.buckets: dict[tuple[int, int], npt.NDArray[np.float64]] = {}
        if len(keys):
            cut = np.flatnonzero(np.any(np.diff(keys, axis=0) != 0, axis=1)) + 1
            for part in np.split(np.arange(len(keys)), cut):
                self.buckets[(int(keys[part[0], 0]), int(keys[part[0], 1]))] = self.xy[part]

    def near(self, lo: npt.NDArray[np.float64], hi: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        a = np.floor(lo / self.cell).astype(np.int64)
        b = np.floor(hi / self.cell).astype(np.int64)
        parts = [
            self.buckets[(i, j)] for i in range(a[0], b[0] + 1) for j in range(a[1], b[1] + 1) if (i, j) in self.buckets
        ]
        return np.concatenate(parts) if parts else np.empty((0, 2))

    def least_offset(self, seg: npt.NDArray[np.float64], wx: float, wy: float) -> float:
        """The least offset (along the interior normal ``(-wy, wx)``) of a line along ``(wx, wy)``
        beside the traced points ``seg`` that keeps it out of every unsafe pixel's square beside
        them (-inf: none there)."""
        pad = 3 * 2 * self.half
        q = self.near(seg.min(axis=0) - pad, seg.max(axis=0) + pad)
        if len(q) == 0:
            return -math.inf
        nx, ny = -wy, wx
        t = q[:, 0] * wx + q[:, 1] * wy
        ts = seg[:, 0] * wx + seg[:, 1] * wy
        off = q[:, 0] * nx + q[:, 1] * ny
        so = seg[:, 0] * nx + seg[:, 1] * ny
        reach = self.half * (abs(wx) + abs(wy))  # a square's half extent along the line
        beside = (t >= ts.min() - reach) & (t <= ts.max() + reach) & (off <= so.max() + 1e-9)
        if not beside.any():
            return -math.inf
        return float((off[beside] + self.half * (abs(nx) + abs(ny))).max())


def _square_up(
    xy: npt.NDArray[np.float64],
    keep: npt.NDArray[np.int64],
    angle_world: float,
    out_m: float,
    in_m: float,
    step_m: float,
    unsafe: _Unsafe | None = None,
) -> npt.NDArray[np.float64]:
    """The straightened ring (the points ``xy[keep]`` of the traced ring ``xy``) with every chord
    whose traced points fit a band of the same ``out_m``/``in_m`` along the building's axes
    (``angle_world`` and square to it) laid exactly along them, in the middle of that band; the
    others stay as they are. Corners are where consecutive lines meet; two lines that are parallel
    or nearly so are joined by a step at the traced point between them. So the rooms of a building
    at any angle become rectangles (one cell each, swept along their walls), not quadrilaterals a
    hair off square."""
    n = len(xy)
    m = len(keep)
    if m < 3:
        return xy[keep]
    ux, uy = math.cos(angle_world), math.sin(angle_world)
    axes = ((ux, uy), (-uy, ux), (-ux, -uy), (uy, -ux))
    cos20 = math.cos(math.radians(20))

    def points(i: int, j: int) -> npt.NDArray[np.float64]:
        return xy[np.arange(i, j + 1) % n] if j > i else xy[np.r_[np.arange(i, n), np.arange(0, j + 1)]]

    def band(seg: npt.NDArray[np.float64], w: int) -> float | None:
        wx, wy = axes[w]
        nx, ny = -wy, wx  # the interior side: left of the direction
        off = seg[:, 0] * nx + seg[:, 1] * ny
        lo, hi = float(off.max()) - out_m, float(off.min()) + in_m
        return (lo + hi) / 2 if lo <= hi else None

    # Per chord: its first and last traced point, and the axis it lies along (-1: none).
    runs: list[list[int]] = []
    for k in range(m):
        i, j = int(keep[k]), int(keep[(k + 1) % m])
        seg = points(i, j)
        d = seg[-1] - seg[0]
        ln = math.hypot(d[0], d[1])
        axis = -1
        if ln > 0:
            for w, (wx, wy) in enumerate(axes):
                # a short chord (a jamb's end, a step) is taken along the nearest axis
                if wx * d[0] + wy * d[1] >= ln * (cos20 if ln > step_m * 5 / 3 else math.cos(math.pi / 4) - 1e-9):
                    axis = w if band(seg, w) is not None else -1
                    break
        runs.append([i, j, axis])
    # Consecutive chords along one axis whose points fit one band are one line (the sleeve ends a
    # chord at a staircase's step that the band absorbs).
    merged: list[list[int]] = []
    for run in runs:
        if (
            merged
            and run[2] >= 0
            and merged[-1][2] == run[2]
            and band(points(merged[-1][0], run[1]), run[2]) is not None
        ):
            merged[-1][1] = run[1]
        else:
            merged.append(run)
    if (
        len(merged) > 1
        and merged[0][2] >= 0
        and merged[0][2] == merged[-1][2]
        and band(points(merged[-1][0], merged[0][1]), merged[0][2]) is not None
    ):
        merged[0][0] = merged[-1][0]
        merged.pop()
    if len(merged) < 3:
        return xy[keep]
    m = len(merged)
    keep = np.asarray([r[0] for r in merged], dtype=np.int64)
    lines: list[tuple[float, float, float, float]] = []  # a point on it and its unit direction
    for i, j, axis in merged:
        seg = points(i, j)
        if axis >= 0:
            wx, wy = axes[axis]
            o = band(seg, axis)
            assert o is not None
            if unsafe is not None:  # no nearer to the walls than the judge allows
                o = max(o, unsafe.least_offset(seg, wx, wy))
            lines.append((-wy * o, wx * o, wx, wy))
        else:
            d = seg[-1] - seg[0]
            ln = math.hypot(d[0], d[1]) or 1.0
            lines.append((float(seg[0][0]), float(seg[0][1]), d[0] / ln, d[1] / ln))
    pts: list[tuple[float, float]] = []
    for k in range(m):
        ax, ay, adx, ady = lines[k - 1]
        bx, by, bdx, bdy = lines[k]
        px, py = float(xy[keep[k]][0]), float(xy[keep[k]][1])
        den = adx * bdy - ady * bdx
        corner = None
        if abs(den) > math.sin(math.radians(10)):
            t = ((bx - ax) * bdy - (by - ay) * bdx) / den
            cx, cy = ax + t * adx, ay + t * ady
            if math.hypot(cx - px, cy - py) <= step_m:
                corner = (cx, cy)
        if corner is not None:
            pts.append(corner)
        else:  # a step: the traced point's feet on both lines
            ta = (px - ax) * adx + (py - ay) * ady
            tb = (px - bx) * bdx + (py - by) * bdy
            pts.append((ax + ta * adx, ay + ta * ady))
            pts.append((bx + tb * bdx, by + tb * bdy))
    out = np.asarray(pts, dtype=np.float64)
    keep_pt = np.ones(len(out), bool)
    keep_pt[1:] = np.hypot(*(np.diff(out, axis=0)).T) > 1e-9
    return out[keep_pt]


def _area2(xy: npt.NDArray[np.float64]) -> float:
    """Twice the signed area of a ring (counter-clockwise positive)."""
    return float(np.sum(xy[:, 0] * np.roll(xy[:, 1], -1) - np.roll(xy[:, 0], -1) * xy[:, 1]))


def straight_polygons(
    grid: GridMap, mask: npt.NDArray[np.bool_], out_px: float, in_px: float, angle: float, unsafe: _Unsafe | None = None
) -> MultiPolygon:
    """The outline of ``mask`` a quarter pixel beyond the centres of its border pixels (traced on
    the mask scaled up two times, so that a strip one pixel wide keeps half a pixel of width),
    straightened by :func:`straighten` (``out_px`` beyond that line, ``in_px`` inside), as
    polygons in world metres."""
    m = np.ascontiguousarray(mask, dtype=np.uint8)
    up = cv2.resize(m, None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST)
    contours, hierarchy = cv2.findContours(up, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    if hierarchy is None:
        return MultiPolygon()
    res = grid.resolution_m_per_px
    x0, y0 = grid.origin_m
    h = m.shape[0]

    def ring(i: int, interior_left: bool) -> npt.NDArray[np.float64] | None:
        c = contours[i].reshape(-1, 2).astype(np.float64)
        if len(c) < 3:
            return None
        xy = np.column_stack([x0 + (c[:, 0] + 0.5) / 2 * res, y0 + (h - (c[:, 1] + 0.5) / 2) * res])
        area2 = _area2(xy)
        if (area2 > 0) != interior_left:
            xy = xy[::-1]
        # start at a corner: the lowest, then leftmost point
        s0 = int(np.lexsort((xy[:, 0], xy[:, 1]))[0])
        xy = np.roll(xy, -s0, axis=0)
        kept = _square_up(
            xy, straighten(xy, out_px * res, in_px * res), -angle, out_px * res, in_px * res, 3 * res, unsafe
        )
        # A small hole (a pillar, a table's leg) can straighten to a sliver or a line: it keeps
        # its traced outline.
        if len(kept) < 3 or abs(_area2(kept)) < 0.5 * abs(area2):
            return xy
        return kept

    polys = [
        shapely.make_valid(Polygon(shell, holes))
        for shell, holes in traced_rings(np.asarray(hierarchy, dtype=np.int32), ring)
    ]
    geom = shapely.union_all(polys) if len(polys) > 1 else (polys[0] if polys else MultiPolygon())
    parts = [g for g in shapely.get_parts(geom) if isinstance(g, Polygon) and g.area > 0]
    return MultiPolygon(parts)


def off_walls(grid: GridMap, polys: MultiPolygon, reachable: npt.NDArray[np.bool_], radius_px: float) -> MultiPolygon:
    """``polys`` (the outline of the ``reachable`` pixels, moved by some simplification) without
    the squares of the pixels nearer to the walls than ``radius_px`` minus one."""
    return _off_walls(grid, polys, _Unsafe(grid, reachable, wall_distance_px(grid.free), radius_px))


def _off_walls(grid: GridMap, polys: MultiPolygon, unsafe_px: _Unsafe) -> MultiPolygon:
    """``polys`` without the squares of the pixels nearer to the walls than the robot radius minus
    a pixel (the judge's collision: a point is read at its nearest pixel), among those within a
    robot's width of the reachable pixels. The straightened outline crosses a corner of such a
    square here and there, on walls near 45 degrees; the rest is left as it is."""
    unsafe = unsafe_px.mask
    if not unsafe.any() or not polys.geoms:
        return polys
    geom = shapely.union_all(list(polys.geoms))
    # Candidates: the pixels whose centre a raster of the polygons covers, and those their edges
    # pass through (sampled every tenth of a pixel); each is then decided exactly.
    h_px, w_px = unsafe.shape
    res = grid.resolution_m_per_px
    x0, y0 = grid.origin_m
    filled = np.zeros((h_px, w_px), np.uint8)
    touched = np.zeros((h_px, w_px), bool)
    for poly in polys.geoms:
        rings = [np.asarray(poly.exterior.coords), *(np.asarray(r.coords) for r in poly.interiors)]
        px = [np.column_stack([(c[:, 0] - x0) / res, h_px - (c[:, 1] - y0) / res]) for c in rings]  # pixel-edge units
        pts = [np.round((c - 0.5) * 16).astype(np.int32) for c in px]
        cv2.fillPoly(filled, pts[:1], 1, lineType=cv2.LINE_8, shift=4)
        if len(pts) > 1:
            cv2.fillPoly(filled, pts[1:], 0, lineType=cv2.LINE_8, shift=4)
        for c in px:
            a_, b_ = c[:-1], c[1:]
            steps = np.maximum(np.ceil(np.hypot(*(b_ - a_).T) * 10).astype(np.int64), 1)
            t = np.concatenate([np.arange(k + 1) / k for k in steps.tolist()])
            seg = np.repeat(np.arange(len(a_)), steps + 1)
            q = a_[seg] + (b_ - a_)[seg] * t[:, None]
            cc = np.clip(np.floor(q[:, 0]).astype(np.int64), 0, w_px - 1)
            rr = np.clip(np.floor(q[:, 1]).astype(np.int64), 0, h_px - 1)
            touched[rr, cc] = True
    rows, cols = np.nonzero(unsafe & (touched | filled.astype(bool)))
    if len(rows) == 0:
        return polys
    xy = grid.pixel_to_world(cols, rows)
    hit = np.ones(len(xy), bool)
    h = grid.resolution_m_per_px / 2
    touching = shapely.box(xy[hit, 0] - h, xy[hit, 1] - h, xy[hit, 0] + h, xy[hit, 1] + h)
    over = shapely.area(shapely.intersection(touching, geom)) > 1e-12
    if not over.any():
        return polys
    geom = shapely.make_valid(shapely.difference(geom, shapely.union_all(touching[over])))
    return MultiPolygon([g for g in shapely.get_parts(geom) if isinstance(g, Polygon) and g.area > 0])
