"""``cuppe foxglove``: the live view, the bus served to the Foxglove app."""

from __future__ import annotations

import argparse
import os
import sys
import time

from cuppe_runtime import keys as key_space
from cuppe_runtime.cli._args import add_zenoh_arguments, keyexpr, zenoh_options

SUMMARY = "serve what is on the bus to the Foxglove app (WebSocket, loopback)"
DESCRIPTION = """\
A bridge from the bus to the Foxglove app: every sample on the key expressions (default
cuppe/**) is served through foxglove-sdk's WebSocket server, on its key as the topic, with its log
time. In the Foxglove app: Open connection -> Foxglove WebSocket -> ws://127.0.0.1:8765, then
import foxglove/cuppe-layout.json. The map (cuppe/_/map/*) is cached by the planner, so the bridge
gets it whenever it starts; the bridge keeps the latest sample of every topic and sends it again to
an app that subscribes later. Listens on loopback unless --host says otherwise. Serves clients that
offer the subprotocol foxglove.sdk.v1 (the Foxglove app) or only foxglove.websocket.v1 (Lichtblick,
@foxglove/ws-protocol's FoxgloveClient). Says on stderr when a client connects and when it leaves,
one line each. Runs until SIGINT or SIGTERM."""
EPILOG = """\
examples:
  cuppe foxglove                                   # ws://127.0.0.1:8765
  cuppe foxglove --port 8766 -k 'cuppe/r1/**' -k 'cuppe/_/map/**'
  cuppe mission --foxglove --realtime 20           # the same, started by the mission
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_bridge_arguments(p)
    p.add_argument(
        "-k",
        "--key",
        action="append",
        type=keyexpr,
        metavar="KEYEXPR",
        help="key expression to serve, repeatable (default: cuppe/**)",
    )
    add_zenoh_arguments(p)


def add_bridge_arguments(p: argparse.ArgumentParser | argparse._ArgumentGroup, *, prefix: str = "") -> None:
    p.add_argument(
        f"--{prefix}port", dest="port", type=_port, default=8765, metavar="P", help="WebSocket port (0: any free one)"
    )
    p.add_argument(
        f"--{prefix}host",
        dest="host",
        default="127.0.0.1",
        metavar="ADDR",
        help="address to listen on; 0.0.0.0 opens the view to the network",
    )


def _port(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
    if not 0 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number (0-65535)")
    return v


def main(args: argparse.Namespace) -> int:
    from cuppe_runtime.bus import check_keyexpr, open_bus
    from cuppe_runtime.live import FoxgloveBridge
    from cuppe_runtime.workers import stop_on_signals

    keys = args.key or [key_space.ALL]
    for k in keys:
        check_keyexpr(k)
    stop = stop_on_signals()

    def say(line: str) -> None:
        print(f"cuppe foxglove: {line}", file=sys.stderr, flush=True)

    # The WebSocket first: a busy --port or a bad --host is refused before the bus is opened.
    bridge = FoxgloveBridge(args.host, args.port, on_event=say)
    try:
        with open_bus(zenoh_options(args), "foxglove") as bus:
            chans = [bus.channel(k, history=True) for k in keys]
            bus.token(key_space.alive_key("foxglove", f"{os.getpid()}-{bridge.port}"))
            print(
                f"Foxglove live view on {bridge.url} (Open connection -> Foxglove WebSocket)",
                file=sys.stderr,
                flush=True,
            )
            while not stop.is_set():
                n = 0
                for ch in chans:
                    for _ in range(4096):
                        s = ch.try_recv()
                        if s is None:
                            break
                        bridge.forward(s)
                        n += 1
                if n == 0:
                    bridge.resend_subscribed()
                    time.sleep(0.005)
    finally:
        bridge.close()
    st = bridge.stats
    skipped = sum(st.skipped.values())
    print(
        f"served {st.forwarded} samples ({st.resent} sent again to late subscribers, "
        f"{skipped} without a known schema skipped)",
        flush=True,
    )
    return 0
