"""Fuzzing the log readers: whatever the bytes, a reader returns or raises a
:class:`~cuppe_runtime.errors.CuppeError` (or, for the map a log carries, a planner error) whose
one-line message names the log.

The readers: :func:`messages`, :func:`recorded`, :func:`first_log_time`, :func:`metadata`,
:func:`attachments`, :func:`map_files`, :meth:`MissionLog.read` and its ``map()``,
:func:`read_snapshot`, ``cuppe info``'s :func:`describe`, :func:`recover` and
:func:`recover_file`. Inputs: a golden log and a small log cut from it (the same records, a few
messages per channel, in small chunks, zstd-compressed and not), cut at random offsets, with bytes
flipped, inserted, or a record's length set to up to 2**64; random bytes; an empty file; the
MCAP magic followed by garbage. The exact regressions at the end are the smallest inputs the
fuzzing found.
"""

from __future__ import annotations

import io
import re
import struct
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st
from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from cuppe_runtime.cli.info import describe
from cuppe_runtime.errors import CuppeError
from cuppe_runtime.logs import (
    LogError,
    MissionLog,
    attachments,
    first_log_time,
    map_files,
    messages,
    metadata,
    parts,
    recorded,
)
from cuppe_runtime.recover import recover, recover_file
from cuppe_runtime.snapshot import read_snapshot
from planners.errors import PlannerError

GOLDEN = Path(__file__).parents[1] / "data" / "golden" / "cups-unload30.mcap"
MAGIC = b"\x89MCAP0\r\n"


def small_log(data: bytes, compression: CompressionType, *, per_channel: int = 3) -> bytes:
    """``data``'s log with its first ``per_channel`` messages of each channel (all summaries), in
    4 kB chunks: every kind of record, several chunks, a few kB besides the map."""
    out = io.BytesIO()
    writer = Writer(out, compression=compression, chunk_size=4096)
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    topics: dict[int, str] = {}
    count: Counter[int] = Counter()
    for rec in StreamReader(io.BytesIO(data)).records:
        if isinstance(rec, Header):
            writer.start(profile=rec.profile, library=rec.library)
        elif isinstance(rec, Schema) and rec.id not in schemas:
            schemas[rec.id] = writer.register_schema(rec.name, rec.encoding, rec.data)
        elif isinstance(rec, Channel) and rec.id not in channels:
            channels[rec.id] = writer.register_channel(
                rec.topic, rec.message_encoding, schemas.get(rec.schema_id, 0), dict(rec.metadata)
            )
            topics[rec.id] = rec.topic
        elif isinstance(rec, Message):
            count[rec.channel_id] += 1
            if count[rec.channel_id] <= per_channel or topics[rec.channel_id].endswith("/summary"):
                writer.add_message(channels[rec.channel_id], rec.log_time, rec.data, rec.publish_time, rec.sequence)
        elif isinstance(rec, Attachment):
            writer.add_attachment(rec.create_time, rec.log_time, rec.name, rec.media_type, rec.data)
        elif isinstance(rec, Metadata):
            writer.add_metadata(rec.name, dict(rec.metadata))
    writer.finish()
    return out.getvalue()


def record_starts(data: bytes) -> list[int]:
    """Where each top-level record of a whole log starts (its opcode byte)."""
    stream = io.BytesIO(data)
    starts = [len(MAGIC)]
    for _ in StreamReader(stream, emit_chunks=True).records:
        starts.append(stream.tell())
    return starts[:-2]  # the last two are the footer's end and the closing magic's


@pytest.fixture(scope="module")
def seeds() -> dict[str, tuple[bytes, list[int]]]:
    golden = GOLDEN.read_bytes()
    logs = {
        "golden": golden,
        "small-zstd": small_log(golden, CompressionType.ZSTD),
        "small-raw": small_log(golden, CompressionType.NONE),
    }
    return {name: (data, record_starts(data)) for name, data in logs.items()}


def check(what: str, call: Callable[[], Any], path: Path) -> Any:
    """``call()``, or the typed error it raised, checked to be one line naming ``path``."""
    try:
        out = call()
    except (CuppeError, PlannerError) as exc:
        text = str(exc)
        assert text.startswith(f"{path}: ") and "\n" not in text, text
        event(f"{what}: {type(exc).__name__}")  # --hypothesis-show-statistics: how far the damage got
        return exc
    event(f"{what}: read")
    return out


def read_everything(path: Path, scratch: Path) -> None:
    """Every reader on ``path``; each returns or raises a typed error naming it."""
    p = str(path)
    check("messages", lambda: list(messages(p)), path)
    check("messages of the parts", lambda: list(messages(parts(p), "**")), path)
    check("recorded", lambda: list(recorded(p)), path)
    check("first_log_time", lambda: first_log_time(p), path)
    check("metadata", lambda: metadata(p), path)
    check("attachments", lambda: attachments(p), path)
    check("map_files", lambda: map_files(p), path)
    log = check("MissionLog.read", lambda: MissionLog.read(p), path)
    if isinstance(log, MissionLog):
        check("MissionLog.map", log.map, path)
    check("read_snapshot", lambda: read_snapshot(p), path)
    check("cuppe info", lambda: describe(p), path)
    check("recover", lambda: recover(p, io.BytesIO()), path)
    check("recover_file", lambda: recover_file(p, str(scratch)), path)


