"""planners.pipeline: the whole offline plan, on the shared maps and once on the bundled map."""

from __future__ import annotations

import itertools
import math
import re

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from shapely.geometry import LineString

from planners.cells import is_convex
from planners.coverage import monotone_base
from planners.errors import ParameterError, StationError
from planners.maps import GridMap, grid_from_image
from planners.pipeline import Plan, PlanOptions, cup_access, plan
from planners.tour import Pockets
from tests.planners.random_maps import Case, rectilinear_maps

XY = tuple[float, float]

STATS_KEYS = {
    "cells",
    "soft_edges",
    "hard_edges",
    "reflex_vertices",
    "cells_unconnected",
    "cspace_area_m2",
    "unreachable_regions",
    "unreachable_area_m2",
    "spacing_m",
    "coverage_length_m",
    "coverage_turns",
    "closed_paths",
    "transit_dfs_m",
    "transit_m",
    "transit_ratio",
    "order",
    "cups_total",
    "cups_reachable",
    "cups_unreachable",
    "lines_shared",
    "fill_m",
    "fills",
    "outline",
    "convex_cells",
    "swept",
}


def without_detours(points: tuple[XY, ...]) -> tuple[XY, ...]:
    """A visit's points without the detours into the gaps of the sweep (planners.fill splices each
    in as ``leave, goal, leave``)."""
    out: list[XY] = []
    for p in points:
        out.append(p)
        if len(out) >= 3 and out[-1] == out[-3] and out[-2] != out[-1]:
            del out[-2:]
    return tuple(out)


def route_length(p: Plan, legs: list[tuple[XY, XY]]) -> float:
    """Transit as the issue defines it: start -> entry of the first cell, exit -> next entry, ..."""
    here, total = p.cspace.start_m, 0.0
    for entry, exit_ in legs:
        total += p.roadmap.route(here, entry).length_m
        here = exit_
    return total


def check_shared_lines_swept(p: Plan) -> None:
    """Every point of a cell that leaves a line to a neighbour, and of those neighbours, is within
    half a spacing of the paths of the cell and its neighbours."""
    d = p.decomposition
    h = p.options.spacing / 2
    pieces: dict[int, list[tuple[XY, ...]]] = {}
    for visit in p.visits:
        pieces.setdefault(visit.cell, []).append(without_detours(visit.points))
    swept: dict[int, shapely.Geometry] = {}

    def of(c: int) -> shapely.Geometry:
        if c not in swept:
            segs: list[shapely.Geometry] = []
            for pts in pieces[c]:
                arr = np.asarray(pts)
                segs += (
                    list(shapely.linestrings(np.stack([arr[:-1], arr[1:]], axis=1)))
                    if len(arr) > 1
                    else [shapely.Point(arr[0])]
                )
            swept[c] = shapely.union_all(shapely.buffer(segs, h + 1e-6, quad_segs=32))
        return swept[c]

    cells = set(p.shared_sides) | {n for c in p.shared_sides for n, _ in d.neighbours(c)}
    for c in sorted(cells):
        near = shapely.union_all([of(c), *(of(n) for n, _ in d.neighbours(c))])
        assert d.cells[c].shape().difference(near).area <= 1e-6, c


