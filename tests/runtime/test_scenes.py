"""What Foxglove shows of a recorded mission: the grid, the map scene, the cups, the robot."""

from __future__ import annotations

import collections
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

from cuppe_runtime.logs import MissionLog, messages
from cuppe_runtime.scenes import OCCUPANCY
from tests.helpers import CUPPE, Router, SmallMission, alive, logged_so_far, wait_for


@pytest.fixture(scope="module")
def by_key(small_mission: SmallMission) -> dict[str, list[tuple[int, object]]]:
    out: dict[str, list[tuple[int, object]]] = {}
    for k, t, m in messages(str(small_mission.log)):
        out.setdefault(k, []).append((t, m))
    return out


def test_the_grid_is_the_map_bottom_up_at_the_mission_start(small_mission: SmallMission, by_key) -> None:  # type: ignore[no-untyped-def]
    ((t, grid),) = by_key["cuppe/_/map/grid"]
    assert t == by_key["cuppe/r1/pose"][0][0]
    g = MissionLog.read(str(small_mission.log)).map()
    assert g is not None
    assert (
        grid.frame_id == "map"
        and grid.column_count == g.width_px
        and grid.row_stride == g.width_px
        and grid.cell_stride == 1
    )
    assert grid.cell_size.x == grid.cell_size.y == g.resolution_m_per_px
    assert (grid.pose.position.x, grid.pose.position.y, grid.pose.orientation.w) == (g.origin_m[0], g.origin_m[1], 1.0)
    assert [f.name for f in grid.fields] == ["occupancy"]
    occ = np.frombuffer(grid.data, np.uint8).reshape(g.height_px, g.width_px)
    # grid row 0 is the bottom row of the image: the cell at world (x, y) is occ[row, col]
    x, y = g.stations_m[0]
    col, row = int((x - g.origin_m[0]) / g.resolution_m_per_px), int((y - g.origin_m[1]) / g.resolution_m_per_px)
    assert occ[row, col] == OCCUPANCY["floor"]
    assert occ[0, 0] == OCCUPANCY["wall"]  # the generated building has an outer wall
    assert set(np.unique(occ)) <= set(OCCUPANCY.values())
    assert (occ == OCCUPANCY["floor"]).sum() == g.free.sum()


def test_the_map_scene_has_cells_soft_edges_road_map_and_stations(small_mission: SmallMission, by_key) -> None:  # type: ignore[no-untyped-def]
    ((t, scene),) = by_key["cuppe/_/map/scene"]
    assert t == by_key["cuppe/r1/pose"][0][0]
    ids = [e.id for e in scene.entities]
    g = MissionLog.read(str(small_mission.log)).map()
    assert g is not None
    assert ids == ["cells", "soft_edges", "road_map"] + [f"station/{i}" for i in range(len(g.stations_m))]
    cells = scene.entities[0]
    n_cells = int(dict((m.key, m.value) for m in cells.metadata)["cells"])
    assert n_cells > 1 and len(cells.triangles[0].points) % 3 == 0 and len(cells.triangles[0].points) >= 3 * n_cells
    soft = scene.entities[1]
    assert len(soft.lines[0].points) == 2 * int(dict((m.key, m.value) for m in soft.metadata)["soft_edges"]) > 0
    for e in scene.entities:
        assert e.frame_id == "map"


def test_a_collected_cup_leaves_the_scene_when_it_is_picked_up(by_key) -> None:  # type: ignore[no-untyped-def]
    cups_scene = by_key["cuppe/_/map/cups"]
    events = [(t, m) for t, m in by_key["cuppe/r1/cups"]]
    collected = [(t, m.cup_id) for t, m in events if m.kind == m.COLLECTED]
    unreachable = {m.cup_id for _, m in events if m.kind == m.UNREACHABLE}
    assert len(collected) > 0 and len(cups_scene) == 1 + len(collected)
    first_t, first = cups_scene[0]
    everything = {e.id for e in first.entities}
    assert first_t == by_key["cuppe/r1/pose"][0][0] and not first.deletions
    assert everything == {f"cup/{c}" for c in set(c for _, c in collected) | unreachable}
    on_floor = set(everything)
    for (t, cup), (ts, msg) in zip(collected, cups_scene[1:], strict=False):
        assert ts == t
        assert [(d.type, d.id) for d in msg.deletions] == [(0, f"cup/{cup}")]  # MATCHING_ID
        on_floor.discard(f"cup/{cup}")
        assert {e.id for e in msg.entities} == on_floor
    assert on_floor == {f"cup/{c}" for c in unreachable}


