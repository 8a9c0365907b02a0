"""Helpers for networked tests: explicit loopback endpoints, waiting on conditions."""

from __future__ import annotations

import socket
import threading
import time
from typing import IO, Callable


def free_endpoint() -> str:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def wait_for(condition: Callable[[], bool], timeout_s: float = 10.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.01)


class Lines:
    """The lines a process writes to a pipe, gathered by a thread as they come (a test waits on
    them with :func:`wait_for` instead of blocking on a read)."""

    def __init__(self, stream: IO[str]) -> None:
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream: IO[str]) -> None:
        for line in stream:
            self.lines.append(line.rstrip("\n"))

    def starting(self, prefix: str) -> list[str]:
        return [ln for ln in list(self.lines) if ln.startswith(prefix)]

    def rest(self, timeout_s: float = 30.0) -> list[str]:
        """Every line, once the stream has ended (the process exited)."""
        self._thread.join(timeout_s)
        return list(self.lines)
