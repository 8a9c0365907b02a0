"""The tour splices every dead-end pocket into the path of the cell it hangs off."""

from __future__ import annotations

import itertools
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.cells import Decomposition, decompose
from planners.cspace import build_cspace
from planners.errors import ParameterError, RouteError
from planners.maps import GridMap, grid_from_image
from planners.pipeline import Plan, PlanOptions, plan
from planners.roadmap import RoadMap
from planners.tour import Pockets, cut_at, cuts_at, dfs_order, greedy_order, splice_left_behind, spliced_tour, untangle


def roadmap(grid: GridMap) -> RoadMap:
    return RoadMap(decompose(build_cspace(grid).polygon))


class TestDfsOrder:
    def test_two_rooms(self, two_rooms: GridMap) -> None:
        rm = roadmap(two_rooms)
        assert dfs_order(rm.decomposition, 0) == [0, 1, 2]
        assert dfs_order(rm.decomposition, 1) == [1, 0, 2]  # children in cell-id order
        assert dfs_order(rm.decomposition, 2) == [2, 1, 0]

    def test_pillar_children_in_id_order(self, pillar: GridMap) -> None:
        rm = roadmap(pillar)
        d = rm.decomposition
        for start in range(len(d.cells)):
            assert dfs_order(rm.decomposition, start) == reference_dfs(d, start)

    def test_single_cell(self, square: GridMap) -> None:
        assert dfs_order(roadmap(square).decomposition, 0) == [0]


def _routes(rm: RoadMap, start: tuple[float, float], legs: list) -> list:
    out, here = [], start
    for entry, exit_ in legs:
        out.append(rm.route(here, entry))
        here = exit_
    return out


def reference_dfs(d: Decomposition, start: int) -> list[int]:
    order, seen = [], set()

    def visit(c: int) -> None:
        seen.add(c)
        order.append(c)
        for n in sorted({n for n, _ in d.neighbours(c)}):
            if n not in seen:
                visit(n)

    visit(start)
    return order


def corridor_with_rooms() -> GridMap:
    """Corridor A (10 x 2 m) from the station, room R above it (door near A's far end),
    corridor B (10 x 3 m) beyond A, and room S below B.

    Cells: 0 R, 1 R's door, 2 A, 3 B, 4 S's door, 5 S. A's sweep ends at its far end, where
    B's entry is nearer than R's door: nearest-entry-first goes on into B and must come back
    for R; R's door and R are a pocket (nothing else still to visit touches them).
    """
    img = np.zeros((120, 220), np.uint8)
    img[40:60, 10:110] = 255
    img[40:70, 110:210] = 255
    img[10:30, 60:100] = 255
    img[30:40, 80:90] = 255
    img[80:110, 150:200] = 255
    img[70:80, 170:180] = 255
    img[50, 20] = 100
    return grid_from_image(img, source="corridor.pgm")


