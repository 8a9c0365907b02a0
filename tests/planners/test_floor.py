"""What the robot can reach of a building: the project's definitions (disc_floor), the report of
narrow passages and unreachable floor (floor_report), stations checked at plan time, where the
robot stands at a station, and buildings turned as if scanned at an angle (rotate_building)."""

from __future__ import annotations

import itertools
import math

import cv2
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.buildings import generate_building, rotate_building
from planners.cspace import build_cspace
from planners.errors import ParameterError, StationError
from planners.floor import disc_floor
from planners.maps import grid_from_image
from planners.metrics import PASSAGE_MIN_M2, CoverageJudge, floor_report
from planners.mission import MissionPlan
from planners.pipeline import PlanOptions, plan
from planners.raster import beyond, disc_space, wall_distance_px, within
from tests.conftest import CUP, FREE, STATION, WALL, two_rooms_image


def _rooms_with_door(door_px: int) -> np.ndarray:
    """Two 4 x 4 m rooms and a door of ``door_px`` rows through the 1 m wall between them."""
    img = two_rooms_image()
    img[25:35, 50:60] = WALL
    img[30 - door_px // 2 : 30 - door_px // 2 + door_px, 50:60] = FREE
    return img


class TestDiscFloor:
    def test_a_square_room_is_coverable_to_its_walls(self) -> None:
        img = np.zeros((60, 60), np.uint8)
        img[10:50, 10:50] = FREE
        img[30, 30] = STATION
        reach, cover = disc_floor(grid_from_image(img), 0.4)
        # centres more than 4 px from every wall pixel centre: rows and cols 14..45
        assert reach.sum() == 32 * 32 and reach[14:46, 14:46].all()
        # every free pixel is within 4 px of one of them but the 8 in each corner (the corner
        # pixel (10, 10) is sqrt(32) px from (14, 14))
        g = grid_from_image(img)
        assert cover.sum() == g.free.sum() - 4 * 8
        assert not cover[10, 10] and not cover[10, 13] and not cover[11, 11] and cover[11, 12] and cover[10, 14]

    def test_a_room_behind_a_narrow_door_is_neither(self) -> None:
        reach, cover = disc_floor(grid_from_image(_rooms_with_door(8)), 0.4)
        assert not reach[:, 55:].any()
        assert not cover[:, 60:].any()

    def test_a_station_far_from_any_reachable_pixel_reaches_nothing(self) -> None:
        img = np.zeros((60, 60), np.uint8)
        img[10:50, 10:50] = FREE
        img[5, 5] = STATION  # a free pixel in the wall, 1.3 m from the room's reachable pixels
        reach, cover = disc_floor(grid_from_image(img), 0.4)
        assert not reach.any() and not cover.any()

    def test_the_coverage_judge_measures_against_the_disc(self) -> None:
        img = _rooms_with_door(8)
        cs = build_cspace(grid_from_image(img))
        judge = CoverageJudge(cs)
        _, cover = disc_floor(cs.grid, 0.4)
        assert judge.total == int(cover.sum())
        assert cover[12:48, 12:48].all() and not cover[:, 60:].any()


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), res=st.sampled_from([0.05, 0.1]))
def test_the_coverage_judge_counts_exactly_the_pixels_within_the_radius_of_the_path(seed: int, res: float) -> None:
    """Swept: a coverable pixel whose centre is at most the robot radius from the path, decided
    against shapely's distance for every coverable pixel (the judge's definition)."""
    rng = np.random.default_rng(seed)
    img = np.zeros((70, 90), np.uint8)
    img[5:65, 5:85] = FREE
    for _ in range(6):  # a few walls and specks
        r, c = rng.integers(5, 65), rng.integers(5, 85)
        img[r : r + rng.integers(1, 12), c : c + rng.integers(1, 4)] = WALL
    img[35, 45] = FREE
    g = grid_from_image(img, resolution_m_per_px=res, stations_m=np.array([[45.5 * res, (70 - 35.5) * res]]))
    cs = build_cspace(g, start_m=(45.5 * res, (70 - 35.5) * res))
    judge = CoverageJudge(cs)
    w, h = 90 * res, 70 * res
    path = [tuple(p) for p in rng.random((12, 2)) * [w, h]]
    got = judge.swept(path)
    rows, cols = np.nonzero(judge.coverable)
    xy = g.pixel_to_world(cols, rows)
    d = shapely.distance(shapely.LineString(path), shapely.points(xy))
    want = np.zeros_like(got)
    want[rows, cols] = d <= 0.4 + 1e-9
    np.testing.assert_array_equal(got, want)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), radius=st.floats(0.5, 9.0))
