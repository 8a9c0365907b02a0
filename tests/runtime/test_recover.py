"""`cuppe recover`: a broken log becomes a valid, indexed file with every complete chunk."""

from __future__ import annotations

import io
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from cuppe_runtime.logs import LogError, attachments, metadata, recorded
from cuppe_runtime.recover import recover
from tests.helpers import CUPPE, Router, wait_for


def _synthetic_log() -> bytes:
    """Three channels, 3,000 messages in chunks of about 4 kB, an attachment and metadata."""
    buf = io.BytesIO()
    w = Writer(buf, compression=CompressionType.ZSTD, chunk_size=4096)
    w.start(profile="", library="test")
    w.add_attachment(1, 1, "map.pgm", "image/x-portable-graymap", b"P5 2 2 255\n\x00\x01\x02\x03")
    sid = w.register_schema("x.Raw", "", b"")
    chans = [
        w.register_channel(f"cuppe/t/{i}", "application/octet-stream", sid if i else 0, {"publisher_id": f"{i:032x}"})
        for i in range(3)
    ]
    for n in range(3000):
        w.add_message(
            chans[n % 3], log_time=1_000_000 * n, data=n.to_bytes(4, "little") * 8, publish_time=n, sequence=n // 3 + 1
        )
    w.add_metadata("cuppe.mission", {"robot": "r1"})
    w.finish()
    return buf.getvalue()


def _messages(data: bytes) -> list[tuple[str, int, int, int, bytes]]:
    reader = make_reader(io.BytesIO(data))
    return [
        (c.topic, m.log_time, m.publish_time, m.sequence, m.data)
        for _, c, m in reader.iter_messages(log_time_order=False)
    ]


def _chunk_ends(data: bytes) -> list[tuple[int, int]]:
    """(end offset, messages in it) of every chunk of a whole file."""
    from mcap.records import Message
    from mcap.stream_reader import breakup_chunk

    f = io.BytesIO(data)
    out = []
    for rec in StreamReader(f, emit_chunks=True).records:
        if isinstance(rec, Chunk):
            out.append((f.tell(), sum(isinstance(r, Message) for r in breakup_chunk(rec))))
        if isinstance(rec, DataEnd):
            break
    return out


def _has_chunk(path: Path) -> bool:
    try:
        return any(isinstance(r, Chunk) for r in StreamReader(io.BytesIO(path.read_bytes()), emit_chunks=True).records)
    except Exception:  # the file ends inside a record: it is still being written
        return False


def test_a_whole_log_is_copied_with_its_content(tmp_path: Path) -> None:
    data = _synthetic_log()
    src = tmp_path / "whole.mcap"
    src.write_bytes(data)
    out = io.BytesIO()
    st = recover(str(src), out)
    assert st.complete and st.messages == 3000 and st.channels == 3 and st.attachments == 1 and st.metadata == 1
    assert _messages(out.getvalue()) == _messages(data)
    fixed = tmp_path / "fixed.mcap"
    fixed.write_bytes(out.getvalue())
    assert attachments(str(fixed)) == attachments(str(src))
    assert metadata(str(fixed))["cuppe.mission"] == {"robot": "r1"}
    assert metadata(str(fixed))["cuppe.recover"]["stopped_by"] == "end of file"
    # the channel metadata a replay needs survives
    assert [r.attachment is None for r in recorded(str(fixed))][:3] == [False, False, False]


def test_a_cut_log_keeps_every_complete_chunk(tmp_path: Path) -> None:
    data = _synthetic_log()
    whole = _messages(data)
    chunks = _chunk_ends(data)
    ends = [e for e, _ in chunks]
    assert len(ends) > 20 and sum(n for _, n in chunks) == 3000
    src = tmp_path / "cut.mcap"
    for cut in (ends[0] - 1, ends[0], ends[5] + 17, ends[-1], ends[-1] + 40, len(data) - 8):
        src.write_bytes(data[:cut])
        out = io.BytesIO()
        st = recover(str(src), out)
        got = _messages(out.getvalue())
        # exactly the messages of the chunks that end before the cut, in order
        assert len(got) == sum(n for e, n in chunks if e <= cut), cut
        assert got == whole[: len(got)], cut
        assert st.messages == len(got)
        if cut < len(data) - 8:
            assert not st.complete
        assert st.bytes_read <= cut


def test_the_reason_for_a_cut_log_is_in_words(tmp_path: Path) -> None:
    data = _synthetic_log()
    chunks = _chunk_ends(data)
    end = chunks[5][0]
    kept = sum(n for _, n in chunks[:6])
    src, fixed = tmp_path / "cut.mcap", tmp_path / "fixed.mcap"
    in_a_record = "the file ends in the middle of a record"
    cases = [  # the stream reader said "error: unpack requires a buffer of 8 bytes" and "EndOfFile" for these
        (17, in_a_record, f"dropped the last 17 bytes: {in_a_record}"),
        (1, in_a_record, f"dropped the last 1 byte: {in_a_record}"),
        (
            0,
            "the file ends after a complete record, without the summary and footer of a finished log",
            "the file ends after a complete record, without the summary and footer of a finished log",
        ),
    ]
    for extra, reason, how in cases:
        src.write_bytes(data[: end + extra])
        st = recover(str(src), io.BytesIO())
        assert (st.stopped_by, st.messages, st.bytes_read) == (reason, kept, end)
        proc = subprocess.run(
            [CUPPE, "recover", str(src), "-o", str(fixed), "--force"], capture_output=True, text=True, timeout=60
        )
        assert (proc.returncode, proc.stderr) == (0, "")
        assert proc.stdout == f"recovered {kept} messages on 3 channels to {fixed}; {how}\n"
        assert metadata(str(fixed))["cuppe.recover"]["stopped_by"] == reason
    src.write_bytes(data[:20])
    with pytest.raises(
        LogError, match=re.escape(f"{src}: not an MCAP log (it ends after 20 bytes, before its first complete record)")
    ):
        recover(str(src), io.BytesIO())


