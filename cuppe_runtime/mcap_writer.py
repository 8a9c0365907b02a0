"""A small MCAP writer for the recorder: chunked, zstd, indexed, with CRCs; built for speed.

The ``mcap`` package's :class:`mcap.writer.Writer` builds a record object and walks several
method calls for every message: about 4-5 us a message here, which was most of the recorder's
time per sample. This writer appends each message as one packed header and its payload to the
open chunk (``bytearray``), and keeps the chunk's message index as packed pairs per channel; the
rest (compressing, CRCs, indexes, the summary) happens once per chunk or once per file, in C.
It writes what the MCAP specification (https://mcap.dev/spec) calls a fully indexed file:

    <magic><Header> <Schema|Channel|Chunk|Message Index|Attachment|Metadata>... <Data End>
    <Schema>...<Channel>...<Statistics><Chunk Index>...<Attachment Index>...<Metadata Index>...
    <Summary Offset>... <Footer><magic>

Schemas and channels go into the open chunk (so that a stream reader of a file cut short meets
them before their messages) and are repeated in the summary. Attachments and metadata are written
between chunks. A chunk ends when it holds ``chunk_size`` bytes or on :meth:`flush`; the data
section's CRC, each chunk's CRC and each attachment's CRC are set (zlib's CRC-32, as MCAP asks).

Only what the recorder needs: no lz4, no unchunked mode, one writer thread.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping
from typing import BinaryIO

import zstandard

from cuppe_runtime.mcap_format import CHUNK_HEAD, MAGIC, MESSAGE_FIXED, RECORD, U16, U32, U64, Opcode

__all__ = ["McapWriter"]

_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
"""Opcode, content length, channel id, sequence, log time, publish time: the payload follows."""
_MESSAGE = int(Opcode.MESSAGE)  # a plain int: packed once per message
_ENTRY = struct.Struct("<QQ")
_COMPRESSION = "zstd"


def _str(s: str) -> bytes:
    b = s.encode()
    return U32.pack(len(b)) + b


def _str_map(m: Mapping[str, str]) -> bytes:
    body = b"".join(_str(k) + _str(v) for k, v in m.items())
    return U32.pack(len(body)) + body


def _record(opcode: int, content: bytes) -> bytes:
    return RECORD.pack(opcode, len(content)) + content


class McapWriter:
    """Writes an MCAP file to ``stream`` (which need not be seekable: offsets are counted here).

    The file is started at once (magic and header); call :meth:`finish` to end it. Message
    times are nanoseconds; ``sequence`` must fit in 32 bits (the field's size).
    """

    def __init__(
        self, stream: BinaryIO, *, profile: str = "", library: str = "", chunk_size: int = 1 << 20, level: int = 3
    ) -> None:
        self._stream = stream
        self._pos = 0
        self._crc = 0
        self.chunk_size = chunk_size
        self._zstd = zstandard.ZstdCompressor(level=level)
        self._chunk = bytearray()
        self._index: dict[int, bytearray] = {}
        """Channel id -> its message index in the open chunk: packed (log time, offset) pairs."""
        self._schemas: list[bytes] = []
        self._channels: list[bytes] = []
        self._channel_counts: dict[int, int] = {}
        self._chunk_indexes: list[bytes] = []
        self._attachment_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._messages = 0
        self._start: int | None = None
        self._end = 0
        self._finished = False
        self._out(MAGIC + _record(Opcode.HEADER, _str(profile) + _str(library)))

    def _out(self, data: bytes) -> None:
        self._stream.write(data)
        self._crc = zlib.crc32(data, self._crc)
        self._pos += len(data)

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """A new schema's id (1, 2, ...)."""
        sid = len(self._schemas) + 1
        rec = _record(Opcode.SCHEMA, U16.pack(sid) + _str(name) + _str(encoding) + U32.pack(len(data)) + data)
        self._schemas.append(rec)
        self._chunk += rec
        return sid

    def register_channel(
        self, topic: str, message_encoding: str, schema_id: int = 0, metadata: Mapping[str, str] | None = None
    ) -> int:
        """A new channel's id (0, 1, ...); ``schema_id`` 0 for none."""
        cid = len(self._channels)
        if cid > 0xFFFF:
            raise ValueError(f"more than 65,536 channels in one MCAP file ({topic!r} would be the next)")
        rec = _record(
            Opcode.CHANNEL,
            struct.pack("<HH", cid, schema_id) + _str(topic) + _str(message_encoding) + _str_map(metadata or {}),
        )
        self._channels.append(rec)
        self._channel_counts[cid] = 0
        self._chunk += rec
        return cid

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0) -> None:
        """Raises :class:`ValueError` for a channel never registered and ``struct.error`` for a
        time or sequence outside its field (both before anything is written)."""
        chunk = self._chunk
        head = _MESSAGE_HEAD.pack(_MESSAGE, MESSAGE_FIXED + len(data), channel_id, sequence, log_time, publish_time)
        entry = _ENTRY.pack(log_time, len(chunk))
        index = self._index.get(channel_id)
        if index is None:
            if channel_id not in self._channel_counts:
                raise ValueError(f"channel {channel_id} was never registered")
            index = self._index[channel_id] = bytearray()
        index += entry
        chunk += head
        chunk += data
        if len(chunk) >= self.chunk_size:
            self.flush()

    def add_attachment(self, log_time: int, create_time: int, name: str, media_type: str, data: bytes) -> None:
        head = U64.pack(log_time) + U64.pack(create_time) + _str(name) + _str(media_type) + U64.pack(len(data))
        crc = zlib.crc32(data, zlib.crc32(head))
        rec = _record(Opcode.ATTACHMENT, head + data + U32.pack(crc))
        offset = self._pos
        self._out(rec)
        self._attachment_indexes.append(
            _record(
                Opcode.ATTACHMENT_INDEX,
                struct.pack("<QQQQQ", offset, len(rec), log_time, create_time, len(data))
                + _str(name)
                + _str(media_type),
            )
        )

    def add_metadata(self, name: str, metadata: Mapping[str, str]) -> None:
        rec = _record(Opcode.METADATA, _str(name) + _str_map(metadata))
        offset = self._pos
        self._out(rec)
        self._metadata_indexes.append(_record(Opcode.METADATA_INDEX, struct.pack("<QQ", offset, len(rec)) + _str(name)))

    def flush(self) -> None:
        """End the open chunk (if it holds anything) and write it with its message indexes."""
        if not self._chunk:
            return
        records = bytes(self._chunk)
        self._chunk = bytearray()
        index, self._index = self._index, {}
        start = end = 0
        if index:
            times = [t for entries in index.values() for t in memoryview(entries).cast("Q")[::2]]
            start, end = min(times), max(times)
            self._messages += len(times)
            self._start = start if self._start is None else min(self._start, start)
            self._end = max(self._end, end)
        compressed = self._zstd.compress(records)
        chunk = _record(
            Opcode.CHUNK,
            CHUNK_HEAD.pack(start, end, len(records), zlib.crc32(records))
            + _str(_COMPRESSION)
            + U64.pack(len(compressed))
            + compressed,
        )
        chunk_offset = self._pos
        self._out(chunk)
        offsets = bytearray()
        index_start = self._pos
        for cid in sorted(index):
            entries = index[cid]
            self._channel_counts[cid] += len(entries) // _ENTRY.size
            offsets += struct.pack("<HQ", cid, self._pos)
            self._out(_record(Opcode.MESSAGE_INDEX, U16.pack(cid) + U32.pack(len(entries)) + bytes(entries)))
        self._stream.flush()
        self._chunk_indexes.append(
            _record(
                Opcode.CHUNK_INDEX,
                struct.pack("<QQQQ", start, end, chunk_offset, len(chunk))
                + U32.pack(len(offsets))
                + bytes(offsets)
                + U64.pack(self._pos - index_start)
                + _str(_COMPRESSION)
                + struct.pack("<QQ", len(compressed), len(records)),
            )
        )

    def finish(self) -> None:
        """End the last chunk, write the summary and the footer. The stream stays open."""
        if self._finished:
            return
        self.flush()
        self._finished = True
        self._out(_record(Opcode.DATA_END, U32.pack(self._crc)))
        summary_start = self._pos
        parts: list[bytes] = []
        groups: list[bytes] = []
        at = summary_start
        counts = b"".join(struct.pack("<HQ", cid, n) for cid, n in sorted(self._channel_counts.items()))
        statistics = _record(
            Opcode.STATISTICS,
            struct.pack(
                "<QHIIIIQQ",
                self._messages,
                len(self._schemas),
                len(self._channels),
                len(self._attachment_indexes),
                len(self._metadata_indexes),
                len(self._chunk_indexes),
                self._start or 0,
                self._end,
            )
            + U32.pack(len(counts))
            + counts,
        )
        for opcode, records in (
            (Opcode.SCHEMA, self._schemas),
            (Opcode.CHANNEL, self._channels),
            (Opcode.STATISTICS, [statistics]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, self._attachment_indexes),
            (Opcode.METADATA_INDEX, self._metadata_indexes),
        ):
            if not records:
                continue
            group = b"".join(records)
            parts.append(group)
            groups.append(_record(Opcode.SUMMARY_OFFSET, struct.pack("<BQQ", opcode, at, len(group))))
            at += len(group)
        summary_offset_start = at
        summary = b"".join(parts) + b"".join(groups)
        footer_head = RECORD.pack(Opcode.FOOTER, 20) + struct.pack("<QQ", summary_start, summary_offset_start)
        summary_crc = zlib.crc32(footer_head, zlib.crc32(summary))
        self._stream.write(summary + footer_head + U32.pack(summary_crc) + MAGIC)
        self._stream.flush()
