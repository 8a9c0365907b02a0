"""The bus's default endpoints, in a module of their own without zenoh, so that the command line
can show them in its help without importing zenoh (:mod:`cuppe_runtime.bus` uses the same).

The default is ``tcp/127.0.0.1:7447``, zenoh's own port, where ``cuppe router`` and, when it is
free, ``cuppe mission`` listen, and where every other command connects. The environment variable
:data:`ENDPOINT_ENV` moves it for every command at once (the tests use it so that they never depend
on port 7447 being free on the machine).
"""

from __future__ import annotations

import os

__all__ = ["DEFAULT_CONNECT", "DEFAULT_LISTEN", "BUILTIN_ENDPOINT", "ENDPOINT_ENV", "default_endpoint"]

BUILTIN_ENDPOINT = "tcp/127.0.0.1:7447"
ENDPOINT_ENV = "CUPPE_ZENOH_ENDPOINT"
"""When set, the endpoint every command uses by default instead of :data:`BUILTIN_ENDPOINT`."""


def default_endpoint() -> str:
    """The default endpoint now: :data:`ENDPOINT_ENV` if set and not empty, else
    :data:`BUILTIN_ENDPOINT` (the command line checks the variable's value, naming it)."""
    return os.environ.get(ENDPOINT_ENV, "").strip() or BUILTIN_ENDPOINT


DEFAULT_CONNECT = default_endpoint()
"""The default when this module was imported (for ``--help``); code that opens a session calls
:func:`default_endpoint`."""
DEFAULT_LISTEN = DEFAULT_CONNECT
