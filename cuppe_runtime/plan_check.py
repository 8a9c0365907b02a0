"""Whether a plan is the one a stepper asked for: the map's files by content, and the plan options.

A stepper that runs a plan made for another map, or with other options, measures the wrong mission
and says nothing (issue 20). So the planner sends, with its plan and its map's files, a content
hash of those files (:func:`map_sha256`) and its options; the stepper compares what it was given
(:class:`PlanExpectation`: each field None when not given, then the planner's stands) with what
the planner planned (:class:`Planned`), and :func:`check_plan` raises :class:`PlanMismatch`
naming both sides of every difference.

>>> check_plan(PlanExpectation(task="cups"), Planned("institute.yaml", "ab" * 32, PlanOptions()))
Traceback (most recent call last):
...
cuppe_runtime.plan_check.PlanMismatch: the planner's plan is not the one asked for: --task cups, but the planner planned task sweep
"""  # noqa: E501 - a doctest's exception is one line

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from cuppe_runtime import keys
from cuppe_runtime.errors import CuppeError
from planners.maps import map_files
from planners.pipeline import PlanOptions

__all__ = [
    "map_sha256",
    "map_sha256_of",
    "PlanExpectation",
    "Planned",
    "PlanMismatch",
    "check_plan",
    "options_from_json",
    "options_json",
]

XY = tuple[float, float]

_TOLERANCE = 1e-9
"""Relative tolerance of a number's comparison (the numbers travel as JSON, which keeps them
exactly; this only forgives a value typed with more digits than a float holds)."""


def map_sha256(contents: Iterable[bytes]) -> str:
    """The SHA-256 of a map's files' contents, in order (the ``.yaml``, then its image), each
    prefixed with its length: the same files under another folder or name hash the same.

    >>> map_sha256([b"P5 ..."]) == map_sha256([b"P5 ..."]) != map_sha256([b"P5", b" ..."])
    True
    """
    h = hashlib.sha256()
    for data in contents:
        h.update(struct.pack("<Q", len(data)))
        h.update(data)
    return h.hexdigest()


def map_sha256_of(path: str) -> str:
    """:func:`map_sha256` of the files of the map at ``path`` (:func:`planners.maps.map_files`)."""
    out = []
    for f in map_files(path):
        with open(f, "rb") as fh:
            out.append(fh.read())
    return map_sha256(out)


def options_json(options: PlanOptions) -> str:
    """The options as the planner sends them (``MapFiles.plan_options_json``, ``Plan.plan_options_json``)."""
    return json.dumps(dataclasses.asdict(options), sort_keys=True)


def options_from_json(text: str, *, where: str) -> PlanOptions:
    """:class:`PlanOptions` from :func:`options_json`'s text; :class:`~cuppe_runtime.errors.CuppeError`
    naming ``where`` it came from when it is none (fields of a newer planner are left out)."""
    try:
        doc = json.loads(text)
        if not isinstance(doc, dict):
            raise ValueError(f"expected an object, found {type(doc).__name__}")
        known = {f.name for f in dataclasses.fields(PlanOptions)}
        kw: dict[str, Any] = {k: v for k, v in doc.items() if k in known}
        if kw.get("start_m") is not None:
            kw["start_m"] = (float(kw["start_m"][0]), float(kw["start_m"][1]))
        return PlanOptions(**kw)
    except (ValueError, TypeError, IndexError, KeyError) as exc:
        raise CuppeError(f"{where}: the planner's options are not valid: {exc}") from None


@dataclass(frozen=True)
class PlanExpectation:
    """What a stepper was told about the plan; None: not told, the planner's stands."""

    map_path: str | None = None
    """The map file (``--map``); its files' content must hash as the planner's."""
    task: str | None = None
    robot_radius_m: float | None = None
    spacing_m: float | None = None
    """Compared with the planner's spacing, also one it took from its task."""
    turn_cost_m: float | None = None
    outline: str | None = None
    start_m: XY | None = None
    """Compared with the planner's ``--start``, else with the start point of its plan."""

    @property
    def given(self) -> bool:
        """Whether anything at all is to be checked."""
        return any(getattr(self, f.name) is not None for f in dataclasses.fields(self))


