"""Benchmark of the offline plan: time per stage and of the whole `cuppe plan` process.

Maps: the bundled institute map and generated buildings of four sizes up to the original's
5,200 x 1,500 px. Each figure is the median of --runs runs after one warm-up run. Prints a table,
writes JSON (default bench/results/plan.json). Not a test: it measures, it asserts nothing.

    .venv/bin/python bench/bench_plan.py [--runs 5] [--out bench/results/plan.json]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import TypedDict

from planners.maps import load_map
from planners.pipeline import plan

from _common import installed_env, machine, maps_to_bench, write_results

SIZES = [(1300, 375, 100), (2600, 750, 200), (3900, 1125, 300), (5200, 1500, 400)]


class MapResult(TypedDict):
    """One map's figures, as bench_map measures them."""

    map: str
    size_px: list[int]
    floor_m2: float
    median_s: dict[str, float]
    process_median_s: float
    stats: dict[str, float | int | str | None]


def bench_map(path: str, runs: int) -> MapResult:
    stages: dict[str, list[float]] = {}
    stats: dict[str, float | int | str | None] = {}
    for i in range(runs + 1):
        t0 = time.perf_counter()
        grid = load_map(path)
        load = time.perf_counter() - t0
        p = plan(grid)
        if i == 0:
            stats = p.stats()
            continue  # warm-up
        stages.setdefault("load", []).append(load)
        for k, v in p.stage_s.items():
            stages.setdefault(k, []).append(v)
        stages.setdefault("total", []).append(load + sum(p.stage_s.values()))
    cuppe = str(Path(sys.executable).with_name("cuppe"))
    proc: list[float] = []
    with tempfile.TemporaryDirectory() as cache:
        env = installed_env(cache)  # the warm-up run writes the bytecode
        for i in range(runs + 1):
            t0 = time.perf_counter()
            subprocess.run([cuppe, "plan", path, "-q"], check=True, stdout=subprocess.DEVNULL, env=env)
            if i:
                proc.append(time.perf_counter() - t0)
    g = load_map(path)
    return {
        "map": os.path.basename(path),
        "size_px": [g.width_px, g.height_px],
        "floor_m2": round(float(g.free.sum()) * g.resolution_m_per_px**2, 1),
        "median_s": {k: round(statistics.median(v), 4) for k, v in stages.items()},
        "process_median_s": round(statistics.median(proc), 4),
        "stats": stats,
    }


STAGES = ["load", "cspace", "cells", "roadmap", "coverage", "order", "cups"]
_COLOURS = [
    (120, 120, 120),
    (200, 120, 40),
    (40, 160, 40),
    (200, 60, 200),
    (30, 110, 230),
    (40, 40, 200),
    (160, 160, 0),
]


def plot(results: list[MapResult], path: str) -> None:
    """A PNG of time against floor area: one line per stage, the in-process total and the whole
    process, on linear axes (a straight line is linear growth)."""
    import cv2
    import numpy as np

    w, h, m = 900, 560, 70
    img = np.full((h, w, 3), 255, np.uint8)
    xs = [float(r["floor_m2"]) for r in results]
    series = {k: [float(r["median_s"][k]) for r in results] for k in STAGES + ["total"]}
    series["whole process"] = [float(r["process_median_s"]) for r in results]
    xmax, ymax = max(xs) * 1.05, max(max(v) for v in series.values()) * 1.1

    def pt(x: float, y: float) -> tuple[int, int]:
        return (int(m + x / xmax * (w - 2 * m)), int(h - m - y / ymax * (h - 2 * m)))

    cv2.line(img, pt(0, 0), pt(xmax, 0), (0, 0, 0), 1)
    cv2.line(img, pt(0, 0), pt(0, ymax), (0, 0, 0), 1)
    font = cv2.FONT_HERSHEY_SIMPLEX
    for i in range(6):
        x, y = xmax * i / 5, ymax * i / 5
        cv2.putText(img, f"{x / 1000:.0f}k", (pt(x, 0)[0] - 12, h - m + 20), font, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        cv2.putText(img, f"{y:.1f}", (m - 40, pt(0, y)[1] + 4), font, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        cv2.line(img, (m, pt(0, y)[1]), (w - m, pt(0, y)[1]), (230, 230, 230), 1)
    cv2.putText(img, "floor area, m2", (w // 2 - 50, h - 20), font, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, "seconds (median)", (10, m - 15), font, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    colours = dict(zip(STAGES, _COLOURS, strict=True)) | {"total": (0, 0, 0), "whole process": (0, 0, 140)}
    order = sorted(zip(xs, range(len(xs)), strict=True))
    for k, (name, ys) in enumerate(series.items()):
        pts = np.array([pt(x, ys[i]) for x, i in order], np.int32)
        thick = 2 if name in ("total", "whole process") else 1
        cv2.polylines(img, [pts], False, colours[name], thick, cv2.LINE_AA)
        for p_ in pts:
            cv2.circle(img, tuple(int(v) for v in p_), 3, colours[name], -1, cv2.LINE_AA)
        cv2.putText(img, name, (m + 20, m + 18 * k), font, 0.45, colours[name], 1, cv2.LINE_AA)
    cv2.putText(
        img, "offline plan, stage by stage, against floor area", (m + 150, 25), font, 0.55, (0, 0, 0), 1, cv2.LINE_AA
    )
    if not cv2.imwrite(path, img):
        raise SystemExit(f"cannot write {path}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5, help="measured runs per map (after one warm-up)")
    ap.add_argument("--out", default="bench/results/plan.json", help="JSON output")
    ap.add_argument("--png", default="bench/results/plan.png", help="the plot of time against floor area")
    args = ap.parse_args()
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for m in maps_to_bench(tmp, SIZES):
            print(f"  {os.path.basename(m)} ...", file=sys.stderr, flush=True)
            results.append(bench_map(m, args.runs))
    cols = [*STAGES, "total"]
    print(f"median of {args.runs} runs after a warm-up; seconds")
    print(
        f"{'map':28s} {'px':>11s} {'floor m2':>9s} {'cells':>6s} "
        + " ".join(f"{c:>8s}" for c in cols)
        + f" {'process':>8s}"
    )
    for r in results:
        size = "x".join(map(str, r["size_px"]))
        med = r["median_s"]
        print(
            f"{r['map']:28s} {size:>11s} {r['floor_m2']:>9.0f} {r['stats']['cells']:>6d} "
            + " ".join(f"{med[c]:>8.3f}" for c in cols)
            + f" {r['process_median_s']:>8.3f}"
        )
    write_results(args.out, {"runs": args.runs, "results": results})
    plot(results, args.png)
    print(f"wrote {args.png}")
    print(f"machine: {machine()}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
