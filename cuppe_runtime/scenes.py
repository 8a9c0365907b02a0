"""What Foxglove's 3D panel shows: the map as a ``foxglove.Grid``, the plan and the cups as
``foxglove.SceneUpdate``, the robot as a body in its own frame moved by ``foxglove.FrameTransforms``.

Foxglove keeps the entities of a topic until they are deleted, but after a seek it shows only the
latest message of each topic. So every topic's latest message is the whole of what it shows:

========================  ==============================================================  ===========
key                       content                                                         published
========================  ==============================================================  ===========
``cuppe/_/map/grid``      occupancy: 0 floor, 50 elevator, 100 wall (field ``occupancy``)  once
``cuppe/_/map/scene``     cells (filled), soft edges, road map, stations                  once
``cuppe/_/map/cups``      every cup still on the floor (``cup/<id>``); a pickup deletes   at start and
                          that entity and sends the remaining ones again                  each pickup
``cuppe/<robot>/scene``   the body (frame ``<robot>/base_link``), the current route, the  each change of
                          swath of the cell being covered (``swath/<cell>``, later        behaviour
                          pieces of it ``swath/<cell>/<piece>``)
``cuppe/<robot>/tf``      map -> ``<robot>/base_link``                                    where the motion
                                                                                          changes (or each
                                                                                          pose, live)
========================  ==============================================================  ===========

The cups are a topic of their own, not part of ``cuppe/_/map/scene``: a pickup would otherwise
have to send the whole map again to stay visible after a seek. The swath of the cells covered
before the current one accumulates while the log plays from its start; after a seek only the
current cell's swath is drawn until playback passes the next ones. The keys are
:mod:`cuppe_runtime.keys`'.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Grid_pb2 import Grid
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.message import Message

from cuppe_runtime import keys
from cuppe_runtime.messages import cup_msg, log_msg, pose_msg, stamp, state_msg, summary_msg
from planners.cells import EdgeKind
from planners.maps import GridMap
from planners.mission import CupEvent, Event, MissionPlan, Pose, StateChange, Summary
from planners.pipeline import Plan

if TYPE_CHECKING:
    from foxglove_schemas_protobuf.Pose_pb2 import Pose as PoseMsg


class _Placed(Protocol):
    """A scene primitive: anything with a ``pose`` (cube, cylinder, line, sphere, text...)."""

    @property
    def pose(self) -> PoseMsg: ...


__all__ = [
    "grid_msg",
    "map_scene_msg",
    "cups_scene_msg",
    "robot_scene_msg",
    "tf_msg",
    "OCCUPANCY",
    "base_frame",
    "MissionMessages",
]

XY = tuple[float, float]

OCCUPANCY = {"floor": 0, "elevator": 50, "wall": 100}
"""The values of the grid's ``occupancy`` field."""

_SOFT = (1.0, 0.55, 0.0, 1.0)
_ROAD = (0.55, 0.68, 0.85, 1.0)
_STATION = (0.0, 0.35, 0.8, 1.0)
_CUP = (0.16, 0.67, 0.16, 1.0)
_CUP_UNREACHABLE = (0.86, 0.12, 0.12, 1.0)
_BODY = (0.95, 0.75, 0.1, 1.0)
_SWATH = (0.2, 0.5, 1.0, 0.25)
_ROUTE = {
    "go_to_destination": (0.55, 0.0, 0.85, 1.0),
    "cover_cell": (0.85, 0.0, 0.45, 1.0),
    "unload": (0.9, 0.1, 0.1, 1.0),
}


def base_frame(robot: str) -> str:
    return f"{robot}/base_link"


def _color(c: Sequence[float]) -> Color:
    return Color(r=c[0], g=c[1], b=c[2], a=c[3])


def _p(x: float, y: float, z: float = 0.0) -> Point3:
    return Point3(x=float(x), y=float(y), z=float(z))


def _entity(eid: str, t_ns: int, frame: str = "map", **meta: str) -> SceneEntity:
    e = SceneEntity(id=eid, frame_id=frame)
    e.timestamp.CopyFrom(stamp(t_ns))
    for k, v in meta.items():
        e.metadata.add(key=k, value=v)
    return e


def _pose_at(prim: _Placed, x: float, y: float, z: float) -> None:
    pose = prim.pose
    pose.position.x, pose.position.y, pose.position.z = float(x), float(y), float(z)
    pose.orientation.w = 1.0


