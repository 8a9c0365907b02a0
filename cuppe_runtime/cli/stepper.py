"""``cuppe stepper``: runs one mission against the planner and scanner workers."""

from __future__ import annotations

import argparse
import signal
import sys

from cuppe_runtime.cli._args import (
    add_mission_arguments,
    add_mission_start_argument,
    add_plan_arguments,
    add_quiet_argument,
    add_zenoh_arguments,
    mission_options,
    plan_expectation,
    print_ready,
    zenoh_options,
)

SUMMARY = "worker: runs the mission, publishes poses, states, cups"
EXIT_AT_ONCE = True
"""Its session is closed when main returns; the process then leaves without tearing down its objects."""
DESCRIPTION = """\
Ask the planner for its map and its plan, run the mission in simulated time with routes and cup scans as zenoh
queries, and publish cuppe/<robot>/pose, /tf, /scene, /state, /cups, /log, cuppe/_/map/cups and,
at the end, /summary. Says on stderr when it has the plan and begins (one ready line: the robot,
its keys, the map, the endpoint), and prints the mission summary on stdout at the end, the table
cuppe mission prints. Exits 0 when the mission is complete; Ctrl-C (SIGINT) or SIGTERM stops it
cleanly, with one line on stderr saying so and no summary, exit 130 or 143 (128 + the signal, as
cuppe mission).

Without --map and plan flags, the stepper runs whatever the planner planned, and its ready line and
summary name that map and task. Each of --map (compared by the content of its files), --task,
--robot-radius, --spacing, --turn-cost, --outline and --start that is given must be what the
planner planned with: else exit 2, with one line naming both sides."""
EPILOG = """\
examples:
  cuppe stepper --robot r1                          the planner's map and plan, whatever they are
  cuppe stepper --map institute --task sweep        refused unless the planner plans exactly that
  cuppe stepper --realtime 60                       a minute of mission per second
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_plan_arguments(p, from_planner=True)
    add_mission_arguments(p)
    add_mission_start_argument(p)
    add_quiet_argument(p)
    add_zenoh_arguments(p)


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.bus import open_bus
    from cuppe_runtime.cli._summary import print_summary, summary_fields
    from cuppe_runtime.workers import Ready, StepperConfig, stepper_main, stop_on_signals
    from planners.maps import load_map
    from planners.mission import Summary

    if args.map is not None:
        load_map(args.map)  # a bad map is the user's error: say so before connecting
    stop = stop_on_signals()
    config = StepperConfig(
        plan_expectation(args),
        robot=args.robot,
        mission=mission_options(args),
        realtime=args.realtime,
        start_ns=args.mission_start,
    )
    last: dict[str, object] = {}

    def on_event(ev: object) -> None:
        last["t_s"] = getattr(ev, "t_s", last.get("t_s", 0.0))
        if isinstance(ev, Summary):
            last["summary"] = ev

    options = zenoh_options(args)
    say_ready = print_ready(args, options)

    def ready(r: Ready) -> None:
        say_ready(r)
        # The mission begins with its ready line: a Ctrl-C right after it is "after 0.0 min",
        # not "before the mission began" (the first event may still be on its way).
        last.setdefault("t_s", 0.0)

    with open_bus(options, "stepper") as bus:
        code = stepper_main(config, bus, stop, on_event=on_event, ready=ready)
    summary = last.get("summary")
    if code == 0 and isinstance(summary, Summary):
        print_summary(summary_fields(summary))
        sys.stdout.flush()
        return 0
    t_s = last.get("t_s", 0.0)
    t = float(t_s) if isinstance(t_s, (int, float)) else 0.0
    when = f"after {t / 60:.1f} min simulated" if "t_s" in last else "before the mission began"
    if stop.signum is not None:
        name = signal.Signals(stop.signum).name
        print(f"cuppe stepper: stopped by {name} {when}; no summary", file=sys.stderr, flush=True)
        return 128 + stop.signum
    print(f"cuppe stepper: stopped {when} (its launcher is gone); no summary", file=sys.stderr, flush=True)
    return 1