def check_consistent(p: Plan) -> None:
    d = p.decomposition
    cells = [c for c, _ in p.order]
    assert sorted(cells) == sorted(p.cells_to_cover) == list(range(len(d.cells)))
    assert list(dict.fromkeys(v.cell for v in p.visits)) == cells
    assert sorted(p.dfs_order) == list(range(len(d.cells)))
    assert p.dfs_order[0] == p.start_cell
    assert d.cells[p.start_cell].shape().buffer(1e-6).covers(shapely.Point(p.cspace.start_m))
    assert all(0 <= v < p.coverage[c].variants for c, v in p.order)
    # closed paths (variants 4 and up) only for dead ends, entered and left through their door
    pockets = Pockets.of(d, p.cells_to_cover, p.start_cell)
    for c, v in p.order:
        if v >= 4:
            door = pockets.dead_end_door(c)
            assert c != p.start_cell and door is not None
            assert p.coverage[c].start(v) == p.coverage[c].end(v)
            assert LineString([door.a, door.b]).distance(shapely.Point(p.coverage[c].start(v))) <= p.options.spacing
    assert p.coverage_length_m == pytest.approx(sum(path.length_m for path in p.paths()))
    assert [path.cell for path in p.paths()] == cells
    for path in p.paths():
        assert d.cells[path.cell].shape().buffer(1e-7).covers(LineString(path.points))
    # A cell's visits drive its whole path, piece after piece, each piece inside the cell
    pieces: dict[int, list[tuple[XY, ...]]] = {}
    for visit in p.visits:
        assert visit.variant == dict(p.order)[visit.cell]
        pieces.setdefault(visit.cell, []).append(without_detours(visit.points))
    for c, v in p.order:
        path = p.coverage[c].path(v)
        run = pieces[c]
        assert run[0][0] == path.start and run[-1][-1] == path.end
        assert all(a[-1] == b[0] for a, b in itertools.pairwise(run))
        assert sum(LineString(x).length if len(x) > 1 else 0.0 for x in run) == pytest.approx(path.length_m)
        if len(run) > 1:
            assert LineString([q for x in run for q in x]).buffer(1e-7).covers(LineString(path.points))
    assert p.transit_m == pytest.approx(route_length(p, [(v.points[0], v.points[-1]) for v in p.visits]))
    st = p.stats()
    assert st["transit_m"] == round(p.transit_m, 3) and st["transit_dfs_m"] == round(p.transit_dfs_m, 3)
    if p.transit_dfs_m > 0:
        assert st["transit_ratio"] == round(p.transit_m / p.transit_dfs_m, 4)
    assert set(st) == STATS_KEYS
    assert st["closed_paths"] == sum(v >= 4 for _, v in p.order)
    assert st["coverage_turns"] == sum(path.lines - 1 for path in p.paths())
    assert st["cups_reachable"] + st["cups_unreachable"] == st["cups_total"] == len(p.grid.cups_m)
    assert st["cells"] == len(d.cells) and st["soft_edges"] == len(d.soft_edges)
    assert st["hard_edges"] == len(d.edges) - len(d.soft_edges)
    stages = {"cspace", "cells", "roadmap", "coverage", "order", "fill", "cups"}
    # The other outline's plan, when the square's tour misses floor, is timed as one more stage.
    assert set(p.stage_s) == (
        stages | {"other outline"} if p.swept is not None and "other outline" in p.stage_s else stages
    )
    if "other outline" in p.stage_s:
        assert p.cspace.erosion in ("square", "octagon")


