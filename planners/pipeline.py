"""The offline plan: every stage from a loaded map to an ordered set of coverage paths.

``plan(grid, PlanOptions(...))`` runs configuration space -> cells -> road map -> coverage ->
visiting order -> cup reachability and keeps the time each stage took.
"""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np
import numpy.typing as npt
from shapely.geometry import LineString

from planners.cells import Decomposition, Edge, decompose
from planners.coverage import (
    CellCoverage,
    CoveragePath,
    Lines,
    cell_coverage,
    is_rectangle,
    monotone_coverage,
    open_direction,
    rectangle_coverage,
    rectangle_directions,
    share_lines,
)
from planners.cspace import ConfigSpace, build_cspace, erode_octagon
from planners.errors import ParameterError, PlannerError, StationError, nonnegative_number, positive_number
from planners.fill import FILL_TARGET, fill_gaps
from planners.geometry import to_segment
from planners.maps import GridMap
from planners.regions import Regions, sweep_regions
from planners.roadmap import RoadMap, Route
from planners.scanner import cup_access
from planners.tour import Pockets, Visit, dfs_order, spliced_tour

__all__ = ["PlanOptions", "Plan", "plan", "check_stations", "TASKS", "OUTLINES"]

XY = tuple[float, float]
Task = Literal["sweep", "cups"]
TASKS: tuple[str, ...] = ("sweep", "cups")
OUTLINES: tuple[str, ...] = ("auto", "square", "octagon")
VARIANTS = 4


@dataclass(frozen=True)
class PlanOptions:
    """Options of the offline plan (metres)."""

    robot_radius_m: float = 0.4
    task: Task = "sweep"
    """``sweep``: lines twice the robot radius apart, the floor is swept; ``cups``: lines twice the
    sight radius apart, the robot only hunts cups."""
    spacing_m: float | None = None
    """Distance between sweep lines; ``None``: from the task."""
    start_m: XY | None = None
    """Where the robot starts; ``None``: the map's start, else its first station."""
    sight_m: float = 2.0
    pickup_m: float = 1.0
    outline: str = "auto"
    """The configuration space of an upright building: ``square``, ``octagon`` (see
    :mod:`planners.cspace`) or ``auto``: the square, and the octagon too where the square's tour
    misses floor, the better plan kept (see :func:`plan`)."""
    turn_cost_m: float = 0.5
    """What a turn costs, in metres of path, when each cell's sweep direction is chosen: the
    direction of the cell edge whose path is shortest counting each turn so. 0: the shortest path,
    which zigzags across narrow corridors (many more turns, and floor missed in the pockets between
    the line ends); 0.5 keeps those corridors swept along."""

    def __post_init__(self) -> None:
        positive_number("robot_radius_m", self.robot_radius_m)
        nonnegative_number("turn_cost_m", self.turn_cost_m)
        positive_number("sight_m", self.sight_m)
        positive_number("pickup_m", self.pickup_m)
        if self.spacing_m is not None:
            positive_number("spacing_m", self.spacing_m)
        if self.task not in TASKS:
            raise ParameterError("task", self.task, f"one of {', '.join(TASKS)}")
        if self.outline not in OUTLINES:
            raise ParameterError("outline", self.outline, f"one of {', '.join(OUTLINES)}")

    @property
    def spacing(self) -> float:
        if self.spacing_m is not None:
            return float(self.spacing_m)
        return 2.0 * (self.robot_radius_m if self.task == "sweep" else self.sight_m)


