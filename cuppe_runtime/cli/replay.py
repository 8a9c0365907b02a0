"""``cuppe replay``: put a log's messages back on the bus, paced by log time."""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import TYPE_CHECKING

from cuppe_runtime import keys as key_space
from cuppe_runtime.cli._args import add_zenoh_arguments, keyexpr, nonneg_float, zenoh_options

if TYPE_CHECKING:
    from cuppe_runtime.bus import RawPublisher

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
    p.add_argument("--rate", type=nonneg_float, default=1.0, metavar="R",
                   help="log seconds per wall-clock second; 0: as fast as possible")
    p.add_argument("--loop", action="store_true", help="start again at the end, until SIGINT or SIGTERM")
    p.add_argument("--start", type=nonneg_float, default=0.0, metavar="SECONDS",
                   help="begin SECONDS of log time after the mission's start (the stepper's first pose, else the log's "
                        "first message); 0: the whole log")
    p.add_argument("-k", "--key", action="append", type=keyexpr, metavar="KEYEXPR", help="replay only these keys, repeatable (default: every key)")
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


def status_text(state: str, t_ns: int, mission_start_ns: int, end_ns: int, rate: float, messages: int, round_: int = 1) -> str:
    """The status line: ``cuppe replay: [running] 12.5 / 3600.0 s, rate 1, 42 messages``; the
    times in seconds of log time from the mission's start (negative before it).

    >>> status_text("running", 12_500_000_000, 0, 3_600_000_000_000, 1.0, 42)
    'cuppe replay: [running] 12.5 / 3600.0 s, rate 1, 42 messages'
    >>> status_text("done", 2_000_000_000, 1_000_000_000, 3_000_000_000, 0.0, 1_234_567, round_=3)
    'cuppe replay: [done] 1.0 / 2.0 s, rate max, 1,234,567 messages, round 3'
    """
    rate_text = "max" if rate == 0 else f"{rate:g}"
    rounds = f", round {round_}" if round_ > 1 else ""
    return (f"cuppe replay: [{state}] {(t_ns - mission_start_ns) / 1e9:.1f} / {(end_ns - mission_start_ns) / 1e9:.1f} s, "
            f"rate {rate_text}, {messages:,} messages{rounds}")


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.bus import check_keyexpr, open_bus
    from cuppe_runtime.cli._progress import StatusLine
    from cuppe_runtime.replay import log_span, map_files, mission_start, recorded
    from cuppe_runtime.workers import stop_on_signals

    keys = args.key or ["**"]
    for k in keys:
        check_keyexpr(k)
    span = log_span(args.log)  # a bad log fails here, before the bus is opened
    if span is None:
        print(f"{args.log}: no messages to replay", flush=True)
        return 0
    t0, t_end = span
    start_ns = mission_start(args.log)
    assert start_ns is not None
    the_map = None if args.no_map else map_files(args.log)
    begin = start_ns + int(args.start * 1e9) if args.start > 0 else t0
    stop = stop_on_signals()
    n = rounds = 0
    last = t0


    t_shown = begin
    status = StatusLine(None if args.quiet else sys.stderr)

    def show(state: str) -> None:
        status.show(status_text(state, t_shown, start_ns, t_end, args.rate, n, rounds + 1))

    with open_bus(zenoh_options(args), "replay") as bus:
        bus.token(key_space.alive_key("replay", str(os.getpid())))
        if the_map is not None:
            map_bytes = the_map.SerializeToString()
            bus.queryable(key_space.PLANNER_MAP, lambda _: (map_bytes, "cuppe.v1.MapFiles"))
        pubs: dict[tuple[str, str], RawPublisher] = {}
        while not stop.is_set():
            wall0 = time.monotonic()
            before = n
            for r in recorded(args.log, keys):
                last = r.log_time_ns
                if r.log_time_ns < begin:
                    continue
                if args.rate > 0:
                    due = wall0 + (r.log_time_ns - begin) / 1e9 / args.rate
                    # Waits in slices, so that the status line's clock runs on through a long gap.
                    while (delay := due - time.monotonic()) > 0 and not stop.wait(min(delay, status.interval_s)):
                        if status.due():
                            t_shown = begin + int((time.monotonic() - wall0) * args.rate * 1e9)
                            show("running")
                if stop.is_set():
                    break
                pub = pubs.get((r.key, r.encoding))
                if pub is None:
                    pub = pubs[(r.key, r.encoding)] = bus.raw_publisher(r.key, r.encoding)
                pub.put(r.payload, r.attachment)
                n += 1
                t_shown = r.log_time_ns
                if status.due():
                    show("running")
            rounds += 1
            if not args.loop or n == before:  # a round with nothing to send would spin
                break
    rounds_shown = max(rounds, 1)
    status.close(status_text("stopped" if stop.is_set() else "done", t_shown, start_ns, t_end, args.rate, n, rounds_shown))
    times = f" in {rounds} rounds" if rounds > 1 else ""
    none = f" ({_why_none(args, (last - t0) / 1e9)})" if n == 0 and not stop.is_set() else ""
    print(f"replayed {n} messages from {args.log}{times}{none}", flush=True)
    return 0
