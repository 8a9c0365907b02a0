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

For a building at an angle (:func:`planners.outline.wall_direction`) the square is turned with its
walls, so that its doors pass as upright ones do.

A scanned wall is ragged: every pixel it sticks out is an obstacle corner, and around each the
square keeps the robot's centre a little too far, so the floor in the wall's nooks stays unswept
(on some real floor plans more than the sweep may miss). ``erosion="octagon"`` erodes
by the octagon that circumscribes the disc instead (the square with its corners cut at 45
degrees): as exact along the axes, within about ``0.08 r`` of the disc everywhere. Its outline is
simplified by at most :data:`OCTAGON_SIMPLIFY_PX` (the 45-degree staircases become straight) and
kept off the pixels the judge would call a collision. It costs cells (a cut chamfer at every
corner), so the plan takes it only where the square's path misses floor
(:func:`planners.pipeline.plan`).

The reachable region is the component that holds the start (4-connected upright, 8-connected at
an angle); it is also returned as a shapely polygon with holes, in world metres: upright, the
exact union of its pixels' squares simplified by at most ``SIMPLIFY_PX`` pixels; at an angle, the
straightened outline of :func:`planners.outline.turned_outline`.

What the robot's disc can really reach and sweep, by the project's definitions (the same as the
mission judge's), is :func:`planners.floor.disc_floor`; the plan's coverage is measured against
it, and :func:`planners.metrics.floor_report` tells which passages narrower than the robot cut floor
off.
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

from planners.errors import MapContentError, ParameterError, StationError, positive_number
from planners.floor import START_SEARCH_M, disc_floor
from planners.maps import GridMap
from planners.outline import off_walls, turned_outline, wall_direction
from planners.raster import traced_rings

__all__ = [
    "ConfigSpace",
    "UnreachableRegion",
    "build_cspace",
    "erode_free",
    "erode_octagon",
    "erode_square",
    "mask_to_polygons",
    "EROSIONS",
    "SIMPLIFY_PX",
    "OCTAGON_SIMPLIFY_PX",
    "START_SEARCH_M",
]

SIMPLIFY_PX = 0.5
"""Douglas-Peucker tolerance of the polygon outline, pixels: one-pixel staircases become straight."""

OCTAGON_SIMPLIFY_PX = 0.75
"""The same for the octagon's outline, whose chamfers are 45-degree staircases (their inner
corners lie 0.71 px off the line through their outer ones)."""

EROSIONS = ("square", "octagon")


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
    erosion: str = "square"
    """The shape the free space was eroded by: ``square``, ``octagon`` or ``turned square``."""

    @property
    def area_m2(self) -> float:
        return float(self.polygon.area)

    @cached_property
    def disc_floor(self) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
        """``(reachable, coverable)`` by the project's definitions (:func:`planners.floor.disc_floor`),
        worked out once: the plan's detours, its report and the mission's coverage all ask."""
        return disc_floor(self.grid, self.robot_radius_m)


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
    padded = np.asarray(cv2.erode(padded, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0), dtype=np.uint8)
    return padded[k + 1 : -(k + 1), k + 1 : -(k + 1)].astype(bool)


def erode_free(free: npt.NDArray[np.bool_], k: int) -> npt.NDArray[np.bool_]:
    """Pixels whose ``(2k+1)``-square neighbourhood is all free; outside the image is wall."""
    padded = np.pad(free.astype(np.uint8), k + 1, constant_values=0)
    if k > 0:
        kernel = np.ones((2 * k + 1, 2 * k + 1), np.uint8)
        padded = np.asarray(cv2.erode(padded, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0), dtype=np.uint8)
    out = padded[k + 1 : -(k + 1), k + 1 : -(k + 1)].astype(bool)
    return out


def erode_octagon(free: npt.NDArray[np.bool_], radius_px: float) -> npt.NDArray[np.bool_]:
    """Pixels whose octagon around the robot's disc holds no wall pixel's centre; outside the
    image is wall. The octagon: the offsets ``(i, j)`` of the ``(2k+1)``-square, ``k =
    ceil(radius_px)``, with ``|i| + |j|`` at most the greatest such sum within the disc, so that
    it holds every offset of the disc (the space lies inside the disc's)."""
    k = max(0, int(math.ceil(radius_px - 1e-9)))
    ii, jj = np.mgrid[-k : k + 1, -k : k + 1]
    l1 = np.abs(ii) + np.abs(jj)
    m = int(l1[ii * ii + jj * jj <= radius_px * radius_px + 1e-9].max())
    padded = np.pad(free.astype(np.uint8), k + 1, constant_values=0)
    if k > 0:
        padded = np.asarray(
            cv2.erode(padded, (l1 <= m).astype(np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0), dtype=np.uint8
        )
    return padded[k + 1 : -(k + 1), k + 1 : -(k + 1)].astype(bool)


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
    up = cv2.resize(m, None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST)  # every pixel 2 x 2 (as np.repeat, faster)
    contours, hierarchy = cv2.findContours(up, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE)
    if hierarchy is None:
        return MultiPolygon()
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

    polys = [
        Polygon(shell, holes)
        for shell, holes in traced_rings(np.asarray(hierarchy, dtype=np.int32), lambda i, _shell: ring(i))
    ]
    # Traced rings can only touch themselves or each other where two pixels of the mask meet at a
    # corner alone (a pinch). Without one, the single traced polygon is valid as it is, and GEOS's
    # validity pass (slow on a whole building, and run twice) is skipped.
    pinched = _pinched(m)
    if pinched or len(polys) > 1:
        geom = (
            shapely.union_all([shapely.make_valid(p) for p in polys])
            if len(polys) > 1
            else shapely.make_valid(polys[0])
        )
    else:
        geom = polys[0]
    if simplify_px > 0:
        simple = shapely.simplify(geom, simplify_px * res, preserve_topology=True)
        if pinched or len(polys) > 1 or shapely.get_num_coordinates(simple) != shapely.get_num_coordinates(geom):
            simple = shapely.make_valid(simple)
        geom = simple
    parts = [g for g in shapely.get_parts(geom) if isinstance(g, Polygon) and g.area > 0]
    return MultiPolygon(parts)


def _resolve_start(
    grid: GridMap, mask: npt.NDArray[np.bool_], start_m: tuple[float, float] | None
) -> tuple[tuple[int, int], tuple[float, float], int | None]:
    """The start pixel ``(col, row)``, its world point, and the station index it comes from."""
    station: int | None
    if start_m is not None:
        station, point = None, np.asarray(start_m, dtype=np.float64)
    elif grid.start_m is not None:
        station, point = grid.start_station, np.asarray(grid.start_m, dtype=np.float64)
    elif len(grid.stations_m):
        station, point = 0, grid.stations_m[0]
    else:
        raise MapContentError(
            grid.source, "no unload station to start at (pixel value 100, or cuppe.stations), and no start given", 0
        )
    if point.shape != (2,) or not np.isfinite(point).all():
        raise StationError(grid.source, f"start {tuple(point.tolist())} is not a finite point", tuple(point.tolist()))
    col, row = (int(v) for v in grid.world_to_index(point)[0])
    reach = int(math.ceil(START_SEARCH_M / grid.resolution_m_per_px))
    what = (
        f"station {station} at ({point[0]:.2f}, {point[1]:.2f}) m"
        if station is not None
        else f"start ({point[0]:.2f}, {point[1]:.2f}) m"
    )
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


def _station_stands(
    grid: GridMap,
    mask: npt.NDArray[np.bool_],
    labels: npt.NDArray[np.int32],
    lab: int,
    polygon: Polygon,
    start: tuple[float, float],
    start_station: int | None,
) -> tuple[tuple[float, float] | None, ...]:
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


def build_cspace(
    grid: GridMap, *, robot_radius_m: float = 0.4, start_m: tuple[float, float] | None = None, erosion: str = "square"
) -> ConfigSpace:
    """The configuration space of a disc robot on ``grid`` and the part reachable from the start.

    ``erosion``: ``square`` or ``octagon`` (see the module's docstring); a building at an angle
    always takes the turned square.

    The start is ``start_m`` if given, else the map's own start, else its first station. A start
    that is closer to a wall than the robot radius moves to the nearest pixel of the
    configuration space within :data:`START_SEARCH_M`; with none there, :class:`StationError`.
    """
    r = positive_number("robot_radius_m", robot_radius_m)
    if erosion not in EROSIONS:
        raise ParameterError("erosion", erosion, f"one of {', '.join(EROSIONS)}")
    r_px = r / grid.resolution_m_per_px
    k = max(0, int(math.ceil(r_px - 1e-9)))
    angle = wall_direction(grid.free)
    if angle != 0.0:
        erosion = "turned square"
        mask = erode_square(grid.free, r_px, angle)
    else:
        mask = erode_free(grid.free, k) if erosion == "square" else erode_octagon(grid.free, r_px)
    (pc, pr), start, station = _resolve_start(grid, mask, start_m)
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(
        mask.astype(np.uint8), connectivity=4 if angle == 0.0 else 8
    )
    labels = np.asarray(labels, dtype=np.int32)  # CV_32S
    lab = int(labels[pr, pc])
    reachable = labels == lab
    if erosion == "square":
        polys = mask_to_polygons(grid, reachable)
    elif erosion == "octagon":
        polys = off_walls(grid, mask_to_polygons(grid, reachable, OCTAGON_SIMPLIFY_PX), reachable, r_px)
    else:
        polys = turned_outline(grid, reachable, r / grid.resolution_m_per_px, angle)
    start_pt = Point(start)
    parts = list(polys.geoms)
    if not parts:
        raise StationError(
            grid.source,
            f"the robot cannot move from the start ({start[0]:.2f}, {start[1]:.2f}) m: no room around it",
            start,
        )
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
        erosion=erosion,
    )
