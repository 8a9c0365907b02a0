"""The format constants the writer and the reader share come from one module, with the ``mcap``
package's own opcodes."""

from __future__ import annotations

import ast
from pathlib import Path

from mcap.opcode import Opcode
from mcap.writer import MCAP0_MAGIC

from cuppe_runtime import mcap_format

RUNTIME = Path(__file__).parents[2] / "cuppe_runtime"


def test_the_magic_and_the_opcodes_are_the_mcap_packages() -> None:
    assert mcap_format.MAGIC == MCAP0_MAGIC == b"\x89MCAP0\r\n"
    assert mcap_format.Opcode is Opcode
    assert (Opcode.MESSAGE, Opcode.CHUNK, Opcode.FOOTER) == (5, 6, 2)


def test_the_layouts_have_the_specifications_sizes() -> None:
    # opcode + length; channel, sequence, log and publish time; start, end, size, CRC
    assert (mcap_format.RECORD.size, mcap_format.MESSAGE_FIELDS.size, mcap_format.CHUNK_HEAD.size) == (9, 22, 28)
    assert mcap_format.MESSAGE_FIXED == 22
    assert (mcap_format.U16.size, mcap_format.U32.size, mcap_format.U64.size) == (2, 4, 8)


def _imports(module: str) -> dict[str, set[str]]:
    """The names that ``cuppe_runtime/<module>.py`` imports from each module of the project."""
    tree = ast.parse((RUNTIME / f"{module}.py").read_text())
    out: dict[str, set[str]] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("cuppe_runtime"):
            out.setdefault(node.module, set()).update(a.name for a in node.names)
    return out


def test_the_reader_and_the_writer_share_only_the_format_module() -> None:
    for module in ("mcap_reader", "mcap_writer"):
        imports = _imports(module)
        assert set(imports) == {"cuppe_runtime.mcap_format"}, (module, imports)
        assert not [n for names in imports.values() for n in names if n.startswith("_")], (module, imports)
