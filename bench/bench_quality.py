"""Quality of the plan on the bundled map and generated buildings (deterministic: one run each).

Per map: the coverage ratio of the planned path (coverage paths and transits in the default order,
judged as the mission judges it: swept floor over coverable floor on the pixel grid); the sweep
path against its lower bound (coverable area / spacing: the length of lines that would cover the
floor with no overlap and no turns); (coverage + transit) against the same bound; the transit of
the default order against the seed's DFS order; the number of turns of the coverage paths; and a
floor under the total that no visiting order of these coverage paths can beat: every cell's
shortest path, where a cell with a single soft edge (a room behind its door, entered and left
through it) pays also the way from that edge to its path's start and from its end back (its
closed path, which starts and ends at the door, pays nothing).

With --geodesic, also the transit routes of the default order against the true shortest path
through the configuration space (planners.roadmap.Geodesics: a visibility graph of its reflex
vertices) on the bundled map; the road map's routes are pulled straight through their portals
(funnel algorithm) but are shortest only within their channel of cells. Building that graph and
answering the 650 queries takes several minutes, hence an option.

    .venv/bin/python bench/bench_quality.py [--geodesic] [--turn-cost M,...] [--corpus DIR] [--rotate DEG,...]
                                            [--out bench/results/quality.json]

--corpus plans every ROS map_server YAML of a folder too (default: ../shared/real-maps beside the
project, when it is there: real floor plans as they are scanned); --rotate the bundled building
turned by these angles (``cuppe make-map --rotate``; default 7,30,45). Each row also gives the
plan's time in this process (the median of --repeat runs, default 1).

--turn-cost plans the bundled map also with these turn costs (PlanOptions.turn_cost_m) and prints
what each gives: the sweep directions trade path length against turns and coverage.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import tempfile
import time

import shapely

import cuppe_maps
from planners.buildings import rotate_building
from planners.errors import PlannerError
from planners.maps import load_map, read_pgm, write_pgm
from planners.metrics import CoverageJudge, Geodesics
from planners.pipeline import Plan, PlanOptions, plan

from _common import maps_to_bench, write_results

SIZES = [(1300, 375, 100), (2600, 750, 200), (5200, 1500, 400)]


def floor_m(p: Plan) -> float:
    """Sum over cells of the shortest of its paths, for a dead end (one soft edge) with the way
    from that edge to the path's start and from its end back."""
    total = 0.0
    for c in p.cells_to_cover:
        edges = p.decomposition.neighbours(c)
        cov = p.coverage[c]
        if len(edges) != 1 or c == p.start_cell:
            total += min(cov.length_m(v) for v in range(cov.variants))
            continue
        door = shapely.LineString([edges[0][1].a, edges[0][1].b])
        total += min(
            cov.length_m(v) + door.distance(shapely.Point(cov.start(v))) + door.distance(shapely.Point(cov.end(v)))
            for v in range(cov.variants)
        )
    return total


