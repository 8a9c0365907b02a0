"""Recovering a log whose writer died: every complete record, into a valid, indexed MCAP file.

A recorder that is killed leaves an MCAP file without its summary section and footer, and
perhaps with a chunk cut in the middle. :func:`recover` reads the file front to back (checking
chunk CRCs), keeps every schema, channel, message, attachment and metadata record up to the first
record that is cut short or broken, and writes them to a new file with a fresh index. The
recorder ends a chunk at least every second, so what is lost is at most the last second.
"""

from __future__ import annotations

import os
import struct
import tempfile
from dataclasses import dataclass
from typing import BinaryIO

from mcap.exceptions import EndOfFile, InvalidMagic, RecordLengthLimitExceeded
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap.writer import CompressionType, Writer

from cuppe_runtime import __version__
from cuppe_runtime.errors import CuppeError, OutputExistsError
from cuppe_runtime.logs import READ_ERRORS, LogError, open_log

__all__ = ["RecoverStats", "recover", "recover_file", "why_stopped"]


@dataclass
class RecoverStats:
    messages: int = 0
    channels: int = 0
    attachments: int = 0
    metadata: int = 0
    bytes_read: int = 0
    """Bytes of the broken file up to the end of its last complete record."""
    bytes_total: int = 0
    stopped_by: str = ""
    """Why reading stopped, in words: ``end of file`` when the file was whole, else what was wrong
    where reading stopped (see :func:`why_stopped`)."""

    @property
    def complete(self) -> bool:
        return self.stopped_by == "end of file"


def recover(path: str, out: BinaryIO) -> RecoverStats:
    """Copy every complete record of the log at ``path`` into a new MCAP file written to ``out``.

    Raises :class:`~cuppe_runtime.logs.LogError` when ``path`` is no MCAP file at all (its
    magic is missing); a file that merely ends early is what this is for.
    """
    st = RecoverStats(bytes_total=os.path.getsize(path) if os.path.isfile(path) else 0)
    with open_log(path) as f:
        reader = StreamReader(f, validate_crcs=True, record_size_limit=1 << 30)
        records = reader.records
        writer: Writer | None = None
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        try:
            for rec in records:
                if writer is None:
                    writer = Writer(out, compression=CompressionType.ZSTD, chunk_size=1024 * 1024)
                    writer.start(profile=getattr(rec, "profile", ""), library=f"cuppe {__version__} (recover)")
                if isinstance(rec, Schema):
                    if rec.id not in schemas:
                        schemas[rec.id] = writer.register_schema(rec.name, rec.encoding, rec.data)
                elif isinstance(rec, Channel):
                    if rec.id not in channels:
                        channels[rec.id] = writer.register_channel(
                            rec.topic, rec.message_encoding, schemas.get(rec.schema_id, 0), dict(rec.metadata)
                        )
                        st.channels += 1
                elif isinstance(rec, Message):
                    cid = channels.get(rec.channel_id)
                    if cid is None:  # a message before its channel: not a file any writer makes
                        raise ValueError(f"message on unknown channel {rec.channel_id}")
                    writer.add_message(
                        cid, log_time=rec.log_time, data=rec.data, publish_time=rec.publish_time, sequence=rec.sequence
                    )
                    st.messages += 1
                elif isinstance(rec, Attachment):
                    writer.add_attachment(rec.create_time, rec.log_time, rec.name, rec.media_type, rec.data)
                    st.attachments += 1
                elif isinstance(rec, Metadata):
                    writer.add_metadata(rec.name, dict(rec.metadata))
                    st.metadata += 1
                st.bytes_read = f.tell()
            st.stopped_by = "end of file"
        except READ_ERRORS as exc:
            if writer is None:
                why = why_stopped(exc, at=0, size=st.bytes_total, first=True)
                raise LogError(f"{path}: not an MCAP log ({why})") from None
            st.stopped_by = why_stopped(exc, at=st.bytes_read, size=st.bytes_total)
        if writer is None:
            raise LogError(f"{path}: not an MCAP log (empty)")
        writer.add_metadata(
            "cuppe.recover",
            {
                "source": os.path.basename(path),
                "messages": str(st.messages),
                "bytes_read": str(st.bytes_read),
                "bytes_total": str(st.bytes_total),
                "stopped_by": st.stopped_by,
            },
        )
        writer.finish()
    return st


def why_stopped(exc: BaseException, *, at: int, size: int, first: bool = False) -> str:
    """What the reader's error ``exc`` means, in words, for a file of ``size`` bytes whose records
    were complete up to byte ``at`` (``first``: no record was complete).

    The stream reader says "the file ends here" in two ways, ``EndOfFile`` and a ``struct.error``
    from unpacking the bytes that are not there; neither is a message for users.

    >>> why_stopped(struct.error("unpack requires a buffer of 8 bytes"), at=100, size=117)
    'the file ends in the middle of a record'
    """
    if isinstance(exc, InvalidMagic):
        return "it does not start with the MCAP magic bytes"
    if isinstance(exc, (EndOfFile, EOFError, struct.error)):
        if first:
            return f"it ends after {size} byte{'' if size == 1 else 's'}, before its first complete record"
        if at >= size:
            return "the file ends after a complete record, without the summary and footer of a finished log"
        return "the file ends in the middle of a record"
    if isinstance(exc, CRCValidationError):
        return "a chunk's data does not match its CRC (the file is damaged there)"
    if type(exc).__name__ == "ZstdError":
        return "a chunk's zstd data does not decompress (the file is damaged there)"
    if isinstance(exc, RecordLengthLimitExceeded):
        return f"a damaged record: {exc}"
    detail = f": {exc}" if str(exc) else ""
    return f"a damaged record ({type(exc).__name__}{detail})"


def recover_file(path: str, output: str, *, force: bool = True) -> RecoverStats:
    """:func:`recover` ``path`` into the file ``output`` (which may be ``path`` itself): written
    beside it and renamed into place at the end, so that a failure (not an MCAP file, a full disk,
    a signal) never leaves a half file, nor costs the file that was there. ``force`` False: refuse
    (:class:`~cuppe_runtime.errors.OutputExistsError`) when ``output`` exists by then."""
    folder = os.path.dirname(os.path.abspath(output))
    try:
        fd, tmp = tempfile.mkstemp(prefix=".recover-", suffix=".mcap", dir=folder)
    except OSError as exc:
        raise CuppeError(f"{output}: cannot write: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as out:
            st = recover(path, out)
        if not force and os.path.exists(output):
            raise OutputExistsError(output)
        os.replace(tmp, output)
    except OSError as exc:
        raise CuppeError(f"{output}: cannot write: {exc.strerror or exc}") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return st
