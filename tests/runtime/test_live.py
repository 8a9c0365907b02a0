"""The live view: `cuppe foxglove` serves the bus to a Foxglove WebSocket client."""

from __future__ import annotations

import base64
import json
import signal
import struct
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
from foxglove_schemas_protobuf.Grid_pb2 import Grid

from .conftest import CUPPE, SmallMission
from .netutil import free_endpoint, wait_for

websocket = pytest.importorskip("websocket", reason="websocket-client is a test dependency (pip install -e '.[test]')")


def _free_port() -> int:
    return int(free_endpoint().rsplit(":", 1)[1])


class FoxgloveClient:
    """Just enough of the Foxglove WebSocket protocol: advertise, subscribe, message data."""

    def __init__(self, port: int) -> None:
        self.ws = websocket.create_connection(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"], timeout=30)
        self.channels: dict[str, dict[str, Any]] = {}
        self.subs: dict[int, str] = {}

    def pump_until(self, done, timeout_s: float = 30) -> list[tuple[str, int, bytes]]:  # type: ignore[no-untyped-def]
        got: list[tuple[str, int, bytes]] = []
        deadline = time.monotonic() + timeout_s
        while not done(got):
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out; channels {sorted(self.channels)}, got {[g[0] for g in got]}")
            op, data = self.ws.recv_data()
            if op == websocket.ABNF.OPCODE_TEXT:
                msg = json.loads(data)
                if msg["op"] == "advertise":
                    for ch in msg["channels"]:
                        self.channels[ch["topic"]] = ch
            elif op == websocket.ABNF.OPCODE_BINARY and data[0] == 1:  # message data
                sub, t = struct.unpack_from("<IQ", data, 1)
                got.append((self.subs[sub], t, bytes(data[13:])))
        return got

    def subscribe(self, topic: str) -> None:
        sid = len(self.subs) + 1
        self.subs[sid] = topic
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": sid, "channelId": self.channels[topic]["id"]}]}))

    def close(self) -> None:
        self.ws.close()


@pytest.mark.timeout(120)
def test_the_live_view_serves_the_map_to_a_client_that_comes_late(small_mission: SmallMission) -> None:
    ep = free_endpoint()
    port = _free_port()
    procs: list[subprocess.Popen[str]] = []
    client = None
    try:
        procs.append(subprocess.Popen([CUPPE, "router", "--listen", ep], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, text=True))
        time.sleep(0.3)
        procs.append(subprocess.Popen([CUPPE, "planner", "--map", str(small_mission.map), "--connect", ep, "--mission-start", "1000"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, text=True))
        from .test_replay import _alive

        wait_for(lambda: _alive(ep, "planner"), timeout_s=60, what="the planner")
        bridge = subprocess.Popen([CUPPE, "foxglove", "--port", str(port), "--connect", ep], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(bridge)
        wait_for(lambda: _alive(ep, "foxglove"), timeout_s=30, what="the bridge")
        time.sleep(1.0)  # the bridge has the map by now; the client comes after it
        client = FoxgloveClient(port)
        client.pump_until(lambda _: {"cuppe/_/map/grid", "cuppe/_/map/scene"} <= set(client.channels))
        ch = client.channels["cuppe/_/map/grid"]
        assert (ch["encoding"], ch["schemaName"]) == ("protobuf", "foxglove.Grid")
        assert base64.b64decode(ch["schema"])  # the FileDescriptorSet
        client.subscribe("cuppe/_/map/grid")
        ((topic, t, payload),) = client.pump_until(lambda got: len(got) >= 1)
        grid = Grid()
        grid.ParseFromString(payload)
        assert topic == "cuppe/_/map/grid" and t == 1000
        assert (grid.column_count, len(grid.data)) == (400, 400 * 200)
    finally:
        if client is not None:
            client.close()
        for p in reversed(procs):
            p.send_signal(signal.SIGINT)
            p.wait(timeout=30)
    out = bridge.stdout.read() if bridge.stdout else ""
    assert bridge.returncode == 0 and out.startswith("served ") and "1 sent again to late subscribers" in out, out


def test_the_live_view_refuses_a_port_in_use(tmp_path: Path) -> None:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        ep = free_endpoint()
        router = subprocess.Popen([CUPPE, "router", "--listen", ep], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            time.sleep(0.3)
            proc = subprocess.run([CUPPE, "foxglove", "--port", str(port), "--connect", ep], capture_output=True, text=True, timeout=60)
        finally:
            router.terminate()
            router.wait(timeout=30)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"cuppe foxglove: error: --host 127.0.0.1 --port {port}: cannot serve"), proc.stderr


@pytest.mark.timeout(180)
def test_cuppe_mission_foxglove_serves_the_mission_while_it_runs(small_mission: SmallMission, tmp_path: Path) -> None:
    port = _free_port()
    mission = subprocess.Popen([CUPPE, "mission", "--map", str(small_mission.map), "--out", str(tmp_path), "--tray", "3", "-q",
                                "--foxglove", "--port", str(port), "--realtime", "20"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    client = None
    try:
        def connected() -> bool:
            nonlocal client
            try:
                client = FoxgloveClient(port)
                return True
            except (OSError, websocket.WebSocketException):  # not listening yet, or not yet answering
                return mission.poll() is not None
        wait_for(connected, timeout_s=60, what="the live view's WebSocket")
        assert client is not None, mission.stderr.read() if mission.stderr else ""
        client.pump_until(lambda _: "cuppe/r1/pose" in client.channels and "cuppe/_/map/grid" in client.channels)
        client.subscribe("cuppe/r1/pose")
        client.subscribe("cuppe/_/map/grid")
        got = client.pump_until(lambda got: {"cuppe/r1/pose", "cuppe/_/map/grid"} <= {k for k, _, _ in got})
        poses = [t for k, t, _ in got if k == "cuppe/r1/pose"]
        assert poses == sorted(poses)
    finally:
        if client is not None:
            client.close()
        mission.send_signal(signal.SIGINT)
        out, err = mission.communicate(timeout=60)
    assert mission.returncode in (0, 130), err  # stopped, or (on a slow machine) already done
    assert f"live view: in the Foxglove app, Open connection -> Foxglove WebSocket -> ws://127.0.0.1:{port}" in err
    log = Path(out.strip().splitlines()[-1])
    assert log.exists()


def test_the_launchers_router_never_takes_the_live_views_port(monkeypatch: pytest.MonkeyPatch) -> None:
    # The system may hand out, for the router, the very port the user gave --port: it is free
    # until the bridge binds it. The launcher asks again.
    from cuppe_runtime.cli import mission

    handed = iter([8765, 8765, 40001])

    class FakeSocket:
        def __init__(self, *a: object) -> None:
            self.port = next(handed)

        def __enter__(self) -> "FakeSocket":
            return self

        def __exit__(self, *a: object) -> None:
            pass

        def bind(self, addr: object) -> None:
            pass

        def getsockname(self) -> tuple[str, int]:
            return ("127.0.0.1", self.port)

    monkeypatch.setattr(mission.socket, "socket", FakeSocket)
    assert mission._free_port(avoid=8765) == 40001
