"""The only module that imports zenoh: sessions, publishers, subscribers, queries, liveliness.

Every sample the project publishes has the encoding ``application/protobuf;<full message name>``
and a 32-byte attachment (little-endian), so that a recorder can keep order and log time:

======  =======  ===========================================================
bytes   type     meaning
======  =======  ===========================================================
0-15    bytes    publisher id (any 16 bytes unique to the publisher, e.g. a UUID)
16-23   uint64   sequence number, per publisher, starting at 1
24-31   int64    log time, nanoseconds since the Unix epoch (mission start + simulated time)
======  =======  ===========================================================

Safe defaults: client mode to ``tcp/127.0.0.1:7447``, multicast scouting off, listening only
where asked (a router listens on loopback unless told otherwise). Sessions are context managers:
an unclosed zenoh session keeps the interpreter alive.
"""

from __future__ import annotations

import json
import os
import re
import struct
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Protocol, TypeAlias, overload

import zenoh
import zenoh.ext

from cuppe_runtime.bus_defaults import DEFAULT_CONNECT, DEFAULT_LISTEN, default_endpoint
from cuppe_runtime.errors import CuppeError
from cuppe_runtime.keys import ALIVE_ALL

__all__ = [
    "ZenohOptions",
    "Bus",
    "Received",
    "SampleChannel",
    "Attachment",
    "RawPublisher",
    "LatestPublisher",
    "BackgroundPuts",
    "BusError",
    "EndpointInUse",
    "NoRouter",
    "NoReply",
    "open_bus",
    "ATTACHMENT",
    "RawSample",
    "DEFAULT_CONNECT",
    "DEFAULT_LISTEN",
    "default_endpoint",
    "encoding_of",
    "schema_of",
    "check_keyexpr",
    "key_matcher",
]

ATTACHMENT = struct.Struct("<16sQq")
_pack = ATTACHMENT.pack
PROTOBUF = "application/protobuf"


class BusError(CuppeError):
    """The bus cannot be used: no router, a bad config, a bad endpoint."""


class EndpointInUse(BusError):
    """A router cannot listen on ``endpoint``: another process holds its port."""

    def __init__(self, endpoint: str, message: str) -> None:
        self.endpoint = endpoint
        super().__init__(message)


class NoRouter(BusError):
    """No router answered at ``endpoints`` within ``timeout_s``: nothing listens there."""

    def __init__(self, endpoints: str, timeout_s: float) -> None:
        self.endpoints = endpoints
        self.timeout_s = timeout_s
        super().__init__(f"{endpoints}: no zenoh router answered within {timeout_s:g} s")


class NoReply(CuppeError):
    """Nobody answered a query (within its timeout and retries)."""

    def __init__(self, key: str, attempts: int, timeout_s: float) -> None:
        self.key = key
        super().__init__(f"{key}: nobody answered ({attempts} attempts of {timeout_s:g} s)")


_RUST_LOCATION = re.compile(r" at /\S*?\.rs:\d+(?::\d+)?\.?")


