"""The live view: `cuppe foxglove` serves the bus to a Foxglove WebSocket client.

Clients are of two kinds: those that offer foxglove-sdk's subprotocol (the Foxglove app; the
small Python client here), and those that offer only ``foxglove.websocket.v1``: Lichtblick and
Foxglove's own npm client library, ``@foxglove/ws-protocol`` 0.8, whose ``FoxgloveClient``
``tests/js/ws-client/foxglove_client.mjs`` runs against a live view (skipped where node or npm is
missing, or npm cannot reach the registry; the install is cached outside the repository).
"""

from __future__ import annotations

import base64
import contextlib
import hashlib
import itertools
import json
import logging
import os
import re
import shutil
import signal
import socket
import struct
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from foxglove_schemas_protobuf.Grid_pb2 import Grid
from foxglove_schemas_protobuf.Log_pb2 import Log

from cuppe_runtime.bus import Received
from cuppe_runtime.errors import UsageError
from cuppe_runtime.live import SUBPROTOCOLS, FoxgloveBridge, check_listen
from tests.conftest import STATION, WALL, two_rooms_image
from tests.helpers import CUPPE, NETWORK_ERRORS, Lines, Router, SmallMission, alive, free_endpoint, npm_reason, wait_for

websocket = pytest.importorskip("websocket", reason="websocket-client is a test dependency (pip install -e '.[test]')")


def _free_port() -> int:
    return int(free_endpoint().rsplit(":", 1)[1])


class FoxgloveClient:
    """Just enough of the Foxglove WebSocket protocol: advertise, subscribe, message data."""

    def __init__(self, port: int, subprotocols: tuple[str, ...] = ("foxglove.sdk.v1", "foxglove.websocket.v1")) -> None:
        # What the Foxglove app offers, by default.
        self.ws = websocket.create_connection(f"ws://127.0.0.1:{port}", subprotocols=list(subprotocols), timeout=30)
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

    def subscribe(self, topic: str) -> int:
        sid = len(self.subs) + 1
        self.subs[sid] = topic
        self.ws.send(
            json.dumps({"op": "subscribe", "subscriptions": [{"id": sid, "channelId": self.channels[topic]["id"]}]})
        )
        return sid

    def unsubscribe(self, sid: int) -> None:
        self.ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": [sid]}))

    @property
    def name(self) -> str:
        """The client's address as the server sees it."""
        host, port = self.ws.sock.getsockname()[:2]
        return f"{host}:{port}"

    def drop(self) -> None:
        """Leave without a closing handshake: a reset, as when the app or its machine dies."""
        self.ws.sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        self.ws.sock.close()

    def close(self) -> None:
        self.ws.close()


@contextlib.contextmanager
def live_view(router: Router, small_mission: SmallMission, port: int) -> Iterator[tuple[subprocess.Popen[str], Lines]]:
    """A planner of the small mission's map (its map messages at log time 1000) on ``router`` and
    ``cuppe foxglove --port PORT`` with the map in hand, and the bridge's stderr lines as they
    come; stopped by SIGINT on the way out (the bridge's stdout is then there to read).

    "The map in hand": a first client (which subscribes to nothing) has seen both map channels
    advertised (the bridge makes a channel on its first sample) and left. Its three lines (the
    bridge's first, the client's connected and left) are checked here: the test's own client's
    lines come from the fourth on."""
    ep = router.endpoint
    procs: list[subprocess.Popen[str]] = []
    try:
        procs.append(
            subprocess.Popen(
                [CUPPE, "planner", "--map", str(small_mission.map), "--connect", ep, "--mission-start", "1000"],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                text=True,
            )
        )
        wait_for(lambda: alive(ep, "planner"), timeout_s=60, what="the planner")
        bridge = subprocess.Popen(
            [CUPPE, "foxglove", "--port", str(port), "--connect", ep],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        procs.append(bridge)
        assert bridge.stderr is not None
        err = Lines(bridge.stderr)
        wait_for(lambda: alive(ep, "foxglove"), timeout_s=30, what="the bridge")
        first = FoxgloveClient(port)
        try:
            first.pump_until(lambda _: {"cuppe/_/map/grid", "cuppe/_/map/scene"} <= set(first.channels))
            name = first.name
        finally:
            first.close()
        wait_for(
            lambda: bool(err.starting(f"cuppe foxglove: client {name} left")),
            timeout_s=30,
            what="the bridge to see the first client leave",
        )
        lines = list(err.lines)
        assert lines[:2] == [
            f"Foxglove live view on ws://127.0.0.1:{port} (Open connection -> Foxglove WebSocket)",
            f"cuppe foxglove: client {name} connected (foxglove.sdk.v1)",
        ], lines
        assert len(lines) == 3 and re.fullmatch(
            rf"cuppe foxglove: client {name} left \(it closed the connection; \d+ messages sent\)", lines[2]
        ), lines
        yield bridge, err
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGINT)
            p.wait(timeout=30)


