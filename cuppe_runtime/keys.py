"""The key space: every zenoh key the project publishes, queries or declares, spelled here once.

Two shapes, told apart by their number of chunks::

    cuppe/<robot>/<topic>          a robot's own keys: exactly three chunks
    cuppe/_/<part>/<name>[/...]    everything else (map, planner, scanner, liveliness, fleet):
                                   four chunks or more, under the shared prefix ``cuppe/_``

So a wildcard over robots, ``cuppe/*/cups`` or ``cuppe/*/*``, can only match a robot's key (zenoh's
``*`` is exactly one chunk), while ``cuppe/**`` still gets everything. Other ways were weighed:

- ``cuppe/@map/...``: a chunk that starts with ``@`` is *verbatim* in zenoh, matched by no wildcard,
  not even ``**``; a recorder or live view of ``cuppe/**`` would never see the map.
- ``cuppe/$map/...``: zenoh allows ``$`` only in ``$*``; not a key.
- ``cuppe/robots/<robot>/...``: keeps ``cuppe/map/...`` where it was but changes every robot key,
  which users, the layout and the judge address as ``cuppe/<robot>/...``.

The names in :data:`RESERVED` are refused as robot names (:func:`check_robot`): ``_`` would put a
robot under the shared prefix, and the others were the shared keys' second chunk before (logs
recorded then are read through :func:`current`) or are the judge's.

>>> robot_key("r1", "pose")
'cuppe/r1/pose'
>>> current("cuppe/map/grid")  # a log recorded before the shared prefix
'cuppe/_/map/grid'
"""

from __future__ import annotations

from cuppe_runtime.errors import CuppeError

__all__ = [
    "ALL",
    "SHARED",
    "ROBOT_TOPICS",
    "RESERVED",
    "MAP_GRID",
    "MAP_SCENE",
    "MAP_CUPS",
    "MAP_ALL",
    "PLANNER_MAP",
    "PLANNER_ROUTE",
    "PLANNER_PLAN",
    "SCANNER_SCAN",
    "ALIVE_ALL",
    "FLEET_ALL",
    "RobotNameError",
    "check_robot",
    "robot_key",
    "any_robot",
    "shared_key",
    "mission_key",
    "alive_key",
    "alive_of",
    "parse_alive",
    "LEGACY",
    "current",
]

ALL = "cuppe/**"
"""Every key of the project."""
SHARED = "cuppe/_"
"""The prefix of every key that is not a robot's."""

ROBOT_TOPICS = ("pose", "tf", "scene", "state", "cups", "log", "summary")
"""The ``<topic>`` of ``cuppe/<robot>/<topic>``, what the stepper publishes."""

MAP_GRID = f"{SHARED}/map/grid"
"""``foxglove.Grid``: the occupancy grid, from the planner, cached."""
MAP_SCENE = f"{SHARED}/map/scene"
"""``foxglove.SceneUpdate``: cells, soft edges, road map, stations, from the planner, cached."""
MAP_CUPS = f"{SHARED}/map/cups"
"""``foxglove.SceneUpdate``: the cups on the floor, from the stepper, cached."""
MAP_ALL = f"{SHARED}/map/**"

PLANNER_MAP = f"{SHARED}/planner/map"
"""Queryable: -> ``cuppe.v1.MapFiles`` (the map's files, for recorders)."""
PLANNER_ROUTE = f"{SHARED}/planner/route"
"""Queryable: ``RouteRequest`` -> ``Route``."""
PLANNER_PLAN = f"{SHARED}/planner/plan"
"""Queryable: ``PlanRequest`` -> ``Plan``."""
SCANNER_SCAN = f"{SHARED}/scanner/scan"
"""Queryable: ``ScanRequest`` -> ``ScanReply``."""

_ALIVE = f"{SHARED}/alive"
ALIVE_ALL = f"{_ALIVE}/**"
"""Every liveliness token: ``cuppe/_/alive/<kind>/<id>``."""
FLEET_ALL = f"{SHARED}/fleet/**"
"""The fleet's keys (issue 22: ``cuppe/_/fleet/report``)."""

