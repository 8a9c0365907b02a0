"""The recorder: whatever matches its key expressions, written to MCAP as received.

Generic by design: samples from any publisher, with or without the project's attachment (without
it the log time is the receive time), in any encoding (a protobuf schema the registry knows is
registered as its FileDescriptorSet; anything else is recorded with its encoding as the channel's
message encoding and no schema). Payload bytes are written as received: no decode, no re-encode.
Samples are queued by zenoh itself (each key expression is a FIFO channel, :meth:`McapSink.attach`;
no Python runs per sample until the writer takes it), or by :meth:`McapSink.put` from a callback,
which only appends. One writer thread drains both, writes zstd chunks (the project's own
:class:`~cuppe_runtime.mcap_writer.McapWriter`, five to six times as fast as the ``mcap``
package's writer) and ends a chunk at least every second, so a recorder that is killed loses at
most the last second. The per-publisher sequence numbers go into the MCAP message's ``sequence``
field (modulo 2**32, the field's size); the gaps seen per publisher are written into the log's
metadata (``cuppe.recorder``) at the end.

A channel is one (key, encoding, publisher): its metadata keeps the sample's zenoh encoding
(``zenoh_encoding``) and the publisher's id (``publisher_id``, hex), so that ``cuppe replay`` can
put every sample back with the attachment it came with (publisher, sequence, log time).
"""

from __future__ import annotations

import json
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import BinaryIO, Protocol

from cuppe_runtime import __version__, codec
from cuppe_runtime.bus import ATTACHMENT, RawSample, Received, schema_of
from cuppe_runtime.errors import CuppeError
from cuppe_runtime.mcap_writer import McapWriter

__all__ = ["McapSink", "RecorderStats", "SampleSource"]

_BATCH = 4096
"""Samples taken from one channel before the writer looks at the next."""
_LATEST = 1 << 63


@dataclass
class RecorderStats:
    messages: int = 0
    gaps: dict[str, int] = field(default_factory=dict)
    """Publisher id (hex) -> samples missed between two it sent; a publisher that joined (or was
    joined) late is listed with 0."""
    publishers: int = 0
    without_attachment: int = 0
    bad_log_time: int = 0
    """Samples whose attachment had an impossible log time (recorded at their receive time)."""
    unwritten: int = 0


class SampleSource(Protocol):
    """What :meth:`McapSink.attach` drains: :class:`cuppe_runtime.bus.SampleChannel` is one."""

    def take(self, n: int) -> list[RawSample]:  # pragma: no cover - an interface
        raise NotImplementedError


