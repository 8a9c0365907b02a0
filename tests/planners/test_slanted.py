"""Buildings at an angle: the walls' direction, the square turned with them, the straightened
outline, and plans of turned buildings that keep off the walls and reach what the upright one
reaches."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon

from planners.buildings import generate_building, rotate_building
from planners.cspace import build_cspace, erode_free, erode_square
from planners.maps import grid_from_image
from planners.outline import STRAIGHT_IN_PX, STRAIGHT_OUT_PX, straighten, wall_direction
from planners.pipeline import plan
from planners.raster import wall_distance_px


@pytest.fixture(scope="module")
def building() -> np.ndarray:
    return generate_building(400, 200, cups=12, seed=4)


class TestWallDirection:
    def test_an_upright_building_is_upright(self, building: np.ndarray) -> None:
        assert wall_direction(building >= 250) == 0.0

    @pytest.mark.parametrize("deg", [7.0, 30.0, -20.0, 44.0, 52.0])
    def test_a_turned_building_is_found_at_its_angle(self, building: np.ndarray, deg: float) -> None:
        got = math.degrees(wall_direction(rotate_building(building, deg) >= 250))
        # the image's rows run down: a counter-clockwise turn is a negative image angle, modulo 90
        want = (-deg + 45.0) % 90.0 - 45.0
        assert abs(got - want) < 0.3, (got, want)

    def test_no_walls_no_direction(self) -> None:
        assert wall_direction(np.ones((20, 20), bool)) == 0.0
        assert wall_direction(np.zeros((20, 20), bool)) == 0.0


class TestTurnedSquare:
    @pytest.mark.parametrize("radius_px", [3.0, 4.0, 8.0])
    def test_upright_it_is_the_upright_square(self, building: np.ndarray, radius_px: float) -> None:
        free = building >= 250
        np.testing.assert_array_equal(erode_square(free, radius_px, 0.0), erode_free(free, int(radius_px)))

    @settings(max_examples=20, deadline=None)
    @given(angle=st.floats(-math.pi / 4, math.pi / 4), radius=st.floats(2.0, 8.0))
    def test_inside_the_disc_space(self, angle: float, radius: float) -> None:
        """The turned square holds the disc: a pixel of it is more than the radius from every wall
        pixel's centre (it is at least as strict as the disc)."""
        rng = np.random.default_rng(int(abs(angle) * 1e6) % 2**32)
        free = rng.random((60, 60)) > 0.02
        free[:5], free[-5:], free[:, :5], free[:, -5:] = False, False, False, False
        sq = erode_square(free, radius, angle)
        d = wall_distance_px(free)
        assert (d[sq] > radius - 1e-6).all()


class TestStraighten:
    def test_a_staircase_becomes_one_chord(self) -> None:
        """The traced border of a wall at 1 in 7: one straight chord, however long."""
        xs = np.arange(0.0, 70.0, 0.5)
        ys = np.floor(xs / 7.0) + 0.25 * (np.floor(xs * 2) % 2)  # steps and the trace's quarter pixels
        top = np.column_stack([xs, ys])
        ring = np.concatenate([top, [[70.0, 30.0], [0.0, 30.0]]])
        kept = straighten(ring, 1.0, 0.45)  # counter-clockwise: the interior (above the stairs) on the left
        # the two corners above, and at most two chords along the 70 px of stairs (the ring's
        # first point is no corner of them)
        assert len(kept) <= 5
        assert np.diff(kept[:-2]).max() >= 100

    @settings(max_examples=30, deadline=None)
    @given(seed=st.integers(0, 10_000), out=st.floats(0.2, 1.5), inn=st.floats(0.2, 1.5))
    def test_every_point_skipped_lies_in_its_chords_corridor(self, seed: int, out: float, inn: float) -> None:
        rng = np.random.default_rng(seed)
        n = 200
        t = np.sort(rng.random(n)) * 2 * math.pi
        rad = 20 + rng.normal(0, 0.6, n).cumsum() % 3.0
        ring = np.column_stack([rad * np.cos(t), rad * np.sin(t)])  # counter-clockwise: interior left
        kept = straighten(ring, out, inn)
        assert kept[0] == 0 and (np.diff(kept) > 0).all()
        for a, b in zip(kept, np.append(kept[1:], n), strict=True):
            p, q = ring[a], ring[b % n]
            d = q - p
            ln = math.hypot(*d)
            for k in range(a + 1, b):
                r = ring[k % n] - p
                side = (d[0] * r[1] - d[1] * r[0]) / ln  # > 0: interior side of the chord
                assert -inn - 1e-9 <= side <= out + 1e-9


def _unsafe_squares(cs) -> shapely.Geometry:  # type: ignore[no-untyped-def]
    """The squares of the pixels the judge would call a collision (nearer to a wall pixel's centre
    than the radius minus a pixel)."""
    g = cs.grid
    d2 = np.rint(wall_distance_px(g.free).astype(np.float64) ** 2)
    r_px = cs.robot_radius_m / g.resolution_m_per_px
    rows, cols = np.nonzero(d2 < (r_px - 1) ** 2)
    xy = g.pixel_to_world(cols, rows)
    h = g.resolution_m_per_px / 2
    return shapely.union_all(shapely.box(xy[:, 0] - h, xy[:, 1] - h, xy[:, 0] + h, xy[:, 1] + h))


class TestTurnedBuildings:
    @settings(max_examples=6, deadline=None)
    @given(deg=st.floats(1.0, 89.0), seed=st.integers(0, 50))
    def test_plans_keep_off_the_walls_and_reach_the_upright_floor(self, deg: float, seed: int) -> None:
        img = generate_building(400, 200, cups=6, seed=seed)
        upright_plan = plan(grid_from_image(img))
        upright = upright_plan.cspace
        turned_img = rotate_building(img, deg)
        p = plan(grid_from_image(turned_img))
        cs = p.cspace
        assert cs.polygon.is_valid
        # not one square the judge would call a collision overlaps the plan's space
        assert shapely.area(shapely.intersection(cs.polygon, _unsafe_squares(cs))) < 1e-9
        # every coverage path and every transit stays inside it
        space = cs.polygon.buffer(1e-6)
        for c, v in p.order:
            pts = p.coverage[c].points(v)
            if len(pts) > 1:
                assert space.contains(LineString(pts)), c
        for r in p.transit_routes:
            if len(r.points) > 1:
                assert space.contains(LineString(r.points))
        # it reaches about what the upright building reaches (turning resamples the walls)
        assert abs(cs.area_m2 - upright.area_m2) <= 0.08 * upright.area_m2
        assert p.stats()["cups_reachable"] >= upright_plan.stats()["cups_reachable"] - 1

    def test_the_straightened_outline_is_near_the_reachable_pixels(self, building: np.ndarray) -> None:
        g = grid_from_image(rotate_building(building, 30.0))
        cs = build_cspace(g)
        res = g.resolution_m_per_px
        rows, cols = np.nonzero(cs.reachable_mask)
        xy = g.pixel_to_world(cols, rows)
        inside = shapely.contains_xy(cs.polygon.buffer((STRAIGHT_IN_PX - 0.25) * res + 1e-9), xy[:, 0], xy[:, 1])
        assert inside.mean() > 0.999
        assert cs.polygon.within(Polygon(cs.polygon.exterior).buffer((STRAIGHT_OUT_PX + 0.25) * res + 1e-6))
