"""``cuppe status``: the workers alive on the bus now."""

from __future__ import annotations

import argparse
import json

from cuppe_runtime.cli._args import add_zenoh_arguments, positive_float, zenoh_options

SUMMARY = "the workers alive now (liveliness tokens), with their kind and id"
DESCRIPTION = "List the liveliness tokens cuppe/alive/<kind>/<id> that the workers declare while they are up."
EPILOG = """\
examples:
  cuppe status
  cuppe status --connect tcp/10.0.0.5:7447 --json
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="one JSON list on stdout")
    p.add_argument("--wait", type=positive_float, default=1.0, metavar="S", help="how long to wait for the answers")
    add_zenoh_arguments(p)


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.bus import open_bus

    with open_bus(zenoh_options(args), "status") as bus:
        keys = bus.alive("cuppe/alive/**", timeout_s=args.wait)
    workers = [{"kind": k.split("/")[2], "id": "/".join(k.split("/")[3:]), "key": k} for k in keys if k.count("/") >= 3]
    if args.json:
        print(json.dumps(workers))
    elif not workers:
        print("no worker is alive")
    else:
        for w in workers:
            print(f"{w['kind']:10s} {w['id']}")
    return 0
