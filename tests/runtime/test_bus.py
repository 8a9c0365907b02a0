"""The bus: attachment layout, publish/subscribe, queries, liveliness, and its errors."""

from __future__ import annotations

import json
import struct
import subprocess
import threading

import pytest

from cuppe_runtime.bus import (
    ATTACHMENT,
    Attachment,
    BackgroundPuts,
    BusError,
    NoReply,
    ZenohOptions,
    encoding_of,
    open_bus,
)
from cuppe_runtime.errors import CuppeError
from tests.helpers import CUPPE, Router, free_endpoint, wait_for


def test_attachment_layout_is_32_little_endian_bytes() -> None:
    a = Attachment(bytes(range(16)), 7, 1_700_000_000_123_456_789)
    raw = a.pack()
    assert ATTACHMENT.size == len(raw) == 32
    assert raw[:16] == bytes(range(16))
    assert struct.unpack("<Q", raw[16:24]) == (7,)
    assert struct.unpack("<q", raw[24:32]) == (1_700_000_000_123_456_789,)
    assert Attachment.unpack(raw) == a
    assert Attachment.unpack(b"short") is None
    assert Attachment.unpack(None) is None


def test_encoding_names_the_schema() -> None:
    assert encoding_of("cuppe.v1.CupEvent") == "application/protobuf;cuppe.v1.CupEvent"


def client(ep: str) -> ZenohOptions:
    return ZenohOptions(connect=(ep,), connect_timeout_s=5)


def test_publish_subscribe_keeps_sequence_and_log_time(router: Router) -> None:
    got = []
    lock = threading.Lock()

    def on(sample):  # type: ignore[no-untyped-def]
        with lock:
            got.append(sample)

    with open_bus(client(router.endpoint)) as a, open_bus(client(router.endpoint)) as b:
        b.subscribe("cuppe/**", on)
        b.token("cuppe/_/alive/test/b")
        wait_for(lambda: a.alive() == ["cuppe/_/alive/test/b"], what="b's token")
        pub = a.publisher("cuppe/r1/cups", "cuppe.v1.CupEvent")
        for i in range(3):
            pub.put(bytes([i]), log_time_ns=1000 + i)
        wait_for(lambda: len(got) == 3, what="three samples")
    assert [s.payload for s in got] == [b"\x00", b"\x01", b"\x02"]
    assert [s.attachment.sequence for s in got] == [1, 2, 3]
    assert [s.log_time_ns for s in got] == [1000, 1001, 1002]
    assert {s.attachment.publisher for s in got} == {pub.publisher_id}
    assert {s.schema for s in got} == {"cuppe.v1.CupEvent"}
    assert {s.key for s in got} == {"cuppe/r1/cups"}


def test_query_reply_error_and_nobody(router: Router) -> None:
    with open_bus(client(router.endpoint)) as a, open_bus(client(router.endpoint)) as b:
        b.queryable("cuppe/test/echo", lambda p: (p[::-1], "x.Y"))

        def boom(p: bytes) -> tuple[bytes, str]:
            raise ValueError("bad request 42")

        b.queryable("cuppe/test/boom", boom)
        b.token("cuppe/_/alive/test/q")
        wait_for(lambda: bool(a.alive()), what="the queryable's token")
        assert a.query("cuppe/test/echo", b"abc", retries=20, wait_s=0.05) == b"cba"
        with pytest.raises(CuppeError, match="cuppe/test/boom: ValueError: bad request 42"):
            a.query("cuppe/test/boom", b"")
        with pytest.raises(NoReply, match=r"cuppe/test/none: nobody answered \(2 attempts of 0.2 s\)"):
            a.query("cuppe/test/none", b"", timeout_s=0.2, retries=2, wait_s=0.01)


def test_no_router_is_a_clear_error_naming_the_endpoint() -> None:
    ep = free_endpoint()
    with pytest.raises(BusError, match=f"{ep}: no zenoh router answered within 0.5 s"):
        with open_bus(ZenohOptions(connect=(ep,), connect_timeout_s=0.5)):
            pass


@pytest.mark.timeout(60)
def test_a_router_on_a_port_in_use_says_so_in_one_clean_line(router: Router) -> None:
    proc = subprocess.run([CUPPE, "router", "--listen", router.endpoint], capture_output=True, text=True, timeout=50)
    addr = router.endpoint.removeprefix("tcp/")
    assert (proc.returncode, proc.stdout) == (2, "")
    # zenoh nests the reason in brackets, each part with the Rust file it comes from:
    # "...bound to tcp/X: [X: Address already in use (os error 98) at /....rs:61.] at /....rs:338."
    assert proc.stderr.splitlines() == [
        f"cuppe router: error: {router.endpoint}: cannot open a zenoh session: Can not create a new "
        f"TCP listener bound to {router.endpoint}: {addr}: Address already in use (os error 98)"
    ]