def test_the_disc_morphology_is_the_distance_transform_thresholded(seed: int, radius: float) -> None:
    """beyond / within (an erosion and a dilation by the pixel offsets within the radius) give the
    same pixels as the exact distance transform against the radius, ties at the radius included."""
    rng = np.random.default_rng(seed)
    free = rng.random((50, 70)) > rng.uniform(0.01, 0.3)
    for r in (radius, float(round(radius))):  # whole radii: pixels exactly at the radius
        if r <= 0:
            continue
        np.testing.assert_array_equal(beyond(free, r), disc_space(wall_distance_px(free), r))
        mask = rng.random((50, 70)) > 0.97
        to_mask = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        np.testing.assert_array_equal(within(mask, r), ~disc_space(to_mask, r))


class TestFloorReport:
    def test_a_door_narrower_than_the_robot_is_listed_with_its_width_and_the_room_behind(self) -> None:
        cs = build_cspace(grid_from_image(_rooms_with_door(7)))
        rep = floor_report(cs)
        assert len(rep.passages) == 1
        p = rep.passages[0]
        assert p.clear_width_m == pytest.approx(0.7)
        # in the door (cols 50..59, world x 5.0..6.0), at its middle row (world y 3.0)
        assert 5.0 <= p.at_m[0] <= 6.0 and p.at_m[1] == pytest.approx(2.95)
        # the east room (16 m2) and the door's far part
        assert 16.0 <= p.floor_m2 <= 16.0 + 1.0
        assert rep.unreachable_share == pytest.approx(1 - rep.coverable_m2 / rep.free_m2)
        assert rep.unreachable_share > 0.4

    def test_an_open_building_lists_nothing(self) -> None:
        rep = floor_report(build_cspace(grid_from_image(_rooms_with_door(10))))
        assert rep.passages == ()
        assert rep.free_m2 == pytest.approx(2 * 16 + 1.0)
        # the rooms' corners (8 px each) and the door's (4 x 4 px at the jambs' inner corners)
        assert rep.unreachable_share < 0.02

    def test_less_than_a_square_metre_behind_is_not_listed(self) -> None:
        img = np.zeros((60, 60), np.uint8)
        img[10:50, 10:50] = FREE
        img[30, 30] = STATION
        img[50:58, 28:32] = FREE  # a 0.4 x 0.8 m niche, too narrow for the robot: 0.32 m2
        rep = floor_report(build_cspace(grid_from_image(img)))
        assert rep.passages == ()
        assert rep.free_m2 - rep.coverable_m2 <= PASSAGE_MIN_M2

    def test_largest_floor_behind_first(self) -> None:
        img = np.zeros((60, 160), np.uint8)
        img[10:50, 60:100] = FREE  # the start room, in the middle
        img[10:50, 10:50] = FREE  # 16 m2 west, behind a 0.6 m door
        img[10:30, 110:150] = FREE  # 8 m2 east, behind a 0.5 m door
        img[27:33, 50:60] = FREE
        img[18:23, 100:110] = FREE
        img[30, 80] = STATION
        rep = floor_report(build_cspace(grid_from_image(img)))
        assert [p.clear_width_m for p in rep.passages] == pytest.approx([0.6, 0.5])
        assert rep.passages[0].floor_m2 > rep.passages[1].floor_m2 >= 8.0
        assert rep.passages[0].at_m[0] < 6.0 < 10.0 < rep.passages[1].at_m[0]


