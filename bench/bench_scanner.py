"""Benchmark of the cup scanner against the seed's scanline algorithm, on every segment of a
full-size mission.

The seed's scanner (report, algorithm 2) takes the two points of a move and the radius, makes
auxiliary points around them, a bounding box from them and three helper lines (the two sides of
the swath, parallel to the travel, and the travel line), and walks the image row by row inside
the box: on each row the scan line is cut by the helper lines, which narrow the row's x range,
and every pixel of the range is tested for the cup value. :func:`seed_cups_between` re-implements
it faithfully, with the one vectorisation that loop invites: each row's pixel run is tested with
numpy at once. The project's scanner is :meth:`planners.scanner.CupIndex.in_swaths`: cups are
points in an STR-tree, each segment one exact distance test, all segments in one batch.

Segments: every straight segment the robot drives in the full-size building's mission (the
transit routes and coverage paths of the plan, in order), radius = the sight radius (2 m).
Reported: median time of --runs runs after a warm-up for each scanner over all segments, the
speed-up, and how the seed's approximate region differs from the exact capsule (cups it reports
that are farther than the radius, cups within the radius it misses).

    .venv/bin/python bench/bench_scanner.py [--runs 5] [--segments N] [--out bench/results/scanner.json]
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import numpy.typing as npt

from planners.buildings import generate_building
from planners.maps import GridMap, load_map, write_pgm
from planners.pipeline import Plan, plan
from planners.scanner import CupIndex

from _common import write_results


def seed_cups_between(
    img: npt.NDArray[np.uint8],
    grid: GridMap,
    a: tuple[float, float],
    b: tuple[float, float],
    r: float,
    cup_value: int = 150,
) -> list[tuple[int, int]]:
    """The seed's cupsBetweenPoints: pixel (col, row) of every cup in the region it scans."""
    res = grid.resolution_m_per_px
    # In pixels, rows growing down as in the image.
    (fx, fy), (tx, ty) = grid.world_to_pixel([a, b])
    rp = r / res
    dx, dy = tx - fx, ty - fy
    n = math.hypot(dx, dy)
    ux, uy = (dx / n, dy / n) if n > 0 else (1.0, 0.0)
    px, py = -uy, ux  # perpendicular
    # Auxiliary points: the swath's corners A, B (at from) and C, D (at to), the travel line's ends
    # E, F extended by the radius; A_x..D_x the side lines' ends, extended as far as E and F.
    ex, ey = fx - ux * rp, fy - uy * rp
    fx2, fy2 = tx + ux * rp, ty + uy * rp
    A = (fx + px * rp, fy + py * rp)
    B = (fx - px * rp, fy - py * rp)
    C = (tx + px * rp, ty + py * rp)
    D = (tx - px * rp, ty - py * rp)
    Ax = (ex + px * rp, ey + py * rp)
    Bx = (fx2 + px * rp, fy2 + py * rp)  # side line a: A_x -> B_x
    Cx = (ex - px * rp, ey - py * rp)
    Dx = (fx2 - px * rp, fy2 - py * rp)  # side line b: C_x -> D_x
    xs = [A[0], B[0], C[0], D[0], ex, fx2]
    ys = [A[1], B[1], C[1], D[1], ey, fy2]
    h, w = img.shape
    x0, x1 = max(0, math.floor(min(xs))), min(w - 1, math.ceil(max(xs)))
    y0, y1 = max(0, math.floor(min(ys))), min(h - 1, math.ceil(max(ys)))
    lines = [(Ax, Bx), (Cx, Dx), ((ex, ey), (fx2, fy2))]

    def cut(y: float, p: tuple[float, float], q: tuple[float, float]) -> float | None:
        (p0, p1), (q0, q1) = p, q
        if p1 == q1:
            return None  # parallel to the scan line
        t = (y - p1) / (q1 - p1)
        if not 0.0 <= t <= 1.0:
            return None
        return p0 + t * (q0 - p0)

    out: list[tuple[int, int]] = []
    for y in range(y0, y1 + 1):
        hits = [cut(float(y), p, q) for p, q in lines]
        side = [x for x in hits[:2] if x is not None]
        lo, hi = float(x0), float(x1)
        if len(side) == 2:  # three intersections: the sides bound the row
            lo, hi = min(side), max(side)
        elif len(side) == 1 and hits[2] is not None:  # two: one side bounds it towards the travel line
            if side[0] < hits[2]:
                lo = side[0]
            else:
                hi = side[0]
        # else (one side line and no travel line, or none): the seed adjusts nothing, the row is
        # scanned across the whole box
        lo_i, hi_i = max(x0, math.ceil(lo)), min(x1, math.floor(hi))
        if hi_i < lo_i:
            continue
        run = img[y, lo_i : hi_i + 1]
        for x in np.flatnonzero(run == cup_value):
            out.append((lo_i + int(x), y))
    return out


