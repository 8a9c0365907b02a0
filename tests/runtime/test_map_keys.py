"""Plain zenoh tools and late joiners (issue 20): the map's keys answer a plain ``get`` with their
latest sample, and ``cuppe echo`` shows live samples unless asked for the cached ones."""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import time
import venv
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh

from cuppe_runtime.bus import ATTACHMENT, Bus, ZenohOptions, open_bus
from cuppe_runtime.scenes import grid_msg, map_scene_msg
from planners.maps import load_map
from planners.pipeline import plan
from tests.helpers import CUPPE, Lines, Router, SmallMission, env_with_endpoint, running_router, wait_for

START_NS = 1_700_000_000_123_456_789
"""The planner's --mission-start: the log time of the map's samples."""


def _plain_session(ep: str) -> zenoh.Session:
    """A zenoh session as any zenoh program opens one: no cuppe code, no zenoh.ext."""
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([ep]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


@pytest.fixture(scope="module")
def planner(small_mission: SmallMission) -> Iterator[str]:
    """A router and a planner of the small map on a free endpoint (the planner's default), up: the endpoint."""
    with running_router() as router:  # the router fixture's, for the whole module
        ep = router.endpoint
        p = subprocess.Popen(
            [CUPPE, "planner", "--map", str(small_mission.map), "--mission-start", str(START_NS)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            env=env_with_endpoint(ep),
        )
        try:
            assert p.stderr is not None
            err = Lines(p.stderr)
            wait_for(lambda: bool(err.lines) or p.poll() is not None, timeout_s=60, what="the planner's ready line")
            assert err.lines and err.lines[0].startswith("cuppe planner: ready on "), err.rest()
            yield ep
        finally:
            p.terminate()
            p.wait(timeout=30)


@pytest.mark.timeout(120)
def test_a_plain_get_of_the_map_keys_returns_their_latest_sample(planner: str, small_mission: SmallMission) -> None:
    grid = load_map(str(small_mission.map))
    expected = {
        "cuppe/_/map/grid": ("foxglove.Grid", grid_msg(grid, START_NS).SerializeToString()),
        "cuppe/_/map/scene": ("foxglove.SceneUpdate", map_scene_msg(plan(grid), START_NS).SerializeToString()),
    }
    with _plain_session(planner) as s:
        # Joined after the planner published: a plain subscriber would never see these samples.
        for key, (schema, payload) in expected.items():
            replies = [r.ok for r in s.get(key, timeout=10) if r.ok is not None]
            assert [(str(r.key_expr), str(r.encoding), r.payload.to_bytes()) for r in replies] == [
                (key, f"application/protobuf;{schema}", payload)
            ]
            att = replies[0].attachment
            assert att is not None
            _, sequence, log_time_ns = ATTACHMENT.unpack(att.to_bytes())
            assert (sequence, log_time_ns) == (1, START_NS)
        # A wildcard reaches both, and nothing else of the map (cuppe/_/map/cups is the stepper's).
        assert sorted(str(r.ok.key_expr) for r in s.get("cuppe/_/map/*", timeout=10) if r.ok is not None) == sorted(
            expected
        )


def _zenoh_cli() -> str:
    """The ``zenoh`` command of the PyPI package zenoh-cli, installed once per machine into a venv
    of its own (``$CUPPE_ZENOH_CLI_CACHE`` or ``~/.cache/cuppe-zenoh-cli``), with the eclipse-zenoh
    this suite runs; skips when it cannot be installed (no registry)."""
    from importlib.metadata import version

    zv = version("eclipse-zenoh")
    target = Path(os.environ.get("CUPPE_ZENOH_CLI_CACHE") or Path.home() / ".cache" / "cuppe-zenoh-cli") / f"zenoh-{zv}"
    exe = target / "bin" / "zenoh"
    if exe.exists():
        return str(exe)
    if target.exists():
        shutil.rmtree(target)  # a half-made one
    venv.create(target, with_pip=True)
    try:
        proc = subprocess.run(
            [
                str(target / "bin" / "python"),
                "-m",
                "pip",
                "install",
                "-q",
                "--disable-pip-version-check",
                "zenoh-cli==0.7.0",
                f"eclipse-zenoh=={zv}",
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
    except subprocess.TimeoutExpired:
        shutil.rmtree(target, ignore_errors=True)
        pytest.skip("pip install zenoh-cli did not finish in 300 s (is PyPI reachable?)")
    if proc.returncode != 0 or not exe.exists():
        shutil.rmtree(target, ignore_errors=True)
        last = (proc.stderr.strip().splitlines() or ["(pip printed nothing on stderr)"])[-1]
        pytest.skip(f"zenoh-cli cannot be installed from PyPI: {last}")
    return str(exe)


@pytest.mark.timeout(600)
def test_the_zenoh_cli_gets_the_map(planner: str, small_mission: SmallMission) -> None:
    zenoh_cli = _zenoh_cli()
    out = subprocess.run(
        [
            zenoh_cli,
            "--mode",
            "client",
            "--connect",
            planner,
            "--cfg",
            "scouting/multicast/enabled:false",
            "get",
            "-s",
            "cuppe/_/map/grid",
            "--decoder",
            "base64",
            "--line",
            "{key} {value}",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    (line,) = out.stdout.splitlines()
    key, value = line.split(" ")
    assert (key, base64.b64decode(value)) == (
        "cuppe/_/map/grid",
        grid_msg(load_map(str(small_mission.map)), START_NS).SerializeToString(),
    )


def _echo(ep: str, *argv: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [CUPPE, "echo", "cuppe/echo/**", "--connect", ep, *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _lines(p: subprocess.Popen[str]) -> list[dict[str, object]]:
    out, err = p.communicate(timeout=30)
    assert p.returncode == 0, err
    return [json.loads(x) for x in out.splitlines()]


@pytest.mark.timeout(120)
def test_echo_shows_live_samples_unless_asked_for_the_latest_or_the_history(router: Router) -> None:
    ep = router.endpoint
    with open_bus(ZenohOptions(connect=(ep,))) as bus:
        cached = bus.publisher("cuppe/echo/pose", "foxglove.PoseInFrame", cache=10)
        for t in range(1, 6):
            cached.put(b"", t)
        # Each echo joins after the five puts; the cached ones are 1..5, the live ones 100 on.
        assert [x["log_time_ns"] for x in _lines(_echo(ep, "--history", "--count", "5"))] == [1, 2, 3, 4, 5]
        assert [x["log_time_ns"] for x in _lines(_echo(ep, "--latest", "--count", "1"))] == [5]
        live = _echo(ep, "--count", "2")
        _put_until_done(bus, live)
        got = _lines(live)
        assert [x["key"] for x in got] == ["cuppe/echo/live"] * 2 and all(
            int(str(x["log_time_ns"])) >= 100 for x in got
        ), got
    both = subprocess.run(
        [CUPPE, "echo", "cuppe/**", "--latest", "--history"], capture_output=True, text=True, timeout=30
    )
    assert both.returncode == 2 and both.stderr.splitlines()[-1].endswith(
        "argument --history: not allowed with argument --latest"
    )


def _put_until_done(bus: Bus, p: subprocess.Popen[str]) -> None:
    """Live samples on ``cuppe/echo/live`` until ``p`` has exited (it subscribed some time after it started)."""
    live = bus.publisher("cuppe/echo/live", "foxglove.PoseInFrame")
    t = 100
    deadline = time.monotonic() + 30
    while p.poll() is None and time.monotonic() < deadline:
        live.put(b"", t)
        t += 1
        time.sleep(0.02)
