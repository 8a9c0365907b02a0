"""Fuzzing the map readers: whatever the bytes, a reader returns a map or raises a
:class:`~planners.errors.MapError` whose one-line message starts with the file at fault.

The readers: :func:`read_pgm`, :func:`load_map` (bare PGM and YAML sidecar, with the image the
YAML names) and :func:`map_files`. Inputs: random bytes and text; PGM files with valid headers
(P2/P5, any maxval, 16 bit, sizes up to 10**12 pixels, numbers of thousands of digits) and
bodies cut, flipped or padded; YAML documents with wrong types, missing keys, NaN, negative
resolutions and images that are missing, a directory, empty, not an image or a PNG whose header
promises more pixels than OpenCV reads. The exact regressions at the end are the smallest inputs
the fuzzing found.
"""

from __future__ import annotations

import os
import re
import struct
import tracemalloc
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.errors import MapError, MapFormatError
from planners.maps import GridMap, load_map, map_files, read_pgm, write_pgm


def room() -> np.ndarray:
    """A 12 x 12 image: a room (pixels 2..9) with a station at (5, 5) and a cup at (3, 3)."""
    img = np.zeros((12, 12), np.uint8)
    img[2:10, 2:10] = 255
    img[5, 5] = 100
    img[3, 3] = 150
    return img


