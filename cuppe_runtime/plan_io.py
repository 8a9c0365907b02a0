"""A plan as JSON (world metres), the shape ``cuppe plan --json`` writes."""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from planners.metrics import FloorReport
from planners.pipeline import Plan

__all__ = ["plan_to_dict", "floor_to_dict", "write_json"]

_DIGITS = 6


def _pt(p: Any) -> list[float]:
    return [round(float(p[0]), _DIGITS), round(float(p[1]), _DIGITS)]


def floor_to_dict(report: FloorReport) -> dict[str, Any]:
    """:class:`planners.metrics.FloorReport` as JSON-ready dicts."""
    return {
        "free_m2": report.free_m2,
        "coverable_m2": report.coverable_m2,
        "plan_coverable_m2": report.plan_coverable_m2,
        "unreachable_share": round(report.unreachable_share, 4),
        "narrow_passages": [
            {"at": _pt(p.at_m), "clear_width_m": p.clear_width_m, "floor_behind_m2": p.floor_m2}
            for p in report.passages
        ],
    }


def plan_to_dict(
    plan: Plan,
    *,
    load_s: float | None = None,
    geometry: bool = True,
    dfs: bool = True,
    floor: FloorReport | None = None,
) -> dict[str, Any]:
    """The plan as JSON-ready dicts; ``geometry=False`` leaves out the cells, edges, paths and
    visits (what printing the stats needs is only the rest, and rounding every point of a whole
    building's paths is slow). ``dfs=False``: the seed's DFS transit only
    if the planner already has it, else null (see :meth:`Plan.stats`)."""
    grid, opt, dec = plan.grid, plan.options, plan.decomposition
    unreachable = [_pt(p) for p, ok in zip(grid.cups_m, plan.cups_reachable, strict=True) if not ok]
    stats: dict[str, Any] = dict(plan.stats(dfs=dfs))
    stage = dict(plan.stage_s)
    if load_s is not None:
        stage = {"load": load_s, **stage}
    stats["stage_s"] = {k: round(v, 4) for k, v in stage.items()}
    doc: dict[str, Any] = {
        "map": {
            "source": grid.source,
            "width_px": grid.width_px,
            "height_px": grid.height_px,
            "resolution_m_per_px": grid.resolution_m_per_px,
            "origin_m": list(grid.origin_m),
            "size_m": [round(v, _DIGITS) for v in grid.size_m],
            "frame": "x right, y up, metres; origin at the image's lower-left corner plus the YAML origin",
        },
        "robot": {
            "radius_m": opt.robot_radius_m,
            "spacing_m": opt.spacing,
            "task": opt.task,
            "sight_m": opt.sight_m,
            "pickup_m": opt.pickup_m,
            "turn_cost_m": opt.turn_cost_m,
        },
        "visit_order": [c for c, _ in plan.order],
        "visit_order_dfs": list(plan.dfs_order),
        "stations": [_pt(p) for p in grid.stations_m],
        "start": _pt(plan.cspace.start_m),
        "cups": {
            "total": int(len(grid.cups_m)),
            "reachable": int(np.sum(plan.cups_reachable)),
            "unreachable": unreachable,
        },
        "unreachable_regions": [
            {"centroid": _pt(u.centroid_m), "area_m2": round(u.area_m2, 3)} for u in plan.cspace.unreachable
        ],
        "stats": stats,
    }
    if floor is not None:
        doc["floor"] = floor_to_dict(floor)
    if geometry:
        doc["cells"] = [{"id": c.id, "polygon": [_pt(p) for p in c.polygon]} for c in dec.cells]
        doc["edges"] = [{"kind": e.kind.value, "a": _pt(e.a), "b": _pt(e.b), "cells": list(e.cells)} for e in dec.edges]
        doc["coverage"] = [
            {"cell": c, "path": [_pt(p) for p in plan.coverage[c].path(v).points]} for c, v in plan.order
        ]
        doc["visits"] = [
            {"cell": v.cell, "path": [_pt(p) for p in v.points], "transit": [_pt(p) for p in r.points]}
            for v, r in zip(plan.visits, plan.transit_routes, strict=True)
        ]
    return doc


def write_json(path: str | os.PathLike[str], doc: dict[str, Any]) -> None:
    tmp = f"{path}.tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(doc, f, separators=(",", ":"))
        f.write("\n")
    os.replace(tmp, path)
