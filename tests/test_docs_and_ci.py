"""What the README promises a new user, and what CI runs: checked against the files themselves."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from .conftest import no_c_compiler

ROOT = Path(__file__).parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _console_blocks() -> list[list[str]]:
    """The lines of the README's console blocks, in order."""
    return [block.split("```", 1)[0].splitlines() for block in README.split("```console\n")[1:]]


def test_the_quick_start_makes_and_activates_a_venv_and_needs_no_test_extra() -> None:
    assert _console_blocks()[0] == [
        "$ python3 -m venv .venv && . .venv/bin/activate && pip install -e .",
        "$ cuppe mission",
    ]


def test_the_readme_activates_the_venv_before_its_first_bare_cuppe_command() -> None:
    bare = re.search(r"^(\$ )?cuppe [a-z]", README, re.MULTILINE)  # a command line of a code block
    assert bare is not None
    activate = README.find(". .venv/bin/activate")
    assert 0 <= activate < bare.start(), README[bare.start() : bare.start() + 80]
    assert ".venv/bin/cuppe" not in README  # once active, the venv's commands are on the PATH


def test_ci_runs_the_readmes_test_command() -> None:
    (readme,) = [b[0] for b in _console_blocks() if b[0].endswith("pytest")]
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    # The command that installs and runs the suite: the README's, with the venv's commands spelled
    # out and any environment settings (such as a stricter build) taken off. (The lint step before
    # it installs too, but runs no tests.)
    (line,) = [
        ln for ln in ci.splitlines() if "pip install" in ln and "pytest" in ln and not ln.lstrip().startswith("#")
    ]
    command = re.sub(r"\b[A-Z][A-Z0-9_]*=\S+ ", "", line.replace(".venv/bin/", ""))
    assert readme.startswith("$ ")
    assert f"python3 -m venv .venv && {readme[2:]}" in command, (readme, line)


def test_ci_runs_the_suite_once_more_in_pure_python() -> None:
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    (line,) = [ln for ln in ci.splitlines() if "CUPPE_PURE_PYTHON=1" in ln and not ln.startswith("#")]
    assert line.endswith("env CUPPE_PURE_PYTHON=1 .venv/bin/pytest")


def test_no_c_compiler_names_the_one_that_is_missing(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("CC", "false")
    assert no_c_compiler() == "no C compiler: 'false' ($CC) does not compile a C file (exit status 1)"
    monkeypatch.setenv("CC", str(tmp_path / "no-cc"))
    assert no_c_compiler() == f"no C compiler: {str(tmp_path / 'no-cc')!r} ($CC) cannot be run"
    for cc in ("gcc", "clang"):
        if shutil.which(cc):  # a real one compiles
            monkeypatch.setenv("CC", cc)
            assert no_c_compiler() is None


def test_ci_builds_the_c_parts_strictly_and_runs_them_under_the_sanitizers() -> None:
    ci = [ln for ln in (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines() if ln and not ln.startswith("#")]
    (install,) = [ln for ln in ci if "pip install" in ln and "CUPPE_STRICT_C" in ln]
    assert " env CUPPE_STRICT_C=1 bash -c " in install and install.endswith('.venv/bin/pytest"')
    (sanitize,) = [ln for ln in ci if "sanitize_c.sh" in ln]
    assert sanitize.endswith(" bench/sanitize_c.sh") and ci.index(install) < ci.index(sanitize)


def test_the_sanitizer_script_names_a_missing_interpreter_in_one_line(tmp_path: Path) -> None:
    import subprocess

    missing = tmp_path / "no-python"
    proc = subprocess.run(
        [str(ROOT / "bench" / "sanitize_c.sh"), str(missing)], capture_output=True, text=True, timeout=60
    )
    assert (proc.returncode, proc.stdout) == (2, "")
    assert proc.stderr.splitlines() == [
        f"sanitize_c.sh: error: {missing}: no such interpreter "
        "(make the venv: python3 -m venv .venv && .venv/bin/pip install -e '.[test]')"
    ]
