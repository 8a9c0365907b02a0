"""Load benchmark of the recorder: three separate publisher processes (the project's publisher, so
every sample carries the attachment with publisher id, sequence number and log time) flood
`cuppe record` through `cuppe router` on loopback for --seconds, as a user would run them.

For every payload size and congestion control it reports what was published, what the finished
file holds (every message read back with the mcap reader, per-publisher sequence numbers checked),
the gaps the recorder counted in its metadata record ``cuppe.recorder``, whether recorded + gaps
equals published for every publisher, and the recorder's memory: its peak RSS (the largest VmHWM of
/proc/PID/status, sampled every 0.25 s until it exits) and its RSS during the flood.

How a run goes: the publishers wait for the recorder's liveliness token, start together, flood
for --seconds and report how many they sent. The benchmark then waits until the recorder is idle
(it has written its backlog: it neither uses nor waits for a core, ``wait_idle``), lets every publisher put one last
message into the now empty queues (so that with DROP a lost tail shows as a gap, not as nothing),
waits until the recorder is idle again and stops it with SIGINT. With BLOCK every message must be
in the file; with DROP, what was dropped must be counted: recorded + gaps == published, unless the
very first messages of a publisher were dropped (a recorder cannot tell those from a publisher
that was there before it; reported as ``head``).

    .venv/bin/python bench/bench_load.py [--seconds 60] [--sizes 100,10000] [--modes block,drop]
                                         [--out bench/results/load.json] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from _common import free_port, write_results

PUBLISHERS = 3
KEYS = "cuppe/load/**"

PUBLISH = r"""
import sys, time
from foxglove_schemas_protobuf.Log_pb2 import Log
from cuppe_runtime.bus import ZenohOptions, open_bus
from cuppe_runtime.keys import alive_of
endpoint, index, size, mode, seconds = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], float(sys.argv[5])
n = size
while len(Log(message="x" * n).SerializeToString()) > size:
    n -= 1
data = Log(message="x" * n).SerializeToString()  # a valid foxglove.Log of (about) size bytes
with open_bus(ZenohOptions(connect=(endpoint,))) as bus:
    while not bus.alive(alive_of("recorder")):
        time.sleep(0.05)
    pub = bus.publisher(f"cuppe/load/p{index}", "foxglove.Log", block=mode == "block")
    put = pub.put
    print("ready", pub.publisher_id.hex(), len(data), flush=True)
    for line in sys.stdin:  # the driver's commands: go, last, exit
        if line.startswith("go"):
            t0 = time.perf_counter()
            end = t0 + seconds
            while time.perf_counter() < end:
                for _ in range(256):
                    put(data)
            print("sent", pub.sequence, time.perf_counter() - t0, flush=True)
        elif line.startswith("last"):
            put(data)
            print("sent", pub.sequence, 0.0, flush=True)
        else:
            break
"""
"""A publisher process: ``python -c PUBLISH ENDPOINT INDEX SIZE block|drop SECONDS``. Prints
``ready ID SIZE`` once the recorder is up, floods on ``go``, puts one message on ``last``, exits
on ``exit``; after each put command it prints ``sent SEQUENCE SECONDS``."""


def _line(proc: subprocess.Popen[str], want: str, deadline: float) -> list[str]:
    """The next line of a child's stdout (it must start with ``want``), waiting until ``deadline``."""
    assert proc.stdout is not None
    left = deadline - time.monotonic()
    if left <= 0 or not select.select([proc.stdout], [], [], left)[0]:
        raise RuntimeError(f"pid {proc.pid}: no {want!r} line in time")
    words = proc.stdout.readline().split()
    if not words or words[0] != want:
        raise RuntimeError(f"pid {proc.pid}: expected {want!r}, got {words!r} (exit status {proc.poll()})")
    return words


def _tell(procs: list[subprocess.Popen[str]], command: str) -> None:
    for p in procs:
        assert p.stdin is not None
        p.stdin.write(command + "\n")
        p.stdin.flush()


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _runnable(pid: int) -> bool:
    """Whether a thread of the process runs or waits for a core (state R)."""
    for task in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{task}/stat") as f:
                if f.read().rsplit(")", 1)[1].split()[0] == "R":
                    return True
        except OSError:  # a thread that just ended
            pass
    return False