def _interpolated(tfs, t_p):  # type: ignore[no-untyped-def]
    """Where linear interpolation of the transforms (as Foxglove does) puts the robot at times ``t_p``."""
    t_tf = np.array([t for t, _ in tfs])
    xy_tf = np.array([(m.transforms[0].translation.x, m.transforms[0].translation.y) for _, m in tfs])
    i = np.clip(np.searchsorted(t_tf, t_p, side="right") - 1, 0, len(t_tf) - 2)
    f = np.where(t_tf[i + 1] > t_tf[i], (t_p - t_tf[i]) / np.maximum(t_tf[i + 1] - t_tf[i], 1), 0.0)[:, None]
    return xy_tf[i] + np.clip(f, 0.0, 1.0) * (xy_tf[i + 1] - xy_tf[i])


def _assert_transforms_interpolate_to_the_poses(poses, tfs) -> None:  # type: ignore[no-untyped-def]
    # Transforms only where the motion changes; Foxglove interpolates between them, and that puts
    # the robot at every recorded pose.
    assert 2 <= len(tfs) < len(poses) // 2
    t_tf = np.array([t for t, _ in tfs])
    assert (np.diff(t_tf) >= 0).all() and t_tf[0] == poses[0][0] and t_tf[-1] == poses[-1][0]
    t_p = np.array([t for t, _ in poses])
    xy_p = np.array([(m.pose.position.x, m.pose.position.y) for _, m in poses])
    assert np.abs(_interpolated(tfs, t_p) - xy_p).max() < 1e-6
    # The heading too: at a pose, the transform at its time has the pose's heading; between two
    # transforms, both have it (so interpolating them turns nothing on a straight stretch).
    yaw_tf = np.array([2 * np.arctan2(m.transforms[0].rotation.z, m.transforms[0].rotation.w) for _, m in tfs])
    yaw_p = np.array([2 * np.arctan2(m.pose.orientation.z, m.pose.orientation.w) for _, m in poses])

    def same(a, b):  # type: ignore[no-untyped-def]
        return np.abs(np.angle(np.exp(1j * (a - b)))) < 1e-9

    lo = np.searchsorted(t_tf, t_p, side="right") - 1  # the last transform at or before each pose
    exact = t_tf[lo] == t_p
    first_at = np.searchsorted(t_tf, t_p, side="left")  # at a pose's own time, the first transform is its heading
    assert same(yaw_tf[first_at[exact]], yaw_p[exact]).all()
    between = ~exact & (lo + 1 < len(t_tf))
    assert same(yaw_tf[lo[between]], yaw_p[between]).all() and same(yaw_tf[lo[between] + 1], yaw_p[between]).all()


def test_transforms_interpolate_to_the_poses_across_waits_at_stations() -> None:
    golden = Path(__file__).parents[1] / "data" / "golden" / "cups-unload30.mcap"
    assert MissionLog.read(str(golden)).options("mission_options")["unload_s"] == 30
    poses = [(t, m) for _, t, m in messages(str(golden), "cuppe/r1/pose")]
    tfs = [(t, m) for _, t, m in messages(str(golden), "cuppe/r1/tf")]
    _assert_transforms_interpolate_to_the_poses(poses, tfs)
    # While it unloads (30 s), the robot stays at the station: the cups are unloaded at the end of
    # the wait, and there the interpolated frame is still where the last pose before it was.
    unloaded = np.array(sorted({t for _, t, m in messages(str(golden), "cuppe/r1/cups") if m.kind == m.UNLOADED}))
    t_p = np.array([t for t, _ in poses])
    xy_p = np.array([(m.pose.position.x, m.pose.position.y) for _, m in poses])
    before = xy_p[np.searchsorted(t_p, unloaded, side="right") - 1]
    assert len(unloaded) >= 2 and np.abs(_interpolated(tfs, unloaded) - before).max() < 1e-6


