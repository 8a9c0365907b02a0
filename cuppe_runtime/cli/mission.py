"""``cuppe mission``: the whole mission in one command, every worker its own process.

The flags become :class:`cuppe_runtime.launcher.LaunchOptions`;
:class:`cuppe_runtime.launcher.Launcher` runs the mission with them (the router, the workers,
the progress on stderr); this module prints the summary and the log's path, and writes the JSON.
"""

from __future__ import annotations

import argparse
import json

from cuppe_runtime.cli._args import (
    add_mission_arguments,
    add_plan_arguments,
    check_output,
    mission_options,
    plan_options,
    positive_float,
)
from cuppe_runtime.cli._args import endpoint as endpoint_type
from cuppe_runtime.cli._summary import print_summary
from cuppe_runtime.errors import CuppeError

SUMMARY = "run the whole mission: workers over zenoh, recorded to MCAP"
DESCRIPTION = """\
Run a whole mission on a map: a zenoh router (on --listen; by default on the tools' default
endpoint when it is free, so that cuppe status and cuppe echo reach the mission without flags,
else on a free loopback port; the first line on stderr says where); the recorder, planner,
scanner and stepper as separate processes connected to it, each saying on stderr when it is
ready; the progress while it runs; then the summary and, on the last line, the path of the MCAP
log (one new file per run under --out, named after the map and the start time in UTC, never
overwriting one). Ctrl-C (SIGINT) or SIGTERM stops every worker and still leaves a finished log
(exit 130 or 143). A start that fails (a worker that exits before it is up) leaves no log; with
--foxglove, a busy --port or a bad --host is refused before anything starts."""
EPILOG = """\
examples:
  cuppe mission                                  the bundled institute map
  cuppe mission --map building.pgm --task cups --tray 10 --json summary.json
  cuppe mission --realtime 120                   two minutes of mission per second
  cuppe mission --listen tcp/127.0.0.1:7450      the router there (cuppe status --connect tcp/127.0.0.1:7450)
  cuppe mission --foxglove --realtime 30         watch it in the Foxglove app (ws://127.0.0.1:8765)
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_plan_arguments(p)
    add_mission_arguments(p)
    p.add_argument("--out", default="runs", metavar="DIR", help="folder for the MCAP log (made if missing)")
    p.add_argument("--json", default=None, metavar="SUMMARY.json", help="also write the summary as JSON")
    p.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    p.add_argument(
        "--startup-timeout",
        type=positive_float,
        default=60.0,
        metavar="S",
        help="seconds to wait for the workers to come up (> 0)",
    )
    p.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="no progress lines, no ready lines of the workers, no line saying where the router listens",
    )
    from cuppe_runtime.bus_defaults import DEFAULT_LISTEN  # not cuppe_runtime.bus: no zenoh for --help

    p.add_argument(
        "--listen",
        type=endpoint_type,
        default=None,
        metavar="ENDPOINT",
        help=f"where the mission's router listens, tcp/<host>:<port> (port 0: a free one); default: {DEFAULT_LISTEN} "
        "when it is free, so that cuppe status, cuppe echo and the zenoh tools reach the mission without flags, "
        "else a free loopback port; printed on stderr at the start either way",
    )
    g = p.add_argument_group("live view")
    g.add_argument(
        "--foxglove",
        action="store_true",
        help="also serve the mission to the Foxglove app (cuppe foxglove: WebSocket on loopback); "
        "try it with --realtime",
    )
    from cuppe_runtime.cli.foxglove import add_bridge_arguments

    add_bridge_arguments(g, prefix="")


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.launcher import Launcher, LaunchOptions

    check_output(args.json, args.force)
    if not args.foxglove and (args.port != 8765 or args.host != "127.0.0.1"):
        raise CuppeError("--port and --host are the live view's: add --foxglove")
    options = LaunchOptions(
        map_path=args.map,
        plan=plan_options(args),
        mission=mission_options(args),
        robot=args.robot,
        realtime=args.realtime,
        out_dir=args.out,
        startup_timeout_s=args.startup_timeout,
        quiet=args.quiet,
        listen=args.listen,
        foxglove=args.foxglove,
        host=args.host,
        port=args.port,
    )
    result = Launcher(options).run()
    if result.summary is not None:
        print_summary(result.summary)
        if args.json:
            with open(args.json, "w") as f:
                json.dump({**result.summary, "log": result.log}, f, indent=1)
                f.write("\n")
    print(result.log)
    return result.exit_status
