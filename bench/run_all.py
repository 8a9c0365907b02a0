"""The whole benchmark suite, one command: every bench/bench_*.py in turn, each printing its table
and writing its JSON under bench/results/ (the plan's plot too). Not a test: nothing is asserted.
Takes about 30 minutes on a 2-core machine; run it on an otherwise idle machine.

    .venv/bin/python bench/run_all.py [--quick]

--quick: fewer runs (2 instead of 5; the mission 1 instead of 3), for a look, not for the README.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).parent
SUITE = [
    ("plan", "bench_plan.py", ["--runs", "5"], ["--runs", "2"]),
    ("cup scanner", "bench_scanner.py", ["--runs", "5"], ["--runs", "2"]),
    ("mission", "bench_mission.py", ["--runs", "3", "--full-size-runs", "3"], ["--runs", "1", "--full-size-runs", "1"]),
    ("recorder", "bench_recorder.py", ["--runs", "5"], ["--runs", "2"]),
    ("replay", "bench_replay.py", ["--runs", "5"], ["--runs", "2"]),
    ("quality", "bench_quality.py", [], []),
    ("recorder under load", "bench_load.py", ["--seconds", "60"], ["--seconds", "5"]),
]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    failed = []
    for name, script, full, quick in SUITE:
        print(f"\n== {name} ({script}) ==", flush=True)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, str(HERE / script), *(quick if args.quick else full)], cwd=HERE.parent)
        print(f"({name}: {time.perf_counter() - t0:.0f} s)", flush=True)
        if proc.returncode != 0:
            failed.append(name)
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
