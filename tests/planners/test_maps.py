"""planners.maps: PGM and YAML reading, pixel classes, the world frame, line of sight."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.errors import MapContentError, MapFormatError, ParameterError, PlannerError
from planners.maps import GridMap, PixelValues, grid_from_image, load_map, read_pgm, write_pgm


def write_bytes(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def room_with_station() -> np.ndarray:
    """A 30 x 30 image: a 2 x 2 m room (pixels 5..24), a station at (15, 15), a cup at (10, 10)."""
    img = np.zeros((30, 30), np.uint8)
    img[5:25, 5:25] = 255
    img[15, 15] = 100
    img[10, 10] = 150
    return img


def write_yaml(tmp_path: Path, text: str, *, image: np.ndarray | None = None) -> Path:
    write_pgm(tmp_path / "im.pgm", room_with_station() if image is None else image)
    path = tmp_path / "map.yaml"
    path.write_text(text)
    return path


# --------------------------------------------------------------------------- PGM


class TestReadPgm:
    def test_p5_round_trip(self, tmp_path: Path) -> None:
        img = np.arange(12, dtype=np.uint8).reshape(3, 4) * 20
        write_pgm(tmp_path / "a.pgm", img, "two\nlines")
        data = (tmp_path / "a.pgm").read_bytes()
        assert data.startswith(b"P5\n# two\n# lines\n4 3\n255\n")
        assert len(data) == len(b"P5\n# two\n# lines\n4 3\n255\n") + 12
        out = read_pgm(tmp_path / "a.pgm")
        assert out.dtype == np.uint8
        assert out.shape == (3, 4)
        np.testing.assert_array_equal(out, img)

    def test_p2_with_comment(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "a.pgm", b"P2\n# made by hand\n3 2\n255\n0 1 2\n3 4 255\n")
        assert read_pgm(p).tolist() == [[0, 1, 2], [3, 4, 255]]

    def test_p2_and_p5_agree(self, tmp_path: Path) -> None:
        img = room_with_station()
        write_pgm(tmp_path / "a.pgm", img)
        text = "P2\n30 30\n255\n" + "\n".join(" ".join(str(v) for v in row) for row in img) + "\n"
        (tmp_path / "b.pgm").write_text(text)
        np.testing.assert_array_equal(read_pgm(tmp_path / "a.pgm"), read_pgm(tmp_path / "b.pgm"))

    def test_small_maxval_is_rescaled_to_255(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "a.pgm", b"P2\n3 1\n1\n0 1 0\n")
        assert read_pgm(p).tolist() == [[0, 255, 0]]

    def test_missing_file(self, tmp_path: Path) -> None:
        path = tmp_path / "nope.pgm"
        with pytest.raises(MapFormatError, match=re.escape(f"{path}: no such file")):
            read_pgm(path)

    def test_directory(self, tmp_path: Path) -> None:
        with pytest.raises(MapFormatError, match=re.escape(f"{tmp_path}: is a directory")):
            read_pgm(tmp_path)

    def test_empty_file(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "empty.pgm", b"")
        with pytest.raises(MapFormatError, match=re.escape(f"{p}: empty file")):
            read_pgm(p)

    def test_not_a_pgm(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "colour.pgm", b"P6\n2 2\n255\n" + bytes(12))
        with pytest.raises(MapFormatError, match=re.escape(f"{p}: not a PGM image: magic b'P6'")) as exc:
            read_pgm(p)
        assert exc.value.path == str(p)
        assert exc.value.value == b"P6"

    def test_png_is_not_a_pgm(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "map.pgm", b"\x89PNG\r\n\x1a\n" + bytes(20))
        with pytest.raises(MapFormatError, match="not a PGM image"):
            read_pgm(p)

    def test_truncated_p5(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "t.pgm", b"P5\n4 4\n255\n" + bytes(10))
        with pytest.raises(MapFormatError, match=re.escape(f"{p}: truncated PGM raster: 10 of 16 bytes (4 x 4)")):
            read_pgm(p)

    def test_truncated_p2(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "t.pgm", b"P2\n4 4\n255\n" + b"0 " * 10)
        with pytest.raises(MapFormatError, match=re.escape(f"{p}: truncated PGM raster: 10 of 16 values (4 x 4)")):
            read_pgm(p)

    def test_truncated_header(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "t.pgm", b"P5\n4 ")
        with pytest.raises(MapFormatError, match=re.escape(f"{p}: truncated or malformed PGM header")):
            read_pgm(p)

    def test_16_bit_is_refused(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "deep.pgm", b"P5\n2 2\n65535\n" + bytes(8))
        with pytest.raises(MapFormatError, match=re.escape(f"{p}: 16-bit PGM (maxval 65535) is not supported")) as exc:
            read_pgm(p)
        assert exc.value.value == 65535

    def test_maxval_out_of_range(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "m.pgm", b"P5\n1 1\n0\n\x00")
        with pytest.raises(MapFormatError, match="PGM maxval 0 is out of range 1..65535"):
            read_pgm(p)

    def test_empty_size(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "z.pgm", b"P5\n0 4\n255\n")
        with pytest.raises(MapFormatError, match=re.escape("PGM size 0 x 4 is empty")):
            read_pgm(p)

    def test_p2_non_number(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "f.pgm", b"P2\n2 1\n255\n1 2.5\n")
        with pytest.raises(MapFormatError, match=re.escape(f"{p}: plain PGM raster holds a non-number")):
            read_pgm(p)

    def test_p2_value_above_maxval(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "v.pgm", b"P2\n2 1\n255\n1 300\n")
        with pytest.raises(MapFormatError, match="plain PGM value 300 exceeds maxval 255"):
            read_pgm(p)

    def test_p2_negative_value_is_named(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "n.pgm", b"P2\n2 1\n255\n1 -5\n")
        with pytest.raises(MapFormatError, match="plain PGM value -5 "):
            read_pgm(p)

    def test_p2_huge_number_is_a_format_error(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "h.pgm", b"P2\n2 1\n255\n1 99999999999999999999999\n")
        with pytest.raises(MapFormatError, match=re.escape(str(p))):
            read_pgm(p)

    def test_p5_value_above_maxval(self, tmp_path: Path) -> None:
        p = write_bytes(tmp_path / "w.pgm", b"P5\n1 1\n100\n\xc8")
        with pytest.raises(MapFormatError, match="exceeds maxval 100"):
            read_pgm(p)


# --------------------------------------------------------------------------- pixel classes


class TestGridFromImage:
    def test_pixel_classes(self) -> None:
        values = [0, 1, 99, 100, 127, 128, 130, 132, 133, 150, 200, 249, 250, 254, 255]
        img = np.array([values], np.uint8)
        g = grid_from_image(img)
        expected_free = [v in (100, 150) or v >= 250 for v in values]
        assert g.free[0].tolist() == expected_free
        assert g.elevator_px == 3  # 128, 130, 132

    def test_cups_one_per_pixel_in_row_major_order(self) -> None:
        img = np.full((10, 10), 255, np.uint8)
        img[2, 7] = 150
        img[2, 3] = 150
        img[8, 1] = 150
        g = grid_from_image(img)
        # centre of (col, row) with H = 10: ((col + .5) / 10, (10 - row - .5) / 10)
        np.testing.assert_allclose(g.cups_m, [[0.35, 0.75], [0.75, 0.75], [0.15, 0.15]])
        assert g.free[2, 7] and g.free[2, 3]  # a cup pixel is floor

    def test_station_blob_is_one_station_at_its_centre(self) -> None:
        img = np.full((20, 20), 255, np.uint8)
        img[4:7, 10:13] = 100  # a 3 x 3 blob centred on (11, 5)
        img[15, 2] = 100  # a single-pixel station, later in row-major order
        g = grid_from_image(img)
        np.testing.assert_allclose(g.stations_m, [[1.15, 1.45], [0.25, 0.45]])
        assert g.free[4:7, 10:13].all()

    def test_explicit_cups_and_stations_are_appended(self) -> None:
        img = room_with_station()
        g = grid_from_image(img, cups_m=np.array([[1.0, 1.5]]), stations_m=np.array([[2.0, 2.0]]))
        np.testing.assert_allclose(g.cups_m, [[1.05, 1.95], [1.0, 1.5]])
        np.testing.assert_allclose(g.stations_m, [[1.55, 1.45], [2.0, 2.0]])

    def test_custom_values(self) -> None:
        img = np.array([[255, 60, 70, 255]], np.uint8)
        g = grid_from_image(img, values=PixelValues(cup=60, station=70))
        assert g.free[0].tolist() == [True, True, True, True]
        assert len(g.cups_m) == 1 and len(g.stations_m) == 1

    @pytest.mark.parametrize("res", [0, -0.1, float("nan"), float("inf"), "0.1"])
    def test_bad_resolution(self, res: object) -> None:
        with pytest.raises(ParameterError, match=r"resolution must be a positive number of metres per pixel, got "):
            grid_from_image(np.full((4, 4), 255, np.uint8), resolution_m_per_px=res)  # type: ignore[arg-type]

    def test_not_2d(self) -> None:
        with pytest.raises(MapFormatError, match=re.escape("<memory>: expected a 2-D grey image, got shape (2, 2, 3)")):
            grid_from_image(np.zeros((2, 2, 3), np.uint8))


# --------------------------------------------------------------------------- world frame


class TestWorldFrame:
    def grid(self, origin: tuple[float, float] = (0.0, 0.0), res: float = 0.1) -> GridMap:
        return grid_from_image(np.full((10, 20), 255, np.uint8), resolution_m_per_px=res, origin_m=origin)

    def test_lower_left_pixel_centre(self) -> None:
        np.testing.assert_allclose(self.grid().pixel_to_world(0, 9), [[0.05, 0.05]])

    def test_upper_left_and_upper_right(self) -> None:
        g = self.grid()
        np.testing.assert_allclose(g.pixel_to_world([0, 19], [0, 0]), [[0.05, 0.95], [1.95, 0.95]])

    def test_origin_and_resolution(self) -> None:
        g = self.grid(origin=(-5.0, 2.0), res=0.5)
        # (x0 + (col + .5) * res, y0 + (H - row - .5) * res) with H = 10
        np.testing.assert_allclose(g.pixel_to_world(3, 4), [[-5.0 + 3.5 * 0.5, 2.0 + 5.5 * 0.5]])
        assert g.size_m == (10.0, 5.0)

    def test_world_to_pixel_inverts(self) -> None:
        g = self.grid(origin=(1.5, -0.5))
        cols, rows = np.meshgrid(np.arange(20), np.arange(10))
        xy = g.pixel_to_world(cols.ravel(), rows.ravel())
        np.testing.assert_allclose(g.world_to_pixel(xy), np.stack([cols.ravel(), rows.ravel()], axis=1), atol=1e-9)

    def test_world_to_index_is_the_containing_pixel(self) -> None:
        g = self.grid()
        # (0.12, 0.93) lies in the square of pixel (1, 0): x in [0.1, 0.2), y in (0.9, 1.0]
        assert g.world_to_index([0.12, 0.93]).tolist() == [[1, 0]]


class TestLineOfSight:
    def test_open_floor(self) -> None:
        g = grid_from_image(np.full((20, 20), 255, np.uint8))
        assert g.line_of_sight(g.pixel_to_world(2, 2)[0], g.pixel_to_world(17, 15)[0]).tolist() == [True]

    def test_one_pixel_wall_blocks(self) -> None:
        img = np.full((20, 20), 255, np.uint8)
        img[:, 10] = 0
        g = grid_from_image(img)
        a = g.pixel_to_world([5, 5, 3], [10, 2, 2])
        b = g.pixel_to_world([15, 16, 8], [10, 17, 17])
        assert g.line_of_sight(a, b).tolist() == [False, False, True]

    def test_one_point_against_many(self) -> None:
        img = np.full((20, 20), 255, np.uint8)
        img[:, 10] = 0
        g = grid_from_image(img)
        eye = g.pixel_to_world(5, 5)[0]
        assert g.line_of_sight(eye, g.pixel_to_world([8, 12, 2], [18, 5, 0])).tolist() == [True, False, True]

    def test_outside_the_image_is_wall(self) -> None:
        g = grid_from_image(np.full((10, 10), 255, np.uint8))
        assert g.line_of_sight([0.5, 0.5], [1.5, 0.5]).tolist() == [False]

    def test_diagonal_one_pixel_wall_blocks(self) -> None:
        img = np.full((20, 20), 255, np.uint8)
        for i in range(20):
            img[i, i] = 0  # the main diagonal
        g = grid_from_image(img)
        # From below-left to above-right of the wall, through the corner where (9, 9) meets (10, 10).
        a = g.pixel_to_world(9.5 - 3, 9.5 + 3)
        b = g.pixel_to_world(9.5 + 3, 9.5 - 3)
        assert g.line_of_sight(a, b).tolist() == [False]


# --------------------------------------------------------------------------- load_map


class TestLoadPgm:
    def test_bare_pgm(self, write_map: Callable[..., Path], square_img: np.ndarray) -> None:
        path = write_map(square_img)
        g = load_map(path)
        assert g.source == str(path)
        assert g.resolution_m_per_px == 0.1
        assert g.origin_m == (0.0, 0.0)
        assert (g.width_px, g.height_px) == (60, 60)
        assert g.free.sum() == 40 * 40
        np.testing.assert_allclose(g.stations_m, [[3.05, 2.95]])
        assert g.start_m is None

    def test_resolution_override(self, write_map: Callable[..., Path], square_img: np.ndarray) -> None:
        g = load_map(write_map(square_img), resolution_m_per_px=0.05)
        np.testing.assert_allclose(g.stations_m, [[1.525, 1.475]])

    def test_resolution_override_zero(self, write_map: Callable[..., Path], square_img: np.ndarray) -> None:
        with pytest.raises(ParameterError, match="resolution"):
            load_map(write_map(square_img), resolution_m_per_px=0)

    def test_no_free_floor(self, write_map: Callable[..., Path]) -> None:
        path = write_map(np.zeros((10, 10), np.uint8))
        with pytest.raises(MapContentError, match=re.escape(f"{path}: no free floor: every pixel is wall")):
            load_map(path)

    def test_only_noise_is_no_free_floor(self, write_map: Callable[..., Path]) -> None:
        path = write_map(np.full((10, 10), 200, np.uint8))
        with pytest.raises(MapContentError, match="no free floor"):
            load_map(path)

    def test_no_station(self, write_map: Callable[..., Path]) -> None:
        path = write_map(np.full((10, 10), 255, np.uint8))
        with pytest.raises(MapContentError, match=re.escape(f"{path}: no unload station")):
            load_map(path)

    def test_content_errors_are_map_errors(self, write_map: Callable[..., Path]) -> None:
        path = write_map(np.zeros((10, 10), np.uint8))
        with pytest.raises(PlannerError) as exc:
            load_map(path)
        assert isinstance(exc.value, ValueError)
        assert exc.value.path == str(path)  # type: ignore[attr-defined]


class TestLoadYaml:
    def test_minimal(self, tmp_path: Path) -> None:
        path = write_yaml(tmp_path, "image: im.pgm\nresolution: 0.1\n")
        g = load_map(path)
        assert g.source == str(path)
        np.testing.assert_allclose(g.stations_m, [[1.55, 1.45]])
        np.testing.assert_allclose(g.cups_m, [[1.05, 1.95]])
        # map_server default free_thresh 0.196: p = (255 - v) / 255 < 0.196, so v > 205 is free
        assert g.free.sum() == 20 * 20

    def test_origin_shifts_pixels_not_explicit_points(self, tmp_path: Path) -> None:
        path = write_yaml(
            tmp_path,
            "image: im.pgm\nresolution: 0.1\norigin: [-2.5, 1.0, 0.0]\n"
            "cuppe:\n  cups: [[0.0, 0.0]]\n  stations: [[1.0, 2.0]]\n",
        )
        g = load_map(path)
        assert g.origin_m == (-2.5, 1.0)
        np.testing.assert_allclose(g.stations_m, [[-2.5 + 1.55, 1.0 + 1.45], [1.0, 2.0]])
        np.testing.assert_allclose(g.cups_m, [[-2.5 + 1.05, 1.0 + 1.95], [0.0, 0.0]])

    def test_two_element_origin(self, tmp_path: Path) -> None:
        g = load_map(write_yaml(tmp_path, "image: im.pgm\nresolution: 0.1\norigin: [1, 2]\n"))
        assert g.origin_m == (1.0, 2.0)

    def test_start_by_station_index(self, tmp_path: Path) -> None:
        path = write_yaml(tmp_path, "image: im.pgm\nresolution: 0.1\ncuppe:\n  stations: [[1.0, 1.0]]\n  start: 1\n")
        assert load_map(path).start_m == (1.0, 1.0)

    def test_start_by_point(self, tmp_path: Path) -> None:
        path = write_yaml(tmp_path, "image: im.pgm\nresolution: 0.1\ncuppe:\n  start: [1.2, 1.3]\n")
        assert load_map(path).start_m == (1.2, 1.3)

    def test_explicit_stations_without_station_pixels(self, tmp_path: Path) -> None:
        img = room_with_station()
        img[15, 15] = 255
        path = write_yaml(tmp_path, "image: im.pgm\nresolution: 0.1\ncuppe:\n  stations: [[1.5, 1.5]]\n", image=img)
        np.testing.assert_allclose(load_map(path).stations_m, [[1.5, 1.5]])

    def test_custom_pixel_values(self, tmp_path: Path) -> None:
        img = room_with_station()
        img[15, 15] = 255
        img[20, 20] = 77
        path = write_yaml(
            tmp_path, "image: im.pgm\nresolution: 0.1\ncuppe:\n  station_value: 77\n  cup_value: null\n", image=img
        )
        g = load_map(path)
        np.testing.assert_allclose(g.stations_m, [[2.05, 0.95]])
        assert len(g.cups_m) == 0

    def test_negate(self, tmp_path: Path) -> None:
        img = np.full((30, 30), 255, np.uint8)
        img[5:25, 5:25] = 0  # negated: black is free
        img[15, 15] = 100
        g = load_map(write_yaml(tmp_path, "image: im.pgm\nresolution: 0.1\nnegate: 1\n", image=img))
        assert g.free.sum() == 20 * 20

    def test_png_image(self, tmp_path: Path) -> None:
        import cv2

        cv2.imwrite(str(tmp_path / "im.png"), room_with_station())
        (tmp_path / "map.yaml").write_text("image: im.png\nresolution: 0.1\n")
        g = load_map(tmp_path / "map.yaml")
        np.testing.assert_allclose(g.stations_m, [[1.55, 1.45]])

    def test_missing_image_key(self, tmp_path: Path) -> None:
        path = write_yaml(tmp_path, "resolution: 0.1\n")
        with pytest.raises(MapFormatError, match=re.escape(f"{path}: missing key 'image'")):
            load_map(path)

    def test_missing_image_file(self, tmp_path: Path) -> None:
        path = write_yaml(tmp_path, "image: gone.pgm\nresolution: 0.1\n")
        with pytest.raises(MapFormatError, match=re.escape(f"{tmp_path / 'gone.pgm'}: no such file")):
            load_map(path)

    def test_image_not_readable(self, tmp_path: Path) -> None:
        (tmp_path / "im.png").write_bytes(b"garbage")
        (tmp_path / "map.yaml").write_text("image: im.png\nresolution: 0.1\n")
        with pytest.raises(
            MapFormatError, match=re.escape(f"{tmp_path / 'im.png'}: not an image that OpenCV can read")
        ):
            load_map(tmp_path / "map.yaml")

    def test_missing_resolution(self, tmp_path: Path) -> None:
        path = write_yaml(tmp_path, "image: im.pgm\n")
        with pytest.raises(MapFormatError, match=re.escape(f"{path}: missing key 'resolution'")):
            load_map(path)

    @pytest.mark.parametrize(
        ("value", "message"),
        [
            ("0", "resolution must be > 0, got 0"),
            ("-0.1", "resolution must be > 0, got -0.1"),
            ("abc", "resolution must be a number, got 'abc'"),
            (".nan", "resolution must be a number, got nan"),
            ("true", "resolution must be a number, got True"),
        ],
    )
    def test_bad_resolution(self, tmp_path: Path, value: str, message: str) -> None:
        path = write_yaml(tmp_path, f"image: im.pgm\nresolution: {value}\n")
        with pytest.raises(MapFormatError, match=re.escape(f"{path}: {message}")):
            load_map(path)

    def test_deeply_nested_yaml(self, tmp_path: Path) -> None:
        path = tmp_path / "deep.yaml"
        path.write_text("[" * 1000 + "]" * 1000)
        with pytest.raises(MapFormatError, match=re.escape(str(path))):
            load_map(path)

    def test_nonzero_yaw(self, tmp_path: Path) -> None:
        path = write_yaml(tmp_path, "image: im.pgm\nresolution: 0.1\norigin: [0, 0, 0.5]\n")
        with pytest.raises(MapFormatError, match=re.escape(f"{path}: origin yaw 0.5 is not supported")) as exc:
            load_map(path)
        assert exc.value.value == 0.5

    @pytest.mark.parametrize(
        ("text", "message"),
        [
            ("image: im.pgm\nresolution: 1" + "0" * 400 + "\n", "resolution"),
            ("image: im.pgm\nresolution: 0.1\ncuppe:\n  cups: [[1" + "0" * 400 + ", 1]]\n", "cuppe.cups"),
            ("image: im.pgm\nresolution: 0.1\norigin: [0]\n", "origin must be [x, y, yaw], got [0]"),
            ("image: im.pgm\nresolution: 0.1\nresolutoin: 0.1\n", "unknown key 'resolutoin'"),
            ("image: im.pgm\nresolution: 0.1\ncuppe:\n  cup: 150\n", "unknown key cuppe.cup;"),
            ("- image\n- im.pgm\n", "expected a mapping of map_server keys, got list"),
            ("image: [im.pgm\n", "not valid YAML"),
            ("", "empty file"),
        ],
        ids=[
            "huge integer resolution",
            "huge integer cup",
            "bad origin",
            "unknown key",
            "unknown cuppe key",
            "not a mapping",
            "invalid yaml",
            "empty yaml",
        ],
    )
    def test_bad_yaml(self, tmp_path: Path, text: str, message: str) -> None:
        path = write_yaml(tmp_path, text)
        with pytest.raises(MapFormatError, match=re.escape(f"{path}: {message}")):
            load_map(path)

    @pytest.mark.parametrize(
        ("text", "message"),
        [
            ("negate: 2\n", "negate must be 0 or 1, got 2"),
            ("mode: fancy\n", "mode must be trinary, scale or raw, got 'fancy'"),
            ("free_thresh: 1.5\n", "free_thresh must be in [0.0, 1.0], got 1.5"),
            ("free_thresh: 0.9\noccupied_thresh: 0.1\n", "free_thresh 0.9 is above occupied_thresh 0.1"),
            ("cuppe: [1]\n", "cuppe must be a mapping, got [1]"),
            ("cuppe:\n  cup_value: 300\n", "cuppe.cup_value must be a pixel value 0..255 or null, got 300"),
            ("cuppe:\n  elevator_values: [128]\n", "cuppe.elevator_values must be [lowest, highest] pixel values"),
            ("cuppe:\n  cups: [1, 2]\n", "cuppe.cups must be a list of [x, y] pairs in metres"),
            ("cuppe:\n  start: 3\n", "cuppe.start 3 is not a station index (the map has 1 stations)"),
            ("cuppe:\n  start: near\n", "cuppe.start must be a station index or [x, y], got 'near'"),
            ("image: ''\n", "image must be a file name, got ''"),
        ],
    )
    def test_bad_fields(self, tmp_path: Path, text: str, message: str) -> None:
        base = "resolution: 0.1\n" + ("" if text.startswith("image") else "image: im.pgm\n")
        path = write_yaml(tmp_path, base + text)
        with pytest.raises(MapFormatError, match=re.escape(f"{path}: {message}")):
            load_map(path)

    def test_no_station(self, tmp_path: Path) -> None:
        path = write_yaml(tmp_path, "image: im.pgm\nresolution: 0.1\ncuppe:\n  station_value: null\n")
        with pytest.raises(MapContentError, match=re.escape(f"{path}: no unload station")):
            load_map(path)

    def test_no_free_floor(self, tmp_path: Path) -> None:
        path = write_yaml(tmp_path, "image: im.pgm\nresolution: 0.1\n", image=np.zeros((5, 5), np.uint8))
        with pytest.raises(MapContentError, match=re.escape(f"{path}: no free floor")):
            load_map(path)

    def test_bundled_map(self) -> None:
        import cuppe_maps

        g = load_map(cuppe_maps.bundled())
        assert (g.width_px, g.height_px) == (1500, 800)
        assert g.resolution_m_per_px == 0.1
        assert len(g.cups_m) == 150
        assert len(g.stations_m) == 2
        assert g.start_m == (float(g.stations_m[0, 0]), float(g.stations_m[0, 1]))

    def test_a_bundled_map_by_its_name_as_in_the_cli(self, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
        import cuppe_maps
        import planners
        from planners.maps import map_files

        monkeypatch.chdir(tmp_path)  # no file of that name here
        yaml_file = str(cuppe_maps.bundled("institute"))
        g = planners.load_map("institute")
        assert (g.source, g.width_px, g.height_px, len(g.cups_m)) == (yaml_file, 1500, 800, 150)
        assert map_files("institute") == [yaml_file, yaml_file[: -len(".yaml")] + ".pgm"]
        with pytest.raises(
            MapFormatError, match=re.escape("instiute: no such file, nor the name of a bundled map (institute)")
        ):
            planners.load_map("instiute")
        write_pgm(tmp_path / "institute", room_with_station())  # a file of that name comes first
        assert (planners.load_map("institute").source, planners.load_map("institute").width_px) == ("institute", 30)


# --------------------------------------------------------------------------- fuzz

PGM_TOKENS = st.one_of(
    st.integers(-5, 300).map(str),
    # Samples below 2**63: bigger ones hit the OverflowError pinned by test_p2_huge_number_is_a_format_error.
    st.integers(0, 2**62).map(str),
    st.sampled_from(["#c\n", "x", "", "-", "1.5", "255"]),
)
PGM_LIKE = st.builds(
    lambda magic, tokens, sep, rest: magic + sep.join(tokens).encode() + b"\n" + rest,
    st.sampled_from([b"P5", b"P2", b"P6", b"P", b""]),
    st.lists(PGM_TOKENS, max_size=6),
    st.sampled_from([" ", "\n", "\t", "  "]),
    st.binary(max_size=40),
)


@settings(max_examples=300)
@given(data=st.one_of(st.binary(max_size=64), PGM_LIKE))
def test_fuzz_pgm_raises_only_planner_errors(tmp_path_factory: pytest.TempPathFactory, data: bytes) -> None:
    path = tmp_path_factory.mktemp("fuzz") / "f.pgm"
    path.write_bytes(data)
    for reader in (read_pgm, load_map):
        try:
            reader(path)
        except PlannerError:
            pass


YAML_SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**64), 2**64),
    st.floats(allow_nan=True),
    st.text(max_size=5),
    st.sampled_from(["im.pgm", "im.png", "gone.pgm", ".", "", "trinary", "raw", "scale"]),
)
YAML_VALUES = st.recursive(
    YAML_SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(
            st.sampled_from(["cup_value", "station_value", "elevator_values", "stations", "cups", "start", "x"]),
            inner,
            max_size=4,
        ),
    ),
    max_leaves=8,
)
MAP_KEYS = ["origin", "negate", "occupied_thresh", "free_thresh", "mode", "cuppe"]
YAML_DOCS = st.one_of(
    st.fixed_dictionaries(
        {"image": st.sampled_from(["im.pgm", "im.png"]), "resolution": st.sampled_from([0.1, 0.05, 1])},
        optional={k: YAML_VALUES for k in MAP_KEYS},
    ),
    st.dictionaries(st.sampled_from(["image", "resolution", *MAP_KEYS, "extra"]), YAML_VALUES, max_size=5),
    YAML_VALUES,
)


@settings(max_examples=300)
@given(doc=YAML_DOCS)
def test_fuzz_yaml_raises_only_planner_errors(tmp_path_factory: pytest.TempPathFactory, doc: object) -> None:
    import cv2

    folder = tmp_path_factory.mktemp("fuzz")
    write_pgm(folder / "im.pgm", room_with_station())
    cv2.imwrite(str(folder / "im.png"), room_with_station())
    path = folder / "map.yaml"
    path.write_text(yaml.safe_dump(doc))
    try:
        load_map(path)
    except PlannerError:
        pass