@dataclass(frozen=True, eq=False)
class Plan:
    grid: GridMap
    options: PlanOptions
    cspace: ConfigSpace
    decomposition: Decomposition
    roadmap: RoadMap
    start_cell: int
    cells_to_cover: tuple[int, ...]
    """The cells connected to the start cell (all of them, unless the outline pinches)."""
    coverage: dict[int, CellCoverage]
    """Per cell, its coverage paths (``coverage[c].path(v)`` for variant ``v``)."""
    dfs_order: tuple[int, ...]
    visits: tuple[Visit, ...]
    """The default tour: each visit drives a piece of a cell's coverage path; a cell that pockets
    hang off is visited once per piece (:mod:`planners.tour`), every other cell once."""
    transit_m: float
    transit_routes: tuple[Route, ...]
    """Per visit, the route to its start from the previous visit's end (the first from the start)."""
    order_name: str
    """Which order is the default: ``nearest entry, pockets spliced`` (:mod:`planners.tour`) or,
    where it is shorter, ``seed DFS``."""
    cups_reachable: npt.NDArray[np.bool_]
    cup_approach_m: npt.NDArray[np.float64]
    """Per cup, a point of the reachable space within the pickup radius that sees it (nan: none)."""
    stage_s: dict[str, float] = field(default_factory=dict)
    shared_sides: dict[int, frozenset[int]] = field(default_factory=dict)
    """Per rectangle, the sides whose line it leaves to the neighbour across (:func:`share_lines`)."""
    _dfs_m: list[float] = field(default_factory=list, repr=False)
    """The seed's DFS transit, once computed (see :attr:`transit_dfs_m`)."""
    fill_m: float = 0.0
    """The length of the detours into the gaps of the sweep (:mod:`planners.fill`), in the
    visits' paths but not in :attr:`coverage_length_m`."""
    fills: int = 0
    """How many detours."""
    swept: float | None = None
    """The share of the coverable floor (:func:`planners.floor.disc_floor`) the tour sweeps,
    detours included (the sweep task; None for the cups task)."""

    @property
    def tour_m(self) -> float:
        """The planned tour's length: sweep paths, detours and transit (no unload trips)."""
        return self.coverage_length_m + self.fill_m + self.transit_m

    @property
    def transit_dfs_m(self) -> float:
        """Transit of the seed's DFS order, for comparison. The planner computes it only when its
        straight-line lower bound says the DFS could beat the default order; otherwise here, when
        first asked for (about two thirds of the road-map searches of planning a building)."""
        if not self._dfs_m:
            legs = [(self.coverage[c].start(0), self.coverage[c].end(0)) for c in self.dfs_order]
            self._dfs_m.append(_transit(self.roadmap, self.cspace.start_m, legs)[0])
        return self._dfs_m[0]

    @property
    def transit_dfs_known(self) -> float | None:
        """:attr:`transit_dfs_m` if it has been computed, else None (without computing it)."""
        return self._dfs_m[0] if self._dfs_m else None

    @cached_property
    def order(self) -> tuple[tuple[int, int], ...]:
        """Every cell once, as ``(cell, variant of its coverage path)``, in the order its first
        visit comes (worked out once: the stats ask for it five times)."""
        return tuple(dict.fromkeys((v.cell, v.variant) for v in self.visits))

    @property
    def coverage_length_m(self) -> float:
        return float(sum(self.coverage[c].length_m(v) for c, v in self.order))

    def paths(self) -> list[CoveragePath]:
        """Coverage paths, every cell's once, in the order of :attr:`order`."""
        return [self.coverage[c].path(v) for c, v in self.order]

    def stats(self, *, dfs: bool = True) -> dict[str, float | int | str | None]:
        """The plan's figures. ``dfs=False``: the seed's DFS transit (``transit_dfs_m``,
        ``transit_ratio``) only if already known, else None; routing that order costs about as
        much as the default order's own searches on a large map."""
        cs, d = self.cspace, self.decomposition
        dfs_m = self.transit_dfs_m if dfs else self.transit_dfs_known
        return {
            "outline": cs.erosion,
            "cells": len(d.cells),
            "convex_cells": len(self.roadmap.routing.decomposition.cells),
            "soft_edges": len(d.soft_edges),
            "hard_edges": len(d.edges) - len(d.soft_edges),
            "reflex_vertices": d.reflex_vertices,
            "cells_unconnected": len(d.cells) - len(self.cells_to_cover),
            "cspace_area_m2": round(cs.area_m2, 3),
            "unreachable_regions": len(cs.unreachable),
            "unreachable_area_m2": round(sum(u.area_m2 for u in cs.unreachable), 3),
            "spacing_m": self.options.spacing,
            "coverage_length_m": round(self.coverage_length_m, 3),
            "coverage_turns": sum(self.coverage[c].lines_of(v) - 1 for c, v in self.order),
            "closed_paths": sum(v >= VARIANTS for _, v in self.order),
            "lines_shared": sum(len(self.shared_sides.get(c, ())) for c, v in self.order if v < VARIANTS),
            "transit_dfs_m": None if dfs_m is None else round(dfs_m, 3),
            "transit_m": round(self.transit_m, 3),
            "fill_m": round(self.fill_m, 3),
            "fills": self.fills,
            "swept": None if self.swept is None else round(self.swept, 5),
            "transit_ratio": None if dfs_m is None else round(self.transit_m / dfs_m, 4) if dfs_m > 0 else 1.0,
            "order": self.order_name,
            "cups_total": int(len(self.grid.cups_m)),
            "cups_reachable": int(self.cups_reachable.sum()),
            "cups_unreachable": int((~self.cups_reachable).sum()),
        }