@dataclass(frozen=True)
class Planned:
    """What the planner planned, from its ``cuppe/_/planner/map`` or ``cuppe/_/planner/plan`` reply."""

    map_name: str
    """The map's file name (no folder)."""
    map_sha256: str
    """:func:`map_sha256` of its files; empty when the planner did not say (an older one)."""
    options: PlanOptions
    start_m: XY | None = None
    """The plan's start point, when known (the plan's reply has it, the map's not)."""


class PlanMismatch(CuppeError):
    """The planner's plan is not the one asked for. ``mismatches`` holds, for each difference,
    the flag, the value asked for and the planner's, as the message shows them."""

    def __init__(self, mismatches: Sequence[tuple[str, str, str]]) -> None:
        self.mismatches = tuple(mismatches)
        parts = [f"{flag} {ours}, but the planner planned {theirs}" for flag, ours, theirs in self.mismatches]
        super().__init__("the planner's plan is not the one asked for: " + "; ".join(parts))


def _short(sha: str) -> str:
    return f"sha256 {sha[:12]}" if sha else "no content hash (an older planner)"


def _num(v: float) -> str:
    return f"{v:g}"


def _same(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=_TOLERANCE, abs_tol=1e-12)


def check_plan(expect: PlanExpectation, planned: Planned, *, map_sha256_expected: str | None = None) -> None:
    """Raise :class:`PlanMismatch` unless ``planned`` is what ``expect`` asks for.

    ``map_sha256_expected``: the hash of ``expect.map_path`` when the caller has it already
    (else it is computed here)."""
    bad: list[tuple[str, str, str]] = []
    o = planned.options
    if expect.map_path is not None:
        ours = map_sha256_expected if map_sha256_expected is not None else map_sha256_of(expect.map_path)
        if ours != planned.map_sha256:
            bad.append(
                (
                    "--map",
                    f"{expect.map_path} ({_short(ours)})",
                    f"the map {planned.map_name} ({_short(planned.map_sha256)})",
                )
            )
    if expect.task is not None and expect.task != o.task:
        bad.append(("--task", expect.task, f"task {o.task}"))
    if expect.robot_radius_m is not None and not _same(expect.robot_radius_m, o.robot_radius_m):
        bad.append(("--robot-radius", _num(expect.robot_radius_m), f"robot radius {_num(o.robot_radius_m)} m"))
    if expect.spacing_m is not None and not _same(expect.spacing_m, o.spacing):
        how = "" if o.spacing_m is not None else f", from task {o.task}"
        bad.append(("--spacing", _num(expect.spacing_m), f"spacing {_num(o.spacing)} m{how}"))
    if expect.turn_cost_m is not None and not _same(expect.turn_cost_m, o.turn_cost_m):
        bad.append(("--turn-cost", _num(expect.turn_cost_m), f"turn cost {_num(o.turn_cost_m)} m"))
    if expect.outline is not None and expect.outline != o.outline:
        bad.append(("--outline", expect.outline, f"outline {o.outline}"))
    if expect.start_m is not None:
        theirs = o.start_m if o.start_m is not None else planned.start_m
        if theirs is not None and not (_same(expect.start_m[0], theirs[0]) and _same(expect.start_m[1], theirs[1])):
            bad.append(
                (
                    "--start",
                    f"{_num(expect.start_m[0])},{_num(expect.start_m[1])}",
                    f"start {_num(theirs[0])},{_num(theirs[1])}",
                )
            )
    if bad:
        raise PlanMismatch(bad)


def planned_from_map_files(m: Any) -> Planned:
    """:class:`Planned` from a ``cuppe.v1.MapFiles`` message (the hash of the files it carries)."""
    return Planned(
        os.path.basename(m.map),
        map_sha256(f.data for f in m.files),
        options_from_json(m.plan_options_json, where=keys.PLANNER_MAP),
    )


def planned_from_plan(m: Any) -> Planned:
    """:class:`Planned` from a ``cuppe.v1.Plan`` message (its start point included)."""
    options = (
        options_from_json(m.plan_options_json, where=keys.PLANNER_PLAN)
        if m.plan_options_json
        else PlanOptions(robot_radius_m=m.robot_radius_m or 0.4, task=m.task or "sweep", spacing_m=m.spacing_m or None)
    )
    return Planned(os.path.basename(m.map_path or m.map), m.map_sha256, options, (m.start.x, m.start.y))
