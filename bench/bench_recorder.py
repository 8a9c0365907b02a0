"""Benchmark of the recorder: a separate publisher process floods `cuppe record` through a router
on loopback (CongestionControl.BLOCK); messages per second held, messages lost (sequence gaps
and missing messages, counted in the finished file). Beside it, in the same run, the limits of
the parts: zenoh from one Python process to another (the same publisher, a subscriber that only
drains a FifoChannel and counts), and the writers alone (pre-serialised bytes, zstd chunks of 1 MB):
the ``mcap`` package's and the recorder's own (cuppe_runtime.mcap_writer).

    .venv/bin/python bench/bench_recorder.py [--messages 300000] [--size 100] [--runs 5]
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

from _common import COUNTER, free_port, write_results

PUBLISH = r"""
import sys, time
from cuppe_runtime.bus import ZenohOptions, open_bus
endpoint, n, size, waits_for = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
with open_bus(ZenohOptions(connect=(endpoint,))) as bus:
    while not any(waits_for in k for k in bus.alive()):
        time.sleep(0.05)
    pub = bus.publisher("cuppe/bench/flood", "foxglove.Log")
    data = b"x" * size
    t0 = time.perf_counter()
    for i in range(n):
        pub.put(data, 1_000_000_000 + i)
    dt = time.perf_counter() - t0
    # The end marker: the recorder (--until-summary) stops once it has written it. The session
    # stays open until then: closing it at once may drop what is still queued for the router.
    bus.publisher("cuppe/bench/summary", "cuppe.v1.MissionSummary").put(b"", 1_000_000_000 + n)
    deadline = time.monotonic() + 120
    while waits_for == "recorder" and any(waits_for in k for k in bus.alive()) and time.monotonic() < deadline:
        time.sleep(0.05)
    print(dt)
"""


def one_run(cuppe: str, n: int, size: int, tmp: str) -> dict[str, float]:
    from mcap.reader import make_reader

    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    out = os.path.join(tmp, f"flood-{time.monotonic_ns()}.mcap")
    router = subprocess.Popen([cuppe, "router", "--listen", ep], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(0.5)
        rec = subprocess.Popen(
            [cuppe, "record", "-o", out, "-k", "cuppe/bench/**", "--until-summary", "--connect", ep],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        t0 = time.perf_counter()
        pub = subprocess.run(
            [sys.executable, "-c", PUBLISH, ep, str(n), str(size), "recorder"],
            capture_output=True,
            text=True,
            check=True,
        )
        publish_s = float(pub.stdout.strip())
        rec.wait(timeout=300)
        total_s = time.perf_counter() - t0
    finally:
        router.terminate()
        router.wait()
    with open(out, "rb") as f:
        reader = make_reader(f)
        got = sum(1 for _, ch, _ in reader.iter_messages() if ch.topic == "cuppe/bench/flood")
    # With CongestionControl.BLOCK the publisher goes only as fast as the recorder takes samples in.
    return {
        "published_msg_s": n / publish_s,
        "recorded": got,
        "lost": n - got,
        "publish_s": publish_s,
        "total_s": total_s,
    }


def zenoh_limit(n: int, size: int) -> float:
    """Messages per second from one Python process to another: a FifoChannel drained in a loop."""
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    cuppe = str(Path(sys.executable).with_name("cuppe"))
    router = subprocess.Popen([cuppe, "router", "--listen", ep], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(0.5)
        sink = subprocess.Popen(
            [sys.executable, "-c", COUNTER, ep, str(n), "cuppe/bench/flood", "sink"], stdout=subprocess.PIPE, text=True
        )
        subprocess.run(
            [sys.executable, "-c", PUBLISH, ep, str(n), str(size), "sink"], capture_output=True, text=True, check=True
        )
        out, _ = sink.communicate(timeout=300)
        return float(out.split()[1])
    finally:
        router.terminate()
        router.wait()


def mcap_limit(n: int, size: int) -> float:
    """Messages per second of the mcap package's writer alone, pre-serialised bytes, zstd, 1 MB chunks."""
    import io

    from mcap.writer import CompressionType, Writer

    w = Writer(io.BytesIO(), compression=CompressionType.ZSTD, chunk_size=1024 * 1024)
    w.start()
    cid = w.register_channel("cuppe/bench/flood", "application/octet-stream", 0)
    data = b"x" * size
    t0 = time.perf_counter()
    for i in range(n):
        w.add_message(cid, log_time=i, data=data, publish_time=i, sequence=i)
    w.finish()
    return n / (time.perf_counter() - t0)


def own_writer_limit(n: int, size: int) -> float:
    """The same for the recorder's own writer (cuppe_runtime.mcap_writer)."""
    import io

    from cuppe_runtime.mcap_writer import McapWriter

    w = McapWriter(io.BytesIO(), chunk_size=1024 * 1024)
    cid = w.register_channel("cuppe/bench/flood", "application/octet-stream", 0)
    data = b"x" * size
    t0 = time.perf_counter()
    for i in range(n):
        w.add_message(cid, i, data, i, i)
    w.finish()
    return n / (time.perf_counter() - t0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--messages", type=int, default=300_000)
    ap.add_argument("--size", type=int, action="append", help="payload bytes, repeatable (default 100 and 10000)")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--out", default="bench/results/recorder.json")
    args = ap.parse_args()
    cuppe = str(Path(sys.executable).with_name("cuppe"))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for size in args.size or [100, 10_000]:
            n = args.messages if size <= 1000 else max(args.messages // 10, 1000)
            runs = [one_run(cuppe, n, size, tmp) for _ in range(args.runs)]
            zen = [zenoh_limit(n, size) for _ in range(args.runs)]
            mc = [mcap_limit(n, size) for _ in range(args.runs)]
            own = [own_writer_limit(n, size) for _ in range(args.runs)]
            rows.append(
                {
                    "size_b": size,
                    "messages": n,
                    "runs": args.runs,
                    "msg_s": statistics.median(r["published_msg_s"] for r in runs),
                    "lost_max": max(r["lost"] for r in runs),
                    "zenoh_py_to_py_msg_s": statistics.median(zen),
                    "mcap_writer_msg_s": statistics.median(mc),
                    "own_writer_msg_s": statistics.median(own),
                }
            )
            print(f"  {size} B: {rows[-1]}", file=sys.stderr, flush=True)
    print(
        f"{'size B':>7s} {'messages':>9s} {'runs':>4s} {'msg/s held':>11s} {'lost (max)':>10s} "
        f"{'zenoh py->py':>13s} {'mcap writer':>12s} {'own writer':>11s}"
    )
    for r in rows:
        print(
            f"{r['size_b']:>7d} {r['messages']:>9d} {r['runs']:>4d} {r['msg_s']:>11.0f} {r['lost_max']:>10d} "
            f"{r['zenoh_py_to_py_msg_s']:>13.0f} {r['mcap_writer_msg_s']:>12.0f} {r['own_writer_msg_s']:>11.0f}"
        )
    write_results(args.out, {"results": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