def _zenoh_reason(exc: BaseException) -> str:
    """zenoh's error on one line: its position (``line:col``) and its last words, without the
    source excerpt and the Rust file it points at."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    where = next((ln[4:] for ln in lines if ln.startswith("--> ")), "")
    what = next((ln[2:] for ln in reversed(lines) if ln.startswith("= ")), lines[-1] if lines else type(exc).__name__)
    # Rust errors nest, each with its source location: "A: [B at /x.rs:61.] at /y.rs:338."
    what = _RUST_LOCATION.sub("", what).split(" at /", 1)[0].rstrip(".")
    while what.endswith("]") and ": [" in what:  # "A: [B]" -> "A: B"
        head, _, inner = what.partition(": [")
        what = f"{head}: {inner[:-1]}"
    return f"{what} (line:column {where})" if where else what


def _mentions(path: str | None, key: str) -> bool:
    """Whether a config file names ``key`` at all (then its value, whatever it is, stands)."""
    if path is None:
        return False
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            return key in f.read()
    except OSError:
        return False


def _endpoints(conf: zenoh.Config, key: str) -> list[str]:
    """The list of endpoints at ``key``; empty when there is none (zenoh's own default endpoints
    are a per-mode object, so a list is what a config file or a flag said)."""
    try:
        value = json.loads(conf.get_json(key))
    except Exception:
        return []
    return [str(e) for e in value] if isinstance(value, list) else []


@dataclass(frozen=True)
class ZenohOptions:
    mode: str = "client"
    connect: tuple[str, ...] = field(default_factory=lambda: (default_endpoint(),))
    listen: tuple[str, ...] = ()
    config_file: str | None = None
    connect_timeout_s: float = 10.0

    def endpoints(self, kind: str = "listen") -> list[str]:
        """The ``listen`` or ``connect`` endpoints the session will use: the flags', else the
        config file's."""
        return _endpoints(self.config(), f"{kind}/endpoints") or list(self.listen if kind == "listen" else self.connect)

    def where(self) -> str:
        """Where the session meets the bus, for a ready line: the endpoints a client connects
        to; those a router or peer listens on (and connects to)."""
        if self.mode == "client":
            return ", ".join(self.endpoints("connect"))
        listen, connect = self.endpoints("listen"), self.endpoints("connect")
        out = f"listening on {', '.join(listen)}" if listen else "listening nowhere"
        return f"{out}, connected to {', '.join(connect)}" if connect else out

    def config(self) -> zenoh.Config:
        if self.config_file is not None:
            if not os.path.isfile(self.config_file):
                raise BusError(f"{self.config_file}: no such zenoh config file")
            try:
                conf = zenoh.Config.from_file(self.config_file)
            except Exception as exc:  # zenoh raises its own ZError for any bad config
                raise BusError(f"{self.config_file}: not a valid zenoh config: {_zenoh_reason(exc)}") from None
        else:
            conf = zenoh.Config()
        try:
            conf.insert_json5("mode", json.dumps(self.mode))
            if self.config_file is None or self.connect != (default_endpoint(),):
                conf.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
            # A config file's own list of listen endpoints (a TLS router's) wins over the router's
            # default loopback endpoint, as its connect endpoints win over the client's default.
            if self.listen and (
                self.config_file is None
                or self.listen != (default_endpoint(),)
                or not _endpoints(conf, "listen/endpoints")
            ):
                conf.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
            elif self.config_file is None and self.mode != "router":
                conf.insert_json5("listen/endpoints", "[]")
            conf.insert_json5("scouting/multicast/enabled", "false")
            # A router or peer otherwise waits 500 ms in open for peers to scout, and there is no
            # multicast scouting to wait for (a client does not wait): half a second off every
            # `cuppe mission`, whose launcher is the router.
            if not _mentions(self.config_file, "delay"):
                conf.insert_json5("scouting/delay", "0")
            # Advanced publishers (a cache for late joiners) need timestamped samples.
            conf.insert_json5("timestamping/enabled", "true")
            # No shared memory, unless a config file asks for it: zenoh 1.10 puts every payload of
            # 3 kB or more into shared memory on a local link, and under load its watchdog
            # invalidates a chunk whose receiver was descheduled for 100 ms, dropping the sample
            # without a trace (eclipse-zenoh/zenoh#2628). A 10 kB flood of the recorder lost 86-285
            # of some 0.7 M samples in 5 of 9 runs with it, none in 6 runs without.
            if not _mentions(self.config_file, "shared_memory"):
                conf.insert_json5("transport/shared_memory/enabled", "false")
            conf.insert_json5("connect/timeout_ms", json.dumps(int(self.connect_timeout_s * 1000)))
        except Exception as exc:
            raise BusError(f"bad zenoh option: {_zenoh_reason(exc)}") from None
        return conf


