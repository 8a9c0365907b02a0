"""The player: a log's messages put back on the bus, paced by log time (what ``cuppe replay`` runs).

As rosbag2's player: :class:`PlayOptions` says what to play and how fast, :class:`Player` plays
one log with them. Each message goes out on its recorded key with its recorded encoding and
attachment (publisher id, sequence number, log time), in log-time order, from publishers with
CongestionControl.BLOCK: a slow subscriber slows the replay down instead of losing messages. A
log that carries its map also answers ``cuppe/_/planner/map`` with it, as the planner did.

Only the standard library is imported with this module; the log reader and the bus when a
:class:`Player` is made or plays (``cuppe --help`` starts no zenoh).
"""

from __future__ import annotations

import math
import os
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TextIO

from cuppe_runtime import keys as key_space
from cuppe_runtime.errors import OptionError

if TYPE_CHECKING:
    from cuppe_runtime.bus import RawPublisher, ZenohOptions

__all__ = ["PlayOptions", "PlayResult", "Player", "status_text"]

MAX_RATE = 1e12
"""The largest rate or start accepted (larger overflows nanoseconds; nobody means it)."""


def _number(name: str, value: Any, expected: str) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or not 0 <= value <= MAX_RATE
    ):
        raise OptionError(name, value, expected)
    return float(value)


@dataclass(frozen=True, kw_only=True)
class PlayOptions:
    """How to play a log; every field is checked when the options are made (:class:`OptionError`
    naming the field and the value).

    >>> PlayOptions(rate=0).rate
    0.0
    >>> PlayOptions(rate=-1)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    cuppe_runtime.errors.OptionError: rate must be a number of log seconds per wall-clock second ... got -1
    """

    rate: float = 1.0
    """Log seconds per wall-clock second; 0: as fast as the bus takes them."""
    loop: bool = False
    """Start again at the end, until stopped."""
    start_s: float = 0.0
    """Begin this many seconds of log time after the mission's start
    (:func:`cuppe_runtime.logs.mission_start`); 0: the whole log, from its first message."""
    keys: tuple[str, ...] = ("**",)
    """Zenoh key expressions: only the messages whose keys match one of them are played."""
    serve_map: bool = True
    """Answer ``cuppe/_/planner/map`` with the log's map, when it carries one."""

    def __post_init__(self) -> None:
        object.__setattr__(
            self,
            "rate",
            _number(
                "rate",
                self.rate,
                "a number of log seconds per wall-clock second from 0 to 1e+12 (0: as fast as possible)",
            ),
        )
        object.__setattr__(self, "start_s", _number("start_s", self.start_s, "a number of seconds from 0 to 1e+12"))
        for name in ("loop", "serve_map"):
            if not isinstance(getattr(self, name), bool):
                raise OptionError(name, getattr(self, name), "True or False")
        keys = self.keys
        if (
            isinstance(keys, str)
            or not isinstance(keys, (tuple, list))
            or not keys
            or not all(isinstance(k, str) for k in keys)
        ):
            raise OptionError("keys", keys, "a non-empty tuple of zenoh key expressions")
        from cuppe_runtime.bus import BusError, check_keyexpr

        for k in keys:
            try:
                check_keyexpr(k)
            except BusError as exc:
                raise OptionError("keys", k, f"a zenoh key expression ({exc})") from None
        object.__setattr__(self, "keys", tuple(keys))


@dataclass(frozen=True)
class PlayResult:
    """What a :meth:`Player.play` did."""

    messages: int
    """Messages put on the bus, over every round."""
    rounds: int
    """Rounds played to their end, or stopped in."""
    stopped: bool
    """Whether it was stopped (a signal, or the caller's event) before it ended by itself."""
    last_log_time_ns: int
    """The log time of the last message read of the keys played (the log's first without any)."""


def status_text(
    state: str, t_ns: int, mission_start_ns: int, end_ns: int, rate: float, messages: int, round_: int = 1
) -> str:
    """The status line: ``cuppe replay: [running] 12.5 / 3600.0 s, rate 1, 42 messages``; the
    times in seconds of log time from the mission's start (negative before it).

    >>> status_text("running", 12_500_000_000, 0, 3_600_000_000_000, 1.0, 42)
    'cuppe replay: [running] 12.5 / 3600.0 s, rate 1, 42 messages'
    >>> status_text("done", 2_000_000_000, 1_000_000_000, 3_000_000_000, 0.0, 1_234_567, round_=3)
    'cuppe replay: [done] 1.0 / 2.0 s, rate max, 1,234,567 messages, round 3'
    """
    rate_text = "max" if rate == 0 else f"{rate:g}"
    rounds = f", round {round_}" if round_ > 1 else ""
    return (
        f"cuppe replay: [{state}] {(t_ns - mission_start_ns) / 1e9:.1f} / {(end_ns - mission_start_ns) / 1e9:.1f} s, "
        f"rate {rate_text}, {messages:,} messages{rounds}"
    )


