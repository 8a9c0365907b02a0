"""Pictures of plans: the map with cells, soft edges, road map, visiting order, paths and cups."""

from __future__ import annotations

import os

import cv2
import cv2.typing
import numpy as np
import numpy.typing as npt

from cuppe_runtime.errors import CuppeError
from planners.cells import EdgeKind
from planners.pipeline import Plan

__all__ = ["render_plan", "write_png"]

_SHIFT = 3  # sub-pixel drawing: coordinates in 1/8 pixel

# BGR colours
_WALL = (70, 70, 70)
_FLOOR = (255, 255, 255)
_ELEVATOR = (200, 170, 210)
_SOFT = (0, 140, 255)
_ROAD = (170, 120, 60)
_PATH = (150, 80, 20)
_TRANSIT = (180, 0, 200)
_CUP_OK = (40, 170, 40)
_CUP_NO = (30, 30, 220)
_STATION = (200, 90, 0)


def _u8(image: cv2.typing.MatLike) -> npt.NDArray[np.uint8]:
    """An OpenCV result as the 8-bit image it is (OpenCV's stubs type any image as any numeric
    array): the same array, not a copy."""
    return np.asarray(image, dtype=np.uint8)


def _palette(n: int) -> npt.NDArray[np.uint8]:
    rng = np.random.default_rng(7)
    hue = (np.arange(n) * 0.618034 % 1.0 * 180).astype(np.uint8)
    sat = rng.integers(50, 90, n).astype(np.uint8)
    val = np.full(n, 250, np.uint8)
    hsv = np.stack([hue, sat, val], axis=1)[None]
    bgr: npt.NDArray[np.uint8] = _u8(cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR))[0]
    return bgr


