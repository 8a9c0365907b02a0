"""Plans of a few real floor plans (ROS map_server YAML, 0.05 m/px, scanned walls), from
../shared/real-maps beside the project; skipped where that folder is absent. The whole missions on
the corpus, judged, are in bench/ (bench_quality.py) and docs/performance.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString

from planners.maps import load_map
from planners.metrics import CoverageJudge, floor_report
from planners.pipeline import plan
from planners.raster import wall_distance_px

CORPUS = Path(__file__).resolve().parents[3] / "shared" / "real-maps"
MAPS = ["office_f", "office_d", "lab_b_scan"]

pytestmark = pytest.mark.skipif(not CORPUS.is_dir(), reason=f"no real floor plans at {CORPUS}")


@pytest.fixture(scope="module", params=MAPS)
def real_plan(request: pytest.FixtureRequest):  # type: ignore[no-untyped-def]
    return plan(load_map(str(CORPUS / f"{request.param}.yaml")))


def test_the_plan_keeps_off_the_walls(real_plan) -> None:  # type: ignore[no-untyped-def]
    """No point of the plan's space is read by the judge as nearer to a wall than the robot
    radius minus a pixel, and every path and route of the tour stays inside that space."""
    p = real_plan
    g = p.grid
    d2 = np.rint(wall_distance_px(g.free).astype(np.float64) ** 2)
    r_px = p.options.robot_radius_m / g.resolution_m_per_px
    rows, cols = np.nonzero(d2 < (r_px - 1) ** 2)
    xy = g.pixel_to_world(cols, rows)
    h = g.resolution_m_per_px / 2
    boxes = shapely.box(xy[:, 0] - h, xy[:, 1] - h, xy[:, 0] + h, xy[:, 1] + h)
    hit = shapely.STRtree(boxes).query(p.cspace.polygon, predicate="intersects")
    assert shapely.area(shapely.intersection(boxes[hit], p.cspace.polygon)).sum() < 1e-9
    space = p.cspace.polygon.buffer(1e-6)
    for v, r in zip(p.visits, p.transit_routes, strict=True):
        for line in (v.points, r.points):
            if len(line) > 1:
                assert space.contains(LineString(line))


def test_every_station_and_the_doors_wider_than_the_robot(real_plan) -> None:  # type: ignore[no-untyped-def]
    """Every station reachable; the floor out of reach is the unreachable share of the report,
    and every passage it names is no wider than the robot."""
    p = real_plan
    assert all(p.cspace.stations_reachable)
    rep = floor_report(p.cspace)
    assert rep.coverable_m2 <= rep.free_m2
    assert rep.plan_coverable_m2 <= rep.coverable_m2 + 1e-9
    assert all(q.clear_width_m <= 2 * p.options.robot_radius_m + 1e-9 and q.floor_m2 >= 1.0 for q in rep.passages)


def test_the_planned_path_sweeps_nearly_all_of_the_floor(real_plan) -> None:  # type: ignore[no-untyped-def]
    """The planned path alone (without the mission's detours), judged by the definitions: what it
    reaches today on these three (99.20-99.65 %), within half a point."""
    p = real_plan
    pts: list[tuple[float, float]] = []
    for v, r in zip(p.visits, p.transit_routes, strict=True):
        pts.extend(r.points)
        pts.extend(v.points)
    assert CoverageJudge(p.cspace).ratio(pts) >= 0.987


def test_a_square_plan_that_needs_many_detours_meets_the_octagons() -> None:
    """office_h's square plan reaches the detours' target only with more than a twenty-fifth of
    its tour in detours; the octagon's plan gets there too, on a shorter tour, and is kept."""
    from planners.fill import FILL_TARGET
    from planners.pipeline import SQUARE_FILL_SHARE, PlanOptions

    grid = load_map(str(CORPUS / "office_h.yaml"))
    square = plan(grid, PlanOptions(outline="square"))
    assert square.swept is not None and square.swept >= FILL_TARGET - 1e-12
    assert square.fill_m > SQUARE_FILL_SHARE * square.tour_m
    best = plan(grid)
    assert best.cspace.erosion == "octagon"
    assert best.swept is not None and best.swept >= FILL_TARGET - 1e-12
    assert best.tour_m < square.tour_m