def png(width: int, height: int, *, depth: int = 8, colour: int = 0, rows: bytes = b"\x00\xff") -> bytes:
    """A PNG whose header says ``width`` x ``height`` and whose data is ``rows`` (deflated)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b"")


def outcome(call: Callable[[], Any], *paths: object) -> Any:
    """``call()``, or the :class:`MapError` it raised, checked to be one line opening with one of ``paths``."""
    try:
        return call()
    except MapError as exc:
        text = str(exc)
        assert exc.path in {str(p) for p in paths}, f"{text!r} names {exc.path!r}, expected one of {paths}"
        assert text.startswith(f"{exc.path}: ") and "\n" not in text, text
        return exc


# --------------------------------------------------------------------------- PGM

NUMBERS = st.one_of(
    st.integers(0, 40),
    st.sampled_from([255, 256, 65535, 65536, 2**31, 2**63, 2**64]),
    st.integers(0, 10**30),
)
"""Header numbers: small, at the limits, and far beyond any image."""

NUMBER_TOKENS = st.one_of(
    NUMBERS.map(lambda n: str(n).encode()),
    st.integers(4200, 6000).map(lambda k: b"9" * k),  # longer than int() converts by default
    st.sampled_from([b"-1", b"+3", b"1e3", b"0x10", b"abc", b"\xff", b""]),
)
SEPARATORS = st.sampled_from([b" ", b"\n", b"\t", b"\r\n", b"\n# a comment\n", b" #\n", b"#"])


@st.composite
def pgm_files(draw: st.DrawFn) -> bytes:
    """A PGM with a (mostly) valid header and a body of about the right size, then mutated."""
    magic = draw(st.sampled_from([b"P5", b"P2", b"P5", b"P2", b"P6", b"P1", b"P"]))
    if draw(st.booleans()):
        width, height, maxval = (
            str(draw(v)).encode()
            for v in (st.integers(1, 12), st.integers(1, 12), st.sampled_from([1, 7, 100, 255, 256, 65535]))
        )
    else:
        width, height, maxval = (draw(NUMBER_TOKENS) for _ in range(3))
    head = (
        magic
        + b"".join(draw(SEPARATORS) + t for t in (width, height, maxval))
        + draw(st.sampled_from([b"\n", b" ", b"\r\n", b""]))
    )
    npx = int(width) * int(height) if width.isdigit() and height.isdigit() and len(width) + len(height) < 12 else 16
    npx = min(npx, 400)
    top = int(maxval) if maxval.isdigit() and len(maxval) < 6 else 255
    if magic == b"P2":
        values = draw(
            st.lists(st.one_of(st.integers(0, max(top, 1)), st.integers(-3, 70000)), min_size=npx, max_size=npx)
        )
        body = b" ".join(str(v).encode() for v in values) + b"\n"
    else:
        body = draw(st.binary(min_size=npx * (2 if top > 255 else 1), max_size=npx * 2))
    data = bytearray(head + body)
    for _ in range(draw(st.integers(0, 3))):  # mutations: cut, flip, insert
        kind = draw(st.sampled_from(["cut", "flip", "insert"]))
        at = draw(st.integers(0, len(data)))
        if kind == "cut":
            del data[at:]
        elif kind == "flip" and at < len(data):
            data[at] ^= 1 << draw(st.integers(0, 7))
        else:
            data[at:at] = draw(st.binary(min_size=1, max_size=8))
    return bytes(data)


@settings(max_examples=400)
@given(data=st.one_of(st.binary(max_size=200), pgm_files()))
def test_a_pgm_reads_or_is_a_map_error_naming_the_file(map_folder: Path, data: bytes) -> None:
    path = map_folder / "fuzz.pgm"
    path.write_bytes(data)
    img = outcome(lambda: read_pgm(path), path)
    if not isinstance(img, MapError):
        assert img.dtype == np.uint8 and img.ndim == 2 and img.size > 0
    grid = outcome(lambda: load_map(path), path)
    assert isinstance(grid, (GridMap, MapError))
    assert isinstance(img, MapError) <= isinstance(grid, MapError)


@settings(max_examples=60)
@given(
    magic=st.sampled_from([b"P5", b"P2"]),
    width=st.integers(1, 10**12),
    height=st.integers(1, 10**12),
    maxval=st.sampled_from([1, 255]),
    body=st.binary(max_size=64),
)
def test_huge_declared_sizes_fail_without_allocating(
    map_folder: Path, magic: bytes, width: int, height: int, maxval: int, body: bytes
) -> None:
    path = map_folder / "huge.pgm"
    path.write_bytes(magic + f"\n{width} {height}\n{maxval}\n".encode() + body)
    tracemalloc.start()
    try:
        got = outcome(lambda: read_pgm(path), path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1 << 20, f"{peak} bytes allocated for a {len(body)}-byte body"
    if width * height > len(body):
        assert isinstance(got, MapFormatError) and "truncated PGM raster" in str(got)


# --------------------------------------------------------------------------- YAML

IMAGES = {
    "im.pgm": None,
    "im.png": None,
    "empty.pgm": b"",
    "empty.png": b"",
    "text.png": b"not an image\n",
    "deep16.png": None,
    "huge.png": png(40000, 40000),  # more pixels than OpenCV decodes
    "short.png": png(300, 300),
    "bad.pgm": b"P5\n9 9\n255\n\x00",
}
"""The images a fuzzed YAML may name, besides a directory ("sub"), a missing file and itself."""


@pytest.fixture(scope="module")
def map_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("maps")
    (folder / "sub").mkdir()
    for name, content in IMAGES.items():
        if isinstance(content, bytes):
            (folder / name).write_bytes(content)
    write_pgm(folder / "im.pgm", room())
    cv2.imwrite(str(folder / "im.png"), room())
    cv2.imwrite(str(folder / "deep16.png"), room().astype(np.uint16) * 257)
    return folder


IMAGE_NAMES = st.one_of(
    st.sampled_from(
        [
            *IMAGES,
            "sub",
            "sub/",
            "missing.pgm",
            "missing.png",
            "map.yaml",
            ".",
            "",
            "/",
            "/nonexistent/m.pgm",
            "/dev/zero",
            "/dev/null",
        ]
    ),
    st.text(max_size=12),
)
WEIRD = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-(2**70), 2**70),
        st.floats(allow_nan=True, allow_infinity=True),
        st.text(max_size=8),
        st.sampled_from([0.1, -0.1, 0, 1e-300, 1e300, "0.1", [0, 0, 0], [0, 0], 128, 255, "trinary", "raw", "scale"]),
    ),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)),
    max_leaves=8,
)
CUPPE = st.fixed_dictionaries(
    {},
    optional={
        "cup_value": WEIRD,
        "station_value": WEIRD,
        "elevator_values": st.one_of(WEIRD, st.lists(st.integers(-1, 256), max_size=3)),
        "stations": st.one_of(WEIRD, st.lists(st.lists(st.floats(allow_nan=True), max_size=3), max_size=3)),
        "cups": st.one_of(WEIRD, st.lists(st.lists(st.floats(-10, 10), min_size=2, max_size=2), max_size=3)),
        "start": st.one_of(WEIRD, st.integers(-2, 3)),
    },
)
MAP_DOCS = st.fixed_dictionaries(
    {},
    optional={
        "image": st.one_of(IMAGE_NAMES, WEIRD),
        "resolution": st.one_of(st.floats(allow_nan=True, allow_infinity=True), WEIRD),
        "origin": st.one_of(st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4), WEIRD),
        "negate": WEIRD,
        "occupied_thresh": st.one_of(st.floats(-1, 2), WEIRD),
        "free_thresh": st.one_of(st.floats(-1, 2), WEIRD),
        "mode": WEIRD,
        "cuppe": st.one_of(CUPPE, WEIRD),
        "unknown": WEIRD,
    },
)
"""map_server documents: each key present or not, with a plausible or a weird value."""


def write_doc(folder: Path, text: bytes) -> tuple[Path, list[object]]:
    """Write ``map.yaml``; return it and the files an error may name (it and its image)."""
    path = folder / "map.yaml"
    path.write_bytes(text)
    names: list[object] = [path]
    try:
        doc = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except (yaml.YAMLError, ValueError, RecursionError):
        doc = None
    if isinstance(doc, dict) and isinstance(doc.get("image"), str):
        names.append(os.path.join(folder, doc["image"]))
    return path, names


@settings(max_examples=250)
@given(doc=st.one_of(MAP_DOCS, MAP_DOCS.map(lambda d: {"image": "im.pgm", "resolution": 0.1, **d}), WEIRD))
def test_a_yaml_map_loads_or_is_a_map_error_naming_the_file(map_folder: Path, doc: Any) -> None:
    path, names = write_doc(map_folder, yaml.safe_dump(doc, allow_unicode=True).encode())
    grid = outcome(lambda: load_map(path), *names)
    assert isinstance(grid, (GridMap, MapError))
    files = outcome(lambda: map_files(path), path)
    assert isinstance(files, (list, MapError))


@settings(max_examples=150)
@given(
    text=st.one_of(
        st.binary(max_size=80), st.text(max_size=80).map(str.encode), st.integers(1, 3000).map(lambda n: b"[" * n)
    )
)
def test_random_yaml_bytes_are_a_map_error_naming_the_file(map_folder: Path, text: bytes) -> None:
    path, names = write_doc(map_folder, text)
    outcome(lambda: load_map(path), *names)
    outcome(lambda: map_files(path), path)


# --------------------------------------------------------------------------- found by the fuzzing


def test_a_header_number_of_thousands_of_digits_is_a_format_error(tmp_path: Path) -> None:
    path = tmp_path / "long.pgm"
    path.write_bytes(b"P5 " + b"9" * 4301 + b" 1 255\n\x00")  # int() refuses more than 4300 digits
    with pytest.raises(
        MapFormatError, match=re.escape(f"{path}: PGM header number 999999999999999999... is too large (4301 digits)")
    ):
        read_pgm(path)


def test_a_png_with_more_pixels_than_opencv_reads_is_a_format_error(tmp_path: Path) -> None:
    (tmp_path / "huge.png").write_bytes(png(40000, 40000))
    path = tmp_path / "map.yaml"
    path.write_text("image: huge.png\nresolution: 0.1\n")
    with pytest.raises(
        MapFormatError,
        match=re.escape(f"{tmp_path / 'huge.png'}: OpenCV cannot read it: pixels <= CV_IO_MAX_IMAGE_PIXELS"),
    ):
        load_map(path)


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        (b"image: \xff\n", "not valid YAML: unacceptable character #x00ff: invalid leading UTF-8 octet"),
        (b"[" * 3000, "not valid YAML: while increasing flow level"),  # was a RecursionError
    ],
)
def test_map_files_of_an_undecodable_yaml_is_a_format_error(tmp_path: Path, text: bytes, problem: str) -> None:
    path = tmp_path / "map.yaml"
    path.write_bytes(text)
    with pytest.raises(MapFormatError, match=re.escape(f"{path}: {problem}")):
        map_files(path)


@pytest.mark.timeout(20)
def test_deep_nesting_is_refused_at_once(tmp_path: Path) -> None:
    path = tmp_path / "map.yaml"
    path.write_bytes(b"[" * 30000)  # the pure-Python scanner took minutes: quadratic in the depth
    with pytest.raises(MapFormatError, match=re.escape(f"{path}: not valid YAML: while increasing flow level")):
        load_map(path)


def alias_bomb(levels: int) -> str:
    """A YAML list of 10**levels ones in a few hundred bytes: each level is ten aliases of the last."""
    first = "&l0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"
    rest = [f"&l{i} [" + ", ".join([f"*l{i - 1}"] * 10) + "]" for i in range(1, levels)]
    return "[" + ", ".join([first, *rest]) + "]"


@pytest.mark.timeout(20)
@pytest.mark.parametrize(
    ("key", "text", "problem"),
    [
        ("origin", "origin: BOMB", "origin must be [x, y, yaw], got [[1, 1, 1, 1, 1, 1, 1, 1, ...], [[1, 1, 1,"),
        ("negate", "negate: BOMB", "negate must be 0 or 1, got [[1, 1, 1, 1, 1, 1, 1, 1, ...], [[1, 1, 1,"),
        ("cups", "cuppe:\n  cups: BOMB", "cuppe.cups must be a list of [x, y] pairs in metres, got [[1, 1,"),
        (
            "recursive",
            "cuppe:\n  stations: &r [*r, *r]",
            "cuppe.stations must be a list of [x, y] pairs in metres, got [[[[...], [...]],",
        ),
    ],
)
def test_yaml_aliases_do_not_blow_up_the_message(tmp_path: Path, key: str, text: str, problem: str) -> None:
    # The messages were the full repr of 10**9 ones (and numpy walked them all): hours and
    # gigabytes for a 400-byte file; a recursive alias was a RecursionError.
    write_pgm(tmp_path / "im.pgm", room())
    path = tmp_path / "map.yaml"
    path.write_text("image: im.pgm\nresolution: 0.1\n" + text.replace("BOMB", alias_bomb(9)) + "\n")
    with pytest.raises(MapFormatError, match=re.escape(f"{path}: {problem}")):
        load_map(path)


@pytest.mark.timeout(20)
def test_a_device_is_not_read_until_memory_runs_out(tmp_path: Path) -> None:
    with pytest.raises(
        MapFormatError, match=re.escape("/dev/zero: is not a regular file (a device?), expected a map file")
    ):
        read_pgm("/dev/zero")
    path = tmp_path / "map.yaml"
    path.write_text("image: /dev/zero\nresolution: 0.1\n")
    with pytest.raises(MapFormatError, match=re.escape("/dev/zero: is not a regular file")):
        load_map(path)
