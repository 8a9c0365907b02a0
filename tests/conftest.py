"""Shared test maps: tiny hand-made buildings at the assignment's scale (10 px per metre).

Every map is a grey image in the assignment's pixel values (0 wall, 255 free, 100 station,
150 cup), built with numpy so that the expected geometry can be worked out by hand. With the
default robot radius of 0.4 m the robot needs k = 4 free pixels on every side of its centre
pixel, so the configuration space of a room is the room shrunk by 0.4 m on every side.

=============  =======================================================================
square         a 4 x 4 m room (pixels 10..49 of a 60 x 60 image); station at (30, 30)
l_shape        an L: a 2 x 6 m arm (cols 10..29, rows 10..69) and a 6 x 2 m arm (cols
               10..69, rows 50..69) of an 80 x 80 image; station at (20, 60)
pillar         a 6 x 6 m room (pixels 10..69 of 80 x 80) with a 1 x 1 m pillar (pixels
               35..44) in the middle; station at (20, 20)
two_rooms      two 4 x 4 m rooms (cols 10..49 and 60..99, rows 10..49 of 60 x 110)
               joined by a 1 m door (rows 25..34) through a 1 m wall; station at (30, 30)
=============  =======================================================================

Pixel positions are (col, row). ``CUPPE_ZENOH_ENDPOINT`` is set to a free port of the run's own
(unless it is set already), so that no test depends on tcp/127.0.0.1:7447 being free. The hypothesis settings are deterministic (``derandomize``) and
keep no example database, so a run writes nothing outside ``tests/``; ``HYPOTHESIS_PROFILE=explore``
draws fresh random examples instead.

Tests marked ``c_parts`` need the planners' C parts (:mod:`planners._native`). Where they were not
built they fail, saying so, unless no C compiler can be found to build them: then they are
skipped, and the reason names the compiler that is missing. There, the ``cuppe`` commands that
the tests run would also warn that the C parts are missing; the warning is said once here, into
a cache folder of the session, so that no test sees it and the user's cache stays untouched.
"""

from __future__ import annotations

import io
import os
import shlex
import shutil
import socket
import subprocess
import sysconfig
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import HealthCheck, settings

from planners.maps import GridMap, grid_from_image, write_pgm
from planners.pipeline import Plan


def _free_loopback_endpoint() -> str:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


# The default endpoint of every command the tests start (cuppe_runtime.bus_defaults): a free port
# of this run's own, not tcp/127.0.0.1:7447, which another program (or another test run) may hold,
# and which a `cuppe mission` of the tests would otherwise take when it is free.
os.environ.setdefault("CUPPE_ZENOH_ENDPOINT", _free_loopback_endpoint())

settings.register_profile(
    "cuppe",
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "explore",
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "cuppe"))


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "c_parts: needs the planners' C parts; skipped only where no C compiler is found"
    )
    from planners import _native

    if not _native.BUILT:
        from cuppe_runtime.cli import _c_parts

        os.environ["XDG_CACHE_HOME"] = _SESSION_CACHE[0] = tempfile.mkdtemp(prefix="cuppe-test-cache-")
        _c_parts.warn_once(io.StringIO())


def pytest_unconfigure(config: pytest.Config) -> None:
    if _SESSION_CACHE[0]:
        shutil.rmtree(_SESSION_CACHE[0], ignore_errors=True)


_SESSION_CACHE: list[str] = [""]


def no_c_compiler() -> str | None:
    """Why no C compiler can build the C parts here (None when one compiles a C file).

    The compiler is the one setuptools takes on a POSIX system: ``$CC``, else the one Python was
    built with (sysconfig ``CC``). With ``CC=false`` the install succeeds without the C parts.
    """
    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    where = "$CC" if os.environ.get("CC") else "the compiler Python was built with"
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "probe.c"
        src.write_text("int probe(void) { return 0; }\n")
        try:
            done = subprocess.run(
                [*shlex.split(cc), "-c", str(src), "-o", str(Path(tmp) / "probe.o")],
                capture_output=True,
                timeout=120,
                check=False,
            )
        except (OSError, ValueError):
            return f"no C compiler: {cc!r} ({where}) cannot be run"
    if done.returncode != 0:
        return f"no C compiler: {cc!r} ({where}) does not compile a C file (exit status {done.returncode})"
    return None


_NO_COMPILER: list[str | None] = []


def pytest_runtest_setup(item: pytest.Item) -> None:
    if item.get_closest_marker("c_parts") is None:
        return
    from planners import _native

    if _native.BUILT:
        return
    if not _NO_COMPILER:
        _NO_COMPILER.append(no_c_compiler())
    if _NO_COMPILER[0] is not None:
        pytest.skip(f"the planners' C parts are not built, and cannot be here: {_NO_COMPILER[0]}")


Image = npt.NDArray[np.uint8]

WALL, FREE, STATION, CUP = 0, 255, 100, 150


def square_image() -> Image:
    img = np.zeros((60, 60), np.uint8)
    img[10:50, 10:50] = FREE
    img[30, 30] = STATION
    return img


def l_shape_image() -> Image:
    img = np.zeros((80, 80), np.uint8)
    img[10:70, 10:30] = FREE
    img[50:70, 10:70] = FREE
    img[60, 20] = STATION
    return img


def pillar_image() -> Image:
    img = np.zeros((80, 80), np.uint8)
    img[10:70, 10:70] = FREE
    img[35:45, 35:45] = WALL
    img[20, 20] = STATION
    return img


def two_rooms_image() -> Image:
    img = np.zeros((60, 110), np.uint8)
    img[10:50, 10:50] = FREE
    img[10:50, 60:100] = FREE
    img[25:35, 50:60] = FREE  # the door: 1 m wide, through the 1 m wall
    img[30, 30] = STATION
    return img


@pytest.fixture
def square_img() -> Image:
    return square_image()


@pytest.fixture
def l_shape_img() -> Image:
    return l_shape_image()


@pytest.fixture
def pillar_img() -> Image:
    return pillar_image()


@pytest.fixture
def two_rooms_img() -> Image:
    return two_rooms_image()


@pytest.fixture
def square() -> GridMap:
    return grid_from_image(square_image(), source="square.pgm")


@pytest.fixture
def l_shape() -> GridMap:
    return grid_from_image(l_shape_image(), source="l_shape.pgm")


@pytest.fixture
def pillar() -> GridMap:
    return grid_from_image(pillar_image(), source="pillar.pgm")


@pytest.fixture
def two_rooms() -> GridMap:
    return grid_from_image(two_rooms_image(), source="two_rooms.pgm")


@pytest.fixture
def write_map(tmp_path: Path) -> Callable[..., Path]:
    """Write an image as a PGM under ``tmp_path`` and return its path."""

    def write(img: Image, name: str = "map.pgm") -> Path:
        path = tmp_path / name
        write_pgm(path, img, "test map")
        return path

    return write


@pytest.fixture(scope="session")
def institute_plan() -> Plan:
    """The plan of the bundled institute map: computed once for the whole session."""
    import cuppe_maps
    from planners.maps import load_map
    from planners.pipeline import plan

    return plan(load_map(cuppe_maps.bundled()))
