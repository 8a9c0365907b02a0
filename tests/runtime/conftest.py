"""The runtime's fixtures: a small recorded mission, run once per session by the tests that read
logs; a zenoh router on a free loopback port; processes stopped at teardown."""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from planners.buildings import generate_building
from planners.maps import write_pgm
from tests.helpers import CUPPE, Procs, Router, SmallMission, running_router


@pytest.fixture(scope="session")
def small_mission(tmp_path_factory: pytest.TempPathFactory) -> SmallMission:
    """`cuppe mission` on a generated 40 x 20 m building with 12 cups, a tray of 3."""
    tmp = tmp_path_factory.mktemp("mission")
    m = tmp / "small.pgm"
    write_pgm(m, generate_building(400, 200, cups=12, seed=3))
    proc = subprocess.run(
        [
            CUPPE,
            "mission",
            "--map",
            str(m),
            "--out",
            str(tmp / "runs"),
            "--tray",
            "3",
            "-q",
            "--json",
            str(tmp / "s.json"),
        ],
        capture_output=True,
        text=True,
        timeout=200,
    )
    assert proc.returncode == 0, proc.stderr
    return SmallMission(m, Path(proc.stdout.strip().splitlines()[-1]), tmp / "s.json")


@pytest.fixture
def router() -> Iterator[Router]:
    """``cuppe router`` on a free loopback port, ready (:func:`tests.helpers.running_router`);
    stopped at teardown."""
    with running_router() as r:
        yield r


@pytest.fixture
def procs(tmp_path: Path) -> Iterator[Procs]:
    """Processes started by the test, their output in files; stopped at teardown."""
    ps = Procs(tmp_path)
    try:
        yield ps
    finally:
        ps.stop_all()
