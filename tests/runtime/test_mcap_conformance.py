"""The readers against MCAP's conformance files (``tests/data/mcap-conformance``).

Each file is written again from its JSON description by the small writer below, which shares no
code with the project's writer; the CRCs the description records (data section, summary) prove
that the bytes are the conformance file's. Then the project's reader and the ``mcap`` package's
must both yield the description's messages, in log-time order.
"""

from __future__ import annotations

import io
import json
import struct
import zlib
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader

from cuppe_runtime.mcap_reader import in_log_order

DATA = Path(__file__).parents[1] / "data" / "mcap-conformance"
FILES = sorted(p.name for p in DATA.glob("*.json"))
MAGIC = b"\x89MCAP0\r\n"
PAD = b"\x01\xff\xff"
"""What the conformance generator appends to a record with the ``pad`` feature."""
OPCODES = {
    "Header": 1,
    "Footer": 2,
    "Schema": 3,
    "Channel": 4,
    "Message": 5,
    "Chunk": 6,
    "MessageIndex": 7,
    "ChunkIndex": 8,
    "Statistics": 11,
    "SummaryOffset": 14,
    "DataEnd": 15,
}
UNPADDED = {"Footer", "Message", "Chunk"}
"""Records whose last field runs to the record's end, or that the generator does not pad."""


def _str(s: str) -> bytes:
    return struct.pack("<I", len(s.encode())) + s.encode()


def _map(m: dict[str, str], key: str = "s", value: str = "s") -> bytes:
    def enc(kind: str, v: str) -> bytes:
        return _str(v) if kind == "s" else struct.pack(kind, int(v))

    body = b"".join(
        enc(key, k) + enc(value, v) for k, v in sorted(m.items(), key=lambda kv: int(kv[0]) if key != "s" else kv[0])
    )
    return struct.pack("<I", len(body)) + body


def _content(kind: str, f: dict[str, Any]) -> bytes:
    """A record's content from the description's fields, as the specification lays it out."""
    u = lambda fmt, *names: struct.pack(fmt, *(int(f[n]) for n in names))  # noqa: E731
    if kind == "Header":
        return _str(f["profile"]) + _str(f["library"])
    if kind == "Schema":
        data = bytes(int(b) for b in f["data"])
        return u("<H", "id") + _str(f["name"]) + _str(f["encoding"]) + struct.pack("<I", len(data)) + data
    if kind == "Channel":
        return u("<HH", "id", "schema_id") + _str(f["topic"]) + _str(f["message_encoding"]) + _map(f["metadata"])
    if kind == "Message":
        return u("<HIQQ", "channel_id", "sequence", "log_time", "publish_time") + bytes(int(b) for b in f["data"])
    if kind == "DataEnd":
        return u("<I", "data_section_crc")
    if kind == "Statistics":
        return u(
            "<QHIIIIQQ",
            "message_count",
            "schema_count",
            "channel_count",
            "attachment_count",
            "metadata_count",
            "chunk_count",
            "message_start_time",
            "message_end_time",
        ) + _map(f["channel_message_counts"], "<H", "<Q")
    if kind == "ChunkIndex":
        return (
            u("<QQQQ", "message_start_time", "message_end_time", "chunk_start_offset", "chunk_length")
            + _map(f["message_index_offsets"], "<H", "<Q")
            + u("<Q", "message_index_length")
            + _str(f["compression"])
            + u("<QQ", "compressed_size", "uncompressed_size")
        )
    if kind == "SummaryOffset":
        return u("<BQQ", "group_opcode", "group_start", "group_length")
    if kind == "Footer":
        return u("<QQ", "summary_start", "summary_offset_start")
    raise AssertionError(f"no layout for a {kind} record")


def _record(kind: str, content: bytes, pad: bool) -> bytes:
    extra = PAD if pad and kind not in UNPADDED else b""
    return struct.pack("<BQ", OPCODES[kind], len(content) + len(extra)) + content + extra