RESERVED = frozenset({"_", "map", "planner", "scanner", "alive", "fleet", "traffic", "clock"})
"""Names that are never a robot's (compared without case): the shared prefix, the second chunks
of the shared keys before it (so old logs read unambiguously), and those the mission judge skips."""

_NAME_OK = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")
_NAME_MAX = 64


class RobotNameError(CuppeError, ValueError):
    """A robot name that is not one chunk of letters, digits, ``_`` and ``-``, or is reserved.
    ``name`` is the bad value."""

    def __init__(self, name: str, problem: str) -> None:
        self.name = name
        super().__init__(f"{name!r} {problem}")


def check_robot(name: str) -> str:
    """``name`` if it can be a robot's name, else :class:`RobotNameError` naming it.

    >>> check_robot("map")
    Traceback (most recent call last):
    ...
    cuppe_runtime.keys.RobotNameError: 'map' is reserved (not a robot name: _, alive, clock, fleet, map, planner, scanner, traffic)
    """  # noqa: E501 - a doctest's exception is one line
    if not (0 < len(name) <= _NAME_MAX) or not set(name) <= _NAME_OK:
        raise RobotNameError(name, f"is not a robot name (1 to {_NAME_MAX} letters, digits, '_' or '-')")
    if name.lower() in RESERVED:
        raise RobotNameError(name, f"is reserved (not a robot name: {', '.join(sorted(RESERVED))})")
    return name


def robot_key(robot: str, topic: str) -> str:
    """``cuppe/<robot>/<topic>``; :class:`RobotNameError` for a name that cannot be a robot's."""
    return f"cuppe/{check_robot(robot)}/{topic}"


def any_robot(topic: str) -> str:
    """The key expression of ``topic`` of every robot: ``cuppe/*/<topic>``."""
    return f"cuppe/*/{topic}"


def shared_key(path: str) -> str:
    """``cuppe/_/<path>``: ``path`` is at least two chunks (``map/cups``)."""
    if "/" not in path:
        raise ValueError(f"{path!r}: a shared key has a part and a name (such as 'map/cups')")
    return f"{SHARED}/{path}"


def mission_key(robot: str, topic: str) -> str:
    """The key of one of :class:`cuppe_runtime.scenes.MissionMessages`' topics: a robot's
    (``pose``) under ``cuppe/<robot>/``, a shared one (``map/cups``) under ``cuppe/_/``."""
    return shared_key(topic) if "/" in topic else robot_key(robot, topic)


def alive_key(kind: str, ident: str) -> str:
    """The liveliness token of a worker: ``cuppe/_/alive/<kind>/<id>``."""
    return f"{_ALIVE}/{kind}/{ident}"


def alive_of(kind: str) -> str:
    """The key expression of every worker of one kind: ``cuppe/_/alive/<kind>/*``."""
    return f"{_ALIVE}/{kind}/*"


def parse_alive(key: str) -> tuple[str, str] | None:
    """``(kind, id)`` of a liveliness token's key, None for a key that is not one."""
    prefix = _ALIVE + "/"
    if not key.startswith(prefix):
        return None
    kind, _, ident = key[len(prefix) :].partition("/")
    return (kind, ident) if kind and ident else None


LEGACY = {
    "cuppe/map/grid": MAP_GRID,
    "cuppe/map/scene": MAP_SCENE,
    "cuppe/map/cups": MAP_CUPS,
    "cuppe/planner/map": PLANNER_MAP,
    "cuppe/planner/route": PLANNER_ROUTE,
    "cuppe/planner/plan": PLANNER_PLAN,
    "cuppe/scanner/scan": SCANNER_SCAN,
}
"""The shared keys before they moved under ``cuppe/_`` (until 2026-12), old -> new."""
_LEGACY_ALIVE = "cuppe/alive/"


def current(key: str) -> str:
    """The key as it is today of a key that a log recorded before the shared prefix
    (:data:`LEGACY`, ``cuppe/alive/...``); any other key as it is."""
    new = LEGACY.get(key)
    if new is not None:
        return new
    if key.startswith(_LEGACY_ALIVE):
        return f"{_ALIVE}/{key[len(_LEGACY_ALIVE) :]}"
    return key
