"""The router and the workers on separate hosts: network namespaces that the test makes itself.

Three hosts joined by one LAN (a bridge in the router's namespace, a veth pair to each other host):

    router host  10.77.0.1  router.example.lan   cuppe router (mutual TLS, tls/10.77.0.1:7447)
    planner host 10.77.0.2                       cuppe planner, cuppe scanner
    robot host   10.77.0.3                       cuppe stepper, cuppe record

Each host has its own loopback and sees the others only through the LAN; the planner and robot
hosts know the router by name (an /etc/hosts of their own, /etc/netns/<ns>/hosts) and check its
certificate for that name. The mission completes over TLS and its recorded summary equals the pure
in-process run's (which the single-machine ``cuppe mission`` equals too: test_mission_e2e).
"""

from __future__ import annotations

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
    Procs,
    alive_kinds,
    client_config,
    listening,
    make_ca,
    pure_summary,
    router_config,
    small_map,
    strip_timestamp,
    wait_for,
)

ROUTER_NAME = "router.example.lan"
SUBNET = "10.77.0"
ADDRESSES = {"router": f"{SUBNET}.1", "planner": f"{SUBNET}.2", "robot": f"{SUBNET}.3"}
PORT = 7447


def _ip(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20)


@dataclass(frozen=True)
class Hosts:
    ns: dict[str, str]
    """host name (router, planner, robot) -> network namespace"""

    def run(self, host: str) -> list[str]:
        return ["ip", "netns", "exec", self.ns[host]]


@pytest.fixture
def hosts() -> Iterator[Hosts]:
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root (ip netns)")
    if shutil.which("ip") is None:
        pytest.skip("no ip command (iproute2)")
    if shutil.which("openssl") is None:
        pytest.skip("needs the openssl command to make certificates")
    tag = f"cuppe-{os.getpid()}"
    ns = {h: f"{tag}-{h}" for h in ADDRESSES}
    made: list[str] = []
    etc = [Path("/etc/netns") / ns[h] for h in ("planner", "robot")]
    etc_made = not Path("/etc/netns").exists()
    try:
        for name in ns.values():
            r = _ip("netns", "add", name)
            if r.returncode != 0:
                pytest.skip(f"ip netns add {name} failed: {r.stderr.strip()}")
            made.append(name)
        r_ns = ns["router"]
        steps = [
            ["-n", r_ns, "link", "set", "lo", "up"],
            ["-n", r_ns, "link", "add", "lan0", "type", "bridge"],
            ["-n", r_ns, "addr", "add", f"{ADDRESSES['router']}/24", "dev", "lan0"],
            ["-n", r_ns, "link", "set", "lan0", "up"],
        ]
        for host in ("planner", "robot"):
            port = f"to-{host}"
            # Both ends made right in their namespaces: nothing appears in the test's own.
            steps += [
                ["link", "add", port, "netns", r_ns, "type", "veth", "peer", "name", "eth0", "netns", ns[host]],
                ["-n", r_ns, "link", "set", port, "master", "lan0"],
                ["-n", r_ns, "link", "set", port, "up"],
                ["-n", ns[host], "link", "set", "lo", "up"],
                ["-n", ns[host], "addr", "add", f"{ADDRESSES[host]}/24", "dev", "eth0"],
                ["-n", ns[host], "link", "set", "eth0", "up"],
            ]
        for step in steps:
            r = _ip(*step)
            if r.returncode != 0:
                pytest.skip(f"ip {' '.join(step)} failed: {r.stderr.strip()}")
        for d in etc:  # ip netns exec mounts /etc/netns/<ns>/hosts over /etc/hosts
            d.mkdir(parents=True, exist_ok=True)
            (d / "hosts").write_text(f"127.0.0.1 localhost\n{ADDRESSES['router']} {ROUTER_NAME}\n")
        yield Hosts(ns)
    finally:
        for name in made:
            _ip("netns", "del", name)
        for d in etc:
            shutil.rmtree(d, ignore_errors=True)
        if etc_made:
            try:
                Path("/etc/netns").rmdir()
            except OSError:  # another test's hosts are in it
                pass


def _netns(pid: int) -> str:
    return os.readlink(f"/proc/{pid}/ns/net")


@pytest.mark.timeout(90)
def test_a_mission_across_three_hosts_over_tls_ends_as_on_one_machine(
    hosts: Hosts, procs: Procs, tmp_path: Path
) -> None:
    pki = make_ca(tmp_path / "pki")
    pki.issue("router", server_names=(ROUTER_NAME, ADDRESSES["router"])).issue("planner-host").issue("robot-host")
    endpoint = f"tls/{ROUTER_NAME}:{PORT}"
    router_conf = router_config(tmp_path / "router.json5", pki, [f"tls/{ADDRESSES['router']}:{PORT}"])
    z = {
        h: [
            "--zenoh-config",
            str(client_config(tmp_path / f"{h}.json5", pki.ca, [endpoint], pki=pki, cert=f"{h}-host")),
        ]
        for h in ("planner", "robot")
    }
    m = str(small_map(tmp_path))
    log = tmp_path / "robot.mcap"

    router = procs.start([*hosts.run("router"), CUPPE, "router", "--zenoh-config", str(router_conf)], "router")
    wait_for(lambda: router.poll() is not None or bool(listening(router.pid)), timeout_s=20, what="the router")
    assert listening(router.pid) == {("tcp", ADDRESSES["router"], PORT)}, procs.output(router)
    recorder = procs.start(
        [*hosts.run("robot"), CUPPE, "record", "-o", str(log), "--until-summary", *z["robot"]], "record"
    )
    planner = procs.start([*hosts.run("planner"), CUPPE, "planner", "--map", m, *z["planner"]], "planner")
    scanner = procs.start([*hosts.run("planner"), CUPPE, "scanner", "--map", m, *z["planner"]], "scanner")
    up = {"recorder", "planner", "scanner"}
    wait_for(
        lambda: (
            alive_kinds(z["robot"], hosts.run("robot")) >= up
            or any(p.poll() is not None for p in (recorder, planner, scanner))
        ),
        timeout_s=40,
        what="the recorder, planner and scanner, seen from the robot host",
    )
    for p in (recorder, planner, scanner):
        assert p.poll() is None, procs.output(p)
    spaces = {
        name: _netns(p.pid)
        for name, p in {"router": router, "planner": planner, "scanner": scanner, "recorder": recorder}.items()
    }
    stepper = procs.start(
        [*hosts.run("robot"), CUPPE, "stepper", "--map", m, "--tray", str(TRAY), *z["robot"]], "stepper"
    )
    assert procs.wait(stepper, 45, "the stepper") == 0, procs.output(stepper)
    assert procs.wait(recorder, 20, "the recorder") == 0, procs.output(recorder)

    # Three hosts indeed, none of them the test's own.
    assert spaces["planner"] == spaces["scanner"]
    assert len({spaces["router"], spaces["planner"], spaces["recorder"], _netns(os.getpid())}) == 4
    mission = MissionLog.read(str(log))
    assert_valid_mission(mission)
    assert strip_timestamp(mission.summary) == pure_summary(m)