@dataclass(frozen=True)
class Attachment:
    publisher: bytes
    sequence: int
    log_time_ns: int

    def pack(self) -> bytes:
        return ATTACHMENT.pack(self.publisher, self.sequence, self.log_time_ns)

    @classmethod
    def unpack(cls, data: bytes | None) -> Attachment | None:
        if data is None or len(data) != ATTACHMENT.size:
            return None
        pub, seq, t = ATTACHMENT.unpack(data)
        return cls(pub, seq, t)


RawSample = tuple[str, bytes, str, "bytes | None", int]
"""A sample as the recorder takes it: key, payload, encoding, raw attachment, receive time (ns)."""

_SampleQueue: TypeAlias = "zenoh.handlers.FifoChannel[zenoh.Sample] | zenoh.handlers.RingChannel[zenoh.Sample]"
"""A channel zenoh fills itself (no Python callback per sample)."""
_QueuedSubscriber: TypeAlias = (
    "zenoh.Subscriber[zenoh.Handler[zenoh.Sample]] | zenoh.ext.AdvancedSubscriber[zenoh.Handler[zenoh.Sample]]"
)
_CallbackSubscriber: TypeAlias = "zenoh.Subscriber[None] | zenoh.ext.AdvancedSubscriber[None]"
_ZenohPublisher: TypeAlias = "zenoh.Publisher | zenoh.ext.AdvancedPublisher"


class _Declared(Protocol):
    """What :meth:`Bus.close` undeclares: publishers, subscribers, queryables, tokens."""

    def undeclare(self) -> object: ...


class Received:
    """A sample as received: key, payload bytes, encoding, the raw attachment, receive time."""

    __slots__ = ("key", "payload", "encoding", "raw_attachment", "receive_time_ns")

    def __init__(
        self, key: str, payload: bytes, encoding: str, raw_attachment: bytes | None, receive_time_ns: int
    ) -> None:
        self.key = key
        self.payload = payload
        self.encoding = encoding
        self.raw_attachment = raw_attachment
        self.receive_time_ns = receive_time_ns

    @classmethod
    def of(cls, sample: zenoh.Sample) -> Received:
        att = sample.attachment
        return cls(
            str(sample.key_expr),
            sample.payload.to_bytes(),
            str(sample.encoding),
            att.to_bytes() if att is not None else None,
            time.time_ns(),
        )

    def raw(self) -> RawSample:
        return (self.key, self.payload, self.encoding, self.raw_attachment, self.receive_time_ns)

    @property
    def attachment(self) -> Attachment | None:
        """The project's attachment, if the sample has one of its size."""
        return Attachment.unpack(self.raw_attachment)

    @property
    def schema(self) -> str | None:
        """The protobuf full name from the encoding, if it is ``application/protobuf;<name>``."""
        return schema_of(self.encoding)

    @property
    def log_time_ns(self) -> int:
        raw = self.raw_attachment
        return ATTACHMENT.unpack(raw)[2] if raw is not None and len(raw) == ATTACHMENT.size else self.receive_time_ns


class SampleChannel:
    """A subscription whose samples zenoh queues itself (a FIFO channel, no Python callback per
    sample): the fastest way for Python to take samples in. A full channel holds zenoh back, so a
    publisher with CongestionControl.BLOCK waits instead of losing samples."""

    def __init__(self, sub: _QueuedSubscriber) -> None:
        self._sub = sub

    def try_recv(self) -> Received | None:
        """The next sample, or None when none is waiting (or the subscription is gone)."""
        try:
            s = self._sub.try_recv()
        except Exception:  # undeclared: nothing more will come
            return None
        return None if s is None else Received.of(s)

    def take(self, n: int) -> list[RawSample]:
        """Up to ``n`` of the samples waiting, as :data:`RawSample` tuples (the recorder's fast
        path: no object per sample beyond the tuple)."""
        out: list[RawSample] = []
        recv, now, append = self._sub.try_recv, time.time_ns, out.append
        try:
            for _ in range(n):
                s = recv()
                if s is None:
                    break
                att = s.attachment
                append(
                    (
                        str(s.key_expr),
                        s.payload.to_bytes(),
                        str(s.encoding),
                        None if att is None else att.to_bytes(),
                        now(),
                    )
                )
        except Exception:  # undeclared: nothing more will come
            pass
        return out


