"""What the README promises a new user: checked against the file itself."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_the_quick_start_of_a_mission_needs_no_test_extra() -> None:
    (line,) = [ln for ln in README.splitlines() if "pip install" in ln and "cuppe mission" in ln]
    assert line == "python3 -m venv .venv && .venv/bin/pip install -e . && .venv/bin/cuppe mission"


def test_the_readme_activates_the_venv_before_its_first_bare_cuppe_command() -> None:
    bare = re.search(r"^(\$ )?cuppe [a-z]", README, re.MULTILINE)  # a command line of a code block
    assert bare is not None
    activate = README.find("`source .venv/bin/activate`")
    assert 0 <= activate < bare.start(), README[bare.start() : bare.start() + 80]
    assert README.count(".venv/bin/cuppe") == 2  # the quick start, and the note beside the activation

