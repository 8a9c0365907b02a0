"""Building maps: reading the assignment's PGM files and ROS map_server YAML sidecars.

World frame
-----------
x to the right, y up, metres. The origin is the lower-left corner of the image, shifted by the
YAML ``origin`` where one is given (map_server convention). The centre of pixel ``(col, row)`` of
an image of height ``H`` is ``(x0 + (col + 0.5) * res, y0 + (H - row - 0.5) * res)``.

Pixel values (the original assignment, also the defaults of a ``cuppe:`` section)
------------------------------------------------------------------------------------
=========  ===================================================================
0          wall
255        free floor
150        a cup (one pixel each; the pixel itself is floor)
100        an unload station (a blob of such pixels is one station; it is floor)
128-132    elevator (not drivable)
>= 250     free (scanner noise on white floor)
others     wall (anti-aliased edges, stair glyphs, text)
=========  ===================================================================
"""

from __future__ import annotations

import math
import os
import re
import reprlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from planners.errors import MapContentError, MapFormatError, positive_number

__all__ = [
    "GridMap",
    "PixelValues",
    "load_map",
    "resolve_map",
    "bundled_maps",
    "read_pgm",
    "write_pgm",
    "grid_from_image",
    "DEFAULT_RESOLUTION_M_PER_PX",
]

DEFAULT_RESOLUTION_M_PER_PX = 0.1
"""The assignment's scale: 10 px per metre."""

BoolGrid = npt.NDArray[np.bool_]
Points = npt.NDArray[np.float64]


@dataclass(frozen=True)
class PixelValues:
    """How grey values of the image are read, on top of the free/wall classification."""

    cup: int | None = 150
    station: int | None = 100
    elevator_min: int = 128
    elevator_max: int = 132
    free_min: int = 250
    """Bare PGM only: values at or above this are free floor (besides cups and stations)."""


