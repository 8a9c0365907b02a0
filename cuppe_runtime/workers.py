"""The workers: planner, scanner and stepper, each a thin ``main(config, bus)`` around pure code.

- planner: loads the map, plans it, answers ``cuppe/_/planner/route`` (RouteRequest -> Route) and
  ``cuppe/_/planner/plan`` (PlanRequest -> Plan).
- scanner: loads the map, answers ``cuppe/_/scanner/scan`` (ScanRequest -> ScanReply).
- stepper: asks the planner for the plan, runs :func:`planners.mission.run_mission` with routes and
  cup scans as queries, and publishes poses, states, cup events, log lines and the summary, each
  with the log time mission start + simulated time.

Every worker declares a liveliness token ``cuppe/_/alive/<kind>/<id>`` while it is up. Every
key comes from :mod:`cuppe_runtime.keys`.
"""

from __future__ import annotations

import os
import signal
import sys
import tempfile
import threading
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from cuppe_runtime import keys
from cuppe_runtime.bus import BackgroundPuts, Bus, NoReply, Publisher
from cuppe_runtime.errors import CuppeError
from cuppe_runtime.messages import (
    mission_plan_from_msg,
    plan_msg,
    route_from_msg,
    route_msg,
    scan_reply,
    seen_from_reply,
)
from cuppe_runtime.plan_check import (
    PlanExpectation,
    check_plan,
    map_sha256,
    map_sha256_of,
    options_json,
    planned_from_map_files,
    planned_from_plan,
)
from cuppe_runtime.scenes import MissionMessages, grid_msg, map_scene_msg
from planners.cspace import build_cspace
from planners.errors import RouteError
from planners.maps import GridMap, load_map, map_files
from planners.metrics import CoverageJudge
from planners.mission import (
    GridCupSensor,
    MissionOptions,
    MissionPlan,
    SeenCup,
    Summary,
    run_mission,
)
from planners.pipeline import PlanOptions, plan
from planners.roadmap import Route
from schemas.cuppe.v1 import geometry_pb2, services_pb2

__all__ = [
    "PlannerConfig",
    "ScannerConfig",
    "StepperConfig",
    "planner_main",
    "scanner_main",
    "stepper_main",
    "stop_on_signals",
    "Stop",
    "Ready",
    "PARENT_ENV",
    "RemoteRoutes",
    "RemoteSensor",
    "Publishers",
    "map_files_msg",
    "load_map_files",
]

XY = tuple[float, float]


PARENT_ENV = "CUPPE_PARENT_PID"
"""Set by ``cuppe mission`` for the workers it starts: they stop when that process is gone."""

HANDOVER_CACHE = 65536
"""Samples each of the stepper's publishers keeps (zenoh.ext AdvancedPublisher) for a recorder
that comes later: the one ``cuppe mission`` starts when a recorder dies asks for them, so what the
dead one had not written yet and what was sent while none listened is in the next part. That
many poses are a few megabytes, and several seconds of the fastest mission."""


class Stop(threading.Event):
    """Set when a worker is to stop; :attr:`signum` says which signal asked (None: something else,
    the launcher's end or the code)."""

    def __init__(self) -> None:
        super().__init__()
        self.signum: int | None = None


def stop_on_signals() -> Stop:
    """An event set by SIGINT or SIGTERM (the worker then stops cleanly, closing its session).

    A worker started by ``cuppe mission`` (:data:`PARENT_ENV` in its environment) also stops when
    the launcher is gone, even killed with SIGKILL: the workers live in their own sessions (so that
    Ctrl-C reaches only the launcher), and nothing else would stop them. The recorder then still
    finishes its file."""
    stop = Stop()

    def handler(signum: int, frame: object) -> None:
        if stop.signum is None:
            stop.signum = signum
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    parent = os.environ.get(PARENT_ENV, "")
    if parent.isdigit():

        def watch(pid: int = int(parent)) -> None:
            while not stop.wait(0.2):
                if os.getppid() != pid:  # re-parented: the launcher is gone
                    stop.set()

        threading.Thread(target=watch, name="watch-launcher", daemon=True).start()
    return stop


@dataclass(frozen=True)
class Ready:
    """What a worker serves, once it serves it: the line its command prints (:meth:`line`)."""

    worker: str
    """The worker's command: ``planner``, ``scanner``, ``stepper``."""
    serves: str
    """The keys it answers or publishes, in words."""
    map_name: str
    """The map's file name (no folder)."""
    detail: str = ""
    """A few facts about what it loaded, e.g. ``694 cells, task sweep``."""

    def line(self, where: str) -> str:
        """``cuppe <worker>: ready on <where>: <serves> for <map> (<detail>)``."""
        detail = f" ({self.detail})" if self.detail else ""
        return f"cuppe {self.worker}: ready on {where}: {self.serves} for {self.map_name}{detail}"


