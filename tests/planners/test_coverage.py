"""planners.coverage: boustrophedon paths over convex cells."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import shapely
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, MultiPoint, Point, Polygon
from shapely.geometry.polygon import orient

from planners.coverage import (
    CellCoverage,
    _corners,
    _direction_costs,
    _loop_cut,
    _polygon_coverage,
    _Sweep,
    boustrophedon,
    cell_coverage,
    rectangle_coverage,
    rectangle_directions,
)
from planners.errors import ParameterError
from planners.geometry import clean_path, path_length

RECT_4x1 = [(0.0, 0.0), (4.0, 0.0), (4.0, 1.0), (0.0, 1.0)]


class TestRectangle:
    def test_three_lines_thirteen_metres(self) -> None:
        p = boustrophedon(RECT_4x1, 0.5)
        assert p.lines == 3
        assert p.length_m == 13.0
        assert p.direction == (1.0, 0.0)
        assert p.points == ((0.0, 0.0), (4.0, 0.0), (4.0, 0.5), (0.0, 0.5), (0.0, 1.0), (4.0, 1.0))
        assert (p.start, p.end) == ((0.0, 0.0), (4.0, 1.0))
        assert p.cell == 0

    def test_spacing_that_does_not_divide_the_width(self) -> None:
        p = boustrophedon(RECT_4x1, 0.3)
        # ceil(1 / 0.3) + 1 = 5 lines, evenly 0.25 m apart
        assert p.lines == 5
        assert p.length_m == pytest.approx(5 * 4 + 4 * 0.25)
        assert sorted({y for _, y in p.points}) == pytest.approx([0.0, 0.25, 0.5, 0.75, 1.0])

    def test_spacing_equal_to_the_width(self) -> None:
        p = boustrophedon(RECT_4x1, 1.0)
        assert p.lines == 2
        assert p.length_m == pytest.approx(9.0)

    def test_spacing_wider_than_the_cell(self) -> None:
        p = boustrophedon(RECT_4x1, 2.0)
        assert p.lines == 2  # the first and the last line are on the boundary
        assert p.points == ((0.0, 0.0), (4.0, 0.0), (4.0, 1.0), (0.0, 1.0))

    def test_lines_run_along_the_long_side(self) -> None:
        p = boustrophedon([(0.0, 0.0), (1.0, 0.0), (1.0, 4.0), (0.0, 4.0)], 0.5)
        assert p.lines == 3
        assert p.length_m == pytest.approx(13.0)
        assert abs(p.direction[0]) == pytest.approx(0.0) and abs(p.direction[1]) == pytest.approx(1.0)

    def test_variants(self) -> None:
        v = [boustrophedon(RECT_4x1, 0.5, variant=i, cell=7) for i in range(4)]
        assert v[1].points == ((4.0, 0.0), (0.0, 0.0), (0.0, 0.5), (4.0, 0.5), (4.0, 1.0), (0.0, 1.0))
        assert v[2].points == v[0].points[::-1]
        assert v[3].points == v[1].points[::-1]
        assert all(p.length_m == 13.0 and p.lines == 3 and p.cell == 7 for p in v)


def test_triangle() -> None:
    # narrowest across the hypotenuse: height 2.4 m, so ceil(2.4 / 1) + 1 = 4 lines parallel to it,
    # of lengths 5, 10/3, 5/3 and 0, joined along the two legs (1 + 4/3 + 1 m)
    p = boustrophedon([(0.0, 0.0), (4.0, 0.0), (0.0, 3.0)], 1.0)
    assert p.lines == 4
    assert abs(p.direction[0]) == pytest.approx(0.8) and abs(p.direction[1]) == pytest.approx(0.6)
    assert p.direction[0] * p.direction[1] < 0
    assert p.length_m == pytest.approx(5 + 10 / 3 + 5 / 3 + 1 + 4 / 3 + 1)


def test_degenerate_rings() -> None:
    assert boustrophedon([(0.0, 0.0), (1.0, 0.0)], 0.5).points == ((0.0, 0.0), (1.0, 0.0))
    assert boustrophedon([(0.0, 0.0), (0.0, 0.0)], 0.5).length_m == 0.0


@pytest.mark.parametrize("spacing", [0, -0.5, float("nan"), float("inf"), "0.5", True, None])
def test_bad_spacing(spacing: object) -> None:
    with pytest.raises(
        ParameterError, match=re.escape(f"spacing_m must be a positive number of metres, got {spacing!r}")
    ) as exc:
        boustrophedon(RECT_4x1, spacing)  # type: ignore[arg-type]
    assert exc.value.value is spacing or (isinstance(spacing, float) and math.isnan(spacing))


class TestCleanPath:
    def test_doctest(self) -> None:
        assert clean_path(np.array([[0, 0], [0, 0], [1, 0], [2, 0], [2, 1.0]])).tolist() == [
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 1.0],
        ]

    def test_a_turn_back_is_kept(self) -> None:
        pts = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 0.0]])
        assert clean_path(pts).tolist() == pts.tolist()

    def test_empty_and_single(self) -> None:
        assert clean_path(np.empty((0, 2))).shape == (0, 2)
        assert clean_path(np.array([[1.0, 2.0], [1.0, 2.0]])).tolist() == [[1.0, 2.0]]

    def test_long_straight_run(self) -> None:
        n = 200_000
        pts = np.repeat(np.stack([np.arange(n, dtype=float), np.zeros(n)], axis=1), 2, axis=0)
        assert clean_path(pts).tolist() == [[0.0, 0.0], [n - 1.0, 0.0]]


def test_path_length() -> None:
    assert path_length([(0, 0), (3, 4), (3, 5)]) == 6.0
    assert path_length([(1, 1)]) == 0.0
    assert path_length(np.empty((0, 2))) == 0.0


# --------------------------------------------------------------------------- convex cells


def width(ring: np.ndarray) -> float:
    """Minimum width of a convex polygon: over its edges, the depth of the far vertex."""
    best = math.inf
    for i in range(len(ring)):
        e = ring[(i + 1) % len(ring)] - ring[i]
        n = np.array([-e[1], e[0]]) / np.hypot(*e)
        best = min(best, float(((ring - ring[i]) @ n).max()))
    return best


@st.composite
def convex_cells(draw: st.DrawFn) -> list[tuple[float, float]]:
    pts = draw(st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=3, max_size=10))
    hull = MultiPoint(pts).convex_hull
    assume(isinstance(hull, Polygon) and hull.area > 0.05)
    hull = orient(shapely.simplify(hull, 0.0), 1.0)
    ring = np.asarray(hull.exterior.coords)[:-1]
    assume(min(np.hypot(*(np.roll(ring, -1, axis=0) - ring).T)) > 1e-3)
    return [(float(x), float(y)) for x, y in ring]


@settings(max_examples=60)
@given(convex_cells(), st.floats(0.1, 2.0), st.integers(0, 3))
def test_property_convex_cell(ring: list[tuple[float, float]], spacing: float, variant: int) -> None:
    cell = Polygon(ring)
    p = boustrophedon(ring, spacing, variant=variant)
    line = LineString(p.points)
    assert cell.buffer(1e-7).covers(line)
    assert p.length_m == pytest.approx(line.length)
    # evenly spaced lines, plus at most one more through each vertex of the cell
    even = math.ceil(width(np.asarray(ring)) / spacing - 1e-9) + 1
    assert even <= p.lines <= even + len(ring)
    # starts and ends on the cell's boundary
    assert cell.exterior.distance(Point(p.start)) < 1e-7
    assert cell.exterior.distance(Point(p.end)) < 1e-7
    # no repeated points, no point in the middle of a straight run
    pts = np.asarray(p.points)
    assert clean_path(pts).tolist() == pts.tolist()
    # the four variants are the two paths and their reverses
    twin = boustrophedon(ring, spacing, variant=variant ^ 2)
    assert twin.points == p.points[::-1]


def test_every_point_of_a_pentagon_is_within_half_a_spacing() -> None:
    # A 4 x 1 m rectangle with a point on its right side: a sweep line runs through that vertex,
    # so no corner of the cell pokes out between two lines, and every point of the cell is within
    # half a spacing of the path (the disc of radius spacing / 2 sweeps the whole cell).
    ring = [(0.0, 0.0), (4.0, 0.0), (5.0, 0.25), (4.0, 1.0), (0.0, 1.0)]
    p = boustrophedon(ring, 0.5)
    assert p.lines == 4  # depths 0, 0.25 (the vertex), 0.625, 1
    xs, ys = np.meshgrid(np.linspace(0, 5, 201), np.linspace(0, 1, 41))
    pts = shapely.points(xs.ravel(), ys.ravel())
    inside = pts[shapely.covers(Polygon(ring), pts)]
    assert shapely.distance(LineString(p.points), inside).max() <= 0.25 + 1e-9


def test_joins_alternate_sides() -> None:
    # Each join follows the side the previous line ended on, so a side is walked on every other
    # stretch: (4, 0.5) -> (4, 1) and (0, 0) -> (0, 0.5) are not on the path. The pockets this
    # leaves along a wall are measured in test_pipeline (the square room).
    p = boustrophedon(RECT_4x1, 0.5)
    assert p.points == ((0.0, 0.0), (4.0, 0.0), (4.0, 0.5), (0.0, 0.5), (0.0, 1.0), (4.0, 1.0))
    line = LineString(p.points)
    assert line.distance(Point(4.0, 0.75)) == pytest.approx(0.25)
    assert line.distance(Point(0.0, 0.25)) == pytest.approx(0.25)


# --------------------------------------------------------------------------- sweep direction by length


class TestShortestDirection:
    CORRIDOR = [(0.0, 0.0), (20.0, 0.0), (20.0, 1.2), (0.0, 1.2)]

    def test_across_a_corridor_when_turns_are_free(self) -> None:
        # along: 3 lines of 20 m and 1.2 m of joins (61.2 m); across: ceil(20 / 0.8) + 1 = 26
        # lines of 1.2 m and 20 m of joins (51.2 m)
        along = cell_coverage(self.CORRIDOR, 0.8)
        assert (along.lines, along.length_m(0)) == (3, pytest.approx(61.2))
        across = cell_coverage(self.CORRIDOR, 0.8, turn_cost_m=0.0)
        assert (across.lines, across.length_m(0)) == (26, pytest.approx(51.2))
        assert abs(across.direction[0]) == pytest.approx(0.0)

    def test_along_it_when_25_turns_cost_more_than_10_m(self) -> None:
        # 51.2 + 25 t against 61.2 + 2 t: along once t > 10 / 23 m
        assert cell_coverage(self.CORRIDOR, 0.8, turn_cost_m=0.43).lines == 26
        assert cell_coverage(self.CORRIDOR, 0.8, turn_cost_m=0.44).lines == 3

    @pytest.mark.parametrize("cost", [-0.1, float("nan"), float("inf"), "1", True])
    def test_bad_turn_cost(self, cost: object) -> None:
        with pytest.raises(
            ParameterError, match=re.escape(f"turn_cost_m must be a number of metres, 0 or more, got {cost!r}")
        ):
            cell_coverage(RECT_4x1, 0.5, turn_cost_m=cost)  # type: ignore[arg-type]


@settings(max_examples=60)
@given(convex_cells(), st.floats(0.1, 2.0))
@example(
    [(0.0, -1.0), (6.103515625e-05, 0.0), (0.0, 1.0), (-1.0, 0.0)], 1.0
)  # a vertex a hair off the line: 2e-6 m apart
def test_property_direction_costs_are_the_paths_lengths(ring: list[tuple[float, float]], spacing: float) -> None:
    v = _corners(np.asarray(ring))  # as cell_coverage sees it
    length, lines, ends = _direction_costs(v, spacing)
    edge = np.hypot(*(np.roll(v, -1, axis=0) - v).T)

    def mean_length(i: int) -> float:
        sweep = _Sweep(v, spacing, i)
        return (path_length(sweep.boustrophedon(True)) + path_length(sweep.boustrophedon(False))) / 2

    for i in np.flatnonzero(np.isfinite(length)):
        sweep = _Sweep(v, spacing, int(i))
        assert length[i] == pytest.approx(mean_length(int(i)), rel=1e-6, abs=1e-6)
        assert lines[i] == sweep.lines
        assert ends[i] == pytest.approx(
            min(np.hypot(*(sweep.hi[0] - sweep.lo[0])), np.hypot(*(sweep.hi[-1] - sweep.lo[-1]))), abs=1e-9
        )
    # an edge left out is parallel to one that is in, and its paths are as long on average
    for i in np.flatnonzero(~np.isfinite(length) & (edge > 1e-9)):
        assert any(
            length[j] == pytest.approx(mean_length(int(i)), rel=1e-6, abs=1e-6)
            for j in np.flatnonzero(np.isfinite(length))
        )


# --------------------------------------------------------------------------- closed paths


def unswept(
    ring: list[tuple[float, float]], points: tuple[tuple[float, float], ...] | np.ndarray, spacing: float
) -> float:
    """Area of the cell farther than spacing / 2 from the path. Segment by segment: GEOS's buffer of
    a whole polyline that turns back on itself by a hair can lose part of its area."""
    pts = np.asarray(points, dtype=np.float64)
    segs = shapely.linestrings(np.stack([pts[:-1], pts[1:]], axis=1)) if len(pts) > 1 else [shapely.Point(pts[0])]
    return float(Polygon(ring).difference(shapely.union_all(shapely.buffer(segs, spacing / 2, quad_segs=64))).area)


class TestLoops:
    DOOR = ((4.0, 0.4), (4.0, 1.0))

    def test_even_lines(self) -> None:
        # 4 x 1.5 m at 0.5 m: 4 lines along the 4 m side. The corridor runs back along one short
        # side; the two middle lines stop 0.25 m short of it, where their join runs: the loop is
        # the open path's 17.5 m + the 1.5 m corridor - 2 x 0.25 m.
        ring = [(0.0, 0.0), (4.0, 0.0), (4.0, 1.5), (0.0, 1.5)]
        c = cell_coverage(ring, 0.5, doors=[((4.0, 0.5), (4.0, 1.0))])
        assert c.variants == 5 and c.lines == 4
        assert c.length_m(0) == pytest.approx(17.5)
        assert c.length_m(4) == pytest.approx(17.5 + 1.5 - 0.5)
        loop = c.path(4)
        assert loop.start == loop.end
        # it starts on the door, on the corridor along the right side
        assert loop.start[0] == pytest.approx(4.0) and 0.5 <= loop.start[1] <= 1.0
        assert unswept(ring, loop.points, 0.5) < 1e-9

    def test_how_far_short_the_lines_stop(self) -> None:
        # h + sqrt(h^2 - (g/2)^2) with h = 0.4: lines a whole spacing apart stop half a spacing
        # short; 0.64 m apart, 0.64 m short; close together, up to a whole spacing
        assert _loop_cut(0.8, 0.8) == pytest.approx(0.4)
        assert _loop_cut(0.8, 0.64) == pytest.approx(0.64)
        assert _loop_cut(0.8, 1e-6) == pytest.approx(0.8)
        assert _loop_cut(0.8, 0.8 + 1e-12) == pytest.approx(0.4)  # rounding past a whole spacing

    def test_lines_stop_half_a_spacing_short_where_the_corridor_slants(self) -> None:
        # A parallelogram whose sides across the lines slant at 45 degrees: 3 lines 0.5 m apart,
        # their near ends 0.71 m apart along the slanted corridor. Square to it, the middle line
        # could stop 0.4 + sqrt(0.4^2 - 0.25^2) = 0.71 m short; slanted, it stops half a spacing
        # short (measured along the line), as before.
        ring = [(0.0, 0.0), (4.0, 0.0), (5.0, 1.0), (1.0, 1.0)]
        sweep = _Sweep(np.asarray(ring), 0.8, 0)
        assert sweep.lines == 3
        loop = [tuple(p) for p in sweep.loop(False, False).tolist()]
        near = tuple(sweep.lo[1].tolist())
        assert near == pytest.approx((0.5, 0.5))
        on_line = [p for p in loop if abs(p[1] - 0.5) < 1e-9 and p[0] > near[0] + 1e-9]
        assert min(p[0] for p in on_line) == pytest.approx(near[0] + 0.4)

    def test_odd_lines_run_the_first_there_and_back(self) -> None:
        # 4 x 1 m at 0.5 m: 3 lines; the first or the last runs twice (3.75 m back, to 0.25 m from
        # the corridor); 13 + 1 m corridor + 3.75 m - 0.25 m for the middle line
        c = cell_coverage(RECT_4x1, 0.5, doors=[((0.0, 0.2), (0.0, 0.8))])
        assert c.length_m(4) == pytest.approx(13.0 + 1.0 + 3.75 - 0.25)
        assert c.start(4) == c.end(4) and c.start(4)[0] == pytest.approx(0.0)
        assert unswept(RECT_4x1, c.path(4).points, 0.5) < 1e-9

    def test_one_loop_per_door_each_starting_there(self) -> None:
        doors = [((0.0, 0.0), (0.0, 1.0)), ((4.0, 0.0), (4.0, 1.0)), ((1.0, 1.0), (2.0, 1.0))]
        c = cell_coverage(RECT_4x1, 0.5, doors=doors)
        assert c.variants == 7
        for k, door in enumerate(doors):
            assert LineString(door).distance(Point(c.start(4 + k))) < 1e-9
            assert c.start(4 + k) == c.end(4 + k)

    def test_no_doors_no_loops(self) -> None:
        assert cell_coverage(RECT_4x1, 0.5).variants == 4


@settings(max_examples=80)
@given(convex_cells(), st.floats(0.1, 2.0), st.booleans(), st.booleans())
def test_property_loops_are_closed_and_inside(
    ring: list[tuple[float, float]], spacing: float, side: bool, reverse: bool
) -> None:
    sweep = _Sweep(_corners(np.asarray(ring)), spacing)
    loop = sweep.loop(side, reverse)
    assert loop[0].tolist() == loop[-1].tolist()
    assert Polygon(ring).buffer(1e-7).covers(LineString(loop))
    assert clean_path(loop[:-1]).tolist() == loop[:-1].tolist()
    # at most a side chain (the corridor) and the line run twice longer than the open path
    ln = np.hypot(*(sweep.hi - sweep.lo).T)
    assert (
        path_length(loop) <= path_length(sweep.boustrophedon(True)) + Polygon(ring).length + max(ln[0], ln[-1]) + 1e-6
    )


@settings(max_examples=100)
@given(
    st.floats(0.2, 8.0),
    st.floats(0.2, 8.0),
    st.floats(0, math.pi),
    st.floats(0.1, 2.0),
    st.booleans(),
    st.booleans(),
    st.integers(0, 3),
)
def test_property_loops_sweep_every_point_of_a_rectangle(
    w: float, h: float, angle: float, spacing: float, side: bool, reverse: bool, extra: int
) -> None:
    # A building's cells are rectangles (689 of the bundled map's 690): there every point of the
    # cell is within half a spacing of the loop, as of the open path, however far short of the
    # corridor the inner lines stop (further, the closer they are: ``extra`` lines more than the
    # fewest). (In a cell whose far side slants, a sliver between two line ends that no join
    # connects stays, in both.)
    c, s = math.cos(angle), math.sin(angle)
    ring = [(x * c - y * s, x * s + y * c) for x, y in [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]]
    loop = _Sweep(np.asarray(ring), spacing, extra=extra).loop(side, reverse)
    assert unswept(ring, loop, spacing) <= 1e-6 * w * h


@settings(max_examples=80)
@given(
    st.floats(0.05, 8.0),
    st.floats(0.05, 8.0),
    st.floats(0, 2 * math.pi),
    st.floats(0.1, 2.0),
    st.floats(0.0, 2.0),
    st.integers(0, 3),
    st.floats(0.0, 1.0),
)
def test_property_the_rectangle_shortcut_builds_the_same_paths(
    w: float, h: float, angle: float, spacing: float, turn: float, side: int, at: float
) -> None:
    # The plain-float shortcut for rectangles gives what the general sweep gives, loops included.
    c, s = math.cos(angle), math.sin(angle)
    v = np.array([(x * c - y * s, x * s + y * c) for x, y in [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]])
    a, b = v[side], v[(side + 1) % 4]
    door = (tuple(a + (b - a) * at * 0.5), tuple(a + (b - a) * (0.5 + at * 0.5)))
    # Where both directions cost the same (a square, say) either is right, and rounding picks one.
    length, lines, ends = _direction_costs(v, spacing)
    for cost in (length + turn * (lines - 1), length + turn * (lines - 1) + np.where(lines % 2 == 1, ends, 0.0)):
        assume(abs(np.diff(np.sort(cost)[:2])[0]) > 1e-6)
    fast = rectangle_coverage(v, spacing, turn, [door], 7)
    full = _polygon_coverage(v, spacing, turn, [door], 7)
    assert (fast.cell, fast.lines, fast.loop_lines, fast.variants) == (
        full.cell,
        full.lines,
        full.loop_lines,
        full.variants,
    )
    np.testing.assert_allclose(fast.direction, full.direction, atol=1e-12)
    np.testing.assert_allclose(fast.loop_direction, full.loop_direction, atol=1e-12)
    for variant in range(5):
        np.testing.assert_allclose(fast.path(variant).points, full.path(variant).points, atol=1e-9)
        assert fast.length_m(variant) == pytest.approx(full.length_m(variant), abs=1e-9)


# --------------------------------------------------------------------------- sides shared with a neighbour


def close(points: object, expected: list[tuple[float, float]]) -> None:
    np.testing.assert_allclose(np.asarray(points, dtype=np.float64), np.asarray(expected), atol=1e-9)


class TestSharedSides:
    # A 5 x 1.6 m rectangle at 0.8 m: three lines along it, 0, 0.8 and 1.6 m up (15 m of lines,
    # 1.6 m of joins). Its side 0 (y = 0) shared: two lines, 0.8 and 1.6 m up (10 m, 0.8 m).
    RING = [(0.0, 0.0), (5.0, 0.0), (5.0, 1.6), (0.0, 1.6)]

    def test_a_shared_side_takes_one_line_off(self) -> None:
        own = cell_coverage(self.RING, 0.8, turn_cost_m=0.5)
        assert (own.lines, own.length_m(0)) == (3, pytest.approx(16.6))
        c = cell_coverage(self.RING, 0.8, turn_cost_m=0.5, shared=[0])
        assert (c.lines, c.direction) == (2, (1.0, 0.0))
        close(c.points(0), [(0.0, 0.8), (5.0, 0.8), (5.0, 1.6), (0.0, 1.6)])
        assert c.length_m(0) == pytest.approx(10.8) and c.length_m(1) == pytest.approx(10.8)

    def test_both_sides_shared(self) -> None:
        # 2.4 m wide: from 0.8 m in on either side, two lines
        wide = [(0.0, 0.0), (5.0, 0.0), (5.0, 2.4), (0.0, 2.4)]
        close(
            cell_coverage(wide, 0.8, turn_cost_m=0.5, shared=[0, 2]).points(0),
            [(0.0, 0.8), (5.0, 0.8), (5.0, 1.6), (0.0, 1.6)],
        )
        # 1.2 m wide: one line down the middle (each neighbour sweeps 0.4 m in)
        narrow = [(0.0, 0.0), (5.0, 0.0), (5.0, 1.2), (0.0, 1.2)]
        close(cell_coverage(narrow, 0.8, turn_cost_m=0.5, shared=[0, 2]).points(0), [(0.0, 0.6), (5.0, 0.6)])
        # 0.6 m wide, one side shared: one line, on the other side
        thin = [(0.0, 0.0), (5.0, 0.0), (5.0, 0.6), (0.0, 0.6)]
        close(cell_coverage(thin, 0.8, turn_cost_m=0.5, shared=[2]).points(0), [(0.0, 0.0), (5.0, 0.0)])

    def test_the_closed_paths_keep_every_line(self) -> None:
        door = ((0.0, 0.5), (0.0, 1.1))
        own = cell_coverage(self.RING, 0.8, turn_cost_m=0.5, doors=[door])
        c = cell_coverage(self.RING, 0.8, turn_cost_m=0.5, doors=[door], shared=[0])
        assert (c.lines, own.lines) == (2, 3) and c.loop_lines == own.loop_lines
        assert c.points(4) == own.points(4)

    def test_a_shared_side_across_the_lines_changes_nothing(self) -> None:
        # side 1 (x = 5) is across the lines: sharing it would need 7 lines across (18.4 m with
        # the turns) against three along (17.6 m)
        assert cell_coverage(self.RING, 0.8, turn_cost_m=0.5, shared=[1]).points(0) == cell_coverage(
            self.RING, 0.8, turn_cost_m=0.5
        ).points(0)

    def test_the_shared_sides_can_turn_the_lines(self) -> None:
        # 2 x 2.4 m: along x, 4 lines of 2 m (8 + 2.4 m and 3 turns: 11.9 m); along y, 4 lines of
        # 2.4 m (13.1 m). With both x sides shared, 2 lines along y, 0.8 m in from either side
        # (4.8 + 0.4 m and 1 turn: 5.7 m).
        ring = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.4), (0.0, 2.4)]
        assert cell_coverage(ring, 0.8, turn_cost_m=0.5).direction == (1.0, 0.0)
        c = cell_coverage(ring, 0.8, turn_cost_m=0.5, shared=[1, 3])
        assert c.direction == (0.0, 1.0)
        close(c.points(0), [(1.2, 0.0), (1.2, 2.4), (0.8, 2.4), (0.8, 0.0)])
        assert rectangle_directions(ring, 0.8, 0.5, [1, 3])[0] == (0.0, 1.0)
        assert rectangle_directions(ring, 0.8, 0.5) == ((1.0, 0.0), (1.0, 0.0))

    @pytest.mark.parametrize(
        ("kwargs", "bad"),
        [
            ({"shared": [4]}, (4,)),
            ({"shared": [-1]}, (-1,)),
            ({"shared": ["0"]}, ("0",)),
            ({"shared": [True]}, (True,)),
            ({"shared": [1, "a", True]}, (1, "a", True)),
        ],
    )
    def test_bad_sides(self, kwargs: dict[str, object], bad: tuple[object, ...]) -> None:
        with pytest.raises(ParameterError, match="shared must be sides 0-3") as e:
            cell_coverage(self.RING, 0.8, turn_cost_m=0.5, **kwargs)  # type: ignore[arg-type]
        assert e.value.value == bad

    def test_not_a_collection(self) -> None:
        with pytest.raises(ParameterError, match="shared must be sides 0-3") as e:
            cell_coverage(self.RING, 0.8, turn_cost_m=0.5, shared=3)  # type: ignore[arg-type]
        assert e.value.value == 3

    def test_only_rectangles_swept_with_a_turn_cost(self) -> None:
        with pytest.raises(ParameterError, match="shared must be .* rectangle swept with a turn cost"):
            cell_coverage(self.RING, 0.8, shared=[0])
        with pytest.raises(ParameterError, match="shared"):
            cell_coverage([(0.0, 0.0), (4.0, 0.0), (2.0, 2.0)], 0.8, turn_cost_m=0.5, shared=[0])


@settings(max_examples=100)
@given(
    st.floats(0.8, 8.0),
    st.floats(0.05, 4.0),
    st.floats(0.05, 4.0),
    st.floats(0.05, 4.0),
    st.floats(0, math.pi),
    st.floats(0.2, 1.5),
    st.booleans(),
)
def test_property_a_neighbours_line_sweeps_the_shared_strip(
    length: float, below: float, middle: float, above: float, angle: float, spacing: float, turn_middle: bool
) -> None:
    # Three rectangles stacked across their long sides; the middle one leaves the lines on both
    # of its sides to the others, which keep theirs: every point of the three is still within
    # half a spacing of the three open paths together.
    c, s = math.cos(angle), math.sin(angle)

    def ring(y0: float, y1: float) -> list[tuple[float, float]]:
        return [(x * c - y * s, x * s + y * c) for x, y in [(0.0, y0), (length, y0), (length, y1), (0.0, y1)]]

    lo, mid, hi = ring(0.0, below), ring(below, below + middle), ring(below + middle, below + middle + above)
    # their lines must run along the shared sides: a long rectangle with a high turn cost
    turn = 100.0
    assume(min(below, above) < length and middle < length)
    outer = [cell_coverage(r, spacing, turn_cost_m=turn) for r in (lo, hi)]
    inner = cell_coverage(mid, spacing, turn_cost_m=0.0 if turn_middle else turn, shared=[0, 2])
    assume(all(abs(cov.direction[0] * c + cov.direction[1] * s) > 1 - 1e-9 for cov in outer))
    pts: list[tuple[float, float]] = []
    for cov in (*outer, inner):
        pts += [*cov.points(0), (math.nan, math.nan)]
    whole = [lo[0], lo[1], hi[2], hi[3]]
    arr = np.asarray(pts)
    segs = [seg for seg in np.stack([arr[:-1], arr[1:]], axis=1) if np.isfinite(seg).all()]
    lines = shapely.linestrings(segs) if segs else []
    singles = [shapely.Point(cov.points(0)[0]) for cov in (*outer, inner) if len(cov.points(0)) == 1]
    cover = shapely.union_all(shapely.buffer([*lines, *singles], spacing / 2 + 1e-9, quad_segs=64))
    assert Polygon(whole).difference(cover).area <= 1e-6 * length * (below + middle + above)


# --------------------------------------------------------------------------- the C rectangle against the Python one


def _same_coverage(a: CellCoverage, b: CellCoverage) -> bool:
    return (
        a.cell,
        a.p0,
        a.p1,
        a.lines,
        a.direction,
        a.loops,
        a.loop_lines,
        a.loop_direction,
        a._lengths,
        a._points,
    ) == (b.cell, b.p0, b.p1, b.lines, b.direction, b.loops, b.loop_lines, b.loop_direction, b._lengths, b._points)


@pytest.mark.c_parts
@settings(max_examples=300)
@given(
    st.floats(0.05, 12.0),
    st.floats(0.05, 12.0),
    st.sampled_from([0.0, math.pi / 2, 0.3, 2.0, 4.0]),
    st.floats(-50, 50),
    st.floats(0.1, 2.5),
    st.sampled_from([0.0, 0.5, 2.0]),
    st.lists(st.tuples(st.integers(0, 3), st.floats(0.0, 1.0)), max_size=3),
    st.sets(st.integers(0, 3)),
)
def test_property_the_c_rectangle_builds_the_python_ones_points(
    w: float,
    h: float,
    angle: float,
    shift: float,
    spacing: float,
    turn: float,
    doors: list[tuple[int, float]],
    shared: set[int],
) -> None:
    # Bit for bit: the same open paths, loops, line counts, directions and lengths, for upright and
    # turned rectangles, any doors on any side, any sides shared.
    from planners import _native
    from planners.coverage import _rectangle_coverage_py

    c, s = math.cos(angle), math.sin(angle)
    v = [(shift + x * c - y * s, shift / 3 + x * s + y * c) for x, y in [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]]
    ds = []
    for side, at in doors:
        (ax, ay), (bx, by) = v[side], v[(side + 1) % 4]
        ds.append(
            (
                (ax + (bx - ax) * at * 0.5, ay + (by - ay) * at * 0.5),
                (ax + (bx - ax) * (0.5 + at * 0.5), ay + (by - ay) * (0.5 + at * 0.5)),
            )
        )
    bits = sum(1 << i for i in shared)
    got = _native.rectangle(v, spacing, turn, ds, bits)
    a, b = rectangle_coverage(v, spacing, turn, ds, 3, shared), _rectangle_coverage_py(v, spacing, turn, ds, 3, shared)
    assert _same_coverage(a, b)
    assert got[0] == a.p0 and len(got[3]) == len(ds)


@pytest.mark.c_parts
def test_the_c_rectangle_is_used_and_refuses_what_is_no_rectangle(monkeypatch: pytest.MonkeyPatch) -> None:
    from planners import _native
    from planners.coverage import _rectangle_coverage_py

    ring = [(0.0, 0.0), (5.0, 0.0), (5.0, 1.6), (0.0, 1.6)]
    door = ((1.0, 0.0), (2.0, 0.0))
    monkeypatch.setattr(_native, "ENABLED", True)  # as in this install, unless CUPPE_PURE_PYTHON is set
    calls: list[tuple[object, ...]] = []
    real = _native.rectangle
    monkeypatch.setattr(_native, "rectangle", lambda *a: calls.append(a) or real(*a))
    assert _same_coverage(
        rectangle_coverage(ring, 0.8, 0.5, [door], 1, {0}), _rectangle_coverage_py(ring, 0.8, 0.5, [door], 1, {0})
    )
    assert calls == [(ring, 0.8, 0.5, [door], 1)]
    monkeypatch.undo()
    monkeypatch.setattr(_native, "ENABLED", False)
    monkeypatch.setattr(_native, "rectangle", None)  # not called
    assert rectangle_coverage(ring, 0.8, 0.5, [door], 1).p0 == (
        (0.0, 0.0),
        (5.0, 0.0),
        (5.0, 0.8),
        (0.0, 0.8),
        (0.0, 1.6),
        (5.0, 1.6),
    )
    monkeypatch.undo()
    cases = [
        ((ring[:3], 0.8, 0.5, [], 0), "a rectangle has four corners"),
        (([ring[0], ring[0], ring[2], ring[3]], 0.8, 0.5, [], 0), "side 0 is 0.0 m long"),
        (([ring[0], ring[1], ring[2], (math.nan, 1.6)], 0.8, 0.5, [], 0), "side 2 is nan m long"),
        (([ring[0], ring[1], ring[2], (0.0,)], 0.8, 0.5, [], 0), "a point is two numbers"),
        ((ring, 0.0, 0.5, [], 0), "spacing 0.0 is not a positive number"),
        ((ring, math.inf, 0.5, [], 0), "spacing inf is not a positive number"),
        ((ring, 1e-9, 0.5, [], 0), "sweep lines in one rectangle: the spacing is too small"),
        ((ring, 0.8, 0.5, [((1.0, 0.0),)], 0), "a door is two points"),
        ((ring, 0.8, 0.5, [((1.0, 0.0), (2.0,))], 0), "a point is two numbers"),
    ]
    for args, message in cases:
        with pytest.raises(ValueError, match=re.escape(message)):
            _native.rectangle(*args)
    with pytest.raises(TypeError):
        _native.rectangle(ring, 0.8, 0.5, [(("a", 0.0), (2.0, 0.0))], 0)


@pytest.mark.c_parts
def test_the_c_rectangle_reads_doors_safely_and_on_the_same_floats(monkeypatch: pytest.MonkeyPatch) -> None:
    import gc

    from planners import _native
    from planners.coverage import _rectangle_coverage_py

    ring = [(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)]
    doors: list[object] = []

    class Emptying:
        def __float__(self) -> float:
            doors.clear()
            gc.collect()
            return 0.5

    doors.extend([((Emptying(), 0.0), (1.0, 0.0))] + [((0.0, 0.0), (1.0, 0.0))] * 50)
    assert len(_native.rectangle(ring, 0.5, 1.0, doors, 0)[3]) == 51  # read from a copy: no crash
    # float32 doors (or a numpy array of them): both sides work on the same float64 midpoint
    f32 = np.array([[(0.1, 0.0), (1.3, 0.0)]], dtype=np.float32)
    native = rectangle_coverage(ring, 0.37, 0.5, f32, 2)
    monkeypatch.setattr(_native, "ENABLED", False)
    assert _same_coverage(native, rectangle_coverage(ring, 0.37, 0.5, f32, 2))
    monkeypatch.undo()
    assert _same_coverage(
        native,
        _rectangle_coverage_py(ring, 0.37, 0.5, [((float(np.float32(0.1)), 0.0), (float(np.float32(1.3)), 0.0))], 2),
    )
    with pytest.raises(ValueError, match="sweep lines in one rectangle"):
        _native.rectangle(ring, 1e-300, 0.5, [], 0)
    with pytest.raises(ParameterError, match="ring"):
        rectangle_coverage([*ring, ring[0]], 0.5, 0.5, [], 0)
