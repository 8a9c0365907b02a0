"""Conversions between the pure mission's values and the protobuf messages on the bus."""

from __future__ import annotations

import math
from collections.abc import Sequence

from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from google.protobuf.timestamp_pb2 import Timestamp

from planners.mission import CupEvent, MissionPlan, Pose, SeenCup, StateChange, Summary
from planners.pipeline import Plan
from planners.roadmap import Route
from schemas.cuppe.v1 import geometry_pb2, mission_pb2, services_pb2

__all__ = [
    "stamp",
    "pose_msg",
    "cup_msg",
    "state_msg",
    "summary_msg",
    "log_msg",
    "plan_msg",
    "mission_plan_from_msg",
    "route_msg",
    "route_from_msg",
    "scan_reply",
    "seen_from_reply",
    "BEHAVIOUR_ENUM",
    "CUP_KIND_ENUM",
]

BEHAVIOUR_ENUM = {
    "select_destination": mission_pb2.MissionState.SELECT_DESTINATION,
    "go_to_destination": mission_pb2.MissionState.GO_TO_DESTINATION,
    "cover_cell": mission_pb2.MissionState.COVER_CELL,
    "unload": mission_pb2.MissionState.UNLOAD,
    "done": mission_pb2.MissionState.DONE,
}
CUP_KIND_ENUM = {
    "detected": mission_pb2.CupEvent.DETECTED,
    "collected": mission_pb2.CupEvent.COLLECTED,
    "unloaded": mission_pb2.CupEvent.UNLOADED,
    "unreachable": mission_pb2.CupEvent.UNREACHABLE,
}


def stamp(t_ns: int) -> Timestamp:
    ts = Timestamp()
    ts.seconds, ts.nanos = divmod(int(t_ns), 1_000_000_000)
    return ts


def _pt(p: Sequence[float]) -> geometry_pb2.Point2:
    return geometry_pb2.Point2(x=float(p[0]), y=float(p[1]))


def _xy(p: geometry_pb2.Point2) -> tuple[float, float]:
    return (p.x, p.y)


def pose_msg(e: Pose, t_ns: int) -> PoseInFrame:
    # The hottest message (every 0.5 m): fields set in place, no intermediate messages.
    m = PoseInFrame(frame_id="map")
    ts = m.timestamp
    ts.seconds, ts.nanos = divmod(int(t_ns), 1_000_000_000)
    pose = m.pose
    pos, q = pose.position, pose.orientation
    pos.x, pos.y, pos.z = e.x, e.y, 0.0
    half = e.yaw / 2
    q.z, q.w = math.sin(half), math.cos(half)
    return m


def cup_msg(e: CupEvent, t_ns: int, robot: str) -> mission_pb2.CupEvent:
    m = mission_pb2.CupEvent(robot=robot, kind=CUP_KIND_ENUM[e.kind], cup_id=e.cup, tray=e.tray)
    m.timestamp.CopyFrom(stamp(t_ns))
    m.position.CopyFrom(_pt((e.x, e.y)))
    return m


def state_msg(e: StateChange, t_ns: int, robot: str, tray_capacity: int) -> mission_pb2.MissionState:
    d = e.distance_m
    m = mission_pb2.MissionState(
        robot=robot,
        behaviour=BEHAVIOUR_ENUM[e.behaviour],
        cell=e.cell,
        cells_done=e.cells_done,
        cells_total=e.cells_total,
        tray=e.tray,
        tray_capacity=tray_capacity,
        cups_collected=e.cups_collected,
        cups_unloaded=e.cups_unloaded,
        distance_m=sum(d.values()),
        coverage_distance_m=d.get("coverage", 0.0),
        transit_distance_m=d.get("transit", 0.0),
        detour_distance_m=d.get("detour", 0.0),
        unload_distance_m=d.get("unload", 0.0),
        sim_time_s=e.t_s,
    )
    m.timestamp.CopyFrom(stamp(t_ns))
    return m


