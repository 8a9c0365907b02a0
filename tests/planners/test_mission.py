"""The pure mission on tiny maps with exact expectations."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from shapely.geometry import LineString

from planners.errors import ParameterError
from planners.maps import GridMap, grid_from_image
from planners.metrics import CoverageJudge
from planners.mission import (
    CupEvent,
    GridCupSensor,
    LocalRoutes,
    MissionOptions,
    MissionPlan,
    Pose,
    StateChange,
    Summary,
    run_mission,
)
from planners.pipeline import plan


def room_with_cups(cups: list[tuple[int, int]], size: int = 50) -> GridMap:
    """A 4.6 x 4.6 m room (walls of 2 px) with a station at its lower-left and cups at pixels."""
    img = np.zeros((size, size), np.uint8)
    img[2:-2, 2:-2] = 255
    img[size - 10, 10] = 100
    for r, c in cups:
        img[r, c] = 150
    return grid_from_image(img)


def run(grid: GridMap, **opts: object) -> tuple[list[object], Summary]:
    p = plan(grid)
    events = list(
        run_mission(
            MissionPlan.from_plan(p),
            LocalRoutes(p.roadmap),
            GridCupSensor(grid),
            MissionOptions(**opts),
            coverage=CoverageJudge(p.cspace),
        )
    )  # type: ignore[arg-type]
    summary = events[-1]
    assert isinstance(summary, Summary)
    return events, summary


def cup_events(events: list[object], kind: str) -> list[int]:
    return [e.cup for e in events if isinstance(e, CupEvent) and e.kind == kind]


def test_three_cups_and_a_tray_of_two_make_one_unload_trip() -> None:
    events, s = run(room_with_cups([(15, 15), (25, 30), (35, 20)]), tray=2)
    assert (s.cups_total, s.cups_reachable, s.cups_collected, s.cups_unloaded, s.unload_trips) == (3, 3, 3, 3, 1)
    assert sorted(cup_events(events, "collected")) == [0, 1, 2]
    assert sorted(cup_events(events, "unloaded")) == [0, 1, 2]
    # the tray never holds more than two
    assert max(e.tray for e in events if isinstance(e, CupEvent)) == 2


def test_a_tray_that_never_fills_makes_no_trip_and_unloads_at_the_end() -> None:
    events, s = run(room_with_cups([(15, 15), (25, 30), (35, 20)]))
    assert (s.cups_collected, s.cups_unloaded, s.unload_trips) == (3, 3, 0)
    last_unload = max(i for i, e in enumerate(events) if isinstance(e, CupEvent) and e.kind == "unloaded")
    assert all(not isinstance(e, CupEvent) or e.kind == "unloaded" for e in events[last_unload - 2 : last_unload + 1])


def test_room_is_one_cell_and_its_floor_is_swept() -> None:
    grid = room_with_cups([])
    p = plan(grid)
    events, s = run(grid)
    assert (s.cells_total, s.cells_covered) == (1, 1)
    (path,) = p.paths()
    # one convex cell: transit is the straight line from the station to the path's first corner,
    # the coverage distance is the path and its detours into the pockets at the line ends, the
    # final return the straight line back to the station
    assert s.transit_distance_m == pytest.approx(math.dist(p.cspace.start_m, path.start))
    assert p.fills > 0
    assert s.coverage_distance_m == pytest.approx(path.length_m + p.fill_m)
    assert s.unload_distance_m == pytest.approx(math.dist(path.end, tuple(grid.stations_m[0])))
    assert s.detour_distance_m == 0.0
    # n lines across the room leave n - 1 wall pockets of (2 - pi/2) r^2 at the line ends
    judge = CoverageJudge(p.cspace)
    pocket_px = (path.lines - 1) * (2 - math.pi / 2) * 0.4**2 / 0.01
    assert judge.total - judge.swept([(e.x, e.y) for e in events if isinstance(e, Pose)]).sum() <= pocket_px * 1.5


def test_distances_add_up_and_agree_with_the_poses() -> None:
    events, s = run(room_with_cups([(15, 15), (25, 30), (35, 20)]), tray=2)
    poses = [(e.x, e.y) for e in events if isinstance(e, Pose)]
    driven = LineString(poses).length
    assert s.distance_m == pytest.approx(driven, rel=1e-9)
    assert s.distance_m == pytest.approx(
        s.coverage_distance_m + s.transit_distance_m + s.detour_distance_m + s.unload_distance_m
    )
    assert s.sim_duration_s == pytest.approx(s.distance_m / (5.0 / 3.6))


def test_poses_are_at_most_half_a_metre_apart_and_never_faster_than_the_limit() -> None:
    events, _ = run(room_with_cups([(15, 15)]))
    poses = [e for e in events if isinstance(e, Pose)]
    for a, b in itertools.pairwise(poses):
        d = math.hypot(b.x - a.x, b.y - a.y)
        assert d <= 0.5 + 1e-9
        if b.t_s > a.t_s:
            assert d / (b.t_s - a.t_s) <= 5.0 / 3.6 + 1e-9


def test_the_path_stays_in_the_configuration_space_and_ends_at_a_station() -> None:
    grid = room_with_cups([(15, 15), (25, 30)])
    p = plan(grid)
    events, _ = run(grid)
    poses = [(e.x, e.y) for e in events if isinstance(e, Pose)]
    assert p.cspace.polygon.buffer(1e-6).covers(LineString(poses))
    assert math.dist(poses[-1], tuple(grid.stations_m[0])) < 1e-9
    assert math.dist(poses[0], p.cspace.start_m) == 0.0


def test_a_cup_in_a_closed_room_is_unreachable_and_reported() -> None:
    img = np.zeros((50, 80), np.uint8)
    img[2:-2, 2:40] = 255
    img[2:-2, 45:-2] = 255  # a second room with no door
    img[40, 10] = 100
    img[20, 60] = 150
    events, s = run(grid_from_image(img))
    assert (s.cups_total, s.cups_reachable, s.cups_unreachable, s.cups_collected) == (1, 0, 1, 0)
    assert cup_events(events, "unreachable") == [0]


def test_the_same_plan_gives_the_same_events() -> None:
    grid = room_with_cups([(15, 15), (25, 30), (35, 20)])
    a, _ = run(grid, tray=2)
    b, _ = run(grid, tray=2)
    assert a == b


def test_states_follow_the_seed_behaviours() -> None:
    events, _ = run(room_with_cups([(15, 15), (25, 30), (35, 20)]), tray=2)
    names = [e.behaviour for e in events if isinstance(e, StateChange)]
    assert names[:3] == ["select_destination", "go_to_destination", "cover_cell"]
    assert "unload" in names and names[-1] == "done"


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("tray", 0, "tray must be a whole number > 0, got 0"),
        ("tray", 2.5, "tray must be a whole number > 0, got 2.5"),
        ("speed_kmh", -1.0, "speed_kmh must be a number > 0, got -1.0"),
        ("speed_kmh", math.nan, "speed_kmh must be a number > 0, got nan"),
        ("sight_m", 0.0, "sight_m must be a number > 0"),
        ("pickup_m", "1", "pickup_m must be a number > 0, got '1'"),
        ("unload_s", -5.0, "unload_s must be a number >= 0, got -5.0"),
    ],
)
def test_bad_options(field: str, value: object, match: str) -> None:
    with pytest.raises(ParameterError, match=match.replace("(", r"\(").replace(")", r"\)")):
        MissionOptions(**{field: value})  # type: ignore[arg-type]


def test_the_bundled_map_mission(institute_plan) -> None:  # type: ignore[no-untyped-def]
    p = institute_plan
    events = list(
        run_mission(
            MissionPlan.from_plan(p), LocalRoutes(p.roadmap), GridCupSensor(p.grid), coverage=CoverageJudge(p.cspace)
        )
    )
    s = events[-1]
    assert s.cups_collected == s.cups_unloaded == s.cups_reachable == int(p.cups_reachable.sum())
    assert s.cells_covered == s.cells_total == len(p.decomposition.cells)
    # measured by the judge's definitions (the floor the disc reaches), with the detours into the
    # pockets between line ends (planners.fill); 0.9949 without them
    assert round(s.coverage_ratio, 4) == 0.9956
    assert s.coverage_distance_m + s.transit_distance_m <= 1.20 * CoverageJudge(p.cspace).total * 0.01 / 0.8
    assert s.unload_trips == s.cups_collected // 20
    tray = [e.tray for e in events if isinstance(e, CupEvent)]
    assert max(tray) == 20


def test_cups_are_detected_within_sight_and_collected_within_reach(institute_plan) -> None:  # type: ignore[no-untyped-def]
    p = institute_plan
    here = None
    for e in run_mission(MissionPlan.from_plan(p), LocalRoutes(p.roadmap), GridCupSensor(p.grid)):
        if isinstance(e, Pose):
            here = (e.x, e.y)
        elif isinstance(e, CupEvent) and e.kind in ("detected", "collected"):
            limit = 2.0 if e.kind == "detected" else 1.0
            assert math.dist(here, (e.x, e.y)) <= limit + 1e-6, e


class CountingRoutes(LocalRoutes):
    def __init__(self, roadmap) -> None:  # type: ignore[no-untyped-def]
        super().__init__(roadmap)
        self.calls = 0

    def route(self, a, b):  # type: ignore[no-untyped-def]
        self.calls += 1
        return super().route(a, b)


class CountingSensor(GridCupSensor):
    def __init__(self, grid: GridMap) -> None:
        super().__init__(grid)
        self.batches = 0
        self.single = 0

    def scan_paths_later(self, paths, radius_m):  # type: ignore[no-untyped-def]
        self.batches += 1
        return super().scan_paths_later(paths, radius_m)

    def scan_path(self, points, radius_m):  # type: ignore[no-untyped-def]
        self.single += 1
        return super().scan_path(points, radius_m)


def test_planned_transits_and_look_ahead_scans_give_the_same_events(institute_plan) -> None:  # type: ignore[no-untyped-def]
    """The plan's transit routes and the batched scans ahead are only a shortcut: without them
    (every route asked for, every polyline scanned as it is driven) the events are identical."""
    from dataclasses import replace

    from planners.mission import LOOK_AHEAD

    p = institute_plan
    mp = MissionPlan.from_plan(p)
    assert len(mp.transits) == len(mp.order)
    fast_routes, fast_sensor = CountingRoutes(p.roadmap), CountingSensor(p.grid)
    slow_routes, slow_sensor = CountingRoutes(p.roadmap), CountingSensor(p.grid)
    fast = list(run_mission(mp, fast_routes, fast_sensor))
    slow = list(run_mission(replace(mp, transits=()), slow_routes, slow_sensor))
    assert fast == slow
    cells = len(mp.order)
    assert fast_sensor.batches == -(-cells // LOOK_AHEAD)
    assert slow_sensor.batches == 0
    # Without the plan's routes the stepper asks for one per cell, beside the unload trips and detours.
    assert slow_routes.calls == fast_routes.calls + cells
    # With the look-ahead only unload trips and detours are scanned one by one.
    assert fast_sensor.single < slow_sensor.single - cells


def test_scan_paths_never_joins_two_polylines() -> None:
    grid = room_with_cups([(25, 25)])
    sensor = GridCupSensor(grid)
    (cup,) = [tuple(c) for c in grid.cups_m.tolist()]
    far = (cup[0] - 1.5, cup[1] - 1.5)
    a = [far, (far[0] + 0.2, far[1])]  # both ends 1.9+ m from the cup: sees nothing
    b = [(far[0], far[1] + 3.0), (far[0] + 0.2, far[1] + 3.0)]
    # The join from a's end to b's start would pass within 1.5 m of the cup: it is not a segment.
    per = sensor.scan_paths([a, b, [far]], 1.6)
    assert [len(x) for x in per] == [1, 1, 0]
    assert per == [sensor.scan_path(a, 1.6), sensor.scan_path(b, 1.6), []]
    assert per[0] == [[]] and per[1] == [[]]
    joined = sensor.scan_path([a[1], b[0]], 1.6)
    assert [c.id for c in joined[0]] == [0]
