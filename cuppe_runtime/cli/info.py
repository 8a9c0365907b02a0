"""``cuppe info``: what a log holds."""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Any, NotRequired, TypedDict

SUMMARY = "what a log holds: channels, schemas, counts, time span, the mission summary"
DESCRIPTION = """\
Read an MCAP log and print its channels (key, schema, message count), its time span in log time
(simulated: mission start + simulated time), its metadata, its attachments and the mission
summary. --json prints the same as one JSON object for scripts."""
EPILOG = """\
examples:
  cuppe info runs/institute-20261214T101500Z.mcap
  cuppe info run.mcap --json | jq .summary.coverage_ratio
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", metavar="LOG", help="an MCAP log")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


class _Channel(TypedDict):
    """A channel as :func:`describe` lists it."""

    key: str
    encoding: str
    schema: str | None
    messages: int
    recorded_as: NotRequired[str]


def describe(path: str) -> dict[str, Any]:
    from google.protobuf import json_format
    from mcap.reader import make_reader

    from cuppe_runtime.keys import any_robot, current
    from cuppe_runtime.logs import READ_ERRORS, LogError, messages, open_log, parts, unreadable

    with open_log(path) as f:
        try:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                raise LogError(f"{path}: the log has no summary section (cut short? try cuppe recover)")
            stats = summary.statistics
            counts = stats.channel_message_counts
            # Under the keys of today, as the replay API reads them; a log recorded before the
            # shared keys moved says where each was ("recorded_as").
            channels: list[_Channel] = []
            for cid, ch in summary.channels.items():
                row: _Channel = {
                    "key": current(ch.topic),
                    "encoding": ch.message_encoding,
                    "schema": summary.schemas[ch.schema_id].name if ch.schema_id in summary.schemas else None,
                    "messages": int(counts.get(cid, 0)),
                }
                if current(ch.topic) != ch.topic:
                    row["recorded_as"] = ch.topic
                channels.append(row)
            channels.sort(key=lambda c: c["key"])
            meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            atts = [
                {"name": a.name, "media_type": a.media_type, "bytes": len(a.data)} for a in reader.iter_attachments()
            ]
        except READ_ERRORS as exc:
            raise unreadable(path, exc) from None
    out: dict[str, Any] = {
        "log": path,
        "bytes": os.path.getsize(path),
        "messages": int(stats.message_count),
        "start_ns": int(stats.message_start_time),
        "end_ns": int(stats.message_end_time),
        "span_s": (stats.message_end_time - stats.message_start_time) / 1e9 if stats.message_count else 0.0,
        "channels": channels,
        "metadata": meta,
        "attachments": atts,
        "summary": None,
        "parts": parts(path),
    }
    summaries = [ch["key"] for ch in channels if ch["schema"] == "cuppe.v1.MissionSummary" and _is_key(ch["key"])] or [
        any_robot("summary")
    ]
    for _, _, m in messages(out["parts"], summaries):  # a log in parts has its summary in the last
        out["summary"] = json_format.MessageToDict(
            m, preserving_proto_field_name=True, always_print_fields_with_no_presence=True
        )
    return out


def _is_key(topic: str) -> bool:
    """Whether a topic of the log is a zenoh key (a log from another tool, or a damaged one, may
    have topics that are not)."""
    from cuppe_runtime.bus import check_keyexpr
    from cuppe_runtime.errors import CuppeError

    try:
        check_keyexpr(topic)
    except CuppeError:
        return False
    return True


def main(args: argparse.Namespace) -> int:
    d = describe(args.log)
    if args.json:
        json.dump(d, sys.stdout, indent=1)
        print()
        return 0
    print(f"log        {d['log']} ({d['bytes'] / 1e6:.1f} MB)")
    print(f"messages   {d['messages']} over {d['span_s']:.1f} s of log time ({d['span_s'] / 3600:.2f} h)")
    if len(d["parts"]) > 1:
        print(
            f"parts      this is part 1 of {len(d['parts'])}: "
            + ", ".join(d["parts"][1:])
            + " (the replay API and MissionLog read them all)"
        )
    print("channels")
    for ch in d["channels"]:
        was = f"  (recorded as {ch['recorded_as']})" if "recorded_as" in ch else ""
        print(f"  {ch['key']:32s} {ch['messages']:>8d}  {ch['schema'] or ch['encoding']}{was}")
    for a in d["attachments"]:
        print(f"attachment {a['name']} ({a['bytes']} bytes, {a['media_type']})")
    for name, m in d["metadata"].items():
        # Long values (a record's whole options) are cut, not left out; --json has them whole.
        print(
            f"metadata   {name}: " + ", ".join(f"{k}={v if len(v) <= 160 else v[:157] + '...'}" for k, v in m.items())
        )
    s = d["summary"]
    if s is None:
        print("summary    none (the mission did not end, or this is not a mission log)")
    else:
        print("summary    " + ", ".join(f"{k}={v}" for k, v in s.items() if k != "timestamp"))
    return 0