def _worker_id() -> str:
    return f"{os.getpid()}-{uuid.uuid4().hex[:6]}"


@dataclass(frozen=True)
class PlannerConfig:
    map_path: str
    plan: PlanOptions = PlanOptions()
    start_ns: int | None = None
    """Log time of the map's messages (``cuppe/_/map/*``): the mission start; default: now."""


@dataclass(frozen=True)
class ScannerConfig:
    map_path: str


@dataclass(frozen=True)
class StepperConfig:
    expect: PlanExpectation = PlanExpectation()
    """What the stepper was told of the plan (``--map`` and the plan flags): the planner's plan
    must match it (:func:`cuppe_runtime.plan_check.check_plan`); what it was not told, the map
    included, it takes from the planner."""
    robot: str = "r1"
    mission: MissionOptions = MissionOptions()
    realtime: float = 0.0
    """Simulated seconds per wall second (0: as fast as possible)."""
    start_ns: int | None = None
    """Log time of the mission start; default: now."""
    query_timeout_s: float = 5.0
    query_retries: int = 60
    """With 0.5 s between tries when nobody answers: a worker restarted by the launcher has about
    30 s to come back (a whole building's planner needs several seconds)."""
    plan_wait_s: float = 60.0
    handover_wait_s: float = 30.0
    """Before the summary of a mission that had a recorder, how long to wait for one to be back
    when none is (the launcher is starting the successor of a dead one): the stepper's publishers
    hold the samples it missed (:data:`HANDOVER_CACHE`), and they go when the stepper does."""

    def __post_init__(self) -> None:
        keys.check_robot(self.robot)


RECORDERS = keys.alive_of("recorder")


def hand_over(bus: Bus, stop: threading.Event, wait_s: float, *, linger_s: float = 1.0) -> bool:
    """Wait until a recorder is alive, at most ``wait_s``; when one had to be waited for, stay
    ``linger_s`` more for its history query to reach the caches. False when none came."""
    deadline = time.monotonic() + wait_s
    waited = False
    while not bus.alive(RECORDERS, timeout_s=0.5):
        if stop.is_set() or time.monotonic() > deadline:
            return False
        waited = True
        stop.wait(0.2)
    if waited:
        stop.wait(linger_s)
    return True


def map_files_msg(map_path: str, grid: GridMap, options: PlanOptions) -> services_pb2.MapFiles:
    """The map's files, its description and the plan options: what a log carries of its map."""
    m = services_pb2.MapFiles(
        map=os.path.basename(map_path),
        description=(
            f"{os.path.basename(map_path)}: {grid.width_px} x {grid.height_px} px "
            f"at {grid.resolution_m_per_px:g} m/px, "
            f"{len(grid.cups_m)} cups, {len(grid.stations_m)} stations"
        ),
        plan_options_json=options_json(options),
    )
    for f in map_files(map_path):
        with open(f, "rb") as fh:
            m.files.add(name=os.path.basename(f), data=fh.read())
    return m


def planner_main(
    config: PlannerConfig, bus: Bus, stop: threading.Event, *, ready: Callable[[Ready], None] | None = None
) -> int:
    grid = load_map(config.map_path)
    t_ns = config.start_ns if config.start_ns is not None else time.time_ns()
    # Before planning: a recorder that starts with the planner gets the map at once. The map's
    # messages are cached for viewers and recorders that come later.
    # The map's keys also answer a plain get with their sample (answer_get), for the zenoh tools.
    files = map_files_msg(config.map_path, grid, config.plan)
    map_bytes = files.SerializeToString()
    bus.queryable(keys.PLANNER_MAP, lambda _: (map_bytes, "cuppe.v1.MapFiles"))
    grid_pub = bus.publisher(keys.MAP_GRID, "foxglove.Grid", cache=1, answer_get=True)
    grid_pub.put(grid_msg(grid, t_ns).SerializeToString(), t_ns)
    result = plan(grid, config.plan)
    mission = MissionPlan.from_plan(result)
    pm = plan_msg(result, mission, os.path.abspath(config.map_path))
    # What the plan was made from, for the stepper to check against what it was told.
    pm.map_sha256, pm.plan_options_json = map_sha256(f.data for f in files.files), files.plan_options_json
    plan_bytes = pm.SerializeToString()
    rm = result.roadmap

    def on_route(payload: bytes) -> tuple[bytes, str]:
        req = services_pb2.RouteRequest()
        req.ParseFromString(payload)
        try:
            r = rm.route((req.start.x, req.start.y), (req.goal.x, req.goal.y))
            reply = route_msg(r)
        except RouteError as exc:
            reply = services_pb2.Route(ok=False, error=str(exc))
        return reply.SerializeToString(), "cuppe.v1.Route"

    bus.queryable(keys.PLANNER_ROUTE, on_route)
    bus.queryable(keys.PLANNER_PLAN, lambda _: (plan_bytes, "cuppe.v1.Plan"))
    # The map's scene after the plan is out (slow on a whole building): the stepper, waiting
    # for the plan, starts meanwhile. It is cached, like the grid, for whoever comes later.
    scene_pub = bus.publisher(keys.MAP_SCENE, "foxglove.SceneUpdate", cache=1, answer_get=True)
    scene_pub.put(map_scene_msg(result, t_ns).SerializeToString(), t_ns)
    rm.search_hubs()  # while the stepper begins: its unload trips' routes are then looked up
    bus.token(keys.alive_key("planner", _worker_id()))
    if ready:
        ready(
            Ready(
                "planner",
                f"{keys.PLANNER_ROUTE}, /plan, /map and {keys.MAP_GRID}, /scene",
                os.path.basename(config.map_path),
                f"{len(result.decomposition.cells)} cells, task {config.plan.task}",
            )
        )
    stop.wait()
    return 0


