"""planners.cspace: the robot's configuration space, its reachable part and the start."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.cspace import _pinched, build_cspace, erode_free, erode_octagon, mask_to_polygons
from planners.errors import MapContentError, ParameterError, PlannerError, StationError
from planners.maps import GridMap, grid_from_image, load_map, write_pgm
from planners.raster import beyond, wall_distance_px

FREE, STATION = 255, 100


def grid(img: np.ndarray, name: str = "test.pgm") -> GridMap:
    return grid_from_image(img, source=name)


class TestSquareRoom:
    def test_default_radius(self, square: GridMap) -> None:
        cs = build_cspace(square)
        assert cs.robot_radius_m == 0.4
        assert cs.clearance_px == 4
        # the 40 x 40 px room shrunk by 4 px on every side
        assert cs.mask.sum() == 32 * 32
        assert cs.mask[14:46, 14:46].all()
        np.testing.assert_array_equal(cs.reachable_mask, cs.mask)
        assert cs.polygon.bounds == pytest.approx((1.4, 1.4, 4.6, 4.6))
        assert cs.area_m2 == pytest.approx(3.2 * 3.2)
        assert cs.polygon.exterior.is_ccw
        assert len(cs.polygon.interiors) == 0
        assert cs.start_m == pytest.approx((3.05, 2.95))
        assert cs.start_station == 0
        assert cs.unreachable == ()
        assert cs.stations_reachable == (True,)

    @pytest.mark.parametrize(
        ("radius", "k"),
        [(0.05, 1), (0.1, 1), (0.25, 3), (0.3, 3), (0.4, 4), (0.41, 5), (0.5, 5)],
    )
    def test_clearance_is_ceil_of_radius_over_resolution(self, square: GridMap, radius: float, k: int) -> None:
        cs = build_cspace(square, robot_radius_m=radius)
        assert cs.clearance_px == k
        side = 40 - 2 * k
        assert cs.mask.sum() == side * side
        lo, hi = 1.0 + k * 0.1, 5.0 - k * 0.1
        assert cs.polygon.bounds == pytest.approx((lo, lo, hi, hi))

    def test_explicit_start(self, square: GridMap) -> None:
        cs = build_cspace(square, start_m=(2.0, 4.0))
        assert cs.start_m == (2.0, 4.0)
        assert cs.start_station is None

    def test_map_start_is_used(self, square_img: np.ndarray) -> None:
        g = grid_from_image(square_img, start_m=(2.0, 2.5))
        cs = build_cspace(g)
        assert cs.start_m == (2.0, 2.5)
        assert cs.start_station is None


def test_pillar_is_a_hole(pillar: GridMap) -> None:
    cs = build_cspace(pillar)
    assert len(cs.polygon.interiors) == 1
    hole = shapely.Polygon(cs.polygon.interiors[0])
    assert hole.bounds == pytest.approx((3.1, 3.1, 4.9, 4.9))
    assert not cs.polygon.interiors[0].is_ccw
    assert cs.polygon.exterior.is_ccw
    assert cs.area_m2 == pytest.approx(5.2 * 5.2 - 1.8 * 1.8)


def test_l_shape(l_shape: GridMap) -> None:
    cs = build_cspace(l_shape)
    assert cs.area_m2 == pytest.approx(1.2 * 5.2 + 4.0 * 1.2)
    assert cs.polygon.bounds == pytest.approx((1.4, 1.4, 6.6, 6.6))
    assert len(cs.polygon.exterior.coords) == 7  # six corners, closed


class TestDoors:
    def test_one_metre_door_joins_the_rooms(self, two_rooms: GridMap) -> None:
        cs = build_cspace(two_rooms)
        # two 3.2 x 3.2 m rooms and a 1.8 x 0.2 m passage through the door
        assert cs.area_m2 == pytest.approx(2 * 3.2 * 3.2 + 1.8 * 0.2)
        assert cs.unreachable == ()

    def test_door_of_nine_pixels_passes_as_a_one_pixel_strip(self, two_rooms_img: np.ndarray) -> None:
        img = two_rooms_img
        img[34, 50:60] = 0  # the door is now 9 px (0.9 m): the 0.8 m robot's centre has one pixel row
        cs = build_cspace(grid(img))
        assert cs.unreachable == ()
        assert cs.area_m2 == pytest.approx(2 * 3.2 * 3.2 + 1.8 * 0.1)

    @settings(max_examples=40, deadline=None)
    @given(
        width_px=st.integers(10, 24),
        scale=st.sampled_from([1, 2]),
        radius=st.sampled_from([0.3, 0.4, 0.5]),
        erosion=st.sampled_from(["square", "octagon"]),
    )
    def test_door_passes_exactly_when_wider_than_the_robot(
        self, width_px: int, scale: int, radius: float, erosion: str
    ) -> None:
        """A straight door of clear width w passes a robot of radius r exactly when w > 2 r, to the
        pixel, at 0.1 and at 0.05 m per pixel (no strip one pixel wide is dropped)."""
        res = 0.1 / scale
        img = np.zeros((100 * scale // 1, 130 * scale // 1), np.uint8)
        s = scale
        img[10 * s : 90 * s, 10 * s : 60 * s] = FREE
        img[10 * s : 90 * s, 70 * s : 120 * s] = FREE
        w = width_px if scale == 1 else width_px * 2 - 1  # odd widths too at 0.05 m/px
        top = 50 * s - w // 2
        img[top : top + w, 60 * s : 70 * s] = FREE
        img[50 * s, 30 * s] = STATION
        g = grid_from_image(img, source="door.pgm", resolution_m_per_px=res)
        cs = build_cspace(g, robot_radius_m=radius, erosion=erosion)
        passes = w * res > 2 * radius + 1e-9
        assert (cs.unreachable == ()) is passes, (w, res, radius)
        assert cs.stations_reachable == (True,)

    def test_door_narrower_than_robot(self, two_rooms: GridMap) -> None:
        cs = build_cspace(two_rooms, robot_radius_m=0.5)
        assert len(cs.unreachable) == 1
        assert cs.mask.sum() == 2 * 30 * 30
        assert cs.reachable_mask.sum() == 30 * 30

    def test_station_behind_closed_door_is_not_reachable(self, two_rooms_img: np.ndarray) -> None:
        img = two_rooms_img
        img[25:35, 50:60] = 0
        img[30, 80] = 100
        cs = build_cspace(grid(img))
        assert cs.stations_reachable == (True, False)
        assert cs.unreachable[0].centroid_m == pytest.approx((8.0, 3.0))


def test_one_pixel_wall_stays_a_wall(square_img: np.ndarray) -> None:
    img = square_img
    img[10:50, 35] = 0
    cs = build_cspace(grid(img))
    # left: cols 10..34 -> cspace cols 14..30; right: cols 36..49 -> cspace cols 40..45
    assert cs.reachable_mask.sum() == 17 * 32
    assert cs.mask.sum() == 17 * 32 + 6 * 32
    assert len(cs.unreachable) == 1
    assert cs.unreachable[0].area_m2 == pytest.approx(0.6 * 3.2)
    assert cs.unreachable[0].centroid_m == pytest.approx((4.3, 3.0))


class TestStart:
    def test_station_close_to_a_wall_moves_to_the_nearest_cspace_pixel(self, square_img: np.ndarray) -> None:
        img = square_img
        img[30, 30] = 255
        img[30, 11] = 100  # 0.1 m from the wall; the cspace starts at col 14
        cs = build_cspace(grid(img))
        assert cs.start_m == pytest.approx((1.45, 2.95))
        assert cs.polygon.covers(shapely.Point(cs.start_m))
        assert cs.start_station == 0

    def test_station_exactly_one_metre_away(self, square_img: np.ndarray) -> None:
        img = square_img
        img[30, 30] = 255
        img[30, 4] = 100  # inside the wall, 10 px from cspace col 14
        assert build_cspace(grid(img)).start_m == pytest.approx((1.45, 2.95))

    def test_station_walled_in(self, square_img: np.ndarray) -> None:
        img = square_img
        img[30, 30] = 255
        img[30, 3] = 100  # 11 px = 1.1 m from the nearest cspace pixel
        with pytest.raises(
            StationError, match=re.escape("walled.pgm: station 0 at (0.35, 2.95) m is walled in: no point within 1 m")
        ) as exc:
            build_cspace(grid(img, "walled.pgm"))
        assert exc.value.value == pytest.approx((0.35, 2.95))
        assert isinstance(exc.value, MapContentError)

    def test_station_in_a_closet(self, square_img: np.ndarray) -> None:
        img = square_img
        img[30, 30] = 255
        img[3:6, 53:56] = 255
        img[4, 54] = 100  # a 3 x 3 px closet in the outer wall: the robot does not fit
        with pytest.raises(StationError, match=r"closet.pgm: station 0 at \(5\.45, 5\.55\) m is walled in"):
            build_cspace(grid(img, "closet.pgm"))

    def test_start_outside_the_map(self, square: GridMap) -> None:
        with pytest.raises(StationError, match=re.escape("square.pgm: start (100.00, 100.00) m is outside the map")):
            build_cspace(square, start_m=(100.0, 100.0))

    def test_start_in_a_wall(self, square: GridMap) -> None:
        with pytest.raises(StationError, match=re.escape("square.pgm: start (0.20, 0.20) m is walled in")):
            build_cspace(square, start_m=(0.2, 0.2))

    def test_yaml_start_station_index(self, tmp_path: Path, two_rooms_img: np.ndarray) -> None:
        img = two_rooms_img
        img[30, 80] = 100
        write_pgm(tmp_path / "im.pgm", img)
        (tmp_path / "map.yaml").write_text("image: im.pgm\nresolution: 0.1\ncuppe:\n  start: 1\n")
        cs = build_cspace(load_map(tmp_path / "map.yaml"))
        assert cs.start_m == pytest.approx((8.05, 2.95))
        assert cs.start_station == 1

    def test_no_station(self, square_img: np.ndarray) -> None:
        img = square_img
        img[30, 30] = 255
        with pytest.raises(MapContentError, match="no-station.pgm: .*station"):
            build_cspace(grid(img, "no-station.pgm"))


@pytest.mark.parametrize("radius", [0, -0.4, float("nan"), float("inf"), "0.4", True, None])
def test_bad_robot_radius(square: GridMap, radius: object) -> None:
    with pytest.raises(
        ParameterError, match=re.escape(f"robot_radius_m must be a positive number of metres, got {radius!r}")
    ) as exc:
        build_cspace(square, robot_radius_m=radius)  # type: ignore[arg-type]
    assert exc.value.name == "robot_radius_m"
    assert isinstance(exc.value, PlannerError)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.2, 0.8))
def test_traced_outline_is_valid_and_exact(seed: int, density: float) -> None:
    """The traced polygons are valid (with or without pinches, where two pixels meet only at a
    corner: only then does the tracer need GEOS's repair) and cover exactly the mask's pixels."""
    rng = np.random.default_rng(seed)
    mask = rng.random((9, 11)) < density
    g = grid_from_image(np.where(mask, 255, 0).astype(np.uint8))
    geom = mask_to_polygons(g, mask, simplify_px=0)
    assert _pinched(mask.astype(np.uint8)) == bool(
        (
            (mask[:-1, :-1] & mask[1:, 1:] & ~mask[:-1, 1:] & ~mask[1:, :-1])
            | (mask[:-1, 1:] & mask[1:, :-1] & ~mask[:-1, :-1] & ~mask[1:, 1:])
        ).any()
    )
    assert shapely.is_valid(geom)
    assert geom.area == pytest.approx(mask.sum() * 0.01)
    rows, cols = np.indices(mask.shape)
    centres = shapely.points(g.pixel_to_world(cols.ravel(), rows.ravel()))
    assert (shapely.covers(geom, centres) == mask.ravel()).all()


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.5, 0.9), st.sampled_from([2.0, 3.0, 4.0, 5.5, 8.0]))
def test_the_octagon_lies_between_the_square_and_the_disc(seed: int, density: float, radius_px: float) -> None:
    # The octagon holds the robot's disc (its space lies in the disc's: no wall pixel's centre
    # within the radius) and lies in the square (its space holds the square's).
    rng = np.random.default_rng(seed)
    free = rng.random((40, 50)) < density
    free = np.asarray(free, dtype=bool)
    octagon = erode_octagon(free, radius_px)
    assert not (octagon & ~beyond(free, radius_px)).any()
    k = int(np.ceil(radius_px))
    assert not (erode_free(free, k) & ~octagon).any()


def test_the_octagon_reaches_round_an_obstacle_corner() -> None:
    # A pillar's corner: the square keeps the centre 0.4 m off both of its sides at once; the
    # octagon lets it nearer, within the disc's reach, and its outline keeps off the pixels the
    # judge would call a collision.
    img = np.zeros((80, 80), np.uint8)
    img[5:75, 5:75] = FREE
    img[30:50, 30:50] = 0
    img[10, 10] = STATION
    g = grid_from_image(img, source="pillar.pgm", resolution_m_per_px=0.05)
    square = build_cspace(g, robot_radius_m=0.4)
    octagon = build_cspace(g, robot_radius_m=0.4, erosion="octagon")
    assert (square.erosion, octagon.erosion) == ("square", "octagon")
    assert octagon.mask.sum() > square.mask.sum()
    assert octagon.polygon.area > square.polygon.area
    assert octagon.polygon.covers(square.polygon.buffer(-1e-6))
    dist = wall_distance_px(g.free)
    rows, cols = np.nonzero(dist < 8.0 - 1.0)
    pts = shapely.points(g.pixel_to_world(cols, rows))
    assert not shapely.contains(octagon.polygon, pts).any()
    with pytest.raises(ParameterError, match="erosion"):
        build_cspace(g, erosion="disc")
