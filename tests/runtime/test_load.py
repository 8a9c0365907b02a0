"""The recorder under load, the short version of ``bench/bench_load.py``: three publisher processes
(the project's publisher) flood `cuppe record` through `cuppe router` for 1 s, with 100 B and
10 kB payloads (10 kB ones went through zenoh's shared memory, which lost some under load; see
``ZenohOptions.config``), once with CongestionControl.BLOCK and once with DROP. The benchmark runs the processes and says what every
publisher sent; the files are checked here, with the project's replay API.

What must hold, whatever the machine's speed: with BLOCK, every publisher's sequence numbers in the
file are exactly 1..N, N what it sent, and the recorder counted no gap. With DROP, whatever was
dropped: per publisher, the recorded messages plus the gaps the recorder wrote into its metadata
fill the range from the first to the last recorded sequence number exactly. That they also add up
to what was sent is not asserted: messages dropped before a publisher's first recorded one are not
a gap to a recorder (it cannot tell them from a publisher that was there before it), nor are those
after its last (the benchmark's last message, put once the recorder is idle, makes that unlikely,
not impossible).
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections import defaultdict
from itertools import islice
from pathlib import Path
from typing import Any

import pytest
from foxglove_schemas_protobuf.Log_pb2 import Log

from cuppe_runtime.bus import Attachment
from cuppe_runtime.logs import messages, metadata, recorded

BENCH = Path(__file__).parents[2] / "bench" / "bench_load.py"


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[int, str], dict[str, Any]]:
    tmp = tmp_path_factory.mktemp("load")
    proc = subprocess.run(
        [
            sys.executable,
            str(BENCH),
            "--seconds",
            "1",
            "--sizes",
            "100,10000",
            "--modes",
            "block,drop",
            "--keep",
            str(tmp),
            "--out",
            str(tmp / "load.json"),
        ],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return {(r["size_b"], r["congestion_control"]): r for r in json.loads((tmp / "load.json").read_text())["results"]}


SIZES = pytest.mark.parametrize("size", [100, 10_000])


def read(run: dict[str, Any]) -> tuple[str, dict[str, int], dict[str, list[int]], dict[str, str]]:
    """A run's file, what every publisher sent (by publisher id, hex), every publisher's sequence
    numbers in the file (read completely), sorted, and the recorder's metadata record."""
    seqs: dict[str, list[int]] = defaultdict(list)
    for r in recorded(run["file"], "cuppe/load/**"):
        att = Attachment.unpack(r.attachment)
        assert att is not None
        seqs[att.publisher.hex()].append(att.sequence)
    sent = {p["id"]: p["published"] for p in run["publishers"]}
    return run["file"], sent, {k: sorted(v) for k, v in seqs.items()}, metadata(run["file"])["cuppe.recorder"]


@SIZES
@pytest.mark.timeout(300)
def test_with_block_every_message_of_three_publishers_is_in_the_file(
    runs: dict[tuple[int, str], dict[str, Any]], size: int
) -> None:
    path, sent, seqs, rec = read(runs[size, "BLOCK"])
    assert len(sent) == 3 and all(n > 0 for n in sent.values())
    assert set(seqs) == set(sent)
    for pid, n in sent.items():
        assert seqs[pid] == list(range(1, n + 1)), pid
    assert rec["gaps_total"] == "0" and set(json.loads(rec["gaps"]).values()) <= {0}
    assert rec["messages"] == str(sum(sent.values())) and rec["publishers"] == "3" and rec["stopped_by"] == "signal"
    # The payloads decode as what their encoding says (a foxglove.Log of the size asked for).
    first = [m for _, _, m in islice(messages(path, "cuppe/load/**"), 3)]
    assert all(isinstance(m, Log) and m.ByteSize() == size for m in first)


@SIZES
@pytest.mark.timeout(300)
def test_with_drop_the_recorder_counts_every_message_missing_between_the_first_and_the_last(
    runs: dict[tuple[int, str], dict[str, Any]], size: int
) -> None:
    _, sent, seqs, rec = read(runs[size, "DROP"])
    assert set(seqs) <= set(sent) and seqs, "nothing recorded"
    gaps = json.loads(rec["gaps"])
    for pid, s in seqs.items():
        assert len(set(s)) == len(s), f"{pid}: a sequence number twice"
        assert 1 <= s[0] and s[-1] <= sent[pid]
        assert len(s) + gaps.get(pid, 0) == s[-1] - s[0] + 1, pid
    assert set(gaps) <= set(seqs)
    assert int(rec["gaps_total"]) == sum(gaps.values())
    assert rec["messages"] == str(sum(len(s) for s in seqs.values()))
