"""The log reader: the messages of an MCAP file, decoded, in log-time order.

``messages(path, keys="cuppe/**")`` yields ``(key, log_time_ns, message)``: an instance of the
project's generated class where the schema is one the registry knows (every own ``cuppe.v1``
message and every Foxglove schema), otherwise a message class built from the FileDescriptorSet
stored in the file; a channel without a protobuf schema yields the raw bytes. ``keys`` is a zenoh
key expression or a list of them, matched against the channel topics (which are the zenoh keys the
recorder saw). A log recorded before the shared keys moved under ``cuppe/_`` reads as if recorded
today: its topics go through :func:`cuppe_runtime.keys.current` before they are matched and
yielded (``cuppe/map/grid`` is ``cuppe/_/map/grid``).

:class:`MissionLog` gathers one robot's mission from a log: poses, cup events, states, summary,
and the recorder's metadata; :func:`cuppe_runtime.pytest_plugin.assert_valid_mission` checks it.
:class:`cuppe_runtime.player.Player` puts a log's messages back on the bus.
"""

from __future__ import annotations

import heapq
import io
import itertools
import json
import math
import os
import struct
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, BinaryIO

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.message import DecodeError, Message
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader

from cuppe_runtime import codec
from cuppe_runtime.bus import ATTACHMENT, key_matcher
from cuppe_runtime.errors import CuppeError
from cuppe_runtime.keys import ALL, any_robot, robot_key
from cuppe_runtime.keys import current as current_key
from cuppe_runtime.mcap_reader import in_log_order
from planners.errors import PlannerError
from planners.maps import GridMap, load_map

LogPath = str | os.PathLike[str]
"""A log's file: a path as text, or a :class:`pathlib.Path` and the like."""

__all__ = [
    "LogPath",
    "LogError",
    "READ_ERRORS",
    "open_log",
    "unreadable",
    "messages",
    "parts",
    "Recorded",
    "recorded",
    "first_log_time",
    "mission_start",
    "log_span",
    "map_files",
    "metadata",
    "attachments",
    "MissionLog",
    "Pose",
]


class LogError(CuppeError):
    """A log that cannot be read: missing, not an MCAP file, cut short, or with a bad message."""


try:
    from zstandard import ZstdError
except ImportError:  # mcap reads zstd chunks only with it
    ZstdError = McapError  # type: ignore[misc,assignment]

READ_ERRORS = (
    McapError,
    DecodeError,
    EOFError,
    ValueError,
    KeyError,
    IndexError,
    OverflowError,
    struct.error,
    ZstdError,
)
"""What the mcap and protobuf readers raise on a file that is not what it should be (a corrupted
zstd chunk is a ``ZstdError``, which is no ``ValueError``; a length of 2**63 or more in a record
inside a chunk an ``OverflowError``)."""


def unreadable(path: str, exc: BaseException) -> LogError:
    """The error for a file the indexed reader refuses (with the way out for a killed recorder's)."""
    return LogError(
        f"{path}: not a readable MCAP log: {type(exc).__name__}: {exc} (if its recorder was killed: cuppe recover)"
    )


def _classes_from_file(schema_name: str, data: bytes) -> type[Message]:
    fds = descriptor_pb2.FileDescriptorSet()
    fds.ParseFromString(data)
    pool = descriptor_pool.DescriptorPool()
    for fd in fds.file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


class _LogFile(io.BufferedReader):
    """A log file whose reads stop at its end.

    The mcap reader reads as many bytes as a record's length fields say; a corrupted one says up
    to 2**64, and CPython's ``read(n)`` allocates ``n`` bytes before it reads: an OverflowError,
    a MemoryError, or gigabytes for a moment. Cut to what the file holds, the read comes back
    short, as it would at the end of a cut file, and the reader reports a record cut short."""

    def read(self, size: int | None = -1) -> bytes:
        if size is not None and size > 1 << 16:  # small reads are most reads: no fstat for them
            size = max(0, min(size, os.fstat(self.fileno()).st_size - self.tell()))
        return super().read(size)

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        # The offsets come from the file (the footer's, the indexes'): one before its start (a file
        # shorter than a footer) or far past its end was an OSError (EINVAL) or an OverflowError.
        size = os.fstat(self.fileno()).st_size
        target = offset + (size if whence == io.SEEK_END else self.tell() if whence == io.SEEK_CUR else 0)
        if not 0 <= target <= size:
            raise EndOfFile(f"offset {target} is outside the file ({size} bytes)")
        return super().seek(offset, whence)


