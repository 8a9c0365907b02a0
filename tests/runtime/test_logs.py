"""Reading logs back: the replay API, MissionLog and assert_valid_mission, `cuppe info`, the map
the log carries, and the pytest plugin."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import select
import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2
from mcap.writer import Writer

from cuppe_runtime.logs import LogError, MissionLog, Pose, messages, metadata
from cuppe_runtime.pytest_plugin import assert_valid_mission
from planners.maps import load_map
from schemas.cuppe.v1 import mission_pb2
from tests.helpers import CUPPE, Router, SmallMission, wait_for


def test_messages_are_decoded_in_log_time_order_and_filtered_by_key(small_mission: SmallMission) -> None:
    got = list(messages(str(small_mission.log)))
    times = [t for _, t, _ in got]
    assert times == sorted(times)
    assert {k for k, _, _ in got} == {
        "cuppe/r1/pose",
        "cuppe/r1/cups",
        "cuppe/r1/state",
        "cuppe/r1/summary",
        "cuppe/r1/log",
        "cuppe/r1/tf",
        "cuppe/r1/scene",
        "cuppe/_/map/grid",
        "cuppe/_/map/scene",
        "cuppe/_/map/cups",
    }
    kinds = {k: type(m).DESCRIPTOR.full_name for k, _, m in got}
    assert kinds["cuppe/r1/summary"] == "cuppe.v1.MissionSummary" and kinds["cuppe/r1/pose"] == "foxglove.PoseInFrame"
    assert isinstance(next(m for k, _, m in got if k == "cuppe/r1/summary"), mission_pb2.MissionSummary)
    some = list(messages(str(small_mission.log), ["cuppe/*/summary", "cuppe/r1/cups"]))
    assert {k for k, _, _ in some} == {"cuppe/r1/summary", "cuppe/r1/cups"}
    assert len(some) == sum(1 for k, _, _ in got if k in ("cuppe/r1/summary", "cuppe/r1/cups"))
    assert list(messages(str(small_mission.log), "cuppe/r2/**")) == []


def test_unknown_schemas_are_built_from_the_file_and_raw_channels_give_bytes(tmp_path: Path) -> None:
    fd = descriptor_pb2.FileDescriptorProto(name="other/thing.proto", package="other", syntax="proto3")
    msg = fd.message_type.add(name="Thing")
    msg.field.add(
        name="a",
        number=1,
        type=descriptor_pb2.FieldDescriptorProto.TYPE_INT32,
        label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL,
    )
    fds = descriptor_pb2.FileDescriptorSet(file=[fd]).SerializeToString()
    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("other.Thing", "protobuf", fds)
        thing = w.register_channel("foreign/thing", "protobuf", sid)
        raw = w.register_channel("foreign/raw", "text/plain", 0)
        w.add_message(thing, log_time=20, data=b"\x08\x07", publish_time=20)
        w.add_message(raw, log_time=10, data=b"hello", publish_time=10)
        w.finish()
    (k1, t1, m1), (k2, t2, m2) = messages(str(path), "foreign/**")
    assert (k1, t1, m1) == ("foreign/raw", 10, b"hello")
    assert (k2, t2, m2.a, type(m2).DESCRIPTOR.full_name) == ("foreign/thing", 20, 7, "other.Thing")


@pytest.mark.parametrize("content", [b"", b"hello, not an mcap", b"\x89MCAP0\r\n" + bytes(50)])
def test_a_file_that_is_no_log_is_a_log_error(tmp_path: Path, content: bytes) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(content)
    with pytest.raises(LogError, match="bad.mcap: not a readable MCAP log"):
        list(messages(str(bad)))
    with pytest.raises(LogError, match="no such log"):
        list(messages(str(tmp_path / "missing.mcap")))
    with pytest.raises(LogError, match="is a directory"):
        metadata(str(tmp_path))


def test_the_log_carries_its_map_and_options_and_the_mission_is_valid(small_mission: SmallMission) -> None:
    log = MissionLog.read(str(small_mission.log))
    original = load_map(str(small_mission.map))
    g = log.map()
    assert g is not None
    assert (
        np.array_equal(g.free, original.free)
        and np.array_equal(g.cups_m, original.cups_m)
        and np.array_equal(g.stations_m, original.stations_m)
    )
    assert log.metadata["cuppe.map"]["files"] == "small.pgm"
    assert log.options("mission_options")["tray"] == 3 and log.options("plan_options")["robot_radius_m"] == 0.4
    summary = json.loads(small_mission.summary_json.read_text())
    assert log.summary.distance_m == pytest.approx(summary["distance_m"], abs=1e-9)
    assert len(log.poses) > 100 and abs(log.path_length_m - log.summary.distance_m) < 1e-6 * log.summary.distance_m
    assert_valid_mission(log)


def test_assert_valid_mission_names_what_broke(small_mission: SmallMission) -> None:
    log = MissionLog.read(str(small_mission.log))
    fast = dataclasses.replace(
        log, poses=[log.poses[0], dataclasses.replace(log.poses[1], t_ns=log.poses[0].t_ns + 1)] + log.poses[2:]
    )
    with pytest.raises(AssertionError, match="faster than 5 km/h"):
        assert_valid_mission(fast)
    lost = dataclasses.replace(log, cups=[c for c in log.cups if c.kind != c.UNLOADED])
    with pytest.raises(AssertionError, match="the cups collected are not the cups unloaded"):
        assert_valid_mission(lost)
    x, y = log.poses[-1].x, log.poses[-1].y
    away = dataclasses.replace(log, poses=log.poses + [Pose(log.poses[-1].t_ns + 10**12, x + 0.3, y, 0.0)])
    with pytest.raises(AssertionError, match="the mission ends 0.30 m from the nearest station"):
        assert_valid_mission(away, tolerance_m=1e-6)
    unfinished = dataclasses.replace(log, summary=None)
    with pytest.raises(AssertionError, match="no mission summary for robot r1"):
        assert_valid_mission(unfinished)


def test_cuppe_info_text_and_json(small_mission: SmallMission) -> None:
    proc = subprocess.run([CUPPE, "info", str(small_mission.log), "--json"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    counts = {c["key"]: c["messages"] for c in d["channels"]}
    poses = sum(1 for k, _, _ in messages(str(small_mission.log), "cuppe/r1/pose"))
    assert counts["cuppe/r1/pose"] == poses and counts["cuppe/r1/summary"] == 1
    assert d["messages"] == sum(counts.values())
    assert [a["name"] for a in d["attachments"]] == ["small.pgm"]
    summary = json.loads(small_mission.summary_json.read_text())
    assert (
        d["summary"]["cups_collected"] == summary["cups_collected"]
        and d["summary"]["unload_trips"] == summary["unload_trips"]
    )
    assert d["span_s"] == pytest.approx(summary["sim_duration_s"], abs=1e-6)
    text = subprocess.run([CUPPE, "info", str(small_mission.log)], capture_output=True, text=True, timeout=60).stdout
    assert f"cuppe/r1/pose{' ' * (32 - len('cuppe/r1/pose'))} {poses:>8d}  foxglove.PoseInFrame" in text


def test_cuppe_info_bad_logs_are_one_line(tmp_path: Path, small_mission: SmallMission) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(small_mission.log.read_bytes()[:5000])
    for path, why in (
        (tmp_path / "missing.mcap", "no such log"),
        (tmp_path, "is a directory, not an MCAP log"),
        (cut, "not a readable MCAP log"),
    ):
        proc = subprocess.run([CUPPE, "info", str(path)], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"cuppe info: error: {path}: {why}"), proc.stderr


def test_the_pytest_plugin_offers_the_fixtures(tmp_path: Path, small_mission: SmallMission) -> None:
    (tmp_path / "test_user.py").write_text(
        "def test_run(cuppe_logs, mission_log, assert_valid_mission):\n"
        "    (path,) = cuppe_logs\n"
        "    log = mission_log(path)\n"
        "    assert_valid_mission(log)\n"
        "    assert log.summary.cups_collected == log.summary.cups_reachable\n"
    )
    pytest_exe = str(Path(CUPPE).with_name("pytest"))
    proc = subprocess.run(
        [
            pytest_exe,
            "-q",
            "-p",
            "no:cacheprovider",
            "--cuppe-log",
            str(small_mission.log),
            str(tmp_path / "test_user.py"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "1 passed" in proc.stdout


@contextlib.contextmanager
def recorder_without_planner(router: Router, out: Path, map_wait_s: float) -> Iterator[subprocess.Popen[str]]:
    """``cuppe record -o out`` on ``router``, with no planner; stopped (SIGTERM) if still running at the end."""
    rec = subprocess.Popen(
        [CUPPE, "record", "-o", str(out), "--connect", router.endpoint, "--map-wait", f"{map_wait_s:g}"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        yield rec
    finally:
        if rec.poll() is None:
            rec.terminate()
            rec.wait(timeout=30)


@pytest.mark.timeout(60)
def test_a_recorder_without_a_planner_says_why_the_log_has_no_map(router: Router, tmp_path: Path) -> None:
    import signal
    import time

    out = tmp_path / "r.mcap"
    with recorder_without_planner(router, out, 0.5) as rec:
        assert rec.stderr is not None
        # It says on stderr when it gives up on the map (past --map-wait), however long that takes.
        line, deadline = "", time.monotonic() + 60
        while not line.startswith("cuppe record:") or line.startswith("cuppe record: ready on "):
            ready, _, _ = select.select([rec.stderr], [], [], max(0.0, deadline - time.monotonic()))
            assert ready, "no word from the recorder about the map"
            line = rec.stderr.readline()
            assert line, f"the recorder ended (exit status {rec.poll()})"
        assert line.startswith("cuppe record: no map attached: no planner answered within 0.5 s"), line
        rec.send_signal(signal.SIGINT)
        assert rec.wait(timeout=30) == 0, rec.stderr.read()
    meta = metadata(str(out))
    assert meta["cuppe.map"]["attached"] == "false"
    assert meta["cuppe.map"]["reason"].startswith("no planner answered within 0.5 s")
    assert MissionLog.read(str(out)).map() is None


@pytest.mark.timeout(90)
def test_a_recorder_stopped_while_it_waits_for_the_map_says_so(router: Router, tmp_path: Path) -> None:
    import signal

    out = tmp_path / "r.mcap"
    with recorder_without_planner(router, out, 60) as rec:
        wait_for(out.exists, what="the recorder's file")
        rec.send_signal(signal.SIGINT)
        assert rec.wait(timeout=30) == 0, rec.stderr.read() if rec.stderr else ""
    meta = metadata(str(out))
    assert meta["cuppe.map"] == {"attached": "false", "reason": "stopped before a planner answered"}


@pytest.mark.timeout(90)
def test_status_lists_the_workers_and_echo_prints_json_lines(router: Router, small_mission: SmallMission) -> None:
    import time

    from cuppe_runtime.bus import ZenohOptions, open_bus

    ep = router.endpoint
    scanner = None
    try:
        scanner = subprocess.Popen(
            [CUPPE, "scanner", "--map", str(small_mission.map), "--connect", ep],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )

        def status() -> list[dict[str, str]]:
            proc = subprocess.run(
                [CUPPE, "status", "--json", "--connect", ep], capture_output=True, text=True, timeout=30
            )
            assert proc.returncode == 0, proc.stderr
            return json.loads(proc.stdout)

        wait_for(lambda: [w["kind"] for w in status()] == ["scanner"], timeout_s=30, what="the scanner in cuppe status")
        (w,) = status()
        assert w["key"] == f"cuppe/_/alive/scanner/{w['id']}" and w["id"].startswith(f"{scanner.pid}-")
        echo = subprocess.Popen(
            [CUPPE, "echo", "cuppe/test/**", "--count", "2", "--connect", ep],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        with open_bus(ZenohOptions(connect=(ep,))) as bus:
            known = bus.publisher("cuppe/test/summary", "cuppe.v1.MissionSummary")
            foreign = bus.publisher("cuppe/test/raw", "x.Unknown")
            summary = mission_pb2.MissionSummary(cups_collected=7).SerializeToString()
            while echo.poll() is None:  # until echo has seen two
                known.put(summary, 123)
                foreign.put(b"12345", 456)
                time.sleep(0.05)
        out, err = echo.communicate(timeout=30)
        assert echo.returncode == 0, err
        lines = [json.loads(x) for x in out.splitlines()]
        assert len(lines) == 2
        by_key = {x["key"]: x for x in lines}
        assert set(by_key) == {"cuppe/test/summary", "cuppe/test/raw"}
        assert by_key["cuppe/test/summary"]["message"]["cups_collected"] == 7
        assert by_key["cuppe/test/summary"]["log_time_ns"] == 123
        assert by_key["cuppe/test/raw"] == {
            "key": "cuppe/test/raw",
            "log_time_ns": 456,
            "encoding": "application/protobuf;x.Unknown",
            "size": 5,
        }
    finally:
        if scanner is not None:
            scanner.terminate()
            scanner.wait(timeout=30)
    bad = subprocess.run([CUPPE, "echo", "a//b", "--connect", ep], capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert bad.stderr.splitlines()[-1].startswith(
        "cuppe echo: error: argument KEYEXPR: 'a//b' is not a valid key expression"
    )


def test_a_log_is_read_from_a_path_as_from_its_text() -> None:
    """Every reader takes a pathlib.Path as well as a str, and reads the same."""
    from cuppe_runtime.logs import attachments, log_span, mission_start, parts, recorded

    golden = Path(__file__).resolve().parents[1] / "data" / "golden" / "sweep-tray3.mcap"
    by_text, by_path = MissionLog.read(str(golden)), MissionLog.read(golden)
    assert by_path.path == by_text.path == str(golden)
    assert by_path.poses == by_text.poses and by_path.summary == by_text.summary
    assert parts(golden) == parts(str(golden)) == [str(golden)]
    assert [k for k, _, _ in messages(golden)] == [k for k, _, _ in messages(str(golden))]
    assert [k for k, _, _ in messages([golden])] == [k for k, _, _ in messages(str(golden))]
    assert metadata(golden) == metadata(str(golden)) and attachments(golden) == attachments(str(golden))
    assert log_span(golden) == log_span(str(golden)) and mission_start(golden) == mission_start(str(golden))
    assert len(list(recorded(golden))) == len(list(recorded(str(golden)))) > 0