def render_plan(plan: Plan, *, scale: int | None = None) -> npt.NDArray[np.uint8]:
    """A BGR image of the plan; ``scale`` pixels per map pixel (default: 2 up to 2,000 px wide)."""
    grid = plan.grid
    s = scale or (2 if grid.width_px <= 2000 else 1)
    img = np.empty((grid.height_px, grid.width_px, 3), np.uint8)
    img[:] = _WALL
    img[grid.free] = _FLOOR
    img = _u8(cv2.resize(img, (grid.width_px * s, grid.height_px * s), interpolation=cv2.INTER_NEAREST))

    def px(xy: npt.ArrayLike) -> npt.NDArray[np.int32]:
        p = grid.world_to_pixel(xy)
        return np.round((p * s + (s - 1) / 2) * (1 << _SHIFT)).astype(np.int32)

    dec = plan.decomposition
    colours = _palette(max(len(dec.cells), 1))
    overlay = img.copy()
    for c in dec.cells:
        cv2.fillPoly(overlay, [px(c.polygon)], tuple(int(v) for v in colours[c.id]), cv2.LINE_AA, _SHIFT)
    img = _u8(cv2.addWeighted(overlay, 0.55, img, 0.45, 0))
    blocked = ~np.repeat(np.repeat(grid.free, s, 0), s, 1)
    img[blocked] = _WALL
    if grid.image is not None:
        lift = np.repeat(np.repeat((grid.image >= 128) & (grid.image <= 132), s, 0), s, 1)
        img[lift & blocked] = _ELEVATOR
    thin = max(1, s // 2)
    for path in plan.paths():
        cv2.polylines(img, [px(path.points)], False, _PATH, thin, cv2.LINE_AA, _SHIFT)
    for c in dec.cells:
        cen = px([c.centroid])[0]
        for e in c.edges:
            edge = dec.edges[e]
            if edge.kind is EdgeKind.SOFT:
                cv2.line(img, tuple(cen), tuple(px([edge.midpoint])[0]), _ROAD, 1, cv2.LINE_AA, _SHIFT)
    for edge in dec.soft_edges:
        a, b = px([edge.a, edge.b])
        cv2.line(img, tuple(a), tuple(b), _SOFT, s, cv2.LINE_AA, _SHIFT)
    # The visiting order: the transit routes from each visit's end to the next one's start.
    for r in plan.transit_routes:
        if len(r.points) > 1:
            cv2.polylines(img, [px(r.points)], False, _TRANSIT, s, cv2.LINE_AA, _SHIFT)
    rad = 3 * s
    for xy, ok in zip(grid.cups_m, plan.cups_reachable, strict=True):
        p = px([xy])[0]
        if ok:
            cv2.circle(img, tuple(p), rad << _SHIFT, _CUP_OK, -1, cv2.LINE_AA, _SHIFT)
        else:
            d = rad << _SHIFT
            cv2.line(
                img, (int(p[0] - d), int(p[1] - d)), (int(p[0] + d), int(p[1] + d)), _CUP_NO, s, cv2.LINE_AA, _SHIFT
            )
            cv2.line(
                img, (int(p[0] - d), int(p[1] + d)), (int(p[0] + d), int(p[1] - d)), _CUP_NO, s, cv2.LINE_AA, _SHIFT
            )
    for xy in grid.stations_m:
        p = px([xy])[0] >> _SHIFT
        cv2.rectangle(img, (int(p[0] - 5 * s), int(p[1] - 5 * s)), (int(p[0] + 5 * s), int(p[1] + 5 * s)), _STATION, -1)
    st = px([plan.cspace.start_m])[0]
    cv2.circle(img, tuple(st), (8 * s) << _SHIFT, _STATION, s, cv2.LINE_AA, _SHIFT)
    return _legend(img, plan, s)


def _legend(img: npt.NDArray[np.uint8], plan: Plan, s: int) -> npt.NDArray[np.uint8]:
    st = plan.stats(dfs=False)  # the seed's DFS transit where known (cuppe plan --compare-dfs)
    rows = [
        (_PATH, "coverage paths", "line"),
        (_TRANSIT, "transit in visiting order", "line"),
        (_SOFT, "soft edges (cell borders)", "line"),
        (_ROAD, "road map (cell - soft edge)", "line"),
        (_CUP_OK, "cup, reachable", "dot"),
        (_CUP_NO, "cup, unreachable", "cross"),
        (_STATION, "unload station / start", "box"),
        (_ELEVATOR, "elevator (not drivable)", "box"),
    ]
    text = (
        f"{st['cells']} cells, {st['soft_edges']} soft edges | coverage {st['coverage_length_m']:.0f} m | "
        f"transit {st['transit_m']:.0f} m"
        + ("" if st["transit_dfs_m"] is None else f" (seed DFS {st['transit_dfs_m']:.0f} m)")
        + " | "
        f"cups {st['cups_reachable']} reachable, {st['cups_unreachable']} unreachable"
    )
    font = cv2.FONT_HERSHEY_SIMPLEX
    fs = 0.45 * max(1, s)
    lh = int(18 * max(1, s))
    band = np.full((lh * (len(rows) // 2 + 3), img.shape[1], 3), 255, np.uint8)
    cv2.putText(band, text, (10, lh), font, fs, (0, 0, 0), 1, cv2.LINE_AA)
    colw = max(img.shape[1] // 3, 300)
    for i, (col, label, kind) in enumerate(rows):
        x = 10 + (i % 3) * colw
        y = lh * (2 + i // 3)
        if kind == "line":
            cv2.line(band, (x, y - lh // 4), (x + 30, y - lh // 4), col, max(1, s))
        elif kind == "dot":
            cv2.circle(band, (x + 15, y - lh // 4), 3 * s, col, -1)
        elif kind == "cross":
            cv2.line(band, (x + 10, y - lh // 2), (x + 20, y), col, max(1, s))
            cv2.line(band, (x + 10, y), (x + 20, y - lh // 2), col, max(1, s))
        else:
            cv2.rectangle(band, (x + 10, y - lh // 2), (x + 20, y), col, -1)
        cv2.putText(band, label, (x + 40, y), font, fs, (0, 0, 0), 1, cv2.LINE_AA)
    return np.concatenate([img, band], axis=0)


def write_png(path: str | os.PathLike[str], image: npt.NDArray[np.uint8]) -> None:
    """Write ``image`` as a PNG; :class:`CuppeError` naming the file when it cannot be written."""
    try:
        ok = cv2.imwrite(str(path), image)
    except cv2.error as exc:
        raise CuppeError(f"{path}: cannot write the PNG: {str(exc).strip().splitlines()[-1]}") from None
    if not ok:
        raise CuppeError(f"{path}: cannot write the PNG (a folder that cannot be written, or a full disk?)")
