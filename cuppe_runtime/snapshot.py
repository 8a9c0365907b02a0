"""A top-down picture of a recorded mission at one moment, drawn from the log alone.

It reads what Foxglove's 3D panel reads (:mod:`cuppe_runtime.scenes`): the grid, the map scene,
the cups scene, the robot's scenes, and places the robot's frame at its latest pose (where
Foxglove's interpolation of the transforms puts it), applies them in log-time order up to the
moment asked for (entity ids replace, deletions delete, as Foxglove does when a log plays from its
start), and draws the result with OpenCV, with the mission state in a band below. Used for the
README's picture and by ``cuppe snapshot``; a check, too, that the scene messages say what the map
says (the picture comes out wrong when a frame, an orientation or a row order is).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from cuppe_runtime import keys
from cuppe_runtime.logs import LogError, messages, mission_start

__all__ = ["Snapshot", "read_snapshot", "draw_snapshot"]

_SHIFT = 3


@dataclass
class Snapshot:
    """The state of the scene topics at ``t_ns``."""

    t_ns: int
    start_ns: int
    """The mission's start (:func:`cuppe_runtime.logs.mission_start`): the times shown count from it."""
    grid: Any = None
    entities: dict[tuple[str, str], Any] = field(default_factory=dict)
    """(key, entity id) -> the latest ``foxglove.SceneEntity``."""
    base: tuple[float, float, float] | None = None
    """The robot frame's x, y, yaw: the latest pose (where Foxglove's interpolated transform puts it)."""
    state: Any = None
    """The latest ``cuppe.v1.MissionState``."""


def read_snapshot(path: str, at_s: float | None = None, robot: str = "r1") -> Snapshot:
    """Apply the log's scene messages up to ``at_s`` seconds after the mission's start (None: the
    end): the log time of the robot's first pose, or the log's first message without one."""
    wanted = [
        keys.MAP_GRID,
        keys.MAP_SCENE,
        keys.MAP_CUPS,
        *(keys.robot_key(robot, t) for t in ("scene", "pose", "state")),
    ]
    start = mission_start(path, robot)
    snap: Snapshot | None = None
    until = None if at_s is None or start is None else start + int(round(at_s * 1e9))  # whole ns: a float loses them
    for key, t, m in messages(path, wanted):
        if snap is None:
            snap = Snapshot(t_ns=t, start_ns=t if start is None else start)
        if until is not None and t > until:
            break
        snap.t_ns = t
        kind = key.rsplit("/", 1)[1]
        if kind == "grid":
            snap.grid = m
        elif kind in ("scene", "cups"):
            for d in m.deletions:
                if d.type == d.ALL:
                    for k in [k for k in snap.entities if k[0] == key]:
                        del snap.entities[k]
                else:
                    snap.entities.pop((key, d.id), None)
            for e in m.entities:
                snap.entities[(key, e.id)] = e
        elif kind == "pose":
            q = m.pose.orientation
            snap.base = (m.pose.position.x, m.pose.position.y, 2.0 * math.atan2(q.z, q.w))
        else:
            snap.state = m
    if snap is None or snap.grid is None:
        raise LogError(f"{path}: no {keys.MAP_GRID} in the log: nothing to draw the scene on")
    return snap


def _bgr(c: Any) -> tuple[int, int, int]:
    return (int(255 * c.b), int(255 * c.g), int(255 * c.r))