def test_the_robot_frame_follows_the_poses_and_the_scene_follows_the_behaviour(by_key) -> None:  # type: ignore[no-untyped-def]
    poses, tfs = by_key["cuppe/r1/pose"], by_key["cuppe/r1/tf"]
    for _, tf in tfs:
        (x,) = tf.transforms
        assert (x.parent_frame_id, x.child_frame_id) == ("map", "r1/base_link")
    _assert_transforms_interpolate_to_the_poses(poses, tfs)
    states = [(t, m) for t, m in by_key["cuppe/r1/state"] if m.behaviour != m.SELECT_DESTINATION]
    scenes = by_key["cuppe/r1/scene"]
    assert [t for t, _ in scenes] == [t for t, _ in states]
    pieces: dict[int, int] = {}
    for (_, st), (_, sc) in zip(states, scenes, strict=True):
        ids = [e.id for e in sc.entities]
        assert ids[:2] == ["body", "route"] and sc.entities[0].frame_id == "r1/base_link"
        if st.behaviour == st.COVER_CELL:
            k = pieces[st.cell] = pieces.get(st.cell, -1) + 1  # a cell covered in pieces: one band each
            assert (
                ids[2:] == [f"swath/{st.cell}" if k == 0 else f"swath/{st.cell}/{k}"]
                and len(sc.entities[2].lines[0].points) >= 2
            )
            assert sc.entities[2].lines[0].thickness == pytest.approx(0.8)
        else:
            assert ids[2:] == []
        if st.behaviour == st.COVER_CELL:
            assert len(sc.entities[1].lines) == 1
        elif st.behaviour == st.DONE:
            assert len(sc.entities[1].lines) == 0
        else:  # a transit from where the robot already is has no line
            assert len(sc.entities[1].lines) <= 1