def written(description: dict[str, Any]) -> bytes:
    """The conformance file of ``description``: its records in order, the data records inside one
    uncompressed chunk (with its message indexes after it) when the variant is chunked."""
    features = set(description["meta"]["variant"]["features"])
    pad, chunked = "pad" in features, "ch" in features
    out = bytearray(MAGIC)
    chunk = bytearray()
    index: dict[int, list[tuple[int, int]]] = {}
    for r in description["records"]:
        kind, f = r["type"], dict(r["fields"])
        if kind == "DataEnd" and chunked:
            times = [t for entries in index.values() for t, _ in entries]
            head = (
                struct.pack("<QQQI", min(times), max(times), len(chunk), zlib.crc32(chunk))
                + _str("")
                + struct.pack("<Q", len(chunk))
            )
            out += _record("Chunk", head + bytes(chunk), pad)
            if "mx" in features:
                for cid, entries in sorted(index.items()):
                    body = b"".join(struct.pack("<QQ", t, o) for t, o in entries)
                    out += _record("MessageIndex", struct.pack("<HI", cid, len(body)) + body, pad)
            chunked = False
        content = _content(kind, f)
        if chunked and kind in ("Schema", "Channel", "Message"):
            if kind == "Message":
                index.setdefault(int(f["channel_id"]), []).append((int(f["log_time"]), len(chunk)))
            chunk += _record(kind, content, False)  # records inside a chunk go unpadded
            continue
        if kind == "DataEnd":
            assert zlib.crc32(out) == int(f["data_section_crc"]), "the data section is not the conformance file's"
        if kind == "Footer":  # its CRC covers the summary and the footer up to the CRC itself
            start = int(f["summary_start"]) or len(out)
            footer = struct.pack("<BQ", OPCODES[kind], len(content) + 4) + content
            assert zlib.crc32(bytes(out[start:]) + footer) == int(f["summary_crc"]), (
                "the summary is not the conformance file's"
            )
            content += struct.pack("<I", int(f["summary_crc"]))
        out += _record(kind, content, pad)
    return bytes(out + MAGIC)


def _expected(description: dict[str, Any]) -> list[tuple[str, str, int, int, bytes]]:
    """The description's messages by log time (ties in file order), as (topic, schema, log time,
    sequence, data)."""
    channels: dict[str, tuple[str, str]] = {}
    schemas: dict[str, str] = {}
    msgs = []
    for r in description["records"]:
        f = dict(r["fields"])
        if r["type"] == "Schema":
            schemas[f["id"]] = f["name"]
        elif r["type"] == "Channel":
            channels[f["id"]] = (f["topic"], schemas[f["schema_id"]])
        elif r["type"] == "Message":
            msgs.append(
                (*channels[f["channel_id"]], int(f["log_time"]), int(f["sequence"]), bytes(int(b) for b in f["data"]))
            )
    return sorted(msgs, key=lambda m: m[2])


@pytest.mark.parametrize("name", FILES)
def test_both_readers_yield_the_conformance_files_messages_in_log_time_order(name: str) -> None:
    description = json.loads((DATA / name).read_text())
    data = written(description)
    expected = _expected(description)
    ours = [(ch.topic, sc.name, t, seq, bytes(d)) for sc, ch, t, seq, d in in_log_order(io.BytesIO(data))]
    theirs = [
        (ch.topic, sc.name, m.log_time, m.sequence, bytes(m.data))
        for sc, ch, m in make_reader(io.BytesIO(data)).iter_messages(log_time_order=True)
    ]
    assert ours == theirs == expected
    assert [seq for _, _, _, seq, _ in ours] == [0, 2, 1, 3, 4, 6, 5, 7, 8, 9]


def test_the_files_are_the_variants_named() -> None:
    assert FILES == [
        "TenMessages-ch-chx-mx-pad-rch-rsh-st-sum.json",
        "TenMessages-ch-chx-mx-rch-rsh-st-sum.json",
        "TenMessages.json",
    ]
    sizes = {name: len(written(json.loads((DATA / name).read_text()))) for name in FILES}
    # The chunk index's and footer's offsets in each description put the end of the file here.
    assert sizes == {
        "TenMessages-ch-chx-mx-pad-rch-rsh-st-sum.json": 933 + 4 * 29 + 29 + 8,
        "TenMessages-ch-chx-mx-rch-rsh-st-sum.json": 912 + 4 * 26 + 29 + 8,
        "TenMessages.json": 8 + 17 + 34 + 47 + 10 * 34 + 13 + 29 + 8,
    }


def test_a_changed_byte_fails_the_crc_check() -> None:
    description = json.loads((DATA / FILES[1]).read_text())
    description["records"][3]["fields"][1][1] = ["1", "2", "4"]  # one byte of the first message
    with pytest.raises(AssertionError, match="the data section is not the conformance file's"):
        written(description)