def draw_snapshot(snap: Snapshot, *, scale: int | None = None) -> npt.NDArray[np.uint8]:
    """A BGR image of the snapshot: the grid, then the entities from the bottom up."""
    g = snap.grid
    w: int = g.column_count
    cs: float = g.cell_size.x
    h = len(g.data) // g.row_stride
    occ = np.frombuffer(g.data, np.uint8).reshape(h, g.row_stride)[::-1, :w]
    s = scale or (2 if w <= 2000 else 1)
    img = np.empty((h, w, 3), np.uint8)
    img[:] = (255, 255, 255)
    img[occ >= 100] = (70, 70, 70)
    img[(occ >= 25) & (occ < 100)] = (210, 170, 200)
    img = cv2.resize(img, (w * s, h * s), interpolation=cv2.INTER_NEAREST)
    ox: float = g.pose.position.x
    oy: float = g.pose.position.y
    robot = snap.base or (0.0, 0.0, 0.0)

    def px(points: Any, frame: str) -> npt.NDArray[np.int32]:
        p = np.array([(q.x, q.y) for q in points], dtype=np.float64).reshape(-1, 2)
        if frame != "map":
            c, si = math.cos(robot[2]), math.sin(robot[2])
            p = np.stack([robot[0] + c * p[:, 0] - si * p[:, 1], robot[1] + si * p[:, 0] + c * p[:, 1]], axis=1)
        col = (p[:, 0] - ox) / cs * s
        row = (h - (p[:, 1] - oy) / cs) * s
        return np.round(np.stack([col, row], axis=1) * (1 << _SHIFT)).astype(np.int32)

    def metres(m: float) -> int:
        return max(1, int(round(m / cs * s)))

    ents = sorted(
        snap.entities.values(),
        key=lambda e: min([p.pose.position.z for p in (*e.triangles, *e.lines, *e.spheres, *e.cylinders)] or [0.0]),
    )
    overlay = img.copy()
    for e in ents:  # fills, blended
        for tri in e.triangles:
            pts = px(tri.points, e.frame_id).reshape(-1, 3, 2)
            cols = list(tri.colors) or [tri.color] * len(pts) * 3
            for k, t3 in enumerate(pts):
                cv2.fillPoly(overlay, [t3], _bgr(cols[3 * k]), cv2.LINE_AA, _SHIFT)
    img = cv2.addWeighted(overlay, 0.5, img, 0.5, 0)
    img[np.repeat(np.repeat(occ >= 100, s, 0), s, 1)] = (70, 70, 70)
    for e in ents:
        for sp in e.spheres:
            c = px([sp.pose.position], e.frame_id)[0]
            cv2.circle(
                img, tuple(c), max(2 * s, metres(sp.size.x / 2)) << _SHIFT, _bgr(sp.color), -1, cv2.LINE_AA, _SHIFT
            )
        for cy in e.cylinders:
            c = px([cy.pose.position], e.frame_id)[0]
            r = metres(cy.size.x / 2)
            cv2.circle(img, tuple(c), r << _SHIFT, _bgr(cy.color), -1, cv2.LINE_AA, _SHIFT)
            cv2.circle(img, tuple(c), r << _SHIFT, (20, 20, 20), 1, cv2.LINE_AA, _SHIFT)
        for ln in e.lines:  # after the solids of the entity: the body's heading line shows on top of it
            pts = px(ln.points, e.frame_id)
            thick = max(1, int(round(ln.thickness))) if ln.scale_invariant else metres(ln.thickness)
            colour = _bgr(ln.color)
            if ln.color.a < 0.99 and not ln.scale_invariant:  # a swath: a translucent band
                band = img.copy()
                cv2.polylines(band, [pts], False, colour, thick, cv2.LINE_AA, _SHIFT)
                img = cv2.addWeighted(band, ln.color.a * 2, img, 1 - ln.color.a * 2, 0)
            elif ln.type == ln.LINE_LIST:
                for a, b in pts.reshape(-1, 2, 2):
                    cv2.line(img, tuple(a), tuple(b), colour, thick, cv2.LINE_AA, _SHIFT)
            else:
                cv2.polylines(img, [pts], ln.type == ln.LINE_LOOP, colour, thick, cv2.LINE_AA, _SHIFT)
    return np.concatenate([img, _band(snap, img.shape[1], s)], axis=0)


def _band(snap: Snapshot, width: int, s: int) -> npt.NDArray[np.uint8]:
    from schemas.cuppe.v1 import mission_pb2

    lh = 20 * max(1, s)
    band = np.full((lh * 2 + 10, width, 3), 255, np.uint8)
    t = (snap.t_ns - snap.start_ns) / 1e9
    st = snap.state
    if st is not None:
        behaviour = mission_pb2.MissionState.Behaviour.Name(st.behaviour).lower()
        text = (
            f"t = {t / 3600:.2f} h   {behaviour} cell {st.cell}   cells {st.cells_done}/{st.cells_total}   "
            f"tray {st.tray}/{st.tray_capacity}   cups collected {st.cups_collected}   "
            f"distance {st.distance_m:.0f} m"
        )
    else:
        text = f"t = {t:.1f} s"
    cv2.putText(band, text, (10, lh), cv2.FONT_HERSHEY_SIMPLEX, 0.5 * s, (0, 0, 0), 1, cv2.LINE_AA)
    legend = (
        "cells: filled | soft edges: orange | road map: light blue | "
        "route: purple to a cell, pink in it, red to a station | swath: blue | cups: green (red: unreachable) | "
        "stations: blue | robot: yellow"
    )
    cv2.putText(band, legend, (10, 2 * lh), cv2.FONT_HERSHEY_SIMPLEX, 0.4 * s, (60, 60, 60), 1, cv2.LINE_AA)
    return band
