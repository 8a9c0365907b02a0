"""The mission summary as ``cuppe mission`` and ``cuppe stepper`` print it, one table for both."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["SUMMARY_FIELDS", "summary_fields", "summary_lines", "print_summary"]

SUMMARY_FIELDS = (
    "distance_m",
    "coverage_distance_m",
    "transit_distance_m",
    "detour_distance_m",
    "unload_distance_m",
    "cups_total",
    "cups_reachable",
    "cups_unreachable",
    "cups_collected",
    "cups_unloaded",
    "unload_trips",
    "sim_duration_s",
    "coverage_ratio",
    "cells_covered",
    "cells_total",
)
"""The fields of ``cuppe.v1.MissionSummary`` (and of :class:`planners.mission.Summary`) shown."""


def summary_fields(summary: Any) -> dict[str, float]:
    """The :data:`SUMMARY_FIELDS` of a ``MissionSummary`` message or a mission's ``Summary``."""
    return {f: getattr(summary, f) for f in SUMMARY_FIELDS}


def summary_lines(s: Mapping[str, float]) -> list[str]:
    """The summary table, one string per line, the names padded to one column."""
    rows = [
        ("distance", f"{s['distance_m']:.1f} m"),
        ("  coverage", f"{s['coverage_distance_m']:.1f} m"),
        ("  transit", f"{s['transit_distance_m']:.1f} m"),
        ("  cup detours", f"{s['detour_distance_m']:.1f} m"),
        ("  unload trips", f"{s['unload_distance_m']:.1f} m ({s['unload_trips']:.0f} trips)"),
        ("cells", f"{s['cells_covered']:.0f} of {s['cells_total']:.0f} covered"),
        ("coverage", f"{100 * s['coverage_ratio']:.2f} % of the coverable floor"),
        (
            "cups",
            f"{s['cups_total']:.0f} on the map, {s['cups_reachable']:.0f} reachable, "
            f"{s['cups_collected']:.0f} collected, {s['cups_unloaded']:.0f} unloaded",
        ),
        ("simulated time", f"{s['sim_duration_s'] / 3600:.2f} h"),
    ]
    w = max(len(k) for k, _ in rows)
    return [f"{k:<{w}}  {v}" for k, v in rows]


def print_summary(s: Mapping[str, float]) -> None:
    """The summary table on stdout."""
    for line in summary_lines(s):
        print(line)
