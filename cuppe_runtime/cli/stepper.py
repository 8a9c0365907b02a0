"""``cuppe stepper``: runs one mission against the planner and scanner workers."""

from __future__ import annotations

import argparse

from cuppe_runtime.cli._args import add_mission_arguments, add_mission_start_argument, add_plan_arguments, add_zenoh_arguments, mission_options, plan_options, zenoh_options

SUMMARY = "worker: runs the mission, publishes poses, states, cups"
EXIT_AT_ONCE = True
"""Its session is closed when main returns; the process then leaves without tearing down its objects."""
DESCRIPTION = """\
Ask the planner for the plan, run the mission in simulated time with routes and cup scans as zenoh
queries, and publish cuppe/<robot>/pose, /tf, /scene, /state, /cups, /log, cuppe/map/cups and,
at the end, /summary. Exits 0 when the mission is complete, 1 when stopped by SIGINT or SIGTERM."""
EPILOG = """\
examples:
  cuppe stepper --map institute --robot r1
  cuppe stepper --map institute --realtime 60       a minute of mission per second
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_plan_arguments(p)
    add_mission_arguments(p)
    add_mission_start_argument(p)
    add_zenoh_arguments(p)


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.bus import open_bus
    from cuppe_runtime.workers import StepperConfig, stepper_main, stop_on_signals
    from planners.maps import load_map

    load_map(args.map)  # a bad map is the user's error: say so before connecting
    stop = stop_on_signals()
    config = StepperConfig(args.map, robot=args.robot, plan=plan_options(args), mission=mission_options(args), realtime=args.realtime,
                            start_ns=args.mission_start)
    with open_bus(zenoh_options(args), "stepper") as bus:
        return stepper_main(config, bus, stop)
