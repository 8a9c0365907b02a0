"""Benchmark of the C twins: each one's stage with C against the same stage in Python.

For each twin, the calls the pipeline makes are recorded during one plan of the map, then played
again, once with the C part and once with its Python reference, and timed:

=========  ==================================================  =====================================
twin       what is timed                                       as the pipeline calls it
=========  ==================================================  =====================================
_cells     ``planners.cells._cut`` of every polygon cut        during ``decompose`` (stage "cells")
_coverage  ``planners.coverage.rectangle_coverage`` of every   stage "coverage"
           rectangle
_roadmap   the stages that search the road map ("order",       the whole plan, with only the road
           "fill"), from the pipeline's own stage times        maps' search in C or in Python
_roadmap   ``RoadMap.route`` of every leg of the tour, on a     as the planner worker answers the
(routes)   fresh road map (nothing cached)                     stepper's route queries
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
from planners import _native, cells, coverage, pipeline, roadmap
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


def _roadmap_stages(grid: Any, native: bool, runs: int) -> float:
    """Median of the stages "order" + "fill" (every octagon re-plan's too) with road maps searched
    in C (``native``) or in Python; the other twins in C as in a normal plan."""
    init = roadmap.RoadMap.__init__

    def patched(self: Any, *a: Any, **k: Any) -> None:
        k["native"] = native
        init(self, *a, **k)

    roadmap.RoadMap.__init__ = patched  # type: ignore[method-assign]
    try:
        plan(grid)
        totals = []
        for _ in range(runs):
            st = plan(grid).stage_s
            totals.append(sum(v for k, v in st.items() if k.split()[-1] in ("order", "fill")))
    finally:
        roadmap.RoadMap.__init__ = init  # type: ignore[method-assign]
    return statistics.median(totals)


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
    c, py = _roadmap_stages(grid, True, runs), _roadmap_stages(grid, False, runs)
    out["_roadmap"] = {"c_s": c, "python_s": py, "speedup": py / c}
    p = plan(grid)
    legs = [(a.points[-1], b.points[0]) for a, b in zip(p.visits, p.visits[1:], strict=False)]

    def routes(native: bool) -> Callable[[], object]:
        def go() -> None:
            rm = p.roadmap
            router = roadmap.RoadMap(rm.router.decomposition, native=native) if rm.router is not None else None
            fresh = roadmap.RoadMap(rm.decomposition, native=native, router=router)
            for a, b in legs:
                fresh.route(a, b)

        return go

    c, py = _median_s(routes(True), runs), _median_s(routes(False), runs)
    out["_roadmap (routes)"] = {"calls": len(legs), "c_s": c, "python_s": py, "speedup": py / c}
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
