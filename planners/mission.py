"""The online mission: the seed's decision maker and stepper, as a pure generator of events.

The decision maker has the seed's three behaviours: select a destination (the next cell of the
visiting order), go to the destination (a route from the road map), cover the cell (its
boustrophedon path). The stepper walks the current list of points in simulated time, adds up the
distance by kind, scans every segment for cups within the sight radius (in line of sight), picks
up every cup within the pickup radius, and unloads when the tray is full: the shortest route to
the nearest station, unloading, and the same way back to where it left off (both legs are unload
distance, each such trip one unload trip). A cup it has seen but
not passed within the pickup radius gets a detour when the cell it lies in has been covered (leave
the path, come within the pickup radius, return). At the end the robot drives to the nearest
station and unloads (unload distance, not counted as an unload trip).

Routes and cup detections come only through two small protocols, :class:`RouteService` and
:class:`CupSensor`: in a test they are the planners themselves (:class:`LocalRoutes`,
:class:`GridCupSensor`), in the running system zenoh queries to the planner and scanner workers.
The same plan and options give the same events either way.
"""

from __future__ import annotations

import enum
import itertools
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from planners.errors import ParameterError, RouteError
from planners.maps import GridMap
from planners.metrics import CoverageJudge
from planners.pipeline import Plan
from planners.roadmap import RoadMap, Route
from planners.scanner import CupIndex

__all__ = [
    "MissionOptions",
    "MissionPlan",
    "SeenCup",
    "RouteService",
    "CupSensor",
    "LocalRoutes",
    "GridCupSensor",
    "Pose",
    "CupEvent",
    "StateChange",
    "Summary",
    "Event",
    "run_mission",
    "Behaviour",
    "CUP_KINDS",
    "DISTANCE_KINDS",
]

XY = tuple[float, float]
Points = npt.NDArray[np.float64]


class Behaviour(enum.StrEnum):
    """What the stepper is doing: the seed's states. Each is its string too (the log's name of it)."""

    SELECT_DESTINATION = "select_destination"
    GO_TO_DESTINATION = "go_to_destination"
    COVER_CELL = "cover_cell"
    UNLOAD = "unload"
    DONE = "done"


CUP_KINDS = ("detected", "collected", "unloaded", "unreachable")
DISTANCE_KINDS = ("coverage", "transit", "detour", "unload")
LOOK_AHEAD = 64
"""Cells whose planned transit and coverage path the stepper scans in one batch."""


def _positive(name: str, value: object, *, integer: bool = False, zero_ok: bool = False) -> None:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or (integer and not isinstance(value, int))
        or (value < 0 if zero_ok else value <= 0)
    ):
        what = "a whole number" if integer else "a number"
        raise ParameterError(name, value, f"{what} {'>= 0' if zero_ok else '> 0'}")


@dataclass(frozen=True)
class MissionOptions:
    """Options of the online mission (metres, seconds, km/h)."""

    sight_m: float = 2.0
    pickup_m: float = 1.0
    tray: int = 20
    speed_kmh: float = 5.0
    unload_s: float = 0.0
    pose_step_m: float = 0.5
    """Poses at every turning point and at least this often."""

    def __post_init__(self) -> None:
        _positive("sight_m", self.sight_m)
        _positive("pickup_m", self.pickup_m)
        _positive("tray", self.tray, integer=True)
        _positive("speed_kmh", self.speed_kmh)
        _positive("unload_s", self.unload_s, zero_ok=True)
        _positive("pose_step_m", self.pose_step_m)

    @property
    def speed_m_s(self) -> float:
        return self.speed_kmh / 3.6


