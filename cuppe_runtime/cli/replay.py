"""``cuppe replay``: put a log's messages back on the bus, paced by log time."""

from __future__ import annotations

import argparse
import os
import time
from typing import TYPE_CHECKING

from cuppe_runtime.cli._args import add_zenoh_arguments, keyexpr, nonneg_float, zenoh_options

if TYPE_CHECKING:
    from cuppe_runtime.bus import RawPublisher

SUMMARY = "republish a log's messages on their keys, paced by log time"
DESCRIPTION = """\
Republish every message of an MCAP log (or those whose key matches -k) on its original key, with
its original encoding and attachment (publisher id, sequence number and log time as recorded), in
log-time order and paced by log time: --rate 2 plays twice as fast, --rate 0 as fast as the bus
takes it. --start skips the first seconds of the log (counted from its first message). While it
runs, a replay of a log that carries its map answers cuppe/planner/map with it, as the planner
did, so a recorder of the replay attaches the map too. Publishers use CongestionControl.BLOCK:
a slow subscriber slows the replay down instead of losing messages. A subscriber that starts
after the replay misses what came before it: start recorders and viewers first."""
EPILOG = """\
examples:
  cuppe replay run.mcap                       # in real time of the log (simulated time)
  cuppe replay run.mcap --rate 60 -k 'cuppe/r1/pose' -k 'cuppe/r1/cups'
  cuppe replay run.mcap --rate 0              # as fast as possible
  cuppe replay run.mcap --start 600 --loop    # from ten minutes in, over and over
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", metavar="LOG", help="an MCAP log")
    p.add_argument("--rate", type=nonneg_float, default=1.0, metavar="R",
                   help="log seconds per wall-clock second; 0: as fast as possible")
    p.add_argument("--loop", action="store_true", help="start again at the end, until SIGINT or SIGTERM")
    p.add_argument("--start", type=nonneg_float, default=0.0, metavar="SECONDS",
                   help="skip the messages of the first SECONDS of log time")
    p.add_argument("-k", "--key", action="append", type=keyexpr, metavar="KEYEXPR", help="replay only these keys, repeatable (default: every key)")
    p.add_argument("--no-map", action="store_true", help="do not answer cuppe/planner/map with the log's map")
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
    from cuppe_runtime.bus import check_keyexpr, open_bus
    from cuppe_runtime.replay import first_log_time, map_files, recorded
    from cuppe_runtime.workers import stop_on_signals

    keys = args.key or ["**"]
    for k in keys:
        check_keyexpr(k)
    t0 = first_log_time(args.log)  # a bad log fails here, before the bus is opened
    if t0 is None:
        print(f"{args.log}: no messages to replay", flush=True)
        return 0
    the_map = None if args.no_map else map_files(args.log)
    begin = t0 + int(args.start * 1e9)
    stop = stop_on_signals()
    n = rounds = 0
    last = t0
    with open_bus(zenoh_options(args), "replay") as bus:
        bus.token(f"cuppe/alive/replay/{os.getpid()}")
        if the_map is not None:
            map_bytes = the_map.SerializeToString()
            bus.queryable("cuppe/planner/map", lambda _: (map_bytes, "cuppe.v1.MapFiles"))
        pubs: dict[tuple[str, str], RawPublisher] = {}
        while not stop.is_set():
            wall0 = time.monotonic()
            before = n
            for r in recorded(args.log, keys):
                last = r.log_time_ns
                if r.log_time_ns < begin:
                    continue
                if args.rate > 0:
                    delay = wall0 + (r.log_time_ns - begin) / 1e9 / args.rate - time.monotonic()
                    if delay > 0 and stop.wait(delay):
                        break
                if stop.is_set():
                    break
                pub = pubs.get((r.key, r.encoding))
                if pub is None:
                    pub = pubs[(r.key, r.encoding)] = bus.raw_publisher(r.key, r.encoding)
                pub.put(r.payload, r.attachment)
                n += 1
            rounds += 1
            if not args.loop or n == before:  # a round with nothing to send would spin
                break
    times = f" in {rounds} rounds" if rounds > 1 else ""
    none = f" ({_why_none(args, (last - t0) / 1e9)})" if n == 0 and not stop.is_set() else ""
    print(f"replayed {n} messages from {args.log}{times}{none}", flush=True)
    return 0
