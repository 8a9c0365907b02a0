"""A pytest plugin (entry point ``cuppe``) for testing with Cupp-E logs, and the check it offers.

Fixtures:

- ``cuppe_logs``: the paths given with ``--cuppe-log PATH`` (repeatable).
- ``mission_log``: a function ``(path, robot="r1") -> MissionLog``
  (:meth:`cuppe_runtime.logs.MissionLog.read`).
- ``assert_valid_mission``: :func:`assert_valid_mission`, which a script can import from here too.

For example::

    def test_my_run(mission_log, assert_valid_mission):
        log = mission_log("runs/institute-20261214T101500Z.mcap")
        assert_valid_mission(log)
        assert log.summary.coverage_ratio >= 0.995

Importing this module imports neither pytest nor the log reader, and does nothing else: the
fixtures live in :mod:`cuppe_runtime._pytest_fixtures`, which pytest loads with the plugin
(``pytest_plugins``), and every other import waits for the call that needs it. So a script that
only wants :func:`assert_valid_mission` needs no pytest, and having the plugin installed costs a
test run nothing.
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from cuppe_runtime.logs import MissionLog
    from planners.maps import GridMap

__all__ = ["assert_valid_mission", "pytest_addoption"]

pytest_plugins = ["cuppe_runtime._pytest_fixtures"]


def pytest_addoption(parser: Any) -> None:
    parser.getgroup("cuppe").addoption(
        "--cuppe-log",
        action="append",
        default=[],
        metavar="PATH",
        help="a Cupp-E MCAP log for the cuppe_logs fixture (repeatable)",
    )


def assert_valid_mission(log: MissionLog, grid: GridMap | None = None, *, tolerance_m: float = 1e-6) -> None:
    """Assert the invariants of a finished mission; an AssertionError says which one broke.

    Always: a summary; log times that never go back; never faster than the recorded speed limit;
    the tray never above its capacity; every collected cup unloaded, each once, and the summary's
    counts agreeing; the summary's distance within 1 % of the poses' polyline. With the map (the
    log's own, or ``grid``): every straight segment between consecutive poses inside the
    configuration space, and the mission starting and ending at a station.
    """
    import numpy as np  # here, not at the top: importing the plugin stays cheap
    import shapely

    s = log.summary
    assert s is not None, f"{log.path}: no mission summary for robot {log.robot} (the mission did not end)"
    assert len(log.poses) >= 1, f"{log.path}: no poses"
    times = [p.t_ns for p in log.poses]
    assert all(b >= a for a, b in itertools.pairwise(times)), "pose log times go back"
    speed = float(log.options("mission_options").get("speed_kmh", 5.0)) / 3.6
    for a, b in itertools.pairwise(log.poses):
        d = math.hypot(b.x - a.x, b.y - a.y)
        dt = (b.t_ns - a.t_ns) / 1e9
        assert d <= speed * dt * (1 + 1e-9) + 1e-9, (
            f"faster than {speed * 3.6:g} km/h at t = {b.t_ns} ns: {d:.3f} m in {dt:.6f} s"
        )
    caps = {st.tray_capacity for st in log.states}
    cap = max(caps) if caps else int(log.options("mission_options").get("tray", 20))
    assert all(c.tray <= cap for c in log.cups), f"the tray held more than {cap}"
    assert all(st.tray <= cap for st in log.states), f"the tray held more than {cap}"
    collected = [c.cup_id for c in log.cups if c.kind == c.COLLECTED]
    unloaded = [c.cup_id for c in log.cups if c.kind == c.UNLOADED]
    assert len(set(collected)) == len(collected), "a cup was collected twice"
    assert sorted(collected) == sorted(unloaded), "the cups collected are not the cups unloaded"
    assert s.cups_collected == s.cups_unloaded == len(collected), (
        f"summary: {s.cups_collected} collected, {s.cups_unloaded} unloaded; events: {len(collected)}"
    )
    length = log.path_length_m
    assert abs(s.distance_m - length) <= 0.01 * max(length, 1e-9) + 1e-6, (
        f"summary distance {s.distance_m:.2f} m, poses {length:.2f} m"
    )
    g = grid if grid is not None else log.map()
    if g is None:
        return
    from planners.cspace import build_cspace

    plan_opts = log.options("plan_options")
    cs = build_cspace(g, robot_radius_m=float(plan_opts.get("robot_radius_m", 0.4)), start_m=plan_opts.get("start_m"))
    inside = cs.polygon.buffer(tolerance_m)
    shapely.prepare(inside)
    pts = np.array([(p.x, p.y) for p in log.poses])
    if len(pts) >= 2:
        segs = shapely.linestrings(np.stack([pts[:-1], pts[1:]], axis=1))
        ok = shapely.covers(inside, segs)
        if not ok.all():
            i = int(np.flatnonzero(~ok)[0])
            raise AssertionError(
                f"segment {i} from {tuple(pts[i])} to {tuple(pts[i + 1])} leaves the configuration space"
            )
    st = np.asarray(g.stations_m, dtype=np.float64).reshape(-1, 2)
    for what, p in (("starts", pts[0]), ("ends", pts[-1])):
        near = float(np.hypot(*(st - p).T).min()) if len(st) else math.inf
        assert near <= g.resolution_m_per_px + 1e-6, f"the mission {what} {near:.2f} m from the nearest station"
