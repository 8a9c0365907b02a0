"""The MCAP format's constants that :mod:`cuppe_runtime.mcap_writer` and
:mod:`cuppe_runtime.mcap_reader` share: the magic, the opcodes (the ``mcap`` package's own
:class:`~mcap.opcode.Opcode`) and the little-endian layouts of the fields both pack or unpack.

The layouts follow the specification (https://mcap.dev/spec): every record is an opcode (uint8)
and a content length (uint64), then its content; strings are a uint32 length and UTF-8 bytes,
byte arrays of a chunk or an attachment a uint64 length and the bytes.
"""

from __future__ import annotations

import struct
from typing import Final

from mcap.opcode import Opcode

__all__ = ["MAGIC", "Opcode", "RECORD", "MESSAGE_FIELDS", "MESSAGE_FIXED", "CHUNK_HEAD", "U16", "U32", "U64"]

MAGIC: Final = b"\x89MCAP0\r\n"
"""The 8 bytes a file starts and ends with."""

RECORD: Final = struct.Struct("<BQ")
"""A record's opcode and content length."""
MESSAGE_FIELDS: Final = struct.Struct("<HIQQ")
"""A message's fields before its payload: channel id, sequence, log time, publish time."""
MESSAGE_FIXED: Final = MESSAGE_FIELDS.size
"""The bytes of a message record's content that are not its payload."""
CHUNK_HEAD: Final = struct.Struct("<QQQI")
"""A chunk's first fields: message start and end time, uncompressed size, uncompressed CRC."""
U16: Final = struct.Struct("<H")
U32: Final = struct.Struct("<I")
U64: Final = struct.Struct("<Q")