@st.composite
def damaged(draw: st.DrawFn, seeds: dict[str, tuple[bytes, list[int]]], names: list[str]) -> bytes:
    """A seed log cut, with bytes flipped or inserted, or a record's length field overwritten."""
    data, starts = seeds[draw(st.sampled_from(names))]
    out = bytearray(data)
    near_record = st.builds(lambda s, d: s + d, st.sampled_from(starts), st.integers(0, 24))
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["cut", "flip", "flip", "length", "insert"]))
        at = draw(st.one_of(st.integers(0, max(len(out) - 1, 0)), near_record))
        if kind == "cut":
            del out[at:]
        elif kind == "flip" and at < len(out):
            out[at] ^= draw(st.integers(1, 255))
        elif kind == "length":
            start = draw(st.sampled_from(starts))
            size = draw(st.sampled_from([0, 1, 2**31, 2**32 - 1, 2**40, 2**63, 2**64 - 1]) | st.integers(0, 2**64 - 1))
            out[start + 1 : start + 9] = struct.pack("<Q", size)
        else:
            out[at:at] = draw(st.binary(min_size=1, max_size=16))
    return bytes(out)


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Where the examples are written, one after the other (hypothesis and ``tmp_path`` do not mix)."""
    return tmp_path_factory.mktemp("fuzz-logs")


def fuzz_file(folder: Path, data: bytes) -> tuple[Path, Path]:
    path = folder / "fuzz.mcap"
    path.write_bytes(data)
    return path, folder / "recovered.mcap"


def test_the_seeds_are_whole_logs(seeds: dict[str, tuple[bytes, list[int]]], tmp_path: Path) -> None:
    for name, (data, _) in seeds.items():
        path = tmp_path / f"{name}.mcap"
        path.write_bytes(data)
        log = MissionLog.read(str(path))
        assert log.summary is not None and log.map() is not None
        assert read_snapshot(str(path)).grid is not None
        assert describe(str(path))["summary"] is not None
        assert recover(str(path), io.BytesIO()).complete


@settings(max_examples=300)
@given(data=st.data())
def test_a_damaged_small_log_reads_or_is_a_typed_error(
    seeds: dict[str, tuple[bytes, list[int]]], folder: Path, data: st.DataObject
) -> None:
    read_everything(*fuzz_file(folder, data.draw(damaged(seeds, ["small-zstd", "small-raw"]))))


@settings(max_examples=40)
@given(data=st.data())
def test_a_damaged_golden_log_reads_or_is_a_typed_error(
    seeds: dict[str, tuple[bytes, list[int]]], folder: Path, data: st.DataObject
) -> None:
    read_everything(*fuzz_file(folder, data.draw(damaged(seeds, ["golden"]))))


@settings(max_examples=100)
@given(
    content=st.one_of(
        st.binary(max_size=200),
        st.binary(max_size=200).map(lambda b: MAGIC + b),
        st.binary(max_size=200).map(lambda b: MAGIC + b + MAGIC),
        st.sampled_from([b"", MAGIC, MAGIC[:5], MAGIC + MAGIC]),
    )
)
def test_bytes_that_are_no_log_are_a_typed_error(folder: Path, content: bytes) -> None:
    read_everything(*fuzz_file(folder, content))


# --------------------------------------------------------------------------- found by the fuzzing


def first_chunk_records(data: bytes, starts: list[int]) -> int:
    """Where the records (compressed or not) of the log's first chunk start."""
    chunk = next(s for s in starts if data[s] == 0x06)  # the Chunk opcode
    # opcode, length, start and end time, uncompressed size (8 bytes each but the opcode), CRC
    compression = chunk + 1 + 8 * 4 + 4
    (n,) = struct.unpack_from("<I", data, compression)
    return compression + 4 + n + 8


def test_a_corrupted_zstd_chunk_is_a_log_error(seeds: dict[str, tuple[bytes, list[int]]], tmp_path: Path) -> None:
    data, starts = seeds["small-zstd"]
    bad = bytearray(data)
    bad[first_chunk_records(data, starts) + 50] ^= 0xFF  # in the first block of the zstd frame
    path = tmp_path / "bad.mcap"
    path.write_bytes(bad)
    with pytest.raises(LogError, match=re.escape(f"{path}: not a readable MCAP log: ZstdError: decompression error")):
        list(messages(str(path)))
    st = recover(str(path), io.BytesIO())  # was a ZstdError too: now it keeps what came before
    assert (st.complete, st.messages, st.stopped_by) == (
        False,
        0,
        "a chunk's zstd data does not decompress (the file is damaged there)",
    )