@pytest.mark.parametrize("content", [b"", b"hello", b"\x89MCAP0\r\n"[:5], bytes(range(256)) * 4])
def test_no_mcap_is_a_log_error(tmp_path: Path, content: bytes) -> None:
    p = tmp_path / "x.mcap"
    p.write_bytes(content)
    with pytest.raises(LogError, match="not an MCAP log"):
        recover(str(p), io.BytesIO())


def test_cuppe_recover_bad_input_is_one_line_and_keeps_files(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a log at all")
    good = tmp_path / "good.mcap"
    good.write_bytes(_synthetic_log())
    existing = tmp_path / "existing.mcap"
    existing.write_bytes(b"keep me")
    cases = [
        (
            [str(tmp_path / "missing.mcap"), "-o", str(tmp_path / "o1.mcap")],
            f"{tmp_path / 'missing.mcap'}: no such log",
        ),
        ([str(tmp_path), "-o", str(tmp_path / "o2.mcap")], f"{tmp_path}: is a directory, not an MCAP log"),
        ([str(junk), "-o", str(tmp_path / "o3.mcap")], f"{junk}: not an MCAP log"),
        ([str(good), "-o", str(existing)], f"{existing}: exists"),
        ([str(good), "-o", str(good), "--force"], f"{good}: is the log being recovered"),
    ]
    for argv, message in cases:
        proc = subprocess.run([CUPPE, "recover", *argv], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"cuppe recover: error: {message}"), proc.stderr
    assert existing.read_bytes() == b"keep me"
    assert not any((tmp_path / f"o{i}.mcap").exists() for i in (1, 2, 3))
    assert len(_messages(good.read_bytes())) == 3000


@pytest.mark.timeout(90)
def test_the_log_of_a_killed_recorder_is_recovered(router: Router, tmp_path: Path) -> None:
    from cuppe_runtime.bus import ZenohOptions, open_bus

    ep = router.endpoint
    broken = tmp_path / "killed.mcap"
    rec = subprocess.Popen(
        [CUPPE, "record", "-o", str(broken), "--connect", ep, "--no-map", "-k", "cuppe/t/**"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    with open_bus(ZenohOptions(connect=(ep,))) as bus:
        wait_for(
            lambda: bool(bus.alive("cuppe/_/alive/recorder/**")), timeout_s=30, what="the recorder"
        )  # it subscribes first
        pub = bus.publisher("cuppe/t/n", "cuppe.v1.MissionSummary")
        n = 0
        # publish until a chunk has reached the file (the recorder ends one every second), then a little more
        while not _has_chunk(broken):
            n += 1
            pub.put(b"x" * 100, n)
            time.sleep(0.001)
        for _ in range(200):
            n += 1
            pub.put(b"x" * 100, n)
        os.kill(rec.pid, signal.SIGKILL)
        rec.wait(timeout=30)
    before = subprocess.run([CUPPE, "info", str(broken)], capture_output=True, text=True, timeout=60)
    assert before.returncode == 2 and "not a readable MCAP log" in before.stderr  # no summary section, no footer
    fixed = tmp_path / "fixed.mcap"
    proc = subprocess.run([CUPPE, "recover", str(broken), "-o", str(fixed)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    got = list(recorded(str(fixed)))
    seqs = [r.log_time_ns for r in got]
    assert len(got) >= 1 and seqs == list(range(1, len(got) + 1)), "a gap in the recovered messages"
    assert proc.stdout.startswith(f"recovered {len(got)} messages on 1 channel to {fixed}; ")
    assert proc.stdout.endswith(
        (
            "the file ends in the middle of a record\n",
            "the file ends after a complete record, without the summary and footer of a finished log\n",
        )
    ), proc.stdout
    info = subprocess.run([CUPPE, "info", str(fixed), "--json"], capture_output=True, text=True, timeout=60)
    assert info.returncode == 0, info.stderr


def test_logged_so_far_reads_a_file_being_written_up_to_its_last_complete_record(tmp_path: Path) -> None:
    from tests.helpers import Logged, logged_so_far

    data = _synthetic_log()
    whole = tmp_path / "whole.mcap"
    whole.write_bytes(data)
    full = logged_so_far(whole)
    assert full.messages == len(full.topics) == 3000
    assert full.topics == tuple(r.key for r in recorded(str(whole)))
    assert (full.attachments, full.metadata) == (("map.pgm",), ("cuppe.mission",))
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    half = logged_so_far(cut)
    assert 0 < half.messages < 3000 and half.topics == full.topics[: half.messages]
    assert half.attachments == ("map.pgm",) and half.metadata == ()
    assert logged_so_far(tmp_path / "missing.mcap") == Logged(0, (), (), ())
