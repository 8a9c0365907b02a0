"""Every kind of MCAP log the tests write is read by an independent reader: @mcap/core (TypeScript).

The project writes and reads its logs with the same Python ``mcap`` package, so a file that only
that package accepts (a wrong record length, an index pointing a few bytes off, a bad CRC that it
does not check, a chunk it decompresses leniently) would pass every other test and still be
rejected by Foxglove and the other tools people open logs with. Here the reference TypeScript
reader (``@mcap/core`` over ``@mcap/nodejs``'s file reader, with ``@mcap/support``'s zstd/lz4
decompressors; ``tests/js/read_mcap.mjs``) opens each file through its summary and indexes,
reads every message (chunk CRCs checked), attachment and metadata record, and what it finds must
equal what the Python side says the file holds: messages per topic, the total, the schemas, the
attachment and metadata names, and the first and last log time.

The logs: the one ``cuppe mission`` writes (the ``small_mission`` fixture) and the golden logs,
one written by the
recorder's :class:`~cuppe_runtime.recorder.McapSink` directly (protobuf with and without the
project's attachment, text without a schema, the map's attachments; and one with no message at
all), and two rebuilt by :func:`~cuppe_runtime.recover.recover` from copies of the mission log cut
short: at two thirds, and just after its last chunk.

Needs node and npm: the tests are skipped where either is missing, or where npm cannot reach the
registry to install the pinned packages (``tests/js/package.json`` and its lock file). The
install is cached outside the repository, so only the first run on a machine pays for it.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd
from mcap.stream_reader import StreamReader

from cuppe_runtime.bus import ATTACHMENT, Received
from cuppe_runtime.logs import attachments, metadata
from cuppe_runtime.recorder import McapSink
from cuppe_runtime.recover import RecoverStats, recover
from schemas.cuppe.v1.mission_pb2 import MissionSummary
from tests.helpers import NETWORK_ERRORS, SmallMission, npm_reason

JS = Path(__file__).resolve().parent.parent / "js"
PACKAGE_FILES = ("package.json", "package-lock.json")
SCRIPT = "read_mcap.mjs"
NPM_TIMEOUT_S = 300
NODE_TIMEOUT_S = 120


def _cache_dir() -> Path:
    """Where the packages are installed: one directory per content of the package files, under
    ``$CUPPE_NODE_CACHE`` or ``~/.cache/cuppe-node-reader`` (never in the repository)."""
    h = hashlib.sha256()
    for name in PACKAGE_FILES:
        h.update(name.encode() + b"\0" + (JS / name).read_bytes() + b"\0")
    base = os.environ.get("CUPPE_NODE_CACHE") or str(Path.home() / ".cache" / "cuppe-node-reader")
    return Path(base) / h.hexdigest()[:16]


def _install(npm: str, target: Path) -> None:
    """``npm ci`` of the pinned packages into ``target``, unless it is there already.

    Installed into a temporary sibling and renamed into place, so a ``node_modules`` in ``target``
    is always a complete one (an install that was interrupted is not reused).
    """
    if (target / "node_modules").is_dir():
        return
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f"{target.name}.", dir=target.parent))
    try:
        for name in PACKAGE_FILES:
            shutil.copyfile(JS / name, tmp / name)
        cmd = [npm, "ci", "--no-audit", "--no-fund", "--prefer-offline", "--ignore-scripts"]
        env = {**os.environ, "npm_config_update_notifier": "false"}
        try:
            proc = subprocess.run(
                cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=NPM_TIMEOUT_S, stdin=subprocess.DEVNULL
            )
        except subprocess.TimeoutExpired:
            pytest.skip(f"npm ci of @mcap/core did not finish in {NPM_TIMEOUT_S} s (is the npm registry reachable?)")
        if proc.returncode != 0:
            reason = npm_reason(proc.stderr)
            if any(e in proc.stderr for e in NETWORK_ERRORS):
                pytest.skip(f"npm cannot reach the registry to install @mcap/core: {reason}")
            pytest.fail(f"npm ci of tests/js failed (exit {proc.returncode}): {reason}\n{proc.stderr}", pytrace=False)
        if target.exists() and not (target / "node_modules").is_dir():
            shutil.rmtree(target)  # left by something else: not an install
        try:
            os.rename(tmp, target)
        except OSError:  # another session installed it meanwhile
            if not (target / "node_modules").is_dir():
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


@dataclass(frozen=True)
class NodeReader:
    """``tests/js/read_mcap.mjs`` run by node beside the installed packages."""

    node: str
    dir: Path

    def read(self, *paths: Path) -> dict[str, dict[str, Any]]:
        """What @mcap/core finds in each file, by path (without the ``path`` key); fails the test
        naming the file and @mcap/core's error when any file cannot be read."""
        proc = subprocess.run(
            [self.node, SCRIPT, *(str(p) for p in paths)],
            cwd=self.dir,
            capture_output=True,
            text=True,
            timeout=NODE_TIMEOUT_S,
            stdin=subprocess.DEVNULL,
        )
        assert proc.returncode == 0, f"@mcap/core cannot read what we wrote (exit {proc.returncode}):\n{proc.stderr}"
        out: dict[str, dict[str, Any]] = {}
        for line in proc.stdout.splitlines():
            found = json.loads(line)
            out[found.pop("path")] = found
        assert sorted(out) == sorted(str(p) for p in paths), proc.stdout
        return out