def check_stations(cs: ConfigSpace) -> None:
    """:class:`StationError` when the start cannot reach every station, naming the first it
    cannot reach: a mission would find out only when its tray is full, in the middle of the
    building. An explicit start in a region without a station is refused the same way."""
    grid = cs.grid
    if not any(cs.stations_reachable):
        x, y = cs.start_m
        raise StationError(grid.source, f"no station is reachable from the start ({x:.2f}, {y:.2f}) m", cs.start_m)
    for i, ok in enumerate(cs.stations_reachable):
        if not ok:
            x, y = (float(v) for v in grid.stations_m[i])
            sx, sy = cs.start_m
            raise StationError(
                grid.source,
                f"station {i} at ({x:.2f}, {y:.2f}) m cannot be reached from the start ({sx:.2f}, {sy:.2f}) m "
                "(behind a wall or a passage narrower than the robot)",
                (x, y),
            )


def _cell_coverage(dec: Decomposition, c: int, spacing: float, turn_cost_m: float, door: Edge | None) -> CellCoverage:
    """A cell's coverage paths; a dead end (``door``: the one way in and out of it and of all
    that hangs off it) also gets a closed path from that door back to it."""
    return cell_coverage(
        dec.cells[c].polygon,
        spacing,
        cell=c,
        doors=[(door.a, door.b)] if door is not None else (),
        turn_cost_m=turn_cost_m,
    )


def _region_coverage(dec: Decomposition, regions: Regions, c: int, spacing: float, door: Edge | None) -> CellCoverage:
    """A sweep region's paths (:mod:`planners.regions`); a dead end's closed path too, where it
    stays inside the region."""
    cov = regions.coverage[c]
    if door is None:
        return cov
    with_loop = monotone_coverage(
        dec.cells[c].polygon,
        spacing,
        regions.directions[c],
        cell=c,
        doors=[(door.a, door.b)],
        hug=(regions.hug_m, regions.hug_m),
    )
    if with_loop is None or not with_loop.loops:
        return cov
    room = dec.cells[c].shape().buffer(1e-7)
    if not all(room.covers(LineString(lp)) for lp in with_loop.loops if len(lp) >= 2):
        return cov
    return with_loop


def _offered(cov: CellCoverage, door: Edge | None) -> list[int]:
    """The variants the visiting order may choose from: a dead end's closed path when it is
    shorter than the best open path plus the straight way from its door and back, else the four
    open paths."""
    if cov.variants == VARIANTS or door is None:
        return list(range(VARIANTS))

    def there_and_back(v: int) -> float:
        return cov.length_m(v) + to_segment(cov.start(v), door.a, door.b) + to_segment(cov.end(v), door.a, door.b)

    # Variants 2 and 3 are 0 and 1 run backwards: the same way there and back.
    return [VARIANTS] if cov.length_m(VARIANTS) <= min(there_and_back(0), there_and_back(1)) else list(range(VARIANTS))


def _straight(start: XY, legs: list[tuple[XY, XY]]) -> float:
    """The straight-line length of the transits: a lower bound of :func:`_transit`'s."""
    total, here = 0.0, start
    for entry, exit_ in legs:
        total += math.hypot(entry[0] - here[0], entry[1] - here[1])
        here = exit_
    return total


def _transit(roadmap: RoadMap, start: XY, legs: list[tuple[XY, XY]]) -> tuple[float, tuple[Route, ...]]:
    """Total length and the routes from ``start`` to the first entry and from each exit to the next entry."""
    ends = [start] + [exit_ for _, exit_ in legs[:-1]]  # one more than the legs when there are none
    routes = roadmap.routes([(here, entry) for here, (entry, _) in zip(ends, legs, strict=False)])
    return sum(r.length_m for r in routes), tuple(routes)


