"""A status line for long runs, as ``ros2 bag play`` shows one: rewritten in place on a terminal,
a whole line now and then otherwise (a pipe or a file gets no carriage returns)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["StatusLine"]


class StatusLine:
    """Shows a line of status on ``stream``.

    On a terminal (``tty``; default: ``stream.isatty()``) the line is rewritten in place at most
    every ``tty_every_s``; elsewhere a line is written at most every ``every_s``. :meth:`close`
    writes the last state as a whole line, always. The caller asks :meth:`due` (cheap) before it
    formats a line for :meth:`show`.

    >>> import io
    >>> out, now = io.StringIO(), [0.0]
    >>> s = StatusLine(out, tty=False, every_s=10, clock=lambda: now[0])
    >>> s.due()
    False
    >>> now[0] = 10.0
    >>> s.due() and s.show("half way")
    >>> s.close("done")
    >>> out.getvalue()
    'half way\\ndone\\n'
    """

    def __init__(
        self,
        stream: TextIO | None,
        *,
        tty: bool | None = None,
        every_s: float = 10.0,
        tty_every_s: float = 0.1,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.stream = stream
        """None: a quiet status line (``-q``), which shows nothing."""
        self.tty = stream is not None and (stream.isatty() if tty is None else tty)
        self.interval_s = tty_every_s if self.tty else every_s
        self._clock = clock
        self._next = clock() + self.interval_s
        self._closed = stream is None

    def due(self) -> bool:
        """Whether a :meth:`show` now would be written."""
        return not self._closed and self._clock() >= self._next

    def show(self, text: str) -> None:
        """Write ``text`` as the current status (in place on a terminal)."""
        if self._closed:
            return
        self._write(text, end="" if self.tty else "\n")
        self._next = self._clock() + self.interval_s

    def close(self, text: str) -> None:
        """Write the final status as a whole line; nothing is shown after it."""
        if not self._closed:
            self._write(text, end="\n")
            self._closed = True

    def _write(self, text: str, *, end: str) -> None:
        # On a terminal: back to the start of the line, the text, the rest of the old line erased.
        assert self.stream is not None
        self.stream.write(f"\r{text}\x1b[K{end}" if self.tty else f"{text}{end}")
        self.stream.flush()