@dataclass(frozen=True)
class MissionPlan:
    """What the stepper needs of the offline plan (world metres)."""

    order: tuple[tuple[int, tuple[XY, ...]], ...]
    """The visits: (cell id, the piece of its coverage path driven). A cell with pockets hanging
    off it comes once per piece (:mod:`planners.tour`); it counts as covered after its last."""
    stations: tuple[XY, ...]
    """Where the robot stands to unload at each station it can reach (see
    :attr:`planners.cspace.ConfigSpace.station_stands_m`)."""
    start: XY
    cups: tuple[XY, ...]
    """Every cup on the map; its index is its id."""
    cups_reachable: tuple[bool, ...]
    cup_approach: tuple[XY | None, ...]
    """Per cup, a point of the reachable space within the pickup radius that sees it."""
    cup_cell: tuple[int, ...]
    """Per cup, the cell of its approach point (-1: none)."""
    transits: tuple[tuple[XY, ...], ...] = ()
    """Per entry of :attr:`order`, the planned route to its path from the previous path's end (the
    first from :attr:`start`); empty: the stepper asks its :class:`RouteService` for every one."""

    @classmethod
    def from_plan(cls, plan: Plan) -> MissionPlan:
        rm = plan.roadmap
        approach: list[XY | None] = []
        cells: list[int] = []
        for ok, a in zip(plan.cups_reachable, plan.cup_approach_m, strict=True):
            if ok:
                pt = (float(a[0]), float(a[1]))
                approach.append(pt)
                c = rm.decomposition.locate(pt, 1e-5)
                cells.append(-1 if c is None else c)
            else:
                approach.append(None)
                cells.append(-1)
        return cls(
            order=tuple((v.cell, v.points) for v in plan.visits),
            stations=tuple(p for p in plan.cspace.station_stands_m if p is not None),
            start=plan.cspace.start_m,
            cups=tuple((float(x), float(y)) for x, y in plan.grid.cups_m),
            cups_reachable=tuple(bool(v) for v in plan.cups_reachable),
            cup_approach=tuple(approach),
            cup_cell=tuple(cells),
            transits=tuple(r.points for r in plan.transit_routes),
        )


@dataclass(frozen=True)
class SeenCup:
    """A cup found by a scan of the segment ``a -> b``."""

    id: int
    position: XY
    distance_m: float
    """From the segment."""
    along: float
    """Where on the segment it is nearest: 0 at ``a``, 1 at ``b``."""
    visible: bool
    """No wall between the cup and that nearest point."""


class RouteService(Protocol):
    def route(self, a: XY, b: XY) -> Route: ...


class CupSensor(Protocol):
    def scan(self, a: XY, b: XY, radius_m: float) -> Sequence[SeenCup]: ...

    def scan_path(self, points: Sequence[XY], radius_m: float) -> Sequence[Sequence[SeenCup]]:
        """:meth:`scan` of every segment of a polyline, in one call."""
        ...

    def scan_paths(self, paths: Sequence[Sequence[XY]], radius_m: float) -> Sequence[Sequence[Sequence[SeenCup]]]:
        """:meth:`scan_path` of several polylines, in one call."""
        ...

    def scan_paths_later(
        self, paths: Sequence[Sequence[XY]], radius_m: float
    ) -> Callable[[], Sequence[Sequence[Sequence[SeenCup]]]]:
        """Start :meth:`scan_paths`; the function returned waits for the result. The stepper's
        look-ahead: a sensor behind a network scans the next stretch while the robot drives this one."""
        ...


class LocalRoutes:
    """Routes from a road map in this process."""

    def __init__(self, roadmap: RoadMap) -> None:
        self.roadmap = roadmap

    def route(self, a: XY, b: XY) -> Route:
        return self.roadmap.route(a, b)