def check_keyexpr(keyexpr: str) -> str:
    """``keyexpr`` if zenoh accepts it as a key expression, else :class:`BusError` naming it."""
    try:
        zenoh.KeyExpr(keyexpr)
    except Exception as exc:
        raise BusError(f"{keyexpr!r} is not a valid key expression: {_zenoh_reason(exc)}") from None
    return keyexpr


def key_matcher(keyexprs: list[str]) -> Callable[[str], bool]:
    """A test of whether a key matches any of the key expressions (zenoh's own matching).

    Raises :class:`BusError` naming a bad key expression."""
    exprs = [zenoh.KeyExpr(check_keyexpr(k)) for k in keyexprs]

    def match(key: str) -> bool:
        try:
            k = zenoh.KeyExpr(key)
        except Exception:  # a topic that is no zenoh key (a foreign log): matches nothing
            return False
        return any(e.intersects(k) for e in exprs)

    return match


def encoding_of(full_name: str) -> str:
    return f"{PROTOBUF};{full_name}"


def schema_of(encoding: str) -> str | None:
    """The protobuf full name of an ``application/protobuf;<name>`` encoding, else None."""
    return encoding.split(";", 1)[1] if encoding.startswith(PROTOBUF + ";") else None


class Publisher:
    """Puts serialised messages with the project's attachment and a growing sequence number.

    One publisher belongs to one thread (the stepper's loop puts hundreds of thousands of samples:
    no lock, no per-sample objects beyond the attachment's bytes)."""

    __slots__ = ("_pub", "publisher_id", "encoding", "sequence")

    def __init__(self, pub: _ZenohPublisher, publisher_id: bytes, encoding: str) -> None:
        self._pub = pub
        self.publisher_id = publisher_id
        self.encoding = encoding
        self.sequence = 0

    def put(self, payload: bytes, log_time_ns: int | None = None) -> None:
        self.sequence += 1
        t = time.time_ns() if log_time_ns is None else int(log_time_ns)
        self._pub.put(payload, attachment=_pack(self.publisher_id, self.sequence, t))


class LatestPublisher(Publisher):
    """A :class:`Publisher` that keeps its latest sample and answers a plain ``get`` on its key
    with it (:meth:`Bus.publisher` with ``answer_get=True``): payload, encoding and attachment as
    they were put. For the map's keys, which a subscriber without zenoh.ext's history (the zenoh
    CLI, ``zenoh get -s cuppe/_/map/grid``, a plain ``session.get``) could not get otherwise."""

    __slots__ = ("key", "latest")

    def __init__(self, pub: _ZenohPublisher, publisher_id: bytes, encoding: str, key: str) -> None:
        super().__init__(pub, publisher_id, encoding)
        self.key = key
        self.latest: tuple[bytes, bytes] | None = None
        """The latest payload and its attachment; None before the first put."""

    def put(self, payload: bytes, log_time_ns: int | None = None) -> None:
        self.sequence += 1
        t = time.time_ns() if log_time_ns is None else int(log_time_ns)
        att = _pack(self.publisher_id, self.sequence, t)
        self.latest = (payload, att)  # one reference swapped: a query sees the old sample or the new
        self._pub.put(payload, attachment=att)

    def answer(self, query: zenoh.Query) -> None:
        """Reply to ``query`` with the latest sample; no reply before the first put (as a key
        nobody publishes: the asker sees no answer)."""
        latest = self.latest
        if latest is not None:
            query.reply(self.key, latest[0], encoding=zenoh.Encoding(self.encoding), attachment=latest[1])