class TestGreedyOrder:
    def test_nearest_entry_first(self, two_rooms: GridMap) -> None:
        rm = roadmap(two_rooms)
        entries = {0: np.array([[1.5, 1.5]]), 1: np.array([[5.0, 3.0]]), 2: np.array([[9.5, 4.5]])}
        exits = {0: np.array([[4.5, 4.5]]), 1: np.array([[6.0, 3.0]]), 2: np.array([[7.0, 2.0]])}
        assert greedy_order(rm, (2.0, 2.0), entries, exits) == [(0, 0), (1, 0), (2, 0)]

    def test_picks_the_nearer_variant_and_goes_by_road_distance(self, two_rooms: GridMap) -> None:
        rm = roadmap(two_rooms)
        # The start (2.1, 2.0) is 0.1 m from variant 1 of cell 0. From that variant's end
        # (4.5, 4.5) the right room's entry (6.5, 4.5) is 2.0 m away as the crow flies but 4.6 m by
        # road (down to the door), the passage's entry (6.3, 2.95) 2.4 m and 3.1 m.
        entries = {
            0: np.array([[4.0, 1.5], [2.0, 2.0]]),
            1: np.array([[6.3, 2.95]]),
            2: np.array([[6.5, 4.5]]),
        }
        exits = {0: np.array([[1.5, 1.5], [4.5, 4.5]]), 1: np.array([[6.3, 2.95]]), 2: np.array([[6.5, 4.5]])}
        assert greedy_order(rm, (2.1, 2.0), entries, exits) == [(0, 1), (1, 0), (2, 0)]

    def test_leaves_no_pocket_behind(self) -> None:
        p = plan(corridor_with_rooms())
        cov = p.coverage
        ent = {c: [cov[c].start(v) for v in range(4)] for c in p.cells_to_cover}
        ex = {c: [cov[c].end(v) for v in range(4)] for c in p.cells_to_cover}

        def transit(order: list[tuple[int, int]]) -> float:
            legs = [(cov[c].start(v), cov[c].end(v)) for c, v in order]
            return sum(r.length_m for r in _routes(p.roadmap, p.cspace.start_m, legs))

        plain = greedy_order(p.roadmap, p.cspace.start_m, ent, ex, pocket_cells=0)
        assert [c for c, _ in plain] == [2, 3, 1, 0, 4, 5]
        # With pockets, R is covered through its door before the robot moves on; B and S, the
        # largest pocket left, come last and nobody returns from them.
        pocketed = greedy_order(p.roadmap, p.cspace.start_m, ent, ex)
        assert [c for c, _ in pocketed] == [2, 1, 0, 3, 4, 5]
        assert transit(plain) == pytest.approx(21.497, abs=0.001)
        assert transit(pocketed) == pytest.approx(19.995, abs=0.001)
        # The plan does better: everything is a pocket of A here (the cell graph is a tree), so
        # A's path is cut where it passes B's door and where it passes R's door, and each pocket
        # goes in there, swept by closed paths from its doors (B with S spliced into its own
        # path), so nothing walks back along a corridor or from a room's far side.
        assert p.order == ((2, 2), (3, 1), (4, 4), (5, 4), (1, 4), (0, 4))
        assert [v.cell for v in p.visits] == [2, 3, 4, 5, 4, 3, 2, 1, 0, 1, 2]
        # Each closed path starts at the middle of its door, where the path it hangs off is cut:
        # the only transit left is to A's start, into B, and from A's sweep back to R's door.
        assert [round(r.length_m, 3) for r in p.transit_routes] == [0.851, 0.6, 0, 0, 0, 0, 1.6, 0, 0, 0, 0]
        assert p.transit_m == pytest.approx(3.051, abs=0.001)
        assert p.coverage_length_m + p.transit_m == pytest.approx(112.372, abs=0.001)  # 123.595 by the order above

    def test_pocket_cells_must_not_be_negative(self, two_rooms: GridMap) -> None:
        with pytest.raises(ParameterError, match="pocket_cells must be 0 or more, got -1"):
            greedy_order(
                roadmap(two_rooms),
                (2.0, 2.0),
                {0: np.array([[2.0, 2.0]])},
                {0: np.array([[2.0, 2.0]])},
                pocket_cells=-1,
            )

    def test_start_outside(self, two_rooms: GridMap) -> None:
        with pytest.raises(RouteError, match="start .* is outside"):
            greedy_order(roadmap(two_rooms), (0.5, 0.5), {0: np.array([[2.0, 2.0]])}, {0: np.array([[2.0, 2.0]])})


def test_greedy_order_with_entries_of_a_cell_not_on_the_map(two_rooms: GridMap) -> None:
    rm = roadmap(two_rooms)
    for bad in (-1, len(rm.decomposition.cells)):
        with pytest.raises(ParameterError, match="entries") as e:
            greedy_order(rm, (2.0, 2.0), {0: [(2.0, 2.0)], bad: [(3.0, 3.0)]}, {0: [(2.0, 2.0)], bad: [(3.0, 3.0)]})
        assert e.value.value == bad


# --------------------------------------------------------------------------- pockets


