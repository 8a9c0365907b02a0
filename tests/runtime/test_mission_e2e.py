"""End to end: `cuppe mission` as separate processes over a real router on loopback, recorded;
the recorded events equal the pure in-process run's."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

import cuppe_maps
from cuppe_runtime import codec
from cuppe_runtime.cli._summary import summary_lines
from cuppe_runtime.logs import MissionLog, metadata
from cuppe_runtime.messages import cup_msg, pose_msg, state_msg, summary_msg
from cuppe_runtime.pytest_plugin import assert_valid_mission
from planners.maps import load_map
from planners.metrics import CoverageJudge
from planners.mission import (
    CupEvent,
    GridCupSensor,
    LocalRoutes,
    MissionOptions,
    MissionPlan,
    Pose,
    StateChange,
    Summary,
    run_mission,
)
from planners.pipeline import plan
from tests.helpers import Lines, SmallMission, env_with_endpoint, free_endpoint, ready_lines, wait_for

CUPPE = str(Path(sys.executable).with_name("cuppe"))


def strip(msg):  # type: ignore[no-untyped-def]
    msg.ClearField("timestamp")
    return msg.SerializeToString()


def test_json_files_end_with_a_newline(small_mission: SmallMission, tmp_path: Path) -> None:
    text = small_mission.summary_json.read_text()  # cuppe mission --json
    assert text.endswith("}\n") and not text.endswith("\n\n")
    assert json.loads(text)["log"] == str(small_mission.log)
    plan_json = tmp_path / "plan.json"
    done = subprocess.run(
        [CUPPE, "plan", str(small_mission.map), "-q", "--json", str(plan_json)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    text = plan_json.read_text()
    assert text.endswith("}\n") and not text.endswith("\n\n")
    done = subprocess.run([CUPPE, "info", str(small_mission.log), "--json"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.endswith("}\n") and not done.stdout.endswith("\n\n")


@pytest.mark.timeout(240)
def test_distributed_mission_records_what_the_pure_mission_produces(small_mission: SmallMission) -> None:
    m, log, out = small_mission.map, small_mission.log, small_mission.log.parent
    assert out.name == "runs" and log.name.startswith("small-") and log.suffix == ".mcap"

    recorded: dict[str, list[tuple[int, bytes]]] = {}
    with open(log, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(
            topics=["cuppe/r1/pose", "cuppe/r1/cups", "cuppe/r1/state", "cuppe/r1/summary"]
        ):
            recorded.setdefault(channel.topic, []).append(
                (message.log_time, strip(codec.decode(schema.name, message.data)))
            )

    grid = load_map(str(m))
    p = plan(grid)
    opts = MissionOptions(tray=3)
    events = list(
        run_mission(
            MissionPlan.from_plan(p),
            LocalRoutes(p.roadmap),
            GridCupSensor(grid),
            opts,
            coverage=CoverageJudge(p.cspace),
        )
    )
    expected: dict[str, list[tuple[float, bytes]]] = {}
    for e in events:
        if isinstance(e, Pose):
            expected.setdefault("cuppe/r1/pose", []).append((e.t_s, strip(pose_msg(e, 0))))
        elif isinstance(e, CupEvent):
            expected.setdefault("cuppe/r1/cups", []).append((e.t_s, strip(cup_msg(e, 0, "r1"))))
        elif isinstance(e, StateChange):
            expected.setdefault("cuppe/r1/state", []).append((e.t_s, strip(state_msg(e, 0, "r1", 3))))
        elif isinstance(e, Summary):
            expected.setdefault("cuppe/r1/summary", []).append(
                (e.t_s, strip(summary_msg(e, 0, "r1", "small.pgm", "sweep")))
            )
    start = recorded["cuppe/r1/pose"][0][0]
    for topic, exp in expected.items():
        got = recorded[topic]
        assert [d for _, d in got] == [d for _, d in exp], topic
        # log time = mission start + simulated time
        assert [t - start for t, _ in got] == [round(t_s * 1e9) for t_s, _ in exp], topic
    summary = events[-1]
    assert summary.cups_collected == summary.cups_unloaded == summary.cups_reachable
    assert summary.unload_trips == summary.cups_collected // 3


def test_mission_bad_map_is_one_line(tmp_path: Path) -> None:
    proc = subprocess.run(
        [CUPPE, "mission", "--map", str(tmp_path / "nope.pgm"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [f"cuppe mission: error: {tmp_path / 'nope.pgm'}: no such file"]


@pytest.mark.timeout(60)
def test_worker_without_router_names_the_endpoint(tmp_path: Path) -> None:
    proc = subprocess.run(
        [CUPPE, "scanner", "--connect", "tcp/127.0.0.1:9", "--connect-timeout", "1"],
        capture_output=True,
        text=True,
        timeout=50,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "cuppe scanner: error: tcp/127.0.0.1:9: no zenoh router answered within 1 s"
    ]


@pytest.mark.timeout(120)
@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_stopped_mission_leaves_a_finished_log_and_no_worker(
    tmp_path: Path, sig: signal.Signals, status: int
) -> None:
    out = tmp_path / "runs"
    proc = subprocess.Popen(
        [CUPPE, "mission", "--realtime", "300", "-q", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # Past the attached map (the bundled image, 1.2 MB): poses are being written.
    grown = os.path.getsize(cuppe_maps.bundled().with_suffix(".pgm")) + 20_000
    wait_for(
        lambda: any(out.glob("*.mcap")) and next(out.glob("*.mcap")).stat().st_size > grown,
        timeout_s=60,
        what="the log to grow",
    )
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == status, stderr
    log = Path(stdout.strip().splitlines()[-1])
    assert stderr.strip() == f"cuppe mission: stopped by {sig.name}; the log is {log}"
    with open(log, "rb") as f:
        reader = make_reader(f)
        stats = reader.get_summary().statistics  # an indexed, finished file
        assert stats.message_count > 0
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert meta["cuppe.recorder"]["stopped_by"] == "signal"
    ps = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    assert str(log) not in ps and str(out) not in ps  # the recorder (and every worker) is gone


def test_record_bad_key_and_no_router_leave_no_file(tmp_path: Path) -> None:
    out = tmp_path / "r.mcap"
    proc = subprocess.run(
        [CUPPE, "record", "-o", str(out), "-k", "a//b", "--connect-timeout", "1"],
        capture_output=True,
        text=True,
        timeout=50,
    )
    assert proc.returncode == 2
    assert (
        proc.stderr.strip()
        .splitlines()[-1]
        .startswith("cuppe record: error: argument -k/--key: 'a//b' is not a valid key expression: ")
    )
    assert "Traceback" not in proc.stderr
    proc = subprocess.run(
        [CUPPE, "record", "-o", str(out), "--connect", "tcp/127.0.0.1:9", "--connect-timeout", "1"],
        capture_output=True,
        text=True,
        timeout=50,
    )
    assert proc.returncode == 2 and "tcp/127.0.0.1:9: no zenoh router answered within 1 s" in proc.stderr
    assert not out.exists()


def test_mission_out_that_is_a_file(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    proc = subprocess.run([CUPPE, "mission", "--out", str(f)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"cuppe mission: error: {f}: cannot make the folder for the log: File exists"
    ]


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _wait_under_way(proc: subprocess.Popen[str] | subprocess.Popen[bytes], out: Path) -> list[int]:
    """Wait until every worker of the launcher is up (liveliness, on the mission's own router) and
    the log grows by the mission's messages; the workers' pids."""
    wait_for(
        lambda: any("cuppe stepper " in _cmdline(p) for p in _children(proc.pid)),
        timeout_s=60,
        what="the stepper to start",
    )
    stepper = next(_cmdline(p) for p in _children(proc.pid) if "cuppe stepper " in _cmdline(p)).split()
    endpoint = stepper[stepper.index("--connect") + 1]

    def all_up() -> bool:
        st = subprocess.run(
            [CUPPE, "status", "--json", "--connect", endpoint], capture_output=True, text=True, timeout=30
        )
        return st.returncode == 0 and {w["kind"] for w in json.loads(st.stdout)} >= {
            "recorder",
            "planner",
            "scanner",
            "stepper",
        }

    wait_for(all_up, timeout_s=60, what="every worker up")
    wait_for(lambda: any(out.glob("*.mcap")), timeout_s=30, what="the log")
    log = next(out.glob("*.mcap"))
    size = log.stat().st_size
    wait_for(lambda: log.stat().st_size > size + 20_000, timeout_s=60, what="the mission's messages in the log")
    return _children(proc.pid)


@pytest.mark.timeout(120)
def test_a_killed_launcher_leaves_no_worker_and_a_finished_log(tmp_path: Path) -> None:
    out = tmp_path / "runs"
    proc = subprocess.Popen(
        [CUPPE, "mission", "--realtime", "300", "-q", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    workers = _wait_under_way(proc, out)
    assert len(workers) == 4  # recorder, planner, scanner, stepper
    proc.kill()  # SIGKILL: the launcher (and its router) gone without a word
    proc.wait(timeout=30)
    wait_for(lambda: not any(_alive(p) for p in workers), timeout_s=60, what="every worker to stop")
    (log,) = out.glob("*.mcap")
    meta = metadata(str(log))  # indexed and finished: the recorder closed it
    assert meta["cuppe.recorder"]["stopped_by"] == "signal"


def _slow_mission(small_mission: SmallMission, out: Path, summary: Path | None = None) -> subprocess.Popen[str]:
    """``cuppe mission`` of the small map at 120 x real time (slow enough to kill a worker under
    way), its log under ``out``, its summary as JSON in ``summary``."""
    json_args = ["--json", str(summary)] if summary is not None else []
    cmd = [CUPPE, "mission", "--map", str(small_mission.map), "--tray", "3", "-q", "--out", str(out), *json_args]
    return subprocess.Popen([*cmd, "--realtime", "120"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.timeout(180)
@pytest.mark.parametrize("victim", ["scanner", "planner"])
def test_a_killed_scanner_or_planner_is_replaced_and_the_mission_ends_the_same(
    small_mission: SmallMission, tmp_path: Path, victim: str
) -> None:
    out = tmp_path / "runs"
    proc = _slow_mission(small_mission, out, tmp_path / "s.json")
    (pid,) = [p for p in _wait_under_way(proc, out) if f"cuppe {victim} " in _cmdline(p)]
    os.kill(pid, signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=150)
    assert proc.returncode == 0, stderr
    assert (
        f"cuppe mission: the {victim} exited with status -9 during the mission; starting a new one (1 of 3)" in stderr
    )
    got = json.loads((tmp_path / "s.json").read_text())
    want = json.loads(small_mission.summary_json.read_text())
    got.pop("log"), want.pop("log")
    assert got == want  # the same mission as the undisturbed one
    assert_valid_mission(MissionLog.read(stdout.strip().splitlines()[-1]))


@pytest.mark.timeout(180)
def test_a_killed_recorder_is_replaced_by_one_writing_the_next_part(
    small_mission: SmallMission, tmp_path: Path
) -> None:
    out = tmp_path / "runs"
    proc = _slow_mission(small_mission, out, tmp_path / "s.json")
    (pid,) = [p for p in _wait_under_way(proc, out) if "cuppe record " in _cmdline(p)]
    os.kill(pid, signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=150)
    assert proc.returncode == 0, stderr
    log = Path(stdout.strip().splitlines()[-1])
    part2 = log.with_name(log.stem + "-part2.mcap")
    assert (
        f"the recorder exited with status -9 during the mission; the log continues in {part2}; starting a new one (1 of 3)"
        in stderr
    )
    assert f"cuppe mission: recovered {log}: " in stderr
    assert sorted(out.glob("*.mcap")) == sorted([log, part2])
    # Nothing is lost: every sample of every stepper publisher (sequence numbers 1..N) is in one
    # part or the other; the new recorder got from the publishers' caches what the dead one had
    # not written and what was sent while no recorder listened.
    for pub, seqs in _sequences([log, part2]).items():
        assert seqs == set(range(1, max(seqs) + 1)), (pub, sorted(set(range(1, max(seqs) + 1)) - seqs)[:10])
    # Both parts are valid files; read as one (each message once), the mission is whole and
    # equals the undisturbed run's, pose by pose, and ends with its summary.
    assert metadata(str(log))["cuppe.mission"]["part"] == "1" and metadata(str(part2))["cuppe.mission"]["part"] == "2"
    m = MissionLog.read(str(log))
    assert m.parts == [str(log), str(part2)]
    want = json.loads(small_mission.summary_json.read_text())
    assert (
        m.summary is not None
        and m.summary.cups_collected == want["cups_collected"]
        and m.summary.distance_m == want["distance_m"]
    )
    times = [p.t_ns for p in m.poses]
    assert times == sorted(times)
    undisturbed = MissionLog.read(str(small_mission.log)).poses
    assert [(p.t_ns - times[0], p.x, p.y) for p in m.poses] == [
        (p.t_ns - undisturbed[0].t_ns, p.x, p.y) for p in undisturbed
    ]
    assert metadata(str(part2))["cuppe.map"]["attached"] == "true"  # the new recorder asked for the map again
    info = subprocess.run([CUPPE, "info", str(log), "--json"], capture_output=True, text=True, timeout=60)
    d = json.loads(info.stdout)
    assert d["parts"] == [str(log), str(part2)] and d["summary"]["cups_collected"] == want["cups_collected"]


def _sequences(files: list[Path]) -> dict[tuple[str, str], set[int]]:
    """Per (key, publisher id) of the robot's topics, the sequence numbers found in any of the files."""
    out: dict[tuple[str, str], set[int]] = {}
    for f in files:
        with open(f, "rb") as fh:
            for _, channel, msg in make_reader(fh).iter_messages():
                pub = channel.metadata.get("publisher_id")
                if pub and channel.topic.startswith("cuppe/r1/"):
                    out.setdefault((channel.topic, pub), set()).add(msg.sequence)
    return out


@pytest.mark.timeout(120)
def test_a_killed_stepper_ends_the_mission_with_status_1_and_a_finished_log(
    small_mission: SmallMission, tmp_path: Path
) -> None:
    out = tmp_path / "runs"
    proc = _slow_mission(small_mission, out)
    workers = _wait_under_way(proc, out)
    (pid,) = [p for p in workers if "cuppe stepper " in _cmdline(p)]
    os.kill(pid, signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=90)
    assert proc.returncode == 1, stderr
    log = Path(stdout.strip().splitlines()[-1])
    assert (
        stderr.strip().splitlines()[-1]
        == f"cuppe mission: the stepper exited with status -9: (no message); the log is {log}"
    )
    m = MissionLog.read(str(log))  # finished and indexed, with the mission so far
    assert m.summary is None and len(m.poses) > 10
    assert metadata(str(log))["cuppe.recorder"]["stopped_by"] == "signal"
    assert not any(_alive(p) for p in workers)


# --------------------------------------------------------------------------- reaching a mission


@pytest.mark.timeout(180)
def test_a_running_mission_is_reached_without_flags_and_each_worker_says_it_is_ready(
    small_mission: SmallMission, tmp_path: Path
) -> None:
    ep = free_endpoint()  # the default endpoint of every command here, as tcp/127.0.0.1:7447 is outside the tests
    env = env_with_endpoint(ep)
    proc = subprocess.Popen(
        [
            CUPPE,
            "mission",
            "--map",
            str(small_mission.map),
            "--out",
            str(tmp_path / "runs"),
            "--tray",
            "3",
            "--realtime",
            "20",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert proc.stderr is not None
    err = Lines(proc.stderr)
    try:
        wait_for(
            lambda: bool(err.starting("cuppe stepper: ready on ")) or proc.poll() is not None,
            timeout_s=90,
            what="the stepper's ready line",
        )
        status = subprocess.run([CUPPE, "status", "--json"], capture_output=True, text=True, timeout=30, env=env)
        assert status.returncode == 0, status.stderr
        assert sorted(w["kind"] for w in json.loads(status.stdout)) == ["planner", "recorder", "scanner", "stepper"]
        echo = subprocess.run(
            [CUPPE, "echo", "cuppe/r1/state", "--count", "1"], capture_output=True, text=True, timeout=60, env=env
        )
        assert echo.returncode == 0, echo.stderr
        assert json.loads(echo.stdout)["encoding"] == "application/protobuf;cuppe.v1.MissionState"
    finally:
        proc.send_signal(signal.SIGINT)
        # Not communicate(): it would read stderr too, and take its last lines from under err.
        proc.wait(timeout=60)
    assert proc.stdout is not None
    stdout = proc.stdout.read()
    assert proc.returncode == 130
    lines = err.rest()
    log = stdout.strip().splitlines()[-1]
    assert (
        lines[0]
        == f"cuppe mission: router listening on {ep} (cuppe status, cuppe echo and zenoh tools reach it without flags)"
    )
    assert sorted(ln for ln in lines if ": ready on " in ln) == ready_lines(small_mission.map, ep, log, 3)
    assert lines[-1] == f"cuppe mission: stopped by SIGINT; the log is {log}"


@pytest.mark.timeout(180)
def test_a_mission_whose_default_endpoint_is_taken_listens_on_a_free_port_and_says_where(
    small_mission: SmallMission, tmp_path: Path
) -> None:
    import re
    import socket

    with socket.socket() as taken:  # another program on the default port
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        ep = f"tcp/127.0.0.1:{taken.getsockname()[1]}"
        proc = subprocess.run(
            [CUPPE, "mission", "--map", str(small_mission.map), "--out", str(tmp_path / "runs"), "--tray", "3"],
            capture_output=True,
            text=True,
            timeout=170,
            env=env_with_endpoint(ep),
        )
    assert proc.returncode == 0, proc.stderr
    (line,) = [ln for ln in proc.stderr.splitlines() if ln.startswith("cuppe mission: ")]
    assert proc.stderr.startswith(line)  # the first line
    m = re.fullmatch(
        rf"cuppe mission: {re.escape(ep)} is in use; router listening on (tcp/127\.0\.0\.1:\d+) \(reach it with --connect (\S+)\)",
        line,
    )
    assert m is not None, line
    assert m[1] == m[2] != ep
    # The same mission as the fixture's: the same summary, then the log.
    assert proc.stdout.splitlines()[:-1] == summary_lines(json.loads(small_mission.summary_json.read_text()))


@pytest.mark.timeout(180)
def test_mission_listen_puts_the_router_there(small_mission: SmallMission, tmp_path: Path) -> None:
    ep = free_endpoint()
    proc = subprocess.run(
        [
            CUPPE,
            "mission",
            "--map",
            str(small_mission.map),
            "--out",
            str(tmp_path / "runs"),
            "--tray",
            "3",
            "--listen",
            ep,
        ],
        capture_output=True,
        text=True,
        timeout=170,
    )
    assert proc.returncode == 0, proc.stderr
    assert [ln for ln in proc.stderr.splitlines() if ln.startswith("cuppe mission: ")] == [
        f"cuppe mission: router listening on {ep} (reach it with --connect {ep})"
    ]
    log = proc.stdout.strip().splitlines()[-1]
    assert sorted(ln for ln in proc.stderr.splitlines() if ": ready on " in ln) == ready_lines(
        small_mission.map, ep, log, 3
    )
    assert metadata(log)["cuppe.recorder"]["stopped_by"] == "summary"


def test_mission_listen_on_a_taken_port_or_not_tcp_is_one_line(tmp_path: Path) -> None:
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        ep = f"tcp/127.0.0.1:{taken.getsockname()[1]}"
        proc = subprocess.run(
            [CUPPE, "mission", "--out", str(tmp_path / "runs"), "--listen", ep],
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"cuppe mission: error: --listen: {ep} is in use by another process; give another port, or 0 for a free one"
    ]
    assert not list((tmp_path / "runs").glob("*.mcap"))
    proc = subprocess.run(
        [CUPPE, "mission", "--out", str(tmp_path / "runs"), "--listen", "udp/127.0.0.1:7447"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "cuppe mission: error: --listen: 'udp/127.0.0.1:7447': the mission's router listens on tcp/<host>:<port> (its workers connect there)"
    ]
