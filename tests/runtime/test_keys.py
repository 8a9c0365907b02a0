"""The key space (cuppe_runtime.keys): a wildcard over robots matches robots' keys only, the
reserved names are no robot's, the old logs read under today's keys, and no module but
cuppe_runtime/keys.py spells a key.

Matching is zenoh's own (``zenoh.KeyExpr.intersects``), not a re-implementation of it.
"""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest
import zenoh
from mcap.reader import make_reader

from cuppe_runtime import keys
from cuppe_runtime.cli.info import describe
from cuppe_runtime.errors import CuppeError
from cuppe_runtime.keys import RobotNameError, check_robot
from cuppe_runtime.logs import MissionLog, messages, recorded
from cuppe_runtime.pytest_plugin import assert_valid_mission
from cuppe_runtime.scenes import MissionMessages
from cuppe_runtime.snapshot import read_snapshot
from cuppe_runtime.workers import StepperConfig
from planners.mission import MissionPlan

ROOT = Path(__file__).parents[2]
GOLDEN = sorted((ROOT / "tests" / "data" / "golden").glob("*.mcap"))
LEGACY = ROOT / "tests" / "data" / "legacy" / "cups-unload30-b84adf6.mcap"
"""The golden log cups-unload30 as recorded at commit b84adf6, before the shared keys moved
under cuppe/_ (its topics are cuppe/map/grid, /scene, /cups)."""

WORKERS = ("planner", "scanner", "stepper", "recorder", "replay", "foxglove")
ROBOT_KEYS = {keys.robot_key(r, t) for r in ("r1", "r7") for t in keys.ROBOT_TOPICS}
SHARED_KEYS = {
    keys.MAP_GRID,
    keys.MAP_SCENE,
    keys.MAP_CUPS,
    keys.PLANNER_MAP,
    keys.PLANNER_ROUTE,
    keys.PLANNER_PLAN,
    keys.SCANNER_SCAN,
    *(keys.alive_key(w, "1234-ab12cd34") for w in WORKERS),
    "cuppe/_/fleet/report",  # issue 22's fleet report, under keys.FLEET_ALL
}
"""Every key the system publishes, answers or declares, for two robots."""


def _matches(expr: str, candidates: set[str]) -> set[str]:
    e = zenoh.KeyExpr(expr)
    return {k for k in candidates if e.intersects(zenoh.KeyExpr(k))}


def test_the_shared_keys_are_these() -> None:
    # The table of the README and the CHANGELOG; a change here is a change for every user.
    assert sorted(SHARED_KEYS - {"cuppe/_/fleet/report"}) == sorted(
        [
            "cuppe/_/map/grid",
            "cuppe/_/map/scene",
            "cuppe/_/map/cups",
            "cuppe/_/planner/map",
            "cuppe/_/planner/route",
            "cuppe/_/planner/plan",
            "cuppe/_/scanner/scan",
            *(f"cuppe/_/alive/{w}/1234-ab12cd34" for w in WORKERS),
        ]
    )
    assert _matches(keys.FLEET_ALL, SHARED_KEYS) == {"cuppe/_/fleet/report"}


@pytest.mark.parametrize("topic", [*keys.ROBOT_TOPICS, "*"])
def test_a_wildcard_over_robots_matches_only_robot_keys(topic: str) -> None:
    everything = ROBOT_KEYS | SHARED_KEYS
    want = {k for k in ROBOT_KEYS if topic == "*" or k.endswith(f"/{topic}")}
    assert _matches(keys.any_robot(topic), everything) == want
    assert len(want) == (14 if topic == "*" else 2)


def test_everything_is_still_under_cuppe_double_star() -> None:
    everything = ROBOT_KEYS | SHARED_KEYS
    assert _matches(keys.ALL, everything) == everything
    assert _matches(keys.MAP_ALL, everything) == {keys.MAP_GRID, keys.MAP_SCENE, keys.MAP_CUPS}
    assert _matches(keys.ALIVE_ALL, everything) == {keys.alive_key(w, "1234-ab12cd34") for w in WORKERS}
    assert _matches(keys.alive_of("recorder"), everything) == {"cuppe/_/alive/recorder/1234-ab12cd34"}