def wait_idle(pid: int, timeout_s: float = 300.0, window_s: float = 0.5, windows: int = 2) -> float:
    """Wait until the recorder has written everything that was waiting: ``windows`` windows in a
    row in which it used less than a fifth of a core and was runnable (a thread in state R) in
    less than 70 % of the samples; the monotonic time when the first of them began. Idle, its
    writer thread only wakes every 2 ms; with work it is runnable all the time, so a recorder
    that the machine's other load starves is not taken for one that is done."""
    deadline = time.monotonic() + timeout_s
    quiet, since = 0, time.monotonic()
    while quiet < windows:
        if time.monotonic() > deadline:
            raise RuntimeError(f"pid {pid} still busy after {timeout_s:g} s")
        start, cpu0 = time.monotonic(), _cpu_s(pid)
        runnable = samples = 0
        while time.monotonic() - start < window_s:
            runnable += _runnable(pid)
            samples += 1
            time.sleep(0.01)
        cpu = (_cpu_s(pid) - cpu0) / (time.monotonic() - start)
        if cpu < 0.2 and runnable < 0.7 * samples:
            since = start if quiet == 0 else since
            quiet += 1
        else:
            quiet = 0
    return since


class RssSampler(threading.Thread):
    """VmRSS and VmHWM (the peak so far) of a process every ``every_s`` seconds: (monotonic time,
    kB, kB)."""

    def __init__(self, pid: int, every_s: float = 0.25) -> None:
        super().__init__(daemon=True)
        self.pid, self.every_s = pid, every_s
        self.samples: list[tuple[float, int, int]] = []
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set():
            try:
                with open(f"/proc/{self.pid}/status") as f:
                    st = {x.split(":")[0]: x.split()[1] for x in f if x.startswith(("VmRSS:", "VmHWM:"))}
                sample = (time.monotonic(), int(st["VmRSS"]), int(st["VmHWM"]))
            except (OSError, KeyError):  # gone, or a zombie without memory
                return
            self.samples.append(sample)
            self.stop.wait(self.every_s)

    def by_second(self, t0: float, field: int = 1) -> list[float]:
        """The largest VmRSS (``field`` 2: VmHWM) of every second from ``t0`` on, MB."""
        out: list[float] = []
        for sample in self.samples:
            if sample[0] >= t0:
                i = int(sample[0] - t0)
                out.extend([0.0] * (i + 1 - len(out)))
                out[i] = max(out[i], sample[field] / 1024)
        return [round(x, 1) for x in out]

    def max_mb(self, t0: float, t1: float) -> float:
        return max((kb for t, kb, _ in self.samples if t0 <= t <= t1), default=0) / 1024


def _reap(proc: subprocess.Popen[Any], timeout_s: float) -> int:
    """Wait for ``proc`` (killed after ``timeout_s``): its exit status."""
    try:
        return proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait(timeout=30)


def _stop(procs: list[subprocess.Popen[Any]]) -> None:
    """Terminate what still runs, wait (bounded), kill what does not end."""
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=20)


def check_file(path: str, flooded: dict[str, int]) -> dict[str, Any]:
    """Read the whole file with the mcap reader: per publisher (channel metadata ``publisher_id``)
    the count, first and last sequence number, and what the file itself shows missing between
    them; the recorder's metadata; the largest delay log time -> receive time, and the rate the
    recorder received the flood at (``flooded``: publisher id -> its last sequence number of the
    flood; the receive time of every message is its MCAP publish time)."""
    from mcap.reader import make_reader

    pubs: dict[str, dict[str, int]] = {}
    of_channel: dict[int, dict[str, int]] = {}
    t_first = t_last = None
    delay_max = 0
    t0 = time.perf_counter()
    n = n_flood = 0
    with open(path, "rb") as f:
        reader = make_reader(f)
        for _, ch, m in reader.iter_messages(log_time_order=False):
            p = of_channel.get(ch.id)
            if p is None:
                p = of_channel[ch.id] = pubs.setdefault(
                    ch.metadata["publisher_id"], {"count": 0, "first": 0, "last": 0, "missing": 0, "out_of_order": 0}
                )
            s = m.sequence
            if p["count"] == 0:
                p["first"] = s
            elif s > p["last"]:
                p["missing"] += s - p["last"] - 1
            else:
                p["out_of_order"] += 1
            p["last"] = max(p["last"], s)
            p["count"] += 1
            n += 1
            t = m.publish_time  # the recorder's receive time
            t_first = t if t_first is None or t < t_first else t_first
            if s <= flooded.get(ch.metadata["publisher_id"], 0):
                n_flood += 1
                t_last = t if t_last is None or t > t_last else t_last
            delay_max = max(delay_max, t - m.log_time)
        meta = {r.name: dict(r.metadata) for r in reader.iter_metadata()}
    read_s = time.perf_counter() - t0
    span = (t_last - t_first) / 1e9 if t_first is not None and t_last is not None else 0.0
    return {
        "messages": n,
        "publishers": pubs,
        "metadata": meta.get("cuppe.recorder", {}),
        "read_msg_s": n / read_s if read_s else 0.0,
        "receive_msg_s": (n_flood - 1) / span if span else 0.0,
        "delay_max_s": delay_max / 1e9,
    }


