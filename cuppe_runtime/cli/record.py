"""``cuppe record``: record what is on the bus to an MCAP file."""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from typing import TYPE_CHECKING

from cuppe_runtime import keys as key_space
from cuppe_runtime.cli._args import (
    add_quiet_argument,
    add_zenoh_arguments,
    check_output,
    keyexpr,
    nonneg_float,
    zenoh_options,
)
from cuppe_runtime.errors import CuppeError, OutputExistsError

if TYPE_CHECKING:
    from cuppe_runtime.bus import Bus
    from cuppe_runtime.recorder import McapSink

SUMMARY = "record key expressions to an MCAP file"
DESCRIPTION = """\
Record every sample matching the key expressions (default cuppe/**) to an MCAP file: payloads as
received, zstd chunks ended at least every second, log time from the sample's attachment. Runs
until SIGINT or SIGTERM (exit 0, the file finished), or with --until-summary until a mission
summary has been written."""
EPILOG = """\
examples:
  cuppe record -o run.mcap
  cuppe record -o poses.mcap -k 'cuppe/*/pose' -k 'cuppe/*/summary'
"""


RECORDER_QUEUE = 8192
"""Samples the recorder's zenoh channel holds before zenoh waits for the writer (a publisher with
CongestionControl.BLOCK then waits too). Counted in samples, not bytes: 65,536 held 655 MB of
10 kB messages under a flood and the heap never gave it back; 8,192 is 80 MB at most, and the
writer drains in batches far smaller than that."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", required=True, metavar="FILE.mcap", help="the MCAP file to write")
    p.add_argument(
        "-k",
        "--key",
        action="append",
        type=keyexpr,
        metavar="KEYEXPR",
        help="key expression to record, repeatable (default: cuppe/**)",
    )
    p.add_argument("--until-summary", action="store_true", help="stop after a cuppe/<robot>/summary sample is written")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.add_argument(
        "--map-wait",
        type=nonneg_float,
        default=30.0,
        metavar="S",
        help="how long to ask the planner for the map to attach (cuppe/_/planner/map)",
    )
    p.add_argument("--no-map", action="store_true", help="do not ask for the map")
    p.add_argument(
        "--meta",
        action="append",
        default=[],
        type=_meta,
        metavar="KEY=VALUE",
        help="an entry of the log's metadata record cuppe.mission, repeatable",
    )
    add_quiet_argument(p)
    add_zenoh_arguments(p)


def _meta(text: str) -> tuple[str, str]:
    key, eq, value = text.partition("=")
    if not eq or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    return key, value


class _MapRecord:
    """The log's ``cuppe.map`` record, written once: the map, or why there is none."""

    def __init__(self, sink: McapSink) -> None:
        self._sink = sink
        self._lock = threading.Lock()
        self._written = False

    def write(self, files: list[tuple[str, bytes]], meta: dict[str, str]) -> bool:
        with self._lock:
            if self._written:
                return False
            self._written = True
        self._sink.add_map(files, meta)
        return True


def _fetch_map(bus: Bus, record: _MapRecord, wait_s: float, stop: threading.Event) -> None:
    """Ask the planner for the map; attach it, or say in the metadata (and on stderr) why there
    is none."""
    from schemas.cuppe.v1 import services_pb2

    deadline = time.monotonic() + wait_s
    while not stop.is_set():
        try:
            data = bus.query(key_space.PLANNER_MAP, b"", timeout_s=2.0, retries=1)
        except CuppeError as exc:
            if time.monotonic() >= deadline:
                reason = f"no planner answered within {wait_s:g} s ({exc})"
                if record.write([], {"attached": "false", "reason": reason}):
                    print(f"cuppe record: no map attached: {reason}", file=sys.stderr, flush=True)
                return
            stop.wait(0.2)
            continue
        m = services_pb2.MapFiles()
        m.ParseFromString(data)
        record.write(
            [(f.name, f.data) for f in m.files],
            {
                "attached": "true",
                "map": m.map,
                "description": m.description,
                "plan_options": m.plan_options_json,
                "files": ",".join(f.name for f in m.files),
            },
        )
        return


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.bus import check_keyexpr, open_bus
    from cuppe_runtime.recorder import McapSink
    from cuppe_runtime.workers import stop_on_signals

    check_output(args.output, args.force)
    stop = stop_on_signals()
    keys = args.key or [key_space.ALL]
    done = threading.Event()

    def summary_written(key: str) -> None:
        done.set()
        stop.set()

    for k in keys:
        check_keyexpr(k)
    options = zenoh_options(args)
    with open_bus(options, "recorder") as bus:
        # The file is made only once the bus is up: a failed connect leaves nothing behind.
        try:
            f = open(args.output, "wb" if args.force else "xb")
        except FileExistsError:
            raise OutputExistsError(args.output) from None
        except OSError as exc:
            raise CuppeError(f"{args.output}: cannot write: {exc.strerror}") from None
        with f:
            meta = {
                "keys": ",".join(keys),
                "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                **dict(args.meta),
            }
            sink = McapSink(
                f,
                metadata=meta,
                watch=(lambda key: key.endswith("/summary")) if args.until_summary else None,
                on_watched=summary_written,
            )
            for k in keys:
                sink.attach(bus.channel(k, RECORDER_QUEUE, history=True))
            bus.token(key_space.alive_key("recorder", str(os.getpid())))
            if not args.quiet:
                # The map is the planner's to say (cuppe/_/planner/map); the recorder attaches it when it comes.
                map_note = "no map" if args.no_map else f"the map from {key_space.PLANNER_MAP}"
                print(
                    f"cuppe record: ready on {options.where()}: recording {', '.join(keys)} to {args.output} "
                    f"(with {map_note})",
                    file=sys.stderr,
                    flush=True,
                )
            record = _MapRecord(sink)
            if not args.no_map:
                threading.Thread(
                    target=_fetch_map, args=(bus, record, args.map_wait, stop), name="map", daemon=True
                ).start()
            while not stop.wait(0.2):
                if sink.error is not None:
                    break
            if not args.no_map:
                record.write([], {"attached": "false", "reason": "stopped before a planner answered"})
            stats = sink.close({"stopped_by": "summary" if done.is_set() else ("error" if sink.error else "signal")})
    print(f"recorded {stats.messages} messages to {args.output} ({sum(stats.gaps.values())} lost in gaps)", flush=True)
    return 0
