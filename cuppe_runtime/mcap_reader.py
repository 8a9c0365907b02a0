"""The messages of an indexed MCAP file in log-time order, fast: the reading side of
:mod:`cuppe_runtime.mcap_writer`.

The ``mcap`` package's seeking reader orders messages with a heap of Python objects whose ``__lt__``
is Python code, and builds a record object per message; on the logs of this project that was most
of the replay API's time. Here the summary (schemas, channels, chunk indexes) is still read by the
``mcap`` package, but every chunk is decompressed and its message records are unpacked with
``struct``, and the heap holds plain tuples. The order is the package's, exactly: by log time, then
by the offset of the chunk in the file, then by the offset of the message in the chunk, chunks
being opened when their first log time comes up.

A file that this fast path does not cover (no summary, no chunk indexes, a compression other than
zstd or none) is read by the ``mcap`` package's reader, with the same result.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterator
from typing import Any, BinaryIO

import zstandard
from mcap.exceptions import McapError
from mcap.reader import make_reader

from cuppe_runtime.mcap_format import CHUNK_HEAD, MESSAGE_FIELDS, RECORD, U32, U64, Opcode

__all__ = ["in_log_order"]

_MESSAGE = int(Opcode.MESSAGE)  # a plain int: compared once per record
_MAX_CHUNK = 1 << 31
"""The largest uncompressed chunk read (a corrupted size field must not allocate gigabytes)."""

Row = tuple[Any, Any, int, int, bytes]
"""(schema or None, channel, log time, sequence, payload)."""


def in_log_order(stream: BinaryIO) -> Iterator[Row]:
    """Every message of the file, by log time, as (schema or None, channel, log time, sequence,
    payload). Raises what the ``mcap`` package raises on a broken file, or ``ValueError``,
    ``struct.error`` or ``zstandard.ZstdError`` on a broken chunk."""
    reader = make_reader(stream)
    summary = reader.get_summary()
    if (
        summary is None
        or not summary.chunk_indexes
        or any(ci.compression not in ("zstd", "") for ci in summary.chunk_indexes)
    ):
        for schema, channel, msg in reader.iter_messages(log_time_order=True):
            yield schema, channel, msg.log_time, msg.sequence, msg.data
        return
    channels, schemas = summary.channels, summary.schemas
    # A chunk's row: (first log time, offset, -1, its place in the index, its index); the place
    # keeps two entries for one chunk (a broken summary) from comparing their indexes.
    heap: list[tuple[Any, ...]] = [
        (ci.message_start_time, ci.chunk_start_offset, -1, k, ci) for k, ci in enumerate(summary.chunk_indexes)
    ]
    heapq.heapify(heap)
    pop, push = heapq.heappop, heapq.heappush
    zstd = zstandard.ZstdDecompressor()
    known: dict[int, tuple[Any, Any]] = {}
    while heap:
        item = pop(heap)
        if item[2] < 0:  # a chunk whose first log time has come: its messages join the heap
            for row in _messages(stream, item[4], zstd):
                push(heap, row)
            continue
        log_time, _, _, cid, seq, data = item
        pair = known.get(cid)
        if pair is None:
            listed = channels.get(cid)
            if listed is None:
                raise McapError(f"a message of channel {cid}, which the summary does not list")
            pair = known[cid] = (schemas.get(listed.schema_id) if listed.schema_id else None, listed)
        yield pair[0], pair[1], log_time, seq, data


def _messages(stream: BinaryIO, ci: Any, zstd: zstandard.ZstdDecompressor) -> list[tuple[Any, ...]]:
    """The message records of the chunk that ``ci`` indexes, as heap rows."""
    stream.seek(ci.chunk_start_offset)
    rec = stream.read(ci.chunk_length)
    if len(rec) < 9 + CHUNK_HEAD.size + 4:
        raise McapError(f"the chunk at {ci.chunk_start_offset} is cut short")
    opcode, length = RECORD.unpack_from(rec, 0)
    if opcode != Opcode.CHUNK:
        raise McapError(f"no chunk at offset {ci.chunk_start_offset} (opcode {opcode:#x})")
    _, _, size, _ = CHUNK_HEAD.unpack_from(rec, 9)
    at = 9 + CHUNK_HEAD.size
    (n,) = U32.unpack_from(rec, at)
    compression = rec[at + 4 : at + 4 + n].decode()
    at += 4 + n
    (n,) = U64.unpack_from(rec, at)
    data = rec[at + 8 : at + 8 + n]
    if len(data) != n:
        raise McapError(f"the chunk at {ci.chunk_start_offset} is cut short")
    if compression == "zstd":
        if size > _MAX_CHUNK:
            raise ValueError(f"the chunk at {ci.chunk_start_offset} claims {size} bytes uncompressed")
        body = zstd.decompress(data, max_output_size=size)
    else:
        body = data
    rows = []
    off, end, chunk = 0, len(body), ci.chunk_start_offset
    unpack_record, unpack_head = RECORD.unpack_from, MESSAGE_FIELDS.unpack_from
    while off < end:
        opcode, length = unpack_record(body, off)
        start = off + 9
        stop = start + length
        if stop > end:
            raise McapError(f"a record in the chunk at {chunk} runs past its end")
        if opcode == _MESSAGE:
            cid, seq, log_time, _ = unpack_head(body, start)
            rows.append((log_time, chunk, off, cid, seq, body[start + MESSAGE_FIELDS.size : stop]))
        off = stop
    return rows
