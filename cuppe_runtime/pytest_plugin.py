"""A pytest plugin (entry point ``cuppe``) for testing with Cupp-E logs.

Fixtures:

- ``cuppe_logs``: the paths given with ``--cuppe-log PATH`` (repeatable).
- ``mission_log``: a function ``(path, robot="r1") -> MissionLog``.
- ``assert_valid_mission``: :func:`cuppe_runtime.replay.assert_valid_mission`.

For example::

    def test_my_run(mission_log, assert_valid_mission):
        log = mission_log("runs/institute-20261214T101500Z.mcap")
        assert_valid_mission(log)
        assert log.summary.coverage_ratio >= 0.995

Imports are deferred to the fixtures, so having the plugin installed costs a test run nothing.
"""

from __future__ import annotations

from typing import Any, Callable

import pytest


def pytest_addoption(parser: Any) -> None:
    parser.getgroup("cuppe").addoption(
        "--cuppe-log", action="append", default=[], metavar="PATH", help="a Cupp-E MCAP log for the cuppe_logs fixture (repeatable)"
    )


@pytest.fixture
def cuppe_logs(request: Any) -> list[str]:
    return list(request.config.getoption("--cuppe-log"))


@pytest.fixture
def mission_log() -> Callable[..., Any]:
    from cuppe_runtime.replay import MissionLog

    return MissionLog.read


@pytest.fixture(name="assert_valid_mission")
def _assert_valid_mission() -> Callable[..., None]:
    from cuppe_runtime.replay import assert_valid_mission

    return assert_valid_mission
