"""planners.cells: convex cells with hard and soft edges that tile the configuration space."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon
from shapely.geometry.base import BaseGeometry

from planners.cells import Decomposition, EdgeKind, decompose, is_convex
from planners.cspace import ConfigSpace, build_cspace
from planners.maps import GridMap
from tests.planners.random_maps import random_cspace, rectilinear_maps

ON = 1e-7  # metres: how far an edge may be from the border it lies on


def cells_of(grid: GridMap) -> tuple[ConfigSpace, Decomposition]:
    cs = build_cspace(grid)
    return cs, decompose(cs.polygon)


def on(geom: BaseGeometry, line: LineString) -> bool:
    return bool(geom.buffer(ON).covers(line))


# --------------------------------------------------------------------------- the shared maps


def test_square_room_is_one_cell(square: GridMap) -> None:
    cs, d = cells_of(square)
    assert len(d.cells) == 1
    assert len(d.soft_edges) == 0
    assert len(d.edges) == 4
    assert d.reflex_vertices == 0
    cell = d.cells[0]
    assert cell.id == 0
    assert cell.area_m2 == pytest.approx(10.24)
    assert cell.centroid == pytest.approx((3.0, 3.0))
    assert sorted(cell.edges) == [0, 1, 2, 3]
    assert all(e.kind is EdgeKind.HARD and e.cells == (0,) for e in d.edges)
    assert sum(e.length_m for e in d.edges) == pytest.approx(4 * 3.2)


def test_l_shape_is_two_cells(l_shape: GridMap) -> None:
    cs, d = cells_of(l_shape)
    assert len(d.cells) == 2
    assert len(d.soft_edges) == 1
    assert d.reflex_vertices == 1
    (soft,) = d.soft_edges
    assert soft.cells == (0, 1)
    assert soft.length_m == pytest.approx(1.2)  # the cut across the 1.2 m wide arm
    assert sorted(c.area_m2 for c in d.cells) == pytest.approx([4.8, 6.24])
    # one end of the soft edge is the reflex corner of the L
    assert any(np.allclose(p, (2.6, 2.6)) for p in (soft.a, soft.b))


def test_room_with_a_pillar_is_four_cells(pillar: GridMap) -> None:
    # The fewest convex pieces of a square ring is four: a convex piece that avoids the (convex)
    # pillar lies on one side of a line past the pillar, so it can border at most one of the
    # pillar's four sides along their middles. The four pieces form a cycle of four soft edges.
    cs, d = cells_of(pillar)
    assert len(d.cells) == 4
    assert len(d.soft_edges) == 4
    assert d.reflex_vertices == 4
    assert sum(c.area_m2 for c in d.cells) == pytest.approx(23.8)
    degree = {c.id: len(d.neighbours(c.id)) for c in d.cells}
    assert degree == {0: 2, 1: 2, 2: 2, 3: 2}


def test_two_rooms_and_a_door_are_three_cells(two_rooms: GridMap) -> None:
    cs, d = cells_of(two_rooms)
    assert len(d.cells) == 3
    assert len(d.soft_edges) == 2
    # ids in reading order of the centroids: left room, door passage, right room
    assert [c.centroid for c in d.cells] == [
        pytest.approx((3.0, 3.0)),
        pytest.approx((5.5, 3.0)),
        pytest.approx((8.0, 3.0)),
    ]
    assert [c.area_m2 for c in d.cells] == pytest.approx([10.24, 0.36, 10.24])
    soft = sorted(d.soft_edges, key=lambda e: e.midpoint)
    assert [e.cells for e in soft] == [(0, 1), (1, 2)]
    assert [e.midpoint for e in soft] == [pytest.approx((4.6, 3.0)), pytest.approx((6.4, 3.0))]
    assert [e.length_m for e in soft] == pytest.approx([0.2, 0.2])
    assert sorted(n for n, _ in d.neighbours(1)) == [0, 2]
    assert {e.other(1) for e in soft} == {0, 2}


def test_cell_rings(pillar: GridMap) -> None:
    cs, d = cells_of(pillar)
    for c in d.cells:
        ring = np.asarray(c.polygon)
        assert c.polygon[0] != c.polygon[-1]  # first point not repeated
        assert Polygon(ring).exterior.is_ccw
        assert c.shape().area == pytest.approx(c.area_m2)
        # no collinear vertices
        u, w = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
        turn = (ring - u)[:, 0] * (w - ring)[:, 1] - (ring - u)[:, 1] * (w - ring)[:, 0]
        assert (turn > 1e-12).all()


def test_locate(two_rooms: GridMap) -> None:
    cs, d = cells_of(two_rooms)
    assert d.locate((2.0, 2.0)) == 0
    assert d.locate((5.5, 3.0)) == 1
    assert d.locate((4.6, 3.0)) == 0  # on the shared border: the lower id
    assert d.locate((0.5, 0.5)) is None


def test_decompose_polygon_with_hole() -> None:
    ring = Polygon([(0, 0), (6, 0), (6, 6), (0, 6)], [[(2, 2), (2, 4), (4, 4), (4, 2)]])
    d = decompose(ring)
    assert len(d.cells) == 4
    assert len(d.soft_edges) == 4
    assert sum(c.area_m2 for c in d.cells) == pytest.approx(32.0)


def test_decompose_rectangle_doctest() -> None:
    d = decompose(Polygon([(0, 0), (4, 0), (4, 3), (0, 3)]))
    assert (len(d.cells), len(d.soft_edges)) == (1, 0)


def test_decompose_empty() -> None:
    d = decompose(Polygon())
    assert d.cells == () and d.edges == ()


class TestIsConvex:
    def test_square(self) -> None:
        assert is_convex(Polygon([(0, 0), (1, 0), (1, 1), (0, 1)]))

    def test_arrow(self) -> None:
        assert not is_convex(Polygon([(0, 0), (2, 0), (2, 2), (1, 1), (0, 2)]))

    def test_hole(self) -> None:
        assert not is_convex(Polygon([(0, 0), (3, 0), (3, 3), (0, 3)], [[(1, 1), (1, 2), (2, 2), (2, 1)]]))

    def test_empty(self) -> None:
        assert not is_convex(Polygon())


# --------------------------------------------------------------------------- properties


@settings(max_examples=40)
@given(rectilinear_maps())
def test_property_decomposition(case: tuple[np.ndarray, float, tuple[int, int]]) -> None:
    cs = random_cspace(case)
    poly = cs.polygon
    d = decompose(poly)
    cells = [c.shape() for c in d.cells]
    assert len(cells) >= 1
    assert [c.id for c in d.cells] == list(range(len(d.cells)))

    # every cell convex, counter-clockwise, first point not repeated
    for c, shape in zip(d.cells, cells, strict=True):
        assert is_convex(shape), c
        assert shape.exterior.is_ccw
        assert c.polygon[0] != c.polygon[-1]

    # the cells tile the configuration space: equal areas and an equal union means no overlaps
    total = sum(c.area for c in cells)
    union = shapely.union_all(cells)
    assert total == pytest.approx(poly.area, rel=1e-6)
    assert union.area == pytest.approx(poly.area, rel=1e-6)
    assert union.symmetric_difference(poly).area <= 1e-6 * poly.area

    for e in d.edges:
        seg = LineString([e.a, e.b])
        assert e.length_m > 0
        for c in e.cells:
            assert e.id in d.cells[c].edges
        if e.kind is EdgeKind.SOFT:
            # shared by exactly two cells, on both their borders, inside the space
            assert len(e.cells) == 2 and e.cells[0] < e.cells[1], e
            for c in e.cells:
                assert on(cells[c].exterior, seg), (e, c)
            assert poly.buffer(ON).covers(seg), e
        else:
            # on an obstacle: the border of the configuration space, and of its one cell
            assert len(e.cells) == 1, e
            assert on(poly.boundary, seg), e
            assert on(cells[e.cells[0]].exterior, seg), e

    # the edges of a cell make up its whole border
    for c, shape in zip(d.cells, cells, strict=True):
        border = shapely.union_all([LineString([d.edges[i].a, d.edges[i].b]) for i in c.edges])
        assert border.length == pytest.approx(shape.exterior.length, rel=1e-9)


@settings(max_examples=300)
@given(
    st.floats(-100, 100),
    st.floats(-100, 100),
    st.floats(0.5, 50),
    st.floats(0.5, 50),
    st.lists(st.tuples(st.integers(0, 3), st.floats(0.01, 0.99)), max_size=10),
    st.integers(0, 40),
    st.booleans(),
    st.booleans(),
)
def test_property_straight_run_vertices_are_dropped_as_geos_drops_them(
    x0: float, y0: float, w: float, h: float, extra: list[tuple[int, float]], rotate: int, ccw: bool, slanted: bool
) -> None:
    # An upright rectangle with points on its sides, its ring starting anywhere (on a corner, on a
    # straight run, several points into one), either way round; and a slanted ring, which GEOS
    # does: the same coordinates in the same order as shapely.simplify(..., 0.0).
    from planners.cells import _drop_collinear

    corners = [(x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h)]
    ring: list[tuple[float, float]] = []
    for side in range(4):
        (ax, ay), (bx, by) = corners[side], corners[(side + 1) % 4]
        ring.append((ax, ay))
        for t in sorted({t for s, t in extra if s == side}):
            ring.append((ax + (bx - ax) * t, ay + (by - ay) * t))
    if slanted:
        ring[1] = (ring[1][0], ring[1][1] - 0.25 * h)  # no longer upright
    k = rotate % len(ring)
    ring = ring[k:] + ring[:k]
    if not ccw:
        ring.reverse()
    polys = np.array([Polygon(ring), Polygon(corners), Polygon(ring[::-1])], dtype=object)
    got, want = _drop_collinear(polys), shapely.simplify(polys, 0.0)
    for g, e in zip(got, want, strict=True):
        np.testing.assert_array_equal(shapely.get_coordinates(g), shapely.get_coordinates(e))


def _both_cuts(poly: Polygon, sweep: bool = False) -> tuple[list[LineString], list[LineString]]:
    """The cuts of ``poly`` in C and in Python; ``sweep``: the C crossings by the sweep, not the grid."""
    from shapely.geometry.polygon import orient

    import planners.cells as cells
    from planners import _native

    poly = orient(poly, sign=1.0)
    was, above = _native.ENABLED, cells._SWEEP_ABOVE
    try:
        _native.ENABLED = True
        cells._SWEEP_ABOVE = 0.0 if sweep else above
        fast = cells._cut(poly)
        _native.ENABLED = False
        slow = cells._cut(poly)
    finally:
        _native.ENABLED, cells._SWEEP_ABOVE = was, above
    assert fast[1] == slow[1]
    return fast[0], slow[0]


def _same_lines(a: list[LineString], b: list[LineString]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(shapely.get_coordinates(x), shapely.get_coordinates(y))


@pytest.mark.c_parts
@settings(max_examples=60)
@given(rectilinear_maps())
def test_property_the_c_cuts_are_the_python_ones(case: tuple) -> None:  # type: ignore[type-arg]
    # The cuts in C (planners/_cells.c) against the Python pass: the same lines, in the same order,
    # bit for bit, on random buildings of rooms, pillars and one-pixel walls; the crossings found
    # by the grid and by the sweep.
    poly = random_cspace(case).polygon
    _same_lines(*_both_cuts(poly))
    _same_lines(*_both_cuts(poly, sweep=True))


@pytest.mark.c_parts
@settings(max_examples=150)
@given(
    st.lists(
        st.tuples(st.floats(0, 2 * np.pi), st.floats(2.0, 10.0)),
        min_size=5,
        max_size=24,
        unique_by=lambda t: round(t[0], 3),
    ),
    st.lists(st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(0.1, 0.6)), max_size=3),
    st.sampled_from([0.0, 0.5, 1.0]),
)
def test_property_the_c_cuts_are_the_python_ones_on_slanted_outlines(
    spokes: list[tuple[float, float]], holes: list[tuple[float, float, float]], snap: float
) -> None:
    # Star-shaped outlines with slanted edges and square holes; snapped to a coarse grid, many
    # vertices line up, so rays run through vertices and along edges, and cuts end on other cuts'
    # ends: the ties of the pass.
    from hypothesis import assume

    pts = [(r * np.cos(a), r * np.sin(a)) for a, r in sorted(spokes)]
    if snap:
        pts = [(round(x / snap) * snap, round(y / snap) * snap) for x, y in pts]
    shell = Polygon(pts)
    rings = [[(x - s, y - s), (x + s, y - s), (x + s, y + s), (x - s, y + s)] for x, y, s in holes]
    poly = Polygon(pts, rings)
    assume(shell.is_valid and poly.is_valid and poly.area > 1.0)
    _same_lines(*_both_cuts(poly))
    _same_lines(*_both_cuts(poly, sweep=True))


@pytest.mark.c_parts
def test_the_c_cuts_refuse_what_is_no_float64_points() -> None:
    from planners import _native

    pts = np.zeros((2, 2))
    with pytest.raises(ValueError, match="v: float64 points"):
        _native.cuts(np.zeros((2, 2), np.float32), pts, pts, np.zeros((4, 2)), pts, pts, 10.0)
    with pytest.raises(ValueError, match="one point per vertex"):
        _native.cuts(pts, pts[:1], pts, np.zeros((4, 2)), pts, pts, 10.0)
    with pytest.raises(ValueError, match="not finite"):
        _native.cuts(np.array([[np.nan, 0.0]]), pts[:1], pts[:1], np.zeros((2, 2)), pts, pts, 10.0)
    assert _native.cuts(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), pts, pts, 10.0) == b""
    one, cd = np.zeros((1, 2)), np.array([[1.0, 0.0], [0.0, 1.0]])
    far = np.array([[500.0, 500.0], [501.0, 500.0], [500.0, 501.0]])
    for reach in (math.inf, math.nan, 0.0, -1.0):  # inf once crashed it (0 * inf in a ray's box)
        with pytest.raises(ValueError, match="reach"):
            _native.cuts(one, one, one, cd, far, np.roll(far, 1, axis=0), reach)
    for bad in (one.astype(">f8"), np.zeros(2), np.zeros((1, 3))):  # byte-swapped, not n x 2
        with pytest.raises(ValueError, match="v: float64 points"):
            _native.cuts(bad, one, one, cd, far, far, 10.0)


@pytest.mark.c_parts
def test_the_c_cuts_are_the_python_ones_far_from_the_origin() -> None:
    # Past 9.2e11 m the vertices' 1e-7 m keys leave int64: numpy's cast makes them all INT64_MIN,
    # which no cut end matches in Python; the C keys must not match them either.
    from shapely import affinity, box
    from shapely.ops import unary_union

    plus = unary_union([box(-3, -1, 3, 1), box(-1, -3, 1, 3)])  # cuts end on each other's vertices
    for off in (5e11, 9.3e11, 1e12, -1e12):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # numpy's out-of-range cast, in the Python pass
            _same_lines(*_both_cuts(affinity.translate(plus, off, off)))
