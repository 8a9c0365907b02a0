"""setup.py's C build: lenient and optional for a user, strict and required with CUPPE_STRICT_C=1.

Each test builds a copy of setup.py and the C sources in a folder of its own (``build_ext
--inplace`` there), never the tree's own extensions.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
C_PARTS = ("_coverage", "_cells")


def _copy(tmp_path: Path) -> Path:
    shutil.copy(ROOT / "setup.py", tmp_path)
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    (tmp_path / "planners").mkdir()
    for name in C_PARTS:
        shutil.copy(ROOT / "planners" / f"{name}.c", tmp_path / "planners")
    return tmp_path


def _build(folder: Path, **env: str) -> subprocess.CompletedProcess[str]:
    clean = {k: v for k, v in os.environ.items() if k not in ("CUPPE_STRICT_C", "CC")}
    return subprocess.run(
        [sys.executable, "setup.py", "-q", "build_ext", "--inplace"],
        cwd=folder,
        env={**clean, **env},
        capture_output=True,
        text=True,
        timeout=300,
    )


def _built(folder: Path) -> list[str]:
    return sorted(p.name.split(".")[0] for p in (folder / "planners").glob("*.so"))


@pytest.mark.parametrize("value", ["yes", "true", "2", " 1"])
def test_a_strict_value_other_than_1_or_0_stops_the_build_naming_it(value: str, tmp_path: Path) -> None:
    proc = _build(_copy(tmp_path), CUPPE_STRICT_C=value)
    assert proc.returncode == 1
    assert proc.stderr.splitlines() == [
        f"setup.py: error: CUPPE_STRICT_C={value!r}: expected 1 (strict C build) or 0 (lenient)"
    ]
    assert _built(tmp_path) == []


@pytest.mark.parametrize("value", [None, "", "0"])
def test_without_a_compiler_the_lenient_build_succeeds_without_the_c_parts(value: str | None, tmp_path: Path) -> None:
    proc = _build(_copy(tmp_path), CC="false", **({} if value is None else {"CUPPE_STRICT_C": value}))
    assert proc.returncode == 0, proc.stderr
    failed = [
        ln.split(": Command ")[0]
        for ln in proc.stderr.splitlines()
        if ln.startswith("warning: build_ext: building extension")
    ]
    assert failed == [f'warning: build_ext: building extension "planners.{name}" failed' for name in C_PARTS]
    assert _built(tmp_path) == []


def test_without_a_compiler_the_strict_build_fails(tmp_path: Path) -> None:
    proc = _build(_copy(tmp_path), CC="false", CUPPE_STRICT_C="1")
    assert proc.returncode == 1
    assert proc.stderr.splitlines()[-1].startswith("error: Command '['false', "), proc.stderr
    assert _built(tmp_path) == []


@pytest.mark.c_parts
def test_a_warning_fails_the_strict_build_and_only_warns_in_the_lenient_one(tmp_path: Path) -> None:
    folder = _copy(tmp_path)
    src = folder / "planners" / "_coverage.c"  # the first one built
    lines = src.read_text().splitlines(keepends=True)
    at = lines.index("#include <Python.h>\n") + 1
    src.write_text("".join([*lines[:at], "int planted(void) { int unused; return 0; }\n", *lines[at:]]))
    strict = _build(folder, CUPPE_STRICT_C="1")
    assert strict.returncode == 1
    (error,) = [ln for ln in strict.stderr.splitlines() if ln.startswith("planners/_coverage.c:") and "error:" in ln]
    assert error.startswith(f"planners/_coverage.c:{at + 1}:") and error.endswith("[-Werror=unused-variable]"), (
        strict.stderr
    )
    assert _built(folder) == []
    lenient = _build(folder)
    assert lenient.returncode == 0, lenient.stderr
    assert "-Werror" not in lenient.stderr and "error:" not in lenient.stderr
    assert _built(folder) == sorted(C_PARTS)


@pytest.mark.c_parts
def test_the_c_parts_have_no_warning_under_the_strict_build(tmp_path: Path) -> None:
    proc = _build(_copy(tmp_path), CUPPE_STRICT_C="1")
    assert proc.returncode == 0, proc.stderr
    assert "warning:" not in proc.stderr
    assert _built(tmp_path) == sorted(C_PARTS)