class BackgroundPuts:
    """Puts samples from a thread of its own, in the order given: the caller only serialises and
    queues, and goes on while zenoh takes each sample.

    The thread takes what has gathered in ``linger_s`` after it was woken, so samples leave in
    bursts that zenoh batches into few network messages: a mission is faster than with a put per
    sample from the stepper's loop, and spends much less system time in every process (the router
    and the recorder receive fewer, fuller batches). A put that fails is raised again by the next :meth:`put` or
    :meth:`flush`.
    """

    def __init__(self, *, linger_s: float = 0.0005, name: str = "zenoh-puts") -> None:
        self.linger_s = linger_s
        self._queue: deque[tuple[Publisher, bytes, int]] = deque()
        self._wake = threading.Event()
        self._closing = False
        self._queued = 0
        self._sent = 0
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def put(self, publisher: Publisher, payload: bytes, log_time_ns: int) -> None:
        if self.error is not None:
            raise BusError(f"a put failed: {self.error}")
        if self._closing:
            raise BusError("put after close")
        self._queue.append((publisher, payload, log_time_ns))
        self._queued += 1
        if len(self._queue) == 1:  # after the append: a thread that just found it empty is woken
            self._wake.set()

    def _run(self) -> None:
        q = self._queue
        try:
            while True:
                while q:
                    pub, payload, t = q.popleft()
                    pub.put(payload, t)
                    self._sent += 1
                self._wake.clear()
                if q:  # queued between the last pop and the clear
                    continue
                if self._closing:
                    return
                self._wake.wait(0.1)
                time.sleep(self.linger_s)
        except BaseException as exc:  # for the caller's next put or flush
            self.error = exc

    def flush(self, timeout_s: float = 60.0) -> None:
        """Return once every sample queued so far has been put."""
        target, deadline = self._queued, time.monotonic() + timeout_s
        self._wake.set()
        while self._sent < target and self.error is None:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                raise BusError(f"{target - self._sent} samples not put within {timeout_s:g} s")
            time.sleep(0.001)
        if self.error is not None:
            raise BusError(f"a put failed: {self.error}")

    def close(self, timeout_s: float = 60.0) -> None:
        """Put what is queued, then stop the thread."""
        try:
            self.flush(timeout_s)
        finally:
            self._closing = True
            self._wake.set()
            self._thread.join(timeout_s)

    def __enter__(self) -> BackgroundPuts:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class RawPublisher:
    """Puts payloads as they are, with whatever attachment the caller brings (a replay)."""

    _pub: zenoh.Publisher

    def put(self, payload: bytes, attachment: bytes | None = None) -> None:
        self._pub.put(payload, attachment=attachment)


