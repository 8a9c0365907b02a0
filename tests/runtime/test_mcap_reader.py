"""The fast reader gives the mcap package's log-time order exactly, on whatever wrote the file."""

from __future__ import annotations

import io
import random

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

from cuppe_runtime.mcap_reader import in_log_order
from cuppe_runtime.mcap_writer import McapWriter

# Log times with many ties, out of order within and across chunks.
RNG = random.Random(7)
MESSAGES = [(i % 3, RNG.randrange(50), f"m{i}".encode() * RNG.randrange(1, 9), i) for i in range(600)]


def ours() -> bytes:
    buf = io.BytesIO()
    w = McapWriter(buf, chunk_size=700)
    s = w.register_schema("x.A", "protobuf", b"")
    ids = [w.register_channel(f"t/{k}", "protobuf" if k else "text/plain", s if k else 0) for k in range(3)]
    for c, t, data, seq in MESSAGES:
        w.add_message(ids[c], t, data, t, seq)
    w.finish()
    return buf.getvalue()


def theirs(compression: CompressionType, chunked: bool = True) -> bytes:
    buf = io.BytesIO()
    w = Writer(
        buf,
        compression=compression,
        chunk_size=700,
        use_chunking=chunked,
        index_types=IndexType.ALL if chunked else IndexType.NONE,
    )
    w.start()
    s = w.register_schema("x.A", "protobuf", b"")
    ids = [w.register_channel(f"t/{k}", "protobuf" if k else "text/plain", s if k else 0) for k in range(3)]
    for c, t, data, seq in MESSAGES:
        w.add_message(ids[c], log_time=t, data=data, publish_time=t, sequence=seq)
    w.finish()
    return buf.getvalue()


@pytest.mark.parametrize(
    "make",
    [
        ours,
        lambda: theirs(CompressionType.ZSTD),
        lambda: theirs(CompressionType.NONE),
        lambda: theirs(CompressionType.LZ4),
        lambda: theirs(CompressionType.NONE, chunked=False),
    ],
    ids=["ours", "zstd", "uncompressed", "lz4", "unchunked"],
)
def test_the_order_and_the_messages_are_the_mcap_readers(make) -> None:  # type: ignore[no-untyped-def]
    data = make()
    expected = [
        (sc.name if sc else None, ch.topic, m.log_time, m.sequence, bytes(m.data))
        for sc, ch, m in make_reader(io.BytesIO(data)).iter_messages(log_time_order=True)
    ]
    got = [
        (sc.name if sc else None, ch.topic, t, seq, bytes(d)) for sc, ch, t, seq, d in in_log_order(io.BytesIO(data))
    ]
    assert got == expected
    assert len(got) == len(MESSAGES)
    assert [t for _, _, t, _, _ in got] == sorted(m[1] for m in MESSAGES)
    assert {(s, topic) for s, topic, *_ in got} == {(None, "t/0"), ("x.A", "t/1"), ("x.A", "t/2")}