class Player:
    """Plays the log at ``path`` with ``options`` (None: the defaults).

    Making one reads what the replay needs from the log (its span, the mission's start, its map),
    so a log that cannot be read fails here (:class:`~cuppe_runtime.logs.LogError`), before any
    bus is opened. :attr:`empty` says whether it has any message at all.
    """

    def __init__(self, path: str, options: PlayOptions | None = None) -> None:
        from cuppe_runtime.logs import log_span, map_files, mission_start

        self.path = path
        self.options = options = PlayOptions() if options is None else options
        span = log_span(path)
        self.empty = span is None
        """A log without messages: nothing to play (and :meth:`play` plays nothing)."""
        self.first_ns, self.end_ns = span if span is not None else (0, 0)
        """The log times of the log's first and last messages."""
        start = mission_start(path) if span is not None else None
        self.mission_start_ns = start if start is not None else self.first_ns
        """The mission's start: where ``start_s`` counts from, and the status line's times."""
        self._map = None if span is None or not options.serve_map else map_files(path)
        self.begin_ns = self.mission_start_ns + int(options.start_s * 1e9) if options.start_s > 0 else self.first_ns
        """The log time of the first message played."""

    def play(
        self, zenoh: ZenohOptions, *, status: TextIO | None = None, stop: threading.Event | None = None
    ) -> PlayResult:
        """Put the messages on the bus that ``zenoh`` opens, until the log's end (every round of
        it with ``loop``) or ``stop``; ``stop`` None: until SIGINT or SIGTERM (handlers set here).

        While it plays, a status line on ``status`` (None: none) shows the log time, the rate and
        the messages sent: rewritten in place on a terminal, every 10 s otherwise; the last state
        always, when it ends."""
        from cuppe_runtime.bus import open_bus
        from cuppe_runtime.logs import recorded
        from cuppe_runtime.status_line import StatusLine
        from cuppe_runtime.workers import stop_on_signals

        opts = self.options
        if self.empty:
            return PlayResult(0, 0, False, self.first_ns)
        if stop is None:
            stop = stop_on_signals()
        begin, start_ns, t_end, rate = self.begin_ns, self.mission_start_ns, self.end_ns, opts.rate
        n = rounds = 0
        last = self.first_ns
        t_shown = begin
        line = StatusLine(status)

        def show(state: str) -> None:
            line.show(status_text(state, t_shown, start_ns, t_end, rate, n, rounds + 1))

        with open_bus(zenoh, "replay") as bus:
            bus.token(key_space.alive_key("replay", str(os.getpid())))
            if self._map is not None:
                map_bytes = self._map.SerializeToString()
                bus.queryable(key_space.PLANNER_MAP, lambda _: (map_bytes, "cuppe.v1.MapFiles"))
            pubs: dict[tuple[str, str], RawPublisher] = {}
            while not stop.is_set():
                wall0 = time.monotonic()
                before = n
                for r in recorded(self.path, list(opts.keys)):
                    last = r.log_time_ns
                    if r.log_time_ns < begin:
                        continue
                    if rate > 0:
                        due = wall0 + (r.log_time_ns - begin) / 1e9 / rate
                        # Waits in slices, so that the status line's clock runs on through a long gap.
                        while (delay := due - time.monotonic()) > 0 and not stop.wait(min(delay, line.interval_s)):
                            if line.due():
                                t_shown = begin + int((time.monotonic() - wall0) * rate * 1e9)
                                show("running")
                    if stop.is_set():
                        break
                    pub = pubs.get((r.key, r.encoding))
                    if pub is None:
                        pub = pubs[(r.key, r.encoding)] = bus.raw_publisher(r.key, r.encoding)
                    pub.put(r.payload, r.attachment)
                    n += 1
                    t_shown = r.log_time_ns
                    if line.due():
                        show("running")
                rounds += 1
                if not opts.loop or n == before:  # a round with nothing to send would spin
                    break
        stopped = stop.is_set()
        line.close(status_text("stopped" if stopped else "done", t_shown, start_ns, t_end, rate, n, max(rounds, 1)))
        return PlayResult(n, rounds, stopped, last)