class TestStations:
    def test_a_station_the_start_cannot_reach_is_refused_at_plan_time(self) -> None:
        img = _rooms_with_door(6)
        img[30, 80] = STATION  # station 1, in the east room
        with pytest.raises(
            StationError, match=r"station 1 at \(8\.05, 2\.95\) m cannot be reached from the start"
        ) as e:
            plan(grid_from_image(img, source="two.pgm"))
        assert str(e.value).startswith("two.pgm: ")
        assert e.value.value == pytest.approx((8.05, 2.95))

    def test_a_start_in_a_region_without_a_station_is_refused(self) -> None:
        img = _rooms_with_door(6)
        with pytest.raises(StationError, match=r"no station is reachable from the start \(8\.00, 3\.00\) m"):
            plan(grid_from_image(img), PlanOptions(start_m=(8.0, 3.0)))

    def test_a_station_by_a_wall_is_unloaded_at_the_nearest_reachable_point(self) -> None:
        img = two_rooms_image()
        img[30, 30] = FREE
        img[30, 12] = STATION  # 0.25 m from the west wall: the robot's centre cannot be there
        img[30, 80] = STATION
        p = plan(grid_from_image(img))
        stands = p.cspace.station_stands_m
        assert stands[0] == p.cspace.start_m
        assert stands[0][0] == pytest.approx(1.45)  # the first reachable pixel centre, col 14
        assert stands[1] == pytest.approx((8.05, 2.95))  # free to stand on
        mp = MissionPlan.from_plan(p)
        assert mp.stations == stands
        for (sx, sy), (x, y) in zip(p.grid.stations_m, stands, strict=True):
            assert math.hypot(sx - x, sy - y) <= 1.0