class TestSharedMaps:
    def test_square_room(self, square: GridMap) -> None:
        p = plan(square)
        check_consistent(p)
        st = p.stats()
        assert (st["cells"], st["soft_edges"], st["hard_edges"]) == (1, 0, 4)
        assert st["cspace_area_m2"] == 10.24
        # 3.2 m wide at 0.8 m: 5 lines of 3.2 m and 4 joins of 0.8 m
        assert st["coverage_length_m"] == pytest.approx(19.2)
        assert st["spacing_m"] == 0.8
        # the nearest corner of the cell from the station (3.05, 2.95) is (4.6, 1.4)
        assert p.transit_m == pytest.approx(1.55 * math.sqrt(2))
        assert p.paths()[0].start == pytest.approx((4.6, 1.4))
        assert (st["cups_total"], st["unreachable_regions"], st["cells_unconnected"]) == (0, 0, 0)

    def test_l_shape(self, l_shape: GridMap) -> None:
        p = plan(l_shape)
        check_consistent(p)
        assert (p.stats()["cells"], p.stats()["soft_edges"]) == (2, 1)
        # the start's 1.2 x 5.2 m cell: three lines along it 0.6 m apart (across, 8 lines and 7
        # turns would be 14.8 m but count 3.5 m more for the turns); the other, 1.2 x 4 m, a dead
        # end, by a closed path from its door: 6 lines across it 0.8 m apart, the 4 in the middle
        # 0.4 m short of the corridor back along its left side, 5 joins of 0.8 m and the corridor
        assert p.coverage_length_m == pytest.approx(3 * 5.2 + 2 * 0.6 + (1.2 + 4 * 0.8 + 1.2 + 5 * 0.8 + 4.0))
        ((c, v),) = [(c, v) for c, v in p.order if c != p.start_cell]
        assert v == 4 and p.coverage[c].lines_of(v) == 6

    def test_pillar(self, pillar: GridMap) -> None:
        p = plan(pillar, PlanOptions(outline="square"))  # the square's four cells round the pillar
        check_consistent(p)
        assert (p.stats()["cells"], p.stats()["soft_edges"]) == (4, 4)
        # the ring is 1.7 m wide all round, so is every piece: each is swept across, by lines of
        # 1.7 m, ceil(its length / 0.8) + 1 of them, joined along its length (5.2, 3.5, 3.5 and
        # 1.8 m: 8, 6, 6 and 4 lines); 4 lines along each piece would be 62.8 m in all
        assert p.coverage_length_m == pytest.approx(1.7 * (8 + 6 + 6 + 4) + 5.2 + 3.5 + 3.5 + 1.8)

    def test_a_hall_with_pillars_leaves_lines_to_neighbours(self) -> None:
        # A 13 x 5 m hall with three pillars in a row, cut into columns: beside each pillar a
        # column 4.2 m high, above and below it a 1.8 x 1.2 m cell between two columns.
        img = np.zeros((70, 150), np.uint8)
        img[10:60, 10:140] = 255
        for x in (40, 75, 110):
            img[30:40, x : x + 10] = 0
        img[15, 15] = 100
        p = plan(grid_from_image(img), PlanOptions(outline="square"))  # the square's columns
        check_consistent(p)
        check_shared_lines_swept(p)
        cells = p.decomposition.cells
        assert len(cells) == 10
        # The cell above the first pillar, 1.8 m wide, 1.2 m high, has the first column's line
        # (along y, on their shared border) beside it: its own lines turn to run along y too, and
        # 3 of them, from 0.8 m in (0.8, 1.3 and 1.8 m): 4.6 m, where 3 lines along x took 6.6 m.
        c = next(c.id for c in cells if c.polygon[0] == pytest.approx((3.6, 5.6)))
        assert p.shared_sides[c] == {0}
        cov = p.coverage[c]
        assert (cov.lines, cov.direction) == (3, (0.0, -1.0))
        assert cov.length_m(0) == pytest.approx(3 * 1.2 + 1.0)
        assert p.stats()["lines_shared"] == 4

    def test_two_rooms(self, two_rooms: GridMap) -> None:
        p = plan(two_rooms)
        check_consistent(p)
        assert (p.stats()["cells"], p.stats()["soft_edges"]) == (3, 2)
        # the start's room: 5 lines of 3.2 m and 4 joins of 0.8 m; the 1.8 x 0.2 m passage, a dead
        # end with the other room behind it, by a closed path from its door: its 2 lines along it,
        # out and back; the other room, a dead end, by a closed path from its door: the corridor
        # along its bottom (3.2 m), the first and last of 6 lines 0.64 m apart whole, the 4 others
        # 0.64 m short of the corridor (0.4 + sqrt(0.4^2 - 0.32^2): their ends, not joined there,
        # still reach the corridor's band), 5 joins. With the fewest lines, 5, 0.8 m apart (0.4 m
        # short, the first run there and back: 24.0 m and 4 turns) it would cost more.
        assert p.coverage_length_m == pytest.approx(19.2 + 2 * (1.8 + 0.2) + (3.2 + 2 * 3.2 + 4 * 2.56 + 5 * 0.64))
        assert p.dfs_order == (0, 1, 2)
        # each room is spliced in where the path it hangs off passes its door: the tour goes out of
        # the start's room, through the passage into the other room and back the same way
        assert [v.cell for v in p.visits] == [0, 1, 2, 1, 0]
        assert [v for _, v in p.order][1:] == [4, 4]
        assert p.visits[1].points[-1] == p.visits[3].points[0]
        assert p.visits[0].points[-1] == p.visits[4].points[0]

    def test_default_order_is_no_worse_than_dfs(self, two_rooms: GridMap) -> None:
        p = plan(two_rooms)
        assert p.transit_m <= p.transit_dfs_m + 1e-9

    def test_stats_route_the_dfs_order_only_when_asked(self, two_rooms: GridMap) -> None:
        p = plan(two_rooms)
        assert p.transit_dfs_known is None  # the straight-line bound already ruled the DFS out
        lean = p.stats(dfs=False)
        assert lean["transit_dfs_m"] is None and lean["transit_ratio"] is None and p.transit_dfs_known is None
        full = p.stats()
        assert full["transit_dfs_m"] == round(p.transit_dfs_m, 3) and full["transit_dfs_m"] > 0
        assert p.stats(dfs=False) == full  # once routed, it is known
        assert {k: v for k, v in lean.items() if not k.startswith("transit_") or k == "transit_m"} == {
            k: v for k, v in full.items() if not k.startswith("transit_") or k == "transit_m"
        }

    def test_square_room_unswept_floor_is_the_wall_pockets(self, square: GridMap) -> None:
        # The floor the disc can reach is the configuration space grown by r. Lines 2 r apart
        # that end on a wall, joined on alternate sides, leave one pocket of (2 - pi/2) r^2 between
        # every other pair of line ends: 5 lines across the 3.2 m wide room leave 4 pockets.
        p = plan(square)
        r = p.options.robot_radius_m
        (path,) = p.paths()
        assert path.lines == 5
        swept = LineString(path.points).buffer(r, quad_segs=64)
        reachable_floor = p.cspace.polygon.buffer(r, quad_segs=64)
        assert reachable_floor.difference(swept).area == pytest.approx(4 * (2 - math.pi / 2) * r * r, rel=0.01)

    def test_cspace_is_swept(self, two_rooms: GridMap) -> None:
        p = plan(two_rooms)
        r = p.options.robot_radius_m
        swept = shapely.union_all([LineString(path.points).buffer(r, quad_segs=32) for path in p.paths()])
        assert p.cspace.polygon.difference(swept).area < 1e-6