def scanner_main(
    config: ScannerConfig, bus: Bus, stop: threading.Event, *, ready: Callable[[Ready], None] | None = None
) -> int:
    grid = load_map(config.map_path)
    sensor = GridCupSensor(grid)

    def on_scan(payload: bytes) -> tuple[bytes, str]:
        req = services_pb2.ScanRequest()
        req.ParseFromString(payload)

        def keep(cups: list[SeenCup]) -> list[SeenCup]:
            return [c for c in cups if c.visible] if req.line_of_sight else cups

        if len(req.paths) or len(req.path) >= 2:
            lines = (
                [[(p.x, p.y) for p in line.points] for line in req.paths]
                if len(req.paths)
                else [[(p.x, p.y) for p in req.path]]
            )
            reply = services_pb2.ScanReply()
            for per in sensor.scan_paths(lines, req.radius_m):
                for cups in per:
                    reply.segments.add().cups.extend(scan_reply(keep(cups)).cups)
            return reply.SerializeToString(), "cuppe.v1.ScanReply"
        cups = sensor.scan((req.start.x, req.start.y), (req.end.x, req.end.y), req.radius_m)
        return scan_reply(keep(cups)).SerializeToString(), "cuppe.v1.ScanReply"

    bus.queryable(keys.SCANNER_SCAN, on_scan)
    bus.token(keys.alive_key("scanner", _worker_id()))
    if ready:
        ready(Ready("scanner", keys.SCANNER_SCAN, os.path.basename(config.map_path), f"{len(grid.cups_m)} cups"))
    stop.wait()
    return 0


class RemoteRoutes:
    """:class:`planners.mission.RouteService` over ``cuppe/_/planner/route``."""

    def __init__(self, bus: Bus, timeout_s: float, retries: int) -> None:
        self.bus, self.timeout_s, self.retries = bus, timeout_s, retries

    def route(self, a: XY, b: XY) -> Route:
        req = services_pb2.RouteRequest(
            start=geometry_pb2.Point2(x=a[0], y=a[1]), goal=geometry_pb2.Point2(x=b[0], y=b[1])
        )
        data = self.bus.query(
            keys.PLANNER_ROUTE, req.SerializeToString(), timeout_s=self.timeout_s, retries=self.retries
        )
        reply = services_pb2.Route()
        reply.ParseFromString(data)
        if not reply.ok:
            raise RouteError(reply.error or "the planner found no route", (a, b))
        return route_from_msg(reply)


