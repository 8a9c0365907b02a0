"""`cuppe replay`: a log put back on the bus, recorded again, is the same log."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path
from typing import Iterator

import pytest

from cuppe_runtime.replay import Recorded, attachments, first_log_time, metadata, recorded

from .conftest import CUPPE, SmallMission
from .netutil import free_endpoint, wait_for
from .test_cli import error_line


@pytest.fixture()
def router() -> Iterator[str]:
    ep = free_endpoint()
    proc = subprocess.Popen([CUPPE, "router", "--listen", ep], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(0.3)
        yield ep
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def _alive(ep: str, kind: str) -> bool:
    proc = subprocess.run([CUPPE, "status", "--json", "--connect", ep], capture_output=True, text=True, timeout=30)
    return proc.returncode == 0 and any(w["kind"] == kind for w in json.loads(proc.stdout))


def _start_recorder(ep: str, out: Path, *flags: str) -> subprocess.Popen[str]:
    rec = subprocess.Popen([CUPPE, "record", "-o", str(out), "--connect", ep, *flags], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for(lambda: _alive(ep, "recorder"), timeout_s=30, what="the recorder in cuppe status")
    return rec


def _stop(proc: subprocess.Popen[str]) -> str:
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    return out


def _as_tuples(rs: list[Recorded]) -> list[tuple[str, str, bytes | None, int, bytes]]:
    return [(r.key, r.encoding, r.attachment, r.log_time_ns, r.payload) for r in rs]


@pytest.mark.timeout(120)
def test_a_replay_recorded_again_is_the_same_messages_with_the_same_attachments(router: str, small_mission: SmallMission, tmp_path: Path) -> None:
    original = list(recorded(str(small_mission.log)))
    assert len({r.attachment[:16] for r in original if r.attachment}) >= 4  # several publishers, each its own id
    again = tmp_path / "again.mcap"
    rec = _start_recorder(router, again, "--no-map")
    proc = subprocess.run([CUPPE, "replay", str(small_mission.log), "--rate", "0", "--connect", router], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"replayed {len(original)} messages from {small_mission.log}"
    time.sleep(1.0)  # the router forwards the last samples
    _stop(rec)
    copy = list(recorded(str(again)))
    assert _as_tuples(copy) == _as_tuples(original)
    assert metadata(str(again))["cuppe.recorder"]["gaps_total"] == "0"


@pytest.mark.timeout(120)
def test_replay_start_keys_and_loop(router: str, small_mission: SmallMission, tmp_path: Path) -> None:
    log = str(small_mission.log)
    t0 = first_log_time(log)
    assert t0 is not None
    keys = ["cuppe/r1/pose", "cuppe/r1/summary"]
    wanted = _as_tuples([r for r in recorded(log, keys) if r.log_time_ns >= t0 + 30_000_000_000])
    assert 0 < len(wanted) < len(list(recorded(log, keys)))
    again = tmp_path / "loop.mcap"
    rec = _start_recorder(router, again, "--no-map")
    from cuppe_runtime.bus import ZenohOptions, open_bus

    with open_bus(ZenohOptions(connect=(router,))) as bus:
        seen = bus.channel(keys[0])
        replay = subprocess.Popen([CUPPE, "replay", log, "--rate", "0", "--start", "30", "--loop", "-k", keys[0], "-k", keys[1], "--connect", router],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        per_round = sum(1 for k, *_ in wanted if k == keys[0])
        count = [0]

        def two_rounds() -> bool:
            while seen.try_recv() is not None:
                count[0] += 1
            return count[0] > 2 * per_round or replay.poll() is not None

        wait_for(two_rounds, timeout_s=60, what="two rounds of the replay")
    out = _stop(replay)
    assert out.startswith("replayed ") and " rounds" in out
    time.sleep(1.0)
    _stop(rec)
    copy = _as_tuples(list(recorded(str(again))))
    rounds, rest = divmod(len(copy), len(wanted))
    assert rounds >= 2
    # The file orders the rounds' messages by log time, which each round repeats.
    assert sorted(copy) == sorted(wanted * rounds + wanted[:rest])


@pytest.mark.timeout(120)
def test_a_recorder_of_a_replay_gets_the_map_from_the_replay(router: str, small_mission: SmallMission, tmp_path: Path) -> None:
    log = str(small_mission.log)
    replay = subprocess.Popen([CUPPE, "replay", log, "--rate", "1", "--loop", "-k", "cuppe/r1/pose", "--connect", router],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: _alive(router, "replay"), timeout_s=30, what="the replay in cuppe status")
        again = tmp_path / "late.mcap"
        rec = _start_recorder(router, again)
        time.sleep(2.0)
        _stop(rec)
    finally:
        _stop(replay)
    assert metadata(str(again))["cuppe.map"] == metadata(log)["cuppe.map"]
    assert attachments(str(again)) == attachments(log)


def test_replay_bad_logs_are_one_line(tmp_path: Path, small_mission: SmallMission) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(small_mission.log.read_bytes()[:5000])
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(bytes(range(256)) * 8)
    cases = ((tmp_path / "missing.mcap", "no such log"), (tmp_path, "is a directory, not an MCAP log"),
             (cut, "not a readable MCAP log"), (empty, "not a readable MCAP log"), (junk, "not a readable MCAP log"))
    for path, why in cases:
        proc = subprocess.run([CUPPE, "replay", str(path), "--connect", "tcp/127.0.0.1:9"], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"cuppe replay: error: {path}: {why}"), proc.stderr


@pytest.mark.parametrize(("flags", "message"), [
    (["--rate", "-1"], "argument --rate: '-1' must be >= 0"),
    (["--start", "x"], "argument --start: 'x' is not a number"),
    (["-k", "a//b"], "argument -k/--key: 'a//b' is not a valid key expression"),
])
def test_replay_bad_flags(flags: list[str], message: str, small_mission: SmallMission) -> None:
    proc = subprocess.run([CUPPE, "replay", str(small_mission.log), *flags, "--connect", "tcp/127.0.0.1:9"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert error_line(proc.stderr).startswith(f"cuppe replay: error: {message}"), proc.stderr


@pytest.mark.timeout(120)
def test_replaying_nothing_names_only_the_flags_given(router: str, small_mission: SmallMission) -> None:
    log = str(small_mission.log)
    times = [r.log_time_ns for r in recorded(log)]
    span = (max(times) - min(times)) / 1e9
    cases = [
        (["--start", "100000"], f"--start 100000 is past the end: the log's messages span {span:.1f} s"),
        (["-k", "cuppe/nobody/here"], "no message matches -k cuppe/nobody/here"),
        (["--start", "100000", "-k", "cuppe/r1/pose"], "no message matches -k cuppe/r1/pose at or after --start 100000"),
    ]
    for flags, why in cases:
        proc = subprocess.run([CUPPE, "replay", log, "--rate", "0", "--no-map", "--connect", router, *flags],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.splitlines()[-1] == f"replayed 0 messages from {log} ({why})"