def test_why_not_a_verbatim_chunk() -> None:
    # zenoh's verbatim chunks (@...) match no wildcard: cuppe/** would not record such a map.
    assert not zenoh.KeyExpr("cuppe/**").intersects(zenoh.KeyExpr("cuppe/@map/grid"))


@pytest.mark.parametrize("path", [*GOLDEN, LEGACY], ids=[p.name for p in [*GOLDEN, LEGACY]])
def test_in_a_recorded_log_the_readmes_cups_wildcard_gets_cup_events_only(path: Path) -> None:
    # The case: replay.messages(LOG, ["cuppe/*/cups"]) returned the map's cups scene too.
    got = list(messages(str(path), ["cuppe/*/cups", "cuppe/*/summary"]))
    assert {k for k, _, _ in got} == {"cuppe/r1/cups", "cuppe/r1/summary"}
    assert {type(m).DESCRIPTOR.full_name for k, _, m in got if k.endswith("/cups")} == {"cuppe.v1.CupEvent"}
    topics = {k for k, _, _ in messages(str(path))}
    assert _matches("cuppe/*/*", topics) == {f"cuppe/r1/{t}" for t in keys.ROBOT_TOPICS}
    assert topics - _matches("cuppe/*/*", topics) == {keys.MAP_GRID, keys.MAP_SCENE, keys.MAP_CUPS}


def _raw_topics(path: Path) -> dict[str, int]:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    counts = summary.statistics.channel_message_counts
    return {ch.topic: int(counts[cid]) for cid, ch in summary.channels.items()}


def test_a_log_from_before_reads_under_todays_keys() -> None:
    raw = _raw_topics(LEGACY)
    assert {"cuppe/map/grid", "cuppe/map/scene", "cuppe/map/cups"} <= set(raw)  # the fixture is old indeed
    got = list(messages(str(LEGACY)))
    assert (
        {k for k, _, _ in got}
        == {keys.current(t) for t in raw}
        == {keys.MAP_GRID, keys.MAP_SCENE, keys.MAP_CUPS} | {f"cuppe/r1/{t}" for t in keys.ROBOT_TOPICS}
    )
    assert sum(1 for k, _, _ in got if k == keys.MAP_CUPS) == raw["cuppe/map/cups"]
    assert list(messages(str(LEGACY), "cuppe/map/**")) == []  # the old keys are gone, not aliased
    # A replay republishes it under today's keys (cuppe replay publishes what recorded() yields).
    assert {r.key for r in recorded(str(LEGACY), keys.MAP_ALL)} == {keys.MAP_GRID, keys.MAP_SCENE, keys.MAP_CUPS}
    snap = read_snapshot(str(LEGACY))
    assert snap.grid is not None and any(k == keys.MAP_SCENE for k, _ in snap.entities)
    log = MissionLog.read(str(LEGACY))
    assert_valid_mission(log)
    d = describe(str(LEGACY))
    assert {c["key"]: c.get("recorded_as") for c in d["channels"] if "recorded_as" in c} == {
        keys.MAP_GRID: "cuppe/map/grid",
        keys.MAP_SCENE: "cuppe/map/scene",
        keys.MAP_CUPS: "cuppe/map/cups",
    }
    assert d["summary"]["cups_collected"] == log.summary.cups_collected


def test_the_old_keys_map_to_the_new_and_nothing_else_moves() -> None:
    assert keys.LEGACY == {
        "cuppe/map/grid": "cuppe/_/map/grid",
        "cuppe/map/scene": "cuppe/_/map/scene",
        "cuppe/map/cups": "cuppe/_/map/cups",
        "cuppe/planner/map": "cuppe/_/planner/map",
        "cuppe/planner/route": "cuppe/_/planner/route",
        "cuppe/planner/plan": "cuppe/_/planner/plan",
        "cuppe/scanner/scan": "cuppe/_/scanner/scan",
    }
    assert keys.current("cuppe/alive/stepper/12-ab") == "cuppe/_/alive/stepper/12-ab"
    # An old log of a robot named map (accepted then) keeps its own keys.
    assert keys.current("cuppe/map/pose") == "cuppe/map/pose"
    assert keys.current("cuppe/r1/cups") == "cuppe/r1/cups"
    assert keys.current(keys.MAP_CUPS) == keys.MAP_CUPS


