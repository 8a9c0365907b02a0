"""Security over the bus: TLS, mutual TLS, user/password, and the safe defaults.

Real processes (``cuppe router``, the workers, the recorder) with certificates that the test makes
itself with openssl: a CA, a router certificate for 127.0.0.1/localhost (subjectAltName), client
certificates, and a second CA whose certificates the router must refuse. The helpers (PKI,
config files, process handling, listening sockets) are in ``tests/helpers.py``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from cuppe_runtime.logs import MissionLog
from cuppe_runtime.pytest_plugin import assert_valid_mission
from tests.helpers import (
    CUPPE,
    TRAY,
    Pki,
    Procs,
    alive_kinds,
    client_config,
    free_endpoint,
    listening,
    make_ca,
    pure_summary,
    router_config,
    small_map,
    strip_timestamp,
    wait_for,
)

pytestmark = pytest.mark.skipif(
    shutil.which("openssl") is None, reason="needs the openssl command to make certificates"
)


# --- fixtures -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TlsRouter:
    endpoint: str
    pki: Pki
    rogue: Pki
    dir: Path
    pid: int


@pytest.fixture(scope="module")
def pkis(tmp_path_factory: pytest.TempPathFactory) -> tuple[Pki, Pki]:
    d = tmp_path_factory.mktemp("pki")
    pki = make_ca(d, "ca").issue("router", server_names=("localhost", "127.0.0.1")).issue("worker")
    rogue = make_ca(d, "rogue-ca").issue("intruder")  # a certificate from another CA
    return pki, rogue


@pytest.fixture(scope="module")
def tls_router(pkis: tuple[Pki, Pki], tmp_path_factory: pytest.TempPathFactory) -> Iterator[TlsRouter]:
    """``cuppe router --zenoh-config router.json5``: mutual TLS on tls/127.0.0.1:<free port>, from the file."""
    pki, rogue = pkis
    d = tmp_path_factory.mktemp("tls-router")
    ep = "tls/" + free_endpoint().split("/", 1)[1]
    conf = router_config(d / "router.json5", pki, [ep])
    ps = Procs(d)
    try:
        router = ps.start([CUPPE, "router", "--zenoh-config", str(conf)], "router")
        port = int(ep.rsplit(":", 1)[1])
        wait_for(
            lambda: router.poll() is not None or ("tcp", "127.0.0.1", port) in listening(router.pid),
            timeout_s=20,
            what="the TLS router",
        )
        assert router.poll() is None, ps.output(router)
        wait_for(lambda: ps.output(router).strip() != "", timeout_s=10, what="the router's first line")
        assert ps.output(router).strip() == f"router listening on {ep}"  # where the file says, not the default
        yield TlsRouter(ep, pki, rogue, d, router.pid)
    finally:
        ps.stop_all()


# --- tests --------------------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_a_mission_over_mutual_tls_is_recorded_whole(tls_router: TlsRouter, procs: Procs, tmp_path: Path) -> None:
    # The router listens where its file says, and only there (no plain TCP beside it).
    port = int(tls_router.endpoint.rsplit(":", 1)[1])
    assert listening(tls_router.pid) == {("tcp", "127.0.0.1", port)}
    conf = client_config(
        tmp_path / "client.json5", tls_router.pki.ca, [tls_router.endpoint], pki=tls_router.pki, cert="worker"
    )
    z = ["--zenoh-config", str(conf)]
    m = str(small_map(tmp_path))
    log = tmp_path / "tls.mcap"
    recorder = procs.start([CUPPE, "record", "-o", str(log), "--until-summary", *z], "record")
    planner = procs.start([CUPPE, "planner", "--map", m, *z], "planner")
    scanner = procs.start([CUPPE, "scanner", "--map", m, *z], "scanner")
    wait_for(
        lambda: (
            alive_kinds(z) >= {"recorder", "planner", "scanner"}
            or any(p.poll() is not None for p in (recorder, planner, scanner))
        ),
        timeout_s=30,
        what="the recorder, planner and scanner over TLS",
    )
    for p in (recorder, planner, scanner):
        assert p.poll() is None, procs.output(p)
    stepper = procs.start([CUPPE, "stepper", "--map", m, "--tray", str(TRAY), *z], "stepper")
    assert procs.wait(stepper, 40, "the stepper") == 0, procs.output(stepper)
    assert procs.wait(recorder, 20, "the recorder") == 0, procs.output(recorder)
    mission = MissionLog.read(str(log))
    assert_valid_mission(mission)
    assert len(mission.poses) > 100
    assert strip_timestamp(mission.summary) == pure_summary(m)  # the mission that runs without any bus


REFUSED = "no zenoh router answered within 1 s"


@pytest.mark.timeout(40)
def test_mutual_tls_refuses_a_client_without_a_certificate_of_its_ca(
    tls_router: TlsRouter, procs: Procs, tmp_path: Path
) -> None:
    ca, ep = tls_router.pki.ca, tls_router.endpoint
    m = str(small_map(tmp_path))
    cases = {
        # no client certificate at all
        "scanner": (client_config(tmp_path / "nocert.json5", ca, [ep]), ["--map", m]),
        # a client certificate signed by another CA
        "record": (
            client_config(tmp_path / "rogue.json5", ca, [ep], pki=tls_router.rogue, cert="intruder"),
            ["-o", str(tmp_path / "r.mcap")],
        ),
        # a good client certificate, but the client does not trust the router's CA
        "planner": (
            client_config(tmp_path / "distrust.json5", tls_router.rogue.ca, [ep], pki=tls_router.pki, cert="worker"),
            ["--map", m],
        ),
    }
    started = {
        cmd: procs.start([CUPPE, cmd, *args, "--zenoh-config", str(conf), "--connect-timeout", "1"], cmd)
        for cmd, (conf, args) in cases.items()
    }
    for cmd, p in started.items():
        assert procs.wait(p, 30, cmd) == 2
        assert procs.output(p).strip().splitlines() == [f"cuppe {cmd}: error: {ep}: {REFUSED}"]
    assert not (tmp_path / "r.mcap").exists()


@pytest.mark.timeout(40)
def test_user_and_password_right_ones_connect_wrong_ones_are_refused(
    pkis: tuple[Pki, Pki], procs: Procs, tmp_path: Path
) -> None:
    pki, _ = pkis
    users = tmp_path / "users.txt"
    users.write_text("robot:s3cret-robot\nplanner:s3cret-planner\n")
    users.chmod(0o600)
    ep = "tls/" + free_endpoint().split("/", 1)[1]
    # TLS with server authentication only (no client certificates): the password is the client's proof.
    router = procs.start(
        [
            CUPPE,
            "router",
            "--zenoh-config",
            str(router_config(tmp_path / "router.json5", pki, [ep], mtls=False, users=users)),
        ],
        "router",
    )
    port = int(ep.rsplit(":", 1)[1])
    wait_for(
        lambda: router.poll() is not None or ("tcp", "127.0.0.1", port) in listening(router.pid),
        timeout_s=20,
        what="the router",
    )
    cases = {
        "right": ("robot", "s3cret-robot"),
        "wrong": ("robot", "s3cret-planner"),
        "unknown": ("intruder", "s3cret-robot"),
        "none": None,
    }
    started = {}
    for name, user in cases.items():
        conf = client_config(tmp_path / f"{name}.json5", pki.ca, [ep], user=user)
        started[name] = procs.start(
            [CUPPE, "status", "--json", "--zenoh-config", str(conf), "--connect-timeout", "1"], name
        )
    for name, p in started.items():
        rc = procs.wait(p, 30, name)
        if name == "right":
            assert rc == 0 and json.loads(procs.output(p)) == [], procs.output(p)
        else:  # refused, to the client as if no router were there
            assert rc == 1
            assert procs.output(p).strip().splitlines() == [f"cuppe status: no router answered at {ep} within 1 s"], (
                name
            )


def _netns_or_none() -> str | None:
    """A network namespace of its own (private loopback), if this machine allows one."""
    if os.geteuid() != 0 or shutil.which("ip") is None:
        return None
    ns = f"cuppe-{os.getpid()}-dflt"
    if subprocess.run(["ip", "netns", "add", ns], capture_output=True, timeout=10).returncode != 0:
        return None
    subprocess.run(["ip", "-n", ns, "link", "set", "lo", "up"], capture_output=True, timeout=10)
    return ns


@pytest.mark.timeout(40)
def test_a_router_without_flags_listens_on_loopback_only(procs: Procs) -> None:
    # The default endpoint (tcp/127.0.0.1:7447, moved by $CUPPE_ZENOH_ENDPOINT to a port of this
    # test run's own): in a network namespace of its own it cannot meet another test's router;
    # without one, only when the port is free.
    from cuppe_runtime.bus_defaults import default_endpoint

    default = default_endpoint()
    port = int(default.rsplit(":", 1)[1])
    assert default == f"tcp/127.0.0.1:{port}"
    ns = _netns_or_none()
    try:
        if ns is None:
            import socket

            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    pytest.skip(f"{default} is in use and no network namespace can be made")
        prefix = ["ip", "netns", "exec", ns] if ns else []
        router = procs.start([*prefix, CUPPE, "router"], "router")
        wait_for(
            lambda: router.poll() is not None or "\n" in procs.output(router),
            timeout_s=20,
            what="the router to say where it listens",
        )
        assert listening(router.pid) == {("tcp", "127.0.0.1", port)}
        assert procs.output(router).strip() == f"router listening on {default}"
    finally:
        procs.stop_all()
        if ns:
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=10)


@pytest.mark.timeout(50)
def test_no_worker_listens_unless_asked(procs: Procs, tmp_path: Path) -> None:
    ep = free_endpoint()
    z = ["--connect", ep]
    router = procs.start([CUPPE, "router", "--listen", ep], "router")
    wait_for(lambda: router.poll() is not None or bool(listening(router.pid)), timeout_s=20, what="the router")
    m = str(small_map(tmp_path))
    workers = {
        "recorder": procs.start([CUPPE, "record", "-o", str(tmp_path / "r.mcap"), *z], "record"),
        "planner": procs.start([CUPPE, "planner", "--map", m, *z], "planner"),
        "scanner": procs.start([CUPPE, "scanner", "--map", m, *z], "scanner"),
        "stepper": procs.start(
            [CUPPE, "stepper", "--map", m, "--realtime", "1", *z], "stepper"
        ),  # a slow mission: it stays up
    }
    asked = free_endpoint()
    listener = procs.start([CUPPE, "scanner", "--map", m, *z, "--listen", asked], "scanner-listen")
    wait_for(
        lambda: alive_kinds(z) >= set(workers) or any(p.poll() is not None for p in workers.values()),
        timeout_s=30,
        what="every worker up",
    )
    wait_for(
        lambda: listener.poll() is not None or bool(listening(listener.pid)),
        timeout_s=20,
        what="the scanner asked to listen",
    )
    for name, p in workers.items():
        assert p.poll() is None, procs.output(p)
        assert listening(p.pid) == set(), name
    host, port = asked.split("/", 1)[1].rsplit(":", 1)
    assert listening(listener.pid) == {("tcp", host, int(port))}  # the check sees a listener where one was asked for
