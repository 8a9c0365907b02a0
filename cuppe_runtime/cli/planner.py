"""``cuppe planner``: the planner worker (routes and the plan, as zenoh queryables)."""

from __future__ import annotations

import argparse

from cuppe_runtime.cli._args import (
    add_mission_start_argument,
    add_plan_arguments,
    add_quiet_argument,
    add_zenoh_arguments,
    plan_options,
    print_ready,
    zenoh_options,
)

SUMMARY = "worker: plans the map, answers cuppe/_/planner/route and /plan, publishes cuppe/_/map/*"
EXIT_AT_ONCE = True
"""Its session is closed when main returns; the process then leaves without tearing down its objects."""
DESCRIPTION = """\
Load and plan a map, then answer route queries (cuppe/_/planner/route), plan queries
(cuppe/_/planner/plan) and map queries (cuppe/_/planner/map: the map's files, for recorders) until
SIGINT or SIGTERM. Publishes the map for Foxglove once, cached for late joiners: cuppe/_/map/grid
(foxglove.Grid) and cuppe/_/map/scene (foxglove.SceneUpdate: cells, soft edges, road map, stations);
both keys also answer a plain zenoh get with that sample (zenoh get -s cuppe/_/map/grid). The plan
carries the SHA-256 of the map's files and the options, which cuppe stepper checks."""
EPILOG = """\
examples:
  cuppe planner --map institute
  cuppe planner --map building.yaml --connect tcp/10.0.0.5:7447
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_plan_arguments(p)
    add_mission_start_argument(p)
    add_quiet_argument(p)
    add_zenoh_arguments(p)


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.bus import open_bus
    from cuppe_runtime.workers import PlannerConfig, planner_main, stop_on_signals
    from planners.maps import load_map

    load_map(args.map)  # a bad map is the user's error: say so before connecting
    stop = stop_on_signals()
    options = zenoh_options(args)
    with open_bus(options, "planner") as bus:
        return planner_main(
            PlannerConfig(args.map, plan_options(args), start_ns=args.mission_start),
            bus,
            stop,
            ready=print_ready(args, options),
        )
