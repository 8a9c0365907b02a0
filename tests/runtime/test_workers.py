"""The workers started by hand, as the README shows: each says when it is ready (what it serves,
for which map, where), the stepper prints the mission's summary, and Ctrl-C stops it cleanly."""

from __future__ import annotations

import json
import re
import signal
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from cuppe_runtime.cli._summary import summary_lines
from tests.helpers import CUPPE, Lines, Router, SmallMission, env_with_endpoint, ready_lines, wait_for


class Started:
    """Processes started by a test, each with its stderr's lines; stopped (SIGINT) at the end."""

    def __init__(self, env: dict[str, str]) -> None:
        self.env = env
        self.procs: list[tuple[subprocess.Popen[str], Lines]] = []

    def start(self, *argv: str) -> tuple[subprocess.Popen[str], Lines]:
        p = subprocess.Popen([CUPPE, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=self.env)
        assert p.stderr is not None
        pair = (p, Lines(p.stderr))
        self.procs.append(pair)
        return pair

    def alive(self, kind: str) -> bool:
        st = subprocess.run([CUPPE, "status", "--json"], capture_output=True, text=True, timeout=30, env=self.env)
        return st.returncode == 0 and kind in {w["kind"] for w in json.loads(st.stdout)}

    @staticmethod
    def interrupt(p: subprocess.Popen[str]) -> str:
        """Ctrl-C; its stdout once it has exited (its stderr is its :class:`Lines`')."""
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
        assert p.stdout is not None
        return p.stdout.read()

    def stop_all(self) -> None:
        for p, _ in reversed(self.procs):
            if p.poll() is None:
                self.interrupt(p)


@pytest.fixture
def started(router: Router) -> Iterator[Started]:
    s = Started(
        env_with_endpoint(router.endpoint)
    )  # no flags below: every command takes the router's endpoint as its default
    try:
        yield s
    finally:
        s.stop_all()


@pytest.mark.timeout(240)
def test_workers_by_hand_say_they_are_ready_and_the_stepper_prints_the_summary_and_stops_cleanly(
    started: Started, small_mission: SmallMission
) -> None:
    ep, m = started.env["CUPPE_ZENOH_ENDPOINT"], str(small_mission.map)

    # A stepper before any planner waits for the plan; Ctrl-C stops it, saying so, with 130.
    early, early_err = started.start("stepper", "--map", m, "--tray", "3")
    wait_for(lambda: started.alive("stepper"), timeout_s=30, what="the stepper in cuppe status")
    out = started.interrupt(early)
    assert (early.returncode, out, early_err.rest()) == (
        130,
        "",
        ["cuppe stepper: stopped by SIGINT before the mission began; no summary"],
    )

    expected = {ln.split(":", 1)[0]: ln for ln in ready_lines(small_mission.map, ep, "-", 3)}
    planner, planner_err = started.start("planner", "--map", m)
    scanner, scanner_err = started.start("scanner", "--map", m)
    quiet, quiet_err = started.start("scanner", "--map", m, "-q")
    wait_for(
        lambda: bool(planner_err.lines and scanner_err.lines),
        timeout_s=60,
        what="the planner's and the scanner's ready lines",
    )
    assert planner_err.lines == [expected["cuppe planner"]]
    assert scanner_err.lines == [expected["cuppe scanner"]]

    # The whole mission: the summary table cuppe mission prints, the same mission's.
    stepper = subprocess.run(
        [CUPPE, "stepper", "--map", m, "--tray", "3"], capture_output=True, text=True, timeout=120, env=started.env
    )
    assert stepper.returncode == 0, stepper.stderr
    assert stepper.stdout.splitlines() == summary_lines(json.loads(small_mission.summary_json.read_text()))
    assert stepper.stderr.splitlines() == [expected["cuppe stepper"]]

    # Ctrl-C in the middle of a mission: one line, no summary, no traceback, 130.
    slow, slow_err = started.start("stepper", "--map", m, "--tray", "3", "--realtime", "5")
    wait_for(lambda: bool(slow_err.lines), timeout_s=60, what="the stepper's ready line")
    out = started.interrupt(slow)
    assert (slow.returncode, out) == (130, "")
    lines = slow_err.rest()
    assert lines[0] == expected["cuppe stepper"] and len(lines) == 2, lines
    assert re.fullmatch(r"cuppe stepper: stopped by SIGINT after \d+\.\d min simulated; no summary", lines[1]), lines[1]

    started.stop_all()
    assert quiet.returncode == 0 and quiet_err.rest() == []
    assert planner.returncode == scanner.returncode == 0


@pytest.mark.timeout(240)
def test_a_stepper_runs_the_planner_plan_without_map_and_refuses_another_map_or_task(
    started: Started, small_mission: SmallMission, tmp_path: Path
) -> None:
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

    from cuppe_runtime.bus import Received, ZenohOptions, open_bus
    from cuppe_runtime.plan_check import map_sha256_of
    from planners.buildings import generate_building
    from planners.maps import load_map, write_pgm
    from schemas.cuppe.v1 import mission_pb2

    ep, m = started.env["CUPPE_ZENOH_ENDPOINT"], str(small_mission.map)
    other = tmp_path / "other.pgm"
    write_pgm(other, generate_building(400, 200, cups=5, seed=8))
    planner, planner_err = started.start("planner", "--map", m)
    started.start("scanner", "--map", m)
    wait_for(lambda: bool(planner_err.lines), timeout_s=60, what="the planner's ready line")

    def stepper(*argv: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [CUPPE, "stepper", "--robot", "r7", "--tray", "3", *argv],
            capture_output=True,
            text=True,
            timeout=120,
            env=started.env,
        )

    # Another map, another task, another outline: exit 2, one line naming both sides, nothing run.
    mine, theirs = map_sha256_of(str(other))[:12], map_sha256_of(m)[:12]
    head = "cuppe stepper: error: the planner's plan is not the one asked for: "
    for argv, says in [
        (
            ["--map", str(other)],
            f"--map {other} (sha256 {mine}), but the planner planned the map small.pgm (sha256 {theirs})",
        ),
        (["--task", "cups"], "--task cups, but the planner planned task sweep"),
        (
            ["--map", m, "--outline", "octagon", "--turn-cost", "0"],
            "--turn-cost 0, but the planner planned turn cost 0.5 m; --outline octagon, but the planner planned outline auto",
        ),
    ]:
        refused = stepper(*argv)
        assert (refused.returncode, refused.stdout, refused.stderr.splitlines()) == (2, "", [head + says]), argv

    # A stepper under way answers a plain get of cuppe/_/map/cups: the cups still on the floor.
    slow, slow_err = started.start("stepper", "--robot", "r8", "--realtime", "1")
    wait_for(lambda: bool(slow_err.lines), timeout_s=60, what="the stepper's ready line")
    with open_bus(ZenohOptions(connect=(ep,))) as bus:
        (reply,) = [r.ok for r in bus.session.get("cuppe/_/map/cups", timeout=10) if r.ok is not None]
    assert (str(reply.key_expr), str(reply.encoding)) == (
        "cuppe/_/map/cups",
        "application/protobuf;foxglove.SceneUpdate",
    )
    cups = SceneUpdate()
    cups.ParseFromString(reply.payload.to_bytes())
    n = len(load_map(m).cups_m)
    assert {e.id for e in cups.entities} <= {f"cup/{i}" for i in range(n)} and len(cups.entities) >= n - 1, (
        cups.entities
    )
    started.interrupt(slow)

    # No --map: the planner's map and options; the ready line and the summary name them.
    with open_bus(ZenohOptions(connect=(ep,))) as bus:
        summaries = bus.channel("cuppe/r7/summary")
        ran = stepper()
        assert ran.returncode == 0, ran.stderr
        got: list[Received] = []

        def summary_came() -> bool:
            s = summaries.try_recv()
            if s is not None:
                got.append(s)
            return bool(got)

        wait_for(summary_came, timeout_s=30, what="the summary on cuppe/r7/summary")
    assert ran.stdout.splitlines() == summary_lines(json.loads(small_mission.summary_json.read_text()))
    (line,) = ran.stderr.splitlines()
    assert (
        line.startswith(f"cuppe stepper: ready on {ep}: robot r7, publishing cuppe/r7/pose, ")
        and " for small.pgm (" in line
    )
    assert line.endswith(", task sweep, tray 3)")
    summary = mission_pb2.MissionSummary()
    summary.ParseFromString(got[-1].payload)
    assert (summary.robot, summary.map, summary.task) == ("r7", "small.pgm", "sweep")
