"""Benchmark of reading logs back: messages per second of the replay API
(``cuppe_runtime.logs.messages``, every message decoded into its class) and of ``cuppe replay
--rate 0`` (every message put back on the bus through a router, counted by a subscriber process
that drains a FifoChannel), on the log of a mission on the bundled map. Beside them, in the same
run, the raw readers without decoding: the mcap package's (``iter_messages``) and the project's
(``cuppe_runtime.mcap_reader.in_log_order``, which the API uses). Medians of --runs runs after a warm-up.

    .venv/bin/python bench/bench_replay.py [--runs 5] [--out bench/results/replay.json]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mcap.reader import make_reader

from cuppe_runtime.logs import messages
from cuppe_runtime.mcap_reader import in_log_order

from _common import COUNTER, free_port, write_results


def replay_rate(cuppe: str, log: str, n: int) -> tuple[int, float]:
    ep = f"tcp/127.0.0.1:{free_port()}"
    router = subprocess.Popen([cuppe, "router", "--listen", ep], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(0.5)
        counter = subprocess.Popen(
            [sys.executable, "-c", COUNTER, ep, str(n), "**", "counter"], stdout=subprocess.PIPE, text=True
        )
        while (
            subprocess.run([cuppe, "status", "--json", "--connect", ep], capture_output=True, text=True).stdout.count(
                '"counter"'
            )
            == 0
        ):
            time.sleep(0.1)
        subprocess.run(
            [cuppe, "replay", log, "--rate", "0", "--no-map", "--connect", ep], check=True, stdout=subprocess.DEVNULL
        )
        out, _ = counter.communicate(timeout=300)
        got, rate = out.split()
        return int(got), float(rate)
    finally:
        router.terminate()
        router.wait()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--out", default="bench/results/replay.json")
    args = ap.parse_args()
    cuppe = str(Path(sys.executable).with_name("cuppe"))
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.run([cuppe, "mission", "--out", tmp, "-q"], capture_output=True, text=True, check=True)
        log = proc.stdout.strip().splitlines()[-1]
        with open(log, "rb") as f:
            n = sum(1 for _ in make_reader(f).iter_messages())
        print(f"log of the bundled map's mission: {n} messages", file=sys.stderr)
        api, raw, own, bus = [], [], [], []
        for i in range(args.runs + 1):
            t0 = time.perf_counter()
            k = sum(1 for _ in messages(log, "**"))
            dt = time.perf_counter() - t0
            t0 = time.perf_counter()
            with open(log, "rb") as f:
                k_raw = sum(1 for _ in make_reader(f).iter_messages(log_time_order=True))
            dt_raw = time.perf_counter() - t0
            t0 = time.perf_counter()
            with open(log, "rb") as f:
                k_own = sum(1 for _ in in_log_order(f))
            dt_own = time.perf_counter() - t0
            got, rate = replay_rate(cuppe, log, n)
            assert k == k_raw == k_own == n, (k, k_raw, k_own, n)
            if i:  # the first run warms up
                api.append(n / dt)
                raw.append(n / dt_raw)
                own.append(n / dt_own)
                bus.append(rate)
            print(
                f"  run {i}: api {n / dt:.0f}, mcap reader {n / dt_raw:.0f}, project's reader {n / dt_own:.0f}, "
                f"cuppe replay {rate:.0f} msg/s ({got} of {n} received)",
                file=sys.stderr,
            )
    row = {
        "messages": n,
        "runs": args.runs,
        "api_msg_s": statistics.median(api),
        "raw_reader_msg_s": statistics.median(raw),
        "own_reader_msg_s": statistics.median(own),
        "cuppe_replay_msg_s": statistics.median(bus),
    }
    print(
        f"{'messages':>9s} {'runs':>4s} {'replay.messages':>16s} {'mcap reader (raw)':>18s} "
        f"{'own reader (raw)':>17s} {'cuppe replay --rate 0':>22s}"
    )
    print(
        f"{n:>9d} {args.runs:>4d} {row['api_msg_s']:>16.0f} {row['raw_reader_msg_s']:>18.0f} "
        f"{row['own_reader_msg_s']:>17.0f} {row['cuppe_replay_msg_s']:>22.0f}"
    )
    write_results(args.out, {"results": [row]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
