"""Benchmark of the mission: `cuppe mission` (separate worker processes over zenoh, recorded)
against the in-process mission (the same pure mission, the same messages serialised and written to
MCAP by one process, no zenoh). Whole processes, wall time; median of --runs runs, after a warm-up
of both on the bundled map, with Python's bytecode kept as on a user's machine.

    .venv/bin/python bench/bench_mission.py [--runs 3] [--full-size-runs 1] [--out bench/results/mission.json]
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
from planners.maps import write_pgm

from _common import installed_env, write_results

INPROC = r"""
import os, sys, time
from cuppe_runtime.mcap_writer import McapWriter
from cuppe_runtime import codec, keys
from cuppe_runtime.scenes import MissionMessages, grid_msg, map_scene_msg
from planners.maps import load_map
from planners.pipeline import plan
from planners.mission import *
path, out = sys.argv[1], sys.argv[2]
grid = load_map(path)
start = time.time_ns()
p = plan(grid)
mp = MissionPlan.from_plan(p)
stream = MissionMessages(mp, robot="r1", tray=20, radius_m=0.4, map_name=os.path.basename(path), task="sweep",
                         start_ns=start)
with open(out, "wb") as f:
    w = McapWriter(f)  # the recorder's writer, so that only zenoh and the processes differ
    chans = {}
    def put(topic, msg, t):
        if topic not in chans:
            name = msg.DESCRIPTOR.full_name
            sid = w.register_schema(name, "protobuf", codec.file_descriptor_set(name))
            chans[topic] = w.register_channel(topic, "protobuf", sid)
        w.add_message(chans[topic], t, msg.SerializeToString(), t)
    def put_all(msgs):
        for topic, msg, t, _ in msgs:
            put(keys.mission_key("r1", topic), msg, t)
    put(keys.MAP_GRID, grid_msg(grid, start), start)
    put(keys.MAP_SCENE, map_scene_msg(p, start), start)
    put_all(stream.start())
    for e in run_mission(mp, LocalRoutes(p.roadmap), GridCupSensor(grid), coverage=CoverageJudge(p.cspace)):
        put_all(stream.of(e))
    w.finish()
"""


def timed(cmd: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:3])} ... failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--full-size-runs", type=int, default=1)
    ap.add_argument("--out", default="bench/results/mission.json")
    args = ap.parse_args()
    cuppe = str(Path(sys.executable).with_name("cuppe"))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        full = os.path.join(tmp, "building-5200x1500.pgm")
        write_pgm(full, generate_building(5200, 1500, cups=400, seed=7))
        env = installed_env(os.path.join(tmp, "pycache"))

        def inproc_cmd(path: str) -> list[str]:
            return [sys.executable, "-c", INPROC, path, os.path.join(tmp, "in.mcap")]

        def mission_cmd(path: str) -> list[str]:
            return [cuppe, "mission", "--map", path, "--out", os.path.join(tmp, "runs"), "-q"]

        print("  warm-up (writes the bytecode) ...", file=sys.stderr, flush=True)
        bundled = str(cuppe_maps.bundled())
        timed(inproc_cmd(bundled), env)
        timed(mission_cmd(bundled), env)
        for name, path, runs in (("institute", bundled, args.runs), ("building-5200x1500", full, args.full_size_runs)):
            inproc, dist = [], []
            for _ in range(runs):
                print(f"  {name}: in-process ...", file=sys.stderr, flush=True)
                inproc.append(timed(inproc_cmd(path), env))
                print(f"  {name}: cuppe mission ...", file=sys.stderr, flush=True)
                dist.append(timed(mission_cmd(path), env))
            rows.append(
                {
                    "map": name,
                    "runs": runs,
                    "in_process_s": statistics.median(inproc),
                    "distributed_s": statistics.median(dist),
                    "ratio": statistics.median(dist) / statistics.median(inproc),
                }
            )
    print(f"{'map':22s} {'runs':>4s} {'in-process s':>13s} {'cuppe mission s':>16s} {'ratio':>6s}")
    for r in rows:
        print(
            f"{r['map']:22s} {r['runs']:>4d} {r['in_process_s']:>13.2f} {r['distributed_s']:>16.2f} {r['ratio']:>6.2f}"
        )
    write_results(args.out, {"results": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