class TestOptions:
    def test_defaults(self) -> None:
        o = PlanOptions()
        assert (o.robot_radius_m, o.task, o.spacing_m, o.sight_m, o.pickup_m, o.turn_cost_m) == (
            0.4,
            "sweep",
            None,
            2.0,
            1.0,
            0.5,
        )
        assert o.spacing == 0.8

    def test_spacing_from_the_task(self) -> None:
        assert PlanOptions(task="cups").spacing == 4.0
        assert PlanOptions(task="cups", sight_m=1.5).spacing == 3.0
        assert PlanOptions(robot_radius_m=0.3).spacing == pytest.approx(0.6)
        assert PlanOptions(task="cups", spacing_m=1.0).spacing == 1.0

    def test_cups_task(self, square: GridMap) -> None:
        p = plan(square, PlanOptions(task="cups"))
        # 3.2 m wide at 4 m: the two boundary lines and one join
        assert p.paths()[0].lines == 2
        assert p.coverage_length_m == pytest.approx(3 * 3.2)
        assert p.stats()["spacing_m"] == 4.0

    def test_explicit_start(self, two_rooms: GridMap) -> None:
        p = plan(two_rooms, PlanOptions(start_m=(8.0, 3.0)))
        assert p.cspace.start_m == (8.0, 3.0)
        assert p.start_cell == 2
        assert p.dfs_order == (2, 1, 0)

    @pytest.mark.parametrize("field", ["robot_radius_m", "spacing_m", "sight_m", "pickup_m"])
    @pytest.mark.parametrize("value", [0, -1.0, float("nan"), float("inf"), "1"])
    def test_bad_numbers(self, field: str, value: object) -> None:
        with pytest.raises(
            ParameterError, match=re.escape(f"{field} must be a positive number of metres, got {value!r}")
        ) as exc:
            PlanOptions(**{field: value})  # type: ignore[arg-type]
        assert exc.value.name == field

    @pytest.mark.parametrize("value", [-0.5, float("nan"), float("inf"), "1", True, None])
    def test_bad_turn_cost(self, value: object) -> None:
        with pytest.raises(
            ParameterError, match=re.escape(f"turn_cost_m must be a number of metres, 0 or more, got {value!r}")
        ) as exc:
            PlanOptions(turn_cost_m=value)  # type: ignore[arg-type]
        assert exc.value.name == "turn_cost_m"

    def test_turn_cost_picks_the_sweep_direction(self, l_shape: GridMap) -> None:
        # The start's 1.2 x 5.2 m cell: 3 lines along it (16.8 m, 2 turns) or 8 across (14.8 m,
        # 7 turns): across when 5 turns cost less than 2 m.
        def start_cell(cost: float) -> tuple[int, float]:
            p = plan(l_shape, PlanOptions(turn_cost_m=cost))
            cov = p.coverage[p.start_cell]
            return cov.lines, cov.length_m(0)

        assert start_cell(0.39) == (8, pytest.approx(14.8))
        assert start_cell(0.41) == (3, pytest.approx(16.8))

    def test_bad_task(self) -> None:
        with pytest.raises(ParameterError, match=re.escape("task must be one of sweep, cups, got 'mop'")):
            PlanOptions(task="mop")  # type: ignore[arg-type]

    def test_on_stage(self, square: GridMap) -> None:
        stages = ["cspace", "cells", "roadmap", "coverage", "order", "fill", "cups"]
        seen: list[str] = []
        plan(square, PlanOptions(outline="square"), on_stage=seen.append)
        assert seen == stages
        # A room without obstacle corners: the octagon's space would be the square's.
        seen.clear()
        p = plan(square, on_stage=seen.append)
        assert seen == stages and p.swept is not None and p.swept < 0.9955

    def test_on_stage_of_the_octagons_plan(self, pillar: GridMap) -> None:
        # Where the square's tour misses floor (round the pillar's corners), the octagon's plan follows.
        stages = ["cspace", "cells", "roadmap", "coverage", "order", "fill", "cups"]
        seen: list[str] = []
        p = plan(pillar, on_stage=seen.append)
        assert p.swept is not None and "other outline" in p.stage_s
        assert seen == stages + [f"octagon {s}" for s in stages]

    def test_a_failing_octagon_plan_leaves_the_squares(self, pillar: GridMap, monkeypatch: pytest.MonkeyPatch) -> None:
        import planners.pipeline as pipeline

        real = pipeline._plan

        def octagon_fails(
            grid: GridMap, options: PlanOptions, on_stage: object, erosion: str, like: object = None
        ) -> Plan:
            if erosion == "octagon":
                raise ParameterError("erosion", erosion, "a plan that fails")
            return real(grid, options, on_stage, erosion, like)  # type: ignore[arg-type]

        monkeypatch.setattr(pipeline, "_plan", octagon_fails)
        p = plan(pillar)
        assert p.cspace.erosion == "square" and "other outline" in p.stage_s

    def test_outline(self, square: GridMap) -> None:
        assert plan(square, PlanOptions(outline="octagon")).cspace.erosion == "octagon"
        assert plan(square, PlanOptions(outline="square")).cspace.erosion == "square"
        with pytest.raises(ParameterError, match="outline"):
            PlanOptions(outline="disc")


