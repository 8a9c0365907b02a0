"""The launcher behind `cuppe mission`: validated options, checks before any process starts, a run."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import pytest

from cuppe_runtime.errors import CuppeError, OptionError, UsageError
from cuppe_runtime.keys import RobotNameError
from cuppe_runtime.launcher import Launcher, LaunchOptions
from cuppe_runtime.logs import MissionLog
from planners.errors import MapFormatError
from planners.mission import MissionOptions
from planners.pipeline import PlanOptions
from tests.helpers import SmallMission


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("startup_timeout_s", 0, "a number of seconds > 0"),
        ("startup_timeout_s", math.inf, "a number of seconds > 0"),
        ("realtime", -1.0, "a number of seconds >= 0"),
        ("realtime", True, "a number of seconds >= 0"),
        ("port", 65536, "a port number, 0-65535"),
        ("port", "8765", "a port number, 0-65535"),
        ("quiet", "yes", "True or False"),
        ("foxglove", 1, "True or False"),
        ("map_path", None, "a map file or a bundled map's name"),
        ("out_dir", 3, "a folder"),
        ("plan", {"task": "sweep"}, "a planners.pipeline.PlanOptions"),
        ("mission", None, "a planners.mission.MissionOptions"),
        ("listen", 7447, "None or an endpoint, tcp/<host>:<port>"),
        ("host", None, "an address to listen on"),
    ],
)
def test_a_bad_option_is_refused_naming_the_field_and_the_value(field: str, value: Any, expected: str) -> None:
    with pytest.raises(OptionError) as caught:
        LaunchOptions(**{field: value})
    assert (caught.value.name, caught.value.value, caught.value.expected) == (field, value, expected)
    assert str(caught.value) == f"{field} must be {expected}, got {value!r}"


def test_a_reserved_robot_name_is_refused() -> None:
    with pytest.raises(RobotNameError) as caught:
        LaunchOptions(robot="_")
    assert isinstance(caught.value, CuppeError)


def test_the_options_are_frozen_and_keyword_only() -> None:
    o = LaunchOptions()
    assert (o.map_path, o.plan, o.mission, o.robot, o.out_dir, o.listen, o.foxglove, o.port) == (
        "institute",
        PlanOptions(),
        MissionOptions(),
        "r1",
        "runs",
        None,
        False,
        8765,
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.quiet = True  # type: ignore[misc]
    with pytest.raises(TypeError):
        LaunchOptions("institute")  # type: ignore[misc]


def test_the_planner_and_the_stepper_get_the_plan_flags_as_given() -> None:
    o = LaunchOptions(
        map_path="m.yaml",
        plan=PlanOptions(
            task="cups", robot_radius_m=0.35, spacing_m=0.9, start_m=(1.5, -2.0), turn_cost_m=0.0, outline="octagon"
        ),
    )
    assert Launcher(o)._plan_flags() == [
        "--map",
        "m.yaml",
        "--task",
        "cups",
        "--robot-radius",
        "0.35",
        "--turn-cost",
        "0.0",
        "--outline",
        "octagon",
        "--spacing",
        "0.9",
        "--start",
        "1.5,-2.0",
    ]
    assert Launcher()._plan_flags() == [
        "--map",
        "institute",
        "--task",
        "sweep",
        "--robot-radius",
        "0.4",
        "--turn-cost",
        "0.5",
        "--outline",
        "auto",
    ]


def test_a_bad_map_fails_before_anything_starts_and_leaves_no_folder(tmp_path: Path) -> None:
    with pytest.raises(MapFormatError, match="none.pgm"):
        Launcher(LaunchOptions(map_path=str(tmp_path / "none.pgm"), out_dir=str(tmp_path / "runs"))).run()
    assert list(tmp_path.iterdir()) == []


def test_a_listen_endpoint_that_is_not_tcp_fails_before_anything_starts(
    small_mission: SmallMission, tmp_path: Path
) -> None:
    with pytest.raises(
        UsageError, match=r"^--listen: 'udp/127.0.0.1:7450': the mission's router listens on tcp/<host>:<port>"
    ) as caught:
        Launcher(
            LaunchOptions(map_path=str(small_mission.map), listen="udp/127.0.0.1:7450", out_dir=str(tmp_path / "runs"))
        ).run()
    assert caught.value.value == "udp/127.0.0.1:7450"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.timeout(240)
def test_a_run_gives_the_summary_and_the_log_of_cuppe_mission(small_mission: SmallMission, tmp_path: Path) -> None:
    o = LaunchOptions(
        map_path=str(small_mission.map), mission=MissionOptions(tray=3), out_dir=str(tmp_path / "runs"), quiet=True
    )
    r = Launcher(o).run()
    assert (r.exit_status, r.parts) == (0, (r.log,))
    assert Path(r.log).parent == tmp_path / "runs" and Path(r.log).name.startswith("small-")
    expected = json.loads(small_mission.summary_json.read_text())  # the same mission, by cuppe mission --tray 3
    del expected["log"]
    assert r.summary == expected
    log = MissionLog.read(r.log)
    assert log.summary is not None and log.summary.cups_collected == expected["cups_collected"]
    assert json.loads(log.metadata["cuppe.mission"]["mission_options"]) == dataclasses.asdict(o.mission)