@pytest.fixture(scope="session")
def node_reader() -> NodeReader:
    """The independent reader, installed once per machine (cached: see :func:`_cache_dir`)."""
    node, npm = shutil.which("node"), shutil.which("npm")
    missing = [name for name, found in (("node", node), ("npm", npm)) if found is None]
    if missing or node is None or npm is None:
        pytest.skip(
            f"the independent MCAP reader (@mcap/core) needs node and npm: {' and '.join(missing)} not found on PATH"
        )
    target = _cache_dir()
    _install(npm, target)
    # The script is copied on every run (it is small): an edit to it needs no new install.
    # Beside node_modules, its imports resolve from there (ESM does not look at NODE_PATH).
    fd, tmp = tempfile.mkstemp(prefix=".read_mcap.", suffix=".mjs", dir=target)
    os.close(fd)
    shutil.copyfile(JS / SCRIPT, tmp)
    os.chmod(tmp, 0o644)
    os.replace(tmp, target / SCRIPT)
    return NodeReader(node, target)


def python_view(path: Path) -> dict[str, Any]:
    """What the Python side says the file holds, in the shape of read_mcap.mjs's output: message
    counts from the summary's statistics (per channel, summed per topic), the summary's schemas,
    and the attachment and metadata names from :mod:`cuppe_runtime.logs`."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None, f"{path}: no summary or no statistics"
    st = summary.statistics
    channels: dict[str, int] = {}
    for cid, n in st.channel_message_counts.items():
        if n:
            topic = summary.channels[cid].topic
            channels[topic] = channels.get(topic, 0) + n
    return {
        "messages": st.message_count,
        "channels": channels,
        "schemas": sorted(s.name for s in summary.schemas.values()),
        "attachments": sorted(attachments(str(path))),
        "metadata": sorted(metadata(str(path))),
        "start": str(st.message_start_time) if st.message_count else None,
        "end": str(st.message_end_time) if st.message_count else None,
    }


def sorted_names(found: dict[str, Any]) -> dict[str, Any]:
    """read_mcap.mjs's output with its name lists in sorted order (the order is the file's)."""
    return {k: sorted(v) if isinstance(v, list) else v for k, v in found.items()}


def test_the_logs_the_tests_write_are_read_by_mcap_core(node_reader: NodeReader, small_mission: SmallMission) -> None:
    golden = sorted((Path(__file__).parents[1] / "data" / "golden").glob("*.mcap"))
    assert golden
    logs = [small_mission.log, *golden]
    found = node_reader.read(*logs)
    for log in logs:
        expected = python_view(log)
        assert expected["messages"] > 0 and expected["attachments"] and "cuppe.recorder" in expected["metadata"]
        assert sorted_names(found[str(log)]) == expected, log


def _sink_log(path: Path, samples: list[Received], *, with_map: bool) -> None:
    with open(path, "wb") as f:
        sink = McapSink(f, metadata={"robot": "r1", "map": "tiny.pgm"})
        if with_map:
            sink.add_map(
                [("tiny.pgm", b"P5 2 2 255\n\x00\x01\x02\x03"), ("tiny.yaml", b"resolution: 0.1\n")], {"name": "tiny"}
            )
        for s in samples:
            sink.put(s)
        sink.close()


def test_a_log_the_recorder_writes_itself_is_read_by_mcap_core(node_reader: NodeReader, tmp_path: Path) -> None:
    t0 = 1_700_000_000_000_000_000
    pub = bytes(range(16))
    summary = MissionSummary(cups_collected=3).SerializeToString()
    pb = "application/protobuf;cuppe.v1.MissionSummary"
    samples = [  # with the project's attachment: the log time is the attachment's
        Received(
            "cuppe/r1/summary", summary, pb, ATTACHMENT.pack(pub, seq, t0 + seq * 1_000_000), t0 + seq * 1_000_000 + 500
        )
        for seq in (1, 2, 3)
    ] + [  # without: the log time is the receive time; a protobuf schema, and none for text
        Received("cuppe/r2/summary", summary, pb, None, t0 + 9_000_000),
        Received("cuppe/note", b"hello from elsewhere", "text/plain", None, t0 + 5_000_000),
    ]
    full, empty = tmp_path / "sink.mcap", tmp_path / "empty.mcap"
    _sink_log(full, samples, with_map=True)
    _sink_log(empty, [], with_map=False)
    found = node_reader.read(full, empty)
    assert (
        sorted_names(found[str(full)])
        == python_view(full)
        == {
            "messages": 5,
            "channels": {"cuppe/r1/summary": 3, "cuppe/r2/summary": 1, "cuppe/note": 1},
            "schemas": ["cuppe.v1.MissionSummary"],
            "attachments": ["tiny.pgm", "tiny.yaml"],
            "metadata": ["cuppe.map", "cuppe.mission", "cuppe.recorder"],
            "start": str(t0 + 1_000_000),
            "end": str(t0 + 9_000_000),
        }
    )
    assert (
        sorted_names(found[str(empty)])
        == python_view(empty)
        == {
            "messages": 0,
            "channels": {},
            "schemas": [],
            "attachments": [],
            "metadata": ["cuppe.mission", "cuppe.recorder"],
            "start": None,
            "end": None,
        }
    )


def _last_chunk_end(data: bytes) -> int:
    """The offset just past the log's last chunk."""
    f = io.BytesIO(data)
    end = 0
    for rec in StreamReader(f, emit_chunks=True).records:
        if isinstance(rec, Chunk):
            end = f.tell()
        elif isinstance(rec, DataEnd):
            break
    assert end, "a log without a chunk"
    return end


