"""``cuppe router``: a zenoh router for the workers to connect to."""

from __future__ import annotations

import argparse

from cuppe_runtime.cli._args import add_zenoh_arguments, zenoh_options

SUMMARY = "a zenoh router for the workers (loopback by default)"
DESCRIPTION = (
    "Run a zenoh router until SIGINT or SIGTERM. It listens on tcp/127.0.0.1:7447 "
    "(or $CUPPE_ZENOH_ENDPOINT) unless --listen or the --zenoh-config file says otherwise."
)
EPILOG = """\
examples:
  cuppe router
  cuppe router --listen tcp/0.0.0.0:7447      every interface: only on a network you trust
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_zenoh_arguments(p, router=True)


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.bus import open_bus
    from cuppe_runtime.workers import stop_on_signals

    stop = stop_on_signals()
    opts = zenoh_options(args, router=True)
    with open_bus(opts, "router"):
        print(f"router listening on {', '.join(opts.endpoints('listen'))}", flush=True)
        stop.wait()
    return 0