def mission_segments(p: Plan) -> npt.NDArray[np.float64]:
    """(N, 2, 2): every straight segment of the transit routes and coverage paths, in order."""
    segs = []
    for visit, route in zip(p.visits, p.transit_routes, strict=True):
        for poly in (route.points, visit.points):
            pts = np.asarray(poly, dtype=np.float64).reshape(-1, 2)
            if len(pts) >= 2:
                segs.append(np.stack([pts[:-1], pts[1:]], axis=1))
    return np.concatenate(segs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--segments", type=int, default=0, help="use only the first N segments (0: all)")
    ap.add_argument("--radius", type=float, default=2.0)
    ap.add_argument("--out", default="bench/results/scanner.json")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "building-5200x1500.pgm"
        write_pgm(path, generate_building(5200, 1500, cups=400, seed=5200))
        grid = load_map(str(path))
    assert grid.image is not None
    p = plan(grid)
    segs = mission_segments(p)
    if args.segments:
        segs = segs[: args.segments]
    r = args.radius
    idx = CupIndex(grid.cups_m)
    img = grid.image
    print(f"{len(segs)} segments, {len(grid.cups_m)} cups, radius {r:g} m")

    def ours() -> set[tuple[int, int]]:
        seg_i, cup_i = idx.in_swaths(segs, r)
        return set(zip(seg_i.tolist(), cup_i.tolist(), strict=True))

    def seed() -> set[tuple[int, int]]:
        cup_at = {}
        cols_rows = grid.world_to_index(grid.cups_m)
        for i, (c, rr) in enumerate(cols_rows.tolist()):
            cup_at[(c, rr)] = i
        found = set()
        for j, (a, b) in enumerate(segs.tolist()):
            for px in seed_cups_between(img, grid, tuple(a), tuple(b), r):
                if px in cup_at:
                    found.add((j, cup_at[px]))
        return found

    times: dict[str, list[float]] = {"project": [], "seed": []}
    results = {}
    for name, fn in (("project", ours), ("seed", seed)):
        for i in range(args.runs + 1):
            t0 = time.perf_counter()
            results[name] = fn()
            dt = time.perf_counter() - t0
            if i:
                times[name].append(dt)
        print(f"  {name:8s} median {statistics.median(times[name]):.3f} s over {args.runs} runs")
    ours_set, seed_set = results["project"], results["seed"]
    extra, missed = len(seed_set - ours_set), len(ours_set - seed_set)
    med = {k: statistics.median(v) for k, v in times.items()}
    speedup = med["seed"] / med["project"]
    print(
        f"speed-up {speedup:.0f} x; the seed's region reports {extra} (segment, cup) pairs farther than {r:g} m "
        f"and misses {missed} within it (of {len(ours_set)})"
    )
    write_results(
        args.out,
        {
            "segments": len(segs),
            "cups": len(grid.cups_m),
            "radius_m": r,
            "runs": args.runs,
            "median_s": {k: round(v, 4) for k, v in med.items()},
            "speedup": round(speedup, 1),
            "pairs_exact": len(ours_set),
            "seed_extra": extra,
            "seed_missed": missed,
        },
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
