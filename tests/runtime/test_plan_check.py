"""The stepper's check of the planner's plan (issue 20): the map's files by content, the plan
options given, both sides named in one line."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from cuppe_runtime.errors import CuppeError
from cuppe_runtime.plan_check import (
    PlanExpectation,
    PlanMismatch,
    Planned,
    check_plan,
    map_sha256,
    map_sha256_of,
    options_from_json,
    options_json,
    planned_from_map_files,
)
from cuppe_runtime.workers import load_map_files, map_files_msg
from planners.buildings import generate_building
from planners.maps import load_map, map_files, write_pgm
from planners.pipeline import PlanOptions
from schemas.cuppe.v1 import services_pb2

SHA = "0123456789ab" + "0" * 52


def _planned(**options: object) -> Planned:
    return Planned("institute.yaml", SHA, PlanOptions(**options), start_m=(3.0, 4.0))  # type: ignore[arg-type]


def test_the_hash_is_of_the_contents_in_order_not_of_names_or_folders(tmp_path: Path) -> None:
    a = tmp_path / "a.pgm"
    write_pgm(a, generate_building(400, 200, cups=2, seed=1))
    (tmp_path / "elsewhere").mkdir()
    b = tmp_path / "elsewhere" / "b.pgm"
    shutil.copyfile(a, b)
    assert map_sha256_of(str(a)) == map_sha256_of(str(b)) == map_sha256([a.read_bytes()])
    assert len({map_sha256([b"ab", b"c"]), map_sha256([b"a", b"bc"]), map_sha256([b"c", b"ab"])}) == 3
    # A .yaml's hash covers its image too.
    files = map_files("institute")
    assert [Path(f).name for f in files] == ["institute.yaml", "institute.pgm"]
    assert (
        map_sha256_of("institute")
        == map_sha256([Path(f).read_bytes() for f in files])
        != map_sha256([Path(files[0]).read_bytes()])
    )


def test_nothing_given_checks_nothing_and_the_same_options_pass() -> None:
    check_plan(PlanExpectation(), _planned(task="cups"))
    assert not PlanExpectation().given
    check_plan(
        PlanExpectation(
            task="sweep", robot_radius_m=0.4, spacing_m=0.8, turn_cost_m=0.5, outline="auto", start_m=(3.0, 4.0)
        ),
        _planned(),
    )


@pytest.mark.parametrize(
    ("expect", "message"),
    [
        (PlanExpectation(task="cups"), "--task cups, but the planner planned task sweep"),
        (PlanExpectation(robot_radius_m=0.3), "--robot-radius 0.3, but the planner planned robot radius 0.4 m"),
        (PlanExpectation(spacing_m=1.0), "--spacing 1, but the planner planned spacing 0.8 m, from task sweep"),
        (PlanExpectation(turn_cost_m=0.0), "--turn-cost 0, but the planner planned turn cost 0.5 m"),
        (PlanExpectation(outline="octagon"), "--outline octagon, but the planner planned outline auto"),
        (PlanExpectation(start_m=(1.0, 2.0)), "--start 1,2, but the planner planned start 3,4"),
    ],
)
def test_each_option_given_that_differs_names_both_sides(expect: PlanExpectation, message: str) -> None:
    with pytest.raises(PlanMismatch, match=f"^the planner's plan is not the one asked for: {message}$") as info:
        check_plan(expect, _planned())
    assert len(info.value.mismatches) == 1 and info.value.mismatches[0][0] == message.split()[0]


def test_a_spacing_the_planner_was_given_is_named_as_such_and_a_start_it_was_given_wins() -> None:
    with pytest.raises(PlanMismatch, match=r"--spacing 2, but the planner planned spacing 1.5 m$"):
        check_plan(PlanExpectation(spacing_m=2.0), _planned(spacing_m=1.5))
    with pytest.raises(PlanMismatch, match=r"--start 3,4, but the planner planned start 5,6$"):
        check_plan(PlanExpectation(start_m=(3.0, 4.0)), _planned(start_m=(5.0, 6.0)))
    # From the map's reply the plan's start is not known yet: the check of a default start waits.
    check_plan(PlanExpectation(start_m=(1.0, 2.0)), Planned("m.pgm", SHA, PlanOptions()))


def test_another_map_and_other_options_are_one_line_with_every_difference(tmp_path: Path) -> None:
    other = tmp_path / "other.pgm"
    other.write_bytes(b"P5 not the planner's")
    ours = map_sha256([other.read_bytes()])
    with pytest.raises(PlanMismatch) as info:
        check_plan(PlanExpectation(map_path=str(other), task="cups"), _planned())
    assert str(info.value) == (
        f"the planner's plan is not the one asked for: --map {other} (sha256 {ours[:12]}), but the planner planned the map "
        "institute.yaml (sha256 0123456789ab); --task cups, but the planner planned task sweep"
    )
    assert "\n" not in str(info.value)
    # A planner that sent no hash cannot be matched, and says why.
    with pytest.raises(PlanMismatch, match=r"planned the map institute.yaml \(no content hash \(an older planner\)\)$"):
        check_plan(PlanExpectation(map_path=str(other)), Planned("institute.yaml", "", PlanOptions()))


def test_the_planner_options_travel_as_json_and_bad_ones_are_named() -> None:
    o = PlanOptions(
        task="cups", robot_radius_m=0.3, spacing_m=1.5, start_m=(1.0, 2.0), turn_cost_m=0.0, outline="octagon"
    )
    assert options_from_json(options_json(o), where="x") == o
    with pytest.raises(
        CuppeError, match=r"^cuppe/_/planner/map: the planner's options are not valid: expected an object, found list$"
    ):
        options_from_json("[]", where="cuppe/_/planner/map")
    with pytest.raises(CuppeError, match=r"^cuppe/_/planner/plan: the planner's options are not valid: .*task"):
        options_from_json('{"task": "mop"}', where="cuppe/_/planner/plan")


def test_the_planner_map_files_load_as_the_map_and_bad_names_are_refused() -> None:
    grid = load_map("institute")
    m = map_files_msg(grid.source, grid, PlanOptions(task="cups"))
    planned = planned_from_map_files(m)
    assert (planned.map_name, planned.map_sha256, planned.options) == (
        "institute.yaml",
        map_sha256_of("institute"),
        PlanOptions(task="cups"),
    )
    loaded = load_map_files(m)
    assert (loaded.width_px, loaded.height_px, loaded.resolution_m_per_px) == (
        grid.width_px,
        grid.height_px,
        grid.resolution_m_per_px,
    )
    assert (
        (loaded.free == grid.free).all()
        and np.array_equal(loaded.cups_m, grid.cups_m)
        and np.array_equal(loaded.stations_m, grid.stations_m)
    )
    bad = services_pb2.MapFiles()
    bad.CopyFrom(m)
    bad.files[1].name = "../institute.pgm"
    with pytest.raises(CuppeError, match=r"^cuppe/_/planner/map: '../institute.pgm' is not a plain file name$"):
        load_map_files(bad)
    bad.CopyFrom(m)
    bad.map = "gone.yaml"
    with pytest.raises(
        CuppeError,
        match=r"^cuppe/_/planner/map: the map 'gone.yaml' is not among its files \(institute.yaml, institute.pgm\)$",
    ):
        load_map_files(bad)