class GridCupSensor:
    """Cups of a map in this process: the exact capsule, then line of sight on the pixel grid."""

    def __init__(self, grid: GridMap) -> None:
        self.grid = grid
        self.index = CupIndex(grid.cups_m)

    def scan(self, a: XY, b: XY, radius_m: float) -> list[SeenCup]:
        return self.scan_path([a, b], radius_m)[0]

    def scan_path(self, points: Sequence[XY], radius_m: float) -> list[list[SeenCup]]:
        """Every segment of a polyline at once: one batch query of the index, one batch of
        line-of-sight checks."""
        return self.scan_paths([points], radius_m)[0]

    def scan_paths_later(
        self, paths: Sequence[Sequence[XY]], radius_m: float
    ) -> Callable[[], list[list[list[SeenCup]]]]:
        """In one process there is nothing to overlap: the scan runs when its result is wanted."""
        return lambda: self.scan_paths(paths, radius_m)

    def scan_paths(self, paths: Sequence[Sequence[XY]], radius_m: float) -> list[list[list[SeenCup]]]:
        """Every segment of several polylines in one batch (segments never join two polylines)."""
        arrays = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in paths]
        segs = [np.stack([a[:-1], a[1:]], axis=1) for a in arrays if len(a) >= 2]
        flat = self._scan_segments(np.concatenate(segs) if segs else np.zeros((0, 2, 2)), radius_m)
        out: list[list[list[SeenCup]]] = []
        k = 0
        for a in arrays:
            n = max(len(a) - 1, 0)
            out.append(flat[k : k + n])
            k += n
        return out

    def _scan_segments(self, segs: Points, radius_m: float) -> list[list[SeenCup]]:
        out: list[list[SeenCup]] = [[] for _ in range(len(segs))]
        if len(segs) == 0:
            return out
        si, ci = self.index.in_swaths(segs, radius_m)
        if len(si) == 0:
            return out
        cups = self.grid.cups_m[ci]
        pa, pb = segs[si, 0], segs[si, 1]
        ab = pb - pa
        den = (ab * ab).sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.where(den > 0, ((cups - pa) * ab).sum(axis=1) / np.where(den > 0, den, 1.0), 0.0)
        t = np.clip(t, 0.0, 1.0)
        near = pa + t[:, None] * ab
        dist = np.hypot(*(cups - near).T)
        vis = self.grid.line_of_sight(near, cups)
        for s_, i, c, d, tt, v in zip(
            si.tolist(), ci.tolist(), cups.tolist(), dist.tolist(), t.tolist(), vis.tolist(), strict=True
        ):
            out[s_].append(SeenCup(i, (c[0], c[1]), d, tt, bool(v)))
        return out


# --------------------------------------------------------------------------- events


MIN_STEP_M = 1e-4
"""Points of a path closer than this to the one before are dropped (the last point stays): a step
of micrometres, where two cuts or two cells' borders meet, would be a pose a few microseconds
after the one before, and a log's reader that keeps times as float seconds sees it too fast."""


def _no_crumbs(pts: list[XY]) -> list[XY]:
    """``pts`` without the points within :data:`MIN_STEP_M` of the one kept before them; the
    first and the last point stay (the last replaces a kept point that is too close to it)."""
    if len(pts) < 3:
        return pts
    out = [pts[0]]
    for p in pts[1:-1]:
        q = out[-1]
        if math.hypot(p[0] - q[0], p[1] - q[1]) >= MIN_STEP_M:
            out.append(p)
    last = pts[-1]
    if len(out) > 1 and math.hypot(last[0] - out[-1][0], last[1] - out[-1][1]) < MIN_STEP_M:
        out[-1] = last
    else:
        out.append(last)
    return out


@dataclass(frozen=True)
class Pose:
    t_s: float
    x: float
    y: float
    yaw: float


@dataclass(frozen=True)
class CupEvent:
    t_s: float
    kind: str
    """One of :data:`CUP_KINDS`."""
    cup: int
    x: float
    y: float
    tray: int


@dataclass(frozen=True)
class StateChange:
    t_s: float
    behaviour: Behaviour
    cell: int
    cells_done: int
    cells_total: int
    tray: int
    cups_collected: int
    cups_unloaded: int
    distance_m: dict[str, float] = field(default_factory=dict)
    path: tuple[XY, ...] = ()
    """The polyline this behaviour drives: the transit route, the coverage path, the route to the
    station; back from a station, the path that was left. Empty for the other behaviours."""


@dataclass(frozen=True)
class Summary:
    t_s: float
    distance_m: float
    coverage_distance_m: float
    transit_distance_m: float
    detour_distance_m: float
    unload_distance_m: float
    cups_total: int
    cups_reachable: int
    cups_unreachable: int
    cups_collected: int
    cups_unloaded: int
    unload_trips: int
    sim_duration_s: float
    coverage_ratio: float
    cells_covered: int
    cells_total: int


Event = Pose | CupEvent | StateChange | Summary


# --------------------------------------------------------------------------- the stepper


