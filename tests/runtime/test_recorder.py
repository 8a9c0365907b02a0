"""The recorder writes what it receives, as received, and counts the gaps."""

from __future__ import annotations

import io
import json

from mcap.reader import make_reader

from cuppe_runtime.bus import Attachment, RawSample, Received
from cuppe_runtime.recorder import McapSink
from schemas.cuppe.v1 import mission_pb2


def sample(key: str, payload: bytes, encoding: str, att: Attachment | None, t: int) -> Received:
    return Received(key, payload, encoding, att.pack() if att else None, t)


def test_recorded_file_has_schemas_sequences_log_times_and_gap_counts() -> None:
    buf = io.BytesIO()
    sink = McapSink(buf, metadata={"map": "x"})
    pub = b"p" * 16
    summary = mission_pb2.MissionSummary(distance_m=12.5).SerializeToString()
    for seq in (1, 2, 5):  # 3 and 4 are lost
        sink.put(
            sample(
                "cuppe/r1/summary",
                summary,
                "application/protobuf;cuppe.v1.MissionSummary",
                Attachment(pub, seq, 100 * seq),
                999,
            )
        )
    sink.put(sample("foreign/topic", b"raw", "text/plain", None, 777))  # no attachment, unknown encoding
    stats = sink.close()
    assert stats.messages == 4 and stats.gaps == {pub.hex(): 2} and stats.without_attachment == 1
    buf.seek(0)
    r = make_reader(buf)
    msgs = [
        (ch.topic, ch.message_encoding, sc.name if sc else None, m.sequence, m.log_time, m.data)
        for sc, ch, m in r.iter_messages(log_time_order=False)
    ]
    assert msgs == [
        ("cuppe/r1/summary", "protobuf", "cuppe.v1.MissionSummary", 1, 100, summary),
        ("cuppe/r1/summary", "protobuf", "cuppe.v1.MissionSummary", 2, 200, summary),
        ("cuppe/r1/summary", "protobuf", "cuppe.v1.MissionSummary", 5, 500, summary),
        ("foreign/topic", "text/plain", None, 0, 777, b"raw"),
    ]
    meta = {m.name: m.metadata for m in r.iter_metadata()}
    assert meta["cuppe.mission"] == {"map": "x"}
    assert json.loads(meta["cuppe.recorder"]["gaps"]) == {pub.hex(): 2}
    assert meta["cuppe.recorder"]["gaps_total"] == "2"
    assert meta["cuppe.recorder"]["messages"] == "4"


def test_an_impossible_log_time_falls_back_to_the_receive_time() -> None:
    buf = io.BytesIO()
    sink = McapSink(buf)
    sink.put(sample("foreign/x", b"1", "text/plain", Attachment(b"f" * 16, 1, -5), 4242))
    stats = sink.close()
    assert stats.bad_log_time == 1
    buf.seek(0)
    r = make_reader(buf)
    assert [m.log_time for _, _, m in r.iter_messages()] == [4242]
    assert {m.name: m.metadata for m in r.iter_metadata()}["cuppe.recorder"]["bad_log_time"] == "1"


def test_a_failing_writer_is_reported_on_close() -> None:
    import pytest

    from cuppe_runtime.errors import CuppeError

    class Broken(io.BytesIO):
        def write(self, data):  # type: ignore[no-untyped-def]
            if len(self.getvalue()) > 2000:
                raise OSError(28, "No space left on device")
            return super().write(data)

    sink = McapSink(Broken(), flush_every_s=0.0)
    for i in range(200):
        sink.put(
            sample("cuppe/r1/log", bytes(100), "application/protobuf;foxglove.Log", Attachment(b"p" * 16, i + 1, i), i)
        )
    with pytest.raises(CuppeError, match="No space left on device"):
        sink.close()


class FakeChannel:
    """A source like :class:`cuppe_runtime.bus.SampleChannel`: ``n`` samples, or without end."""

    def __init__(self, n: int | None) -> None:
        self.n, self.i = n, 0

    def take(self, n: int) -> list[RawSample]:
        out = []
        while len(out) < n and (self.n is None or self.i < self.n):
            self.i += 1
            out.append(
                sample(
                    "cuppe/r1/pose",
                    b"x",
                    "application/protobuf;foxglove.PoseInFrame",
                    Attachment(b"c" * 16, self.i, self.i),
                    0,
                ).raw()
            )
        return out


def test_channels_are_drained_by_the_writer_until_empty() -> None:
    buf = io.BytesIO()
    sink = McapSink(buf)
    sink.attach(FakeChannel(10_000))
    stats = sink.close()
    assert stats.messages == 10_000 and stats.gaps == {}
    buf.seek(0)
    assert [m.sequence for _, _, m in make_reader(buf).iter_messages()] == list(range(1, 10_001))


def test_close_under_a_flood_stops_after_the_drain_time() -> None:
    buf = io.BytesIO()
    sink = McapSink(buf, drain_s=0.2)
    flood = FakeChannel(None)
    sink.attach(flood)
    stats = sink.close()  # returns although the channel never runs dry
    assert stats.messages == flood.i > 0
    buf.seek(0)
    assert sum(1 for _ in make_reader(buf).iter_messages()) == stats.messages


def test_when_the_writer_fails_in_a_batch_the_rest_counts_as_unwritten() -> None:
    import pytest

    from cuppe_runtime.errors import CuppeError

    buf = io.BytesIO()
    sink = McapSink(buf, flush_every_s=3600.0)
    calls = []
    add = sink.writer.add_message

    def failing(*args):  # type: ignore[no-untyped-def]
        calls.append(args)
        if len(calls) == 4:
            raise OSError(5, "Input/output error")
        add(*args)

    sink.writer.add_message = failing  # type: ignore[method-assign]
    for i in range(10):  # in one batch or several: the writer thread dies at the fourth sample
        sink.put(sample("cuppe/r1/log", b"x", "application/protobuf;foxglove.Log", Attachment(b"p" * 16, i + 1, i), i))
    with pytest.raises(CuppeError, match="Input/output error"):
        sink.close()
    assert (sink.stats.messages, sink.stats.unwritten) == (3, 7)
    buf.seek(0)
    r = make_reader(buf)
    assert [m.sequence for _, _, m in r.iter_messages()] == [1, 2, 3]
    meta = {m.name: m.metadata for m in r.iter_metadata()}["cuppe.recorder"]
    assert (meta["messages"], meta["unwritten"]) == ("3", "7")