class RemoteSensor:
    """:class:`planners.mission.CupSensor` over ``cuppe/_/scanner/scan``."""

    def __init__(self, bus: Bus, timeout_s: float, retries: int) -> None:
        self.bus, self.timeout_s, self.retries = bus, timeout_s, retries

    def scan(self, a: XY, b: XY, radius_m: float) -> list[SeenCup]:
        return self.scan_path([a, b], radius_m)[0]

    def scan_path(self, points: Sequence[XY], radius_m: float) -> list[list[SeenCup]]:
        return self.scan_paths([points], radius_m)[0]

    def scan_paths(self, paths: Sequence[Sequence[XY]], radius_m: float) -> list[list[list[SeenCup]]]:
        return self.scan_paths_later(paths, radius_m)()

    def scan_paths_later(
        self, paths: Sequence[Sequence[XY]], radius_m: float
    ) -> Callable[[], list[list[list[SeenCup]]]]:
        req = services_pb2.ScanRequest(radius_m=radius_m, line_of_sight=False)
        for line in paths:
            req.paths.add(points=[geometry_pb2.Point2(x=p[0], y=p[1]) for p in line])
        later = self.bus.query_later(
            keys.SCANNER_SCAN, req.SerializeToString(), timeout_s=self.timeout_s, retries=self.retries
        )
        return lambda: self._split(later(), paths)

    @staticmethod
    def _split(data: bytes, paths: Sequence[Sequence[XY]]) -> list[list[list[SeenCup]]]:
        reply = services_pb2.ScanReply()
        reply.ParseFromString(data)
        counts = [max(len(line) - 1, 0) for line in paths]
        if len(reply.segments) != sum(counts):
            raise CuppeError(f"{keys.SCANNER_SCAN}: {len(reply.segments)} results for {sum(counts)} segments")
        out, k = [], 0
        for n in counts:
            out.append([seen_from_reply(s) for s in reply.segments[k : k + n]])
            k += n
        return out


@dataclass
class Publishers:
    """The stepper's publishers, one per key."""

    bus: Bus
    robot: str
    pubs: dict[str, Publisher] = field(default_factory=dict)

    def publisher(self, topic: str, full_name: str, *, cache: int = 0) -> Publisher:
        """The publisher on ``cuppe/<robot>/<topic>`` (a ``topic`` with a slash: on
        ``cuppe/_/<topic>``, :func:`cuppe_runtime.keys.mission_key`), declared on first use."""
        pub = self.pubs.get(topic)
        if pub is None:
            key = keys.mission_key(self.robot, topic)
            # The map's keys (cuppe/_/map/cups: every cup still on the floor) answer a plain get too.
            pub = self.pubs[topic] = self.bus.publisher(
                key, full_name, cache=cache, answer_get=topic.startswith("map/")
            )
        return pub


def _wait_for_reply(bus: Bus, key: str, config: StepperConfig, stop: threading.Event, deadline: float) -> bytes | None:
    """The planner's reply on ``key``, asked again until ``deadline``; None when stopped first."""
    while True:
        try:
            return bus.query(key, b"", timeout_s=config.query_timeout_s, retries=1)
        except CuppeError:
            if stop.is_set():
                return None
            if time.monotonic() > deadline:
                raise CuppeError(f"{key}: no planner answered within {config.plan_wait_s:g} s") from None
            stop.wait(0.05)


def load_map_files(m: services_pb2.MapFiles) -> GridMap:
    """The map a ``cuppe.v1.MapFiles`` message carries (the planner's, for a stepper without
    ``--map``), loaded from a temporary folder that is gone when this returns."""
    names = [f.name for f in m.files]
    for name in [*names, m.map]:
        if not name or name != os.path.basename(name) or name in (".", ".."):
            raise CuppeError(f"{keys.PLANNER_MAP}: {name!r} is not a plain file name")
    if m.map not in names:
        raise CuppeError(f"{keys.PLANNER_MAP}: the map {m.map!r} is not among its files ({', '.join(names) or 'none'})")
    with tempfile.TemporaryDirectory(prefix="cuppe-map-") as tmp:
        for f in m.files:
            with open(os.path.join(tmp, f.name), "wb") as fh:
                fh.write(f.data)
        return load_map(os.path.join(tmp, m.map))


