"""The recorder: whatever matches its key expressions, written to MCAP as received.

Generic by design: samples from any publisher, with or without the project's attachment (without
it the log time is the receive time), in any encoding (a protobuf schema the registry knows is
registered as its FileDescriptorSet; anything else is recorded with its encoding as the channel's
message encoding and no schema). Payload bytes are written as received: no decode, no re-encode.
Samples are queued by zenoh itself (each key expression is a FIFO channel, :meth:`McapSink.attach`;
no Python runs per sample until the writer takes it), or by :meth:`McapSink.put` from a callback,
which only appends. One writer thread drains both, writes zstd chunks and ends a chunk at least
every second, so a recorder that is killed loses at most the last second. The per-publisher
sequence numbers go into the MCAP message's ``sequence`` field (modulo 2**32, the field's size);
the gaps seen per publisher are written into the log's metadata (``cuppe.recorder``) at the end.

A channel is one (key, encoding, publisher): its metadata keeps the sample's zenoh encoding
(``zenoh_encoding``) and the publisher's id (``publisher_id``, hex), so that ``cuppe replay`` can
put every sample back with the attachment it came with (publisher, sequence, log time).
"""

from __future__ import annotations

import json
import threading
import time
from collections import defaultdict, deque
from dataclasses import dataclass, field
from typing import BinaryIO, Callable

from mcap.writer import CompressionType, Writer

from cuppe_runtime import __version__, codec
from cuppe_runtime.bus import ATTACHMENT, Received, SampleChannel
from cuppe_runtime.errors import CuppeError

__all__ = ["McapSink", "RecorderStats"]

_BATCH = 4096
"""Samples taken from one channel before the writer looks at the next."""


@dataclass
class RecorderStats:
    messages: int = 0
    by_key: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    gaps: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    last_seq: dict[bytes, int] = field(default_factory=dict)
    without_attachment: int = 0
    bad_log_time: int = 0
    """Samples whose attachment had an impossible log time (recorded at their receive time)."""
    unwritten: int = 0


class McapSink:
    """Writes :class:`Received` samples to an MCAP stream from its own thread."""

    def __init__(
        self,
        stream: BinaryIO,
        *,
        metadata: dict[str, str] | None = None,
        flush_every_s: float = 1.0,
        drain_s: float = 2.0,
        on_written: Callable[[Received], None] | None = None,
    ) -> None:
        self.stream = stream
        self.writer = Writer(stream, compression=CompressionType.ZSTD, chunk_size=1024 * 1024)
        self.writer.start(profile="", library=f"cuppe {__version__}")
        if metadata:
            self.writer.add_metadata("cuppe.mission", metadata)
        self.flush_every_s = flush_every_s
        self.drain_s = drain_s
        """How long :meth:`close` goes on taking samples that keep arriving."""
        self.on_written = on_written
        self.stats = RecorderStats()
        self._queue: deque[Received | Callable[[], None]] = deque()
        self._sources: list[SampleChannel] = []
        self._stopping = threading.Event()
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str, bytes | None], int] = {}
        """(key, encoding, publisher id) -> MCAP channel id."""
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="mcap-writer", daemon=True)
        self._thread.start()

    def put(self, sample: Received) -> None:
        """For a callback: only enqueue."""
        self._queue.append(sample)

    def add_map(self, files: list[tuple[str, bytes]], meta: dict[str, str]) -> None:
        """Attach the map's files and write its metadata record ``cuppe.map`` (from the writer
        thread, between two samples). ``files`` empty: only the metadata (why there is no map)."""

        def write() -> None:
            now = time.time_ns()
            for name, data in files:
                media = "application/x-yaml" if name.endswith((".yaml", ".yml")) else "image/x-portable-graymap"
                self.writer.add_attachment(now, now, name, media, data)
            self.writer.add_metadata("cuppe.map", meta)

        self._queue.append(write)  # type: ignore[arg-type]

    def attach(self, channel: SampleChannel) -> None:
        """Record what arrives in ``channel`` (drained by the writer thread)."""
        self._sources.append(channel)

    def _channel(self, s: Received, publisher: bytes | None) -> int:
        key = (s.key, s.encoding, publisher)
        cid = self._channels.get(key)
        if cid is not None:
            return cid
        name = s.schema
        schema_id = 0
        encoding = s.encoding or "application/octet-stream"
        if name is not None and codec.message_class(name) is not None:
            schema_id = self._schemas.get(name, 0)
            if not schema_id:
                schema_id = self.writer.register_schema(name, "protobuf", codec.file_descriptor_set(name))
                self._schemas[name] = schema_id
            encoding = "protobuf"
        # What a replay needs to put the sample back as it came: its zenoh encoding and its publisher.
        meta = {"zenoh_encoding": s.encoding}
        if publisher is not None:
            meta["publisher_id"] = publisher.hex()
        cid = self.writer.register_channel(s.key, encoding, schema_id, meta)
        self._channels[key] = cid
        return cid

    def _write(self, s: Received) -> None:
        st = self.stats
        seq = 0
        log_time = s.receive_time_ns
        raw = s.raw_attachment
        pub = None
        if raw is not None and len(raw) == ATTACHMENT.size:
            pub, seq, log_time = ATTACHMENT.unpack(raw)
            last = st.last_seq.get(pub)
            if last is not None and seq > last + 1:
                st.gaps[pub.hex()] += seq - last - 1
            elif last is None and seq > 1:
                st.gaps[pub.hex()] += 0  # joined late: earlier samples were not ours to miss
            st.last_seq[pub] = max(seq, last or 0)
        else:
            st.without_attachment += 1
        if not 0 <= log_time < 1 << 63:  # a foreign attachment that only looks like ours
            log_time = s.receive_time_ns
            st.bad_log_time += 1
        self.writer.add_message(
            self._channel(s, pub), log_time=log_time, data=s.payload, publish_time=s.receive_time_ns, sequence=seq % (1 << 32)
        )
        st.messages += 1
        st.by_key[s.key] += 1
        if self.on_written is not None:
            self.on_written(s)

    def _drain(self) -> int:
        n = 0
        q, write = self._queue, self._write
        while q:
            item = q.popleft()
            if callable(item):  # a job for the writer thread (the map's attachments)
                item()
            else:
                write(item)
                n += 1
        for ch in self._sources:
            for _ in range(_BATCH):
                s = ch.try_recv()
                if s is None:
                    break
                write(s)
                n += 1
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
        st.unwritten = len(self._queue)
        meta = {
            "messages": str(st.messages),
            "publishers": str(len(st.last_seq)),
            "gaps": json.dumps(dict(st.gaps), sort_keys=True),
            "gaps_total": str(sum(st.gaps.values())),
            "without_attachment": str(st.without_attachment),
            "version": __version__,
        }
        meta["bad_log_time"] = str(st.bad_log_time)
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
