"""``cuppe replay``: put a log's messages back on the bus, paced by log time.

The flags become :class:`cuppe_runtime.player.PlayOptions`; :class:`cuppe_runtime.player.Player`
plays the log with them.
"""

from __future__ import annotations

import argparse
import sys

from cuppe_runtime.cli._args import add_zenoh_arguments, keyexpr, nonneg_float, zenoh_options
from cuppe_runtime.player import status_text

__all__ = ["SUMMARY", "DESCRIPTION", "EPILOG", "add_arguments", "main", "status_text"]

SUMMARY = "republish a log's messages on their keys, paced by log time"
DESCRIPTION = """\
Republish every message of an MCAP log (or those whose key matches -k) on its original key, with
its original encoding and attachment (publisher id, sequence number and log time as recorded), in
log-time order and paced by log time: --rate 2 plays twice as fast, --rate 0 as fast as the bus
takes it. --start S begins S seconds after the mission's start: the log time of the stepper's
first pose (cuppe/<robot>/pose), or the log's first message when it has no pose (a log recorded by
hand begins when its recorder or planner started, which can be long before the mission did); the
default, 0, replays the whole log from its first message. While it runs, a status line on stderr
shows the log time (seconds from the mission's start, of the log's end), the rate and the
messages sent, rewritten in place on a terminal and every 10 s otherwise, as ros2 bag play does;
-q leaves it out. A replay of a log that carries its map answers cuppe/_/planner/map with it, as
the planner did, so a recorder of the replay attaches the map too. Publishers use
CongestionControl.BLOCK: a slow subscriber slows the replay down instead of losing messages. A
subscriber that starts after the replay misses what came before it: start recorders and viewers
first."""
EPILOG = """\
examples:
  cuppe replay run.mcap                       # in real time of the log (simulated time)
  cuppe replay run.mcap --rate 60 -k 'cuppe/r1/pose' -k 'cuppe/r1/cups'
  cuppe replay run.mcap --rate 0 -q           # as fast as possible, no status line
  cuppe replay run.mcap --start 600 --loop    # from ten minutes into the mission, over and over
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", metavar="LOG", help="an MCAP log")
    p.add_argument(
        "--rate",
        type=nonneg_float,
        default=1.0,
        metavar="R",
        help="log seconds per wall-clock second; 0: as fast as possible",
    )
    p.add_argument("--loop", action="store_true", help="start again at the end, until SIGINT or SIGTERM")
    p.add_argument(
        "--start",
        type=nonneg_float,
        default=0.0,
        metavar="SECONDS",
        help="begin SECONDS of log time after the mission's start (the stepper's first pose, else the log's "
        "first message); 0: the whole log",
    )
    p.add_argument(
        "-k",
        "--key",
        action="append",
        type=keyexpr,
        metavar="KEYEXPR",
        help="replay only these keys, repeatable (default: every key)",
    )
    p.add_argument("--no-map", action="store_true", help="do not answer cuppe/_/planner/map with the log's map")
    p.add_argument("-q", "--quiet", action="store_true", help="no status line on stderr")
    add_zenoh_arguments(p)


def _why_none(args: argparse.Namespace, span_s: float) -> str:
    """Why nothing was replayed, naming only the flags that were given; ``span_s`` is the log time
    from the first message to the last one of the keys replayed."""
    keys = " ".join(f"-k {k}" for k in args.key or ())
    if args.key and args.start == 0:
        return f"no message matches {keys}"
    if args.key:
        return f"no message matches {keys} at or after --start {args.start:g}"
    return f"--start {args.start:g} is past the end: the log's messages span {span_s:.1f} s"


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.player import Player, PlayOptions

    options = PlayOptions(
        rate=args.rate, loop=args.loop, start_s=args.start, keys=tuple(args.key or ("**",)), serve_map=not args.no_map
    )
    player = Player(args.log, options)  # a bad log fails here, before the bus is opened
    if player.empty:
        print(f"{args.log}: no messages to replay", flush=True)
        return 0
    result = player.play(zenoh_options(args), status=None if args.quiet else sys.stderr)
    times = f" in {result.rounds} rounds" if result.rounds > 1 else ""
    none = (
        f" ({_why_none(args, (result.last_log_time_ns - player.first_ns) / 1e9)})"
        if result.messages == 0 and not result.stopped
        else ""
    )
    print(f"replayed {result.messages} messages from {args.log}{times}{none}", flush=True)
    return 0
