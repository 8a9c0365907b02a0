"""``cuppe scanner``: the cup scanner worker (a zenoh queryable)."""

from __future__ import annotations

import argparse

from cuppe_runtime.cli._args import add_quiet_argument, add_zenoh_arguments, map_path, print_ready, zenoh_options

SUMMARY = "worker: answers cuppe/_/scanner/scan (cups in a swath)"
EXIT_AT_ONCE = True
"""Its session is closed when main returns; the process then leaves without tearing down its objects."""
DESCRIPTION = (
    "Load a map and answer cup scans (cuppe/_/scanner/scan: the cups within a radius of a segment, "
    "with line of sight) until SIGINT or SIGTERM."
)
EPILOG = """\
examples:
  cuppe scanner --map institute
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--map", default="institute", type=map_path, metavar="MAP", help="a .yaml or .pgm map, or a bundled map's name"
    )
    add_quiet_argument(p)
    add_zenoh_arguments(p)


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.bus import open_bus
    from cuppe_runtime.workers import ScannerConfig, scanner_main, stop_on_signals
    from planners.maps import load_map

    load_map(args.map)  # a bad map is the user's error: say so before connecting
    stop = stop_on_signals()
    options = zenoh_options(args)
    with open_bus(options, "scanner") as bus:
        return scanner_main(ScannerConfig(args.map), bus, stop, ready=print_ready(args, options))
