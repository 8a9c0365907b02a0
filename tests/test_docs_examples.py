"""Every command block of the README and of docs/ that can run in a test runs here, and its output
is compared where it is deterministic.

The marker is an HTML comment on the line before a block's opening fence (docs/development.md,
"Examples in the docs"):

- ``<!-- runnable -->``: run it; every command must exit 0.
- ``<!-- runnable: exit N -->``: run it; every command must exit N (a block showing a refusal).
- ``<!-- runnable: file NAME -->``: write the block's text to NAME, for a later block to use.
- ``<!-- not runnable: REASON -->``: not run, and REASON says why (the install, several hosts, ...).

Every ``console`` and ``python`` block carries one of them, and every block has an info string, so
that no command block goes unmarked. A ``console`` block is a transcript: ``$ `` begins a command
(a line ending in a backslash goes on on the next), every other line is the output expected of it,
stdout and stderr together. In an expected line, ``...`` stands for any text; a line that is only
``...`` stands for any number of lines (none included). Timings and dates are written as ``...``.
An ``sh`` block is a script: it runs whole, and only its exit status counts.
A command ending in `` &`` runs in the background until the block ends (a router, say). A
``python`` block passes when it runs without an exception; what it should show, it asserts.

The blocks of one document run in order in one temporary directory of their own (a block may use
what an earlier one made), with the venv's commands first on the PATH and a free loopback port as
the default zenoh endpoint, so that no example meets another program's router.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
COMMAND_LANGUAGES = ("console", "python", "sh")
MARKER = re.compile(
    r"^<!-- (runnable(?:: (?:exit (?P<exit>\d+)|file (?P<file>\S+)))?|not runnable: (?P<why>.+\S)) -->$"
)
COMMAND_TIMEOUT_S = 120


@dataclass(frozen=True)
class Block:
    path: Path
    line: int  # of the opening fence, from 1
    language: str
    marker: str | None  # the comment's inner text, or None
    text: str

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"

    def _match(self) -> re.Match[str] | None:
        return MARKER.match(f"<!-- {self.marker} -->") if self.marker is not None else None

    @property
    def runnable(self) -> bool:
        m = self._match()
        return m is not None and m.group("why") is None

    @property
    def exit_status(self) -> int:
        m = self._match()
        return int(m.group("exit")) if m is not None and m.group("exit") else 0

    @property
    def file(self) -> str | None:
        m = self._match()
        return m.group("file") if m is not None else None


def blocks(path: Path) -> list[Block]:
    """The fenced blocks of a Markdown file, each with the marker on the line before it."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out: list[Block] = []
    i = 0
    while i < len(lines):
        fence = re.match(r"^(`{3,})(.*)$", lines[i])
        if fence is None:
            i += 1
            continue
        start, ticks, info = i, fence.group(1), fence.group(2).strip()
        i += 1
        while i < len(lines) and lines[i].rstrip() != ticks:
            i += 1
        before = lines[start - 1].strip() if start > 0 else ""
        marker = before[5:-4] if before.startswith("<!-- ") and before.endswith(" -->") else None
        out.append(
            Block(path, start + 1, info.split()[0] if info else "", marker, "\n".join(lines[start + 1 : i]) + "\n")
        )
        i += 1
    return out


def _expected_matches(expected: list[str], actual: list[str]) -> bool:
    """Whether the actual lines match the expected ones, where ``...`` stands for any text within a
    line, and a line of only ``...`` for any number of lines."""
    if not expected:
        return not actual
    head, rest = expected[0], expected[1:]
    if head.strip() == "...":
        return any(_expected_matches(rest, actual[k:]) for k in range(len(actual) + 1))
    if not actual:
        return False
    pattern = ".*".join(re.escape(part) for part in head.split("..."))
    return re.fullmatch(pattern, actual[0]) is not None and _expected_matches(rest, actual[1:])


def transcript(text: str) -> list[tuple[str, list[str]]]:
    """A console block's commands, each with the output lines expected of it."""
    out: list[tuple[str, list[str]]] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("$ "):
            command = line[2:]
            while command.endswith("\\") and i + 1 < len(lines):
                i += 1
                command = command + "\n" + lines[i]
            out.append((command, []))
        elif out:
            out[-1][1].append(line.rstrip())
        else:
            raise AssertionError(f"a console block must begin with a '$ ' command, not {line!r}")
        i += 1
    return out


def _free_endpoint() -> str:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def _environment() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["CUPPE_ZENOH_ENDPOINT"] = _free_endpoint()
    env["PYTHONUNBUFFERED"] = "1"  # stdout and stderr in the order a terminal shows them
    env["COLUMNS"] = "80"  # argparse's usage lines wrap as they do in an 80-column terminal
    return env


def _stop(process: subprocess.Popen[bytes]) -> None:
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGINT)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


