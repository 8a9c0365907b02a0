"""planners.buildings: seeded synthetic buildings in the assignment's pixel format."""

from __future__ import annotations

import re

import numpy as np
import pytest

from planners.buildings import MIN_HEIGHT_PX, MIN_WIDTH_PX, generate_building
from planners.errors import ParameterError
from planners.maps import grid_from_image, read_pgm
from planners.pipeline import plan

# wall, the label glyphs, the stations, the elevators, cups, stair glyphs, grey specks, floor noise
ALLOWED = {0, 60, 100, 130, 150, 180, *range(200, 256)}


def test_deterministic() -> None:
    a = generate_building(400, 200, cups=20, seed=3)
    b = generate_building(400, 200, cups=20, seed=3)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, generate_building(400, 200, cups=20, seed=4))


def test_size_and_values() -> None:
    img = generate_building(600, 300, cups=40, seed=1)
    assert img.shape == (300, 600)
    assert img.dtype == np.uint8
    assert set(np.unique(img).tolist()) <= ALLOWED
    assert (img[:5] == 0).all() and (img[:, :5] == 0).all()  # the margin is wall


def test_two_stations_in_the_canteen() -> None:
    g = grid_from_image(generate_building(600, 300, cups=40, seed=1))
    assert len(g.stations_m) == 2
    # 3 x 3 px by the canteen's west wall: cols 16..18 behind the 5 px margin and the 3 px wall
    assert g.stations_m[:, 0].tolist() == pytest.approx([1.75, 1.75])


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_cup_count(seed: int) -> None:
    assert int((generate_building(400, 200, cups=30, seed=seed) == 150).sum()) == 30


def test_cup_count_seed_52() -> None:
    assert int((generate_building(400, 200, cups=30, seed=52) == 150).sum()) == 30


def test_no_cups() -> None:
    assert not (generate_building(400, 200, cups=0, seed=0) == 150).any()


def test_bundled_map_is_this_generator() -> None:
    import cuppe_maps

    pgm = cuppe_maps.bundled().with_suffix(".pgm")
    np.testing.assert_array_equal(read_pgm(pgm), generate_building(1500, 800, cups=150, seed=2012))


def test_small_building_plans() -> None:
    img = generate_building(MIN_WIDTH_PX, MIN_HEIGHT_PX, cups=20, seed=2)
    p = plan(grid_from_image(img))
    st = p.stats()
    assert st["cells"] > 1
    assert st["cups_total"] == 20
    assert st["cells_unconnected"] == 0
    # two cups each in the closed room and in the room behind the narrow door
    assert st["cups_unreachable"] >= 4
    assert st["unreachable_regions"] >= 2


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"width_px": MIN_WIDTH_PX - 1}, f"width_px must be an integer >= {MIN_WIDTH_PX}, got {MIN_WIDTH_PX - 1}"),
        ({"height_px": 100}, f"height_px must be an integer >= {MIN_HEIGHT_PX}, got 100"),
        ({"width_px": 400.0}, "width_px must be an integer >= 400, got 400.0"),
        ({"cups": -1}, "cups must be an integer >= 0, got -1"),
        ({"seed": -1}, "seed must be an integer >= 0, got -1"),
        ({"seed": True}, "seed must be an integer >= 0, got True"),
    ],
)
def test_bad_arguments(kwargs: dict[str, object], message: str) -> None:
    args = {"width_px": 400, "height_px": 200, "cups": 10, "seed": 0, **kwargs}
    with pytest.raises(ParameterError, match=re.escape(message)):
        generate_building(args.pop("width_px"), args.pop("height_px"), **args)  # type: ignore[arg-type]