def against_geodesic(p: Plan) -> dict[str, object]:
    """Every transit route of the default order against the geodesic between its ends."""
    t0 = time.perf_counter()
    g = Geodesics(p.cspace.polygon)
    built = time.perf_counter() - t0
    pairs = [(r.length_m, g.length(r.points[0], r.points[-1])) for r in p.transit_routes if r.length_m > 1e-6]
    ratio = sorted(a / b for a, b in pairs)
    return {
        "reflex_vertices": len(g.nodes),
        "routes": len(pairs),
        "route_m": round(sum(a for a, _ in pairs), 2),
        "geodesic_m": round(sum(b for _, b in pairs), 2),
        "total_ratio": round(sum(a for a, _ in pairs) / sum(b for _, b in pairs), 5),
        "median_ratio": round(ratio[len(ratio) // 2], 5),
        "max_ratio": round(ratio[-1], 5),
        "over_1_percent": sum(r > 1.01 for r in ratio),
        "build_s": round(built, 1),
        "query_s": round(time.perf_counter() - t0 - built, 1),
    }


def quality(path: str, turn_cost_m: float = PlanOptions().turn_cost_m, repeat: int = 1) -> dict[str, object]:
    grid = load_map(path)
    times = []
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        p = plan(grid, PlanOptions(turn_cost_m=turn_cost_m))
        times.append(time.perf_counter() - t0)
    plan_s = sorted(times)[len(times) // 2]
    judge = CoverageJudge(p.cspace)
    pts: list[tuple[float, float]] = []
    for visit, route in zip(p.visits, p.transit_routes, strict=True):
        pts.extend(route.points)
        pts.extend(visit.points)
    ratio = judge.ratio(pts)
    res = grid.resolution_m_per_px
    bound = judge.total * res * res / p.options.spacing
    floor = floor_m(p)
    return {
        "map": os.path.basename(path),
        "turn_cost_m": turn_cost_m,
        "cells": len(p.decomposition.cells),
        "coverage_ratio": round(ratio, 5),
        "coverage_m": round(p.coverage_length_m, 1),
        "transit_m": round(p.transit_m, 1),
        "transit_dfs_m": round(p.transit_dfs_m, 1),
        "lower_bound_m": round(bound, 1),
        "sweep_over_bound": round(p.coverage_length_m / bound, 3),
        "total_over_bound": round((p.coverage_length_m + p.fill_m + p.transit_m) / bound, 3),
        "fill_m": round(p.fill_m, 1),
        "transit_over_dfs": round(p.transit_m / p.transit_dfs_m, 3) if p.transit_dfs_m > 0 else 1.0,
        "turns": sum(p.coverage[c].lines_of(v) - 1 for c, v in p.order),
        "closed_paths": sum(v >= 4 for _, v in p.order),
        "floor_m": round(floor, 1),
        "floor_over_bound": round(floor / bound, 3),
        "order": p.order_name,
        "plan_s": round(plan_s, 3),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="bench/results/quality.json")
    ap.add_argument(
        "--geodesic", action="store_true", help="also compare the bundled map's routes with the geodesic (minutes)"
    )
    ap.add_argument(
        "--turn-cost",
        default="",
        metavar="M,...",
        help="also plan the bundled map with these turn costs (metres, >= 0)",
    )
    default_corpus = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "real-maps")
    ap.add_argument(
        "--corpus",
        default=default_corpus if os.path.isdir(default_corpus) else "",
        metavar="DIR",
        help="also plan every .yaml map of this folder (default: ../shared/real-maps when present; '' for none)",
    )
    ap.add_argument(
        "--rotate",
        default="7,30,45",
        metavar="DEG,...",
        help="also plan the bundled building turned by these angles ('' for none)",
    )
    ap.add_argument("--repeat", type=int, default=1, metavar="N", help="plan each map N times, the time is the median")
    args = ap.parse_args()
    try:
        costs = [float(x) for x in args.turn_cost.split(",") if x.strip()]
        for x in costs:
            PlanOptions(turn_cost_m=x)
    except (ValueError, PlannerError) as exc:
        ap.error(f"argument --turn-cost: {exc}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for m in maps_to_bench(tmp, SIZES):
            print(f"  {os.path.basename(m)} ...", file=sys.stderr, flush=True)
            rows.append(quality(m))
        bundled = str(cuppe_maps.bundled())
        for deg in [float(x) for x in args.rotate.split(",") if x.strip()]:
            turned = os.path.join(tmp, f"institute-rot{deg:g}.pgm")
            write_pgm(turned, rotate_building(read_pgm(bundled.replace(".yaml", ".pgm")), deg))
            print(f"  {os.path.basename(turned)} ...", file=sys.stderr, flush=True)
            rows.append(quality(turned, repeat=args.repeat))
        if args.corpus:
            for m in sorted(glob.glob(os.path.join(args.corpus, "*.yaml"))):
                print(f"  {os.path.basename(m)} ...", file=sys.stderr, flush=True)
                rows.append(quality(m, repeat=args.repeat))
        for x in costs:
            print(f"  {os.path.basename(bundled)}, turn cost {x:g} m ...", file=sys.stderr, flush=True)
            rows.append(quality(bundled, x))
    cols = [
        "turn_cost_m",
        "cells",
        "coverage_ratio",
        "sweep_over_bound",
        "total_over_bound",
        "floor_over_bound",
        "transit_over_dfs",
        "turns",
        "closed_paths",
        "plan_s",
    ]
    print(f"{'map':28s} " + " ".join(f"{c:>16s}" for c in cols))
    for r in rows:
        print(f"{r['map']:28s} " + " ".join(f"{r[c]!s:>16s}" for c in cols))
    extra: dict[str, object] = {}
    if args.geodesic:
        print("  routes against the geodesic (bundled map) ...", file=sys.stderr, flush=True)
        g = against_geodesic(plan(load_map(str(cuppe_maps.bundled()))))
        print("routes against the geodesic, bundled map: " + ", ".join(f"{k} {v}" for k, v in g.items()))
        extra["geodesic"] = g
    write_results(args.out, {"results": rows, **extra})
    return 0


if __name__ == "__main__":
    sys.exit(main())
