"""The ``cuppe`` command line: plan, make-map, help, version, and every kind of bad input."""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon

from cuppe_runtime.cli import COMMANDS, build_parser
from planners.maps import write_pgm
from tests.helpers import error_line, run

VERSION = metadata.version("cuppe")


def plan_map_image() -> np.ndarray:
    """Two rooms and a door; a cup in the left room, one sealed off by a one-pixel wall on the right."""
    img = np.zeros((60, 110), np.uint8)
    img[10:50, 10:50] = 255
    img[10:50, 60:100] = 255
    img[25:35, 50:60] = 255
    img[30, 30] = 100
    img[20, 20] = 150
    img[16, 60:100] = 0
    img[13, 80] = 150
    return img


@pytest.fixture
def map_pgm(tmp_path: Path) -> Path:
    path = tmp_path / "rooms.pgm"
    write_pgm(path, plan_map_image())
    return path


@pytest.fixture
def square_pgm(tmp_path: Path, square_img: np.ndarray) -> Path:
    path = tmp_path / "square.pgm"
    write_pgm(path, square_img)
    return path


# --------------------------------------------------------------------------- help and version


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["--version"], capsys)
    assert code == 0
    assert out == f"cuppe {VERSION} ({C_PARTS})\n"


def _c_parts() -> str:
    from planners import _native

    if _native.ENABLED:
        return "C parts active"
    return (
        "C parts built, off: CUPPE_PURE_PYTHON is set"
        if _native.BUILT
        else "C parts not built: pure Python, planning about 1.5 x slower"
    )


C_PARTS = _c_parts()


@pytest.mark.parametrize(
    ("built", "enabled", "says"),
    [
        (True, True, "C parts active"),
        (True, False, "C parts built, off: CUPPE_PURE_PYTHON is set"),
        (False, False, "C parts not built: pure Python, planning about 1.5 x slower"),
    ],
)
def test_version_says_whether_the_c_parts_are_active(
    built: bool, enabled: bool, says: str, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from planners import _native

    monkeypatch.setattr(_native, "BUILT", built)
    monkeypatch.setattr(_native, "ENABLED", enabled)
    code, out, err = run(["--version"], capsys)
    assert (code, out, err) == (0, f"cuppe {VERSION} ({says})\n", "")


def test_without_the_c_parts_the_first_command_warns_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from cuppe_runtime.cli import _c_parts
    from cuppe_runtime.workers import PARENT_ENV
    from planners import _native

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv(PARENT_ENV, raising=False)
    marker = _c_parts.marker_path()
    assert marker.parent == tmp_path / "cache" / "cuppe" and not marker.exists()
    argv = ["make-map", "-o", str(tmp_path / "m.pgm"), "--width-px", "400", "--height-px", "200", "--force"]
    monkeypatch.setattr(_native, "BUILT", True)
    code, _, err = run(argv, capsys)  # built (whether used or not): nothing to say
    assert (code, err, marker.exists()) == (0, "", False)
    monkeypatch.setattr(_native, "BUILT", False)
    monkeypatch.setattr(_native, "ENABLED", False)
    code, _, err = run(argv, capsys)
    assert (code, err.splitlines()) == (0, [_c_parts.WARNING])
    assert err.startswith(
        "cuppe: warning: the planners' C parts were not built (no C compiler when cuppe was installed)"
    )
    assert marker.is_file()
    code, _, err = run(argv, capsys)  # once: the marker says it was said
    assert (code, err) == (0, "")
    marker.unlink()
    monkeypatch.setenv(PARENT_ENV, "1")  # a worker of cuppe mission: its launcher has warned
    code, _, err = run(argv, capsys)
    assert (code, err, marker.exists()) == (0, "", False)
    monkeypatch.delenv(PARENT_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "m.pgm"))  # no cache folder can be made: warn every time
    for _ in range(2):
        code, _, err = run(argv, capsys)
        assert (code, err.splitlines()) == (0, [_c_parts.WARNING])


def test_the_version_written_in_the_package_is_the_installed_one_and_pyproject_s() -> None:
    import tomllib

    import cuppe_runtime

    with open(Path(__file__).parents[2] / "pyproject.toml", "rb") as f:
        declared = tomllib.load(f)["project"]["version"]
    assert cuppe_runtime.__version__ == VERSION == declared