class McapSink:
    """Writes samples to an MCAP stream from its own thread.

    ``watch``: a test of a key; after each sample on a key that passes it is written,
    ``on_watched(key)`` runs (in the writer thread). The test runs once per channel, not per
    sample.
    """

    def __init__(
        self,
        stream: BinaryIO,
        *,
        metadata: dict[str, str] | None = None,
        flush_every_s: float = 1.0,
        drain_s: float = 2.0,
        watch: Callable[[str], bool] | None = None,
        on_watched: Callable[[str], None] | None = None,
    ) -> None:
        self.stream = stream
        self.writer = McapWriter(stream, library=f"cuppe {__version__}", chunk_size=1024 * 1024)
        if metadata:
            self.writer.add_metadata("cuppe.mission", metadata)
        self.flush_every_s = flush_every_s
        self.drain_s = drain_s
        """How long :meth:`close` goes on taking samples that keep arriving."""
        self._watch = watch
        self._on_watched: Callable[[str], None] = on_watched or (lambda key: None)
        self._watched: set[int] = set()
        self.stats = RecorderStats()
        self._queue: deque[RawSample | Callable[[], None]] = deque()
        self._sources: list[SampleSource] = []
        self._stopping = threading.Event()
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str, bytes | None], int] = {}
        """(key, encoding, publisher id) -> MCAP channel id."""
        self._last_seq: dict[bytes, int] = {}
        self._gaps: dict[bytes, int] = {}
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="mcap-writer", daemon=True)
        self._thread.start()

    def put(self, sample: Received) -> None:
        """For a callback: only enqueue."""
        self._queue.append(sample.raw())

    def add_map(self, files: list[tuple[str, bytes]], meta: dict[str, str]) -> None:
        """Attach the map's files and write its metadata record ``cuppe.map`` (from the writer
        thread, between two samples). ``files`` empty: only the metadata (why there is no map)."""

        def write() -> None:
            now = time.time_ns()
            for name, data in files:
                media = "application/x-yaml" if name.endswith((".yaml", ".yml")) else "image/x-portable-graymap"
                self.writer.add_attachment(now, now, name, media, data)
            self.writer.add_metadata("cuppe.map", meta)

        self._queue.append(write)

    def attach(self, channel: SampleSource) -> None:
        """Record what arrives in ``channel`` (drained by the writer thread)."""
        self._sources.append(channel)

    def _channel(self, key: str, encoding: str, publisher: bytes | None) -> int:
        name = schema_of(encoding)
        schema_id = 0
        message_encoding = encoding or "application/octet-stream"
        if name is not None and codec.message_class(name) is not None:
            schema_id = self._schemas.get(name, 0)
            if not schema_id:
                schema_id = self.writer.register_schema(name, "protobuf", codec.file_descriptor_set(name))
                self._schemas[name] = schema_id
            message_encoding = "protobuf"
        # What a replay needs to put the sample back as it came: its zenoh encoding and its publisher.
        meta = {"zenoh_encoding": encoding}
        if publisher is not None:
            meta["publisher_id"] = publisher.hex()
        cid = self.writer.register_channel(key, message_encoding, schema_id, meta)
        self._channels[(key, encoding, publisher)] = cid
        if self._watch is not None and self._watch(key):
            self._watched.add(cid)
        return cid

    def _write(self, batch: list[RawSample]) -> None:
        """The hot loop: every sample of ``batch`` into the open chunk, its publisher's gaps
        counted. When the writer fails, the samples not written count as unwritten."""
        st = self.stats
        channels, last_seq, gaps, watched = self._channels, self._last_seq, self._gaps, self._watched
        add, unpack, size = self.writer.add_message, ATTACHMENT.unpack, ATTACHMENT.size
        n = 0
        try:
            for key, payload, encoding, raw, receive_time in batch:
                if raw is not None and len(raw) == size:
                    pub, seq, log_time = unpack(raw)
                    last = last_seq.get(pub)
                    if last is None:
                        last_seq[pub] = seq
                        if seq > 1:  # joined late: earlier samples were not ours to miss
                            gaps.setdefault(pub, 0)
                    elif seq > last:
                        if seq > last + 1:
                            gaps[pub] = gaps.get(pub, 0) + seq - last - 1
                        last_seq[pub] = seq
                    if not 0 <= log_time < _LATEST:  # a foreign attachment that only looks like ours
                        log_time = receive_time
                        st.bad_log_time += 1
                else:
                    pub, seq, log_time = None, 0, receive_time
                    st.without_attachment += 1
                cid = channels.get((key, encoding, pub))
                if cid is None:
                    cid = self._channel(key, encoding, pub)
                add(cid, log_time, payload, receive_time, seq & 0xFFFFFFFF)
                n += 1
                if watched and cid in watched:
                    self._on_watched(key)
        finally:
            st.messages += n
            st.unwritten += len(batch) - n

    def _drain(self) -> int:
        n = 0
        q = self._queue
        batch: list[RawSample] = []
        while q:
            item = q.popleft()
            if callable(item):  # a job for the writer thread (the map's attachments)
                self._write(batch)
                n += len(batch)
                batch = []
                item()
            else:
                batch.append(item)
        self._write(batch)
        n += len(batch)
        for ch in self._sources:
            batch = ch.take(_BATCH)
            self._write(batch)
            n += len(batch)
        return n

    def _run(self) -> None:
        last_flush = time.monotonic()
        try:
            stop_at = None
            while True:
                if stop_at is None and self._stopping.is_set():
                    stop_at = time.monotonic()
                n = self._drain()
                # Once asked to stop: on until nothing is waiting, but not forever under a flood.
                if stop_at is not None and (n == 0 or time.monotonic() - stop_at > self.drain_s):
                    break
                now = time.monotonic()
                if now - last_flush >= self.flush_every_s:
                    self.writer.flush()
                    last_flush = now
                if n == 0:
                    time.sleep(0.002)
        except BaseException as exc:  # keep the reason for the main thread
            self.error = exc

    def close(self, extra: dict[str, str] | None = None) -> RecorderStats:
        """Write what is queued (until the channels hold nothing more), the recorder's metadata,
        and finish the file.

        Raises :class:`~cuppe_runtime.errors.CuppeError` when the writer thread failed (after
        finishing the file as far as it can).
        """
        self._stopping.set()
        self._thread.join()
        st = self.stats
        st.unwritten += sum(not callable(item) for item in self._queue)
        st.gaps = {pub.hex(): n for pub, n in self._gaps.items()}
        st.publishers = len(self._last_seq)
        meta = {
            "messages": str(st.messages),
            "publishers": str(st.publishers),
            "gaps": json.dumps(st.gaps, sort_keys=True),
            "gaps_total": str(sum(st.gaps.values())),
            "without_attachment": str(st.without_attachment),
            "version": __version__,
        }
        meta["bad_log_time"] = str(st.bad_log_time)
        if st.unwritten:
            meta["unwritten"] = str(st.unwritten)
        if extra:
            meta.update(extra)
        if self.error is not None:
            meta["error"] = f"{type(self.error).__name__}: {self.error}"
        try:
            self.writer.add_metadata("cuppe.recorder", meta)
            self.writer.finish()
            self.stream.flush()
        except Exception as exc:
            raise CuppeError(f"cannot finish the MCAP file: {exc}") from None
        if self.error is not None:
            raise CuppeError(f"the MCAP writer failed: {meta['error']}")
        return st
