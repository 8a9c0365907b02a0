"""Configuration space: where the centre of the robot's disc can be.

A pixel belongs to the configuration space when the ``(2k + 1)``-pixel square around it is free,
``k = ceil(r / res)``; the polygon is the union of those pixels' squares, so its boundary is at
least ``r`` from every wall (exactly ``r`` along axis-aligned walls when ``r / res`` is whole).
The square circumscribes the robot's disc: it is conservative by at most ``(sqrt(2) - 1) r`` at
obstacle corners and slanted walls, and it keeps the space rectilinear on rectilinear buildings,
so the cell decomposition needs no cuts around rounded door jambs (a disc leaves four quarter
circles at every door, each a handful of extra cells). A strip one pixel wide is kept: a straight
door of clear width ``w`` passes exactly when ``w > 2 r``, to the pixel (a 0.9 m door passes a
0.8 m robot, a 0.8 m door does not); a slanted door needs up to ``sqrt(2)`` times as much.

The reachable region is the 4-connected component that holds the start; it is also returned as a
shapely polygon with holes, in world metres, simplified by at most ``SIMPLIFY_PX`` pixels
(one-pixel staircases of diagonal walls become straight edges).

What the robot's disc can really reach and sweep, by the project's definitions (the same as the
mission judge's), is :func:`disc_floor`; the plan's coverage is measured against it, and
:func:`floor_report` tells which passages narrower than the robot cut floor off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import MultiPolygon, Point, Polygon
from shapely.geometry.polygon import orient
from shapely.ops import nearest_points

from planners.errors import MapContentError, StationError, positive_number
from planners.maps import GridMap

__all__ = ["ConfigSpace", "UnreachableRegion", "build_cspace", "disc_floor", "disc_kernel", "beyond", "within", "wall_distance_px", "disc_space", "floor_report", "FloorReport", "Passage", "SIMPLIFY_PX", "START_SEARCH_M"]

SIMPLIFY_PX = 0.5
"""Douglas-Peucker tolerance of the polygon outline, pixels: one-pixel staircases become straight."""

STRAIGHT_OUT_PX, STRAIGHT_IN_PX = 1.0, 0.45
"""A building at an angle, whose walls are staircases of pixels of every length: its outline runs a
quarter pixel beyond the centres of the reachable pixels at its border, straightened by at most
these many pixels outwards (towards the walls) and inwards. Narrower, the walls' staircases stay
as notches, each a cut and a sliver cell; wider outwards, the outline would reach pixels nearer to
the walls than the judge allows (at 45 degrees: 1.06 px past the reachable centres); wider
inwards, the sweep misses the row of floor next to the walls."""

START_SEARCH_M = 1.0
"""A station too close to a wall starts the robot at the nearest free point within this distance."""


@dataclass(frozen=True)
class UnreachableRegion:
    """A part of the configuration space that the robot cannot reach from the start."""

    centroid_m: tuple[float, float]
    area_m2: float


@dataclass(frozen=True, eq=False)
class ConfigSpace:
    """The robot's configuration space on a map."""

    grid: GridMap
    robot_radius_m: float
    clearance_px: int
    """Free pixels needed on every side of the centre pixel (``k``)."""
    mask: npt.NDArray[np.bool_]
    """Every pixel where the robot's centre can be, reachable or not."""
    reachable_mask: npt.NDArray[np.bool_]
    """The pixels of the component that holds the start."""
    polygon: Polygon
    """The reachable region in world metres (exterior counter-clockwise, holes clockwise)."""
    start_m: tuple[float, float]
    start_station: int | None
    """Index of the station the robot starts at, ``None`` for an explicit start."""
    unreachable: tuple[UnreachableRegion, ...]
    stations_reachable: tuple[bool, ...]
    """Per station, whether the robot can reach it from the start: the configuration-space pixel
    nearest to it, within :data:`START_SEARCH_M`, is reachable."""
    station_stands_m: tuple[tuple[float, float] | None, ...] = ()
    """Per station, where the robot stands to unload there (the station itself, or the nearest
    reachable point within :data:`START_SEARCH_M` when the station is too close to a wall);
    None for a station it cannot reach."""

    @property
    def area_m2(self) -> float:
        return float(self.polygon.area)

    @cached_property
    def wall_distance_px(self) -> npt.NDArray[np.float32]:
        """Per pixel, the distance from its centre to the nearest wall pixel's centre, in pixels
        (worked out when first asked for: the reports need it, the plan does not)."""
        return wall_distance_px(self.grid.free)