def test_recovered_logs_are_read_by_mcap_core(
    node_reader: NodeReader, small_mission: SmallMission, tmp_path: Path
) -> None:
    data = small_mission.log.read_bytes()
    whole = python_view(small_mission.log)
    # At two thirds (a short mission's log is one chunk, and two thirds may fall inside it: then
    # only the map and the metadata before it are left), and a few bytes into the message index
    # records after the last chunk, as a recorder killed after a flush leaves it: every message.
    cuts = {"two_thirds": len(data) * 2 // 3, "after_chunks": _last_chunk_end(data) + 10}
    fixed: dict[str, tuple[Path, RecoverStats]] = {}
    for name, size in cuts.items():
        cut = tmp_path / f"{name}.cut.mcap"
        cut.write_bytes(data[:size])
        out_path = tmp_path / f"{name}.recovered.mcap"
        with open(out_path, "wb") as out:
            st = recover(str(cut), out)
        assert not st.complete, name
        fixed[name] = out_path, st
    found = node_reader.read(*(p for p, _ in fixed.values()))
    for name, (path, st) in fixed.items():
        view = found[str(path)]
        assert sorted_names(view) == python_view(path), name
        assert view["messages"] == st.messages <= whole["messages"], name
        assert "cuppe.recover" in view["metadata"], name
    after = found[str(fixed["after_chunks"][0])]
    assert {k: after[k] for k in ("messages", "channels", "start", "end")} == {
        k: whole[k] for k in ("messages", "channels", "start", "end")
    }