class _Stepper:
    def __init__(self, plan: MissionPlan, routes: RouteService, sensor: CupSensor, options: MissionOptions) -> None:
        self.plan = plan
        self.routes = routes
        self.sensor = sensor
        self.o = options
        self.pos: XY = plan.start
        self.yaw = 0.0
        self.t_ns = 0
        """Simulated time, whole nanoseconds: each step is rounded up, so no step is faster than the limit."""
        self.tray: list[int] = []
        self.collected: set[int] = set()
        self.unloaded = 0
        self.trips = 0
        self.seen: set[int] = set()
        self.pending: set[int] = set()
        self.dist = {k: 0.0 for k in DISTANCE_KINDS}
        self.behaviour = Behaviour.SELECT_DESTINATION
        self.cell = -1
        self.cells_done = 0
        self.cells_total = len({c for c, _ in plan.order})
        self.covered: set[int] = set()
        self.path: list[XY] = [plan.start]
        self._paths: dict[Behaviour, tuple[XY, ...]] = {}
        self._scans: dict[tuple[XY, ...], Sequence[Sequence[SeenCup]]] = {}
        """Look-ahead: scans of polylines the stepper is about to drive, asked for in batches."""

    # -- events

    @property
    def t(self) -> float:
        return self.t_ns / 1e9

    def state(self, behaviour: Behaviour, path: Sequence[XY] | None = None) -> StateChange:
        """The change to ``behaviour``, driving ``path`` (None: the path of the behaviour
        resumed, as it was when it was left)."""
        self.behaviour = behaviour
        if path is None:
            path = self._paths.get(behaviour, ())
        self._paths[behaviour] = tuple(path)
        return StateChange(
            self.t,
            behaviour,
            self.cell,
            self.cells_done,
            self.cells_total,
            len(self.tray),
            len(self.collected),
            self.unloaded,
            dict(self.dist),
            tuple(path),
        )

    def _cup(self, kind: str, cup: int) -> CupEvent:
        x, y = self.plan.cups[cup]
        return CupEvent(self.t, kind, cup, x, y, len(self.tray))

    # -- motion

    def move(self, b: XY, kind: str) -> Iterator[Event]:
        """Drive straight to ``b`` in steps of at most the pose step, a pose after each."""
        a = self.pos
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        if length <= 1e-12:
            # Rounding apart (a path's end and the next one's start, computed by two cells): the
            # robot is at ``b``, so that what it drives next is the planned polyline, bit for bit
            # (the look-ahead's scans and the planned transits are keyed by it).
            self.pos = b
            return
        self.yaw = math.atan2(b[1] - a[1], b[0] - a[0])
        n = max(1, math.ceil(length / self.o.pose_step_m - 1e-9))
        for i in range(1, n + 1):
            f = i / n
            p = (a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f) if i < n else b
            self.t_ns += math.ceil((length / n) / self.o.speed_m_s * 1e9)
            self.dist[kind] += length / n
            self.pos = p
            yield Pose(self.t, p[0], p[1], self.yaw)
        self.path.append(b)

    def walk(self, points: Sequence[XY], kind: str, *, collect: bool = True) -> Iterator[Event]:
        """Drive along a polyline, scanning every segment and picking up cups on the way."""
        pts = self._from_here(self.pos, points)
        # One scan for the whole polyline (the sensor does not depend on where the robot is),
        # unless the look-ahead already has it.
        scans = self._scans.pop(tuple(pts), None)
        if scans is None:
            scans = self.sensor.scan_path(pts, self.o.sight_m) if len(pts) > 1 else []
        for (a, b), found in zip(itertools.pairwise(pts), scans, strict=True):
            yield from self.segment(a, b, kind, found, collect=collect)

    @staticmethod
    def _from_here(here: XY, points: Sequence[XY]) -> list[XY]:
        pts = _no_crumbs([here, *points] if points and points[0] != here else list(points))
        return pts

    def look_ahead(self, first: int, here: XY) -> Callable[[], None]:
        """Ask for the scans of the planned transits and paths of cells ``first`` to
        ``first + LOOK_AHEAD`` in one call, the robot then being at ``here``; the function returned
        waits for them and keeps them for :meth:`walk`.

        Only what the plan fixes in advance: where the robot will be at each transit's start is
        known because detours and unload trips come back to where they left. A polyline that
        turns out different is simply scanned when it is driven (the result is the same).
        """
        plan = self.plan
        polylines: list[list[XY]] = []
        for i in range(first, min(first + LOOK_AHEAD, len(plan.order))):
            path = plan.order[i][1]
            for line in (plan.transits[i], path):
                pts = self._from_here(here, line)
                if len(pts) > 1:
                    polylines.append(pts)
                here = pts[-1] if pts else here
        if not polylines:
            return lambda: None
        later = self.sensor.scan_paths_later(polylines, self.o.sight_m)

        def keep() -> None:
            for pts, scans in zip(polylines, later(), strict=True):
                self._scans[tuple(pts)] = scans

        return keep

    def segment(self, a: XY, b: XY, kind: str, found: Sequence[SeenCup], *, collect: bool) -> Iterator[Event]:
        """Drive ``a -> b``: a cup is detected where it first comes within sight of the robot,
        picked up where the robot passes nearest to it (if that is within the pickup radius)."""
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        if length <= 1e-12:
            yield from self.move(b, kind)  # no motion; the robot is at ``b``
            return
        stops: list[tuple[float, int, int]] = []  # (where on the segment, 0 detect / 1 pick, cup)
        sight = self.o.sight_m
        for c in found:
            if not c.visible or c.id in self.collected:
                continue
            if c.id not in self.seen:
                # First point of the segment within sight: from the unclamped foot of the
                # perpendicular (u) back by what the sight radius leaves beside the line (h).
                dx, dy = b[0] - a[0], b[1] - a[1]
                qx, qy = c.position[0] - a[0], c.position[1] - a[1]
                u = (qx * dx + qy * dy) / (length * length)
                h = abs(qx * dy - qy * dx) / length
                reach = math.sqrt(max(sight * sight - h * h, 0.0)) / length
                stops.append((min(max(0.0, u - reach), c.along), 0, c.id))
            if collect and c.distance_m <= self.o.pickup_m + 1e-9:
                stops.append((c.along, 1, c.id))
            else:
                self.pending.add(c.id)
        for where, what, cup in sorted(stops):
            if cup in self.collected:
                continue
            yield from self.move((a[0] + (b[0] - a[0]) * where, a[1] + (b[1] - a[1]) * where), kind)
            if what == 0:
                if cup not in self.seen:
                    self.seen.add(cup)
                    yield self._cup("detected", cup)
            else:
                yield from self.pick(cup)
        yield from self.move(b, kind)

    def pick(self, cup: int) -> Iterator[Event]:
        self.collected.add(cup)
        self.pending.discard(cup)
        self.tray.append(cup)
        yield self._cup("collected", cup)
        if len(self.tray) >= self.o.tray:
            yield from self.unload_trip(come_back=True)

    # -- unloading

    def nearest_station(self) -> Route:
        best: Route | None = None
        for st in self.plan.stations:
            try:
                r = self.routes.route(self.pos, st)
            except RouteError:
                continue
            if best is None or r.length_m < best.length_m:
                best = r
        if best is None:
            raise RouteError(f"no station is reachable from ({self.pos[0]:.2f}, {self.pos[1]:.2f}) m", self.pos)
        return best

    def unload_trip(self, *, come_back: bool) -> Iterator[Event]:
        previous = self.behaviour
        back_to = self.pos
        there = self.nearest_station()
        yield self.state(Behaviour.UNLOAD, there.points)
        # A full tray picks up nothing on the way to the station.
        yield from self.walk(there.points, "unload", collect=False)
        self.t_ns += math.ceil(self.o.unload_s * 1e9)
        if come_back:  # a trip because the tray was full; the final return is not counted as one
            self.trips += 1
        for cup in self.tray:
            self.unloaded += 1
            x, y = self.plan.cups[cup]
            yield CupEvent(self.t, "unloaded", cup, x, y, 0)
        self.tray.clear()
        if come_back:
            back = self.routes.route(self.pos, back_to)
            yield from self.walk(back.points, "unload")
            yield self.state(previous)

    # -- detours

    def detours(self, final: bool) -> Iterator[Event]:
        """Cups seen but not picked up: those whose approach point is in a covered cell (all of
        them at the end), nearest first, and back to where the robot left its path."""
        todo = {
            c
            for c in self.pending
            if c not in self.collected
            and self.plan.cups_reachable[c]
            and (final or self.plan.cup_cell[c] in self.covered or self.plan.cup_cell[c] < 0)
        }
        if not todo:
            return
        back_to = self.pos
        while todo:
            here = self.pos
            # todo holds reachable cups only: each has an approach point, not None
            cup = min(todo, key=lambda c: (math.dist(here, self.plan.cup_approach[c]), c))  # type: ignore[arg-type]
            todo.discard(cup)
            if cup in self.collected:
                continue
            target = self.plan.cup_approach[cup]
            assert target is not None
            r = self.routes.route(self.pos, target)
            yield from self.walk(r.points, "detour")
            if cup not in self.collected:
                yield from self.pick(cup)
        if not final and self.pos != back_to:
            r = self.routes.route(self.pos, back_to)
            yield from self.walk(r.points, "detour")

    # -- the decision maker

    def run(self) -> Iterator[Event]:
        plan = self.plan
        yield Pose(self.t, self.pos[0], self.pos[1], self.yaw)
        for cup, ok in enumerate(plan.cups_reachable):
            if not ok:
                yield self._cup("unreachable", cup)
        planned = len(plan.transits) == len(plan.order)
        pending = self.look_ahead(0, self.pos) if planned else None
        last_visit = {cell: i for i, (cell, _) in enumerate(plan.order)}
        for i, (cell, path) in enumerate(plan.order):
            self.cell = cell
            if pending is not None and i % LOOK_AHEAD == 0:
                # This stretch's scans were asked for one stretch ago; ask for the next one now.
                self._scans.clear()
                pending()
                nxt = i + LOOK_AHEAD
                pending = self.look_ahead(nxt, plan.order[nxt - 1][1][-1]) if nxt < len(plan.order) else None
            yield self.state(Behaviour.SELECT_DESTINATION, ())
            if planned and plan.transits[i] and plan.transits[i][0] == self.pos and plan.transits[i][-1] == path[0]:
                transit: Sequence[XY] = plan.transits[i]
            else:
                transit = self.routes.route(self.pos, path[0]).points
            yield self.state(Behaviour.GO_TO_DESTINATION, transit)
            yield from self.walk(transit, "transit")
            yield self.state(Behaviour.COVER_CELL, path)
            yield from self.walk(path, "coverage")
            if last_visit[cell] == i:
                self.covered.add(cell)
                self.cells_done += 1
            yield from self.detours(final=False)
        self.cell = -1
        # Cups seen on the way to a detour are fetched too; at the very end, a pickable cup that
        # no scan ever caught (hidden from every line) is fetched from its approach point.
        while any(c not in self.collected and self.plan.cups_reachable[c] for c in self.pending):
            yield from self.detours(final=True)
        self.pending.update(c for c, ok in enumerate(plan.cups_reachable) if ok and c not in self.collected)
        while any(c not in self.collected and self.plan.cups_reachable[c] for c in self.pending):
            yield from self.detours(final=True)
        yield from self.unload_trip(come_back=False)
        yield self.state(Behaviour.DONE, ())