def test_the_pockets_of_a_tree_of_cells_are_every_cell_but_the_start() -> None:
    p = plan(corridor_with_rooms())  # 0 R, 1 R's door, 2 A (start), 3 B, 4 S's door, 5 S
    d = p.decomposition
    pk = Pockets.of(d, p.cells_to_cover, p.start_cell)
    assert p.start_cell == 2
    assert {root: carrier for root, (carrier, _) in pk.hangs.items()} == {1: 2, 0: 1, 3: 2, 4: 3, 5: 4}
    for root, (carrier, e) in pk.hangs.items():
        assert set(d.edges[e].cells) == {root, carrier}
    assert pk.children == {2: (1, 3), 1: (0,), 3: (4,), 4: (5,)}
    assert all(pk.members[c] == (c,) for c in range(6))
    assert pk.dead_end_door(2) is None  # the start is no dead end
    assert [pk.dead_end_door(c) == pk.door(c) for c in (0, 1, 3, 4, 5)] == [True] * 5


def test_a_ring_of_cells_has_no_pocket(pillar: GridMap) -> None:
    p = plan(pillar, PlanOptions(outline="square"))  # four cells round a pillar: every one has two ways out
    pk = Pockets.of(p.decomposition, p.cells_to_cover, p.start_cell)
    assert pk.hangs == {} and pk.children == {}
    assert pk.members == {p.start_cell: tuple(p.cells_to_cover)}
    assert [pk.dead_end_door(c) for c in p.cells_to_cover] == [None] * 4
    assert len(p.visits) == 4  # nothing to splice: each cell once, whole


def test_a_room_on_a_ring_is_a_pocket_of_its_cell_and_the_ring_one_block() -> None:
    img = np.zeros((100, 100), np.uint8)
    img[10:70, 10:70] = 255
    img[35:45, 35:45] = 0  # the pillar
    img[80:95, 30:50] = 255  # a room below the ring
    img[70:80, 34:46] = 255  # its door, 1.2 m wide
    img[20, 20] = 100
    p = plan(grid_from_image(img), PlanOptions(outline="square"))  # the square's cells: four round the pillar
    pk = Pockets.of(p.decomposition, p.cells_to_cover, p.start_cell)
    (top,) = [r for r in pk.members if r not in pk.hangs]
    assert top == p.start_cell and len(pk.members[top]) == len(p.cells_to_cover) - 2
    (door,) = [r for r in pk.hangs if pk.hangs[r][0] in pk.members[top]]
    (room,) = pk.children[door]
    assert pk.members[door] == (door,) and pk.members[room] == (room,)
    seq = [v.cell for v in p.visits]
    i = seq.index(door)
    carrier = pk.hangs[door][0]
    assert seq[i - 1] == carrier and seq[i : i + 3] == [door, room, door] and seq[i + 3] == carrier


