"""Configuration space: where the centre of the robot's disc can be.

A pixel belongs to the configuration space when the ``(2k + 1)``-pixel square around it is free,
``k = ceil(r / res)``; the polygon is the union of those pixels' squares, so its boundary is at
least ``r`` from every wall (exactly ``r`` along axis-aligned walls when ``r / res`` is whole).
The square circumscribes the robot's disc: it is conservative by at most ``(sqrt(2) - 1) r`` at
obstacle corners and diagonal walls, and it keeps the space rectilinear on rectilinear buildings,
so the cell decomposition needs no cuts around rounded door jambs (a disc leaves four quarter
circles at every door, each a handful of extra cells).

Strips one pixel wide (a door less than ``2 res`` wider than the robot) are removed by a 2 x 2
opening, so a passage is at least 0.2 m wider than the robot at the default scale. The reachable
region is the 4-connected component that holds the start; it is also returned as a shapely
polygon with holes, in world metres, simplified by at most ``SIMPLIFY_PX`` pixels (one-pixel
staircases of diagonal walls become straight edges).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import MultiPolygon, Point, Polygon
from shapely.geometry.polygon import orient
from shapely.ops import nearest_points

from planners.errors import MapContentError, StationError, positive_number
from planners.maps import GridMap

__all__ = ["ConfigSpace", "UnreachableRegion", "build_cspace", "SIMPLIFY_PX", "START_SEARCH_M"]

SIMPLIFY_PX = 0.5
"""Douglas-Peucker tolerance of the polygon outline, pixels: one-pixel staircases become straight."""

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

    @property
    def area_m2(self) -> float:
        return float(self.polygon.area)


def erode_free(free: npt.NDArray[np.bool_], k: int) -> npt.NDArray[np.bool_]:
    """Pixels whose ``(2k+1)``-square neighbourhood is all free; outside the image is wall."""
    padded = np.pad(free.astype(np.uint8), k + 1, constant_values=0)
    if k > 0:
        kernel = np.ones((2 * k + 1, 2 * k + 1), np.uint8)
        padded = cv2.erode(padded, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    out = padded[k + 1 : -(k + 1), k + 1 : -(k + 1)].astype(bool)
    # Remove one-pixel-wide strips: keep pixels that belong to a full 2 x 2 block.
    block = out[:-1, :-1] & out[1:, :-1] & out[:-1, 1:] & out[1:, 1:]
    opened = np.zeros_like(out)
    opened[:-1, :-1] |= block
    opened[1:, :-1] |= block
    opened[:-1, 1:] |= block
    opened[1:, 1:] |= block
    return opened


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


def build_cspace(grid: GridMap, *, robot_radius_m: float = 0.4, start_m: tuple[float, float] | None = None) -> ConfigSpace:
    """The configuration space of a disc robot on ``grid`` and the part reachable from the start.

    The start is ``start_m`` if given, else the map's own start, else its first station. A start
    that is closer to a wall than the robot radius moves to the nearest pixel of the
    configuration space within :data:`START_SEARCH_M`; with none there, :class:`StationError`.
    """
    r = positive_number("robot_radius_m", robot_radius_m)
    k = max(0, int(math.ceil(r / grid.resolution_m_per_px - 1e-9)))
    mask = erode_free(grid.free, k)
    (pc, pr), start, station = _resolve_start(grid, mask, start_m)
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=4)
    lab = int(labels[pr, pc])
    reachable = labels == lab
    polys = mask_to_polygons(grid, reachable)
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
    st_idx = grid.world_to_index(grid.stations_m) if len(grid.stations_m) else np.empty((0, 2), np.int64)
    stations_ok = []
    for c, rw in st_idx:
        # A station counts as reachable when the robot can get within the start search distance.
        reach = int(math.ceil(START_SEARCH_M / grid.resolution_m_per_px))
        win = reachable[max(rw - reach, 0) : rw + reach + 1, max(c - reach, 0) : c + reach + 1]
        stations_ok.append(bool(win.any()))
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
        stations_reachable=tuple(stations_ok),
    )
