"""planners.roadmap: routes through the cells, and the nearest of many entries."""

from __future__ import annotations

import itertools
import math
import os
import re

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from planners.cells import decompose
from planners.cspace import build_cspace
from planners.errors import ParameterError, PlannerError, RouteError
from planners.maps import GridMap
from planners.metrics import geodesic_length
from planners.pipeline import Plan, plan
from planners.roadmap import EntrySearch, RoadMap
from tests.planners.random_maps import Case, random_cspace, rectilinear_maps


def roadmap(grid: GridMap) -> RoadMap:
    return RoadMap(decompose(build_cspace(grid).polygon))


class TestRoute:
    def test_same_cell_is_a_straight_line(self, square: GridMap) -> None:
        r = roadmap(square).route((2.0, 2.0), (3.0, 4.0))
        assert r.points == ((2.0, 2.0), (3.0, 4.0))
        assert r.length_m == pytest.approx(math.sqrt(5))
        assert r.cells == (0,)

    def test_to_itself(self, square: GridMap) -> None:
        r = roadmap(square).route((2.0, 2.0), (2.0, 2.0))
        assert r.points == ((2.0, 2.0),)
        assert r.length_m == 0.0

    def test_straight_through_the_door(self, two_rooms: GridMap) -> None:
        r = roadmap(two_rooms).route((2.0, 3.0), (8.0, 3.0))
        assert r.points == ((2.0, 3.0), (8.0, 3.0))
        assert r.length_m == pytest.approx(6.0)
        assert r.cells == (0, 1, 2)

    def test_bends_at_the_door_jambs(self, two_rooms: GridMap) -> None:
        r = roadmap(two_rooms).route((2.0, 2.0), (8.0, 4.0))
        # the passage is y in [2.9, 3.1] from x = 4.6 to 6.4
        np.testing.assert_allclose(r.points, [(2.0, 2.0), (4.6, 2.9), (6.4, 3.1), (8.0, 4.0)], atol=1e-9)
        assert r.length_m == pytest.approx(math.hypot(2.6, 0.9) + math.hypot(1.8, 0.2) + math.hypot(1.6, 0.9))
        assert r.cells == (0, 1, 2)

    def test_into_the_neighbour_straight_across_the_border(self, two_rooms: GridMap) -> None:
        # into the passage (cell 1) through its door: the line, no search (and no point on the door)
        r = roadmap(two_rooms).route((2.0, 3.0), (5.0, 3.02))
        assert (r.points, r.cells) == (((2.0, 3.0), (5.0, 3.02)), (0, 1))
        assert r.length_m == pytest.approx(math.hypot(3.0, 0.02))
        # the line would pass below the door (y = 2.87 at its jamb, x = 4.6): around the jamb
        r = roadmap(two_rooms).route((2.0, 2.0), (5.0, 3.0))
        np.testing.assert_allclose(r.points, [(2.0, 2.0), (4.6, 2.9), (5.0, 3.0)], atol=1e-9)
        assert r.cells == (0, 1)

    def test_backwards_is_the_same_length(self, two_rooms: GridMap) -> None:
        rm = roadmap(two_rooms)
        assert rm.route((8.0, 4.0), (2.0, 2.0)).length_m == pytest.approx(rm.route((2.0, 2.0), (8.0, 4.0)).length_m)

    def test_around_the_corner_of_the_l(self, l_shape: GridMap) -> None:
        r = roadmap(l_shape).route((2.0, 6.0), (6.0, 2.0))
        np.testing.assert_allclose(r.points, [(2.0, 6.0), (2.6, 2.6), (6.0, 2.0)], atol=1e-9)
        assert r.length_m == pytest.approx(2 * math.hypot(0.6, 3.4))

    def test_around_the_pillar(self, pillar: GridMap) -> None:
        r = roadmap(pillar).route((2.0, 4.0), (6.0, 4.0))
        # the pillar's cspace hole is [3.1, 4.9]^2: over or under it, both the same length
        assert r.length_m == pytest.approx(2 * math.hypot(1.1, 0.9) + 1.8)
        assert len(r.points) == 4
        assert r.points[1][1] == pytest.approx(r.points[2][1])
        assert r.points[1][1] in (pytest.approx(3.1), pytest.approx(4.9))

    def test_start_outside(self, two_rooms: GridMap) -> None:
        with pytest.raises(
            RouteError, match=re.escape("route start (0.500, 0.500) m is outside the reachable configuration space")
        ) as exc:
            roadmap(two_rooms).route((0.5, 0.5), (2.0, 2.0))
        assert exc.value.value == (0.5, 0.5)
        assert isinstance(exc.value, PlannerError)

    def test_goal_outside(self, two_rooms: GridMap) -> None:
        # (5.5, 4.0) is in the wall between the rooms
        with pytest.raises(
            RouteError, match=re.escape("route goal (5.500, 4.000) m is outside the reachable configuration space")
        ):
            roadmap(two_rooms).route((2.0, 2.0), (5.5, 4.0))


