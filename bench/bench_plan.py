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

import cuppe_maps
from planners.buildings import generate_building
from planners.maps import load_map, write_pgm
from planners.pipeline import plan

from _common import machine, write_results

SIZES = [(1300, 375, 100), (2600, 750, 200), (3900, 1125, 300), (5200, 1500, 400)]


def bench_map(path: str, runs: int) -> dict[str, object]:
    stages: dict[str, list[float]] = {}
    stats = {}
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
    for i in range(runs + 1):
        t0 = time.perf_counter()
        subprocess.run([cuppe, "plan", path, "-q"], check=True, stdout=subprocess.DEVNULL)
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5, help="measured runs per map (after one warm-up)")
    ap.add_argument("--out", default="bench/results/plan.json", help="JSON output")
    args = ap.parse_args()
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        maps = [str(cuppe_maps.bundled())]
        for w, h, c in SIZES:
            p = os.path.join(tmp, f"building-{w}x{h}.pgm")
            write_pgm(p, generate_building(w, h, cups=c, seed=7))
            maps.append(p)
        for m in maps:
            print(f"  {os.path.basename(m)} ...", file=sys.stderr, flush=True)
            results.append(bench_map(m, args.runs))
    cols = ["load", "cspace", "cells", "roadmap", "coverage", "order", "cups", "total"]
    print(f"median of {args.runs} runs after a warm-up; seconds")
    print(f"{'map':28s} {'px':>11s} {'floor m2':>9s} {'cells':>6s} " + " ".join(f"{c:>8s}" for c in cols) + f" {'process':>8s}")
    for r in results:
        size = "x".join(map(str, r["size_px"]))  # type: ignore[arg-type]
        med = r["median_s"]
        print(f"{r['map']:28s} {size:>11s} {r['floor_m2']:>9.0f} {r['stats']['cells']:>6d} "  # type: ignore[index]
              + " ".join(f"{med[c]:>8.3f}" for c in cols) + f" {r['process_median_s']:>8.3f}")  # type: ignore[index]
    write_results(args.out, {"runs": args.runs, "results": results})
    print(f"machine: {machine()}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