def first_message_in_chunk(data: bytes, starts: list[int]) -> int:
    """Where the first Message record of the log's first (uncompressed) chunk starts."""
    at = first_chunk_records(data, starts)
    while data[at] != 0x05:  # the Message opcode; before it, the chunk's schemas and channels
        (length,) = struct.unpack_from("<Q", data, at + 1)
        at += 1 + 8 + length
    return at


ATTACHMENT_DATA = len(b"image/x-portable-graymap")


@pytest.mark.parametrize(
    ("read", "where", "size", "error"),
    [
        (attachments, "attachment data", 2**40, "EndOfFile"),  # was a MemoryError: read(2**40) allocates first
        (attachments, "attachment data", 2**64 - 1, "EndOfFile"),  # was an OverflowError, from the file
        # was an OverflowError from mcap's BytesIO; the project's reader of chunks names the chunk
        (lambda p: list(messages(p)), "message", 2**64 - 1, "McapError: a record in the chunk at"),
    ],
)
def test_a_huge_length_is_a_log_error(
    seeds: dict[str, tuple[bytes, list[int]]],
    tmp_path: Path,
    read: Callable[[str], Any],
    where: str,
    size: int,
    error: str,
) -> None:
    data, starts = seeds["small-raw"]
    if where == "attachment data":
        at = data.index(b"image/x-portable-graymap") + ATTACHMENT_DATA
    else:
        at = first_message_in_chunk(data, starts) + 1
    bad = bytearray(data)
    bad[at : at + 8] = struct.pack("<Q", size)
    path = tmp_path / "bad.mcap"
    path.write_bytes(bad)
    with pytest.raises(LogError, match=re.escape(f"{path}: not a readable MCAP log: {error}")):
        read(str(path))


@pytest.mark.parametrize("content", [MAGIC, MAGIC + b"\x00" * 20])
def test_a_log_shorter_than_a_footer_is_a_log_error(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "short.mcap"  # was an OSError (EINVAL) from the seek to the footer
    path.write_bytes(content)
    offset = len(content) - 29 - len(MAGIC)  # the footer's record is 29 bytes
    with pytest.raises(
        LogError,
        match=re.escape(
            f"{path}: not a readable MCAP log: EndOfFile: offset {offset} is outside the file ({len(content)} bytes)"
        ),
    ):
        list(messages(str(path)))


def test_an_index_offset_past_the_end_is_a_log_error(seeds: dict[str, tuple[bytes, list[int]]], tmp_path: Path) -> None:
    data, starts = seeds["small-raw"]
    index = next(s for s in starts if data[s] == 0x0D)  # the first MetadataIndex record
    bad = bytearray(data)
    bad[index + 9 : index + 17] = struct.pack("<Q", 2**63 + 1)  # its metadata record's offset
    path = tmp_path / "bad.mcap"  # was an OSError (EINVAL) from the seek
    path.write_bytes(bad)
    with pytest.raises(
        LogError,
        match=re.escape(
            f"{path}: not a readable MCAP log: EndOfFile: offset {2**63 + 1} is outside the file ({len(data)} bytes)"
        ),
    ):
        metadata(str(path))


def test_the_map_of_a_log_is_a_log_error_naming_the_log(
    seeds: dict[str, tuple[bytes, list[int]]], tmp_path: Path
) -> None:
    data = seeds["small-raw"][0]
    head = data.index(b"P5\n400 200\n")  # the attached PGM's magic
    path = tmp_path / "bad.mcap"
    path.write_bytes(data[:head] + b"P6" + data[head + 2 :])
    with pytest.raises(
        LogError,
        match=re.escape(f"{path}: the map it carries cannot be used: cups-unload30.pgm: not a PGM image: magic b'P6'"),
    ):
        MissionLog.read(str(path)).map()


@pytest.mark.parametrize(
    ("files", "the_map", "problem"),
    [
        (
            "a.pgm",
            "/etc/hostname",
            "the map '/etc/hostname' is not one of its attached files ['a.pgm']",
        ),  # was read from the disk
        ("..", "..", "the map file '..' is not a plain file name"),  # was an IsADirectoryError
    ],
)
def test_the_map_of_a_log_is_one_of_its_attachments(tmp_path: Path, files: str, the_map: str, problem: str) -> None:
    path = tmp_path / "log.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        writer.add_attachment(0, 0, files, "image/x-portable-graymap", b"P5\n1 1\n255\n\xff")
        writer.add_metadata("cuppe.map", {"attached": "true", "map": the_map, "files": files})
        writer.finish()
    with pytest.raises(LogError, match=re.escape(f"{path}: {problem}")):
        MissionLog.read(str(path)).map()
