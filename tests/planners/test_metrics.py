"""planners.metrics: the exact geodesic inside a polygon, the reference for the road map's routes."""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from planners.cspace import build_cspace
from planners.maps import GridMap
from planners.metrics import Geodesics, geodesic_length
from tests.planners.random_maps import Case, random_cspace, rectilinear_maps


class TestGeodesic:
    def test_straight(self) -> None:
        square = Polygon([(0, 0), (4, 0), (4, 4), (0, 4)])
        assert geodesic_length(square, (1, 1), (3, 4)) == pytest.approx(math.sqrt(13))

    def test_around_a_hole(self) -> None:
        ring = Polygon([(0, 0), (6, 0), (6, 6), (0, 6)], [[(2, 2), (2, 4), (4, 4), (4, 2)]])
        assert geodesic_length(ring, (1, 3), (5, 3)) == pytest.approx(2 * math.hypot(1, 1) + 2)

    def test_l_corner(self, l_shape: GridMap) -> None:
        poly = build_cspace(l_shape).polygon
        assert geodesic_length(poly, (2.0, 6.0), (6.0, 2.0)) == pytest.approx(2 * math.hypot(0.6, 3.4))


@settings(max_examples=25)
@given(rectilinear_maps(), st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1)), min_size=2, max_size=5))
def test_property_the_reflex_visibility_graph_gives_the_geodesic(
    case: Case, fractions: list[tuple[float, float]]
) -> None:
    """Geodesics (reflex vertices only, built once) against geodesic_length (every vertex)."""
    poly = random_cspace(case).polygon
    x0, y0, x1, y1 = poly.bounds
    points = [(x0 + fx * (x1 - x0), y0 + fy * (y1 - y0)) for fx, fy in fractions]
    points = [p for p in points if poly.contains(Point(p))]
    assume(len(points) >= 2)
    g = Geodesics(poly)
    for a, b in itertools.pairwise(points):
        assert g.length(a, b) == pytest.approx(geodesic_length(poly, a, b), abs=1e-9)


def test_geodesics_around_a_pillar_and_the_corner_of_an_l() -> None:
    ring = Polygon([(0, 0), (6, 0), (6, 6), (0, 6)], [[(2, 2), (4, 2), (4, 4), (2, 4)]])
    g = Geodesics(ring)
    assert sorted(map(tuple, g.nodes.tolist())) == [
        (2.0, 2.0),
        (2.0, 4.0),
        (4.0, 2.0),
        (4.0, 4.0),
    ]  # the pillar's corners
    assert g.length((1, 3), (5, 3)) == pytest.approx(2 * math.hypot(1, 1) + 2)
    el = Geodesics(Polygon([(0, 0), (8, 0), (8, 2), (2, 2), (2, 8), (0, 8)]))
    assert el.nodes.tolist() == [[2.0, 2.0]]  # the inner corner, the only reflex vertex
    assert el.length((1, 7), (7, 1)) == pytest.approx(2 * math.hypot(1, 5))
    assert el.length((1, 1), (1, 7)) == pytest.approx(6.0)
