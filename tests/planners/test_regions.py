"""planners.regions and the monotone sweep: thin cells along a ragged wall swept with the room."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon
from shapely.ops import unary_union

from planners.cells import EdgeKind, decompose
from planners.coverage import monotone_base, monotone_coverage, rectangle_directions
from planners.regions import THIN_FRACTION, sweep_regions

# A 10 x 5 m room; a 0.1 m strip on its right side from y = 2 to 4 (at the lines' ends).
ROOM = [(0.0, 0.0), (10.0, 0.0), (10.0, 5.0), (0.0, 5.0)]
END_STRIP = [(0.0, 0.0), (10.0, 0.0), (10.0, 2.0), (10.1, 2.0), (10.1, 4.0), (10.0, 4.0), (10.0, 5.0), (0.0, 5.0)]
# The same room 0.1 m higher, a strip below it from x = 2 to 4 (along the first line).
SIDE_STRIP = [(2.0, 0.0), (4.0, 0.0), (4.0, 0.1), (10.0, 0.1), (10.0, 5.1), (0.0, 5.1), (0.0, 0.1), (2.0, 0.1)]


def _swept(poly: Polygon, points: tuple[tuple[float, float], ...], reach: float) -> float:
    """The area of ``poly`` farther than ``reach`` from the path."""
    return poly.difference(LineString(points).buffer(reach + 1e-9, quad_segs=32)).area


class TestMonotoneBase:
    def test_the_lowest_edge_along_the_lines(self) -> None:
        assert monotone_base(np.array(END_STRIP), (1.0, 0.0)) == 0
        assert monotone_base(np.array(SIDE_STRIP), (1.0, 0.0)) == 0

    def test_a_u_shape_is_not_monotone_across_its_arms(self) -> None:
        u_shape = np.array([(0, 0), (3, 0), (3, 3), (2, 3), (2, 1), (1, 1), (1, 3), (0, 3)], dtype=float)
        assert monotone_base(u_shape, (1.0, 0.0)) is None  # a line at y = 2 meets both arms
        assert monotone_base(u_shape, (0.0, 1.0)) == 1  # lines up and down meet it in one piece each

    def test_up_the_other_way(self) -> None:
        # Along y, the right side is the lowest: lines upwards run from x = 10.1 to the left.
        assert monotone_base(np.array(END_STRIP), (0.0, 1.0)) == 3


class TestMonotoneCoverage:
    def test_lines_run_into_a_strip_at_their_ends(self) -> None:
        cov = monotone_coverage(END_STRIP, 0.8, (1.0, 0.0))
        assert cov is not None
        poly = Polygon(END_STRIP)
        pts = cov.points(0)
        assert cov.lines == 8  # ceil(5 / 0.8) + 1, as the room alone
        assert poly.buffer(1e-9).covers(LineString(pts))
        xs = [x for x, y in pts if 2.0 < y < 4.0]
        assert max(xs) == pytest.approx(10.1)  # the lines in the strip's span end at its far side
        assert _swept(poly, pts, 0.4) == pytest.approx(0.0, abs=1e-9)

    def test_the_first_line_walks_a_strip_along_it(self) -> None:
        cov = monotone_coverage(SIDE_STRIP, 0.8, (1.0, 0.0), hug=(0.1, 0.0))
        assert cov is not None
        pts = cov.points(0)
        assert pts[:6] == ((0.0, 0.1), (2.0, 0.1), (2.0, 0.0), (4.0, 0.0), (4.0, 0.1), (10.0, 0.1))
        assert Polygon(SIDE_STRIP).buffer(1e-9).covers(LineString(pts))
        # Every point of the boundary along the lines is on the path: the floor behind it is swept.
        path = LineString(pts)
        for a, b in [
            ((0.0, 0.1), (2.0, 0.1)),
            ((2.0, 0.0), (4.0, 0.0)),
            ((4.0, 0.1), (10.0, 0.1)),
            ((0.0, 5.1), (10.0, 5.1)),
        ]:
            assert path.buffer(1e-9).covers(LineString([a, b]))

    def test_without_hug_the_first_line_is_the_lowest_edge_only(self) -> None:
        cov = monotone_coverage(SIDE_STRIP, 0.8, (1.0, 0.0))
        assert cov is not None
        assert cov.points(0)[:2] == ((2.0, 0.0), (4.0, 0.0))

    def test_a_closed_path_from_the_door(self) -> None:
        door = ((0.0, 2.0), (0.0, 3.0))
        cov = monotone_coverage(SIDE_STRIP, 0.8, (1.0, 0.0), doors=[door], hug=(0.1, 0.0))
        assert cov is not None and cov.variants == 5
        loop = cov.points(4)
        assert loop[0] == loop[-1]
        assert LineString([loop[0], loop[0]]).distance(LineString(door)) == pytest.approx(0.0, abs=1e-9)
        poly = Polygon(SIDE_STRIP)
        assert poly.buffer(1e-9).covers(LineString(loop))
        assert LineString(loop).buffer(1e-9).covers(LineString([(2.0, 0.0), (4.0, 0.0)]))  # the strip's floor too

    def test_not_monotone_is_none(self) -> None:
        u_shape = [(0, 0), (3, 0), (3, 3), (2, 3), (2, 1), (1, 1), (1, 3), (0, 3)]
        assert monotone_coverage(u_shape, 0.5, (1.0, 0.0)) is None

    @settings(max_examples=60, deadline=None)
    @given(
        st.lists(st.tuples(st.integers(0, 19), st.integers(1, 3)), min_size=1, max_size=6),
        st.sampled_from([0.3, 0.5, 0.8]),
    )
    def test_steps_along_the_line_ends_stay_inside_and_sweep_everything(
        self, steps: list[tuple[int, int]], spacing: float
    ) -> None:
        # A room 4 x 5 m with strips 0.05 - 0.15 m deep along its right side at random heights.
        room = Polygon([(0, 0), (4, 0), (4, 5), (0, 5)])
        strips = [
            Polygon(
                [(4, y0 * 0.25), (4 + d * 0.05, y0 * 0.25), (4 + d * 0.05, y0 * 0.25 + 0.25), (4, y0 * 0.25 + 0.25)]
            )
            for y0, d in steps
        ]
        poly = unary_union([room, *strips])
        ring = list(poly.exterior.coords)[:-1]
        cov = monotone_coverage(ring, spacing, (1.0, 0.0))
        assert cov is not None
        for v in range(4):
            pts = cov.points(v)
            assert poly.buffer(1e-9).covers(LineString(pts))
        # The room is swept as a rectangle would be; the strips as far as a line reaches into them.
        assert _swept(room, cov.points(0), spacing / 2) == pytest.approx(0.0, abs=1e-9)


def _ragged_room() -> Polygon:
    """A 6 x 4 m room whose top wall steps up by 0.05 m for 2 m and whose right wall steps out by
    0.1 m for 1.5 m: the cuts of its steps leave thin cells along both."""
    return Polygon(
        [(0, 0), (6, 0), (6, 1), (6.1, 1), (6.1, 2.5), (6, 2.5), (6, 4), (4, 4), (4, 4.05), (2, 4.05), (2, 4), (0, 4)]
    )


class TestSweepRegions:
    def test_thin_cells_join_the_room(self) -> None:
        poly = _ragged_room()
        dec = decompose(poly)
        assert len(dec.cells) > 1
        spacing = 0.8
        reg = sweep_regions(
            dec,
            set(range(len(dec.cells))),
            spacing,
            lambda c: rectangle_directions(dec.cells[c].polygon, spacing, 0.5)[0],
        )
        coarse = reg.decomposition
        assert len(coarse.cells) < len(dec.cells)
        assert reg.joined == len(dec.cells) - len(coarse.cells)
        assert sum(c.area_m2 for c in coarse.cells) == pytest.approx(poly.area)
        assert unary_union([c.shape() for c in coarse.cells]).symmetric_difference(poly).area == pytest.approx(
            0.0, abs=1e-9
        )
        # The walls are the convex cells' walls; every soft edge lies on both its regions' borders.
        hard = sum(e.length_m for e in coarse.edges if e.kind is EdgeKind.HARD)
        assert hard == pytest.approx(sum(e.length_m for e in dec.edges if e.kind is EdgeKind.HARD))
        for e in coarse.edges:
            for c in e.cells:
                assert coarse.cells[c].shape().boundary.buffer(1e-9).covers(LineString([e.a, e.b]))
        for g, cov in reg.coverage.items():
            shape = coarse.cells[g].shape()
            assert shape.buffer(1e-9).covers(LineString(cov.points(0)))
            assert _swept(shape, cov.points(0), spacing / 2) == pytest.approx(0.0, abs=1e-9)

    def test_a_door_passage_stays_a_cell(self) -> None:
        # A room and a corridor joined by a 0.1 m wide, 0.6 m long passage (a 0.9 m door for a
        # 0.8 m robot): thin, but it touches each side by its width only.
        room = Polygon([(0, 0), (4, 0), (4, 3), (0, 3)])
        passage = Polygon([(1.95, 3), (2.05, 3), (2.05, 3.6), (1.95, 3.6)])
        corridor = Polygon([(0, 3.6), (4, 3.6), (4, 5), (0, 5)])
        dec = decompose(unary_union([room, passage, corridor]))
        reg = sweep_regions(
            dec, set(range(len(dec.cells))), 0.8, lambda c: rectangle_directions(dec.cells[c].polygon, 0.8, 0.5)[0]
        )
        thin = [c.id for c in dec.cells if min(np.ptp(np.array(c.polygon), axis=0)) < THIN_FRACTION * 0.8]
        assert thin  # the passage
        assert all(len(m) == 1 for m in reg.members if set(m) & set(thin))

    def test_nothing_thin_nothing_joined(self) -> None:
        dec = decompose(Polygon([(0, 0), (4, 0), (4, 3), (0, 3)]))
        reg = sweep_regions(dec, {0}, 0.8, lambda c: (1.0, 0.0))
        assert reg.joined == 0 and reg.decomposition.cells == dec.cells
        assert math.isclose(reg.decomposition.cells[0].area_m2, 12.0)
