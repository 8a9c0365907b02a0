"""Generate the Python code of the project's protobuf messages.

    python -m schemas.generate            # writes schemas/cuppe/v1/*_pb2.py and .pyi
    python -m schemas.generate --check    # exit 1 when the committed code is stale

Sources are ``schemas/proto/cuppe/v1/*.proto``; the generated imports are rewritten from
``cuppe.v1`` to ``schemas.cuppe.v1`` (the package they live in). Needs grpcio-tools, pinned with
protobuf in the ``test`` extra: the generated code checks the protobuf runtime's version.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from importlib import resources
from pathlib import Path

HERE = Path(__file__).resolve().parent
PROTO_ROOT = HERE / "proto"
OUT = HERE / "cuppe" / "v1"
_IMPORT = re.compile(r"^from cuppe\.v1 import ", re.MULTILINE)


def generate(out_root: Path) -> list[Path]:
    """Run protoc into ``out_root`` (which gets ``cuppe/v1/...``); return the written files."""
    from grpc_tools import protoc

    well_known = str(resources.files("grpc_tools") / "_proto")
    sources = sorted(str(p.relative_to(PROTO_ROOT)) for p in (PROTO_ROOT / "cuppe" / "v1").glob("*.proto"))
    args = [
        "protoc",
        f"-I{PROTO_ROOT}",
        f"-I{well_known}",
        f"--python_out={out_root}",
        f"--pyi_out={out_root}",
        *sources,
    ]
    if protoc.main(args) != 0:
        raise SystemExit("protoc failed")
    written = []
    for path in sorted((out_root / "cuppe" / "v1").glob("*_pb2.py*")):
        text = _IMPORT.sub("from schemas.cuppe.v1 import ", path.read_text())
        path.write_text(text)
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="compare with the committed code instead of writing it")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        files = generate(Path(tmp))
        stale = []
        for f in files:
            target = OUT / f.name
            new = f.read_text()
            if args.check:
                if not target.exists() or target.read_text() != new:
                    stale.append(target.name)
            else:
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_text(new)
        if args.check:
            known = {f.name for f in files}
            stale += [p.name for p in OUT.glob("*_pb2.py*") if p.name not in known]
            if stale:
                print(
                    f"stale generated code: {', '.join(sorted(stale))}; run python -m schemas.generate", file=sys.stderr
                )
                return 1
            return 0
    print(f"wrote {len(files)} files to {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
