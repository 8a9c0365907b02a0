"""Benchmark of the C twins: each one's stage with C against the same stage in Python.

For each twin, the calls the pipeline makes are recorded during one plan of the map, then played
again, once with the C part and once with its Python reference, and timed:

=========  ==================================================  =====================================
twin       what is timed                                       as the pipeline calls it
=========  ==================================================  =====================================
_cells     ``planners.cells._cut`` of every polygon cut        during ``decompose`` (stage "cells")
_coverage  ``planners.coverage.rectangle_coverage`` of every   stage "coverage"
           rectangle
=========  ==================================================  =====================================

Each figure is the median of --runs runs (after one warm-up). Prints a table, writes JSON
(default bench/results/twins.json). Not a test: it measures, it asserts nothing.

    .venv/bin/python bench/bench_twins.py [--runs 5] [--map FILE ...] [--out bench/results/twins.json]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import cuppe_maps
from planners import _native, cells, coverage, pipeline
from planners.maps import load_map
from planners.pipeline import plan

from _common import write_results


def _median_s(run: Callable[[], object], runs: int) -> float:
    run()
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        run()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _with_c(enabled: bool, run: Callable[[], object]) -> Callable[[], object]:
    def go() -> object:
        was = _native.ENABLED
        _native.ENABLED = enabled
        try:
            return run()
        finally:
            _native.ENABLED = was

    return go


def _recorded(grid: Any) -> tuple[list[Any], list[tuple[Any, ...]]]:
    """The polygons ``_cut`` is given and the arguments of ``rectangle_coverage``, in one plan."""
    polys: list[Any] = []
    rects: list[tuple[Any, ...]] = []
    stage = vars(pipeline)  # the name the pipeline calls, not coverage's own
    cut, rect = cells._cut, stage["rectangle_coverage"]

    def record_cut(polygon: Any, *a: Any, **k: Any) -> Any:
        polys.append((polygon, a, k))
        return cut(polygon, *a, **k)

    def record_rect(*a: Any) -> Any:
        rects.append(a)
        return rect(*a)

    cells._cut, stage["rectangle_coverage"] = record_cut, record_rect
    try:
        plan(grid)
    finally:
        cells._cut, stage["rectangle_coverage"] = cut, rect
    return polys, rects


def bench_map(path: str, runs: int) -> dict[str, dict[str, float]]:
    grid = load_map(path)
    polys, rects = _recorded(grid)

    def cuts() -> None:
        for p, a, k in polys:
            cells._cut(p, *a, **k)

    def rectangles() -> None:
        for a in rects:
            coverage.rectangle_coverage(*a)

    out: dict[str, dict[str, float]] = {}
    for name, run, calls in (("_cells", cuts, len(polys)), ("_coverage", rectangles, len(rects))):
        c, py = _median_s(_with_c(True, run), runs), _median_s(_with_c(False, run), runs)
        out[name] = {"calls": calls, "c_s": c, "python_s": py, "speedup": py / c}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--runs", type=int, default=5, help="timed runs per figure, after one warm-up (default: %(default)s)"
    )
    ap.add_argument(
        "--map", action="append", metavar="FILE", help="a map to plan, repeatable (default: the bundled map)"
    )
    ap.add_argument("--out", default="bench/results/twins.json", help="the JSON to write (default: %(default)s)")
    args = ap.parse_args()
    if not _native.BUILT:
        print(
            "bench_twins: error: the C parts are not built here (pip install -e . with a C compiler)", file=sys.stderr
        )
        return 2
    results: dict[str, object] = {}
    print(f"{'map':<28} {'twin':<18} {'calls':>6} {'C s':>9} {'Python s':>9} {'Python/C':>9}")
    for path in args.map or [str(cuppe_maps.bundled())]:
        r = results[path] = bench_map(path, args.runs)
        for twin, f in r.items():
            calls = f"{int(f['calls'])}" if "calls" in f else "-"
            name = path.rsplit("/", 1)[-1]
            print(
                f"{name:<28} {twin:<18} {calls:>6} {f['c_s']:>9.4f} {f['python_s']:>9.4f} {f['speedup']:>8.1f}x",
                flush=True,
            )
    write_results(args.out, {"runs": args.runs, "maps": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
