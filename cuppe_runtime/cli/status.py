"""``cuppe status``: the workers alive on the bus now."""

from __future__ import annotations

import argparse
import json
import sys

from cuppe_runtime import keys as key_space
from cuppe_runtime.cli._args import add_zenoh_arguments, positive_float, zenoh_options

SUMMARY = "the workers alive now (liveliness tokens), with their kind and id"
DESCRIPTION = """\
List the liveliness tokens cuppe/_/alive/<kind>/<id> that the workers declare while they are up.
Tells the two empty answers apart: when no router answers at the endpoint, one line on stderr
says so and the exit status is 1; when the router is up but no worker is, it says "no worker is
alive" and exits 0 (--json: an empty list). cuppe mission's router listens on the default
endpoint when it is free, so a running mission answers a bare cuppe status."""
EPILOG = """\
examples:
  cuppe status
  cuppe status --connect tcp/10.0.0.5:7447 --json
"""

NO_ROUTER = 1
"""The exit status when no router answered."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="one JSON list on stdout")
    p.add_argument("--wait", type=positive_float, default=1.0, metavar="S", help="how long to wait for the answers")
    add_zenoh_arguments(p, connect_timeout_s=2.0)


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.bus import NoRouter, open_bus

    options = zenoh_options(args)
    try:
        with open_bus(options, "status") as bus:
            keys = bus.alive(key_space.ALIVE_ALL, timeout_s=args.wait)
    except NoRouter as exc:
        print(f"cuppe status: no router answered at {exc.endpoints} within {exc.timeout_s:g} s", file=sys.stderr)
        return NO_ROUTER
    workers = [
        {"kind": kind, "id": ident, "key": k}
        for k in keys
        for kind, ident in [key_space.parse_alive(k) or ("", "")]
        if kind
    ]
    if args.json:
        print(json.dumps(workers))
    elif not workers:
        print(f"router up at {options.where()}; no worker is alive")
    else:
        for w in workers:
            print(f"{w['kind']:10s} {w['id']}")
    return 0