def grid_msg(grid: GridMap, t_ns: int) -> Grid:
    """The map as an occupancy grid in frame ``map``: one byte per pixel, rows bottom up."""
    occ = np.full((grid.height_px, grid.width_px), OCCUPANCY["wall"], np.uint8)
    occ[grid.free] = OCCUPANCY["floor"]
    if grid.image is not None:
        occ[(grid.image >= 128) & (grid.image <= 132) & ~grid.free] = OCCUPANCY["elevator"]
    m = Grid(frame_id="map", column_count=grid.width_px, row_stride=grid.width_px, cell_stride=1)
    m.timestamp.CopyFrom(stamp(t_ns))
    m.pose.position.x, m.pose.position.y = grid.origin_m
    m.pose.orientation.w = 1.0
    m.cell_size.x = m.cell_size.y = grid.resolution_m_per_px
    m.fields.add(name="occupancy", offset=0, type=PackedElementField.UINT8)
    m.data = np.ascontiguousarray(occ[::-1]).tobytes()  # image rows go down, grid rows go up
    return m


def _palette(n: int) -> list[tuple[float, float, float, float]]:
    hue = np.arange(n) * 0.618034 % 1.0
    out = []
    for h in hue:  # soft pastel colours, as in the plan's PNG
        r, g, b = (0.5 + 0.5 * np.cos(2 * np.pi * (h + k / 3)) for k in (0, 1, 2))
        out.append((0.65 + 0.35 * float(r), 0.65 + 0.35 * float(g), 0.65 + 0.35 * float(b), 0.45))
    return out


def map_scene_msg(plan: Plan, t_ns: int) -> SceneUpdate:
    """Cells (filled, one colour each), soft edges, the road map and the stations."""
    dec = plan.decomposition
    up = SceneUpdate()
    cells = _entity("cells", t_ns, cells=str(len(dec.cells)))
    tri = cells.triangles.add()
    _pose_at(tri, 0, 0, 0.01)
    for c, col in zip(dec.cells, _palette(len(dec.cells)), strict=True):
        poly = np.asarray(c.polygon, dtype=np.float64)
        if len(poly) > 1 and np.allclose(poly[0], poly[-1]):
            poly = poly[:-1]
        colour = _color(col)
        for i in range(1, len(poly) - 1):  # convex: a fan from the first vertex
            for v in (poly[0], poly[i], poly[i + 1]):
                tri.points.append(_p(v[0], v[1]))
                tri.colors.append(colour)
    up.entities.append(cells)
    soft = _entity("soft_edges", t_ns, soft_edges=str(len(dec.soft_edges)))
    line = soft.lines.add(type=LinePrimitive.LINE_LIST, thickness=0.12, scale_invariant=False)
    _pose_at(line, 0, 0, 0.02)
    line.color.CopyFrom(_color(_SOFT))
    for soft_edge in dec.soft_edges:
        line.points.extend([_p(*soft_edge.a), _p(*soft_edge.b)])
    up.entities.append(soft)
    road = _entity("road_map", t_ns)
    line = road.lines.add(type=LinePrimitive.LINE_LIST, thickness=1.0, scale_invariant=True)
    _pose_at(line, 0, 0, 0.03)
    line.color.CopyFrom(_color(_ROAD))
    for c in dec.cells:
        for e in c.edges:
            edge = dec.edges[e]
            if edge.kind is EdgeKind.SOFT:
                line.points.extend([_p(*c.centroid), _p(*edge.midpoint)])
    up.entities.append(road)
    for i, (x, y) in enumerate(plan.grid.stations_m):
        st = _entity(f"station/{i}", t_ns, kind="unload station")
        cyl = st.cylinders.add()
        _pose_at(cyl, x, y, 0.1)  # lower than the robot's body, which parks on it
        cyl.size.x = cyl.size.y = 1.0
        cyl.size.z = 0.2
        cyl.bottom_scale = cyl.top_scale = 1.0
        cyl.color.CopyFrom(_color(_STATION))
        up.entities.append(st)
    return up


def cups_scene_msg(
    cups: Sequence[XY], reachable: Sequence[bool], on_floor: Sequence[int], t_ns: int, picked: int | None = None
) -> SceneUpdate:
    """Every cup still on the floor as entity ``cup/<id>``; ``picked``: the cup just picked up,
    whose entity is deleted."""
    up = SceneUpdate()
    if picked is not None:
        d = up.deletions.add(type=SceneEntityDeletion.MATCHING_ID, id=f"cup/{picked}")
        d.timestamp.CopyFrom(stamp(t_ns))
    for c in on_floor:
        x, y = cups[c]
        e = _entity(f"cup/{c}", t_ns, cup=str(c), reachable="yes" if reachable[c] else "no")
        s = e.spheres.add()
        _pose_at(s, x, y, 0.15)
        s.size.x = s.size.y = s.size.z = 0.3
        s.color.CopyFrom(_color(_CUP if reachable[c] else _CUP_UNREACHABLE))
        up.entities.append(e)
    return up


