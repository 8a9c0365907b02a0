"""Bad input across every command: each refusal is exit status 2 and one line naming the flag or
the file and what is wrong, and nothing that existed before is touched.

The map and zenoh-config matrices are in test_cli.py; this file covers the other flags, the
router that is not there, and existing outputs.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.helpers import error_line, run

GOLDEN = Path(__file__).parents[1] / "data" / "golden" / "sweep-tray3.mcap"
NOBODY = ["--connect", "tcp/127.0.0.1:9", "--connect-timeout", "0.5"]  # nothing listens on port 9
ROBOT = "is not a robot name (1 to 64 letters, digits, '_' or '-')"
RESERVED = "is reserved (not a robot name: _, alive, clock, fleet, map, planner, scanner, traffic)"
ENDPOINT = "is not a zenoh endpoint (<protocol>/<address>, e.g. tcp/127.0.0.1:7447)"

BAD_FLAGS = [
    (["mission", "--tray", "0"], "argument --tray: '0' must be > 0"),
    (["mission", "--tray", "-1"], "argument --tray: '-1' must be > 0"),
    (["mission", "--tray", "two"], "argument --tray: 'two' is not a whole number"),
    (["mission", "--tray", "2.5"], "argument --tray: '2.5' is not a whole number"),
    (["mission", "--speed-kmh", "0"], "argument --speed-kmh: '0' must be > 0"),
    (["mission", "--speed-kmh", "-5"], "argument --speed-kmh: '-5' must be > 0"),
    (["mission", "--speed-kmh", "nan"], "argument --speed-kmh: 'nan' must be > 0"),
    (["mission", "--speed-kmh", "fast"], "argument --speed-kmh: 'fast' is not a number"),
    (["mission", "--robot-radius", "0"], "argument --robot-radius: '0' must be > 0"),
    (["mission", "--robot-radius", "-0.4"], "argument --robot-radius: '-0.4' must be > 0"),
    (["mission", "--spacing", "0"], "argument --spacing: '0' must be > 0"),
    (["mission", "--spacing", "wide"], "argument --spacing: 'wide' is not a number"),
    (["mission", "--sight", "-2"], "argument --sight: '-2' must be > 0"),
    (["mission", "--pickup", "0"], "argument --pickup: '0' must be > 0"),
    (["mission", "--unload-s", "-1"], "argument --unload-s: '-1' must be >= 0"),
    (["mission", "--turn-cost", "-0.5"], "argument --turn-cost: '-0.5' must be >= 0"),
    (["plan", "--turn-cost", "inf"], "argument --turn-cost: 'inf' must be >= 0"),
    (["planner", "--turn-cost", "some"], "argument --turn-cost: 'some' is not a number"),
    (["mission", "--realtime", "-1"], "argument --realtime: '-1' must be >= 0"),
    (["mission", "--port", "70000"], "argument --port: '70000' is not a port number (0-65535)"),
    (["mission", "--robot", "a/b"], f"argument --robot: 'a/b' {ROBOT}"),
    (["mission", "--robot", "*"], f"argument --robot: '*' {ROBOT}"),
    (["mission", "--robot", ""], f"argument --robot: '' {ROBOT}"),
    (["mission", "--task", "mop"], "argument --task: invalid choice: 'mop'"),
    (["stepper", *NOBODY, "--tray", "0"], "argument --tray: '0' must be > 0"),
    (["stepper", *NOBODY, "--speed-kmh", "-1"], "argument --speed-kmh: '-1' must be > 0"),
    (["stepper", *NOBODY, "--robot", "r$"], f"argument --robot: 'r$' {ROBOT}"),
    (["planner", "--connect", "nonsense"], f"argument --connect: 'nonsense' {ENDPOINT}"),
    (["scanner", "--listen", "127.0.0.1:7447"], f"argument --listen: '127.0.0.1:7447' {ENDPOINT}"),
    (
        ["router", "--listen", "tcp/127.0.0.1:99999"],
        "argument --listen: 'tcp/127.0.0.1:99999' is not a zenoh endpoint: tcp needs <host>:<port>, port 0-65535",
    ),
    (
        ["router", "--listen", "tcp/127.0.0.1"],
        "argument --listen: 'tcp/127.0.0.1' is not a zenoh endpoint: tcp needs <host>:<port>, port 0-65535",
    ),
    (["planner", "--connect-timeout", "0"], "argument --connect-timeout: '0' must be > 0"),
    (["planner", "--connect-timeout", "nan"], "argument --connect-timeout: 'nan' must be > 0"),
    (["planner", "--mode", "boss"], "argument --mode: invalid choice: 'boss'"),
    (
        ["record", "-o", "{tmp}/r.mcap", "-k", "a//b", *NOBODY],
        "argument -k/--key: 'a//b' is not a valid key expression: ",
    ),
    (["record", "-o", "{tmp}/r.mcap", "-k", "", *NOBODY], "argument -k/--key: '' is not a valid key expression: "),
    (["echo", "a//b", *NOBODY], "argument KEYEXPR: 'a//b' is not a valid key expression: "),
    (["echo", "cuppe/**", "--count", "-1", *NOBODY], "argument --count: '-1' must be >= 0"),
    (["replay", str(GOLDEN), "--rate", "-1", *NOBODY], "argument --rate: '-1' must be >= 0"),
    (["replay", str(GOLDEN), "--start", "nan", *NOBODY], "argument --start: 'nan' must be >= 0"),
    (["replay", str(GOLDEN), "-k", "a/$b", *NOBODY], "argument -k/--key: 'a/$b' is not a valid key expression: "),
    (["foxglove", "-k", "a//b", *NOBODY], "argument -k/--key: 'a//b' is not a valid key expression: "),
    (["foxglove", "--port", "x", *NOBODY], "argument --port: 'x' is not a port number"),
    (["snapshot", str(GOLDEN), "-o", "{tmp}/s.png", "--at", "-1"], "argument --at: '-1' must be >= 0"),
    (["snapshot", str(GOLDEN), "-o", "{tmp}/s.png", "--robot", "r/1"], f"argument --robot: 'r/1' {ROBOT}"),
    # Reserved: their keys would be shared ones, or were before (cuppe/map/scene with two schemas).
    (["mission", "--robot", "map"], f"argument --robot: 'map' {RESERVED}"),
    (["mission", "--robot", "fleet"], f"argument --robot: 'fleet' {RESERVED}"),
    (["mission", "--robot", "_"], f"argument --robot: '_' {RESERVED}"),
    (["stepper", *NOBODY, "--robot", "planner"], f"argument --robot: 'planner' {RESERVED}"),
    (["stepper", *NOBODY, "--robot", "Scanner"], f"argument --robot: 'Scanner' {RESERVED}"),
    (["stepper", *NOBODY, "--robot", "alive"], f"argument --robot: 'alive' {RESERVED}"),
    (
        ["snapshot", str(GOLDEN), "-o", "{tmp}/s.png", "--robot", "map"],
        f"argument --robot: 'map' {RESERVED}",
    ),  # was a traceback
]


@pytest.mark.parametrize(("argv", "message"), BAD_FLAGS, ids=[" ".join(a) for a, _ in BAD_FLAGS])
def test_a_bad_flag_is_one_line_naming_it(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, _, err = run(argv, capsys)
    assert code == 2
    line = error_line(err)
    assert line.startswith(f"cuppe {argv[0]}: error: {message}"), line
    assert " at /" not in line  # no Rust source path from zenoh
    assert list(tmp_path.iterdir()) == []  # nothing written, no log of a mission that never ran


NETWORKED = [
    ["planner"],
    ["scanner"],
    ["stepper"],
    ["record", "-o", "{tmp}/r.mcap"],
    ["echo", "cuppe/**"],
    ["replay", str(GOLDEN)],
    ["foxglove", "--port", "0"],
]
"""Every networked command but ``status``, for which no router is an answer (tests/runtime/test_status.py)."""


@pytest.mark.parametrize("argv", NETWORKED, ids=[a[0] for a in NETWORKED])
def test_no_router_is_one_line_naming_the_endpoint(
    argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv] + NOBODY
    code, _, err = run(argv, capsys)
    assert code == 2
    assert error_line(err) == f"cuppe {argv[0]}: error: tcp/127.0.0.1:9: no zenoh router answered within 0.5 s"
    assert list(tmp_path.iterdir()) == []  # the recorder leaves no empty log behind


OUTPUTS = [
    (["record", "-o", "{out}", *NOBODY], "r.mcap"),
    (["recover", str(GOLDEN), "-o", "{out}"], "fixed.mcap"),
    (["snapshot", str(GOLDEN), "-o", "{out}"], "s.png"),
    (["plan", "-q", "--json", "{out}"], "plan.json"),
    (["plan", "-q", "--png", "{out}"], "plan.png"),
    (["mission", "--out", "{tmp}/runs", "--json", "{out}"], "summary.json"),
    (["make-map", "-o", "{out}"], "m.pgm"),
]


@pytest.mark.parametrize(("argv", "name"), OUTPUTS, ids=[f"{a[0]} {n}" for a, n in OUTPUTS])
def test_an_existing_output_is_kept_without_force(
    argv: list[str], name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / name
    out.write_bytes(b"precious")
    argv = [a.replace("{out}", str(out)).replace("{tmp}", str(tmp_path)) for a in argv]
    code, _, err = run(argv, capsys)
    assert code == 2
    assert error_line(err) == f"cuppe {argv[0]}: error: {out}: exists; pass --force to overwrite it"
    assert out.read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_snapshot_of_a_robot_that_is_not_in_the_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "s.png"
    code, _, err = run(["snapshot", str(GOLDEN), "-o", str(out), "--robot", "r9"], capsys)
    assert code == 2
    assert (
        error_line(err)
        == f"cuppe snapshot: error: {GOLDEN}: no pose or state of robot 'r9' in the log (keys cuppe/r9/pose, cuppe/r9/state)"
    )
    assert not out.exists()


def test_info_of_a_log_whose_topic_is_no_zenoh_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A damaged (or foreign) log's topic is data, not a key expression to subscribe with."""
    data = GOLDEN.read_bytes()
    assert data.count(b"cuppe/r1/summary") >= 1
    bad = tmp_path / "odd-topic.mcap"
    bad.write_bytes(data.replace(b"cuppe/r1/summary", b"cuppe/r1/summa*y"))
    code, out, err = run(["info", str(bad), "--json"], capsys)
    assert code == 0, err
    d = json.loads(out)
    assert "cuppe/r1/summa*y" in [c["key"] for c in d["channels"]] and d["summary"] is None
