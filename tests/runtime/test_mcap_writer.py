"""The recorder's own MCAP writer writes files that the mcap package reads back exactly, with
every CRC, index and summary offset right."""

from __future__ import annotations

import io
import struct

import pytest
import zstandard
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd, MessageIndex
from mcap.stream_reader import CRCValidationError, StreamReader

from cuppe_runtime.mcap_format import MAGIC
from cuppe_runtime.mcap_writer import McapWriter


def written(chunk_size: int = 600) -> tuple[bytes, list[tuple[int, int, bytes, int, int]]]:
    """A file with two schemas, three channels, an attachment, two metadata records and 500
    messages over many chunks; and the messages as (channel, log time, data, publish time, sequence)."""
    buf = io.BytesIO()
    w = McapWriter(buf, profile="p", library="test", chunk_size=chunk_size)
    s1 = w.register_schema("cuppe.v1.A", "protobuf", b"\x01\x02")
    s2 = w.register_schema("cuppe.v1.B", "protobuf", b"")
    c0 = w.register_channel("cuppe/a", "protobuf", s1, {"zenoh_encoding": "application/protobuf;cuppe.v1.A"})
    c1 = w.register_channel("cuppe/b", "protobuf", s2)
    w.add_metadata("first", {"k": "v", "empty": ""})
    msgs = []
    for i in range(500):
        if i == 250:
            c2 = w.register_channel("foreign/raw", "text/plain", 0, {"publisher_id": "ab"})
            w.add_attachment(10, 11, "map.yaml", "application/x-yaml", b"image: map.pgm\n")
        cid = (c0, c1, c2)[i % 3] if i >= 250 else (c0, c1)[i % 2]
        m = (cid, 10_000 - 7 * i, b"m%d" % i * (i % 5), 5 * i, (i * 2_654_435_761) % (1 << 32))
        w.add_message(*m)
        msgs.append(m)
    w.add_metadata("last", {"n": "500"})
    w.finish()
    return buf.getvalue(), msgs


def test_the_mcap_package_reads_back_every_message_schema_channel_attachment_and_metadata() -> None:
    data, msgs = written()
    r = make_reader(io.BytesIO(data))
    got = [
        (m.channel_id, m.log_time, m.data, m.publish_time, m.sequence)
        for _, _, m in r.iter_messages(log_time_order=False)
    ]
    assert got == msgs
    assert [m.log_time for _, _, m in r.iter_messages()] == sorted(m[1] for m in msgs)
    summary = r.get_summary()
    assert summary is not None
    assert {i: (s.name, s.encoding, s.data) for i, s in summary.schemas.items()} == {
        1: ("cuppe.v1.A", "protobuf", b"\x01\x02"),
        2: ("cuppe.v1.B", "protobuf", b""),
    }
    assert {i: (c.topic, c.message_encoding, c.schema_id, c.metadata) for i, c in summary.channels.items()} == {
        0: ("cuppe/a", "protobuf", 1, {"zenoh_encoding": "application/protobuf;cuppe.v1.A"}),
        1: ("cuppe/b", "protobuf", 2, {}),
        2: ("foreign/raw", "text/plain", 0, {"publisher_id": "ab"}),
    }
    st = summary.statistics
    assert st is not None
    assert (st.message_count, st.schema_count, st.channel_count, st.attachment_count, st.metadata_count) == (
        500,
        2,
        3,
        1,
        2,
    )
    assert (st.message_start_time, st.message_end_time) == (10_000 - 7 * 499, 10_000)
    assert st.channel_message_counts == {c: sum(1 for m in msgs if m[0] == c) for c in (0, 1, 2)}
    assert st.chunk_count == len(summary.chunk_indexes) > 20
    assert [(a.name, a.media_type, a.data, a.log_time, a.create_time) for a in r.iter_attachments()] == [
        ("map.yaml", "application/x-yaml", b"image: map.pgm\n", 10, 11)
    ]
    assert [(m.name, m.metadata) for m in r.iter_metadata()] == [
        ("first", {"k": "v", "empty": ""}),
        ("last", {"n": "500"}),
    ]