def open_log(path: LogPath) -> BinaryIO:
    """The log file opened for reading; :class:`LogError` naming it when it cannot be."""
    path = os.fspath(path)
    if os.path.isdir(path):
        raise LogError(f"{path}: is a directory, not an MCAP log")
    try:
        return _LogFile(io.FileIO(path, "rb"))
    except FileNotFoundError:
        raise LogError(f"{path}: no such log") from None
    except OSError as exc:
        raise LogError(f"{path}: cannot read: {exc.strerror}") from None


def parts(path: LogPath) -> list[str]:
    """The files of one mission's log: ``path`` and the parts that follow it (``<name>-part2.mcap``,
    ``-part3``, ...: written by the recorders that replaced a killed one), those that exist."""
    path = os.fspath(path)
    out = [path]
    stem = path[: -len(".mcap")] if path.endswith(".mcap") else path
    k = 2
    while os.path.exists(f"{stem}-part{k}.mcap"):
        out.append(f"{stem}-part{k}.mcap")
        k += 1
    return out


def messages(path: LogPath | Sequence[LogPath], keys: str | Sequence[str] = ALL) -> Iterator[tuple[str, int, Any]]:
    """``(key, log_time_ns, message)`` of every message whose key matches ``keys``, by log time.

    ``path``: one file, or several (the parts of one log, :func:`parts`), merged by log time. A
    message that is in more than one part (same publisher id and sequence number: the recorder
    that took over asked the publishers for what they still held) comes once."""
    if isinstance(path, (str, os.PathLike)):
        for key, t, m, _ in _messages(os.fspath(path), keys):
            yield key, t, m
        return
    seen: set[tuple[bytes, int]] = set()
    for key, t, m, ident in heapq.merge(*(_messages(os.fspath(p), keys) for p in path), key=lambda r: r[1]):
        if ident is not None:
            if ident in seen:
                continue
            seen.add(ident)
        yield key, t, m


def _messages(path: str, keys: str | Sequence[str]) -> Iterator[tuple[str, int, Any, tuple[bytes, int] | None]]:
    """:func:`messages` of one file, each with its (publisher id, sequence), None without."""
    match = key_matcher([keys] if isinstance(keys, str) else list(keys))
    decoders: dict[int, Any] = {}
    wanted: dict[int, bool] = {}
    publisher: dict[int, bytes | None] = {}
    key_of: dict[int, str] = {}
    with open_log(path) as f:
        try:
            for schema, channel, log_time, sequence, data in in_log_order(f):
                ok = wanted.get(channel.id)
                if ok is None:
                    key = key_of[channel.id] = current_key(channel.topic)
                    ok = wanted[channel.id] = match(key)
                    pub = channel.metadata.get("publisher_id")
                    publisher[channel.id] = bytes.fromhex(pub) if pub else None
                if not ok:
                    continue
                if channel.id not in decoders:
                    protobuf = schema is not None and schema.encoding == "protobuf"
                    decoders[channel.id] = (
                        (codec.message_class(schema.name) or _classes_from_file(schema.name, schema.data))
                        if protobuf
                        else None
                    )
                cls = decoders[channel.id]
                pid = publisher[channel.id]
                ident = (pid, sequence) if pid is not None else None
                if cls is None:
                    yield key_of[channel.id], log_time, data, ident
                    continue
                m = cls()
                m.ParseFromString(data)
                yield key_of[channel.id], log_time, m, ident
        except READ_ERRORS as exc:
            raise unreadable(path, exc) from None