SNAP_DEG = 0.5
"""A building whose walls lie within this of the image axes is planned as an upright one."""


def wall_direction(free: npt.NDArray[np.bool_]) -> float:
    """The direction of most of a building's walls, modulo 90 degrees, as an angle of the image
    (columns right, rows down) in radians in ``[-pi/4, pi/4)``; 0 for a building whose walls run
    along the image's axes (within :data:`SNAP_DEG`).

    The outlines of the free floor are traced and straightened (Douglas-Peucker, 1.5 px); each
    straight piece of at least 10 px votes with its length for its direction, four times the angle
    on the unit circle, so that a wall and the walls square to it vote alike. The peak of the
    votes (1 degree bins, smoothed) is refined by the length-weighted mean of the votes near it.
    """
    contours, _ = cv2.findContours(np.ascontiguousarray(free, dtype=np.uint8), cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
    pieces = [np.roll(a, -1, axis=0) - a for a in (cv2.approxPolyDP(c, 1.5, True).reshape(-1, 2).astype(np.float64)
                                                   for c in contours if len(c) >= 4)]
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


def erode_square(free: npt.NDArray[np.bool_], radius_px: float, angle: float) -> npt.NDArray[np.bool_]:
    """Pixels whose square of half-side ``radius_px``, turned by ``angle`` (radians, image
    coordinates), holds no wall pixel's centre; outside the image is wall. Upright, it is
    :func:`erode_free` with ``k = ceil(radius_px)``."""
    k = int(math.ceil(radius_px * math.sqrt(2) - 1e-9))
    dy, dx = np.mgrid[-k : k + 1, -k : k + 1]
    c, s = math.cos(angle), math.sin(angle)
    u, v = dx * c + dy * s, -dx * s + dy * c
    lim = radius_px + 1e-9
    kernel = ((np.abs(u) <= lim) & (np.abs(v) <= lim)).astype(np.uint8)
    padded = np.pad(free.astype(np.uint8), k + 1, constant_values=0)
    padded = cv2.erode(padded, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return padded[k + 1 : -(k + 1), k + 1 : -(k + 1)].astype(bool)


def erode_free(free: npt.NDArray[np.bool_], k: int) -> npt.NDArray[np.bool_]:
    """Pixels whose ``(2k+1)``-square neighbourhood is all free; outside the image is wall."""
    padded = np.pad(free.astype(np.uint8), k + 1, constant_values=0)
    if k > 0:
        kernel = np.ones((2 * k + 1, 2 * k + 1), np.uint8)
        padded = cv2.erode(padded, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    out = padded[k + 1 : -(k + 1), k + 1 : -(k + 1)].astype(bool)
    return out


def wall_distance_px(free: npt.NDArray[np.bool_]) -> npt.NDArray[np.float32]:
    """Per pixel, the distance from its centre to the nearest wall pixel's centre, in pixels
    (exact Euclidean; outside the image is wall, so a border pixel is 1 from it)."""
    padded = np.pad(free.astype(np.uint8), 1, constant_values=0)
    return cv2.distanceTransform(padded, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1]


def disc_space(distance_px: npt.NDArray[np.float32], radius_px: float) -> npt.NDArray[np.bool_]:
    """Pixels whose centre is more than ``radius_px`` from every wall pixel's centre.

    The distances are square roots of whole numbers of square pixels; for those within float32's
    rounding of the radius their rounded squares decide, so that rounding never decides a pixel
    that lies exactly at the radius."""
    out = distance_px > radius_px
    near = np.abs(distance_px - np.float32(radius_px)) <= 1e-3 * max(radius_px, 1.0)
    if near.any():
        d2 = np.rint(distance_px[near].astype(np.float64) ** 2)
        out[near] = d2 > radius_px * radius_px + 1e-9
    return out


def disc_kernel(radius_px: float) -> npt.NDArray[np.uint8]:
    """The pixel offsets at most ``radius_px`` from the centre (whole numbers of square pixels
    against the radius squared), as a structuring element."""
    k = int(math.floor(radius_px + 1e-9))
    dy, dx = np.mgrid[-k : k + 1, -k : k + 1]
    return ((dx * dx + dy * dy) <= radius_px * radius_px + 1e-9).astype(np.uint8)


def beyond(free: npt.NDArray[np.bool_], radius_px: float) -> npt.NDArray[np.bool_]:
    """Pixels whose centre is more than ``radius_px`` from every wall pixel's centre (outside the
    image is wall): an erosion by :func:`disc_kernel`, the same pixels as :func:`disc_space` of
    the walls' distance transform, twenty times faster."""
    k = int(math.floor(radius_px + 1e-9)) + 1
    padded = np.pad(free.astype(np.uint8), k, constant_values=0)
    return cv2.erode(padded, disc_kernel(radius_px), borderType=cv2.BORDER_CONSTANT, borderValue=0)[k:-k, k:-k].astype(bool)


def within(mask: npt.NDArray[np.bool_], radius_px: float) -> npt.NDArray[np.bool_]:
    """Pixels whose centre is at most ``radius_px`` from the centre of a pixel of ``mask``."""
    return cv2.dilate(mask.astype(np.uint8), disc_kernel(radius_px), borderType=cv2.BORDER_CONSTANT, borderValue=0).astype(bool)


def disc_floor(grid: GridMap, robot_radius_m: float) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    """The floor a disc of ``robot_radius_m`` can reach and can sweep, by the project's
    definitions (the same as the mission judge's): ``(reachable, coverable)``.

    - reachable: pixels whose centre is more than the radius from every wall pixel's centre, in
      the 8-connected components that hold the reachable pixel nearest a station (within
      :data:`START_SEARCH_M` of it);
    - coverable: free pixels whose centre is at most the radius from a reachable pixel's centre.

    The plan itself works on a square around the disc (see the module's docstring), which reaches
    less along slanted walls; this is what its coverage is measured against.
    """
    res = grid.resolution_m_per_px
    r_px = positive_number("robot_radius_m", robot_radius_m) / res
    space = beyond(grid.free, r_px)
    _, labels = cv2.connectedComponents(space.astype(np.uint8), connectivity=8)
    keep: set[int] = set()
    reach = int(math.ceil(START_SEARCH_M / res))
    for col, row in grid.world_to_index(np.asarray(grid.stations_m, dtype=np.float64).reshape(-1, 2)):
        r0, c0 = max(int(row) - reach, 0), max(int(col) - reach, 0)
        rows, cols = np.nonzero(space[r0 : max(int(row) + reach + 1, 0), c0 : max(int(col) + reach + 1, 0)])
        if len(rows) == 0:
            continue
        d2 = (cols + c0 - col) ** 2 + (rows + r0 - row) ** 2
        i = int(np.argmin(d2))  # ties: the first in row-major order, as over the whole image
        if d2[i] * res**2 <= START_SEARCH_M**2 + 1e-9:
            keep.add(int(labels[rows[i] + r0, cols[i] + c0]))
    lut = np.zeros(int(labels.max()) + 1, bool)
    lut[sorted(keep)] = True
    reachable = lut[labels] & space
    return reachable, within(reachable, r_px) & grid.free


@dataclass(frozen=True)
class Passage:
    """A passage too narrow for the robot, with floor behind it that the plan cannot sweep."""

    at_m: tuple[float, float]
    """Its narrowest point (where the walls on either side are farthest apart)."""
    clear_width_m: float
    """The clear width there, to a pixel: the free pixels across it."""
    floor_m2: float
    """The free floor behind it that the robot cannot sweep."""


@dataclass(frozen=True)
class FloorReport:
    """What the robot cannot reach of a map's free floor, by the project's definitions."""

    free_m2: float
    coverable_m2: float
    """By :func:`disc_floor`: the floor a disc of the robot's radius sweeps from the stations."""
    plan_coverable_m2: float
    """The floor within the robot radius of the plan's reachable space (it works on the square
    around the disc, which reaches less along slanted walls and through slanted doors)."""
    passages: tuple[Passage, ...]
    """The passages narrower than the robot, largest floor behind first; only those with at
    least :data:`PASSAGE_MIN_M2` behind them."""

    @property
    def unreachable_share(self) -> float:
        """Free floor that is not coverable, over free floor."""
        return 1.0 - self.coverable_m2 / self.free_m2 if self.free_m2 > 0 else 0.0


PASSAGE_MIN_M2 = 1.0
"""Floor behind a narrow passage that is worth a line of the report."""

UNREACHABLE_WARN = 0.05
"""An unreachable share above this deserves a warning."""


def _gap_px(free: npt.NDArray[np.bool_], row: int, col: int, d2: int) -> int:
    """The free pixels across the gap at a pixel ``d2`` square pixels from the nearest wall pixel:
    from that wall pixel, straight through the pixel, to the first wall pixel beyond."""
    h, w = free.shape
    d = math.sqrt(d2)
    k = int(math.ceil(d)) + 1
    best: tuple[int, int] | None = None
    for dr in range(-k, k + 1):
        for dc in range(-k, k + 1):
            if dr * dr + dc * dc == d2:
                r, c = row + dr, col + dc
                if not (0 <= r < h and 0 <= c < w) or not free[r, c]:
                    best = (r, c)
                    break
        if best is not None:
            break
    if best is None:
        return max(int(round(2 * d - 1)), 0)
    ur, uc = (row - best[0]) / d, (col - best[1]) / d
    step = 1
    while True:
        r, c = int(round(best[0] + ur * step)), int(round(best[1] + uc * step))
        if not (0 <= r < h and 0 <= c < w) or not free[r, c]:
            return step - 1
        step += 1


def floor_report(cs: "ConfigSpace") -> FloorReport:
    """The free floor the plan cannot sweep, and the passages that cut it off.

    Floor behind a passage: a connected region (8-connected, at least :data:`PASSAGE_MIN_M2`) of
    free pixels farther than the robot radius from every pixel of the plan's reachable space. Its
    passage is where it touches the swept floor: of the pixels there, the one farthest from the
    walls; a pixel ``d`` from the nearest wall pixel's centre lies in a gap of at least
    ``2 d - 1`` free pixels, which is the clear width reported.
    """
    grid = cs.grid
    res = grid.resolution_m_per_px
    r_px = cs.robot_radius_m / res
    px_m2 = res * res
    _, coverable = disc_floor(grid, cs.robot_radius_m)
    swept = within(cs.reachable_mask, r_px) & grid.free
    behind = grid.free & ~swept
    n, labels, stats, _ = cv2.connectedComponentsWithStats(behind.astype(np.uint8), connectivity=8)
    big = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] * px_m2 >= PASSAGE_MIN_M2 - 1e-9]
    passages = []
    # The passage of a region is its widest way out: the highest level of wall distance at which
    # pixels at least that far from the walls still join it to the robot's space. Levels are the
    # distances a pixel can have (square roots of whole numbers), from the robot radius down.
    pad = int(math.ceil(2 * r_px + 1.0 / res))
    margin = int(math.ceil(r_px)) + 2  # walls farther from the window than this do not change its levels
    h, w = grid.free.shape
    top = int(math.floor(r_px * r_px + 1e-9))
    for i in big:
        # Looked for in the region's box grown by a robot's width and a metre: a way out leads
        # to the robot's space nearby.
        x0, y0, bw, bh = (int(v) for v in stats[i, :4])
        r0, r1, c0, c1 = max(y0 - pad, 0), min(y0 + bh + pad, h), max(x0 - pad, 0), min(x0 + bw + pad, w)
        region = labels[r0:r1, c0:c1] == i
        inside = cs.reachable_mask[r0:r1, c0:c1]
        q0, q1, p0, p1 = max(r0 - margin, 0), min(r1 + margin, h), max(c0 - margin, 0), min(c1 + margin, w)
        # outside the image is wall; a window's edge inside it is not
        sub = np.pad(grid.free[q0:q1, p0:p1], ((int(q0 > 0), int(q1 < h)), (int(p0 > 0), int(p1 < w))), mode="edge")
        sub = np.pad(sub, 1, constant_values=False)
        dist = cv2.distanceTransform(sub.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        oy, ox = 1 + int(q0 > 0) + (r0 - q0), 1 + int(p0 > 0) + (c0 - p0)
        win = np.rint(dist[oy : oy + (r1 - r0), ox : ox + (c1 - c0)].astype(np.float64) ** 2)
        found = None
        for level2 in range(top, 0, -1):
            _, lab_t = cv2.connectedComponents((win >= level2).astype(np.uint8), connectivity=8)
            joined = np.intersect1d(lab_t[region & (win >= level2)], lab_t[inside])
            joined = joined[joined > 0]
            if len(joined):
                found = level2, np.isin(lab_t, joined) & (win == level2) & ~inside
                break
        area = round(float(stats[i, cv2.CC_STAT_AREA]) * px_m2, 3)
        if found is None or not found[1].any():
            continue  # walled off: no passage at all (it shows in the unreachable share)
        # The narrowest point: of that level's pixels on the way out that the robot cannot sweep,
        # the one nearest the swept floor (the door's mouth, not the rim of a room).
        out = found[1] & ~swept[r0:r1, c0:c1]
        rows, cols = np.nonzero(out if out.any() else found[1])
        near = cv2.distanceTransform((~swept[r0:r1, c0:c1]).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        k = int(np.argmin(near[rows, cols]))
        pr, pc = int(rows[k] + r0), int(cols[k] + c0)
        x, y = grid.pixel_to_world(pc, pr)[0]
        gap = _gap_px(grid.free, pr, pc, found[0])
        if gap * res <= 2 * cs.robot_radius_m + 1e-9:  # else the plan's square footprint is at fault, not the building
            passages.append(Passage((round(float(x), 3), round(float(y), 3)), round(gap * res, 3), area))
    passages.sort(key=lambda p: -p.floor_m2)
    return FloorReport(round(float(grid.free.sum()) * px_m2, 3), round(float(coverable.sum()) * px_m2, 3),
                       round(float(swept.sum()) * px_m2, 3), tuple(passages))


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


def _sharpen(ring: npt.NDArray[np.float64], short_m: float) -> npt.NDArray[np.float64]:
    """A closed ring's chamfers undone: where a chord shorter than ``short_m`` joins two longer ones,
    it is replaced by the corner where the lines of those two meet, when that corner lies within
    ``short_m`` of both its ends (the tracing cuts every corner of the pixels by a quarter pixel;
    a right angle cut so is two reflex vertices, two cuts, where one will do)."""
    pts = [tuple(p) for p in ring.tolist()]
    changed = True
    while changed and len(pts) >= 5:
        changed = False
        n = len(pts)
        out: list[tuple[float, float]] = []
        i = 0
        skip = set()
        for i in range(n):
            a, b, c, d = pts[i - 1], pts[i], pts[(i + 1) % n], pts[(i + 2) % n]
            if i in skip or (i + 1) % n in skip:
                continue
            bc = math.hypot(c[0] - b[0], c[1] - b[1])
            if bc >= short_m or math.hypot(b[0] - a[0], b[1] - a[1]) < 2 * short_m or math.hypot(d[0] - c[0], d[1] - c[1]) < 2 * short_m:
                continue
            ux, uy = b[0] - a[0], b[1] - a[1]
            vx, vy = d[0] - c[0], d[1] - c[1]
            den = ux * vy - uy * vx
            if abs(den) <= 1e-12 * math.hypot(ux, uy) * math.hypot(vx, vy):
                continue
            t = ((c[0] - a[0]) * vy - (c[1] - a[1]) * vx) / den
            x = (a[0] + t * ux, a[1] + t * uy)
            if math.hypot(x[0] - b[0], x[1] - b[1]) <= short_m and math.hypot(x[0] - c[0], x[1] - c[1]) <= short_m:
                pts[i] = x
                skip.add((i + 1) % n)
                changed = True
        pts = [p for k, p in enumerate(pts) if k not in skip]
    return np.asarray(pts, dtype=np.float64)


class _Unsafe:
    """The centres of the pixels nearer to the walls than the robot radius minus a pixel (the
    judge reads a point at its nearest pixel, so a path must keep out of their squares), near
    the reachable pixels, on a grid of buckets for lookups along a wall."""

    def __init__(self, grid: GridMap, reachable: npt.NDArray[np.bool_], distance_px: npt.NDArray[np.float32], radius_px: float) -> None:
        d2 = np.rint(distance_px.astype(np.float64) ** 2)
        k = 2 * int(math.ceil(radius_px)) + 3
        near = cv2.dilate(reachable.astype(np.uint8), np.ones((k, k), np.uint8)).astype(bool)
        rows, cols = np.nonzero(near & (d2 < (radius_px - 1.0) ** 2))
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
        parts = [self.buckets[(i, j)] for i in range(a[0], b[0] + 1) for j in range(a[1], b[1] + 1) if (i, j) in self.buckets]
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


def _square_up(xy: npt.NDArray[np.float64], keep: npt.NDArray[np.int64], angle_world: float, out_m: float, in_m: float,
               step_m: float, unsafe: "_Unsafe | None" = None) -> npt.NDArray[np.float64]:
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
        if merged and run[2] >= 0 and merged[-1][2] == run[2] and band(points(merged[-1][0], run[1]), run[2]) is not None:
            merged[-1][1] = run[1]
        else:
            merged.append(run)
    if len(merged) > 1 and merged[0][2] >= 0 and merged[0][2] == merged[-1][2] and band(points(merged[-1][0], merged[0][1]), merged[0][2]) is not None:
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


def straight_polygons(grid: GridMap, mask: npt.NDArray[np.bool_], out_px: float, in_px: float, angle: float | None = None,
                      unsafe: _Unsafe | None = None) -> MultiPolygon:
    """The outline of ``mask`` a quarter pixel beyond the centres of its border pixels (traced on
    the mask scaled up two times, so that a strip one pixel wide keeps half a pixel of width),
    straightened by :func:`straighten` (``out_px`` beyond that line, ``in_px`` inside), as
    polygons in world metres."""
    m = np.ascontiguousarray(mask, dtype=np.uint8)
    up = cv2.resize(m, None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST)
    contours, hierarchy = cv2.findContours(up, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    if hierarchy is None:
        return MultiPolygon()
    hier = hierarchy[0]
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
        idx = straighten(xy, out_px * res, in_px * res)
        if angle is not None:
            kept = _square_up(xy, idx, -angle, out_px * res, in_px * res, 3 * res, unsafe)
        else:
            kept = _sharpen(xy[idx], 1.5 * res)
        # A small hole (a pillar, a table's leg) can straighten to a sliver or a line: it keeps
        # its traced outline.
        if len(kept) < 3 or abs(_area2(kept)) < 0.5 * abs(area2):
            return xy
        return kept

    polys = []
    for i, hh in enumerate(hier):
        if hh[3] != -1:
            continue
        shell = ring(i, True)
        if shell is None:
            continue
        holes = []
        child = hh[2]
        while child != -1:
            r = ring(child, False)
            if r is not None:
                holes.append(r)
            child = hier[child][0]
        polys.append(shapely.make_valid(Polygon(shell, holes)))
    geom = shapely.union_all(polys) if len(polys) > 1 else (polys[0] if polys else MultiPolygon())
    parts = [g for g in shapely.get_parts(geom) if isinstance(g, Polygon) and g.area > 0]
    return MultiPolygon(parts)


def _off_walls(grid: GridMap, polys: MultiPolygon, reachable: npt.NDArray[np.bool_], distance_px: npt.NDArray[np.float32],
               radius_px: float) -> MultiPolygon:
    """``polys`` without the squares of the pixels nearer to the walls than the robot radius minus
    a pixel (the judge's collision: a point is read at its nearest pixel), among those within a
    robot's width of the reachable pixels. The straightened outline crosses a corner of such a
    square here and there, on walls near 45 degrees; the rest is left as it is."""
    d2 = np.rint(distance_px.astype(np.float64) ** 2)
    k = 2 * int(math.ceil(radius_px)) + 3
    near = cv2.dilate(reachable.astype(np.uint8), np.ones((k, k), np.uint8)).astype(bool)
    unsafe = near & (d2 < (radius_px - 1.0) ** 2)
    if not unsafe.any() or not polys.geoms:
        return polys
    geom = shapely.union_all(list(polys.geoms))
    # Candidates: the pixels whose centre a raster of the polygons covers, and those their edges
    # pass through (sampled every tenth of a pixel); each is then decided exactly.
    h_px, w_px = reachable.shape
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


def _pinched(mask: npt.NDArray[np.uint8]) -> bool:
    """Whether some 2 x 2 block of ``mask`` holds two pixels that meet only at a corner."""
    a, b, c, d = mask[:-1, :-1], mask[:-1, 1:], mask[1:, :-1], mask[1:, 1:]
    return bool(((a == d) & (b == c) & (a != b)).any())


def mask_to_polygons(grid: GridMap, mask: npt.NDArray[np.bool_], simplify_px: float = SIMPLIFY_PX) -> MultiPolygon:
    """The union of the pixel squares of ``mask`` as polygons in world metres.

    OpenCV traces contours through pixel centres and cuts every concave corner diagonally; on the
    mask scaled up two times, each traced vertex lies a quarter pixel inside the pixel edges, so
    rounding it to the nearest pixel corner gives the exact outline (both ends of a cut corner
    round to the same corner). Staircases of one-pixel steps (diagonal walls) are then simplified
    to straight edges by at most ``simplify_px``.
    """
    m = np.ascontiguousarray(mask, dtype=np.uint8)
    if not m.any():
        return MultiPolygon()
    h = m.shape[0]
    up = cv2.resize(m, None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST)  # every pixel 2 x 2 (as np.repeat, 3 x faster)
    contours, hierarchy = cv2.findContours(up, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE)
    if hierarchy is None:
        return MultiPolygon()
    hier = hierarchy[0]
    res = grid.resolution_m_per_px
    x0, y0 = grid.origin_m

    def ring(i: int) -> npt.NDArray[np.float64] | None:
        c = np.floor((contours[i].reshape(-1, 2) + 0.5) / 2.0 + 0.5)
        keep = np.ones(len(c), bool)
        keep[1:] = np.any(c[1:] != c[:-1], axis=1)
        c = c[keep]
        if len(c) > 1 and np.array_equal(c[0], c[-1]):
            c = c[:-1]
        if len(c) < 3:
            return None
        return np.column_stack([x0 + c[:, 0] * res, y0 + (h - c[:, 1]) * res])

    polys = []
    for i, hh in enumerate(hier):
        if hh[3] != -1:
            continue
        shell = ring(i)
        if shell is None:
            continue
        holes = []
        child = hh[2]
        while child != -1:
            r = ring(child)
            if r is not None:
                holes.append(r)
            child = hier[child][0]
        polys.append(Polygon(shell, holes))
    # Traced rings can only touch themselves or each other where two pixels of the mask meet at a
    # corner alone (a pinch). Without one, the single traced polygon is valid as it is, and GEOS's
    # validity pass (50 ms on a full-size building, twice) is skipped.
    pinched = _pinched(m)
    if pinched or len(polys) > 1:
        geom = shapely.union_all([shapely.make_valid(p) for p in polys]) if len(polys) > 1 else shapely.make_valid(polys[0])
    else:
        geom = polys[0]
    if simplify_px > 0:
        simple = shapely.simplify(geom, simplify_px * res, preserve_topology=True)
        if pinched or len(polys) > 1 or shapely.get_num_coordinates(simple) != shapely.get_num_coordinates(geom):
            simple = shapely.make_valid(simple)
        geom = simple
    parts = [g for g in shapely.get_parts(geom) if isinstance(g, Polygon) and g.area > 0]
    return MultiPolygon(parts)


def _resolve_start(grid: GridMap, mask: npt.NDArray[np.bool_], start_m: tuple[float, float] | None) -> tuple[tuple[int, int], tuple[float, float], int | None]:
    """The start pixel ``(col, row)``, its world point, and the station index it comes from."""
    station: int | None
    if start_m is not None:
        station, point = None, np.asarray(start_m, dtype=np.float64)
    elif grid.start_m is not None:
        station, point = grid.start_station, np.asarray(grid.start_m, dtype=np.float64)
    elif len(grid.stations_m):
        station, point = 0, grid.stations_m[0]
    else:
        raise MapContentError(grid.source, "no unload station to start at (pixel value 100, or cuppe.stations), and no start given", 0)
    if point.shape != (2,) or not np.isfinite(point).all():
        raise StationError(grid.source, f"start {tuple(point.tolist())} is not a finite point", tuple(point.tolist()))
    col, row = (int(v) for v in grid.world_to_index(point)[0])
    reach = int(math.ceil(START_SEARCH_M / grid.resolution_m_per_px))
    what = f"station {station} at ({point[0]:.2f}, {point[1]:.2f}) m" if station is not None else f"start ({point[0]:.2f}, {point[1]:.2f}) m"
    h, w = mask.shape
    if not (0 <= col < w and 0 <= row < h) and not (-reach <= col < w + reach and -reach <= row < h + reach):
        raise StationError(grid.source, f"{what} is outside the map", tuple(point))
    r0, r1 = max(row - reach, 0), min(row + reach + 1, h)
    c0, c1 = max(col - reach, 0), min(col + reach + 1, w)
    window = mask[r0:r1, c0:c1]
    rr, cc = np.nonzero(window)
    if len(rr) == 0:
        raise StationError(
            grid.source,
            f"{what} is walled in: no point within {START_SEARCH_M:g} m where the robot fits",
            tuple(point),
        )
    d2 = (rr + r0 - row) ** 2 + (cc + c0 - col) ** 2
    best = int(np.argmin(d2))
    if d2[best] * grid.resolution_m_per_px**2 > START_SEARCH_M**2 + 1e-9:
        raise StationError(
            grid.source,
            f"{what} is walled in: no point within {START_SEARCH_M:g} m where the robot fits",
            tuple(point),
        )
    pc, pr = int(cc[best] + c0), int(rr[best] + r0)
    if d2[best] == 0:
        world = (float(point[0]), float(point[1]))
    else:
        wp = grid.pixel_to_world(pc, pr)[0]
        world = (float(wp[0]), float(wp[1]))
    return (pc, pr), world, station


def _station_stands(grid: GridMap, mask: npt.NDArray[np.bool_], labels: npt.NDArray[np.int32], lab: int, polygon: Polygon,
                    start: tuple[float, float], start_station: int | None) -> tuple[tuple[float, float] | None, ...]:
    """Per station, the point the robot unloads at (see :attr:`ConfigSpace.station_stands_m`)."""
    res = grid.resolution_m_per_px
    reach = int(math.ceil(START_SEARCH_M / res))
    h, w = mask.shape
    out: list[tuple[float, float] | None] = []
    for i, (x, y) in enumerate(np.asarray(grid.stations_m, dtype=np.float64).reshape(-1, 2)):
        if i == start_station:
            out.append(start)
            continue
        col, row = (int(v) for v in grid.world_to_index(np.array([x, y]))[0])
        r0, c0 = max(row - reach, 0), max(col - reach, 0)
        rr, cc = np.nonzero(mask[r0 : max(row + reach + 1, 0), c0 : max(col + reach + 1, 0)])
        if len(rr) == 0:
            out.append(None)
            continue
        d2 = (rr + r0 - row) ** 2 + (cc + c0 - col) ** 2
        k = int(np.argmin(d2))
        pr, pc = int(rr[k] + r0), int(cc[k] + c0)
        if d2[k] * res**2 > START_SEARCH_M**2 + 1e-9 or labels[pr, pc] != lab:
            out.append(None)
            continue
        pt = Point(float(x), float(y)) if d2[k] == 0 else Point(*grid.pixel_to_world(pc, pr)[0])
        if not polygon.covers(pt):
            pt = nearest_points(polygon, pt)[0]
        out.append((float(pt.x), float(pt.y)))
    return tuple(out)


def build_cspace(grid: GridMap, *, robot_radius_m: float = 0.4, start_m: tuple[float, float] | None = None) -> ConfigSpace:
    """The configuration space of a disc robot on ``grid`` and the part reachable from the start.

    The start is ``start_m`` if given, else the map's own start, else its first station. A start
    that is closer to a wall than the robot radius moves to the nearest pixel of the
    configuration space within :data:`START_SEARCH_M`; with none there, :class:`StationError`.
    """
    r = positive_number("robot_radius_m", robot_radius_m)
    k = max(0, int(math.ceil(r / grid.resolution_m_per_px - 1e-9)))
    angle = wall_direction(grid.free)
    mask = erode_free(grid.free, k) if angle == 0.0 else erode_square(grid.free, r / grid.resolution_m_per_px, angle)
    (pc, pr), start, station = _resolve_start(grid, mask, start_m)
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=4 if angle == 0.0 else 8)
    lab = int(labels[pr, pc])
    reachable = labels == lab
    if angle == 0.0:
        polys = mask_to_polygons(grid, reachable)
    else:
        # Slanted walls are staircases of pixels: the outline is straightened within about a
        # pixel of the reachable pixels (:func:`straight_polygons`), then kept off the squares of
        # the pixels the judge would call a collision.
        dist = wall_distance_px(grid.free)
        unsafe = _Unsafe(grid, reachable, dist, r / grid.resolution_m_per_px)
        polys = straight_polygons(grid, _bridged(reachable, dist), STRAIGHT_OUT_PX, STRAIGHT_IN_PX, angle, unsafe)
        polys = _off_walls(grid, polys, reachable, dist, r / grid.resolution_m_per_px)
    start_pt = Point(start)
    parts = list(polys.geoms)
    if not parts:
        raise StationError(grid.source, f"the robot cannot move from the start ({start[0]:.2f}, {start[1]:.2f}) m: no room around it", start)
    best = min(parts, key=lambda g: g.distance(start_pt))
    polygon = orient(best, sign=1.0)
    if not polygon.covers(start_pt):
        # The start pixel centre may sit a hair outside the simplified outline.
        p = nearest_points(polygon, start_pt)[0]
        start = (float(p.x), float(p.y))
    res2 = grid.resolution_m_per_px**2
    unreachable = []
    for i in range(1, n):
        if i == lab:
            continue
        cx, cy = grid.pixel_to_world(centroids[i][0], centroids[i][1])[0]
        unreachable.append(UnreachableRegion((float(cx), float(cy)), float(stats[i, cv2.CC_STAT_AREA] * res2)))
    unreachable.sort(key=lambda u: -u.area_m2)
    stands = _station_stands(grid, mask, labels, lab, polygon, start, station)
    return ConfigSpace(
        grid=grid,
        robot_radius_m=r,
        clearance_px=k,
        mask=mask,
        reachable_mask=reachable,
        polygon=polygon,
        start_m=start,
        start_station=station,
        unreachable=tuple(unreachable),
        stations_reachable=tuple(p is not None for p in stands),
        station_stands_m=stands,
    )