class TestRotate:
    def test_zero_degrees_is_the_same_image(self) -> None:
        img = generate_building(400, 200, cups=20, seed=3)
        np.testing.assert_array_equal(rotate_building(img, 0.0), img)

    def test_ninety_degrees_turns_the_image_exactly(self) -> None:
        img = generate_building(400, 200, cups=20, seed=3)
        out = rotate_building(img, 90.0)
        # counter-clockwise: the right edge becomes the top
        np.testing.assert_array_equal(out, np.rot90(img))

    @settings(max_examples=8, deadline=None)
    @given(deg=st.floats(-180, 180, allow_nan=False))
    def test_every_cup_and_station_is_drawn_again(self, deg: float) -> None:
        img = generate_building(400, 200, cups=30, seed=5)
        out = rotate_building(img, deg)
        h, w = img.shape
        c, s = abs(math.cos(math.radians(deg))), abs(math.sin(math.radians(deg)))
        assert abs(out.shape[1] - (w * c + h * s)) <= 3 and abs(out.shape[0] - (w * s + h * c)) <= 3
        assert int((out == CUP).sum()) == int((img == CUP).sum())
        assert int((out == STATION).sum()) == int((img == STATION).sum())
        # the corners of the canvas lie outside the turned image: wall
        if 10 < abs(deg) % 90 < 80:
            assert out[0, 0] == out[-1, -1] == WALL

    @pytest.mark.parametrize("bad", [math.nan, math.inf, "30", True])
    def test_bad_angles(self, bad: object) -> None:
        with pytest.raises(ParameterError, match="degrees"):
            rotate_building(np.zeros((10, 10), np.uint8), bad)  # type: ignore[arg-type]

    @settings(max_examples=6, deadline=None)
    @given(deg=st.floats(0, 360, allow_nan=False), door=st.integers(9, 14))
    def test_turned_rooms_keep_their_door_when_it_is_wide(self, deg: float, door: int) -> None:
        """A door of at least 1.2 m stays open at any angle (the square around the disc needs
        sqrt(2) x 0.8 m = 1.13 m at 45 degrees)."""
        img = np.zeros((60, 110), np.uint8)
        img[10:50, 10:50] = FREE
        img[10:50, 60:100] = FREE
        width = door + 3
        img[30 - width // 2 : 30 - width // 2 + width, 50:60] = FREE
        img[30, 30] = STATION
        out = rotate_building(img, deg)
        rep = floor_report(build_cspace(grid_from_image(out)))
        assert rep.passages == ()


@pytest.fixture(scope="module")
def rooms():  # type: ignore[no-untyped-def]
    from planners.buildings import generate_building

    return plan(grid_from_image(generate_building(400, 200, cups=0, seed=3)))


class TestFill:
    """planners.fill: detours from the tour into the gaps of its sweep."""

    def _swept(self, p, visits):  # type: ignore[no-untyped-def]
        pts = []
        for v, r in zip(visits, p.transit_routes, strict=True):
            pts.extend(r.points)
            pts.extend(v.points)
        return CoverageJudge(p.cspace).ratio(pts)

    def test_the_plan_takes_detours_that_stay_inside(self, rooms) -> None:  # type: ignore[no-untyped-def]
        p = rooms
        st = p.stats(dfs=False)
        assert st["fills"] == p.fills > 0 and st["fill_m"] == round(p.fill_m, 3) > 0
        space = p.cspace.polygon.buffer(1e-6)
        for v in p.visits:
            assert space.contains(shapely.LineString(v.points))
        # the detours take the tour to the target (to the pixels their gains were counted in)
        assert self._swept(p, p.visits) >= 0.995

    def test_no_budget_no_detour(self, rooms) -> None:  # type: ignore[no-untyped-def]
        from planners.fill import fill_gaps

        p = rooms
        visits, extra_m, n, _ = fill_gaps(p.cspace, p.decomposition, p.visits, p.transit_routes, target=1.0, budget=0.0)
        assert (extra_m, n) == (0.0, 0) and visits == list(p.visits)

    def test_a_second_round_goes_for_what_the_first_left(self, rooms) -> None:  # type: ignore[no-untyped-def]
        from planners.fill import fill_gaps

        p = rooms
        args = (p.cspace, p.decomposition, p.visits, p.transit_routes)
        one = fill_gaps(*args, target=1.0, budget=0.2, rounds=1)
        three = fill_gaps(*args, target=1.0, budget=0.2, rounds=3)
        assert one.detours > 0 and three.detours > one.detours
        assert self._swept(p, three.visits) > self._swept(p, one.visits)
        length = sum(r.length_m for r in p.transit_routes) + sum(
            sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in itertools.pairwise(v.points)) for v in p.visits
        )
        assert three.detour_m <= 0.2 * length + 1e-9
        space = p.cspace.polygon.buffer(1e-6)
        for old, new in zip(p.visits, three.visits, strict=True):
            assert (new.points[0], new.points[-1]) == (old.points[0], old.points[-1])
            assert space.contains(shapely.LineString(new.points))

    def test_rounds_must_be_a_whole_number_from_one(self, rooms) -> None:  # type: ignore[no-untyped-def]
        from planners.fill import fill_gaps

        p = rooms
        for bad in (0, -1, 1.5, True):
            with pytest.raises(ParameterError, match="rounds must be a whole number, 1 or more") as e:
                fill_gaps(p.cspace, p.decomposition, p.visits, p.transit_routes, rounds=bad)
            assert e.value.value is bad

    def test_more_target_more_floor_swept_within_the_budget(self, rooms) -> None:  # type: ignore[no-untyped-def]
        from planners.fill import fill_gaps

        p = rooms
        before = self._swept(p, p.visits)
        visits, extra_m, n, _ = fill_gaps(
            p.cspace, p.decomposition, p.visits, p.transit_routes, target=1.0, budget=0.01
        )
        assert n > 0
        length = sum(r.length_m for r in p.transit_routes) + sum(
            sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in itertools.pairwise(v.points)) for v in p.visits
        )
        assert extra_m <= 0.01 * length + 1e-9
        assert self._swept(p, visits) > before
        for old, new in zip(p.visits, visits, strict=True):
            assert (new.points[0], new.points[-1]) == (old.points[0], old.points[-1])
        space = p.cspace.polygon.buffer(1e-6)
        for v in visits:
            assert space.contains(shapely.LineString(v.points))
