"""Deprecated: the log reader is :mod:`cuppe_runtime.logs`, and ``assert_valid_mission`` is in
:mod:`cuppe_runtime.pytest_plugin`.

Every name this module had still imports from here, with a :class:`DeprecationWarning` that says
where it lives now::

    from cuppe_runtime.replay import messages, MissionLog, assert_valid_mission  # warns
    from cuppe_runtime.logs import messages, MissionLog                          # instead
    from cuppe_runtime.pytest_plugin import assert_valid_mission
"""

from __future__ import annotations

import importlib
import warnings
from typing import Any

_MOVED = {
    **dict.fromkeys(
        [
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
        ],
        "cuppe_runtime.logs",
    ),
    "assert_valid_mission": "cuppe_runtime.pytest_plugin",
}
"""Each old name and the module it moved to."""

__all__ = list(_MOVED)


def __getattr__(name: str) -> Any:
    module = _MOVED.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    warnings.warn(f"cuppe_runtime.replay is deprecated: import {name} from {module}", DeprecationWarning, stacklevel=2)
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted(_MOVED)