def summary_msg(s: Summary, t_ns: int, robot: str, map_name: str, task: str) -> mission_pb2.MissionSummary:
    m = mission_pb2.MissionSummary(
        robot=robot,
        map=map_name,
        task=task,
        distance_m=s.distance_m,
        coverage_distance_m=s.coverage_distance_m,
        transit_distance_m=s.transit_distance_m,
        detour_distance_m=s.detour_distance_m,
        unload_distance_m=s.unload_distance_m,
        cups_total=s.cups_total,
        cups_reachable=s.cups_reachable,
        cups_unreachable=s.cups_unreachable,
        cups_collected=s.cups_collected,
        cups_unloaded=s.cups_unloaded,
        unload_trips=s.unload_trips,
        sim_duration_s=s.sim_duration_s,
        coverage_ratio=s.coverage_ratio,
        cells_covered=s.cells_covered,
        cells_total=s.cells_total,
    )
    m.timestamp.CopyFrom(stamp(t_ns))
    return m


def log_msg(text: str, t_ns: int, *, name: str = "stepper", level: Log.Level.ValueType = Log.INFO) -> Log:
    m = Log(level=level, message=text, name=name)
    m.timestamp.CopyFrom(stamp(t_ns))
    return m


def plan_msg(plan: Plan, mission: MissionPlan, map_path: str) -> services_pb2.Plan:
    m = services_pb2.Plan(
        map=plan.grid.source,
        robot_radius_m=plan.options.robot_radius_m,
        spacing_m=plan.options.spacing,
        task=plan.options.task,
        transit_m=plan.transit_m,
        transit_dfs_m=plan.transit_dfs_known or 0.0,
        map_path=map_path,
    )
    for c in plan.decomposition.cells:
        m.cells.add(id=c.id, polygon=[_pt(p) for p in c.polygon])
    for e in plan.decomposition.edges:
        m.edges.add(soft=e.kind.value == "soft", a=_pt(e.a), b=_pt(e.b), cells=list(e.cells))
    for cell, points in mission.order:
        m.visit_order.append(cell)
        m.coverage.add(cell=cell, points=[_pt(p) for p in points])
    m.stations.extend(_pt(p) for p in mission.stations)
    m.start.CopyFrom(_pt(mission.start))
    m.cups.extend(_pt(p) for p in mission.cups)
    m.cups_reachable.extend(mission.cups_reachable)
    m.cup_approach.extend(_pt(p if p is not None else (math.nan, math.nan)) for p in mission.cup_approach)
    m.cup_cell.extend(mission.cup_cell)
    for points in mission.transits:
        m.transits.add(points=[_pt(p) for p in points])
    return m


def mission_plan_from_msg(m: services_pb2.Plan) -> MissionPlan:
    return MissionPlan(
        order=tuple((c.cell, tuple(_xy(p) for p in c.points)) for c in m.coverage),
        stations=tuple(_xy(p) for p in m.stations),
        start=_xy(m.start),
        cups=tuple(_xy(p) for p in m.cups),
        cups_reachable=tuple(m.cups_reachable),
        cup_approach=tuple(None if math.isnan(p.x) else _xy(p) for p in m.cup_approach),
        cup_cell=tuple(m.cup_cell),
        transits=tuple(tuple(_xy(p) for p in t.points) for t in m.transits),
    )


def route_msg(r: Route) -> services_pb2.Route:
    return services_pb2.Route(ok=True, points=[_pt(p) for p in r.points], length_m=r.length_m, cells=list(r.cells))


def route_from_msg(m: services_pb2.Route) -> Route:
    return Route(tuple(_xy(p) for p in m.points), m.length_m, tuple(m.cells))


def scan_reply(cups: Sequence[SeenCup]) -> services_pb2.ScanReply:
    m = services_pb2.ScanReply()
    for c in cups:
        m.cups.add(id=c.id, position=_pt(c.position), distance_m=c.distance_m, along=c.along, visible=c.visible)
    return m


def seen_from_reply(m: services_pb2.ScanReply | services_pb2.SegmentCups) -> list[SeenCup]:
    return [SeenCup(c.id, _xy(c.position), c.distance_m, c.along, c.visible) for c in m.cups]
