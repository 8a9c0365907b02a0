"""Schema registry: protobuf full name -> message class and FileDescriptorSet.

It knows every Foxglove schema of foxglove-schemas-protobuf and every own ``cuppe.v1`` message.
The recorder registers each schema in MCAP as the FileDescriptorSet built here (the message's file
and everything it imports), which is what Foxglove and the MCAP tools expect.
"""

from __future__ import annotations

import importlib
import pkgutil
from functools import cache, lru_cache
from typing import TYPE_CHECKING, Any, TypeAlias

from google.protobuf import descriptor_pb2
from google.protobuf.descriptor import FileDescriptor
from google.protobuf.message import Message

if TYPE_CHECKING:  # the upb runtime's own class, which the stubs name apart (a private module)
    from google._upb._message import FileDescriptor as _UpbFileDescriptor

    _AnyFileDescriptor: TypeAlias = FileDescriptor | _UpbFileDescriptor

__all__ = ["message_class", "file_descriptor_set", "known_names", "decode"]


@lru_cache(maxsize=1)
def _registry() -> dict[str, type[Message]]:
    import foxglove_schemas_protobuf

    from schemas.cuppe.v1 import geometry_pb2, mission_pb2, services_pb2

    modules = [geometry_pb2, mission_pb2, services_pb2]
    for info in pkgutil.iter_modules(foxglove_schemas_protobuf.__path__):
        if info.name.endswith("_pb2"):
            modules.append(importlib.import_module(f"foxglove_schemas_protobuf.{info.name}"))
    out: dict[str, type[Message]] = {}
    for mod in modules:
        fd: FileDescriptor = mod.DESCRIPTOR
        for name in fd.message_types_by_name:
            cls = getattr(mod, name)
            out[cls.DESCRIPTOR.full_name] = cls
    return out


def known_names() -> list[str]:
    return sorted(_registry())


def message_class(full_name: str) -> type[Message] | None:
    return _registry().get(full_name)


@cache
def file_descriptor_set(full_name: str) -> bytes:
    """The serialised FileDescriptorSet of a known message (its file and all it imports)."""
    cls = message_class(full_name)
    if cls is None:
        raise KeyError(full_name)
    desc = cls.DESCRIPTOR
    fds = descriptor_pb2.FileDescriptorSet()
    seen: set[str] = set()

    def add(fd: _AnyFileDescriptor) -> None:
        if fd.name in seen:
            return
        seen.add(fd.name)
        for dep in fd.dependencies:
            add(dep)
        proto = descriptor_pb2.FileDescriptorProto()
        fd.CopyToProto(proto)
        fds.file.append(proto)

    add(desc.file)
    return fds.SerializeToString()


def decode(full_name: str, payload: bytes) -> Any:
    cls = message_class(full_name)
    if cls is None:
        raise KeyError(full_name)
    msg = cls()
    msg.ParseFromString(payload)
    return msg