@dataclass(frozen=True)
class Recorded:
    """A message as it was on the bus: key, zenoh encoding, attachment, log time, payload bytes."""

    key: str
    encoding: str
    attachment: bytes | None
    """The project's 32-byte attachment rebuilt from the channel's publisher id, the message's
    sequence number and its log time; None when the sample came without one."""
    log_time_ns: int
    payload: bytes


def _zenoh_encoding(schema: Any, channel: Any) -> str:
    enc = channel.metadata.get("zenoh_encoding")
    if enc:
        return str(enc)
    if channel.message_encoding == "protobuf" and schema is not None:  # a log from another recorder
        return f"application/protobuf;{schema.name}"
    return str(channel.message_encoding)


def recorded(path: LogPath, keys: str | Sequence[str] = "**") -> Iterator[Recorded]:
    """Every message whose key matches ``keys``, undecoded, as it was on the bus, by log time
    (under its key of today: :func:`cuppe_runtime.keys.current`)."""
    path = os.fspath(path)
    match = key_matcher([keys] if isinstance(keys, str) else list(keys))
    how: dict[int, tuple[str, str, bytes | None] | None] = {}
    pack = ATTACHMENT.pack
    with open_log(path) as f:
        try:
            for schema, channel, log_time, sequence, data in in_log_order(f):
                if channel.id not in how:
                    pub = channel.metadata.get("publisher_id")
                    key = current_key(channel.topic)
                    how[channel.id] = (
                        (key, _zenoh_encoding(schema, channel), bytes.fromhex(pub) if pub else None)
                        if match(key)
                        else None
                    )
                h = how[channel.id]
                if h is None:
                    continue
                att = pack(h[2], sequence, log_time) if h[2] is not None else None
                yield Recorded(h[0], h[1], att, log_time, bytes(data))
        except READ_ERRORS as exc:
            raise unreadable(path, exc) from None


def first_log_time(path: LogPath) -> int | None:
    """The log time of the log's first message (from its statistics), None for an empty log."""
    path = os.fspath(path)
    span = log_span(path)
    return None if span is None else span[0]


def log_span(path: LogPath) -> tuple[int, int] | None:
    """The log times of the log's first and last messages (from its statistics), None for an
    empty log."""
    path = os.fspath(path)
    with open_log(path) as f:
        try:
            summary = make_reader(f).get_summary()
        except READ_ERRORS as exc:
            raise unreadable(path, exc) from None
    if summary is None or summary.statistics is None:
        times = [r.log_time_ns for r in recorded(path)]
        return (min(times), max(times)) if times else None
    st = summary.statistics
    return (int(st.message_start_time), int(st.message_end_time)) if st.message_count else None


def mission_start(path: LogPath, robot: str | None = None) -> int | None:
    """The log time the mission started at: that of the stepper's first pose
    (``cuppe/<robot>/pose``; any robot's when ``robot`` is None), else the log's first message
    (:func:`first_log_time`); None for an empty log.

    A log recorded by hand begins when its recorder or planner started, which can be long before
    the stepper's first pose; ``cuppe mission`` gives the planner the mission's start, so in its
    logs both are the same. ``snapshot --at`` and ``replay --start`` count from here."""
    path = os.fspath(path)
    for r in recorded(path, any_robot("pose") if robot is None else robot_key(robot, "pose")):
        return r.log_time_ns
    return first_log_time(path)


def metadata(path: LogPath) -> dict[str, dict[str, str]]:
    """The log's metadata records, by name."""
    path = os.fspath(path)
    with open_log(path) as f:
        try:
            return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
        except READ_ERRORS as exc:
            raise unreadable(path, exc) from None


def attachments(path: LogPath) -> dict[str, bytes]:
    """The log's attachments (the map's files), by name."""
    path = os.fspath(path)
    with open_log(path) as f:
        try:
            return {a.name: bytes(a.data) for a in make_reader(f).iter_attachments()}
        except READ_ERRORS as exc:
            raise unreadable(path, exc) from None


@dataclass(frozen=True)
class Pose:
    t_ns: int
    x: float
    y: float
    yaw: float