class TestCups:
    def reachable(self, img: np.ndarray, **options: float) -> list[bool]:
        return plan(grid_from_image(img), PlanOptions(**options)).cups_reachable.tolist()  # type: ignore[arg-type]

    def test_cup_near_the_wall_is_reachable(self, square_img: np.ndarray) -> None:
        img = square_img
        img[13, 30] = 150  # 0.05 m beyond the configuration space
        img[10, 10] = 150  # in the corner, 0.49 m from it
        assert self.reachable(img) == [True, True]

    def test_cup_behind_a_one_pixel_wall(self, square_img: np.ndarray) -> None:
        img = square_img
        img[16, 10:50] = 0  # seals off rows 10..15: a 0.6 m strip the robot cannot enter
        img[13, 30] = 150  # 0.75 m from the configuration space, within reach but out of sight
        assert self.reachable(img) == [False]

    def test_cup_in_a_closed_room(self, two_rooms_img: np.ndarray) -> None:
        img = two_rooms_img
        img[25:35, 50:60] = 0
        img[20, 20] = 150
        img[20, 80] = 150
        p = plan(grid_from_image(img))
        assert p.cups_reachable.tolist() == [True, False]
        st = p.stats()
        assert (st["cups_total"], st["cups_reachable"], st["cups_unreachable"]) == (2, 1, 1)
        assert (st["unreachable_regions"], st["unreachable_area_m2"]) == (1, 10.24)

    def test_pickup_radius(self, square_img: np.ndarray) -> None:
        img = square_img
        img[10, 30] = 150  # at y = 4.95, 0.35 m above the configuration space (y <= 4.6)
        assert self.reachable(img, pickup_m=0.36) == [True]
        assert self.reachable(img, pickup_m=0.3) == [False]

    def test_cup_behind_a_diagonal_wall(self, square_img: np.ndarray) -> None:
        img = square_img
        for i in range(16):
            img[25 - i, 10 + i] = 0  # from (10, 25) to (25, 10): seals the top-left corner
        img[12, 20] = 150
        assert self.reachable(img) == [False]


