"""The import graph of planners/ follows the stage order: no module imports one of a later stage.

The shared helpers sit below everything and import no stage. Nothing in planners/ imports the
runtime, the generated schemas, zenoh or mcap. docs/development.md draws the same graph.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import planners

HELPERS = ("errors", "geometry", "_native", "raster")
"""Shared by the stages; they import nothing of planners/ but each other."""

STAGES = (
    "maps",
    "buildings",
    "outline",
    "floor",
    "cspace",
    "cells",
    "roadmap",
    "coverage",
    "regions",
    "tour",
    "scanner",
    "fill",
    "metrics",
    "pipeline",
    "mission",
)
"""Lowest first: a module may import the helpers and the stages before it."""

EXTENSIONS = ("_coverage", "_cells")
"""The C twins, imported by the native switch only."""

FORBIDDEN = ("cuppe_runtime", "schemas", "zenoh", "mcap", "mcap_protobuf", "foxglove")

PACKAGE = Path(planners.__file__).parent


def _imports(path: Path) -> set[str]:
    """Every module that ``path`` imports, anywhere in it (lazy imports in functions too)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module is not None and node.level == 0:
            out.add(node.module)
            if node.module == "planners":
                out.update(f"planners.{a.name}" for a in node.names)
    return out


def _planners_imports(path: Path) -> set[str]:
    return {m.split(".")[1] for m in _imports(path) if m.startswith("planners.")}


def test_every_module_has_a_place_in_the_order() -> None:
    modules = {p.stem for p in PACKAGE.glob("*.py")} - {"__init__"}
    assert modules == set(HELPERS) | set(STAGES)


@pytest.mark.parametrize("name", HELPERS)
def test_a_helper_imports_no_stage(name: str) -> None:
    allowed = set(HELPERS) - {name} | (set(EXTENSIONS) if name == "_native" else set())
    assert _planners_imports(PACKAGE / f"{name}.py") - allowed == set()


@pytest.mark.parametrize("name", STAGES)
def test_a_stage_imports_only_helpers_and_earlier_stages(name: str) -> None:
    allowed = set(HELPERS) | set(STAGES[: STAGES.index(name)])
    assert _planners_imports(PACKAGE / f"{name}.py") - allowed == set()


@pytest.mark.parametrize("path", sorted(PACKAGE.glob("*.py")), ids=lambda p: p.name)
def test_planners_imports_no_runtime_schemas_zenoh_or_mcap(path: Path) -> None:
    assert {m for m in _imports(path) if m.split(".")[0] in FORBIDDEN} == set()


def test_the_graph_sees_a_late_import(tmp_path: Path) -> None:
    """The check reads imports inside functions and ``from planners import x`` too."""
    src = tmp_path / "m.py"
    src.write_text("def f():\n    from planners.pipeline import plan\n\nfrom planners import tour\n")
    assert _planners_imports(src) == {"pipeline", "tour"}