def _check_grid(topic: str, t: int, payload: bytes) -> None:
    grid = Grid()
    grid.ParseFromString(payload)
    assert topic == "cuppe/_/map/grid" and t == 1000
    assert (grid.column_count, len(grid.data)) == (400, 400 * 200)


@pytest.mark.timeout(120)
def test_the_live_view_serves_the_map_to_a_client_that_comes_late(router: Router, small_mission: SmallMission) -> None:
    port = _free_port()
    client = None
    with live_view(router, small_mission, port) as (bridge, err):
        try:
            client = FoxgloveClient(port)
            client.pump_until(lambda _: {"cuppe/_/map/grid", "cuppe/_/map/scene"} <= set(client.channels))
            ch = client.channels["cuppe/_/map/grid"]
            assert (ch["encoding"], ch["schemaName"]) == ("protobuf", "foxglove.Grid")
            assert base64.b64decode(ch["schema"])  # the FileDescriptorSet
            client.subscribe("cuppe/_/map/grid")
            ((topic, t, payload),) = client.pump_until(lambda got: len(got) >= 1)
            _check_grid(topic, t, payload)
            name = client.name
        finally:
            if client is not None:
                client.close()
        wait_for(
            lambda: bool(err.starting(f"cuppe foxglove: client {name} left")),
            timeout_s=30,
            what="the bridge to see the client leave",
        )
    out = bridge.stdout.read() if bridge.stdout else ""
    assert bridge.returncode == 0 and out.startswith("served ") and "1 sent again to late subscribers" in out, out
    lines = err.rest()[3:]  # after live_view's first client (its lines checked there, the bridge's first line too)
    assert lines[:1] == [f"cuppe foxglove: client {name} connected (foxglove.sdk.v1)"], lines
    assert len(lines) == 2 and re.fullmatch(
        rf"cuppe foxglove: client {name} left \(it closed the connection; \d+ messages sent\)", lines[1]
    ), lines


