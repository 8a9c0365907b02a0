"""``cuppe echo``: print what is on the bus, one JSON line per sample."""

from __future__ import annotations

import argparse
import json
import time
from typing import TYPE_CHECKING

from cuppe_runtime.cli._args import add_zenoh_arguments, keyexpr, nonneg_int, zenoh_options

if TYPE_CHECKING:
    from cuppe_runtime.bus import Received

SUMMARY = "print each sample on a key expression as one JSON line"
DESCRIPTION = """\
Subscribe to a key expression and print every sample as one JSON line: its key, log time (from the
project's attachment; the receive time without one), encoding, and the message in proto3 JSON when
the schema is one the project knows (every cuppe.v1 message and every Foxglove schema); for other
encodings, the payload's size. Runs until SIGINT or SIGTERM, or until --count samples.

By default only live samples are printed, those published after echo subscribed, as ros2 topic
echo does. The publishers' caches (zenoh.ext AdvancedPublisher: the map's keys keep their one
sample, the stepper's its last 65,536) are asked with --latest (the latest sample of each
publisher: the map, the robot's last pose, ...) or --history (all they hold, oldest first), and
printed before the live samples."""
EPILOG = """\
examples:
  cuppe echo 'cuppe/*/summary'
  cuppe echo 'cuppe/r1/cups' --count 5 | jq .message.kind
  cuppe echo 'cuppe/_/map/*' --latest --count 3       the map of a running mission
  cuppe echo 'cuppe/r1/pose' --history              the robot's recent poses, then live ones
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("key", type=keyexpr, metavar="KEYEXPR", help="zenoh key expression, for example 'cuppe/**'")
    p.add_argument("--count", type=nonneg_int, default=0, metavar="N", help="stop after N samples (0: never)")
    cached = p.add_mutually_exclusive_group()
    cached.add_argument(
        "--latest",
        action="store_true",
        help="first the latest cached sample of each publisher on KEYEXPR, then live samples",
    )
    cached.add_argument(
        "--history",
        action="store_true",
        help="first every cached sample of the publishers on KEYEXPR, oldest first, then live samples",
    )
    add_zenoh_arguments(p)


def line(s: Received) -> str:
    from google.protobuf import json_format
    from google.protobuf.message import DecodeError

    from cuppe_runtime import codec

    out: dict[str, object] = {"key": s.key, "log_time_ns": s.log_time_ns, "encoding": s.encoding}
    name = s.schema
    cls = codec.message_class(name) if name else None
    if cls is not None:
        m = cls()
        try:
            m.ParseFromString(s.payload)
            out["message"] = json_format.MessageToDict(m, preserving_proto_field_name=True)
        except DecodeError:
            out["error"] = f"not a valid {name}"
            out["size"] = len(s.payload)
    else:
        out["size"] = len(s.payload)
    return json.dumps(out)


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.bus import check_keyexpr, open_bus
    from cuppe_runtime.workers import stop_on_signals

    check_keyexpr(args.key)
    stop = stop_on_signals()
    n = 0
    with open_bus(zenoh_options(args), "echo") as bus:
        # Live only, unless asked: the stepper's publishers hold 65,536 samples each for a
        # recorder that takes over, which an echo would otherwise print before anything live.
        ch = bus.channel(args.key, history=args.latest or args.history, history_depth=1 if args.latest else None)
        while not stop.is_set():
            s = ch.try_recv()
            if s is None:
                time.sleep(0.005)
                continue
            print(line(s), flush=True)
            n += 1
            if args.count and n >= args.count:
                break
    return 0