def robot_scene_msg(
    robot: str, radius_m: float, behaviour: str, path: Sequence[XY], t_ns: int, cell: int = -1, piece: int = 0
) -> SceneUpdate:
    """The body (in the robot's frame), the route of the current behaviour and, while a cell is
    covered, its swath (the coverage path as a band of the robot's width): ``swath/<cell>``, and
    ``swath/<cell>/<piece>`` for the later pieces of a cell covered in several visits, so that
    each piece's band stays beside the others."""
    up = SceneUpdate()
    body = _entity("body", t_ns, frame=base_frame(robot), robot=robot)
    cyl = body.cylinders.add()
    _pose_at(cyl, 0, 0, 0.2)
    cyl.size.x = cyl.size.y = 2 * radius_m
    cyl.size.z = 0.4
    cyl.bottom_scale = cyl.top_scale = 1.0
    cyl.color.CopyFrom(_color(_BODY))
    nose = body.lines.add(type=LinePrimitive.LINE_STRIP, thickness=0.08, scale_invariant=False)
    _pose_at(nose, 0, 0, 0.42)
    nose.points.extend([_p(0, 0), _p(radius_m, 0)])
    nose.color.CopyFrom(_color((0.1, 0.1, 0.1, 1.0)))
    up.entities.append(body)
    route = _entity("route", t_ns, behaviour=behaviour, cell=str(cell))
    if len(path) >= 2:
        line = route.lines.add(type=LinePrimitive.LINE_STRIP, thickness=3.0, scale_invariant=True)
        _pose_at(line, 0, 0, 0.05)
        line.points.extend(_p(x, y) for x, y in path)
        line.color.CopyFrom(_color(_ROUTE.get(behaviour, _ROUTE["go_to_destination"])))
    up.entities.append(route)
    if behaviour == "cover_cell" and len(path) >= 2:
        swath = _entity(f"swath/{cell}" if piece == 0 else f"swath/{cell}/{piece}", t_ns, cell=str(cell))
        band = swath.lines.add(type=LinePrimitive.LINE_STRIP, thickness=2 * radius_m, scale_invariant=False)
        _pose_at(band, 0, 0, 0.04)
        band.points.extend(_p(x, y) for x, y in path)
        band.color.CopyFrom(_color(_SWATH))
        up.entities.append(swath)
    return up


def tf_msg(robot: str, x: float, y: float, qz: float, qw: float, t_ns: int) -> FrameTransforms:
    """map -> ``<robot>/base_link`` at the robot's pose."""
    m = FrameTransforms()
    t = m.transforms.add(parent_frame_id="map", child_frame_id=base_frame(robot))
    t.timestamp.CopyFrom(stamp(t_ns))
    t.translation.x, t.translation.y = float(x), float(y)
    t.rotation.z, t.rotation.w = float(qz), float(qw)
    return m


