"""The player behind `cuppe replay`: validated options, the log read before any bus, a play."""

from __future__ import annotations

import dataclasses
import io
import threading
from pathlib import Path
from typing import Any

import pytest

from cuppe_runtime.bus import Received, ZenohOptions, open_bus
from cuppe_runtime.errors import CuppeError, OptionError
from cuppe_runtime.logs import LogError, log_span, mission_start, recorded
from cuppe_runtime.mcap_writer import McapWriter
from cuppe_runtime.player import Player, PlayOptions
from tests.helpers import Router, wait_for

GOLDEN = Path(__file__).parents[1] / "data" / "golden" / "sweep-tray3.mcap"
NOBODY = ZenohOptions(mode="client", connect=("tcp/127.0.0.1:9",), connect_timeout_s=0.5)


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("rate", -1, "a number of log seconds per wall-clock second from 0 to 1e+12 (0: as fast as possible)"),
        (
            "rate",
            float("nan"),
            "a number of log seconds per wall-clock second from 0 to 1e+12 (0: as fast as possible)",
        ),
        ("rate", 1e13, "a number of log seconds per wall-clock second from 0 to 1e+12 (0: as fast as possible)"),
        ("rate", "2", "a number of log seconds per wall-clock second from 0 to 1e+12 (0: as fast as possible)"),
        ("rate", True, "a number of log seconds per wall-clock second from 0 to 1e+12 (0: as fast as possible)"),
        ("start_s", -0.5, "a number of seconds from 0 to 1e+12"),
        ("start_s", float("inf"), "a number of seconds from 0 to 1e+12"),
        ("loop", 1, "True or False"),
        ("serve_map", "no", "True or False"),
        ("keys", (), "a non-empty tuple of zenoh key expressions"),
        ("keys", "cuppe/**", "a non-empty tuple of zenoh key expressions"),
        ("keys", ("cuppe/**", 3), "a non-empty tuple of zenoh key expressions"),
    ],
)
def test_a_bad_option_is_refused_naming_the_field_and_the_value(field: str, value: Any, expected: str) -> None:
    with pytest.raises(OptionError) as caught:
        PlayOptions(**{field: value})
    assert (caught.value.name, caught.value.expected) == (field, expected)
    assert caught.value.value is value  # the very value given (a NaN too)
    assert str(caught.value) == f"{field} must be {expected}, got {value!r}"
    assert isinstance(caught.value, CuppeError) and isinstance(caught.value, ValueError)


def test_a_bad_key_expression_is_refused_with_zenohs_reason() -> None:
    with pytest.raises(
        OptionError,
        match=r"^keys must be a zenoh key expression \('a/\$b' is not a valid key expression: .+\), got 'a/\$b'$",
    ) as caught:
        PlayOptions(keys=("cuppe/**", "a/$b"))
    assert caught.value.value == "a/$b"


def test_the_options_are_frozen_keyword_only_and_keep_their_keys_as_a_tuple() -> None:
    o = PlayOptions(rate=0, keys=["cuppe/r1/pose"])  # type: ignore[arg-type]
    assert (o.rate, o.loop, o.start_s, o.keys, o.serve_map) == (0.0, False, 0.0, ("cuppe/r1/pose",), True)
    assert PlayOptions() == PlayOptions(rate=1.0, loop=False, start_s=0.0, keys=("**",), serve_map=True)
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.rate = 2.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        PlayOptions(2.0)  # type: ignore[misc]


def test_the_player_reads_the_log_before_it_plays() -> None:
    p = Player(str(GOLDEN), PlayOptions(start_s=30))
    span = log_span(str(GOLDEN))
    start = mission_start(str(GOLDEN))
    assert span is not None and start is not None
    assert (p.empty, p.first_ns, p.end_ns, p.mission_start_ns) == (False, span[0], span[1], start)
    assert p.begin_ns == start + 30_000_000_000
    assert Player(str(GOLDEN)).begin_ns == span[0]  # start_s 0: the whole log, from its first message


def test_a_log_that_cannot_be_read_fails_when_the_player_is_made(tmp_path: Path) -> None:
    with pytest.raises(LogError, match=f"^{tmp_path / 'none.mcap'}: no such log$"):
        Player(str(tmp_path / "none.mcap"))
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    with pytest.raises(LogError, match=f"^{bad}: not a readable MCAP log: "):
        Player(str(bad))


def test_an_empty_log_plays_nothing_and_opens_no_bus(tmp_path: Path) -> None:
    empty = tmp_path / "empty.mcap"
    with open(empty, "wb") as f:
        McapWriter(f).finish()
    p = Player(str(empty))
    assert p.empty
    out = io.StringIO()
    r = p.play(NOBODY, status=out, stop=threading.Event())  # nobody listens at NOBODY: no bus opened
    assert (r.messages, r.rounds, r.stopped, out.getvalue()) == (0, 0, False, "")


@pytest.mark.timeout(120)
def test_a_play_puts_every_message_of_the_keys_on_the_bus_as_recorded(router: Router) -> None:
    keys = ("cuppe/r1/pose", "cuppe/r1/cups")
    expected = [(r.key, r.encoding, r.attachment, r.payload) for r in recorded(str(GOLDEN), list(keys))]
    ep = router.endpoint
    got: list[tuple[str, str, bytes | None, bytes]] = []
    lock = threading.Lock()

    def on_sample(s: Received) -> None:
        with lock:
            got.append((s.key, s.encoding, s.raw_attachment, s.payload))

    with open_bus(ZenohOptions(connect=(ep,)), "test") as bus:
        bus.subscribe("cuppe/**", on_sample)
        out = io.StringIO()
        r = Player(str(GOLDEN), PlayOptions(rate=0, keys=keys)).play(
            ZenohOptions(mode="client", connect=(ep,)), status=out, stop=threading.Event()
        )
        wait_for(lambda: len(got) >= len(expected), timeout_s=30, what="every message played")
    assert (r.messages, r.rounds, r.stopped) == (len(expected), 1, False)
    for key in keys:  # each key's messages in the log's order (one publisher a key)
        assert [m for m in got if m[0] == key] == [m for m in expected if m[0] == key]
    assert len(got) == len(expected)
    assert out.getvalue().endswith(f", rate max, {len(expected):,} messages\n") and out.getvalue().startswith(
        "cuppe replay: [done] "
    )