class Bus:
    """A zenoh session with the project's conventions."""

    def __init__(self, session: zenoh.Session, name: str) -> None:
        self.session = session
        self.name = name
        self.stopping = threading.Event()
        """Set it (a signal handler does) and queries stop retrying: they raise :class:`NoReply`
        at once instead of waiting out their retries."""
        self._declared: list[_Declared] = []

    def publisher(
        self, key: str, full_name: str, *, block: bool = True, cache: int = 0, answer_get: bool = False
    ) -> Publisher:
        """A publisher of ``full_name`` messages on ``key``; ``cache`` > 0 keeps the last
        ``cache`` samples for subscribers that join later (zenoh.ext AdvancedPublisher, found by
        the advanced subscribers of :meth:`channel` with ``history=True``). ``answer_get``: also
        answer a plain ``get`` on ``key`` with the latest sample (a :class:`LatestPublisher`),
        for zenoh tools and subscribers without zenoh.ext.

        The advanced publisher's own cache answers on ``<key>/@adv/...``, which a query of ``key``
        (or of ``cuppe/**``) does not reach: the two never answer the same query."""
        cc = zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP
        enc = encoding_of(full_name)
        pub: _ZenohPublisher
        if cache > 0:
            pub = zenoh.ext.declare_advanced_publisher(
                self.session,
                key,
                encoding=zenoh.Encoding(enc),
                congestion_control=cc,
                cache=zenoh.ext.CacheConfig(cache),
                publisher_detection=True,
            )
        else:
            pub = self.session.declare_publisher(key, encoding=zenoh.Encoding(enc), congestion_control=cc)
        self._declared.append(pub)
        if not answer_get:
            return Publisher(pub, uuid.uuid4().bytes, enc)
        latest = LatestPublisher(pub, uuid.uuid4().bytes, enc, key)
        self._declared.append(self.session.declare_queryable(key, latest.answer))
        return latest

    def raw_publisher(self, key: str, encoding: str) -> RawPublisher:
        """A publisher (CongestionControl.BLOCK) for payloads already serialised, with their own
        encoding and attachment: what ``cuppe replay`` puts back on the bus."""
        try:
            pub = self.session.declare_publisher(
                check_keyexpr(key), encoding=zenoh.Encoding(encoding), congestion_control=zenoh.CongestionControl.BLOCK
            )
        except zenoh.ZError as exc:
            raise BusError(f"{key}: cannot publish: {str(exc).splitlines()[0]}") from None
        self._declared.append(pub)
        return RawPublisher(pub)

    def subscribe(self, keyexpr: str, callback: Callable[[Received], None]) -> _CallbackSubscriber:
        def on_sample(sample: zenoh.Sample) -> None:
            callback(Received.of(sample))

        return self._declare_subscriber(keyexpr, on_sample)

    def channel(
        self, keyexpr: str, capacity: int = 1 << 16, *, history: bool = False, history_depth: int | None = None
    ) -> SampleChannel:
        """Subscribe into a FIFO channel of ``capacity`` samples (see :class:`SampleChannel`).

        ``history``: also receive what the caching publishers (``publisher(..., cache=N)``) put
        before this subscriber came, and what caching publishers that come later hold (a zenoh.ext
        AdvancedSubscriber that detects late publishers); ``history_depth``: only the last that
        many of each publisher's cache (None: all of it)."""
        handler: zenoh.handlers.FifoChannel[zenoh.Sample] = zenoh.handlers.FifoChannel(capacity)
        return SampleChannel(self._declare_subscriber(keyexpr, handler, history=history, history_depth=history_depth))

    def latest(self, keyexpr: str) -> SampleChannel:
        """Subscribe keeping only the newest sample (a ring of one, no Python per sample): for a
        progress display that looks now and then at a topic published thousands of times."""
        ring: zenoh.handlers.RingChannel[zenoh.Sample] = zenoh.handlers.RingChannel(1)
        return SampleChannel(self._declare_subscriber(keyexpr, ring))

    @overload
    def _declare_subscriber(
        self, keyexpr: str, handler: _SampleQueue, *, history: bool = False, history_depth: int | None = None
    ) -> _QueuedSubscriber: ...

    @overload
    def _declare_subscriber(
        self,
        keyexpr: str,
        handler: Callable[[zenoh.Sample], None],
        *,
        history: bool = False,
        history_depth: int | None = None,
    ) -> _CallbackSubscriber: ...

    def _declare_subscriber(
        self,
        keyexpr: str,
        handler: _SampleQueue | Callable[[zenoh.Sample], None],
        *,
        history: bool = False,
        history_depth: int | None = None,
    ) -> _QueuedSubscriber | _CallbackSubscriber:
        sub: _QueuedSubscriber | _CallbackSubscriber
        try:
            if history:
                sub = zenoh.ext.declare_advanced_subscriber(
                    self.session,
                    check_keyexpr(keyexpr),
                    handler,
                    history=zenoh.ext.HistoryConfig(detect_late_publishers=True, max_samples=history_depth),
                )
            else:
                sub = self.session.declare_subscriber(check_keyexpr(keyexpr), handler)
        except zenoh.ZError as exc:
            raise BusError(f"{keyexpr}: cannot subscribe: {str(exc).splitlines()[0]}") from None
        self._declared.append(sub)
        return sub

    def queryable(self, key: str, handler: Callable[[bytes], tuple[bytes, str]]) -> zenoh.Queryable[None]:
        """Answer queries on ``key``: ``handler(request bytes) -> (reply bytes, full name)``.

        Replies go out on the concrete key, not the query's wildcard. A handler that raises
        replies with an error carrying the message.
        """

        def on_query(query: zenoh.Query) -> None:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            try:
                data, full_name = handler(payload)
            except Exception as exc:  # the asker gets the reason, the worker stays up
                query.reply_err(f"{type(exc).__name__}: {exc}".encode())
                return
            query.reply(key, data, encoding=zenoh.Encoding(encoding_of(full_name)))

        q = self.session.declare_queryable(key, on_query)
        self._declared.append(q)
        return q

    def query(
        self, key: str, payload: bytes, *, timeout_s: float = 5.0, retries: int = 3, wait_s: float = 0.5
    ) -> bytes:
        """One reply's payload; retries when nobody answers, :class:`NoReply` after the last try.

        A get with no queryable returns no reply at once (not an error), so "no reply" is
        retried after ``wait_s``: a restarted worker gets the time to come back.
        """
        attempts = max(1, retries)
        for i in range(attempts):
            data = self._first_reply(key, self.session.get(key, payload=payload, timeout=timeout_s))
            if data is not None:
                return data
            if i + 1 < attempts and self.stopping.wait(wait_s):
                raise NoReply(key, i + 1, timeout_s)
        raise NoReply(key, attempts, timeout_s)

    def query_later(
        self, key: str, payload: bytes, *, timeout_s: float = 5.0, retries: int = 3, wait_s: float = 0.5
    ) -> Callable[[], bytes]:
        """Send a query now; the returned function waits for its reply (then as :meth:`query`,
        with the retries left). The asker works while the answer is computed."""
        replies = self.session.get(key, payload=payload, timeout=timeout_s)

        def result() -> bytes:
            data = self._first_reply(key, replies)
            if data is not None:
                return data
            if retries <= 1 or self.stopping.wait(wait_s):
                raise NoReply(key, 1, timeout_s)
            try:
                return self.query(key, payload, timeout_s=timeout_s, retries=retries - 1, wait_s=wait_s)
            except NoReply:
                raise NoReply(key, retries, timeout_s) from None

        return result

    @staticmethod
    def _first_reply(key: str, replies: Iterable[zenoh.Reply]) -> bytes | None:
        for reply in replies:
            if reply.ok is not None:
                return bytes(reply.ok.payload.to_bytes())
            err = reply.err.payload.to_bytes().decode("utf-8", "replace") if reply.err is not None else "error"
            if err.strip() == "Timeout":  # zenoh's own: the answer was late, like no answer
                return None
            raise CuppeError(f"{key}: {err}")
        return None

    def token(self, key: str) -> zenoh.LivelinessToken:
        tok = self.session.liveliness().declare_token(key)
        self._declared.append(tok)
        return tok

    def alive(self, keyexpr: str = ALIVE_ALL, timeout_s: float = 1.0) -> list[str]:
        """Keys of the liveliness tokens present now."""
        out = []
        for reply in self.session.liveliness().get(keyexpr, timeout=timeout_s):
            if reply.ok is not None:
                out.append(str(reply.ok.key_expr))
        return sorted(out)

    def close(self) -> None:
        for d in reversed(self._declared):
            try:
                d.undeclare()
            except Exception:
                pass
        self._declared.clear()


@contextmanager
def open_bus(options: ZenohOptions, name: str = "cuppe") -> Iterator[Bus]:
    """Open a session (closed on exit, always) with the project's conventions."""
    conf = options.config()
    try:
        session = zenoh.open(conf)
    except Exception as exc:
        # The endpoints the session tried: a config file's own when the flags left them to it.
        key = "listen/endpoints" if options.mode == "router" else "connect/endpoints"
        where = ", ".join(_endpoints(conf, key) or (options.listen if options.mode == "router" else options.connect))
        first = str(exc).splitlines()[0]
        if "Timeout" in first or "Unable to connect" in first:
            raise NoRouter(where, options.connect_timeout_s) from None
        message = f"{where}: cannot open a zenoh session: {_zenoh_reason(exc)}"
        if "Address already in use" in str(exc):
            raise EndpointInUse(where, message) from None
        raise BusError(message) from None
    bus = Bus(session, name)
    try:
        yield bus
    finally:
        bus.close()
        session.close()
