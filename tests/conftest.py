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
"""

from __future__ import annotations

import os
import socket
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