def test_bad_config_file(tmp_path) -> None:  # type: ignore[no-untyped-def]
    bad = tmp_path / "z.json5"
    bad.write_text("{ mode: 12, }")
    with pytest.raises(BusError, match="z.json5: not a valid zenoh config"):
        ZenohOptions(config_file=str(bad)).config()
    with pytest.raises(BusError, match="missing.json5: no such zenoh config file"):
        ZenohOptions(config_file=str(tmp_path / "missing.json5")).config()


def test_a_late_reply_is_retried_then_nobody_answered(router: Router) -> None:
    import time as _time

    with open_bus(client(router.endpoint)) as a, open_bus(client(router.endpoint)) as b:
        b.queryable("cuppe/test/slow", lambda p: (_time.sleep(0.6), (p, "x.Y"))[1])
        b.token("cuppe/_/alive/test/slow")
        wait_for(lambda: bool(a.alive()), what="the slow queryable's token")
        with pytest.raises(NoReply, match=r"cuppe/test/slow: nobody answered \(2 attempts of 0.2 s\)"):
            a.query("cuppe/test/slow", b"x", timeout_s=0.2, retries=2, wait_s=0.01)


def test_a_bad_key_expression_is_a_bus_error(router: Router) -> None:
    with open_bus(client(router.endpoint)) as a:
        with pytest.raises(BusError, match=r"'a//b' is not a valid key expression"):
            a.subscribe("a//b", lambda s: None)


def test_a_stopping_bus_stops_retrying(router: Router) -> None:
    """60 tries 0.5 s apart would take half a minute; the stop (a signal) ends them at the next wait."""
    with open_bus(client(router.endpoint)) as bus:
        threading.Timer(0.3, bus.stopping.set).start()
        with pytest.raises(NoReply, match=r"cuppe/test/none: nobody answered \(1 attempts of 0.1 s\)"):
            bus.query("cuppe/test/none", b"", timeout_s=0.1, retries=60, wait_s=0.5)
        with pytest.raises(NoReply, match=r"cuppe/test/none: nobody answered \(1 attempts of 0.1 s\)"):
            bus.query_later("cuppe/test/none", b"", timeout_s=0.1, retries=60, wait_s=0.5)()


def test_query_later_overlaps_the_wait_and_retries_when_nobody_answered(router: Router) -> None:
    with open_bus(client(router.endpoint)) as a, open_bus(client(router.endpoint)) as b:
        b.queryable("cuppe/test/echo", lambda p: (p[::-1], "x.Y"))
        b.token("cuppe/_/alive/test/q")
        wait_for(lambda: bool(a.alive()), what="the queryable's token")
        first = a.query_later("cuppe/test/echo", b"abc", retries=20)
        second = a.query_later("cuppe/test/echo", b"xyz", retries=20)
        assert (second(), first()) == (b"zyx", b"cba")  # two in flight, taken in any order
        nobody = a.query_later("cuppe/test/none", b"", timeout_s=0.2, retries=3, wait_s=0.01)
        with pytest.raises(NoReply, match=r"cuppe/test/none: nobody answered \(3 attempts of 0.2 s\)"):
            nobody()  # the first try, then the two left
        with pytest.raises(NoReply, match=r"cuppe/test/none: nobody answered \(1 attempts of 0.2 s\)"):
            a.query_later("cuppe/test/none", b"", timeout_s=0.2, retries=1)()


def test_a_sample_channel_keeps_every_sample_in_order(router: Router) -> None:
    with open_bus(client(router.endpoint)) as a, open_bus(client(router.endpoint)) as b:
        ch = b.channel("cuppe/**", capacity=16)
        b.token("cuppe/_/alive/test/ch")
        wait_for(lambda: a.alive() == ["cuppe/_/alive/test/ch"], what="b's token")
        pub = a.publisher("cuppe/r1/pose", "foxglove.PoseInFrame")
        got = []

        def drain() -> bool:
            while (s := ch.try_recv()) is not None:
                got.append(s)
            return len(got) == 100

        # More than the channel holds: a full channel holds the publisher back (BLOCK), nothing is lost.
        t = threading.Thread(target=lambda: [pub.put(bytes([i]), log_time_ns=10 + i) for i in range(100)])
        t.start()
        wait_for(drain, what="100 samples")
        t.join()
    assert [s.payload for s in got] == [bytes([i]) for i in range(100)]
    assert [s.attachment.sequence for s in got] == list(range(1, 101))
    assert [s.log_time_ns for s in got] == list(range(10, 110))
    assert {s.schema for s in got} == {"foxglove.PoseInFrame"}


