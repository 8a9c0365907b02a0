"""Golden logs: today's code must reproduce every recorded message of tests/data/golden/*.mcap.

Each golden log carries its map and its options. The test plans the map again, runs the pure
mission (no bus, no processes), turns the events into messages the way the stepper and the planner
do, with the log's own mission start, and compares them with the recorded ones message by message:
key, log time minus the mission start (simulated time), and the serialised bytes. A mismatch shows
as a unified diff of readable lines around the first difference. When a change of the mission is
intended, re-record with ``python -m tests.data.golden.make`` and say why in the commit.
"""

from __future__ import annotations

import difflib
import hashlib
import json
from pathlib import Path

import pytest
from google.protobuf import json_format

from cuppe_runtime import keys
from cuppe_runtime.logs import MissionLog, messages
from cuppe_runtime.scenes import MissionMessages, grid_msg, map_scene_msg
from planners.metrics import CoverageJudge
from planners.mission import GridCupSensor, LocalRoutes, MissionOptions, MissionPlan, run_mission
from planners.pipeline import PlanOptions, plan

GOLDEN = Path(__file__).parents[1] / "data" / "golden"
LOGS = sorted(GOLDEN.glob("*.mcap"))


def _line(key: str, t_rel: int, payload: bytes, msg: object) -> str:
    """One readable line: simulated time, key, the message as compact JSON (a digest when long)."""
    d = json_format.MessageToDict(msg, preserving_proto_field_name=True)  # type: ignore[arg-type]
    d.pop("timestamp", None)  # log time, shown as simulated time in front
    text = json.dumps(d, sort_keys=True, separators=(",", ":"))
    if len(text) > 240:
        text = f"<{len(payload)} bytes, sha256 {hashlib.sha256(payload).hexdigest()[:16]}> " + text[:160] + "..."
    return f"{t_rel / 1e9:14.9f} s  {key:18s} {text}"


def _expected(log: MissionLog, start_ns: int) -> list[tuple[str, int, object]]:
    grid = log.map()
    assert grid is not None, f"{log.path}: a golden log must carry its map"
    plan_opts = log.options("plan_options")
    mission_opts = log.options("mission_options")
    popts = PlanOptions(**{k: tuple(v) if isinstance(v, list) else v for k, v in plan_opts.items()})
    mopts = MissionOptions(**mission_opts)
    p = plan(grid, popts)
    mp = MissionPlan.from_plan(p)
    robot = log.metadata["cuppe.mission"].get("robot", "r1")
    stream = MissionMessages(
        mp,
        robot=robot,
        tray=mopts.tray,
        radius_m=popts.robot_radius_m,
        map_name=log.metadata["cuppe.map"]["map"],
        task=popts.task,
        start_ns=start_ns,
    )
    out: list[tuple[str, int, object]] = [
        (keys.MAP_GRID, start_ns, grid_msg(grid, start_ns)),
        (keys.MAP_SCENE, start_ns, map_scene_msg(p, start_ns)),
    ]

    def add(msgs):  # type: ignore[no-untyped-def]
        for topic, m, t, _ in msgs:
            out.append((keys.mission_key(robot, topic), t, m))

    add(stream.start())
    for ev in run_mission(mp, LocalRoutes(p.roadmap), GridCupSensor(grid), mopts, coverage=CoverageJudge(p.cspace)):
        add(stream.of(ev))
    return out


def _ordered(rows: list[tuple[str, int, bytes, object]]) -> list[tuple[str, int, bytes, object]]:
    # Per key in publication order (each key has one publisher), keys side by side: the file's
    # order across keys with equal log times is the recorder's arrival order, not the mission's.
    return sorted(rows, key=lambda r: (r[0], r[1]))


@pytest.mark.parametrize("path", LOGS, ids=[p.stem for p in LOGS])
def test_todays_code_reproduces_the_golden_log(path: Path) -> None:
    log = MissionLog.read(str(path))
    recorded = [(k, t, m.SerializeToString(), m) for k, t, m in messages(str(path))]
    start = min(t for _, t, _, _ in recorded)
    expected = [(k, t, m.SerializeToString(), m) for k, t, m in _expected(log, start)]
    got, want = _ordered(recorded), _ordered(expected)
    if [(k, t, b) for k, t, b, _ in got] != [(k, t, b) for k, t, b, _ in want]:
        a = [_line(k, t - start, b, m) for k, t, b, m in want]
        b_ = [_line(k, t - start, b, m) for k, t, b, m in got]
        i = next(i for i, (x, y) in enumerate(zip(a + [""], b_ + [""], strict=False)) if x != y)
        diff = list(difflib.unified_diff(a, b_, "today's code", f"{path.name}", n=2, lineterm=""))
        shown = "\n".join(diff[:60]) + (f"\n... {len(diff) - 60} more diff lines" if len(diff) > 60 else "")
        pytest.fail(
            f"{path.name}: {len(want)} messages today, {len(got)} recorded. First difference (message {i}):\n"
            f"  today:    {a[i] if i < len(a) else '(none)'}\n  recorded: {b_[i] if i < len(b_) else '(none)'}\n{shown}",
            pytrace=False,
        )


def test_there_are_golden_logs_and_they_are_small() -> None:
    assert len(LOGS) >= 2
    for p in LOGS:
        assert p.stat().st_size < 400_000, f"{p.name}: a golden log should stay small"
        log = MissionLog.read(str(p))
        assert log.summary is not None and log.summary.cups_collected == log.summary.cups_reachable > 0