class TestLocate:
    def test_cells(self, two_rooms: GridMap) -> None:
        rm = roadmap(two_rooms)
        assert [rm.locate(p) for p in [(2.0, 2.0), (5.5, 3.0), (8.0, 4.0)]] == [0, 1, 2]

    def test_outside(self, two_rooms: GridMap) -> None:
        with pytest.raises(
            RouteError, match=re.escape("point (5.500, 4.000) m is outside the reachable configuration space")
        ):
            roadmap(two_rooms).locate((5.5, 4.0))


# --------------------------------------------------------------------------- properties


@settings(max_examples=40)
@given(rectilinear_maps(), st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1)), min_size=2, max_size=6))
def test_property_routes_stay_inside_and_are_short(case: Case, fractions: list[tuple[float, float]]) -> None:
    cs = random_cspace(case)
    poly = cs.polygon
    rm = RoadMap(decompose(poly))
    x0, y0, x1, y1 = poly.bounds
    points = [(x0 + fx * (x1 - x0), y0 + fy * (y1 - y0)) for fx, fy in fractions]
    points = [p for p in points if poly.contains(Point(p))]
    assume(len(points) >= 2)
    inside = poly.buffer(1e-6)
    for a, b in itertools.pairwise(points):
        r = rm.route(a, b)
        assert r.points[0] == pytest.approx(a) and r.points[-1] == pytest.approx(b)
        line = LineString(r.points) if len(r.points) > 1 else Point(r.points[0])
        assert inside.covers(line), (a, b, r.points)
        assert r.length_m == pytest.approx(line.length)
        best = geodesic_length(poly, a, b)
        assert best - 1e-6 <= r.length_m <= best + max(0.05 * best, 0.5), (a, b, r.length_m, best)


# --------------------------------------------------------------------------- shortcuts that must not change the answer


def test_nearest_entry_towards_the_box_of_few_cells_is_the_plain_search(institute_plan: Plan) -> None:
    # With few cells left, the search heads for the box around their entries (A*); the nearest
    # entry, its variant and its cost are the ones a search in all directions finds.
    p = institute_plan
    rm = p.roadmap
    entries = {c: [p.coverage[c].start(v) for v in range(4)] for c in p.cells_to_cover}
    rng = np.random.default_rng(5)
    cells = np.asarray(p.cells_to_cover)
    checked = 0
    for _ in range(60):
        todo = set(rng.choice(cells, size=int(rng.integers(1, 20)), replace=False).tolist())
        here_cell = int(rng.choice(cells))
        here = p.decomposition.cells[here_cell].centroid
        got = []
        for box_cells in (32, 0):
            rm.box_cells = box_cells
            try:
                got.append(rm.nearest_entry(here, [here_cell], todo, entries))
            finally:
                rm.box_cells = 32
        assert got[0][:2] == got[1][:2] and got[0][2] == pytest.approx(got[1][2], abs=1e-9)
        checked += 1
    assert checked == 60


def test_a_searched_route_is_remembered(pillar: GridMap) -> None:
    # A tour asks for some legs more than once (a wing's candidate orders, then the tour): a route
    # that needed a search is kept, and the same object comes back.
    rm = roadmap(pillar)
    a, b = (2.0, 4.0), (6.0, 4.0)  # either side of the pillar
    first = rm.route(a, b)
    assert len(first.cells) > 2 and rm.route(a, b) is first


def test_a_hubs_tree_holds_the_searched_cost_of_every_point(institute_plan: Plan) -> None:
    # The pipeline makes the stations hubs; each hub's tree is one Dijkstra from it. Its cost of a
    # road-map point is what an A* from the hub to that point finds.
    rm = institute_plan.roadmap.routing  # the convex cells' road map, which the routes are searched on
    assert rm.hubs == {(float(x), float(y)) for x, y in institute_plan.grid.stations_m} and len(rm.hubs) == 2
    rng = np.random.default_rng(3)
    for hub in sorted(rm.hubs):
        g, parent = rm._tree(hub)
        reached = [k for k, cost in enumerate(g) if cost < math.inf]
        assert len(g) == len(parent) == len(rm._x) and len(reached) > 1000
        assert all(parent[k] >= -1 for k in reached) and all(
            parent[k] == -2 for k, cost in enumerate(g) if cost == math.inf
        )
        for k in rng.choice(reached, size=40, replace=False).tolist():
            xy = (rm._x[k], rm._y[k])
            best, last, _ = rm._search(hub, rm.cells_at(hub), lambda j, k=k: 0.0 if j == k else None, xy)
            assert best == pytest.approx(g[k], abs=1e-9) and last >= 0


