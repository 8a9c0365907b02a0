"""The committed generated code matches the .proto sources."""

from __future__ import annotations

from schemas import generate
from schemas.cuppe.v1 import mission_pb2


def test_generated_code_is_not_stale(capsys):
    assert generate.main(["--check"]) == 0, capsys.readouterr().err


def test_summary_has_the_fields_the_issue_names():
    names = {f.name for f in mission_pb2.MissionSummary.DESCRIPTOR.fields}
    assert {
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
    } <= names
    assert mission_pb2.MissionSummary.DESCRIPTOR.full_name == "cuppe.v1.MissionSummary"
