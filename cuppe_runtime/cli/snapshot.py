"""``cuppe snapshot``: a PNG of what Foxglove's 3D panel shows at one moment of a log."""

from __future__ import annotations

import argparse
import os

from cuppe_runtime.cli._args import check_output, nonneg_float, robot_name
from cuppe_runtime.errors import CuppeError

SUMMARY = "a PNG of a log's scene at one moment (map, cells, cups, route, swath, robot)"
DESCRIPTION = """\
Draw, from the log alone, what Foxglove's 3D panel shows when the log has played up to --at
seconds of log time after the mission's start (default: its end): the occupancy grid, the cells,
soft edges, road map and stations, the cups still on the floor, the swath swept so far, the
current route and the robot, with the mission state below. The mission's start is the log time of
the robot's first pose (cuppe/<robot>/pose), or the log's first message when it has none: a log
recorded by hand begins when its recorder or planner started, which can be long before."""
EPILOG = """\
examples:
  cuppe snapshot run.mcap -o end.png
  cuppe snapshot run.mcap -o first-hour.png --at 3600
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", metavar="LOG", help="an MCAP log")
    p.add_argument("-o", "--output", required=True, metavar="FILE.png", help="the PNG to write")
    p.add_argument(
        "--at",
        type=nonneg_float,
        default=None,
        metavar="SECONDS",
        help="seconds of log time after the mission's start (the robot's first pose, "
        "else the log's first message); default: the end",
    )
    p.add_argument(
        "--robot",
        type=robot_name,
        default=None,
        metavar="NAME",
        help="the robot whose scene to draw (default: r1, and none if the log has no r1)",
    )
    p.add_argument(
        "--scale",
        type=int,
        choices=(1, 2, 3, 4),
        default=None,
        help="pixels per map pixel (default: 2 up to 2,000 px wide, else 1)",
    )
    p.add_argument("--force", action="store_true", help="overwrite an existing file")


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.keys import robot_key
    from cuppe_runtime.render import write_png
    from cuppe_runtime.snapshot import draw_snapshot, read_snapshot

    if not args.output.lower().endswith(".png"):
        raise CuppeError(f"{args.output}: the picture is a PNG; give the file a .png name")
    check_output(args.output, args.force)
    folder = os.path.dirname(os.path.abspath(args.output))
    if not os.access(folder, os.W_OK):
        raise CuppeError(f"{args.output}: cannot write: the folder {folder} is not writable")
    snap = read_snapshot(args.log, args.at, args.robot or "r1")
    if args.robot is not None and snap.base is None and snap.state is None:
        raise CuppeError(
            f"{args.log}: no pose or state of robot {args.robot!r} in the log "
            f"(keys {robot_key(args.robot, 'pose')}, {robot_key(args.robot, 'state')})"
        )
    write_png(args.output, draw_snapshot(snap, scale=args.scale))
    t = (snap.t_ns - snap.start_ns) / 1e9
    print(f"{args.output}: {os.path.basename(args.log)} at {t:.1f} s after the mission's start", flush=True)
    return 0