@settings(max_examples=25)
@given(rectilinear_maps())
def test_property_plan(case: Case) -> None:
    img, radius, (col, row) = case
    img = img.copy()
    img[row, col] = 100
    free_rows, free_cols = np.nonzero(img == 255)
    img[free_rows[::97], free_cols[::97]] = 150  # a few cups, some of them perhaps out of reach
    try:
        p = plan(grid_from_image(img), PlanOptions(robot_radius_m=radius))
    except StationError:
        return  # a pillar or a one-pixel wall landed on the station
    check_consistent(p)
    check_shared_lines_swept(p)
    inside = p.cspace.polygon.buffer(1e-6)
    here = p.cspace.start_m
    for path in p.paths():
        route = p.roadmap.route(here, path.start)
        assert inside.covers(LineString(route.points) if len(route.points) > 1 else shapely.Point(route.points[0]))
        here = path.end


# --------------------------------------------------------------------------- the bundled map


class TestInstitute:
    def test_consistent(self, institute_plan: Plan) -> None:
        check_consistent(institute_plan)

    def test_lines_left_to_a_neighbour_leave_no_floor_unswept(self, institute_plan: Plan) -> None:
        p = institute_plan
        assert p.stats()["lines_shared"] > 100
        check_shared_lines_swept(p)

    def test_cells(self, institute_plan: Plan) -> None:
        p = institute_plan
        # Routes go through convex cells; the plan's cells are those, or sweep regions (a
        # rectangle and the thin cells beside it) that every line of their sweep meets once.
        assert all(is_convex(c.shape()) for c in p.roadmap.routing.decomposition.cells)
        shapes = [c.shape() for c in p.decomposition.cells]
        regions = [c for c, s in enumerate(shapes) if not is_convex(s)]
        assert regions
        assert all(
            monotone_base(np.asarray(p.decomposition.cells[c].polygon), p.coverage[c].direction) is not None
            for c in regions
            if c in p.coverage
        )
        assert sum(s.area for s in shapes) == pytest.approx(p.cspace.area_m2, rel=1e-6)
        # few cells: fewer than the reflex vertices (a cut per reflex vertex, then merging)
        assert len(shapes) < p.decomposition.reflex_vertices
        assert p.stats()["cells_unconnected"] == 0

    def test_cups(self, institute_plan: Plan) -> None:
        st = institute_plan.stats()
        assert st["cups_total"] == 150
        assert 1 <= st["cups_unreachable"] <= 15  # "a few": a closed room, a door narrower than the robot
        assert st["unreachable_regions"] >= 1

    def test_start_at_the_first_station(self, institute_plan: Plan) -> None:
        p = institute_plan
        assert math.dist(p.cspace.start_m, p.grid.stations_m[0]) <= 1.0
        assert p.cspace.stations_reachable == (True, True)

    def test_default_order_cuts_the_transit(self, institute_plan: Plan) -> None:
        st = institute_plan.stats()
        assert st["transit_m"] <= 0.75 * st["transit_dfs_m"]  # the goal


def test_cup_access_through_the_cells_tree_is_cup_access_through_the_outline(institute_plan: Plan) -> None:
    # The plan finds each cup's nearest reachable point through the cells' search tree; measuring
    # against the whole outline gives the same cups and the same approach points.
    p = institute_plan
    ok, approach = cup_access(p.cspace, p.options.pickup_m)
    assert ok.sum() == 145 and len(ok) == len(p.grid.cups_m) > ok.sum()
    assert ok.tolist() == p.cups_reachable.tolist()
    np.testing.assert_allclose(approach, p.cup_approach_m, atol=1e-9)
    fast_ok, fast = cup_access(p.cspace, 0.3, p.decomposition)
    slow_ok, slow = cup_access(p.cspace, 0.3)
    assert fast_ok.tolist() == slow_ok.tolist() and fast_ok.sum() < ok.sum()
    np.testing.assert_allclose(fast, slow, atol=1e-9)


@pytest.mark.parametrize("enabled", [True, False])
def test_the_garbage_collector_is_paused_while_planning_and_restored_after(two_rooms: GridMap, enabled: bool) -> None:
    import gc

    seen: list[bool] = []
    was = gc.isenabled()
    (gc.enable if enabled else gc.disable)()
    try:
        plan(two_rooms, PlanOptions(outline="square"), on_stage=lambda stage: seen.append(gc.isenabled()))
        assert gc.isenabled() is enabled
        with pytest.raises(StationError):  # and after a failure too
            plan(two_rooms, PlanOptions(start_m=(-50.0, -50.0)))
        assert gc.isenabled() is enabled
    finally:
        (gc.enable if was else gc.disable)()
    assert seen == [False] * 7  # one per stage