@pytest.fixture
def busy_port() -> Iterator[int]:
    """A loopback port another socket listens on."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield int(s.getsockname()[1])


def _busy_message(port: int) -> str:
    return f"--port: {port} is in use on 127.0.0.1 by another process; give another port, or 0 for a free one"


def test_the_live_view_refuses_a_port_in_use_before_it_opens_the_bus(busy_port: int) -> None:
    # No router listens at --connect: the port is refused before the bus would have failed.
    proc = subprocess.run(
        [CUPPE, "foxglove", "--port", str(busy_port), "--connect", free_endpoint()],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (proc.returncode, proc.stderr) == (2, f"cuppe foxglove: error: {_busy_message(busy_port)}\n")


BAD_HOSTS = [
    ("no-such-host.invalid", "--host: 'no-such-host.invalid' is neither an address nor a known host name"),
    ("192.0.2.1", "--host: 192.0.2.1 is not an address of this machine"),  # TEST-NET-1: never local; nothing is sent
]


@pytest.mark.parametrize(("host", "message"), BAD_HOSTS, ids=["unknown name", "not this machine's"])
def test_check_listen_names_the_bad_host(host: str, message: str) -> None:
    with pytest.raises(UsageError, match=f"^{re.escape(message)} \\(") as e:
        check_listen(host, 0)
    assert (e.value.flag, e.value.value) == ("--host", host)


def test_check_listen_names_the_busy_port(busy_port: int) -> None:
    with pytest.raises(UsageError, match=f"^{re.escape(_busy_message(busy_port))}$") as e:
        check_listen("127.0.0.1", busy_port)
    assert (e.value.flag, e.value.value) == ("--port", busy_port)
    check_listen("127.0.0.1", 0)  # any free one: fine


@pytest.mark.timeout(120)
@pytest.mark.parametrize("case", ["busy port", "unknown name", "not this machine's"])
def test_mission_foxglove_refuses_a_bad_live_view_before_anything_starts(
    case: str, busy_port: int, tmp_path: Path
) -> None:
    flags, message = {
        "busy port": (["--port", str(busy_port)], _busy_message(busy_port)),
        "unknown name": (["--host", BAD_HOSTS[0][0]], BAD_HOSTS[0][1]),
        "not this machine's": (["--host", BAD_HOSTS[1][0]], BAD_HOSTS[1][1]),
    }[case]
    out = tmp_path / "runs"
    # Not -q: a router that had opened, or a worker that had started, would say so on stderr.
    proc = subprocess.run(
        [CUPPE, "mission", "--map", "institute", "--out", str(out), "--foxglove", *flags],
        capture_output=True,
        text=True,
        timeout=100,
    )
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.splitlines()) == 1 and proc.stderr.startswith(f"cuppe mission: error: {message}"), (
        proc.stderr
    )
    assert not out.exists()  # no log, not even its folder


@pytest.mark.timeout(120)
def test_a_mission_that_fails_to_start_leaves_no_log(write_map: Any, tmp_path: Path) -> None:
    # Two rooms without the door, a station in each: the planner refuses the map once the
    # recorder and the live view are up (before, the recorder's log stayed, named nowhere).
    img = two_rooms_image()
    img[25:35, 50:60] = WALL
    img[30, 80] = STATION
    m = write_map(img, "closed.pgm")
    out = tmp_path / "runs"
    proc = subprocess.run(
        [CUPPE, "mission", "--map", str(m), "--out", str(out), "-q", "--foxglove", "--port", "0"],
        capture_output=True,
        text=True,
        timeout=100,
    )
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert len(lines) == 2 and re.fullmatch(
        r"live view: in the Foxglove app, Open connection -> Foxglove WebSocket -> ws://127\.0\.0\.1:\d+", lines[0]
    ), lines
    assert lines[1].startswith(
        "cuppe mission: error: the planner exited with status 2 before it came up: "
        f"cuppe planner: error: {m}: station 1 at (8.05, 2.95) m cannot be reached"
    ), lines
    assert sorted(p.name for p in out.iterdir()) == []


LOG_KEY, LOG_ENCODING = "cuppe/r1/log", "application/protobuf;foxglove.Log"


def _log_sample(i: int) -> Received:
    return Received(
        key=LOG_KEY,
        payload=Log(message=f"{i:04d}" * 500).SerializeToString(),
        encoding=LOG_ENCODING,
        raw_attachment=None,
        receive_time_ns=i,
    )


@contextlib.contextmanager
def _bridge(events: list[str]) -> Iterator[FoxgloveBridge]:
    bridge = FoxgloveBridge("127.0.0.1", 0, on_event=events.append)
    try:
        yield bridge
    finally:
        bridge.close()


@contextlib.contextmanager
def _in_background(step: Callable[[threading.Event], None]) -> Iterator[None]:
    """``step(stop)`` in a loop on another thread until the block ends (it waits on ``stop``)."""
    stop = threading.Event()

    def run() -> None:
        while not stop.is_set():
            step(stop)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    try:
        yield
    finally:
        stop.set()
        t.join(30)


def _streaming(bridge: FoxgloveBridge) -> contextlib.AbstractContextManager[None]:
    """Samples of 2 kB on cuppe/r1/log, as fast as the bridge takes them, from another thread (as
    a replay feeds the bridge), until the block ends."""
    count = itertools.count(1)

    def feed(stop: threading.Event) -> None:
        i = next(count)
        bridge.forward(_log_sample(i))
        if i % 100 == 0:
            time.sleep(0.001)

    return _in_background(feed)


def _resending(bridge: FoxgloveBridge) -> contextlib.AbstractContextManager[None]:
    """What the forwarding loop of ``cuppe foxglove`` does while no sample comes: send the latest
    sample of a channel to its new subscribers."""

    def resend(stop: threading.Event) -> None:
        if not stop.wait(0.01):
            bridge.resend_subscribed()

    return _in_background(resend)


@pytest.mark.timeout(60)
@pytest.mark.parametrize("how", ["drops", "unsubscribes and closes"])
def test_a_client_that_leaves_is_one_quiet_line(
    how: str, capfd: pytest.CaptureFixture[str], caplog: pytest.LogCaptureFixture
) -> None:
    # Before: foxglove-sdk logged "Callback failed: AttributeError: '_Listener' object has no
    # attribute 'on_unsubscribe'" on every unsubscribe and disconnect, and an error for every
    # message it could not send to a client that had dropped (about 130 in a replay).
    caplog.set_level(logging.WARNING)
    events: list[str] = []
    with _bridge(events) as bridge:
        bridge.forward(_log_sample(0))
        client = FoxgloveClient(bridge.port)
        name = client.name
        client.pump_until(lambda _: LOG_KEY in client.channels)
        sid = client.subscribe(LOG_KEY)
        with _streaming(bridge):
            client.pump_until(lambda got: len(got) >= 50)
            if how == "drops":
                client.drop()
            else:
                client.unsubscribe(sid)
                client.close()
            wait_for(lambda: len(events) == 2, timeout_s=30, what="the bridge to see the client leave")
            time.sleep(0.3)  # foxglove-sdk would have logged its send errors by now
    why = "connection lost" if how == "drops" else "it closed the connection"
    assert events[0] == f"client {name} connected (foxglove.sdk.v1)"
    assert re.fullmatch(rf"client {name} left \({why}; \d+ messages sent\)", events[1]), events
    assert len(events) == 2 and bridge.stats.clients == 1
    assert [f"{r.name}: {r.getMessage()}" for r in caplog.records] == []
    assert capfd.readouterr().err == ""


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    "offered",
    [("foxglove.sdk.v1",), ("foxglove.websocket.v1",), ("foxglove.sdk.v1", "foxglove.websocket.v1")],
    ids=["foxglove.sdk.v1", "foxglove.websocket.v1", "the Foxglove app's"],
)
def test_the_live_view_serves_each_subprotocol(offered: tuple[str, ...]) -> None:
    # Before, a client that offered only foxglove.websocket.v1 got HTTP 400.
    events: list[str] = []
    with _bridge(events) as bridge:
        bridge.forward(_log_sample(7))
        client = FoxgloveClient(bridge.port, subprotocols=offered)
        name = client.name
        try:
            assert client.ws.getsubprotocol() == offered[0]
            client.pump_until(lambda _: LOG_KEY in client.channels)
            assert (client.channels[LOG_KEY]["encoding"], client.channels[LOG_KEY]["schemaName"]) == (
                "protobuf",
                "foxglove.Log",
            )
            client.subscribe(LOG_KEY)
            with _resending(bridge):
                got = client.pump_until(lambda g: len(g) >= 1)
            assert got == [(LOG_KEY, 7, _log_sample(7).payload)]
        finally:
            client.close()
    assert events[0] == f"client {name} connected ({offered[0]})"


def test_a_client_of_foxglove_sdk_v1_1_gets_it_unchanged() -> None:
    # v1.1 advertises the schemas apart from the channels: the relay passes it on as the sdk sends it.
    with _bridge([]) as bridge:
        bridge.forward(_log_sample(7))
        ws = websocket.create_connection(
            f"ws://127.0.0.1:{bridge.port}", subprotocols=["foxglove.sdk.v1.1"], timeout=30
        )
        try:
            assert ws.getsubprotocol() == "foxglove.sdk.v1.1"
            info, advertise = json.loads(ws.recv()), json.loads(ws.recv())
        finally:
            ws.close()
    assert (info["op"], info["name"]) == ("serverInfo", "cuppe")
    assert (advertise["op"], [(sc["name"], sc["encoding"]) for sc in advertise["schemas"]]) == (
        "advertise",
        [("foxglove.Log", "protobuf")],
    )
    assert SUBPROTOCOLS == ("foxglove.sdk.v1.1", "foxglove.sdk.v1", "foxglove.websocket.v1")


def test_a_client_that_offers_no_foxglove_subprotocol_is_refused() -> None:
    events: list[str] = []
    with _bridge(events) as bridge:
        with pytest.raises(websocket.WebSocketBadStatusException, match="400"):
            websocket.create_connection(f"ws://127.0.0.1:{bridge.port}", subprotocols=["chat"], timeout=30)
    assert events == []


@pytest.mark.timeout(180)
def test_cuppe_mission_foxglove_serves_the_mission_while_it_runs(small_mission: SmallMission, tmp_path: Path) -> None:
    port = _free_port()
    mission = subprocess.Popen(
        [
            CUPPE,
            "mission",
            "--map",
            str(small_mission.map),
            "--out",
            str(tmp_path),
            "--tray",
            "3",
            "-q",
            "--foxglove",
            "--port",
            str(port),
            "--realtime",
            "20",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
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
    from cuppe_runtime import launcher as mission

    handed = iter([8765, 8765, 40001])

    class FakeSocket:
        def __init__(self, *a: object) -> None:
            self.port = next(handed)

        def __enter__(self) -> FakeSocket:
            return self

        def __exit__(self, *a: object) -> None:
            pass

        def bind(self, addr: object) -> None:
            pass

        def getsockname(self) -> tuple[str, int]:
            return ("127.0.0.1", self.port)

    monkeypatch.setattr(mission.socket, "socket", FakeSocket)
    assert mission._free_port(avoid=8765) == 40001


WS_CLIENT = Path(__file__).resolve().parent.parent / "js" / "ws-client"
WS_CLIENT_FILES = ("package.json", "package-lock.json")
WS_CLIENT_SCRIPT = "foxglove_client.mjs"
NPM_TIMEOUT_S = 300


def _ws_client_dir() -> Path:
    """Where @foxglove/ws-protocol is installed: one directory per content of the package files,
    under ``$CUPPE_NODE_CACHE`` or ``~/.cache/cuppe-node-reader`` (never in the repository)."""
    h = hashlib.sha256()
    for name in WS_CLIENT_FILES:
        h.update(name.encode() + b"\0" + (WS_CLIENT / name).read_bytes() + b"\0")
    base = os.environ.get("CUPPE_NODE_CACHE") or str(Path.home() / ".cache" / "cuppe-node-reader")
    return Path(base) / f"ws-client-{h.hexdigest()[:16]}"


@pytest.fixture(scope="session")
def foxglove_npm_client() -> tuple[str, Path]:
    """node and the folder where ``foxglove_client.mjs`` runs beside ``@foxglove/ws-protocol`` 0.8
    and ``ws`` (``npm ci`` of tests/js/ws-client, once per machine)."""

    node, npm = shutil.which("node"), shutil.which("npm")
    missing = [name for name, found in (("node", node), ("npm", npm)) if found is None]
    if missing or node is None or npm is None:
        pytest.skip(
            f"the npm client @foxglove/ws-protocol needs node and npm: {' and '.join(missing)} not found on PATH"
        )
    target = _ws_client_dir()
    if not (target / "node_modules").is_dir():
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f"{target.name}.", dir=target.parent))
        try:
            for name in WS_CLIENT_FILES:
                shutil.copyfile(WS_CLIENT / name, tmp / name)
            env = {**os.environ, "npm_config_update_notifier": "false"}
            try:
                proc = subprocess.run(
                    [npm, "ci", "--no-audit", "--no-fund", "--prefer-offline", "--ignore-scripts"],
                    cwd=tmp,
                    env=env,
                    capture_output=True,
                    text=True,
                    timeout=NPM_TIMEOUT_S,
                    stdin=subprocess.DEVNULL,
                )
            except subprocess.TimeoutExpired:
                pytest.skip(
                    f"npm ci of @foxglove/ws-protocol did not finish in {NPM_TIMEOUT_S} s (is the npm registry reachable?)"
                )
            if proc.returncode != 0:
                reason = npm_reason(proc.stderr)
                if any(e in proc.stderr for e in NETWORK_ERRORS):
                    pytest.skip(f"npm cannot reach the registry to install @foxglove/ws-protocol: {reason}")
                pytest.fail(
                    f"npm ci of tests/js/ws-client failed (exit {proc.returncode}): {reason}\n{proc.stderr}",
                    pytrace=False,
                )
            with contextlib.suppress(OSError):  # another session installed it meanwhile: use that one
                os.rename(tmp, target)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    # Copied on every run (it is small): an edit needs no new install. Beside node_modules, its
    # imports resolve from there (ESM does not look at NODE_PATH).
    fd, tmp_script = tempfile.mkstemp(prefix=".foxglove_client.", suffix=".mjs", dir=target)
    os.close(fd)
    shutil.copyfile(WS_CLIENT / WS_CLIENT_SCRIPT, tmp_script)
    os.chmod(tmp_script, 0o644)
    os.replace(tmp_script, target / WS_CLIENT_SCRIPT)
    return node, target


@pytest.mark.timeout(180)
def test_foxglove_s_npm_client_gets_the_map_from_the_live_view(
    foxglove_npm_client: tuple[str, Path], router: Router, small_mission: SmallMission
) -> None:
    # @foxglove/ws-protocol 0.8's FoxgloveClient offers only foxglove.websocket.v1 (HTTP 400 before).
    node, folder = foxglove_npm_client
    port = _free_port()
    with live_view(router, small_mission, port) as (bridge, err):
        proc = subprocess.run(
            [node, WS_CLIENT_SCRIPT, f"ws://127.0.0.1:{port}", "cuppe/_/map/grid", "60"],
            cwd=folder,
            capture_output=True,
            text=True,
            timeout=120,
            stdin=subprocess.DEVNULL,
        )
        assert proc.returncode == 0, proc.stderr
        wait_for(
            lambda: len(err.lines) >= 5, timeout_s=30, what="the bridge to see the client leave"
        )  # 3 lines are live_view's
    got = json.loads(proc.stdout)
    assert (got["subprotocol"], got["server"], got["errors"]) == ("foxglove.websocket.v1", "cuppe", [])
    channels = {ch["topic"]: (ch["encoding"], ch["schemaName"]) for ch in got["channels"]}
    assert channels["cuppe/_/map/grid"] == ("protobuf", "foxglove.Grid") and channels["cuppe/_/map/scene"] == (
        "protobuf",
        "foxglove.SceneUpdate",
    )
    _check_grid(got["topic"], int(got["logTime"]), base64.b64decode(got["data"]))
    lines = err.rest()[3:]
    assert (
        lines[0].endswith(" connected (foxglove.websocket.v1)") and " left (it closed the connection; " in lines[1]
    ), lines