def test_version_of_the_installed_script() -> None:
    script = Path(sys.executable).with_name("cuppe")
    assert script.exists(), script
    done = subprocess.run([str(script), "--version"], capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"cuppe {VERSION} ({C_PARTS})"


def test_the_installed_script_plans_and_leaves_at_once(map_pgm: Path, tmp_path: Path) -> None:
    """`cuppe plan` leaves by os._exit once its output is flushed: everything is still there, in a
    pipe too, and errors still exit 2 with their one line."""
    script = str(Path(sys.executable).with_name("cuppe"))
    out_json = tmp_path / "p.json"
    done = subprocess.run(
        [script, "plan", str(map_pgm), "--json", str(out_json)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert [ln.split()[0] for ln in lines] == [
        "map",
        "robot",
        "start",
        "space",
        "cells",
        "reachable",
        "coverage",
        "transit",
        "cups",
        "floor",
        "time",
        "wrote",
    ]
    assert lines[-1] == f"wrote {out_json}" and json.loads(out_json.read_text())["stats"]["cells"] > 1
    done = subprocess.run(
        [script, "plan", str(tmp_path / "none.pgm")], capture_output=True, text=True, timeout=120, check=False
    )
    assert (done.returncode, done.stdout) == (2, "")
    assert done.stderr.splitlines() == [f"cuppe plan: error: {tmp_path / 'none.pgm'}: no such file"]
    done = subprocess.run(
        [sys.executable, "-m", "cuppe_runtime.cli", "make-map", "--help"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0 and done.stdout.startswith("usage: cuppe make-map")


def test_help_lists_each_command(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["--help"], capsys)
    assert code == 0
    lines = out.splitlines()
    for command in ("plan", "make-map"):
        (line,) = [ln for ln in lines if ln.split()[:1] == [command]]
        assert len(line.split()) > 1, f"{command} has no summary: {line!r}"


def test_help_one_line_per_command(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("COLUMNS", "80")
    _, out, _ = run(["--help"], capsys)
    lines = out.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.split()[:1] == ["plan"])
    block = lines[start : start + 2]
    assert block[1].split()[:1] == ["make-map"], block


def test_no_command_prints_help(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run([], capsys)
    assert code == 2
    assert out.startswith("usage: cuppe")


# Enough for every required argument, so that the unknown flag is the only error.
REQUIRED = {
    "make-map": ["-o", "m.pgm"],
    "record": ["-o", "r.mcap"],
    "replay": ["r.mcap"],
    "recover": ["r.mcap", "-o", "f.mcap"],
    "snapshot": ["r.mcap", "-o", "s.png"],
    "info": ["r.mcap"],
    "echo": ["cuppe/**"],
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_an_unknown_flag_prints_the_subcommands_usage(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run([command, *REQUIRED.get(command, []), "--no-such-flag"], capsys)
    assert (code, out) == (2, "")
    assert err.startswith(f"usage: cuppe {command} [-h]")
    assert error_line(err) == f"cuppe {command}: error: unrecognized arguments: --no-such-flag"


def _help_entries(text: str) -> dict[str, str]:
    """Each option's entry of a help text, joined into one line, by its first option string."""
    entries: dict[str, str] = {}
    key = None
    for line in text.splitlines():
        m = re.match(r"  (-{1,2}[\w-]+)", line)
        if m:
            key = m.group(1)
            entries[key] = line.strip()
        elif key is not None and line.startswith("    "):
            entries[key] += " " + line.strip()
        else:
            key = None
    return entries


@pytest.mark.parametrize("command", list(COMMANDS))
def test_help_shows_each_default_once(command: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("COLUMNS", "100")
    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    parser = sub.choices[command]
    entries = _help_entries(parser.format_help())
    for action in parser._actions:
        if not action.option_strings or action.nargs == 0 and action.default in (False, argparse.SUPPRESS):
            continue  # positionals; -h, --force and the like, which have no default to show
        entry = entries[action.option_strings[0]]
        d = action.default
        if d is None or d == []:  # the help says what happens without the flag, at most once
            assert len(re.findall(r"\bdefault\b", entry)) <= 1, entry
        else:  # a value, 0 included: shown once, as it is
            assert len(re.findall(r"\bdefault\b", entry)) == 1, entry
            assert re.search(rf"\bdefault:? {re.escape(str(d))}(?![\w.])", entry), entry


ZERO_DEFAULTS = {
    ("mission", "--unload-s"): "--unload-s S time to unload at a station, seconds (>= 0) (default: 0.0)",
    (
        "mission",
        "--realtime",
    ): "--realtime X simulated seconds per wall-clock second; 0: as fast as possible (default: 0.0)",
    ("stepper", "--unload-s"): "--unload-s S time to unload at a station, seconds (>= 0) (default: 0.0)",
    ("make-map", "--seed"): "--seed S random seed (>= 0) (default: 0)",
    ("mission", "--turn-cost"): (
        "--turn-cost M what one turn of a sweep path is worth in metres when each cell's sweep direction "
        "is chosen (>= 0; default 0.5; 0: the shortest path, which zigzags across narrow corridors)"
    ),
    ("mission", "--robot"): "--robot NAME robot name, the <robot> in cuppe/<robot>/... (letters, digits, '_', '-'; "
    "not _, alive, clock, fleet, map, planner, scanner, traffic; default: r1)",
}


@pytest.mark.parametrize(("command", "flag"), list(ZERO_DEFAULTS), ids=[" ".join(k) for k in ZERO_DEFAULTS])
def test_help_shows_defaults_of_zero_and_those_in_the_text_once(
    command: str, flag: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run([command, "--help"], capsys)
    assert code == 0
    assert " ".join(_help_entries(out)[flag].split()) == ZERO_DEFAULTS[command, flag]


def test_plan_help_states_units_and_defaults(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["plan", "--help"], capsys)
    assert code == 0
    flat = " ".join(out.split())
    assert "robot radius, metres (> 0) (default: 0.4)" in flat
    for flag in ("--robot-radius", "--spacing", "--task", "--start", "--json", "--png", "--force"):
        assert flag in out
    assert "examples:" in out


def test_make_map_help(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["make-map", "--help"], capsys)
    assert code == 0
    for flag in ("--width-px", "--height-px", "--cups", "--seed", "--output", "--force"):
        assert flag in out


def test_plan_lists_a_narrow_door_and_refuses_a_station_behind_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    img = np.zeros((60, 110), np.uint8)
    img[10:50, 10:50] = 255
    img[10:50, 60:100] = 255
    img[27:34, 50:60] = 255  # a 0.7 m door
    img[30, 30] = 100
    path = tmp_path / "door.pgm"
    write_pgm(path, img)
    # (the square's space: the octagon's reaches 0.3 m further into the door)
    code, out, err = run(["plan", str(path), "--outline", "square", "--json", str(tmp_path / "p.json")], capsys)
    assert code == 0, err
    assert "  narrow passage at (5.05, 2.95) m, 0.70 m clear: 16.7 m2 of floor behind it" in out.splitlines()
    assert json.loads((tmp_path / "p.json").read_text())["floor"]["narrow_passages"] == [
        {"at": [5.05, 2.95], "clear_width_m": 0.7, "floor_behind_m2": 16.7}
    ]
    img[30, 80] = 100  # a second station, in the room behind the door
    write_pgm(path, img)
    for cmd in ("plan", "mission"):
        code, out, err = run(
            [cmd, str(path), "-q"] if cmd == "plan" else [cmd, "--map", str(path), "-q", "--out", str(tmp_path)], capsys
        )
        assert code == 2, (cmd, err)
        assert err.count("\n") == 1 and err.startswith(f"cuppe {cmd}: error: ")
        assert f"{path}: station 1 at (8.05, 2.95) m cannot be reached from the start (3.05, 2.95) m" in err


def test_default_map_is_the_bundled_institute() -> None:
    for argv in (["plan"], ["plan", "institute"]):
        path = Path(build_parser().parse_args(argv).map)
        assert path.name == "institute.yaml"
        assert path.is_file()


# --------------------------------------------------------------------------- plan


def test_plan_json_and_png(map_pgm: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_json, out_png = tmp_path / "plan.json", tmp_path / "plan.png"
    code, out, err = run(["plan", str(map_pgm), "--json", str(out_json), "--png", str(out_png), "-q"], capsys)
    assert code == 0, err
    # -q silences the progress, not the warning about the floor out of reach (the closed room)
    assert err.startswith("cuppe plan: warning: ") and err.count("\n") == 1
    assert f"of the free floor of {map_pgm} is out of the robot's reach" in err
    assert f"wrote {out_json}" in out and f"wrote {out_png}" in out
    assert "3 convex cells" in out
    assert "2 on the map: 1 reachable, 1 unreachable" in out

    doc = json.loads(out_json.read_text())
    assert {"map", "robot", "cells", "edges", "visit_order", "coverage", "stations", "start", "cups", "stats"} <= set(
        doc
    )
    assert doc["map"]["width_px"] == 110 and doc["map"]["height_px"] == 60
    assert doc["map"]["resolution_m_per_px"] == 0.1
    assert doc["map"]["source"] == str(map_pgm)
    assert doc["robot"]["radius_m"] == 0.4 and doc["robot"]["spacing_m"] == 0.8 and doc["robot"]["task"] == "sweep"
    floor = doc["floor"]
    assert floor["unreachable_share"] == round(1 - floor["coverable_m2"] / floor["free_m2"], 4) > 0.05
    assert floor["narrow_passages"] == []  # the closed room has no passage at all

    cells = doc["cells"]
    assert [c["id"] for c in cells] == [0, 1, 2]
    shapes = {}
    for c in cells:
        ring = c["polygon"]
        assert len(ring) >= 3 and all(len(p) == 2 for p in ring)
        assert ring[0] != ring[-1]  # first point not repeated
        shape = Polygon(ring)
        assert shape.is_valid and shape.exterior.is_ccw
        shapes[c["id"]] = shape

    edges = doc["edges"]
    assert {e["kind"] for e in edges} == {"soft", "hard"}
    for e in edges:
        assert len(e["a"]) == 2 and len(e["b"]) == 2
        assert len(e["cells"]) == (2 if e["kind"] == "soft" else 1)
        assert all(c in shapes for c in e["cells"])
    assert sorted(e["cells"] for e in edges if e["kind"] == "soft") == [[0, 1], [1, 2]]

    assert sorted(doc["visit_order"]) == [0, 1, 2]
    assert [c["cell"] for c in doc["coverage"]] == doc["visit_order"]
    for entry in doc["coverage"]:
        assert len(entry["path"]) >= 2
        assert shapes[entry["cell"]].buffer(1e-5).covers(LineString(entry["path"]))
    # the tour: out of the start's room through the passage into the other room, back the same way
    assert [v["cell"] for v in doc["visits"]] == [0, 1, 2, 1, 0]
    here = doc["start"]
    for v in doc["visits"]:
        assert v["transit"][0] == here and v["transit"][-1] == v["path"][0]
        assert shapes[v["cell"]].buffer(1e-5).covers(LineString(v["path"]))
        here = v["path"][-1]

    assert doc["stations"] == [[3.05, 2.95]]
    assert doc["start"] == [3.05, 2.95]
    assert doc["cups"] == {"total": 2, "reachable": 1, "unreachable": [[8.05, 4.65]]}
    stats = doc["stats"]
    assert (stats["cells"], stats["soft_edges"], stats["cups_total"], stats["cups_unreachable"]) == (3, 2, 2, 1)
    assert {"cspace", "cells", "roadmap", "coverage", "order", "cups"} <= set(stats["stage_s"])

    import cv2

    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    picture = cv2.imread(str(out_png), cv2.IMREAD_UNCHANGED)
    assert picture is not None and picture.ndim == 3 and picture.shape[1] >= 110


def test_plan_prints_the_statistics(square_pgm: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["plan", str(square_pgm)], capsys)
    assert code == 0
    assert "1 convex cells" in out
    assert "19.2 m of sweep paths" in out
    assert "seed's DFS order" not in out  # routed only with --compare-dfs
    assert "time per stage" in out


def test_plan_compares_with_the_seeds_dfs_when_asked(
    map_pgm: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_json = tmp_path / "p.json"
    code, out, err = run(["plan", str(map_pgm), "-q", "--json", str(out_json)], capsys)
    assert code == 0, err
    transit = next(line for line in out.splitlines() if line.startswith("transit"))
    assert transit.endswith("in the default order (nearest entry, pockets spliced)")
    stats = json.loads(out_json.read_text())["stats"]
    assert stats["transit_dfs_m"] is None and stats["transit_ratio"] is None
    code, out, err = run(["plan", str(map_pgm), "-q", "--json", str(out_json), "--force", "--compare-dfs"], capsys)
    assert code == 0, err
    stats = json.loads(out_json.read_text())["stats"]
    assert stats["transit_dfs_m"] > stats["transit_m"] > 0
    assert f"{stats['transit_dfs_m']:.1f} m in the seed's DFS order ({stats['transit_ratio']:.3f} x)" in out


def test_plan_options_reach_the_plan(square_pgm: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_json = tmp_path / "p.json"
    argv = [
        "plan",
        str(square_pgm),
        "-q",
        "--json",
        str(out_json),
        "--task",
        "cups",
        "--robot-radius",
        "0.3",
        "--start",
        "2,2.5",
    ]
    code, _, err = run(argv, capsys)
    assert code == 0, err
    doc = json.loads(out_json.read_text())
    assert doc["robot"]["task"] == "cups" and doc["robot"]["radius_m"] == 0.3 and doc["robot"]["spacing_m"] == 4.0
    assert doc["start"] == [2.0, 2.5]
    code, _, err = run(["plan", str(square_pgm), "-q", "--json", str(out_json), "--spacing", "0.5", "--force"], capsys)
    assert code == 0, err
    assert json.loads(out_json.read_text())["robot"]["spacing_m"] == 0.5


def test_plan_a_yaml_map(tmp_path: Path, capsys: pytest.CaptureFixture[str], square_img: np.ndarray) -> None:
    write_pgm(tmp_path / "square.pgm", square_img)
    (tmp_path / "square.yaml").write_text("image: square.pgm\nresolution: 0.1\norigin: [-1.0, 2.0, 0.0]\n")
    out_json = tmp_path / "p.json"
    code, _, err = run(["plan", str(tmp_path / "square.yaml"), "-q", "--json", str(out_json)], capsys)
    assert code == 0, err
    doc = json.loads(out_json.read_text())
    assert doc["stations"] == [[2.05, 4.95]]
    assert doc["map"]["origin_m"] == [-1.0, 2.0]


class TestNoClobber:
    def test_existing_json_is_kept(self, map_pgm: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
        out_json, out_png = tmp_path / "plan.json", tmp_path / "plan.png"
        out_json.write_text("keep")
        code, _, err = run(["plan", str(map_pgm), "-q", "--json", str(out_json), "--png", str(out_png)], capsys)
        assert code == 2
        assert error_line(err) == f"cuppe plan: error: {out_json}: exists; pass --force to overwrite it"
        assert out_json.read_text() == "keep"
        assert not out_png.exists()  # checked before any work is done

    def test_existing_png_is_kept(self, map_pgm: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
        out_png = tmp_path / "plan.png"
        out_png.write_bytes(b"keep")
        code, _, err = run(["plan", str(map_pgm), "-q", "--png", str(out_png)], capsys)
        assert code == 2
        assert str(out_png) in error_line(err)
        assert out_png.read_bytes() == b"keep"

    def test_force_overwrites(self, map_pgm: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
        out_json = tmp_path / "plan.json"
        out_json.write_text("old")
        code, _, err = run(["plan", str(map_pgm), "-q", "--json", str(out_json), "--force"], capsys)
        assert code == 0, err
        assert json.loads(out_json.read_text())["stats"]["cells"] == 3

    def test_make_map_keeps_an_existing_file(self, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
        out = tmp_path / "m.pgm"
        out.write_bytes(b"keep")
        code, _, err = run(["make-map", "-o", str(out), "--width-px", "400", "--height-px", "200"], capsys)
        assert code == 2
        assert error_line(err) == f"cuppe make-map: error: {out}: exists; pass --force to overwrite it"
        assert out.read_bytes() == b"keep"
        code, _, err = run(["make-map", "-o", str(out), "--width-px", "400", "--height-px", "200", "--force"], capsys)
        assert code == 0, err
        assert out.read_bytes().startswith(b"P5\n")


# --------------------------------------------------------------------------- make-map


def test_make_map_is_deterministic_and_plans(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["--width-px", "400", "--height-px", "200", "--cups", "12", "--seed", "5"]
    a, b, c = tmp_path / "a.pgm", tmp_path / "b.pgm", tmp_path / "c.pgm"
    for path, seed in ((a, "5"), (b, "5"), (c, "6")):
        code, out, err = run(["make-map", "-o", str(path), *args[:-1], seed], capsys)
        assert code == 0, err
        assert out == f"wrote {path} (400 x 200 px, 12 cups)\n"
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()
    assert b"# cuppe make-map --width-px 400 --height-px 200 --cups 12 --seed 5\n" in a.read_bytes()[:200]

    out_json = tmp_path / "a.json"
    code, _, err = run(["plan", str(a), "-q", "--json", str(out_json)], capsys)
    assert code == 0, err
    doc = json.loads(out_json.read_text())
    assert doc["map"]["width_px"] == 400 and doc["map"]["height_px"] == 200
    assert doc["cups"]["total"] == 12
    assert len(doc["stations"]) == 2
    assert sorted(doc["visit_order"]) == [c["id"] for c in doc["cells"]]


# --------------------------------------------------------------------------- bad input


def yaml_map(tmp_path: Path, text: str, square_img: np.ndarray) -> Path:
    write_pgm(tmp_path / "im.pgm", square_img)
    path = tmp_path / "map.yaml"
    path.write_text(text)
    return path


BAD_MAPS = {
    # name: (what to write into the file, or None for a path that is not a file; text on the line)
    "missing": (None, "no such file"),
    "empty": (b"", "empty file"),
    "not a pgm": (b"P6\n2 2\n255\n" + bytes(12), "not a PGM image"),
    "truncated P5": (b"P5\n4 4\n255\n" + bytes(10), "truncated PGM raster: 10 of 16 bytes"),
    "truncated P2": (b"P2\n4 4\n255\n" + b"0 " * 10, "truncated PGM raster: 10 of 16 values"),
    "16 bit": (b"P5\n2 2\n65535\n" + bytes(8), "16-bit PGM (maxval 65535) is not supported"),
    "no free floor": (b"P5\n2 2\n255\n" + bytes(4), "no free floor"),
    "no station": (b"P5\n2 2\n255\n" + b"\xff" * 4, "no unload station"),
}


@pytest.mark.parametrize("case", list(BAD_MAPS))
def test_bad_map_file(case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data, text = BAD_MAPS[case]
    path = tmp_path / "bad.pgm"
    if data is not None:
        path.write_bytes(data)
    code, out, err = run(["plan", str(path), "-q"], capsys)
    assert code == 2
    line = error_line(err)
    assert line.startswith(f"cuppe plan: error: {path}: ")
    assert text in line


def test_map_is_a_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(["plan", str(tmp_path), "-q"], capsys)
    assert code == 2
    assert error_line(err) == f"cuppe plan: error: {tmp_path}: is a directory, expected a map file (.pgm or .yaml)"


def test_station_walled_in(tmp_path: Path, square_img: np.ndarray, capsys: pytest.CaptureFixture[str]) -> None:
    img = square_img
    img[30, 30] = 255
    img[3:6, 53:56] = 255
    img[4, 54] = 100  # a closet in the outer wall
    path = tmp_path / "closet.pgm"
    write_pgm(path, img)
    code, _, err = run(["plan", str(path), "-q"], capsys)
    assert code == 2
    assert error_line(err).startswith(f"cuppe plan: error: {path}: station 0 at (5.45, 5.55) m is walled in")


BAD_YAML = {
    "no image": ("resolution: 0.1\n", "missing key 'image'"),
    "resolution 0": ("image: im.pgm\nresolution: 0\n", "resolution must be > 0, got 0"),
    "negative resolution": ("image: im.pgm\nresolution: -0.05\n", "resolution must be > 0, got -0.05"),
    "string resolution": ("image: im.pgm\nresolution: fine\n", "resolution must be a number, got 'fine'"),
    "yaw": ("image: im.pgm\nresolution: 0.1\norigin: [0, 0, 1.57]\n", "origin yaw 1.57 is not supported"),
    "unknown key": ("image: im.pgm\nresolution: 0.1\nscale: 2\n", "unknown key 'scale'"),
}


@pytest.mark.parametrize("case", list(BAD_YAML))
def test_bad_yaml(case: str, tmp_path: Path, square_img: np.ndarray, capsys: pytest.CaptureFixture[str]) -> None:
    text, message = BAD_YAML[case]
    path = yaml_map(tmp_path, text, square_img)
    code, _, err = run(["plan", str(path), "-q"], capsys)
    assert code == 2
    line = error_line(err)
    assert line.startswith(f"cuppe plan: error: {path}: ")
    assert message in line


def test_yaml_image_missing(tmp_path: Path, square_img: np.ndarray, capsys: pytest.CaptureFixture[str]) -> None:
    path = yaml_map(tmp_path, "image: gone.pgm\nresolution: 0.1\n", square_img)
    code, _, err = run(["plan", str(path), "-q"], capsys)
    assert code == 2
    assert error_line(err) == f"cuppe plan: error: {tmp_path / 'gone.pgm'}: no such file"


def test_yaml_huge_resolution(tmp_path: Path, square_img: np.ndarray, capsys: pytest.CaptureFixture[str]) -> None:
    path = yaml_map(tmp_path, "image: im.pgm\nresolution: 1" + "0" * 400 + "\n", square_img)
    code, _, err = run(["plan", str(path), "-q"], capsys)
    assert code == 2
    assert str(path) in error_line(err)


BAD_FLAGS = [
    (["--robot-radius", "0"], "argument --robot-radius: '0' must be > 0"),
    (["--robot-radius", "-0.4"], "argument --robot-radius: '-0.4' must be > 0"),
    (["--robot-radius", "nan"], "argument --robot-radius: 'nan' must be > 0"),
    (["--robot-radius", "big"], "argument --robot-radius: 'big' is not a number"),
    (["--spacing", "0"], "argument --spacing: '0' must be > 0"),
    (["--spacing", "-1"], "argument --spacing: '-1' must be > 0"),
    (["--spacing", "nan"], "argument --spacing: 'nan' must be > 0"),
    (["--sight", "0"], "argument --sight: '0' must be > 0"),
    (["--pickup", "inf"], "argument --pickup: 'inf' must be > 0"),
    (["--start", "1,2,3"], "argument --start: '1,2,3' is not X,Y"),
    (["--start", "here"], "argument --start: 'here' is not X,Y"),
    (["--start", "nan,1"], "argument --start: 'nan,1' is not a finite point"),
    (["--task", "mop"], "argument --task: invalid choice: 'mop'"),
]


@pytest.mark.parametrize(("flags", "message"), BAD_FLAGS, ids=[" ".join(f) for f, _ in BAD_FLAGS])
def test_bad_plan_flag(flags: list[str], message: str, square_pgm: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["plan", str(square_pgm), "-q", *flags], capsys)
    assert code == 2
    assert error_line(err).startswith(f"cuppe plan: error: {message}")


def test_start_outside_the_map(square_pgm: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(["plan", str(square_pgm), "-q", "--start", "100,100"], capsys)
    assert code == 2
    assert error_line(err) == f"cuppe plan: error: {square_pgm}: start (100.00, 100.00) m is outside the map"


def test_start_in_a_wall(square_pgm: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(["plan", str(square_pgm), "-q", "--start", "0.2,0.2"], capsys)
    assert code == 2
    assert error_line(err).startswith(f"cuppe plan: error: {square_pgm}: start (0.20, 0.20) m is walled in")


def test_output_folder_missing(square_pgm: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "nowhere" / "p.json"
    code, _, err = run(["plan", str(square_pgm), "-q", "--json", str(target)], capsys)
    assert code == 2
    assert error_line(err) == f"cuppe plan: error: {target}: the folder {target.parent} does not exist"


def test_output_is_a_directory(square_pgm: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(["plan", str(square_pgm), "-q", "--png", str(tmp_path)], capsys)
    assert code == 2
    assert error_line(err) == f"cuppe plan: error: {tmp_path}: is a directory, expected a file name"


def test_bad_map_is_one_line_without_quiet(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "nope.pgm"
    code, _, err = run(["plan", str(path)], capsys)
    assert code == 2
    assert error_line(err) == f"cuppe plan: error: {path}: no such file"


BAD_MAKE_MAP = [
    (["--width-px", "300"], "argument --width-px: '300' must be >= 400"),
    (["--height-px", "199"], "argument --height-px: '199' must be >= 200"),
    (["--height-px", "tall"], "argument --height-px: 'tall' is not a whole number"),
    (["--cups", "-1"], "argument --cups: '-1' must be >= 0"),
    (["--seed", "-1"], "argument --seed: '-1' must be >= 0"),
    (["--seed", "1.5"], "argument --seed: '1.5' is not a whole number"),
]


@pytest.mark.parametrize(("flags", "message"), BAD_MAKE_MAP, ids=[" ".join(f) for f, _ in BAD_MAKE_MAP])
def test_bad_make_map_flag(flags: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "m.pgm"
    code, _, err = run(["make-map", "-o", str(out), *flags], capsys)
    assert code == 2
    assert error_line(err) == f"cuppe make-map: error: {message}"
    assert not out.exists()


@pytest.mark.parametrize("name", ["x.png", "x.PNG", "building", "x.pgm.png"])
def test_make_map_refuses_a_name_that_is_no_pgm(name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / name
    code, _, err = run(["make-map", "-o", str(out)], capsys)
    assert code == 2
    assert (
        error_line(err)
        == f"cuppe make-map: error: argument -o/--output: {str(out)!r} does not end in .pgm: make-map writes PGM images only"
    )
    assert not out.exists()
    code, _, err = run(["make-map", "-o", str(tmp_path / "x.PGM"), "--width-px", "400", "--height-px", "200"], capsys)
    assert code == 0 and (tmp_path / "x.PGM").read_bytes().startswith(b"P5\n")


def test_make_map_needs_an_output(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(["make-map"], capsys)
    assert code == 2
    assert error_line(err) == "cuppe make-map: error: the following arguments are required: -o/--output"


def test_make_map_output_folder_missing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "nowhere" / "m.pgm"
    code, _, err = run(["make-map", "-o", str(target)], capsys)
    assert code == 2
    assert str(target) in error_line(err)


# The same bad maps for every command that takes one: each says so in one line, before it
# connects to anything (the router given here does not exist).
MAP_COMMANDS = [
    ["mission", "--out", "{tmp}/runs", "--map"],
    ["planner", "--connect", "tcp/127.0.0.1:9", "--connect-timeout", "1", "--map"],
    ["scanner", "--connect", "tcp/127.0.0.1:9", "--connect-timeout", "1", "--map"],
    ["stepper", "--connect", "tcp/127.0.0.1:9", "--connect-timeout", "1", "--map"],
]


@pytest.mark.parametrize("case", ["missing", "empty", "truncated P5", "16 bit", "no station"])
@pytest.mark.parametrize("command", MAP_COMMANDS, ids=[c[0] for c in MAP_COMMANDS])
def test_every_command_refuses_a_bad_map_in_one_line(
    command: list[str], case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data, text = BAD_MAPS[case]
    path = tmp_path / "bad.pgm"
    if data is not None:
        path.write_bytes(data)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in command] + [str(path)]
    code, _, err = run(argv, capsys)
    assert code == 2
    line = error_line(err)
    assert line.startswith(f"cuppe {command[0]}: error: {path}: ") and text in line, err
    assert not (tmp_path / "runs").exists() or not any(
        (tmp_path / "runs").iterdir()
    )  # no log of a mission that never ran


ZENOH_COMMANDS = [
    ["echo", "cuppe/**"],
    ["record", "-o", "{tmp}/r.mcap"],
    ["status"],
    ["foxglove", "--port", "0"],
    ["replay", str(Path(__file__).parents[1] / "data" / "golden" / "sweep-tray3.mcap")],
    ["scanner"],
    ["router"],
]


@pytest.mark.parametrize(
    "config", [None, "{ this is: not json5 ]", '{ mode: "nonsense" }'], ids=["missing", "not json5", "bad value"]
)
@pytest.mark.parametrize("command", ZENOH_COMMANDS, ids=[c[0] for c in ZENOH_COMMANDS])
def test_a_bad_zenoh_config_is_one_line_naming_the_file(
    command: list[str], config: str | None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "zenoh.json5"
    if config is not None:
        path.write_text(config)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in command] + ["--zenoh-config", str(path)]
    code, _, err = run(argv, capsys)
    assert code == 2
    why = "no such zenoh config file" if config is None else "not a valid zenoh config: "
    line = error_line(err)
    assert line.startswith(f"cuppe {command[0]}: error: {path}: {why}") and " at /" not in line, err
    assert not (tmp_path / "r.mcap").exists()
