"""``cuppe make-map``: a synthetic building in the assignment's PGM format."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from cuppe_runtime.cli._args import angle, check_output, nonneg_int
from planners.buildings import MIN_HEIGHT_PX, MIN_WIDTH_PX

SUMMARY = "draw a synthetic building map (PGM, seeded)"
DESCRIPTION = """\
Draw a synthetic institute building in the assignment's pixel format (0 wall, 255 free, 150 cup,
100 unload station, 128-132 elevator, 10 px per metre): a canteen with two stations, a large
hall, a main corridor and office wings with rooms, doors of 1 m, an elevator bank, a stairwell, a
closed room and a room behind a door narrower than the robot, and some scanner noise. The same
arguments always give the same file."""
EPILOG = """\
examples:
  cuppe make-map -o building.pgm
  cuppe make-map --width-px 5200 --height-px 1500 --cups 400 --seed 7 -o full.pgm
  cuppe make-map --seed 2012 --rotate 30 -o turned.pgm
"""


def _size(lo: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        v = nonneg_int(text)
        if v < lo:
            raise argparse.ArgumentTypeError(f"{text!r} must be >= {lo}")
        return v

    return parse


def _pgm_name(text: str) -> str:
    # A PNG (or any other format) would not be a map the tools read bare: load_map takes a bare
    # PGM, or a YAML sidecar naming the image. So a name the user expects another format of is
    # refused rather than given PGM bytes.
    if not text.lower().endswith(".pgm"):
        raise argparse.ArgumentTypeError(f"{text!r} does not end in .pgm: make-map writes PGM images only")
    return text


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "-o", "--output", required=True, type=_pgm_name, metavar="FILE.pgm", help="the PGM file to write (*.pgm)"
    )
    p.add_argument(
        "--width-px",
        type=_size(MIN_WIDTH_PX),
        default=1500,
        metavar="W",
        help=f"image width, pixels (>= {MIN_WIDTH_PX})",
    )
    p.add_argument(
        "--height-px",
        type=_size(MIN_HEIGHT_PX),
        default=800,
        metavar="H",
        help=f"image height, pixels (>= {MIN_HEIGHT_PX})",
    )
    p.add_argument("--cups", type=nonneg_int, default=150, metavar="N", help="number of cups (>= 0)")
    p.add_argument("--seed", type=nonneg_int, default=0, metavar="S", help="random seed (>= 0)")
    p.add_argument(
        "--rotate",
        type=angle,
        default=0.0,
        metavar="DEG",
        help="turn the building counter-clockwise by DEG degrees about the image's centre, as a building "
        "scanned at an angle: the canvas grows to fit, outside is wall, cups and stations are drawn "
        "again at their turned centres",
    )
    p.add_argument("--force", action="store_true", help="overwrite an existing file")


def main(args: argparse.Namespace) -> int:
    from planners.buildings import generate_building, rotate_building
    from planners.maps import write_pgm

    check_output(args.output, args.force)
    img = generate_building(args.width_px, args.height_px, cups=args.cups, seed=args.seed)
    turned = ""
    if args.rotate:
        img = rotate_building(img, args.rotate)
        turned = f" --rotate {args.rotate:g}"
    comment = (
        f"cuppe make-map --width-px {args.width_px} --height-px {args.height_px} --cups {args.cups} "
        f"--seed {args.seed}{turned}\n"
        "10 px per metre; 0 wall, 255 free, 150 cup, 100 unload station, 128-132 elevator"
    )
    write_pgm(args.output, img, comment)
    print(f"wrote {args.output} ({img.shape[1]} x {img.shape[0]} px, {int((img == 150).sum())} cups)")
    return 0
