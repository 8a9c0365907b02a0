"""The fixtures of the ``cuppe`` pytest plugin (:mod:`cuppe_runtime.pytest_plugin`), which loads
this module: apart from it, so that importing the plugin module needs no pytest.

The log reader is imported by the fixtures, when a test asks for them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest


@pytest.fixture
def cuppe_logs(request: pytest.FixtureRequest) -> list[str]:
    return list(request.config.getoption("--cuppe-log"))


@pytest.fixture
def mission_log() -> Callable[..., Any]:
    from cuppe_runtime.logs import MissionLog

    return MissionLog.read


@pytest.fixture(name="assert_valid_mission")
def _assert_valid_mission() -> Callable[..., None]:
    from cuppe_runtime.pytest_plugin import assert_valid_mission

    return assert_valid_mission
