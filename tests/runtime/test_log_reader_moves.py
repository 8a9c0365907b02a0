"""The log reader moved to ``cuppe_runtime.logs`` and ``assert_valid_mission`` to the pytest plugin;
the old imports keep working with a DeprecationWarning, and the plugin module imports cheaply."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from cuppe_runtime import logs, pytest_plugin

OLD_NAMES = [
    "LogError",
    "READ_ERRORS",
    "open_log",
    "unreadable",
    "messages",
    "parts",
    "Recorded",
    "recorded",
    "first_log_time",
    "mission_start",
    "log_span",
    "map_files",
    "metadata",
    "attachments",
    "MissionLog",
    "Pose",
]


def test_the_documented_import_still_works_with_a_warning() -> None:
    with pytest.warns(DeprecationWarning) as caught:
        from cuppe_runtime.replay import MissionLog, assert_valid_mission, messages
    assert (messages, MissionLog, assert_valid_mission) == (
        logs.messages,
        logs.MissionLog,
        pytest_plugin.assert_valid_mission,
    )
    assert [str(w.message) for w in caught] == [
        "cuppe_runtime.replay is deprecated: import MissionLog from cuppe_runtime.logs",
        "cuppe_runtime.replay is deprecated: import assert_valid_mission from cuppe_runtime.pytest_plugin",
        "cuppe_runtime.replay is deprecated: import messages from cuppe_runtime.logs",
    ]
    assert {w.filename for w in caught} == {__file__}  # the warning points at the importing line


@pytest.mark.parametrize("name", OLD_NAMES)
def test_every_old_name_is_the_log_readers(name: str) -> None:
    replay = importlib.import_module("cuppe_runtime.replay")
    with pytest.warns(
        DeprecationWarning, match=f"^cuppe_runtime.replay is deprecated: import {name} from cuppe_runtime.logs$"
    ):
        assert getattr(replay, name) is getattr(logs, name)


def test_the_old_module_lists_its_names_and_refuses_others() -> None:
    replay = importlib.import_module("cuppe_runtime.replay")
    assert sorted(replay.__all__) == sorted([*OLD_NAMES, "assert_valid_mission"]) == dir(replay)
    with pytest.raises(AttributeError, match="^module 'cuppe_runtime.replay' has no attribute 'nothing'$"):
        replay.nothing  # noqa: B018


def test_importing_the_old_module_or_the_plugin_warns_of_nothing_and_pulls_in_nothing_heavy() -> None:
    code = (
        "import sys, warnings; warnings.simplefilter('error'); import cuppe_runtime.pytest_plugin, cuppe_runtime.replay; "
        "print(sorted(m for m in ('pytest', 'numpy', 'shapely', 'zenoh', 'mcap', 'cuppe_runtime.logs', 'planners') if m in sys.modules))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert (proc.returncode, proc.stdout, proc.stderr) == (0, "[]\n", "")


def test_assert_valid_mission_works_without_pytest() -> None:
    # A script checks a log with it: the plugin module is imported outside any test run, with
    # pytest blocked, and the check still says what broke.
    code = (
        "import sys; sys.modules['pytest'] = None\n"
        "from cuppe_runtime.logs import MissionLog\n"
        "from cuppe_runtime.pytest_plugin import assert_valid_mission\n"
        "try:\n    assert_valid_mission(MissionLog('x.mcap', 'r1'))\n"
        "except AssertionError as exc:\n    print(exc)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert (proc.returncode, proc.stdout, proc.stderr) == (
        0,
        "x.mcap: no mission summary for robot r1 (the mission did not end)\n",
        "",
    )
