"""Synthetic institute buildings in the assignment's pixel format, seeded and deterministic.

A building is a canteen with two unload stations and tables at the west end, a large hall with
pillars at the east end, a long main corridor between them, and office wings north and south of
it: each wing a central corridor with rooms on both sides, every room with a door of about 1 m.
Some rooms are special: an elevator bank (pixel values 128-132), a stairwell with stair glyphs,
one closed room without a door and one with a door narrower than the robot (so some cups are
unreachable), and there is scanner noise: anti-aliased wall edges, a few grey pixels, room labels.

The default map (``cuppe_maps/institute.pgm``) is ``generate_building(1500, 800, cups=150,
seed=2012)``; benchmarks use the same generator up to the original's 5,200 x 1,500 px.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.errors import ParameterError

__all__ = ["generate_building", "rotate_building", "BuildingSpec", "MIN_WIDTH_PX", "MIN_HEIGHT_PX"]

FREE, WALL, CUP, STATION, ELEVATOR = 255, 0, 150, 100, 130
MIN_WIDTH_PX = 400
MIN_HEIGHT_PX = 200


@dataclass(frozen=True)
class BuildingSpec:
    """Dimensions in pixels (10 px per metre in the assignment's scale)."""

    wall_px: int = 3
    margin_px: int = 5
    corridor_px: int = 30
    wing_corridor_px: int = 20
    door_px: int = 10
    narrow_door_px: int = 6
    room_depth_px: tuple[int, int] = (40, 60)
    room_width_px: tuple[int, int] = (30, 55)


def _check(name: str, value: object, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
        raise ParameterError(name, value, f"an integer >= {lo}")
    return int(value)


def generate_building(
    width_px: int = 1500,
    height_px: int = 800,
    *,
    cups: int = 150,
    seed: int = 0,
    spec: BuildingSpec = BuildingSpec(),
) -> npt.NDArray[np.uint8]:
    """A grey image (``height_px`` x ``width_px``) of a synthetic building.

    The same arguments always give the same image.
    """
    w = _check("width_px", width_px, MIN_WIDTH_PX)
    h = _check("height_px", height_px, MIN_HEIGHT_PX)
    n_cups = _check("cups", cups, 0)
    rng = np.random.default_rng(_check("seed", seed, 0))
    s = spec
    T = s.wall_px
    img = np.full((h, w), WALL, np.uint8)

    def carve(x0: int, y0: int, x1: int, y1: int, v: int = FREE) -> None:
        img[max(y0, 0) : max(y1, 0), max(x0, 0) : max(x1, 0)] = v

    X0, X1 = s.margin_px + T, w - s.margin_px - T
    Y0, Y1 = s.margin_px + T, h - s.margin_px - T
    yc0 = h // 2 - s.corridor_px // 2
    yc1 = yc0 + s.corridor_px
    canteen_w = max(120, int(0.14 * w))
    hall_w = max(100, int(0.12 * w))
    cx1 = X0 + canteen_w
    hx0 = X1 - hall_w
    # Canteen, hall, main corridor and the openings between them.
    carve(X0, Y0, cx1, Y1)
    carve(hx0, Y0, X1, Y1)
    carve(cx1 + T, yc0, hx0 - T, yc1)
    carve(cx1, yc0, cx1 + T, yc1)
    mid = (yc0 + yc1) // 2
    carve(hx0 - T, yc0, hx0, mid - 3)
    carve(hx0 - T, mid + 3, hx0, yc1)
    rooms: list[tuple[int, int, int, int, str]] = []  # x0, y0, x1, y1, side of its door

    # Office wings above and below the corridor.
    def wings(y_near: int, y_far: int, north: bool) -> None:
        x = cx1 + T
        xe = hx0 - T
        min_w = 2 * s.room_depth_px[0] + s.wing_corridor_px + 2 * T
        while xe - x >= min_w:
            d1, d2 = (int(v) for v in rng.integers(s.room_depth_px[0], s.room_depth_px[1] + 1, 2))
            ww = d1 + d2 + s.wing_corridor_px + 2 * T
            if xe - (x + ww + T) < min_w:
                extra = xe - x - ww
                d1 += extra // 2
                d2 += extra - extra // 2
                ww = xe - x
            c0 = x + d1 + T
            c1 = c0 + s.wing_corridor_px
            lo, hi = (y_far, y_near) if north else (y_near, y_far)
            carve(c0, lo, c1, hi)
            # Connect the wing corridor to the main corridor through the wall.
            if north:
                carve(c0, hi, c1, yc0)
            else:
                carve(c0, yc1, c1, lo)
            for rx0, rx1, door_side in ((x, x + d1, "east"), (c1 + T, x + ww, "west")):
                y = lo
                while y < hi:
                    rh = int(rng.integers(s.room_width_px[0], s.room_width_px[1] + 1))
                    if hi - (y + rh + T) < s.room_width_px[0]:
                        rh = hi - y
                    carve(rx0, y, rx1, y + rh)
                    rooms.append((rx0, y, rx1, y + rh, door_side))
                    y += rh + T
            x += ww + T

    wings(yc0 - T, Y0, north=True)
    wings(yc1 + T, Y1, north=False)
    # Special rooms, chosen among the rooms next to the main corridor, and two anywhere else.
    near = [i for i, r in enumerate(rooms) if r[3] == yc0 - T or r[1] == yc1 + T]
    far = [i for i in range(len(rooms)) if i not in near]
    picks_near = [int(i) for i in rng.choice(near, size=min(2, len(near)), replace=False)] if near else []
    picks_far = [int(i) for i in rng.choice(far, size=min(2, len(far)), replace=False)] if len(far) >= 2 else []
    kind: dict[int, str] = {}
    if picks_near:
        kind[picks_near[0]] = "elevator"
    if len(picks_near) > 1:
        kind[picks_near[1]] = "stairs"
    if picks_far:
        kind[picks_far[0]] = "closed"
    if len(picks_far) > 1:
        kind[picks_far[1]] = "narrow"
    for i, (rx0, ry0, rx1, ry1, side) in enumerate(rooms):
        k = kind.get(i, "office")
        if k == "elevator":
            carve(rx0 + 2, ry0 + 2, rx1 - 2, ry1 - 2, ELEVATOR)
            continue
        if k == "closed":
            continue
        door = s.narrow_door_px if k == "narrow" else s.door_px
        if ry1 - ry0 < door + 6:
            continue
        dy = int(rng.integers(ry0 + 3, ry1 - door - 3 + 1))
        if side == "east":
            carve(rx1, dy, rx1 + T, dy + door)
        else:
            carve(rx0 - T, dy, rx0, dy + door)
        if k == "stairs":
            # Stair glyphs: grey lines across the far half of the room (treated as walls).
            for yy in range(ry0 + 2, ry1 - 2, 3):
                img[yy, rx0 + (rx1 - rx0) // 2 : rx1 - 2] = 180
    # Canteen: tables and two stations by the west wall.
    for ty in range(Y0 + 40, Y1 - 30, 45):
        for tx in range(X0 + 45, cx1 - 25, 40):
            carve(tx, ty, tx + 12, ty + 8, WALL)
    for share in (0.3, 0.7):
        sy = int(Y0 + share * (Y1 - Y0))
        carve(X0 + 8, sy - 1, X0 + 11, sy + 2, STATION)
    # Hall: a grid of pillars.
    for py in range(Y0 + 50, Y1 - 40, 70):
        for px in range(hx0 + 40, X1 - 30, 70):
            carve(px, py, px + 6, py + 6, WALL)
    floor = img == FREE
    # Scanner noise: anti-aliased wall edges (mostly near white), a few grey specks, room labels.
    edge = floor & np.roll(img == WALL, 1, axis=0)  # floor pixels just below a wall
    ey, ex = np.nonzero(edge)
    if len(ey):
        pick = rng.choice(len(ey), size=min(len(ey), max(1, len(ey) // 8)), replace=False)
        img[ey[pick], ex[pick]] = rng.integers(250, 255, len(pick)).astype(np.uint8)
        few = pick[: max(1, len(pick) // 200)]
        img[ey[few], ex[few]] = rng.integers(200, 245, len(few)).astype(np.uint8)
    office = [r for i, r in enumerate(rooms) if kind.get(i, "office") == "office"]
    for j in rng.choice(len(office), size=min(6, len(office)), replace=False) if office else []:
        rx0, ry0, rx1, ry1, _ = office[int(j)]
        lx, ly = (rx0 + rx1) // 2 - 2, (ry0 + ry1) // 2 - 1
        glyph = rng.integers(0, 2, (3, 5)).astype(bool)
        patch = img[ly : ly + 3, lx : lx + 5]
        patch[glyph] = 60
    fy, fx = np.nonzero(img == FREE)
    specks = rng.choice(len(fy), size=min(len(fy), 12), replace=False)
    img[fy[specks], fx[specks]] = rng.integers(251, 255, len(specks)).astype(np.uint8)
    # Cups: two behind each closed or narrow door, the rest anywhere on the floor.
    floor = img == FREE
    cup_pixels: list[tuple[int, int]] = []
    for i, k in kind.items():
        if k in ("closed", "narrow"):
            rx0, ry0, rx1, ry1, _ = rooms[i]
            inside = np.argwhere(floor[ry0 + 5 : ry1 - 5, rx0 + 5 : rx1 - 5]) + (ry0 + 5, rx0 + 5)
            if len(inside):
                for j in rng.choice(len(inside), size=min(2, len(inside)), replace=False):
                    cup_pixels.append((int(inside[j][0]), int(inside[j][1])))
    taken = np.zeros_like(floor)
    for cy, cx in cup_pixels:
        taken[cy, cx] = True
    fy, fx = np.nonzero(floor & ~taken)  # one cup per pixel
    rest = max(0, n_cups - len(cup_pixels))
    if rest:
        pick = rng.choice(len(fy), size=min(rest, len(fy)), replace=False)
        cup_pixels.extend(zip(fy[pick].tolist(), fx[pick].tolist(), strict=True))
    for cy, cx in cup_pixels[:n_cups]:
        img[cy, cx] = CUP
    return img


def rotate_building(image: npt.NDArray[np.uint8], degrees: float) -> npt.NDArray[np.uint8]:
    """The building of ``image`` turned counter-clockwise by ``degrees`` about the image's centre,
    as a building scanned at an angle: the canvas grows to hold the whole turned image, and what
    lies outside it is wall. Walls, floor and elevators are turned pixel by pixel (nearest
    neighbour); every cup (value 150) and every station (a blob of value 100) is drawn again at
    its turned centre, a cup as one pixel and a station as its own blob, so none is lost or torn.
    """
    import math

    import cv2

    if isinstance(degrees, bool) or not isinstance(degrees, (int, float)) or not math.isfinite(degrees):
        raise ParameterError("degrees", degrees, "a finite number of degrees")
    img = np.asarray(image, dtype=np.uint8)
    h, w = img.shape
    base = img.copy()
    base[(img == CUP) | (img == STATION)] = FREE
    centre = ((w - 1) / 2.0, (h - 1) / 2.0)
    m = cv2.getRotationMatrix2D(centre, float(degrees), 1.0)
    corners = np.array([[0, 0, 1], [w - 1, 0, 1], [0, h - 1, 1], [w - 1, h - 1, 1]], np.float64) @ m.T
    lo = np.floor(corners.min(axis=0) + 1e-6)
    hi = np.ceil(corners.max(axis=0) - 1e-6)
    nw, nh = int(hi[0] - lo[0]) + 1, int(hi[1] - lo[1]) + 1
    m[:, 2] -= lo
    out = np.asarray(
        cv2.warpAffine(base, m, (nw, nh), flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=WALL),
        dtype=np.uint8,
    )

    def place(x: float, y: float) -> tuple[int, int]:
        px, py = m @ np.array([x, y, 1.0])
        return int(round(px)), int(round(py))

    rows, cols = np.nonzero(img == CUP)
    for r, c in zip(rows.tolist(), cols.tolist(), strict=True):
        x, y = place(c, r)
        if 0 <= x < nw and 0 <= y < nh:
            out[y, x] = CUP
    n, labels = cv2.connectedComponents((img == STATION).astype(np.uint8), connectivity=8)
    for k in range(1, n):
        rows, cols = np.nonzero(labels == k)
        cy, cx = rows.mean(), cols.mean()
        x, y = place(cx, cy)
        rr = np.clip(np.rint(rows - cy).astype(int) + y, 0, nh - 1)
        cc = np.clip(np.rint(cols - cx).astype(int) + x, 0, nw - 1)
        out[rr, cc] = STATION
    return out