def test_cut_at_the_nearest_point_of_a_polyline() -> None:
    pts = [(0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (0.0, 2.0)]
    assert cut_at(pts, (1.0, -1.0)) == (0, 1.0, (1.0, 0.0))
    assert cut_at(pts, (5.0, 1.5)) == (1, 5.5, (4.0, 1.5))
    assert cut_at(pts, (3.0, 1.0)) == (0, 3.0, (3.0, 0.0))  # 1 m from three segments: the first
    assert cut_at(pts, (-1.0, 1.0)) == (0, 0.0, (0.0, 0.0))  # as near to both ends: the first
    assert cut_at([(2.0, 2.0)], (0.0, 0.0)) == (0, 0.0, (2.0, 2.0))
    targets = [(1.0, -1.0), (5.0, 1.5), (3.0, 1.0), (-1.0, 1.0)]
    assert cuts_at(pts, targets) == [cut_at(pts, q) for q in targets]  # all at once, the same ties


def test_cuts_at_many_targets_are_cut_at_each() -> None:
    rng = np.random.default_rng(5)
    for n in (2, 5, 80, 200):  # plain floats up to 64 points in cut_at, numpy beyond
        pts = [tuple(p) for p in np.round(rng.uniform(0, 10, (n, 2)), 1).tolist()]
        targets = [tuple(p) for p in np.round(rng.uniform(-1, 11, (30, 2)), 1).tolist()]
        for (i, along, q), (i2, along2, q2) in zip(
            cuts_at(pts, targets), [cut_at(pts, x) for x in targets], strict=True
        ):
            assert i == i2 and along == pytest.approx(along2, abs=1e-9) and q == pytest.approx(q2, abs=1e-12)


def test_pockets_nested_deeper_than_the_recursion_limit() -> None:
    # A chain of 40 rooms, each behind the last: 80 blocks nested in each other (room, door, ...).
    rooms = 40
    img = np.zeros((40, 20 + rooms * 24), np.uint8)
    for k in range(rooms):
        x = 10 + k * 24
        img[10:30, x : x + 20] = 255  # 2 x 2 m
        if k:
            img[15:25, x - 4 : x] = 255  # the door from the room before, 1 m wide
    img[20, 15] = 100
    g = grid_from_image(img)
    depth = len(__import__("inspect").stack())
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(depth + 60)  # fewer frames than the chain is deep
    try:
        p = plan(g)
    finally:
        sys.setrecursionlimit(limit)
    pk = Pockets.of(p.decomposition, p.cells_to_cover, p.start_cell)
    assert len(pk.hangs) == len(p.cells_to_cover) - 1 == 2 * rooms - 2
    seq = [v.cell for v in p.visits]
    # out to the last room, then back through every door and room: each but the last twice
    assert len(seq) == 2 * len(p.cells_to_cover) - 1 and seq == seq[::-1]
    assert p.transit_m == pytest.approx(sum(r.length_m for r in p.transit_routes))


def test_a_wing_is_left_where_it_was_entered_with_its_corridor_swept_on_the_way_out() -> None:
    img = np.zeros((60, 200), np.uint8)
    img[10:40, 5:35] = 255  # the start room, 3 x 3 m
    img[20:30, 35:40] = 255  # its door
    img[5:45, 40:150] = 255  # a corridor, 4 x 11 m
    img[0:50, 150:190] = 255  # a hall at its end
    img[15:35, 150:180] = 0  # with a pillar against the corridor's end: two ways round it
    img[25, 15] = 100
    p = plan(grid_from_image(img))
    pk = Pockets.of(p.decomposition, p.cells_to_cover, p.start_cell)
    (wing,) = [r for r, m in pk.members.items() if len(m) > 1]
    corridor = wing  # the cell at the wing's door
    assert p.decomposition.cells[corridor].area_m2 == pytest.approx(10.2 * 3.2)
    offered = {c: list(range(4)) for c in p.cells_to_cover}
    paths = {c: [p.coverage[c].path(v).points for v in range(4)] for c in p.cells_to_cover}
    visits = spliced_tour(p.roadmap, p.cspace.start_m, pk, paths, offered)
    cells = [v.cell for v in visits]
    # the corridor's 5 lines end at its far end: the hall first, then the corridor back to the door
    stub = pk.hangs[wing][0]  # the start room's door, the wing's way in and out
    i, j = cells.index(stub), len(cells) - 1 - cells[::-1].index(stub)
    inside = cells[i + 1 : j]
    assert inside[-1] == corridor and corridor not in inside[:-1]
    assert set(inside) == set(pk.members[wing])
    assert visits[j - 1].points[-1][0] == pytest.approx(pk.door(wing).a[0])  # back at the corridor's end by the door


def test_a_search_that_stays_in_its_block_finds_what_a_search_of_everything_finds(institute_plan: Plan) -> None:
    # The nearest-entry order of a block searched only through the block's cells (and not the
    # rooms hanging off it, nor the points of their doors) is the order searched through all.
    p = institute_plan
    pockets = Pockets.of(p.decomposition, p.cells_to_cover, p.start_cell)
    blocks = sorted(
        (root for root, cells in pockets.members.items() if len(cells) >= 2), key=lambda r: -len(pockets.members[r])
    )
    assert len(blocks) == 8 and len(pockets.members[blocks[0]]) == 84
    for root in blocks[:4]:
        cells = pockets.members[root]
        cov = p.coverage
        ent = {c: [cov[c].start(v) for v in range(4)] for c in cells}
        ex = {c: [cov[c].end(v) for v in range(4)] for c in cells}
        here = p.cspace.start_m if root == p.start_cell else pockets.door(root).midpoint
        everywhere = greedy_order(p.roadmap, here, ent, ex)
        assert greedy_order(p.roadmap, here, ent, ex, within=set(cells)) == everywhere
        assert greedy_order(p.roadmap, here, ent, ex, within=set(cells), limit=3) == everywhere[:3]


# --------------------------------------------------------------------------- untangling long legs


def _square_roadmap(square: GridMap):  # type: ignore[no-untyped-def]
    return plan(square).roadmap  # one convex cell: every route is the straight line


def test_untangle_swaps_a_stretch_that_was_left_behind(square: GridMap) -> None:
    # Four short paths along y = 2: A at 1.5, B at 4.0, C at 2.5, D at 3.2 (x). In the order A B C D
    # the robot jumps over C and D to B and back (2.3 + 1.3 + 0.5 m); A C D B is 0.8 + 0.5 + 0.6 m.
    rm = _square_roadmap(square)
    paths = {
        0: [((1.5, 2.0), (1.7, 2.0))],
        1: [((4.0, 2.0), (4.2, 2.0))],
        2: [((2.5, 2.0), (2.7, 2.0))],
        3: [((3.2, 2.0), (3.4, 2.0))],
    }
    reverse = {c: [None] for c in paths}
    order = [(0, 0), (1, 0), (2, 0), (3, 0)]
    assert untangle(rm, (1.5, 2.0), order, paths, reverse, 1.0) == [(0, 0), (2, 0), (3, 0), (1, 0)]
    # no leg longer than 3 m: nothing to do
    assert untangle(rm, (1.5, 2.0), order, paths, reverse, 3.0) == order


def test_untangle_drives_a_stretch_backwards(square: GridMap) -> None:
    # A (1.5 -> 1.7), then B (3.5 -> 3.7), then C backwards (2.7 -> 2.5): 1.8 + 1.0 m of legs.
    # Both driven the other way round, A C B: C forwards (2.5 -> 2.7), B backwards (3.7 -> 3.5),
    # 0.8 + 1.0 m. C's and B's reversed paths are their second ones.
    rm = _square_roadmap(square)
    fwd = {0: ((1.5, 2.0), (1.7, 2.0)), 1: ((3.5, 2.0), (3.7, 2.0)), 2: ((2.5, 2.0), (2.7, 2.0))}
    paths = {c: [p, p[::-1]] for c, p in fwd.items()}
    reverse = {c: [1, 0] for c in paths}
    got = untangle(rm, (1.5, 2.0), [(0, 0), (1, 0), (2, 1)], paths, reverse, 1.5)
    assert got == [(0, 0), (2, 0), (1, 1)]
    # a stretch with a cell that has no reversed path stays
    assert (
        untangle(rm, (1.5, 2.0), [(0, 0), (1, 0), (2, 1)], paths, {0: [1, 0], 1: [None, None], 2: [1, 0]}, 1.5) != got
    )


def test_untangle_keeps_the_way_back(square: GridMap) -> None:
    # Entered and left at x = 1.5: A (4.0 -> 4.2) then B (2.2 -> 2.0, towards the door) there and
    # back is 2.5 + 2.0 + 0.5 m; B first, 0.7 + 2.0 + 2.7 m: A B stays.
    rm = _square_roadmap(square)
    paths = {0: [((4.0, 2.0), (4.2, 2.0))], 1: [((2.2, 2.0), (2.0, 2.0))]}
    reverse = {c: [None] for c in paths}
    assert untangle(rm, (1.5, 2.0), [(0, 0), (1, 0)], paths, reverse, 1.0, back=(1.5, 2.0)) == [(0, 0), (1, 0)]
    # with no way back, B first wins: 0.7 + 2.0 against 2.5 + 2.0 m
    assert untangle(rm, (1.5, 2.0), [(0, 0), (1, 0)], paths, reverse, 1.0) == [(1, 0), (0, 0)]


def test_untangled_tour_of_the_bundled_map_has_less_transit(institute_plan: Plan) -> None:
    p = institute_plan
    pk = Pockets.of(p.decomposition, p.cells_to_cover, p.start_cell)
    offered = {c: [v for v in range(p.coverage[c].variants)] for c in p.cells_to_cover}
    paths = {c: [p.coverage[c].points(v) for v in offered[c]] for c in p.cells_to_cover}

    def transit(visits: list) -> float:  # type: ignore[type-arg]
        legs = list(
            zip([p.cspace.start_m] + [v.points[-1] for v in visits[:-1]], [v.points[0] for v in visits], strict=True)
        )
        return sum(r.length_m for r in p.roadmap.routes(legs))

    plain = spliced_tour(p.roadmap, p.cspace.start_m, pk, paths, offered)
    untangled = spliced_tour(p.roadmap, p.cspace.start_m, pk, paths, offered, long_m=2.0)
    assert {v.cell for v in untangled} == {v.cell for v in plain}
    assert transit(untangled) < transit(plain) - 10.0


def test_a_stretch_left_behind_goes_into_the_path_that_passes_it(square: GridMap) -> None:
    # A sweeps east and comes back west; B is by A's end, C by A's far turn. In the order A B C the
    # robot walks back east for C (2.4 m); spliced into A's path where it passes nearest to C's
    # entry, (4.4, 2.0), C costs 1.0 m there and 1.005 m back.
    rm = _square_roadmap(square)
    paths = {
        0: [((1.5, 1.5), (4.5, 1.5), (4.5, 2.0), (1.5, 2.0))],
        1: [((1.5, 3.0), (2.0, 3.0))],
        2: [((4.4, 3.0), (4.5, 3.0))],
    }
    order, inner = splice_left_behind(rm, (1.5, 1.5), [(0, 0), (1, 0), (2, 0)], paths, 2.0)
    assert order == [(0, 0), (1, 0)] and inner == {0: ((4.4, 3.0), [(2, 0)])}
    # with the long legs over 3 m, nothing is left behind
    assert splice_left_behind(rm, (1.5, 1.5), [(0, 0), (1, 0), (2, 0)], paths, 3.0) == ([(0, 0), (1, 0), (2, 0)], {})


def test_a_stretch_may_hold_a_cell_with_a_stretch_of_its_own() -> None:
    # Spliced stretches nest: a cell that took one can itself be left behind and taken (on this
    # generated building, with legs over 1.6 m spliced; the inner stretches were once dropped with
    # their cell). Every cell is still visited, its whole path driven.
    from planners.buildings import generate_building
    from tests.planners.test_pipeline import check_consistent

    p = plan(grid_from_image(generate_building(1950, 560, cups=0, seed=2)))
    pk = Pockets.of(p.decomposition, p.cells_to_cover, p.start_cell)
    offered = {c: [v for v in range(p.coverage[c].variants)] for c in p.cells_to_cover}
    paths = {c: [p.coverage[c].points(v) for v in offered[c]] for c in p.cells_to_cover}
    visits = spliced_tour(p.roadmap, p.cspace.start_m, pk, paths, offered, long_m=0.8)
    pieces: dict[int, list[tuple[tuple[float, float], ...]]] = {}
    for v in visits:
        pieces.setdefault(v.cell, []).append(v.points)
    assert set(pieces) == set(p.cells_to_cover)
    for c, run in pieces.items():
        assert all(a[-1] == b[0] for a, b in itertools.pairwise(run))
        driven = [q for piece in run for q in piece]
        assert set(driven) >= set(paths[c][0]) or any(set(driven) >= set(path) for path in paths[c])
    check_consistent(p)


@settings(max_examples=200)
@given(
    st.lists(st.sampled_from([-np.inf, -1.0, 0.0, 1e-7, 2e-6, 0.5, 0.5, 1.0, 3.0, 3.0]), min_size=0, max_size=40),
    st.integers(1, 5),
    st.booleans(),
)
def test_property_the_best_gains_are_the_start_of_a_stable_sort(gains: list[float], k: int, square: bool) -> None:
    # untangle tries the moves of the three largest gains over 1e-6, equal ones in order: what a
    # stable argsort of all the gains starts with (many ties here), without sorting them all.
    from planners.tour import _best

    g = np.asarray(gains, dtype=np.float64)
    if square and len(g) >= 4:
        g = g[: (len(g) // 2) * 2].reshape(2, -1)
    want = [int(t) for t in np.argsort(-g, axis=None, kind="stable")[:k] if g.ravel()[t] > 1e-6]
    assert _best(g, k) == want