def plan(grid: GridMap, options: PlanOptions = PlanOptions(), *, on_stage: Callable[[str], None] | None = None) -> Plan:
    """Plan the coverage of every cell reachable from the start.

    ``on_stage(name)`` is called as each stage begins (for progress reports).

    An upright building is planned on the square configuration space first. Where that tour
    sweeps less of the floor than the detours aim at (:data:`planners.fill.FILL_TARGET`; the
    nooks of a ragged scanned wall, say), or gets there only by many detours
    (:data:`SQUARE_FILL_SHARE`), it is planned again on the octagon's (:mod:`planners.cspace`), and
    the better of the two is kept (:func:`_better`); the other's time shows as the stage ``other
    outline``.

    Python's cyclic garbage collector is paused meanwhile (and restored after): the plan builds
    hundreds of thousands of small tuples and lists that live until it returns, and the collector
    would scan them again and again to free next to nothing (a good share of a whole building's
    plan).
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        first = _plan(grid, options, on_stage, "octagon" if options.outline == "octagon" else "square")
        if (
            options.outline != "auto"
            or first.cspace.erosion != "square"
            or first.swept is None
            or (first.swept >= FILL_TARGET - 1e-12 and first.fill_m <= SQUARE_FILL_SHARE * first.tour_m)
        ):
            return first
        cs = first.cspace
        if not (erode_octagon(grid.free, cs.robot_radius_m / grid.resolution_m_per_px) & ~cs.mask).any():
            return first  # no obstacle corner: the octagon's space is the square's
        t0 = time.perf_counter()
        try:
            other = _plan(
                grid, options, on_stage and (lambda name: on_stage(f"octagon {name}")), "octagon", first.cspace
            )
        except PlannerError:  # the octagon's space holds the square's, but should its plan fail, the square's stands
            first.stage_s["other outline"] = time.perf_counter() - t0
            return first
        t1 = time.perf_counter()
        keep, drop = (other, first) if _better(other, first) else (first, other)
        keep.stage_s["other outline"] = sum(drop.stage_s.values()) if keep is other else t1 - t0
        return keep
    finally:
        if enabled:
            gc.enable()


SQUARE_FILL_SHARE = 0.04
"""A square plan whose detours take more than this share of its tour is compared with the
octagon's: the octagon reaches the nooks that those detours go for, often on a shorter tour."""

SWEPT_TIE = 5e-4
"""Plans whose tours sweep shares of the floor this close are judged by their length."""


def _better(a: Plan, b: Plan) -> bool:
    """Whether plan ``a`` beats ``b``: more of the floor swept, up to the detours' target (a
    difference under :data:`SWEPT_TIE` is a tie), else the shorter tour."""
    sa, sb = min(a.swept or 0.0, FILL_TARGET), min(b.swept or 0.0, FILL_TARGET)
    if abs(sa - sb) > SWEPT_TIE:
        return sa > sb
    return a.tour_m < b.tour_m


