"""`cuppe replay`: a log put back on the bus, recorded again, is the same log."""

from __future__ import annotations

import re
import signal
import subprocess
from pathlib import Path

import pytest

from cuppe_runtime.logs import Recorded, attachments, first_log_time, metadata, recorded
from tests.helpers import CUPPE, Router, SmallMission, alive, error_line, logged_so_far, wait_for


def _start_recorder(ep: str, out: Path, *flags: str) -> subprocess.Popen[str]:
    rec = subprocess.Popen(
        [CUPPE, "record", "-o", str(out), "--connect", ep, *flags],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    wait_for(lambda: alive(ep, "recorder"), timeout_s=30, what="the recorder in cuppe status")
    return rec


def _wait_recorded(out: Path, n: int) -> None:
    """Until the recorder has written ``n`` messages to ``out`` (it ends a chunk every second)."""
    wait_for(lambda: logged_so_far(out).messages >= n, timeout_s=30, what=f"{n} messages in {out.name}", poll_s=0.1)


def _stop(proc: subprocess.Popen[str]) -> str:
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    return out


def _as_tuples(rs: list[Recorded]) -> list[tuple[str, str, bytes | None, int, bytes]]:
    return [(r.key, r.encoding, r.attachment, r.log_time_ns, r.payload) for r in rs]


@pytest.mark.timeout(120)
def test_a_replay_recorded_again_is_the_same_messages_with_the_same_attachments(
    router: Router, small_mission: SmallMission, tmp_path: Path
) -> None:
    original = list(recorded(str(small_mission.log)))
    assert len({r.attachment[:16] for r in original if r.attachment}) >= 4  # several publishers, each its own id
    again = tmp_path / "again.mcap"
    rec = _start_recorder(router.endpoint, again, "--no-map")
    proc = subprocess.run(
        [CUPPE, "replay", str(small_mission.log), "--rate", "0", "--connect", router.endpoint],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"replayed {len(original)} messages from {small_mission.log}"
    # Not a terminal: no status line while it runs (it takes less than 10 s), the last one at the end.
    start, end = first_log_time(str(small_mission.log)), original[-1].log_time_ns
    span_s = (end - start) / 1e9
    assert proc.stderr == f"cuppe replay: [done] {span_s:.1f} / {span_s:.1f} s, rate max, {len(original):,} messages\n"
    _wait_recorded(again, len(original))  # the router forwards the last samples
    _stop(rec)
    copy = list(recorded(str(again)))
    assert _as_tuples(copy) == _as_tuples(original)
    assert metadata(str(again))["cuppe.recorder"]["gaps_total"] == "0"


@pytest.mark.timeout(120)
def test_replay_start_keys_and_loop(router: Router, small_mission: SmallMission, tmp_path: Path) -> None:
    log = str(small_mission.log)
    t0 = first_log_time(log)
    assert t0 is not None
    keys = ["cuppe/r1/pose", "cuppe/r1/summary"]
    wanted = _as_tuples([r for r in recorded(log, keys) if r.log_time_ns >= t0 + 30_000_000_000])
    assert 0 < len(wanted) < len(list(recorded(log, keys)))
    again = tmp_path / "loop.mcap"
    rec = _start_recorder(router.endpoint, again, "--no-map")
    from cuppe_runtime.bus import ZenohOptions, open_bus

    with open_bus(ZenohOptions(connect=(router.endpoint,))) as bus:
        seen = bus.channel(keys[0])
        replay = subprocess.Popen(
            [
                CUPPE,
                "replay",
                log,
                "--rate",
                "0",
                "--start",
                "30",
                "--loop",
                "-k",
                keys[0],
                "-k",
                keys[1],
                "--connect",
                router.endpoint,
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        per_round = sum(1 for k, *_ in wanted if k == keys[0])
        count = [0]

        def two_rounds() -> bool:
            while seen.try_recv() is not None:
                count[0] += 1
            return count[0] > 2 * per_round or replay.poll() is not None

        wait_for(two_rounds, timeout_s=60, what="two rounds of the replay")
    out = _stop(replay)
    said = re.fullmatch(r"replayed (\d+) messages from \S+ in \d+ rounds\n", out)
    assert said is not None, out
    _wait_recorded(again, int(said[1]))  # every message the replay says it put
    _stop(rec)
    copy = _as_tuples(list(recorded(str(again))))
    assert len(copy) == int(said[1])
    rounds, rest = divmod(len(copy), len(wanted))
    assert rounds >= 2
    # The file orders the rounds' messages by log time, which each round repeats.
    assert sorted(copy) == sorted(wanted * rounds + wanted[:rest])


@pytest.mark.timeout(120)
def test_a_recorder_of_a_replay_gets_the_map_from_the_replay(
    router: Router, small_mission: SmallMission, tmp_path: Path
) -> None:
    log = str(small_mission.log)
    replay = subprocess.Popen(
        [CUPPE, "replay", log, "--rate", "1", "--loop", "-k", "cuppe/r1/pose", "--connect", router.endpoint],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wait_for(lambda: alive(router.endpoint, "replay"), timeout_s=30, what="the replay in cuppe status")
        again = tmp_path / "late.mcap"
        rec = _start_recorder(router.endpoint, again)
        # The map's record is written once its files are (the poses of the loop end the chunks).
        wait_for(
            lambda: "cuppe.map" in logged_so_far(again).metadata,
            timeout_s=30,
            what="the map in the recorder's file",
            poll_s=0.1,
        )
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
    cases = (
        (tmp_path / "missing.mcap", "no such log"),
        (tmp_path, "is a directory, not an MCAP log"),
        (cut, "not a readable MCAP log"),
        (empty, "not a readable MCAP log"),
        (junk, "not a readable MCAP log"),
    )
    for path, why in cases:
        proc = subprocess.run(
            [CUPPE, "replay", str(path), "--connect", "tcp/127.0.0.1:9"], capture_output=True, text=True, timeout=60
        )
        assert proc.returncode == 2
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"cuppe replay: error: {path}: {why}"), proc.stderr


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--rate", "-1"], "argument --rate: '-1' must be >= 0"),
        (["--start", "x"], "argument --start: 'x' is not a number"),
        (["-k", "a//b"], "argument -k/--key: 'a//b' is not a valid key expression"),
    ],
)
def test_replay_bad_flags(flags: list[str], message: str, small_mission: SmallMission) -> None:
    proc = subprocess.run(
        [CUPPE, "replay", str(small_mission.log), *flags, "--connect", "tcp/127.0.0.1:9"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert error_line(proc.stderr).startswith(f"cuppe replay: error: {message}"), proc.stderr


@pytest.mark.timeout(120)
def test_replaying_nothing_names_only_the_flags_given(router: Router, small_mission: SmallMission) -> None:
    log = str(small_mission.log)
    times = [r.log_time_ns for r in recorded(log)]
    span = (max(times) - min(times)) / 1e9
    cases = [
        (["--start", "100000"], f"--start 100000 is past the end: the log's messages span {span:.1f} s"),
        (["-k", "cuppe/nobody/here"], "no message matches -k cuppe/nobody/here"),
        (
            ["--start", "100000", "-k", "cuppe/r1/pose"],
            "no message matches -k cuppe/r1/pose at or after --start 100000",
        ),
    ]
    for flags, why in cases:
        proc = subprocess.run(
            [CUPPE, "replay", log, "--rate", "0", "--no-map", "--connect", router.endpoint, *flags],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.splitlines()[-1] == f"replayed 0 messages from {log} ({why})"


# --------------------------------------------------------------------------- the mission's start

LATE_S = 100
"""How much later than the planner the stepper of the hand-recorded log began."""


def _recorded_by_hand(src: Path, out: Path, late_ns: int = LATE_S * 10**9) -> Path:
    """``src`` as if recorded by hand: the planner's map (cuppe/_/map/grid, /scene) where it was,
    every other message ``late_ns`` later, as when the stepper started after the planner."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f, open(out, "wb") as g:
        reader = make_reader(f)
        w = Writer(g)
        w.start()
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            if channel.id not in channels:
                if schema is not None and schema.id not in schemas:
                    schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
                channels[channel.id] = w.register_channel(
                    channel.topic,
                    channel.message_encoding,
                    schemas[schema.id] if schema is not None else 0,
                    dict(channel.metadata),
                )
            t = message.log_time + (0 if channel.topic in ("cuppe/_/map/grid", "cuppe/_/map/scene") else late_ns)
            w.add_message(channels[channel.id], t, message.data, t, message.sequence)
        for a in reader.iter_attachments():
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        for m in reader.iter_metadata():
            w.add_metadata(m.name, dict(m.metadata))
        w.finish()
    return out


@pytest.fixture(scope="module")
def by_hand(small_mission: SmallMission, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _recorded_by_hand(small_mission.log, tmp_path_factory.mktemp("by-hand") / "by-hand.mcap")


def test_the_mission_starts_at_the_stepper_s_first_pose_else_at_the_log_s_start(
    small_mission: SmallMission, by_hand: Path, tmp_path: Path
) -> None:
    from cuppe_runtime.logs import mission_start

    log = str(small_mission.log)
    first_pose = next(recorded(log, "cuppe/r1/pose")).log_time_ns
    assert (
        mission_start(log) == mission_start(log, "r1") == first_pose == first_log_time(log)
    )  # cuppe mission: the same
    assert first_log_time(str(by_hand)) == first_pose  # the planner's map, 100 s before the mission
    assert mission_start(str(by_hand)) == mission_start(str(by_hand), "r1") == first_pose + LATE_S * 10**9
    assert mission_start(str(by_hand), "r7") == first_pose  # no pose of r7: the log's start
    maps_only = _recorded_by_hand(small_mission.log, tmp_path / "no-pose.mcap")
    assert mission_start(str(maps_only), "nobody") == first_log_time(str(maps_only))


def test_a_snapshot_at_counts_from_the_mission_s_start(
    small_mission: SmallMission, by_hand: Path, tmp_path: Path
) -> None:
    from cuppe_runtime.snapshot import read_snapshot

    for at in (0.0, 60.0, None):
        a, b = read_snapshot(str(small_mission.log), at), read_snapshot(str(by_hand), at)
        assert (b.t_ns - b.start_ns, b.base, b.state, b.entities) == (
            a.t_ns - a.start_ns,
            a.base,
            a.state,
            a.entities,
        ), at
    pngs = []
    at60 = read_snapshot(str(small_mission.log), 60.0)
    shown = (at60.t_ns - at60.start_ns) / 1e9  # the last message at or before 60 s
    for log in (small_mission.log, by_hand):
        png = tmp_path / f"{log.stem}.png"
        proc = subprocess.run(
            [CUPPE, "snapshot", str(log), "-o", str(png), "--at", "60"], capture_output=True, text=True, timeout=60
        )
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout == f"{png}: {log.name} at {shown:.1f} s after the mission's start\n"
        pngs.append(png.read_bytes())
    assert pngs[0] == pngs[1]


@pytest.mark.timeout(120)
def test_replay_start_counts_from_the_mission_s_start(
    router: Router, small_mission: SmallMission, by_hand: Path
) -> None:
    from cuppe_runtime.logs import mission_start

    start = mission_start(str(by_hand))
    assert start is not None
    poses = [r for r in recorded(str(by_hand), "cuppe/r1/pose") if r.log_time_ns >= start + 30 * 10**9]
    assert (
        0
        < len(poses)
        == sum(
            1
            for r in recorded(str(small_mission.log), "cuppe/r1/pose")
            if r.log_time_ns >= first_log_time(str(small_mission.log)) + 30 * 10**9
        )
    )
    proc = subprocess.run(
        [
            CUPPE,
            "replay",
            str(by_hand),
            "--rate",
            "0",
            "--start",
            "30",
            "-k",
            "cuppe/r1/pose",
            "-q",
            "--connect",
            router.endpoint,
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (proc.returncode, proc.stderr) == (0, "")  # -q: no status line
    assert proc.stdout == f"replayed {len(poses)} messages from {by_hand}\n"


# --------------------------------------------------------------------------- the status line


def test_the_status_line_is_rewritten_in_place_on_a_terminal_and_occasional_otherwise() -> None:
    import io

    from cuppe_runtime.status_line import StatusLine

    now = [0.0]
    tty = io.StringIO()
    s = StatusLine(tty, tty=True, tty_every_s=0.1, every_s=10, clock=lambda: now[0])
    assert not s.due()
    now[0] = 0.1
    assert s.due()
    s.show("a")
    assert not s.due()  # not again until 0.1 s later
    now[0] = 0.25
    s.show("bb")
    s.close("done")
    assert not s.due()
    s.show("after")  # nothing after the last line
    assert tty.getvalue() == "\ra\x1b[K\rbb\x1b[K\rdone\x1b[K\n"
    now[0] = 0.0
    pipe = io.StringIO()
    s = StatusLine(pipe, tty=False, tty_every_s=0.1, every_s=10, clock=lambda: now[0])
    now[0] = 9.9
    assert not s.due()
    now[0] = 10.0
    assert s.due()
    s.show("a")
    s.close("done")
    assert pipe.getvalue() == "a\ndone\n"
    quiet = StatusLine(None, clock=lambda: now[0])
    now[0] = 100.0
    assert not quiet.due()
    quiet.show("a")
    quiet.close("done")  # -q: nothing at all


def test_replay_status_text() -> None:
    from cuppe_runtime.cli.replay import status_text

    assert (
        status_text("running", 12_500_000_000, 0, 3_600_000_000_000, 1.0, 42)
        == "cuppe replay: [running] 12.5 / 3600.0 s, rate 1, 42 messages"
    )
    assert status_text("done", 2_000_000_000, 1_000_000_000, 3_000_000_000, 0.0, 1_234_567, round_=3) == (
        "cuppe replay: [done] 1.0 / 2.0 s, rate max, 1,234,567 messages, round 3"
    )
    assert (
        status_text("running", 0, 20_000_000_000, 30_000_000_000, 2.5, 0)
        == "cuppe replay: [running] -20.0 / 10.0 s, rate 2.5, 0 messages"
    )


def test_replay_and_snapshot_help_say_they_count_from_the_mission_s_start() -> None:
    for argv, flag in ((["replay"], "--start SECONDS"), (["snapshot"], "--at SECONDS")):
        out = " ".join(
            subprocess.run([CUPPE, *argv, "--help"], capture_output=True, text=True, timeout=30).stdout.split()
        )
        help_of_flag = out.rsplit(flag, 1)[1].split(" -", 1)[0]  # the last: the options, after the usage
        assert (
            "after the mission's start (the" in help_of_flag
            and "first pose, else the log's first message" in help_of_flag
        ), help_of_flag
    replay = " ".join(
        subprocess.run([CUPPE, "replay", "--help"], capture_output=True, text=True, timeout=30).stdout.split()
    )
    assert "-q, --quiet no status line on stderr" in replay