def one_run(cuppe: str, tmp: str, size: int, mode: str, seconds: float) -> dict[str, Any]:
    """One run: router, recorder and the publishers started, the flood, the file checked."""
    ep = f"tcp/127.0.0.1:{free_port()}"
    out = os.path.join(tmp, f"load-{size}B-{mode}-{time.strftime('%Y%m%dT%H%M%S')}.mcap")
    logs = {
        name: open(os.path.join(tmp, f"{name}-{os.getpid()}.log"), "w+")
        for name in ("router", "recorder", "publishers")
    }
    router = subprocess.Popen([cuppe, "router", "--listen", ep], stdout=logs["router"], stderr=subprocess.STDOUT)
    procs: list[subprocess.Popen[Any]] = [router]
    t_start = time.monotonic()

    def say(text: str) -> None:
        print(f"  {size} B {mode} ({time.monotonic() - t_start:4.1f} s): {text}", file=sys.stderr, flush=True)

    try:
        rec = subprocess.Popen(
            [cuppe, "record", "-o", out, "-k", KEYS, "--no-map", "--connect", ep],
            stdout=logs["recorder"],
            stderr=subprocess.STDOUT,
        )
        procs.insert(0, rec)
        pubs = [
            subprocess.Popen(
                [sys.executable, "-c", PUBLISH, ep, str(i), str(size), mode, str(seconds)],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=logs["publishers"],
                text=True,
            )
            for i in range(PUBLISHERS)
        ]
        procs[:0] = pubs
        ready = [_line(p, "ready", time.monotonic() + 60) for p in pubs]
        ids = [w[1] for w in ready]
        sampler = RssSampler(rec.pid)
        sampler.start()
        time.sleep(0.5)
        rss_idle_mb = sampler.max_mb(0, time.monotonic())
        say(f"{PUBLISHERS} publishers ready, flooding for {seconds:g} s")
        t_go = time.monotonic()
        _tell(pubs, "go")
        sent = [_line(p, "sent", time.monotonic() + seconds + 300) for p in pubs]
        t_done = time.monotonic()
        flood = [int(w[1]) for w in sent]
        flood_s = [float(w[2]) for w in sent]
        say(f"published {sum(flood):,} messages; waiting for the recorder to catch up")
        t_idle = wait_idle(rec.pid)
        _tell(pubs, "last")
        published = [int(_line(p, "sent", time.monotonic() + 60)[1]) for p in pubs]
        wait_idle(rec.pid)
        rec.send_signal(signal.SIGINT)
        status = _reap(rec, 120)
        sampler.stop.set()
        _tell(pubs, "exit")
    finally:
        _stop(procs)
        for f in logs.values():
            f.close()
    if status != 0:
        raise RuntimeError(f"cuppe record exited {status}: {Path(logs['recorder'].name).read_text()[-2000:]}")
    say(f"recorder done (caught up {t_idle - t_done:.1f} s after the flood); reading the file back")
    got = check_file(out, dict(zip(ids, flood, strict=True)))
    say(f"{got['messages']:,} messages read back")
    meta = got["metadata"]
    gaps = json.loads(meta.get("gaps", "{}"))
    per = []
    for pid, n_flood, n_pub, dt in zip(ids, flood, published, flood_s, strict=True):
        f = got["publishers"].get(pid, {"count": 0, "first": 0, "last": 0, "missing": 0, "out_of_order": 0})
        g = int(gaps.get(pid, 0))
        per.append(
            {
                "id": pid,
                "flooded": n_flood,
                "published": n_pub,
                "publish_msg_s": n_flood / dt,
                "recorded": f["count"],
                "first": f["first"],
                "last": f["last"],
                "missing_in_file": f["missing"],
                "out_of_order": f["out_of_order"],
                "gaps_metadata": g,
                "head": max(f["first"] - 1, 0),
                "tail": n_pub - f["last"],
                "complete": (f["count"] == n_pub and f["first"] == 1 and f["last"] == n_pub and f["out_of_order"] == 0),
                "recorded_plus_gaps_eq_published": f["count"] + g == n_pub,
            }
        )
    mid = t_go + (t_done - t_go) / 2
    return {
        "size_b": size,
        "congestion_control": mode.upper(),
        "seconds": seconds,
        "publishers": per,
        "published": sum(p["published"] for p in per),
        "recorded": got["messages"],
        "publish_msg_s": sum(p["publish_msg_s"] for p in per),
        "recorder_receive_msg_s": got["receive_msg_s"],
        "gaps_metadata": int(meta.get("gaps_total", "0")),
        "gaps_in_file": sum(p["missing_in_file"] for p in per),
        "all_complete": all(p["complete"] for p in per),
        "recorded_plus_gaps_eq_published": all(p["recorded_plus_gaps_eq_published"] for p in per),
        "metadata_messages_eq_file": meta.get("messages") == str(got["messages"]),
        "catch_up_s": t_idle - t_done,
        "delay_max_s": got["delay_max_s"],
        "peak_rss_mb": max((hwm for _, _, hwm in sampler.samples), default=0) / 1024,
        "rss_idle_mb": rss_idle_mb,
        "rss_max_first_half_mb": sampler.max_mb(t_go, mid),
        "rss_max_second_half_mb": sampler.max_mb(mid, t_done),
        "rss_mb_by_s": sampler.by_second(t_go),
        "vmhwm_mb_by_s": sampler.by_second(t_go, 2),
        "file_mb": os.path.getsize(out) / 1e6,
        "read_back_msg_s": got["read_msg_s"],
        "file": out,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=60.0, help="how long every publisher floods, s (default 60)")
    ap.add_argument("--sizes", default="100,10000", help="payload bytes, comma-separated (default 100,10000)")
    ap.add_argument(
        "--modes", default="block,drop", help="congestion controls, comma-separated: block, drop (default both)"
    )
    ap.add_argument("--out", default="bench/results/load.json")
    ap.add_argument("--keep", metavar="DIR", help="keep the MCAP files in DIR (default: a temporary folder, removed)")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    modes = [m.strip().lower() for m in args.modes.split(",")]
    if any(m not in ("block", "drop") for m in modes) or any(s < 16 for s in sizes) or args.seconds <= 0:
        ap.error("--modes takes block and drop, --sizes at least 16 bytes, --seconds more than 0")
    cuppe = str(Path(sys.executable).with_name("cuppe"))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        where = args.keep or tmp
        os.makedirs(where, exist_ok=True)
        for size in sizes:
            for mode in modes:
                rows.append(one_run(cuppe, where, size, mode, args.seconds))
                if not args.keep:
                    os.remove(rows[-1].pop("file"))
    print(f"{PUBLISHERS} publishers, {args.seconds:g} s each")
    print(
        f"{'size B':>7s} {'cc':>5s} {'published':>10s} {'pub msg/s':>10s} {'recorded':>10s} {'rec msg/s':>10s} "
        f"{'gaps':>9s} {'rec+gaps=pub':>12s} {'complete':>8s} {'head/tail':>9s} {'catch-up s':>10s} "
        f"{'peak RSS MB':>11s} {'file MB':>8s} {'read msg/s':>10s}"
    )
    for r in rows:
        ht = f"{sum(p['head'] for p in r['publishers'])}/{sum(p['tail'] for p in r['publishers'])}"
        print(
            f"{r['size_b']:>7d} {r['congestion_control']:>5s} {r['published']:>10d} {r['publish_msg_s']:>10.0f} "
            f"{r['recorded']:>10d} {r['recorder_receive_msg_s']:>10.0f} {r['gaps_metadata']:>9d} "
            f"{str(r['recorded_plus_gaps_eq_published']):>12s} {str(r['all_complete']):>8s} {ht:>9s} "
            f"{r['catch_up_s']:>10.1f} {r['peak_rss_mb']:>11.0f} {r['file_mb']:>8.1f} {r['read_back_msg_s']:>10.0f}"
        )
    write_results(args.out, {"seconds": args.seconds, "publishers": PUBLISHERS, "results": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