@dataclass
class MissionLog:
    """One robot's mission as recorded: what :func:`cuppe_runtime.pytest_plugin.assert_valid_mission`
    checks."""

    path: str
    robot: str
    poses: list[Pose] = field(default_factory=list)
    cups: list[Any] = field(default_factory=list)
    """``cuppe.v1.CupEvent`` messages, in log-time order."""
    states: list[Any] = field(default_factory=list)
    """``cuppe.v1.MissionState`` messages."""
    summary: Any = None
    """The ``cuppe.v1.MissionSummary``, or None when the log has none (the mission did not end)."""
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    parts: list[str] = field(default_factory=list)
    """The files read: the log and the parts that follow it."""

    @classmethod
    def read(cls, path: LogPath, robot: str = "r1") -> MissionLog:
        """The mission in ``path`` and the parts that follow it (:func:`parts`); the metadata of
        the first part, with the recorder's counts (``cuppe.recorder``) of the last."""
        path = os.fspath(path)
        files = parts(path)
        meta = metadata(path)
        if len(files) > 1:
            last = metadata(files[-1])
            if "cuppe.recorder" in last:
                meta["cuppe.recorder"] = last["cuppe.recorder"]
        log = cls(path, robot, metadata=meta)
        log.parts = files
        for key, t, m in messages(files, [robot_key(robot, topic) for topic in ("pose", "cups", "state", "summary")]):
            kind = key.rsplit("/", 1)[1]
            if kind == "pose":
                q = m.pose.orientation
                log.poses.append(Pose(t, m.pose.position.x, m.pose.position.y, 2.0 * math.atan2(q.z, q.w)))
            elif kind == "cups":
                log.cups.append(m)
            elif kind == "state":
                log.states.append(m)
            else:
                log.summary = m
        return log

    @property
    def path_length_m(self) -> float:
        return sum(math.hypot(b.x - a.x, b.y - a.y) for a, b in itertools.pairwise(self.poses))

    def options(self, name: str) -> dict[str, Any]:
        """The recorded ``mission_options`` or ``plan_options`` (empty when the log has none)."""
        raw = self.metadata.get("cuppe.mission", {}).get(name)
        return dict(json.loads(raw)) if raw else {}

    def map(self) -> GridMap | None:
        """The map the log carries (its attachments, ``cuppe.map``), loaded; None without one."""
        m = map_files(self.path)
        if m is None:
            return None
        names = {f.name for f in m.files}
        for name in sorted(names):
            if os.path.basename(name) != name or name in ("", ".", ".."):
                raise LogError(f"{self.path}: the map file {name!r} is not a plain file name")
        if m.map not in names:  # else an absolute cuppe.map would load any file on this machine
            raise LogError(f"{self.path}: the map {m.map!r} is not one of its attached files {sorted(names)}")
        with tempfile.TemporaryDirectory() as tmp:
            for f in m.files:
                with open(os.path.join(tmp, f.name), "wb") as fh:
                    fh.write(f.data)
            try:
                return load_map(os.path.join(tmp, m.map))
            except PlannerError as exc:  # named after the log: the temporary folder is gone by then
                raise LogError(
                    f"{self.path}: the map it carries cannot be used: {str(exc).replace(tmp + os.sep, '')}"
                ) from None


def map_files(path: LogPath) -> Any:
    """The log's map as a ``cuppe.v1.MapFiles`` (what the planner answers on
    ``cuppe/_/planner/map``), rebuilt from its attachments and ``cuppe.map``; None without one."""
    path = os.fspath(path)
    from schemas.cuppe.v1 import services_pb2

    meta = metadata(path).get("cuppe.map", {})
    if meta.get("attached") != "true":
        return None
    files = attachments(path)
    m = services_pb2.MapFiles(
        map=meta.get("map", ""), description=meta.get("description", ""), plan_options_json=meta.get("plan_options", "")
    )
    for name in meta.get("files", "").split(","):
        if name not in files:
            raise LogError(f"{path}: the map file {name!r} is not attached")
        m.files.add(name=name, data=files[name])
    return m