@dataclass(frozen=True, eq=False)
class GridMap:
    """A building map on its pixel grid.

    ``free`` is True where the robot may drive (floor, cup and station pixels). Coordinates of
    cups, stations and the start are in the world frame, metres.
    """

    free: BoolGrid
    resolution_m_per_px: float
    origin_m: tuple[float, float]
    cups_m: Points
    stations_m: Points
    elevator_px: int = 0
    source: str = "<memory>"
    start_m: tuple[float, float] | None = None
    """An explicit start from the YAML; ``None``: the first station in row-major order."""
    start_station: int | None = None
    """The station index the YAML's ``cuppe.start`` names, when it names one."""
    image: npt.NDArray[np.uint8] | None = field(default=None, repr=False)
    """The raw grey image, kept for drawing."""

    @property
    def height_px(self) -> int:
        return int(self.free.shape[0])

    @property
    def width_px(self) -> int:
        return int(self.free.shape[1])

    @property
    def size_m(self) -> tuple[float, float]:
        return (self.width_px * self.resolution_m_per_px, self.height_px * self.resolution_m_per_px)

    def pixel_to_world(self, col: npt.ArrayLike, row: npt.ArrayLike) -> Points:
        """World coordinates (N, 2) of pixel centres (or any fractional pixel position).

        >>> g = GridMap(np.ones((10, 20), bool), 0.1, (0.0, 0.0), np.empty((0, 2)), np.empty((0, 2)))
        >>> g.pixel_to_world(0, 9).round(3).tolist()
        [[0.05, 0.05]]
        """
        c = np.asarray(col, dtype=np.float64).reshape(-1)
        r = np.asarray(row, dtype=np.float64).reshape(-1)
        res = self.resolution_m_per_px
        x = self.origin_m[0] + (c + 0.5) * res
        y = self.origin_m[1] + (self.height_px - r - 0.5) * res
        return np.stack([x, y], axis=1)

    def world_to_pixel(self, xy: npt.ArrayLike) -> Points:
        """Fractional pixel positions (N, 2) as ``(col, row)``; integers at pixel centres."""
        p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        res = self.resolution_m_per_px
        col = (p[:, 0] - self.origin_m[0]) / res - 0.5
        row = self.height_px - 0.5 - (p[:, 1] - self.origin_m[1]) / res
        return np.stack([col, row], axis=1)

    def world_to_index(self, xy: npt.ArrayLike) -> npt.NDArray[np.int64]:
        """The pixel ``(col, row)`` that contains each world point (may be outside the image)."""
        return np.floor(self.world_to_pixel(xy) + 0.5).astype(np.int64)

    def inside(self, cols: npt.NDArray[np.int64], rows: npt.NDArray[np.int64]) -> BoolGrid:
        return (cols >= 0) & (rows >= 0) & (cols < self.width_px) & (rows < self.height_px)

    def line_of_sight(self, a: npt.ArrayLike, b: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Whether each segment ``a[i] -> b[i]`` crosses no wall pixel.

        Every pixel the segment touches counts, a pixel it only grazes at a corner included, so
        that a diagonal one-pixel wall (pixels touching at their corners) blocks the view too.
        ``a`` and ``b`` are (N, 2) or (2,) world points. A quick pass samples every segment at a
        quarter pixel; segments it finds clear are walked exactly, pixel by pixel.
        """
        pa = self.world_to_pixel(a)
        pb = self.world_to_pixel(b)
        if len(pa) == 1 and len(pb) > 1:
            pa = np.repeat(pa, len(pb), axis=0)
        if len(pb) == 1 and len(pa) > 1:
            pb = np.repeat(pb, len(pa), axis=0)
        out = np.ones(len(pa), dtype=bool)
        steps = np.ceil(np.abs(pb - pa).max(axis=1) * 4).astype(np.int64) + 1
        # Group by step count so every group is one vectorised gather.
        for n in np.unique(steps):
            idx = np.nonzero(steps == n)[0]
            t = np.linspace(0.0, 1.0, int(n) + 1)
            pts = pa[idx, None, :] + (pb[idx] - pa[idx])[:, None, :] * t[None, :, None]
            ij = np.floor(pts + 0.5).astype(np.int64)
            cols, rows = ij[..., 0], ij[..., 1]
            ok = self.inside(cols, rows)
            free = np.zeros(cols.shape, dtype=bool)
            free[ok] = self.free[rows[ok], cols[ok]]
            out[idx] = free.all(axis=1)
        for i in np.nonzero(out)[0]:
            out[i] = self._clear(pa[i], pb[i])
        return out

    def _clear(self, p: npt.NDArray[np.float64], q: npt.NDArray[np.float64]) -> bool:
        """Exact walk of the pixels a segment (pixel coordinates) touches, corners included."""
        d = q - p
        ts = [np.array([0.0, 1.0])]
        corners: list[float] = []
        tx = ty = np.empty(0)
        for axis in (0, 1):
            if abs(d[axis]) > 1e-12:
                lo, hi = sorted((p[axis], q[axis]))
                ks = np.arange(math.ceil(lo - 0.5), math.floor(hi - 0.5) + 1) + 0.5
                t = (ks - p[axis]) / d[axis]
                t = t[(t >= 0.0) & (t <= 1.0)]
                ts.append(t)
                if axis == 0:
                    tx = t
                else:
                    ty = t
        if len(tx) and len(ty):
            # Grid corners on the segment: an x crossing and a y crossing at the same t.
            sy = np.sort(ty)
            j = np.clip(np.searchsorted(sy, tx), 1, len(sy) - 1) if len(sy) > 1 else np.zeros(len(tx), np.int64)
            near = np.minimum(np.abs(sy[j] - tx), np.abs(sy[np.maximum(j - 1, 0)] - tx))
            corners = tx[near < 1e-9].tolist()
        t = np.unique(np.concatenate(ts))
        mids = (t[:-1] + t[1:]) / 2 if len(t) > 1 else t
        pts = p + np.outer(np.concatenate([mids, [0.0, 1.0]]), d)
        cells = [np.floor(pts + 0.5)]
        for tc in corners:
            c = p + tc * d
            cells.append(np.floor(c + np.array([[0.5, 0.5], [-0.5, 0.5], [0.5, -0.5], [-0.5, -0.5]]) + 0.5))
        ij = np.concatenate(cells).astype(np.int64)
        cols, rows = ij[:, 0], ij[:, 1]
        ok = self.inside(cols, rows)
        return bool(ok.all() and self.free[rows, cols].all())


# --------------------------------------------------------------------------- PGM


def _pgm_tokens(data: bytes, count: int, path: str) -> tuple[list[int], int]:
    """Read ``count`` whitespace-separated header integers (skipping ``#`` comments)."""
    values: list[int] = []
    i = 2
    n = len(data)
    while len(values) < count:
        while i < n and data[i : i + 1].isspace():
            i += 1
        if i < n and data[i : i + 1] == b"#":
            while i < n and data[i : i + 1] not in (b"\n", b"\r"):
                i += 1
            continue
        start = i
        while i < n and data[i : i + 1].isdigit():
            i += 1
        if start == i:
            found = data[start : start + 8]
            raise MapFormatError(path, f"truncated or malformed PGM header: expected a number, found {found!r}", found)
        if i - start > 18:  # no image is that big, and int() refuses more than 4300 digits
            shown = data[start : start + 18].decode("ascii")
            raise MapFormatError(path, f"PGM header number {shown}... is too large ({i - start} digits)", shown)
        values.append(int(data[start:i]))
    return values, i


def read_pgm(path: str | os.PathLike[str]) -> npt.NDArray[np.uint8]:
    """Read an 8-bit binary (P5) or plain (P2) PGM image.

    Raises :class:`MapFormatError` for a missing file, a directory, an empty file, another
    format, a truncated raster and a maxval above 255 (16-bit PGM is refused: convert it to 8
    bit, for example with ``convert in.pgm -depth 8 out.pgm``).
    """
    p = str(path)
    data = _read_bytes(p)
    magic = data[:2]
    if magic not in (b"P5", b"P2"):
        raise MapFormatError(p, f"not a PGM image: magic {magic!r}, expected b'P5' or b'P2'", magic)
    (width, height, maxval), end = _pgm_tokens(data, 3, p)
    if width <= 0 or height <= 0:
        raise MapFormatError(p, f"PGM size {width} x {height} is empty", (width, height))
    if maxval <= 0 or maxval > 65535:
        raise MapFormatError(p, f"PGM maxval {maxval} is out of range 1..65535", maxval)
    if maxval > 255:
        raise MapFormatError(
            p, f"16-bit PGM (maxval {maxval}) is not supported: convert it to 8 bit (maxval 255)", maxval
        )
    npx = width * height
    if magic == b"P5":
        raster = data[end + 1 : end + 1 + npx]
        if len(raster) < npx:
            raise MapFormatError(
                p, f"truncated PGM raster: {len(raster)} of {npx} bytes ({width} x {height})", len(raster)
            )
        img = np.frombuffer(raster, dtype=np.uint8).reshape(height, width)
        if maxval < 255 and int(img.max()) > maxval:
            raise MapFormatError(p, f"PGM value {int(img.max())} exceeds maxval {maxval}", int(img.max()))
    else:
        tokens = data[end:].split()
        if len(tokens) < npx:
            raise MapFormatError(
                p, f"truncated PGM raster: {len(tokens)} of {npx} values ({width} x {height})", len(tokens)
            )
        tokens = tokens[:npx]
        bad = next((t for t in tokens if not t.isdigit() or len(t) > 5), None)
        if bad is not None:
            shown = bad[:20].decode("ascii", "replace")
            if re.fullmatch(rb"[+-]?\d+", bad):
                v = int(bad)
                what = "is below 0" if v < 0 else f"exceeds maxval {maxval}"
                raise MapFormatError(p, f"plain PGM value {shown}{'...' if len(bad) > 20 else ''} {what}", v)
            raise MapFormatError(p, f"plain PGM raster holds a non-number: {shown!r}", shown)
        nums = np.array(tokens, dtype=np.int64)
        if nums.max() > maxval:
            raise MapFormatError(p, f"plain PGM value {int(nums.max())} exceeds maxval {maxval}", int(nums.max()))
        img = nums.astype(np.uint8).reshape(height, width)
    if maxval != 255:
        # Rescale so that the pixel values keep the meaning they have at maxval 255.
        img = np.round(img.astype(np.float64) * (255.0 / maxval)).astype(np.uint8)
    return img.copy()


def write_pgm(path: str | os.PathLike[str], image: npt.NDArray[np.uint8], comment: str = "") -> None:
    """Write a binary (P5) 8-bit PGM."""
    img = np.ascontiguousarray(image, dtype=np.uint8)
    h, w = img.shape
    head = b"P5\n"
    for line in comment.splitlines():
        head += b"# " + line.encode("ascii", "replace") + b"\n"
    head += f"{w} {h}\n255\n".encode()
    with open(path, "wb") as f:
        f.write(head)
        f.write(img.tobytes())


def _read_bytes(path: str) -> bytes:
    if not os.path.exists(path):
        raise MapFormatError(path, "no such file", path)
    if os.path.isdir(path):
        raise MapFormatError(path, "is a directory, expected a map file (.pgm or .yaml)", path)
    if not os.path.isfile(path):  # /dev/zero would be read until memory runs out
        raise MapFormatError(path, "is not a regular file (a device?), expected a map file (.pgm or .yaml)", path)
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as exc:
        raise MapFormatError(path, f"cannot read: {exc.strerror}") from None
    if not data:
        raise MapFormatError(path, "empty file", 0)
    return data


# --------------------------------------------------------------------------- grid


def grid_from_image(
    image: npt.NDArray[np.uint8],
    *,
    free: BoolGrid | None = None,
    values: PixelValues = PixelValues(),
    resolution_m_per_px: float = DEFAULT_RESOLUTION_M_PER_PX,
    origin_m: tuple[float, float] = (0.0, 0.0),
    cups_m: Points | None = None,
    stations_m: Points | None = None,
    start_m: tuple[float, float] | None = None,
    source: str = "<memory>",
) -> GridMap:
    """Build a :class:`GridMap` from a grey image.

    ``free`` overrides the free/wall classification (a YAML map uses map_server's thresholds);
    by default a pixel is free when it is at least ``values.free_min``. Cup and station pixels
    are always floor, elevator pixels never.
    """
    positive_number("resolution", resolution_m_per_px, "a positive number of metres per pixel")
    img = np.asarray(image, dtype=np.uint8)
    if img.ndim != 2 or img.size == 0:
        raise MapFormatError(source, f"expected a 2-D grey image, got shape {img.shape}", img.shape)
    floor = (img >= values.free_min) if free is None else np.asarray(free, dtype=bool).copy()
    cup_mask = (img == values.cup) if values.cup is not None else np.zeros_like(floor)
    station_mask = (img == values.station) if values.station is not None else np.zeros_like(floor)
    elevator = (img >= values.elevator_min) & (img <= values.elevator_max)
    floor |= cup_mask | station_mask
    floor &= ~elevator
    grid = GridMap(
        free=floor,
        resolution_m_per_px=float(resolution_m_per_px),
        origin_m=(float(origin_m[0]), float(origin_m[1])),
        cups_m=np.empty((0, 2)),
        stations_m=np.empty((0, 2)),
        elevator_px=int(elevator.sum()),
        source=source,
        start_m=start_m,
        image=img,
    )
    rows, cols = np.divmod(np.flatnonzero(cup_mask), img.shape[1])  # row-major order (faster than np.nonzero in 2-D)
    cups = grid.pixel_to_world(cols, rows)
    if cups_m is not None:
        cups = np.concatenate([cups, np.asarray(cups_m, dtype=np.float64).reshape(-1, 2)])
    stations = _station_centres(grid, station_mask)
    if stations_m is not None:
        stations = np.concatenate([stations, np.asarray(stations_m, dtype=np.float64).reshape(-1, 2)])
    object.__setattr__(grid, "cups_m", cups)
    object.__setattr__(grid, "stations_m", stations)
    return grid


def _station_centres(grid: GridMap, mask: BoolGrid) -> Points:
    """One station per 8-connected blob, at its centroid, blobs in row-major order of first pixel."""
    if not mask.any():
        return np.empty((0, 2))
    # Labelled within the stations' bounding box only: row-major order there is row-major order
    # in the whole map.
    m = mask.astype(np.uint8)
    c0, r0, w, h = cv2.boundingRect(m)
    n, labels = cv2.connectedComponents(m[r0 : r0 + h, c0 : c0 + w], connectivity=8)
    flat = np.asarray(labels, dtype=np.int32).ravel()  # connectedComponents' labels are CV_32S
    nz = np.nonzero(flat)[0]
    lab = flat[nz]
    first = np.full(n, np.iinfo(np.int64).max)
    np.minimum.at(first, lab, nz)
    order = np.argsort(first[1:]) + 1
    rows, cols = np.divmod(nz, w)
    rows += r0
    cols += c0
    cnt = np.bincount(lab, minlength=n).astype(np.float64)
    mc = np.bincount(lab, weights=cols, minlength=n) / np.maximum(cnt, 1)
    mr = np.bincount(lab, weights=rows, minlength=n) / np.maximum(cnt, 1)
    return grid.pixel_to_world(mc[order], mr[order])


# --------------------------------------------------------------------------- YAML

_YAML_KEYS = {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode", "cuppe"}
_CUPPE_KEYS = {"cup_value", "station_value", "elevator_values", "stations", "cups", "start"}


def _number(
    path: str, name: str, value: Any, *, positive: bool = False, lo: float | None = None, hi: float | None = None
) -> float:
    try:
        ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(float(value))
    except OverflowError:
        ok = False
    if not ok:
        shown = _short(value)
        raise MapFormatError(path, f"{name} must be a number, got {shown}", shown)
    v = float(value)
    if positive and v <= 0:
        raise MapFormatError(path, f"{name} must be > 0, got {value!r}", value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise MapFormatError(path, f"{name} must be in [{lo}, {hi}], got {value!r}", value)
    return v


def _pixel_value(path: str, name: str, value: Any) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 255:
        raise MapFormatError(path, f"cuppe.{name} must be a pixel value 0..255 or null, got {_short(value)}", value)
    return int(value)


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxstring, _REPR.maxother = 3, 8, 4, 60, 60


def _short(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters, in bounded time: YAML aliases can make a value
    whose full repr is exponentially long (``&a [1, 1]``, ``&b [*a, *a]``, ...) or recursive."""
    text = _REPR.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _points(path: str, name: str, value: Any) -> Points:
    # The shape is checked before numpy sees the value: numpy would walk every element of nested
    # YAML aliases, exponentially many.
    arr: npt.NDArray[np.float64] = np.empty((0,))
    if isinstance(value, list) and all(isinstance(p, list) and len(p) == 2 and all(map(_is_number, p)) for p in value):
        try:
            arr = np.asarray(value, dtype=np.float64)
        except OverflowError:
            pass
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.isfinite(arr).all():
        shown = _short(value)
        raise MapFormatError(path, f"cuppe.{name} must be a list of [x, y] pairs in metres, got {shown}", shown)
    return arr


def _yaml_doc(path: str) -> Any:
    """The YAML document in the file, or :class:`MapFormatError`.

    libyaml's loader where PyYAML has it: the pure-Python scanner takes quadratic time in the
    nesting depth (30 kB of ``[`` take minutes), libyaml stops at depth 1000 at once."""
    import yaml  # local: only YAML maps need it

    text = _read_bytes(path)
    try:
        return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError as exc:
        raise MapFormatError(path, f"not valid YAML: {str(exc).splitlines()[0]}") from None
    except RecursionError:
        raise MapFormatError(path, "not a map_server YAML: nested too deeply") from None
    except (UnicodeDecodeError, ValueError) as exc:
        raise MapFormatError(path, f"not valid YAML: {exc}") from None


def _load_yaml(path: str) -> GridMap:
    doc = _yaml_doc(path)
    if not isinstance(doc, dict):
        raise MapFormatError(path, f"expected a mapping of map_server keys, got {type(doc).__name__}", doc)
    unknown = sorted(set(map(str, doc)) - _YAML_KEYS)
    if unknown:
        raise MapFormatError(path, f"unknown key {unknown[0]!r}; expected some of {sorted(_YAML_KEYS)}", unknown[0])
    if "image" not in doc:
        raise MapFormatError(path, "missing key 'image' (the map's image file)")
    if not isinstance(doc["image"], str) or not doc["image"]:
        raise MapFormatError(path, f"image must be a file name, got {_short(doc['image'])}", doc["image"])
    if "resolution" not in doc:
        raise MapFormatError(path, "missing key 'resolution' (metres per pixel)")
    res = _number(path, "resolution", doc["resolution"], positive=True)
    origin = doc.get("origin", [0.0, 0.0, 0.0])
    if not isinstance(origin, list) or len(origin) not in (2, 3):
        raise MapFormatError(path, f"origin must be [x, y, yaw], got {_short(origin)}", origin)
    ox = _number(path, "origin[0]", origin[0])
    oy = _number(path, "origin[1]", origin[1])
    yaw = _number(path, "origin[2]", origin[2]) if len(origin) == 3 else 0.0
    if yaw != 0.0:
        raise MapFormatError(
            path, f"origin yaw {yaw!r} is not supported: rotate the image instead (yaw must be 0)", yaw
        )
    negate = doc.get("negate", 0)
    if negate not in (0, 1, True, False):
        raise MapFormatError(path, f"negate must be 0 or 1, got {_short(negate)}", negate)
    occ = _number(path, "occupied_thresh", doc.get("occupied_thresh", 0.65), lo=0.0, hi=1.0)
    fre = _number(path, "free_thresh", doc.get("free_thresh", 0.196), lo=0.0, hi=1.0)
    if fre > occ:
        raise MapFormatError(path, f"free_thresh {fre} is above occupied_thresh {occ}", fre)
    mode = doc.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise MapFormatError(path, f"mode must be trinary, scale or raw, got {_short(mode)}", mode)

    section = doc.get("cuppe") or {}
    if not isinstance(section, dict):
        raise MapFormatError(path, f"cuppe must be a mapping, got {_short(section)}", section)
    unknown = sorted(set(map(str, section)) - _CUPPE_KEYS)
    if unknown:
        raise MapFormatError(
            path, f"unknown key cuppe.{unknown[0]}; expected some of {sorted(_CUPPE_KEYS)}", unknown[0]
        )
    elev = section.get("elevator_values", [128, 132])
    if (
        not isinstance(elev, list)
        or len(elev) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 255 for v in elev)
    ):
        raise MapFormatError(
            path, f"cuppe.elevator_values must be [lowest, highest] pixel values, got {_short(elev)}", elev
        )
    values = PixelValues(
        cup=_pixel_value(path, "cup_value", section.get("cup_value", 150)),
        station=_pixel_value(path, "station_value", section.get("station_value", 100)),
        elevator_min=int(elev[0]),
        elevator_max=int(elev[1]),
    )
    cups = _points(path, "cups", section["cups"]) if "cups" in section else None
    stations = _points(path, "stations", section["stations"]) if "stations" in section else None
    start = section.get("start")
    start_m: tuple[float, float] | None = None
    start_index: int | None = None
    if start is not None:
        if isinstance(start, int) and not isinstance(start, bool):
            start_index = start
        else:
            pt = _points(path, "start", [start]) if isinstance(start, list) else None
            if pt is None:
                raise MapFormatError(path, f"cuppe.start must be a station index or [x, y], got {_short(start)}", start)
            start_m = (float(pt[0, 0]), float(pt[0, 1]))

    image_path = doc["image"] if os.path.isabs(doc["image"]) else os.path.join(os.path.dirname(path), doc["image"])
    img = _read_image(image_path)
    if negate:
        p = img.astype(np.float64) / 255.0
    else:
        p = (255.0 - img.astype(np.float64)) / 255.0
    free = p < fre if mode != "raw" else img == 0
    grid = grid_from_image(
        img,
        free=free,
        values=values,
        resolution_m_per_px=res,
        origin_m=(ox, oy),
        cups_m=cups,
        stations_m=stations,
        start_m=start_m,
        source=path,
    )
    if start_index is not None:
        if not 0 <= start_index < len(grid.stations_m):
            raise MapFormatError(
                path,
                f"cuppe.start {start_index} is not a station index (the map has {len(grid.stations_m)} stations)",
                start_index,
            )
        st = grid.stations_m[start_index]
        object.__setattr__(grid, "start_m", (float(st[0]), float(st[1])))
        object.__setattr__(grid, "start_station", start_index)
    return grid


def _read_image(path: str) -> npt.NDArray[np.uint8]:
    if path.lower().endswith((".pgm", ".pnm")):
        return read_pgm(path)
    _read_bytes(path)  # the same errors for missing, directory, empty
    try:
        img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    except cv2.error as exc:  # a header promising more than CV_IO_MAX_IMAGE_PIXELS, ...
        raise MapFormatError(path, f"OpenCV cannot read it: {exc.err}") from None
    if img is None:
        raise MapFormatError(path, "not an image that OpenCV can read (expected PGM or PNG)")
    if img.dtype != np.uint8:
        raise MapFormatError(path, f"{img.dtype} pixels are not supported: expected 8-bit grey", str(img.dtype))
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2GRAY if img.shape[2] == 4 else cv2.COLOR_BGR2GRAY)
    return np.asarray(img, dtype=np.uint8)


def bundled_maps() -> list[str]:
    """Names of the maps bundled with Cupp-E (the package ``cuppe_maps``, the ``maps/`` folder of
    the source tree); empty where that package is not installed."""
    try:
        import cuppe_maps
    except ImportError:  # planners/ copied on its own
        return []
    names: list[str] = cuppe_maps.names()
    return names


def _is_bare_name(p: str) -> bool:
    return not os.path.exists(p) and os.sep not in p and "/" not in p and "." not in os.path.basename(p)


def resolve_map(path: str | os.PathLike[str]) -> str:
    """The file a map argument names: ``path`` itself, or, for the bare name of a bundled map
    (no folder, no suffix, and no such file here), that map's YAML sidecar. ``cuppe``'s ``--map``
    and :func:`load_map` both take these names.

    >>> resolve_map("maps/other.pgm")
    'maps/other.pgm'
    >>> os.path.basename(resolve_map("institute"))
    'institute.yaml'
    """
    p = os.fspath(path)
    if _is_bare_name(p) and p in bundled_maps():
        import cuppe_maps

        return str(cuppe_maps.bundled(p))
    return p


def load_map(path: str | os.PathLike[str], *, resolution_m_per_px: float | None = None) -> GridMap:
    """Load a map from a ``.yaml`` sidecar (ROS map_server keys plus ``cuppe:``), a bare PGM, or
    the name of a bundled map (``load_map("institute")``, see :func:`resolve_map`).

    A bare PGM uses the assignment's pixel values and 10 px per metre (``resolution_m_per_px``
    overrides the scale of a bare PGM). Raises :class:`MapFormatError` for unreadable files and
    :class:`MapContentError` for a map without free floor or without a station.
    """
    p = resolve_map(path)
    if _is_bare_name(p):
        names = ", ".join(bundled_maps()) or "none installed"
        raise MapFormatError(p, f"no such file, nor the name of a bundled map ({names})", p)
    if resolution_m_per_px is not None:
        positive_number("resolution_m_per_px", resolution_m_per_px, "a positive number of metres per pixel")
    if Path(p).suffix.lower() in (".yaml", ".yml"):
        grid = _load_yaml(p)
    else:
        img = read_pgm(p)
        grid = grid_from_image(
            img,
            resolution_m_per_px=resolution_m_per_px if resolution_m_per_px is not None else DEFAULT_RESOLUTION_M_PER_PX,
            source=p,
        )
    check_plannable(grid)
    return grid


def map_files(path: str | os.PathLike[str]) -> list[str]:
    """The files a map is made of: the ``.yaml`` and its image, or the bare image.

    For logs that carry their map (the paths as given; a missing file raises :class:`MapFormatError`)."""
    p = resolve_map(path)
    if Path(p).suffix.lower() not in (".yaml", ".yml"):
        return [p]
    doc = _yaml_doc(p)
    image = doc.get("image") if isinstance(doc, dict) else None
    if not isinstance(image, str):
        raise MapFormatError(p, "no image: key", image)
    return [p, image if os.path.isabs(image) else os.path.join(os.path.dirname(p), image)]


def check_plannable(grid: GridMap) -> None:
    """Raise :class:`MapContentError` when a map has no free floor or no station."""
    if not grid.free.any():
        raise MapContentError(grid.source, "no free floor: every pixel is wall", 0)
    if len(grid.stations_m) == 0:
        raise MapContentError(grid.source, "no unload station (pixel value 100, or cuppe.stations in the YAML)", 0)