@pytest.mark.parametrize("name", sorted(keys.RESERVED) + ["Map", "FLEET"])
def test_a_reserved_name_is_no_robot(name: str) -> None:
    with pytest.raises(
        RobotNameError,
        match=rf"^'{name}' is reserved \(not a robot name: _, alive, clock, fleet, map, planner, scanner, traffic\)$",
    ) as e:
        check_robot(name)
    assert e.value.name == name and isinstance(e.value, CuppeError)


@pytest.mark.parametrize("name", ["", "a/b", "*", "r$", "r 1", "x" * 65])
def test_a_name_that_is_no_key_chunk_is_no_robot(name: str) -> None:
    with pytest.raises(RobotNameError, match=r"is not a robot name \(1 to 64 letters, digits, '_' or '-'\)$") as e:
        check_robot(name)
    assert e.value.name == name


def test_every_way_to_name_a_robot_refuses_the_reserved_ones() -> None:
    assert check_robot("r1") == "r1" and check_robot("_r") == "_r" and check_robot("mapper") == "mapper"
    with pytest.raises(RobotNameError, match="'map' is reserved"):
        keys.robot_key("map", "pose")
    with pytest.raises(RobotNameError, match="'planner' is reserved"):
        StepperConfig(robot="planner")
    with pytest.raises(RobotNameError, match="'alive' is reserved"):
        MissionMessages(
            MissionPlan.__new__(MissionPlan),
            robot="alive",
            tray=1,
            radius_m=0.4,
            map_name="m",
            task="sweep",
            start_ns=0,
        )
    with pytest.raises(RobotNameError, match="'map' is reserved"):
        MissionLog.read(str(GOLDEN[0]), robot="map")


def test_a_missions_topics_become_their_keys() -> None:
    assert keys.mission_key("r1", "pose") == "cuppe/r1/pose"
    assert keys.mission_key("r1", "map/cups") == keys.MAP_CUPS
    assert keys.parse_alive("cuppe/_/alive/stepper/12-ab/c") == ("stepper", "12-ab/c")
    assert keys.parse_alive("cuppe/alive/stepper/12") is None and keys.parse_alive("cuppe/_/alive/x") is None


def test_the_layout_shows_todays_keys() -> None:
    layout = json.loads((ROOT / "foxglove" / "cuppe-layout.json").read_text(encoding="utf-8"))
    text = json.dumps(layout)
    known = {keys.MAP_GRID, keys.MAP_SCENE, keys.MAP_CUPS} | {keys.robot_key("r1", t) for t in keys.ROBOT_TOPICS}
    used = {k for k in known if f'"{k}' in text}
    assert {keys.MAP_GRID, keys.MAP_SCENE, keys.MAP_CUPS} <= used
    assert "cuppe/map/" not in text


def _spelled_keys(path: Path) -> list[str]:
    """The string literals (f-strings by their first part) of a module that begin with cuppe/,
    docstrings left out."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docs = {
        id(n.body[0].value)
        for n in ast.walk(tree)
        if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
        and n.body
        and isinstance(n.body[0], ast.Expr)
        and isinstance(n.body[0].value, ast.Constant)
    }
    out = []
    for n in ast.walk(tree):
        if isinstance(n, ast.JoinedStr) and n.values and isinstance(n.values[0], ast.Constant):
            text = str(n.values[0].value)
        elif isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs:
            text = n.value
        else:
            continue
        if text.startswith("cuppe/"):
            out.append(text)
    return out


def test_no_module_but_keys_spells_a_key() -> None:
    found = {
        str(p.relative_to(ROOT)): _spelled_keys(p)
        for p in sorted((ROOT / "cuppe_runtime").rglob("*.py"))
        if p.name != "keys.py"
    }
    assert {p: k for p, k in found.items() if k} == {}


def test_the_readmes_table_is_the_key_space() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    table = readme.split("### Key space and messages", 1)[1].split("\n\n", 2)[1]
    rows = [line.split("`")[1] for line in table.splitlines() if line.startswith("| `")]
    assert rows == [
        *(f"cuppe/<robot>/{t}" for t in keys.ROBOT_TOPICS),
        keys.MAP_GRID,
        keys.MAP_SCENE,
        keys.MAP_CUPS,
        keys.PLANNER_MAP,
        keys.PLANNER_ROUTE,
        keys.PLANNER_PLAN,
        keys.SCANNER_SCAN,
        keys.alive_key("<worker>", "<id>"),
    ]