def stepper_main(
    config: StepperConfig,
    bus: Bus,
    stop: threading.Event,
    *,
    on_event: Callable[[object], None] | None = None,
    ready: Callable[[Ready], None] | None = None,
) -> int:
    """Run one mission; 0 when it completed, 1 when it was stopped. ``ready`` is called once the
    plan is in and the mission begins; ``on_event`` with every event of the mission once it is
    published (the last one of a completed mission is its :class:`~planners.mission.Summary`)."""
    bus.token(keys.alive_key("stepper", _worker_id()))
    expect = config.expect
    deadline = time.monotonic() + config.plan_wait_s
    # The planner's map and options come first: it answers them before it plans, so a plan that
    # is not the one asked for is refused at once, and the coverage judge's configuration space
    # is built while the planner plans (OpenCV and shapely release the GIL for most of it).
    files_bytes = _wait_for_reply(bus, keys.PLANNER_MAP, config, stop, deadline)
    if files_bytes is None:
        return 1
    mf = services_pb2.MapFiles()
    mf.ParseFromString(files_bytes)
    planned = planned_from_map_files(mf)
    ours = map_sha256_of(expect.map_path) if expect.map_path is not None else None
    check_plan(expect, planned, map_sha256_expected=ours)
    options = planned.options
    judged: dict[str, object] = {}

    def build_judge() -> None:
        try:
            grid = load_map(expect.map_path) if expect.map_path is not None else load_map_files(mf)
            judged["judge"] = CoverageJudge(
                build_cspace(grid, robot_radius_m=options.robot_radius_m, start_m=options.start_m)
            )
        except BaseException as exc:  # re-raised in the stepper's thread below
            judged["error"] = exc

    judge_thread = threading.Thread(target=build_judge, name="coverage-judge", daemon=True)
    judge_thread.start()
    plan_bytes = _wait_for_reply(bus, keys.PLANNER_PLAN, config, stop, deadline)
    if plan_bytes is None:
        return 1
    pm = services_pb2.Plan()
    pm.ParseFromString(plan_bytes)
    of_plan = planned_from_plan(pm)
    check_plan(expect, of_plan, map_sha256_expected=ours)  # the start point, known only now
    if (of_plan.map_sha256, of_plan.options) != (planned.map_sha256, planned.options):
        raise CuppeError(
            f"{keys.PLANNER_PLAN} answered for {of_plan.map_name} "
            f"({of_plan.map_sha256[:12] or 'no hash'}), {keys.PLANNER_MAP} for {planned.map_name} "
            f"({planned.map_sha256[:12]}): is more than one planner on the bus?"
        )
    mission = mission_plan_from_msg(pm)
    judge_thread.join()
    error = judged.get("error")
    if isinstance(error, BaseException):
        raise error
    judge = judged["judge"]
    assert isinstance(judge, CoverageJudge)
    routes = RemoteRoutes(bus, config.query_timeout_s, config.query_retries)
    sensor = RemoteSensor(bus, config.query_timeout_s, config.query_retries)
    recorded = bool(bus.alive(RECORDERS, timeout_s=0.5))  # then the end waits for a recorder, if it died
    if ready:
        r = config.robot
        ready(
            Ready(
                "stepper",
                f"robot {r}, publishing {keys.robot_key(r, 'pose')}, /tf, /scene, /state, /cups, /log, /summary",
                planned.map_name,
                f"{len(pm.cells)} cells, task {options.task}, tray {config.mission.tray}",
            )
        )
    out = Publishers(bus, config.robot)
    start_ns = config.start_ns if config.start_ns is not None else time.time_ns()
    wall0 = time.monotonic()
    # The summary names what ran: the planner's map and task.
    stream = MissionMessages(
        mission,
        robot=config.robot,
        tray=config.mission.tray,
        radius_m=options.robot_radius_m,
        map_name=planned.map_name,
        task=options.task,
        start_ns=start_ns,
        every_pose_tf=config.realtime > 0,
    )  # someone watches: no transform held back

    pubs = out.pubs
    # The samples go out from a thread of their own, in order (BackgroundPuts: the loop below
    # does not wait for zenoh, and the samples leave in bursts that batch well); all of them
    # before the stepper returns.
    with BackgroundPuts(name="stepper-puts") as sender:

        def put(msgs: list[tuple[str, Any, int, int]]) -> None:
            for topic, msg, t_ns, cache in msgs:
                pub = pubs.get(topic) or out.publisher(
                    topic, msg.DESCRIPTOR.full_name, cache=max(cache, HANDOVER_CACHE)
                )
                sender.put(pub, msg.SerializeToString(), t_ns)

        put(stream.start())
        bus.stopping = stop  # a query waiting for a worker to come back gives up when the stepper is stopped
        t_s, stopped = 0.0, False
        try:
            for ev in run_mission(mission, routes, sensor, config.mission, coverage=judge):
                t_s = getattr(ev, "t_s", t_s)
                if stop.is_set():
                    stopped = True
                    break
                if config.realtime > 0:
                    delay = wall0 + t_s / config.realtime - time.monotonic()
                    if delay > 0:
                        stop.wait(delay)
                if recorded and isinstance(ev, Summary) and not hand_over(bus, stop, config.handover_wait_s):
                    # Asked before the summary goes out: a recorder with --until-summary leaves once it
                    # has it, and that must not look like a dead one.
                    print(
                        f"cuppe stepper: no recorder came back within {config.handover_wait_s:g} s; "
                        "the log misses the end of the mission",
                        file=sys.stderr,
                        flush=True,
                    )
                put(stream.of(ev))
                if on_event is not None:
                    on_event(ev)
        except NoReply:
            if not stop.is_set():
                raise
            stopped = True
        if stopped:
            put(stream.stopped(t_s))
            return 1
        return 0