def _plan(
    grid: GridMap,
    options: PlanOptions,
    on_stage: Callable[[str], None] | None,
    erosion: str,
    like: ConfigSpace | None = None,
) -> Plan:
    times: dict[str, float] = {}
    say = on_stage or (lambda name: None)
    say("cspace")
    t0 = time.perf_counter()
    cs = build_cspace(grid, robot_radius_m=options.robot_radius_m, start_m=options.start_m, erosion=erosion)
    if like is not None and "disc_floor" in like.__dict__:
        cs.__dict__["disc_floor"] = like.__dict__["disc_floor"]  # the disc's floor is the same for both spaces
    check_stations(cs)
    t1 = time.perf_counter()
    times["cspace"] = t1 - t0
    say("cells")
    fine = decompose(cs.polygon)
    hubs = frozenset(p for p in cs.station_stands_m if p is not None)  # every unload trip's end
    spacing = options.spacing
    turn = float(options.turn_cost_m)
    frm = RoadMap(fine)
    frm.hubs = hubs
    fine_todo = frm.component(frm.locate(cs.start_m, what="start"))
    regions = sweep_regions(
        fine,
        set(fine_todo),
        spacing,
        lambda c: open_direction(fine.cells[c].polygon, spacing, turn),
        small=cs.erosion == "octagon",
    )
    t2 = time.perf_counter()
    times["cells"] = t2 - t1
    say("roadmap")
    if regions.joined:
        dec = regions.decomposition
        rm = RoadMap(dec, router=frm)
        rm.hubs = hubs
    else:
        dec, rm = fine, frm
    start_cell = rm.locate(cs.start_m, what="start")
    todo = tuple(rm.component(start_cell))
    t3 = time.perf_counter()
    times["roadmap"] = t3 - t2
    say("coverage")
    pockets = Pockets.of(dec, todo, start_cell)
    doors = {c: pockets.dead_end_door(c) for c in todo}
    # Rectangles (all but a few cells) are built once their neighbours' lines are known.
    rects = {c for c in todo if is_rectangle(dec.cells[c].polygon)}
    region_cells = {c for c in todo if c in regions.directions and c not in rects}
    built = {c: _region_coverage(dec, regions, c, spacing, doors[c]) for c in region_cells}
    built.update(
        {c: _cell_coverage(dec, c, spacing, turn, doors[c]) for c in todo if c not in rects and c not in region_cells}
    )

    def lines(c: int) -> Lines:
        if c in built:
            cov = built[c]
            return cov.direction, cov.loop_direction if cov.loops else None
        u, lu = rectangle_directions(dec.cells[c].polygon, spacing, turn)
        return u, lu if doors[c] is not None else None

    # A region's sides step: its lines do not run along every side they are parallel to.
    shared = share_lines(
        dec,
        set(todo) - region_cells,
        rects,
        spacing,
        lines,
        lambda c, sides: rectangle_directions(dec.cells[c].polygon, spacing, turn, sides)[0],
    )
    for c in rects:
        door = doors[c]
        built[c] = rectangle_coverage(
            dec.cells[c].polygon,
            spacing,
            turn,
            [(door.a, door.b)] if door is not None else (),
            c,
            shared.get(c, frozenset()),
        )
    coverage = {c: built[c] for c in todo}
    t4 = time.perf_counter()
    times["coverage"] = t4 - t3
    say("order")
    dfs = dfs_order(rm.decomposition, start_cell)
    offered = {c: _offered(coverage[c], doors[c]) for c in todo}
    paths = {c: [coverage[c].points(v) for v in offered[c]] for c in todo}
    # Nearest-entry-first leaves a few long jumps (from a hall's last band back to one it skipped):
    # the legs over two and a half spacings are untangled, and what is left behind over five
    # spacings is spliced in.
    visits = spliced_tour(rm, cs.start_m, pockets, paths, offered, long_m=2.5 * spacing)
    transit, routes = _transit(rm, cs.start_m, [(v.points[0], v.points[-1]) for v in visits])
    order_name = "nearest entry, pockets spliced"
    legs_dfs = [(coverage[c].start(0), coverage[c].end(0)) for c in dfs]
    dfs_m: list[float] = []
    # Every route is at least the straight line: when even that sum is longer, the DFS cannot win.
    if _straight(cs.start_m, legs_dfs) < transit:
        transit_dfs, routes_dfs = _transit(rm, cs.start_m, legs_dfs)
        dfs_m.append(transit_dfs)
        if transit_dfs < transit:  # on a few cells nearest-first can lose: keep the better order
            visits = [Visit(c, 0, coverage[c].points(0)) for c in dfs]
            transit, routes, order_name = transit_dfs, routes_dfs, "seed DFS"
    t5 = time.perf_counter()
    times["order"] = t5 - t4
    say("fill")
    fill_m, fills, swept = 0.0, 0, None
    if options.task == "sweep" and spacing <= 2 * options.robot_radius_m + 1e-9:
        visits, fill_m, fills, swept = fill_gaps(cs, dec, visits, routes)
    t6 = time.perf_counter()
    times["fill"] = t6 - t5
    t5 = t6
    say("cups")
    cups, approach = cup_access(cs, options.pickup_m, dec)
    times["cups"] = time.perf_counter() - t5
    return Plan(
        grid=grid,
        options=options,
        cspace=cs,
        decomposition=dec,
        roadmap=rm,
        start_cell=start_cell,
        cells_to_cover=todo,
        coverage=coverage,
        dfs_order=tuple(dfs),
        visits=tuple(visits),
        transit_m=transit,
        transit_routes=routes,
        order_name=order_name,
        cups_reachable=cups,
        cup_approach_m=approach,
        stage_s=times,
        shared_sides=shared,
        _dfs_m=dfs_m,
        fill_m=fill_m,
        fills=fills,
        swept=swept,
    )