@pytest.mark.timeout(120)
def test_a_recorder_that_starts_after_the_planner_gets_the_map(
    router: Router, small_mission: SmallMission, tmp_path: Path
) -> None:
    ep = router.endpoint
    planner = subprocess.Popen(
        [CUPPE, "planner", "--map", str(small_mission.map), "--connect", ep],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        # The planner declares its token once both map samples are published (workers.planner_main).
        wait_for(lambda: alive(ep, "planner"), timeout_s=60, what="the planner in cuppe status")
        out = tmp_path / "late.mcap"
        rec = subprocess.Popen(
            [CUPPE, "record", "-o", str(out), "--connect", ep, "-k", "cuppe/_/map/**"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        wait_for(lambda: alive(ep, "recorder"), timeout_s=30, what="the recorder")
        # echo shows live samples only, unless asked for the cached ones.
        echo = subprocess.run(
            [CUPPE, "echo", "cuppe/_/map/scene", "--latest", "--count", "1", "--connect", ep],
            capture_output=True,
            text=True,
            timeout=30,
        )
        wait_for(
            lambda: logged_so_far(out).messages >= 2,
            timeout_s=30,
            what="the map's two samples in the recorder's file",
            poll_s=0.1,
        )
        rec.send_signal(signal.SIGINT)
        assert rec.wait(timeout=30) == 0, rec.stderr.read() if rec.stderr else ""
    finally:
        planner.terminate()
        planner.wait(timeout=30)
    assert echo.returncode == 0 and '"key": "cuppe/_/map/scene"' in echo.stdout
    keys = [k for k, _, _ in messages(str(out))]
    assert sorted(keys) == ["cuppe/_/map/grid", "cuppe/_/map/scene"]


def test_a_snapshot_applies_the_scene_messages_like_foxglove(
    small_mission: SmallMission, by_key, tmp_path: Path
) -> None:  # type: ignore[no-untyped-def]
    from cuppe_runtime.snapshot import draw_snapshot, read_snapshot

    log = str(small_mission.log)
    end = read_snapshot(log)
    unreachable = {m.cup_id for _, m in by_key["cuppe/r1/cups"] if m.kind == m.UNREACHABLE}
    assert {eid for key, eid in end.entities if key == "cuppe/_/map/cups"} == {f"cup/{c}" for c in unreachable}
    covers = [m for _, m in by_key["cuppe/r1/state"] if m.behaviour == m.COVER_CELL]
    expected, seen = set(), collections.Counter()
    for m in covers:
        expected.add(f"swath/{m.cell}" if seen[m.cell] == 0 else f"swath/{m.cell}/{seen[m.cell]}")
        seen[m.cell] += 1
    assert any(n > 1 for n in seen.values())  # some cell is covered in pieces (a room spliced in)
    assert {eid for key, eid in end.entities if eid.startswith("swath/")} == expected
    last = by_key["cuppe/r1/pose"][-1][1].pose.position
    assert end.base is not None and end.base[:2] == (last.x, last.y)
    start = read_snapshot(log, at_s=0.0)
    assert len([1 for key, _ in start.entities if key == "cuppe/_/map/cups"]) == len(
        by_key["cuppe/_/map/cups"][0][1].entities
    )
    assert not any(eid.startswith("swath/") for _, eid in start.entities)
    img = draw_snapshot(end, scale=2)
    g = end.grid
    h = len(g.data) // g.row_stride
    assert img.shape[1] == 2 * g.column_count and img.shape[0] > 2 * h
    # Beside the robot's centre, across its heading (the heading line runs ahead of the centre):
    # the body's yellow (BGR), where the robot ended.
    yaw = end.base[2]
    bx, by = last.x - 0.2 * np.sin(yaw), last.y + 0.2 * np.cos(yaw)
    col = int((bx - g.pose.position.x) / g.cell_size.x * 2)
    row = int((h - (by - g.pose.position.y) / g.cell_size.y) * 2)
    assert tuple(img[row, col]) == (25, 191, 242)
    hx, hy = last.x + 0.25 * np.cos(yaw), last.y + 0.25 * np.sin(yaw)
    col = int((hx - g.pose.position.x) / g.cell_size.x * 2)
    row = int((h - (hy - g.pose.position.y) / g.cell_size.y) * 2)
    assert tuple(img[row, col]) == (25, 25, 25)  # the heading line, drawn over the body
    proc = subprocess.run(
        [CUPPE, "snapshot", log, "-o", str(tmp_path / "s.png"), "--at", "60"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (
        proc.returncode == 0
        and proc.stdout.startswith(f"{tmp_path / 's.png'}: ")
        and (tmp_path / "s.png").stat().st_size > 1000
    )
    bad = subprocess.run(
        [CUPPE, "snapshot", log, "-o", str(tmp_path / "s.png")], capture_output=True, text=True, timeout=60
    )
    assert (
        bad.returncode == 2
        and bad.stderr.strip() == f"cuppe snapshot: error: {tmp_path / 's.png'}: exists; pass --force to overwrite it"
    )


def test_the_foxglove_layout_shows_what_the_log_has(small_mission: SmallMission, by_key) -> None:  # type: ignore[no-untyped-def]
    import json
    import re

    from cuppe_runtime import codec

    layout = json.loads((Path(__file__).parents[2] / "foxglove" / "cuppe-layout.json").read_text())
    panels = layout["configById"]

    def leaves(node):  # type: ignore[no-untyped-def]
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)
    assert {p.split("!")[0] for p in panels} == {"3D", "Plot", "StateTransitions", "Log", "RawMessages"}
    three_d = panels["3D!cuppe"]
    assert set(three_d["topics"]) <= set(by_key) and three_d["followTf"] == "r1/base_link"
    assert three_d["topics"]["cuppe/_/map/grid"]["colorField"] == "occupancy"
    paths = [p["value"] for cfg in panels.values() for p in cfg.get("paths", [])]
    assert paths, "no plotted paths"
    for value in paths:
        topic, fieldname = re.fullmatch(r"([a-zA-Z0-9_/-]+)\.([a-z_]+)", value).groups()  # type: ignore[union-attr]
        assert topic in by_key, value
        desc = codec.message_class(type(by_key[topic][0][1]).DESCRIPTOR.full_name).DESCRIPTOR  # type: ignore[union-attr]
        assert fieldname in desc.fields_by_name, value
    assert panels["Log!log"]["topicToRender"] in by_key and panels["RawMessages!summary"]["topicPath"] in by_key


def test_unreachable_cups_are_warnings_in_the_log(by_key) -> None:  # type: ignore[no-untyped-def]
    unreachable = [(t, m.cup_id) for t, m in by_key["cuppe/r1/cups"] if m.kind == m.UNREACHABLE]
    warnings = [(t, m.message) for t, m in by_key["cuppe/r1/log"] if m.level == m.WARNING]
    assert unreachable
    assert [(t, msg.split(" at ")[0]) for t, msg in warnings] == [(t, f"cup {c}") for t, c in unreachable]
    assert all(msg.endswith("cannot be reached: reported, not collected") for _, msg in warnings)
    infos = [m.message for _, m in by_key["cuppe/r1/log"] if m.level == m.INFO]
    assert infos[0].startswith("mission on small.pgm: ") and infos[-1] == "done cell -1"