def run_block(block: Block, cwd: Path, env: dict[str, str]) -> str | None:
    """Run one runnable block in cwd; None when it did what it shows, else what went wrong."""
    if block.file is not None:
        (cwd / block.file).write_text(block.text, encoding="utf-8")
        return None
    if block.language == "python":
        script = cwd / f"_block_{block.line}.py"
        script.write_text(block.text, encoding="utf-8")
        proc = subprocess.run(
            [sys.executable, "-W", "error::DeprecationWarning:__main__", script.name],
            cwd=cwd,
            env=env,
            capture_output=True,
            text=True,
            timeout=COMMAND_TIMEOUT_S,
        )
        return None if proc.returncode == 0 else f"exit status {proc.returncode}:\n{proc.stdout}{proc.stderr}"
    if block.language == "sh":
        proc = subprocess.run(
            ["bash", "-e", "-o", "pipefail", "-c", block.text],
            cwd=cwd,
            env=env,
            start_new_session=True,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            timeout=COMMAND_TIMEOUT_S,
        )
        return (
            None
            if proc.returncode == block.exit_status
            else f"exit status {proc.returncode}, not {block.exit_status}:\n{proc.stdout}"
        )
    assert block.language == "console", block.where
    background: list[subprocess.Popen[bytes]] = []
    try:
        for command, expected in transcript(block.text):
            if command.endswith(" &"):
                background.append(
                    subprocess.Popen(
                        ["bash", "-c", command[:-2]],
                        cwd=cwd,
                        env=env,
                        start_new_session=True,
                        stdout=subprocess.DEVNULL,
                        stderr=subprocess.DEVNULL,
                    )
                )
                continue
            proc = subprocess.run(
                ["bash", "-o", "pipefail", "-c", command],
                cwd=cwd,
                env=env,
                start_new_session=True,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
                timeout=COMMAND_TIMEOUT_S,
            )
            actual = [line.rstrip() for line in proc.stdout.splitlines()]
            if proc.returncode != block.exit_status:
                return f"$ {command}\nexit status {proc.returncode}, not {block.exit_status}:\n{proc.stdout}"
            if not _expected_matches(expected, actual):
                return f"$ {command}\nexpected:\n" + "\n".join(expected) + "\nbut got:\n" + "\n".join(actual)
    finally:
        for process in background:
            _stop(process)
    return None


def test_every_command_block_is_marked() -> None:
    problems = []
    for path in DOCS:
        for block in blocks(path):
            if not block.language:
                problems.append(f"{block.where}: a block without an info string (console, python, text, ...)")
            elif block.marker is not None and not MARKER.match(f"<!-- {block.marker} -->"):
                problems.append(f"{block.where}: not a marker: <!-- {block.marker} -->")
            elif block.language in COMMAND_LANGUAGES and block.marker is None:
                problems.append(f"{block.where}: a {block.language} block says neither runnable nor why not")
    assert problems == []


def test_the_runnable_blocks_are_most_of_the_readme() -> None:
    readme = [b for b in blocks(ROOT / "README.md") if b.language in COMMAND_LANGUAGES]
    assert sum(b.runnable for b in readme) > len(readme) / 2, [b.where for b in readme if not b.runnable]


@pytest.mark.parametrize("path", [p for p in DOCS if any(b.runnable for b in blocks(p))], ids=lambda p: p.name)
def test_the_runnable_blocks_do_what_they_show(path: Path, tmp_path: Path) -> None:
    env = _environment()
    for block in blocks(path):
        if not block.runnable:
            continue
        problem = run_block(block, tmp_path, env)
        if problem is not None:
            pytest.fail(f"{block.where}: {problem}", pytrace=False)


# The runner itself, on hand-made blocks.


def test_a_line_of_dots_stands_for_any_lines_and_dots_in_a_line_for_any_text() -> None:
    assert _expected_matches(["a", "...", "d"], ["a", "b", "c", "d"])
    assert _expected_matches(["a", "...", "d"], ["a", "d"])
    assert _expected_matches(["took ... s"], ["took 0.25 s"])
    assert not _expected_matches(["took ... s"], ["took 0.25 ms"])
    assert not _expected_matches(["a", "d"], ["a", "b", "d"])
    assert not _expected_matches(["a (1)"], ["a 1"])  # the rest of a line is literal, not a regex


def test_a_transcript_splits_commands_from_their_output() -> None:
    text = "$ echo a \\\n  b\na b\n$ true\n"
    assert transcript(text) == [("echo a \\\n  b", ["a b"]), ("true", [])]
    with pytest.raises(AssertionError, match="must begin with a '\\$ ' command"):
        transcript("output first\n$ true\n")


def test_a_block_that_shows_wrong_output_or_status_fails(tmp_path: Path) -> None:
    block = Block(ROOT / "README.md", 1, "console", "runnable", "$ echo one\ntwo\n")
    assert run_block(block, tmp_path, _environment()) == "$ echo one\nexpected:\ntwo\nbut got:\none"
    refusal = Block(ROOT / "README.md", 1, "console", "runnable: exit 2", "$ exit 3\n")
    assert run_block(refusal, tmp_path, _environment()) == "$ exit 3\nexit status 3, not 2:\n"


def test_markers_are_read_from_the_line_before_the_fence(tmp_path: Path) -> None:
    doc = tmp_path / "doc.md"
    doc.write_text(
        "<!-- runnable: exit 2 -->\n```console\n$ false\n```\n\n"
        "<!-- not runnable: several hosts -->\n```python\nx = 1\n```\n\n```text\nout\n```\n",
        encoding="utf-8",
    )
    found = blocks(doc)
    assert [(b.line, b.language, b.runnable, b.exit_status, b.text) for b in found] == [
        (2, "console", True, 2, "$ false\n"),
        (7, "python", False, 0, "x = 1\n"),
        (11, "text", False, 0, "out\n"),
    ]
