"""The bus's default endpoints, in a module of their own without zenoh, so that the command line
can show them in its help without importing zenoh (:mod:`cuppe_runtime.bus` uses the same)."""

from __future__ import annotations

__all__ = ["DEFAULT_CONNECT", "DEFAULT_LISTEN"]

DEFAULT_CONNECT = "tcp/127.0.0.1:7447"
DEFAULT_LISTEN = "tcp/127.0.0.1:7447"
