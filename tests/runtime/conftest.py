"""A small recorded mission, run once per session by the tests that read logs."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from planners.buildings import generate_building
from planners.maps import write_pgm

CUPPE = str(Path(sys.executable).with_name("cuppe"))


@dataclass(frozen=True)
class SmallMission:
    map: Path
    log: Path
    summary_json: Path


@pytest.fixture(scope="session")
def small_mission(tmp_path_factory: pytest.TempPathFactory) -> SmallMission:
    """`cuppe mission` on a generated 40 x 20 m building with 12 cups, a tray of 3."""
    tmp = tmp_path_factory.mktemp("mission")
    m = tmp / "small.pgm"
    write_pgm(m, generate_building(400, 200, cups=12, seed=3))
    proc = subprocess.run(
        [CUPPE, "mission", "--map", str(m), "--out", str(tmp / "runs"), "--tray", "3", "-q", "--json", str(tmp / "s.json")],
        capture_output=True, text=True, timeout=200,
    )
    assert proc.returncode == 0, proc.stderr
    return SmallMission(m, Path(proc.stdout.strip().splitlines()[-1]), tmp / "s.json")
