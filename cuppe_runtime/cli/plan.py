"""``cuppe plan``: the offline plan of a map, its statistics, JSON and a picture."""

from __future__ import annotations

import argparse
import gc
import sys
import time
from typing import Any

from cuppe_runtime.cli._args import (
    OUTLINE_HELP,
    OUTLINES,
    TURN_COST_HELP,
    check_output,
    map_path,
    nonneg_float,
    point,
    positive_float,
)
from planners.pipeline import TASKS

EXIT_AT_ONCE = True
"""Leave without tearing down the plan (see :func:`cuppe_runtime.cli.script`)."""
SUMMARY = "plan a map offline: cells, routes, coverage, order"
DESCRIPTION = """\
Plan the whole coverage of a building map offline: the configuration space of the robot, its
convex cells with hard and soft edges, the road map, a boustrophedon path per cell and the order
the cells are visited in. Prints the statistics and the time of every stage; with
--compare-dfs also the transit of the seed's depth-first order, for comparison. Coordinates in
the outputs are world metres: x right, y up, origin at the image's lower-left corner (plus the
YAML origin)."""
EPILOG = """\
examples:
  cuppe plan                                   the bundled institute map
  cuppe plan maps/institute.yaml --png plan.png --json plan.json
  cuppe plan building.pgm --task cups --start 12.5,40
  cuppe plan building.pgm --compare-dfs        also route the seed's DFS order
  cuppe plan building.pgm --robot-radius 0.3 --spacing 0.5
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "map",
        nargs="?",
        default="institute",
        type=map_path,
        metavar="MAP",
        help="a map: .yaml (ROS map_server sidecar) or .pgm (the assignment's format, 10 px/m), "
        "or a bundled map's name",
    )
    p.add_argument("--robot-radius", type=positive_float, default=0.4, metavar="M", help="robot radius, metres (> 0)")
    p.add_argument(
        "--task",
        choices=TASKS,
        default="sweep",
        help="sweep: lines 2 x robot radius apart (the floor is swept); cups: 2 x sight radius apart (cups only)",
    )
    p.add_argument(
        "--spacing",
        type=positive_float,
        default=None,
        metavar="M",
        help="distance between sweep lines, metres (> 0); default: from --task",
    )
    p.add_argument("--sight", type=positive_float, default=2.0, metavar="M", help="sight radius for cups, metres (> 0)")
    p.add_argument(
        "--pickup", type=positive_float, default=1.0, metavar="M", help="pickup radius for cups, metres (> 0)"
    )
    p.add_argument(
        "--start",
        type=point,
        default=None,
        metavar="X,Y",
        help="start point, world metres; default: the map's start, else its first station",
    )
    p.add_argument("--turn-cost", type=nonneg_float, default=0.5, metavar="M", help=TURN_COST_HELP)
    p.add_argument("--outline", choices=OUTLINES, default="auto", help=OUTLINE_HELP)
    p.add_argument(
        "--compare-dfs",
        action="store_true",
        help="also route the seed's depth-first visiting order and print its transit beside the default "
        "order's (on a large building about 20 %% more time; "
        "the JSON's transit_dfs_m is null without it)",
    )
    p.add_argument("--json", default=None, metavar="PLAN.json", help="write the plan as JSON")
    p.add_argument("--png", default=None, metavar="PLAN.png", help="draw the plan as a PNG")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr (shown only on a terminal anyway)")


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.plan_io import plan_to_dict, write_json
    from planners.maps import load_map
    from planners.metrics import UNREACHABLE_WARN, floor_report
    from planners.pipeline import PlanOptions, plan

    check_output(args.json, args.force)
    check_output(args.png, args.force)
    options = PlanOptions(
        robot_radius_m=args.robot_radius,
        task=args.task,
        spacing_m=args.spacing,
        start_m=args.start,
        sight_m=args.sight,
        pickup_m=args.pickup,
        turn_cost_m=args.turn_cost,
        outline=args.outline,
    )
    # Progress only where a person watches: on a terminal, so that scripts and logs see only the
    # result on stdout and, on failure, the one error line on stderr.
    show = not args.quiet and sys.stderr.isatty()

    def progress(stage: str) -> None:
        if show:
            print(f"  {stage} ...", file=sys.stderr, flush=True)

    progress("load")
    t0 = time.perf_counter()
    grid = load_map(args.map)
    load_s = time.perf_counter() - t0
    result = plan(grid, options, on_stage=progress)
    # The plan's objects live until the process ends: the collector need not look at them again
    # (its next full pass would walk them all).
    gc.freeze()
    floor = floor_report(result.cspace)
    doc = plan_to_dict(result, load_s=load_s, geometry=bool(args.json), dfs=args.compare_dfs, floor=floor)
    _print_stats(doc)
    if floor.unreachable_share > UNREACHABLE_WARN:
        print(
            f"cuppe plan: warning: {floor.unreachable_share:.1%} of the free floor of {grid.source} "
            f"is out of the robot's reach ({floor.free_m2 - floor.coverable_m2:.1f} of {floor.free_m2:.1f} m2)",
            file=sys.stderr,
        )
    if args.json:
        write_json(args.json, doc)
        print(f"wrote {args.json}")
    if args.png:
        from cuppe_runtime.render import render_plan, write_png

        write_png(args.png, render_plan(result))
        print(f"wrote {args.png}")
    return 0


def _floor_lines(floor: dict[str, Any] | None) -> list[str]:
    if floor is None:
        return []
    lines = [
        f"floor          {floor['free_m2']:.1f} m2 free, {floor['coverable_m2']:.1f} m2 within the robot's reach "
        f"({floor['unreachable_share']:.1%} unreachable), {floor['plan_coverable_m2']:.1f} m2 for the plan"
    ]
    for p in floor["narrow_passages"]:
        lines.append(
            f"  narrow passage at ({p['at'][0]:.2f}, {p['at'][1]:.2f}) m, {p['clear_width_m']:.2f} m clear: "
            f"{p['floor_behind_m2']:.1f} m2 of floor behind it"
        )
    return lines


def _print_stats(doc: dict[str, Any]) -> None:
    st = doc["stats"]
    m = doc["map"]
    lines = [
        f"map            {m['source']}  ({m['width_px']} x {m['height_px']} px, "
        f"{m['size_m'][0]:g} x {m['size_m'][1]:g} m)",
        f"robot          radius {doc['robot']['radius_m']:g} m, task {doc['robot']['task']}, "
        f"spacing {st['spacing_m']:g} m",
        f"start          ({doc['start'][0]:.2f}, {doc['start'][1]:.2f}) m",
        f"space          the {st['outline']} around the robot's disc",
        f"cells          {st['cells']} cells, sweep regions of {st['convex_cells']} convex cells "
        f"({st['reflex_vertices']} reflex vertices), {st['soft_edges']} soft and {st['hard_edges']} hard edges",
        f"reachable      {st['cspace_area_m2']:.1f} m2 of configuration space; "
        f"{st['unreachable_regions']} unreachable regions ({st['unreachable_area_m2']:.1f} m2)",
        f"coverage       {st['coverage_length_m']:.1f} m of sweep paths, {st['coverage_turns']} turns; "
        f"{st['closed_paths']} dead ends by a loop from their door, "
        f"{st['lines_shared']} lines left to the neighbour across a soft edge; "
        f"{st['fills']} detours into gaps of the sweep ({st['fill_m']:.1f} m)"
        + ("" if st["swept"] is None else f"; {100 * st['swept']:.2f} % of the floor within the robot's reach swept"),
        f"transit        {st['transit_m']:.1f} m in the default order ({st['order']})"
        + (
            ""
            if st["transit_dfs_m"] is None
            else f", {st['transit_dfs_m']:.1f} m in the seed's DFS order ({st['transit_ratio']:.3f} x)"
        ),
        f"cups           {st['cups_total']} on the map: {st['cups_reachable']} reachable, "
        f"{st['cups_unreachable']} unreachable",
        *_floor_lines(doc.get("floor")),
        "time per stage "
        + ", ".join(f"{k} {v:.3f} s" for k, v in st["stage_s"].items())
        + f"  (total {sum(st['stage_s'].values()):.3f} s)",
    ]
    print("\n".join(lines))