def test_every_crc_holds_and_every_message_index_entry_points_at_its_message() -> None:
    data, msgs = written()
    records = list(StreamReader(io.BytesIO(data), validate_crcs=True, emit_chunks=True).records)
    (data_end,) = [r for r in records if isinstance(r, DataEnd)]
    assert data_end.data_section_crc != 0  # set, and checked by the reader
    entries = 0
    for i, rec in enumerate(records):
        if not isinstance(rec, Chunk):
            continue
        body = zstandard.ZstdDecompressor().decompress(rec.data, max_output_size=rec.uncompressed_size)
        assert len(body) == rec.uncompressed_size
        j = i + 1
        times = []
        while j < len(records) and isinstance(records[j], MessageIndex):
            idx = records[j]
            for log_time, offset in idx.records:
                opcode, _length, channel_id, _seq, t = struct.unpack_from("<BQHIQ", body, offset)
                assert (opcode, channel_id, t) == (5, idx.channel_id, log_time)
                times.append(t)
            j += 1
        entries += len(times)
        if times:
            assert (rec.message_start_time, rec.message_end_time) == (min(times), max(times))
    assert entries == len(msgs)
    i = data.index(b"empty")  # in a metadata record, which only the data section's CRC covers
    with pytest.raises(CRCValidationError, match="DataEnd"):
        list(StreamReader(io.BytesIO(data[:i] + b"EMPTY" + data[i + 5 :]), validate_crcs=True).records)


def test_the_chunk_indexes_and_summary_offsets_point_at_their_records() -> None:
    data, _ = written()
    assert data.startswith(MAGIC) and data.endswith(MAGIC)
    summary_start, offset_start, _crc = struct.unpack_from("<QQI", data, len(data) - 8 - 20)
    groups = {}
    at = offset_start
    while data[at] == 0x0E:
        opcode, start, length = struct.unpack_from("<BQQ", data, at + 9)
        groups[opcode] = (start, length)
        at += 9 + 17
    assert set(groups) == {3, 4, 11, 8, 10, 13}  # schemas, channels, statistics, chunk, attachment, metadata indexes
    assert min(s for s, _ in groups.values()) == summary_start
    for opcode, (start, length) in groups.items():
        end = start + length
        while start < end:  # the group is a run of records of its opcode, exactly
            assert data[start] == opcode
            start += 9 + struct.unpack_from("<Q", data, start + 1)[0]
        assert start == end
    r = make_reader(io.BytesIO(data))
    summary = r.get_summary()
    assert summary is not None
    for ci in summary.chunk_indexes:
        assert data[ci.chunk_start_offset] == 0x06
        assert 9 + struct.unpack_from("<Q", data, ci.chunk_start_offset + 1)[0] == ci.chunk_length
        for cid, off in ci.message_index_offsets.items():
            assert data[off] == 0x07 and struct.unpack_from("<H", data, off + 9)[0] == cid
        assert ci.message_index_length == sum(
            9 + struct.unpack_from("<Q", data, off + 1)[0] for off in ci.message_index_offsets.values()
        )


def test_an_empty_file_is_valid_and_a_stream_without_tell_is_enough() -> None:
    class Pipe:
        def __init__(self) -> None:
            self.parts: list[bytes] = []

        def write(self, b: bytes) -> int:
            self.parts.append(bytes(b))
            return len(b)

        def flush(self) -> None:
            pass

    p = Pipe()
    McapWriter(p).finish()  # type: ignore[arg-type]
    r = make_reader(io.BytesIO(b"".join(p.parts)))
    assert list(r.iter_messages()) == []
    summary = r.get_summary()
    assert summary is not None and summary.statistics is not None and summary.statistics.message_count == 0


def test_more_channels_than_mcap_can_number_is_an_error_naming_the_topic() -> None:
    w = McapWriter(io.BytesIO())
    for i in range(1 << 16):
        w.register_channel(f"t/{i}", "x")
    with pytest.raises(ValueError, match="more than 65,536 channels.*'t/overflow'"):
        w.register_channel("t/overflow", "x")


def test_a_bad_message_is_refused_before_anything_is_written() -> None:
    buf = io.BytesIO()
    w = McapWriter(buf)
    c = w.register_channel("t", "x")
    w.add_message(c, 5, b"ok", 5, 1)
    with pytest.raises(struct.error):
        w.add_message(c, 6, b"too far", 6, 1 << 32)  # the sequence field has 32 bits
    with pytest.raises(struct.error):
        w.add_message(c, -1, b"before 1970", 6, 2)
    with pytest.raises(ValueError, match="channel 7 was never registered"):
        w.add_message(7, 7, b"nowhere", 7, 3)
    w.finish()
    r = make_reader(io.BytesIO(buf.getvalue()))
    assert [(m.log_time, m.data) for _, _, m in r.iter_messages()] == [(5, b"ok")]
    summary = r.get_summary()
    assert summary is not None and summary.statistics is not None
    assert (summary.statistics.message_count, summary.statistics.message_end_time) == (1, 5)
    list(StreamReader(io.BytesIO(buf.getvalue()), validate_crcs=True).records)