def test_routes_to_and_from_a_hub(institute_plan: Plan) -> None:
    # Looked up in the hub's tree: from the point to the hub and back the same way, inside the
    # configuration space, and in all as short as the searched routes (a few centimetres shorter
    # where the search's equal-cost channels pull tighter one way than the other).
    p = institute_plan
    rm = p.roadmap.routing
    free = p.cspace.polygon.buffer(1e-6)
    rng = np.random.default_rng(8)
    cells = rm.decomposition.cells
    total_tree = total_searched = 0.0
    far = 0
    for hub in sorted(rm.hubs):
        for c in rng.choice(len(cells), size=40, replace=False).tolist():
            q = (float(cells[c].centroid[0]), float(cells[c].centroid[1]))
            there, back = rm.route(q, hub), rm.route(hub, q)
            assert there.points[0] == q and there.points[-1] == hub
            assert back.cells == there.cells[::-1] and back.length_m == pytest.approx(there.length_m, abs=1e-9)
            assert back.points[0] == hub and back.points[-1] == q
            assert free.covers(LineString(there.points))
            for a, b in itertools.pairwise(there.cells):
                assert b in {nb for nb, _ in rm.decomposition.neighbours(a)}
            searched = rm._search_route(q, hub, rm.cells_at(q), rm.cells_at(hub))
            total_tree += there.length_m
            total_searched += searched.length_m
            far += len(there.cells) > 2
    assert far > 60 and total_tree <= total_searched + 1e-9


def test_a_hub_outside_the_cells_has_no_tree_and_its_routes_fail(pillar: GridMap) -> None:
    rm = roadmap(pillar)
    inside, outside = (2.0, 4.0), (-50.0, -50.0)
    rm.hubs = frozenset({inside, outside})
    rm.search_hubs()  # no error: the hub outside is skipped
    assert set(rm._trees) == {inside}
    with pytest.raises(RouteError, match=r"route goal \(-50.000, -50.000\) m is outside"):
        rm.route((6.0, 4.0), outside)


def test_routes_to_a_hub_from_points_on_soft_edges_and_path_ends(institute_plan: Plan) -> None:
    # A point on a soft edge, or one whose best tree point is reached back through its own cell
    # (a corner two soft edges share), must still leave its cells once: every step of the route
    # is into a neighbour, and no route is longer than the searched one by more than a tie's few
    # centimetres (a broken channel was up to 23 m longer).
    p = institute_plan
    rm = p.roadmap.routing
    cells = rm.decomposition
    nb = {c: {n for n, _ in cells.neighbours(c)} for c in range(len(cells.cells))}
    pts = [(float(rm._x[k]), float(rm._y[k])) for k in range(0, len(rm._x), 9)]
    pts += [tuple(map(float, p.coverage[c].start(v))) for c in p.cells_to_cover[::6] for v in range(2)]
    checked = 0
    for hub in sorted(rm.hubs):
        for q in pts:
            there, back = rm.route(q, hub), rm.route(hub, q)
            for r in (there, back):
                assert all(b in nb[a] for a, b in itertools.pairwise(r.cells)), (q, hub, r.cells)
            if len(there.cells) > 2:
                searched = rm._search_route(q, hub, rm.cells_at(q), rm.cells_at(hub))
                assert there.length_m <= searched.length_m + 0.1
                assert back.length_m == pytest.approx(there.length_m, abs=1e-9)
                checked += 1
    assert checked > 300


# --------------------------------------------------------------------------- the C parts against the Python ones


@pytest.mark.c_parts
def test_the_c_parts_are_built_here() -> None:
    # setup.py builds them on install (optional, so an install without a C compiler still works,
    # slower); on the machines this project runs on they must be there, else the plan is 1.5 x slower.
    from planners import _native

    assert _native.BUILT, "planners/_coverage.c and _cells.c were not compiled: pip install -e . with a C compiler"
    assert _native.ENABLED == (not os.environ.get("CUPPE_PURE_PYTHON"))


@pytest.mark.c_parts
def test_the_c_parts_plan_what_the_python_ones_plan(two_rooms: GridMap, monkeypatch: pytest.MonkeyPatch) -> None:
    import cuppe_maps
    from planners import _native
    from planners.maps import load_map

    for grid in (two_rooms, load_map(cuppe_maps.bundled())):
        plans = []
        for native in (True, False):
            monkeypatch.setattr(_native, "ENABLED", native)  # the rectangles' coverage and the cuts
            plans.append(plan(grid))
        a, b = plans
        assert a.visits == b.visits and a.transit_routes == b.transit_routes and a.transit_m == b.transit_m
        for c in a.cells_to_cover:
            ca, cb = a.coverage[c], b.coverage[c]
            assert [(ca.points(v), ca.length_m(v)) for v in range(ca.variants)] == [
                (cb.points(v), cb.length_m(v)) for v in range(cb.variants)
            ]
        assert a.coverage_length_m == b.coverage_length_m and a.stats(dfs=False) == b.stats(dfs=False)


def test_nearest_entry_and_an_entry_search_refuse_cells_without_entries_or_ids(two_rooms: GridMap) -> None:
    rm = roadmap(two_rooms)
    with pytest.raises(ParameterError, match="todo") as e:
        rm.nearest_entry((2.0, 2.0), [0], {0, 1}, {0: [(2.0, 2.0)]})
    assert e.value.value == 1
    with pytest.raises(ParameterError, match="entries") as e:
        EntrySearch(rm, {0.0: [(2.0, 2.0)]})  # type: ignore[dict-item]
    assert e.value.value == 0.0
