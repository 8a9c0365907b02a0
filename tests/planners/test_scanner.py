"""planners.scanner: cups inside the exact capsule a disc sweeps along a segment."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.errors import ParameterError
from planners.scanner import CupIndex, distance_to_segments

# Distances on the 3-4-5 triangle are exact in floating point.
CUPS = [
    (13.0, 4.0),  # 0: exactly 5 from the end (10, 0)
    (13.0, 4.000001),  # 1: just beyond
    (-3.0, -4.0),  # 2: exactly 5 from the start (0, 0)
    (-3.000001, -4.0),  # 3: just beyond
    (5.0, 5.0),  # 4: exactly 5 above the middle
    (5.0, 5.0000001),  # 5: just beyond
    (5.0, -5.0),  # 6: exactly 5 below the middle
    (5.0, 0.0),  # 7: on the segment
]


class TestCapsule:
    def test_points_at_exactly_r_are_inside(self) -> None:
        assert CupIndex(CUPS).in_swath((0.0, 0.0), (10.0, 0.0), 5.0).tolist() == [0, 2, 4, 6, 7]

    def test_the_box_corners_are_outside(self) -> None:
        # the seed's bounding box held its corners; the capsule does not
        idx = CupIndex([(10.0 + 4.9, 4.9), (-4.9, -4.9), (10.0 + 3.0, 3.9)])
        assert idx.in_swath((0.0, 0.0), (10.0, 0.0), 5.0).tolist() == [2]

    def test_a_diagonal_segment(self) -> None:
        # segment (0, 0) -> (8, 6) of length 10; its left normal is (-0.6, 0.8)
        idx = CupIndex(
            [(4 - 0.6 * 2, 3 + 0.8 * 2), (4 - 0.6 * 2.1, 3 + 0.8 * 2.1), (8 + 1.2, 6 + 1.6), (8 + 1.3, 6 + 1.7)]
        )
        assert idx.in_swath((0.0, 0.0), (8.0, 6.0), 2.0).tolist() == [0, 2]

    def test_a_point_segment_is_a_disc(self) -> None:
        assert CupIndex(CUPS).in_swath((5.0, 0.0), (5.0, 0.0), 5.0).tolist() == [4, 6, 7]

    def test_radius_zero(self) -> None:
        assert CupIndex(CUPS).in_swath((0.0, 0.0), (10.0, 0.0), 0.0).tolist() == [7]

    def test_no_cups(self) -> None:
        assert CupIndex([]).in_swath((0.0, 0.0), (1.0, 1.0), 1.0).tolist() == []
        assert len(CupIndex(np.empty((0, 2)))) == 0

    def test_numpy_points(self) -> None:
        assert CupIndex(np.array(CUPS)).in_swath(np.array([0.0, 0.0]), np.array([10.0, 0.0]), 5.0).tolist() == [
            0,
            2,
            4,
            6,
            7,
        ]


class TestBatch:
    def test_in_swaths(self) -> None:
        idx = CupIndex(CUPS)
        segs = np.array([[[0.0, 0.0], [10.0, 0.0]], [[5.0, 0.0], [5.0, 0.0]], [[100.0, 0.0], [101.0, 0.0]]])
        si, ci = idx.in_swaths(segs, 5.0)
        assert list(zip(si.tolist(), ci.tolist(), strict=True)) == [
            (0, 0),
            (0, 2),
            (0, 4),
            (0, 6),
            (0, 7),
            (1, 4),
            (1, 6),
            (1, 7),
        ]

    def test_in_swaths_empty(self) -> None:
        si, ci = CupIndex(CUPS).in_swaths(np.empty((0, 2, 2)), 1.0)
        assert si.tolist() == [] and ci.tolist() == []
        si, ci = CupIndex([]).in_swaths(np.zeros((3, 2, 2)), 1.0)
        assert si.tolist() == [] and ci.tolist() == []

    def test_along_path_each_cup_once(self) -> None:
        idx = CupIndex(CUPS)
        assert idx.along_path([(0.0, 0.0), (10.0, 0.0), (0.0, 0.0)], 5.0).tolist() == [0, 2, 4, 6, 7]

    def test_along_path_of_one_point(self) -> None:
        assert CupIndex(CUPS).along_path([(0.0, 0.0)], 5.0).tolist() == [2, 7]  # a disc around the point

    def test_along_path_of_no_points(self) -> None:
        assert CupIndex(CUPS).along_path(np.empty((0, 2)), 5.0).tolist() == []


@pytest.mark.parametrize("radius", [-1.0, float("nan"), float("inf"), "1", True])
def test_bad_radius(radius: object) -> None:
    idx = CupIndex(CUPS)
    expected = re.escape(f"radius_m must be a number of metres >= 0, got {radius!r}")
    with pytest.raises(ParameterError, match=expected):
        idx.in_swath((0.0, 0.0), (1.0, 0.0), radius)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=expected):
        idx.in_swaths(np.zeros((1, 2, 2)), radius)  # type: ignore[arg-type]


def test_distance_to_segments() -> None:
    d = distance_to_segments([(1.0, 1.0), (-3.0, -4.0), (5.0, 0.0)], [(0.0, 0.0), (0.0, 0.0)], [(2.0, 0.0), (0.0, 0.0)])
    np.testing.assert_allclose(d, [[1.0, np.sqrt(2)], [5.0, 5.0], [3.0, 5.0]])


coords = st.floats(-20, 20)


@settings(max_examples=60)
@given(
    st.lists(st.tuples(coords, coords), min_size=1, max_size=40),
    st.lists(st.tuples(coords, coords, coords, coords), min_size=1, max_size=8),
    st.floats(0, 6),
)
def test_property_batch_matches_brute_force(
    cups: list[tuple[float, float]], segs: list[tuple[float, float, float, float]], radius: float
) -> None:
    idx = CupIndex(cups)
    seg = np.asarray(segs, dtype=float).reshape(-1, 2, 2)
    dist = distance_to_segments(cups, seg[:, 0], seg[:, 1])  # (cups, segments)
    clear = np.abs(dist - radius) > 1e-9  # leave out ties that rounding may decide either way
    si, ci = idx.in_swaths(seg, radius)
    got = np.zeros_like(clear)
    got[ci, si] = True
    np.testing.assert_array_equal(got[clear], (dist <= radius)[clear])
    for j in range(len(seg)):
        single = idx.in_swath(tuple(seg[j, 0]), tuple(seg[j, 1]), radius)
        assert single.tolist() == sorted(ci[si == j].tolist())
    np.testing.assert_array_equal(idx.along_path(seg[0], radius), np.nonzero(got[:, 0])[0])