def test_shared_memory_is_off_unless_a_config_file_says_otherwise(tmp_path) -> None:  # type: ignore[no-untyped-def]
    # zenoh 1.10 loses large samples in shared memory under load (see ZenohOptions.config)
    def shm(options: ZenohOptions) -> bool:
        return bool(json.loads(options.config().get_json("transport/shared_memory/enabled")))

    assert shm(ZenohOptions()) is False
    assert shm(ZenohOptions(mode="router", listen=("tcp/127.0.0.1:0",))) is False
    plain = tmp_path / "plain.json5"
    plain.write_text('{ mode: "client" }')
    assert shm(ZenohOptions(config_file=str(plain))) is False
    asks = tmp_path / "shm.json5"
    asks.write_text('{ mode: "client", transport: { shared_memory: { enabled: true } } }')
    assert shm(ZenohOptions(config_file=str(asks))) is True


def test_background_puts_keep_the_order_over_a_real_router(router: Router) -> None:
    # Two publishers fed through one background thread: each one's samples arrive in the order
    # queued, with their sequence numbers and log times; close() returns once all are out.
    with open_bus(client(router.endpoint)) as a, open_bus(client(router.endpoint)) as b:
        ch = b.channel("cuppe/**")
        b.token("cuppe/_/alive/test/bg")
        wait_for(lambda: a.alive() == ["cuppe/_/alive/test/bg"], what="b's token")
        pose, log = a.publisher("cuppe/r1/pose", "foxglove.PoseInFrame"), a.publisher("cuppe/r1/log", "foxglove.Log")
        with BackgroundPuts() as puts:
            for i in range(3000):
                puts.put(pose if i % 3 else log, i.to_bytes(2, "little"), 1000 + i)
        got: list = []
        wait_for(lambda: got.extend(ch.take(4096)) or len(got) == 3000, what="3000 samples")
    by_key: dict[str, list[tuple[int, int, int]]] = {}
    for key, payload, _, raw, _ in got:
        att = Attachment.unpack(raw)
        assert att is not None
        by_key.setdefault(key, []).append((int.from_bytes(payload, "little"), att.sequence, att.log_time_ns))
    assert by_key["cuppe/r1/log"] == [(i, k + 1, 1000 + i) for k, i in enumerate(range(0, 3000, 3))]
    assert by_key["cuppe/r1/pose"] == [(i, k + 1, 1000 + i) for k, i in enumerate(i for i in range(3000) if i % 3)]


class _Recording:
    def __init__(self, fail_at: int = -1) -> None:
        self.got: list[tuple[bytes, int]] = []
        self.fail_at = fail_at

    def put(self, payload: bytes, log_time_ns: int | None = None) -> None:
        if len(self.got) == self.fail_at:
            raise RuntimeError("session closed")
        self.got.append((payload, log_time_ns or 0))


def test_background_puts_flush_and_a_failed_put_is_raised_to_the_caller() -> None:
    ok = _Recording()
    puts = BackgroundPuts()
    for i in range(500):
        puts.put(ok, bytes([i % 256]), i)  # type: ignore[arg-type]
    puts.flush()
    assert ok.got == [(bytes([i % 256]), i) for i in range(500)]
    puts.close()
    with pytest.raises(BusError, match="put after close"):
        puts.put(ok, b"x", 1)  # type: ignore[arg-type]

    bad = _Recording(fail_at=10)
    puts = BackgroundPuts()
    for i in range(20):
        puts.put(bad, b"y", i)  # type: ignore[arg-type]
    with pytest.raises(BusError, match="a put failed: session closed"):
        puts.close()
    assert len(bad.got) == 10
    with pytest.raises(BusError, match="a put failed: session closed"):
        puts.put(bad, b"z", 99)  # type: ignore[arg-type]


def test_a_router_does_not_wait_for_scouting_unless_a_config_file_says_so(tmp_path) -> None:  # type: ignore[no-untyped-def]
    # zenoh's default makes a router's open wait 500 ms for scouted peers; with multicast
    # scouting off there are none (cuppe mission's launcher is a router).
    def delay(options: ZenohOptions) -> object:
        return json.loads(options.config().get_json("scouting/delay"))

    assert delay(ZenohOptions(mode="router", listen=("tcp/127.0.0.1:0",))) == 0
    assert delay(ZenohOptions()) == 0
    asks = tmp_path / "delay.json5"
    asks.write_text('{ mode: "router", scouting: { delay: 250 } }')
    assert delay(ZenohOptions(mode="router", config_file=str(asks))) == 250


def test_the_router_fixture_listens_where_it_says_and_stops_after() -> None:
    import os

    from tests.helpers import listening, running_router

    with running_router() as r:
        port = int(r.endpoint.rsplit(":", 1)[1])
        assert r.endpoint == f"tcp/127.0.0.1:{port}" and r.ready_line == f"router listening on {r.endpoint}"
        assert listening(r.pid) == {("tcp", "127.0.0.1", port)}
    with pytest.raises(ProcessLookupError):
        os.kill(r.pid, 0)  # stopped and reaped