class MissionMessages:
    """What the stepper publishes for each event of a mission: ``(topic, message, t_ns, cache)``
    tuples, ``topic`` relative to ``cuppe/<robot>/`` (or ``map/...`` for ``cuppe/_/map/...``:
    :func:`cuppe_runtime.keys.mission_key` makes the key).

    Pure: the same events give the same messages, which is what the golden logs check without a
    bus. ``cache`` > 0 marks the topics whose latest sample late joiners need.
    """

    def __init__(
        self,
        plan: MissionPlan,
        *,
        robot: str,
        tray: int,
        radius_m: float,
        map_name: str,
        task: str,
        start_ns: int,
        every_pose_tf: bool = False,
    ) -> None:
        self.plan = plan
        keys.check_robot(robot)
        self.every_pose_tf = every_pose_tf
        self.robot, self.tray, self.radius_m = robot, tray, radius_m
        self.map_name, self.task, self.start_ns = map_name, task, start_ns
        self.on_floor = list(range(len(plan.cups)))
        self._last: tuple[Pose, int, float | None] | None = None
        """The last pose, its log time, the speed of the step that reached it; its transform not sent yet."""
        self._pieces: dict[int, int] = {}
        """Cell -> how many of its pieces have been covered (or begun)."""

    def t_ns(self, t_s: float) -> int:
        return self.start_ns + int(round(t_s * 1e9))

    def _cups(self, t_ns: int, picked: int | None = None) -> tuple[str, Message, int, int]:
        return (
            "map/cups",
            cups_scene_msg(self.plan.cups, self.plan.cups_reachable, self.on_floor, t_ns, picked),
            t_ns,
            1,
        )

    def start(self) -> list[tuple[str, Message, int, int]]:
        t = self.start_ns
        text = f"mission on {self.map_name}: {len({c for c, _ in self.plan.order})} cells, {len(self.plan.cups)} cups"
        return [("log", log_msg(text, t), t, 0), self._cups(t)]

    def stopped(self, t_s: float) -> list[tuple[str, Message, int, int]]:
        t = self.t_ns(t_s)
        return [*self._flush(), ("log", log_msg("stopped before the end", t, level=Log.WARNING), t, 0)]

    def of(self, ev: Event) -> list[tuple[str, Message, int, int]]:
        t = self.t_ns(ev.t_s)
        robot = self.robot
        if isinstance(ev, Pose):
            pm = pose_msg(ev, t)
            return [("pose", pm, t, 0), *self._transform(ev, t)]
        if isinstance(ev, CupEvent):
            out: list[tuple[str, Message, int, int]] = [("cups", cup_msg(ev, t, robot), t, 0)]
            if ev.kind == "collected":
                self.on_floor.remove(ev.cup)
                out.append(self._cups(t, ev.cup))
            elif ev.kind == "unreachable":
                text = f"cup {ev.cup} at ({ev.x:.2f}, {ev.y:.2f}) m cannot be reached: reported, not collected"
                out.append(("log", log_msg(text, t, level=Log.WARNING), t, 0))
            return out
        if isinstance(ev, StateChange):
            out = [("state", state_msg(ev, t, robot, self.tray), t, 0)]
            if ev.behaviour != "select_destination":  # the destination follows at the same time
                piece = 0
                if ev.behaviour == "cover_cell":
                    piece = self._pieces.get(ev.cell, 0)
                    self._pieces[ev.cell] = piece + 1
                out.append(
                    ("scene", robot_scene_msg(robot, self.radius_m, ev.behaviour, ev.path, t, ev.cell, piece), t, 1)
                )
            out.append(("log", log_msg(f"{ev.behaviour} cell {ev.cell}", t), t, 0))
            return out
        if isinstance(ev, Summary):
            return [*self._flush(), ("summary", summary_msg(ev, t, robot, self.map_name, self.task), t, 0)]
        return []

    def _tf(self, x: float, y: float, yaw: float, t: int) -> tuple[str, Message, int, int]:
        return ("tf", tf_msg(self.robot, x, y, math.sin(yaw / 2), math.cos(yaw / 2), t), t, 0)

    def _transform(self, p: Pose, t: int) -> list[tuple[str, Message, int, int]]:
        """The robot frame's transforms. With ``every_pose_tf`` one per pose (a live view cannot
        interpolate towards a transform it has not received yet). Otherwise only where the motion
        changes, which Foxglove's interpolation makes exact in between (position and heading):
        the first pose; where the robot turns, the corner with the old heading and, 1 ns later,
        with the new one; where it waits (unloading), its arrival and its departure; where its
        speed changes, that pose. Each is sent when the next pose shows the change. A transform at
        every pose would almost double the messages of a mission."""
        if self.every_pose_tf:
            return [self._tf(p.x, p.y, p.yaw, t)]
        last, self._last = self._last, (p, t, None)
        if last is None:
            return [self._tf(p.x, p.y, p.yaw, t)]
        lp, lt, lspeed = last
        dist = math.hypot(p.x - lp.x, p.y - lp.y)
        dt = (t - lt) / 1e9
        speed = dist / dt if dt > 0 else math.inf
        turned = p.yaw != lp.yaw
        out = []
        if lspeed is None:  # lp is the first pose, its transform already out
            if turned:
                out.append(self._tf(lp.x, lp.y, p.yaw, lt + 1))
        elif turned or not math.isclose(speed, lspeed, rel_tol=1e-6, abs_tol=1e-9):
            out.append(self._tf(lp.x, lp.y, lp.yaw, lt))
            leave = t - math.ceil(dist / lspeed * 1e9) if 0 < lspeed and speed < lspeed else lt
            if leave > lt:  # it waited at lp: it leaves, with its new heading, when the step begins
                out.append(self._tf(lp.x, lp.y, p.yaw, leave))
                speed = lspeed
            elif turned:
                out.append(self._tf(lp.x, lp.y, p.yaw, lt + 1))
        self._last = (p, t, speed)
        return out

    def _flush(self) -> list[tuple[str, Message, int, int]]:
        """The last pose's transform (the mission ends, or stops, there)."""
        last, self._last = self._last, None
        if last is None or self.every_pose_tf or last[2] is None:  # none pending
            return []
        p, t, _ = last
        return [self._tf(p.x, p.y, p.yaw, t)]