def run_mission(
    plan: MissionPlan,
    routes: RouteService,
    sensor: CupSensor,
    options: MissionOptions = MissionOptions(),
    *,
    coverage: CoverageJudge | None = None,
) -> Iterator[Event]:
    """Run the mission; yields poses, cup events and state changes, and last a :class:`Summary`.

    ``coverage`` measures the swept floor for the summary's ``coverage_ratio`` (nan without).
    """
    s = _Stepper(plan, routes, sensor, options)
    yield from s.run()
    ratio = coverage.ratio(s.path) if coverage is not None else math.nan
    reachable = sum(plan.cups_reachable)
    yield Summary(
        t_s=s.t,
        distance_m=sum(s.dist.values()),
        coverage_distance_m=s.dist["coverage"],
        transit_distance_m=s.dist["transit"],
        detour_distance_m=s.dist["detour"],
        unload_distance_m=s.dist["unload"],
        cups_total=len(plan.cups),
        cups_reachable=reachable,
        cups_unreachable=len(plan.cups) - reachable,
        cups_collected=len(s.collected),
        cups_unloaded=s.unloaded,
        unload_trips=s.trips,
        sim_duration_s=s.t,
        coverage_ratio=ratio,
        cells_covered=s.cells_done,
        cells_total=s.cells_total,
    )
