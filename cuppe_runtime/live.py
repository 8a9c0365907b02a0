"""The live view: what is on the bus, served to the Foxglove app over foxglove-sdk's WebSocket server.

Each zenoh key becomes one Foxglove channel (topic = key, message encoding ``protobuf``, schema =
the FileDescriptorSet of the sample's message, as in the logs); each sample is logged on it with
its own log time, payload bytes as received. The WebSocket protocol has no latched topics: a
Foxglove app that connects (or subscribes) after the map went by would never see it, so the bridge
keeps the latest sample of every channel and sends it again when a client subscribes. Samples in
an encoding the project does not know are counted and skipped (the app needs a schema to show
them).

Clients reach the view through a front door (:class:`_FrontDoor`, on the ``websockets`` library),
not foxglove-sdk's socket itself. foxglove-sdk 0.30 (the newest release) answers only clients that
offer its subprotocols ``foxglove.sdk.v1.1`` or ``foxglove.sdk.v1``, and refuses with HTTP 400
those that offer only ``foxglove.websocket.v1``: Foxglove's own client library
``@foxglove/ws-protocol`` 0.8 (``FoxgloveClient``) and Lichtblick, the open fork of Foxglove
Studio. The messages the view uses are the same under either name (serverInfo, advertise,
subscribe, unsubscribe, message data; ``tests/runtime/test_live.py`` checks them with
``FoxgloveClient``), so the front door accepts all three names and relays every WebSocket message,
unchanged, to the sdk's server on a loopback port of its own, under the sdk's name. It is also
where a client that leaves is noticed: one line (``client 127.0.0.1:51234 left (...)``), where
foxglove-sdk logged an error for every message it could no longer send.

The bridge imports foxglove-sdk (module ``foxglove``) and never zenoh: samples reach it as
:class:`cuppe_runtime.bus.Received` from a :class:`cuppe_runtime.bus.SampleChannel`.
"""

from __future__ import annotations

import asyncio
import errno
import logging
import socket
import sys
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from cuppe_runtime import codec
from cuppe_runtime.bus import Received
from cuppe_runtime.errors import CuppeError, UsageError

__all__ = ["FoxgloveBridge", "BridgeStats", "SUBPROTOCOLS", "check_listen"]

SUBPROTOCOLS = ("foxglove.sdk.v1.1", "foxglove.sdk.v1", "foxglove.websocket.v1")
"""The WebSocket subprotocols the live view accepts, the preferred first (foxglove-sdk's order;
the Foxglove app offers ``foxglove.sdk.v1`` and ``foxglove.websocket.v1``)."""

_SDK_NAME = {"foxglove.websocket.v1": "foxglove.sdk.v1"}
"""The name under which the front door relays a client's subprotocol to foxglove-sdk."""

START_TIMEOUT_S = 30.0
"""How long opening or closing the front door may take (it is a local socket: far less)."""


def _listen_error(host: str, port: int, exc: OSError) -> UsageError:
    """What a failed ``listen`` on ``host``:``port`` means, as an error naming the flag at fault."""
    if isinstance(exc, socket.gaierror):
        return UsageError("--host", host, f"{host!r} is neither an address nor a known host name ({exc.strerror})")
    if exc.errno == errno.EADDRINUSE:
        return UsageError(
            "--port", port, f"{port} is in use on {host} by another process; give another port, or 0 for a free one"
        )
    if exc.errno == errno.EADDRNOTAVAIL:
        return UsageError("--host", host, f"{host} is not an address of this machine ({exc.strerror})")
    if exc.errno == errno.EACCES:
        return UsageError(
            "--port", port, f"{port}: no permission to listen there on {host} (ports below 1024 need privileges)"
        )
    return UsageError("--host", host, f"cannot listen on {host} port {port}: {exc.strerror or exc}")


def check_listen(host: str, port: int) -> None:
    """Raise :class:`UsageError` naming ``--host`` or ``--port`` unless the live view can listen there.

    Binds (and closes at once) a socket on every address ``host`` stands for, as the server will,
    so that ``cuppe mission --foxglove`` refuses a busy port or an unknown host before any worker
    starts. Port 0 (any free one) never is busy.
    """
    try:
        infos = socket.getaddrinfo(host or None, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise _listen_error(host, port, exc) from None
    for family, kind, proto, _, addr in infos:
        with socket.socket(family, kind, proto) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as asyncio's server: a port in TIME_WAIT is free
            if family == socket.AF_INET6:
                s.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 1)
            try:
                s.bind(addr)
            except OSError as exc:
                raise _listen_error(host, port, exc) from None


@dataclass
class BridgeStats:
    forwarded: int = 0
    resent: int = 0
    skipped: dict[str, int] = field(default_factory=dict)
    """Samples without a schema the project knows, by encoding."""
    clients: int = 0
    """WebSocket clients that connected."""


class FoxgloveBridge:
    """A foxglove-sdk WebSocket server fed with bus samples (:meth:`forward`, one thread).

    Parameters
    ----------
    host, port
        Where clients connect (``port`` 0: any free one; :attr:`port` says which). A host or port
        the view cannot listen on raises :class:`UsageError` naming ``--host`` or ``--port``.
    name
        The server's name, shown by the Foxglove app.
    on_event
        Called with one line when a client connects or leaves (from the front door's thread).
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 8765,
        name: str = "cuppe",
        *,
        on_event: Callable[[str], None] | None = None,
    ) -> None:
        import foxglove
        from foxglove.websocket import ServerListener

        self._fg = foxglove
        self.context = foxglove.Context()
        self._subscribed: deque[int] = deque()
        self.stats = BridgeStats()
        bridge = self

        class _Listener(ServerListener):
            # The Protocol's own methods answer every other callback (foxglove-sdk calls
            # on_unsubscribe on every unsubscribe and disconnect).
            def on_subscribe(self, client: Any, channel: Any) -> None:
                bridge._subscribed.append(int(channel.id))  # resent by the forwarding thread

        try:
            self._sdk = foxglove.start_server(
                name=name,
                host="127.0.0.1",
                port=0,
                context=self.context,
                server_listener=_Listener(),
            )
        except Exception as exc:  # foxglove-sdk raises its own error type
            raise CuppeError(f"foxglove-sdk cannot start its WebSocket server on loopback: {exc}") from None
        try:
            self._door = _FrontDoor(
                host, port, f"ws://127.0.0.1:{int(self._sdk.port)}", on_event or (lambda line: None), self.stats
            )
        except BaseException:
            self._sdk.stop()
            raise
        self.host, self.port = host, self._door.port
        self._channels: dict[tuple[str, str], Any] = {}
        self._by_id: dict[int, Any] = {}
        self._latest: dict[int, tuple[bytes, int]] = {}

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def _channel(self, s: Received) -> Any | None:
        key = (s.key, s.encoding)
        ch = self._channels.get(key)
        if ch is not None or key in self._channels:
            return ch
        name = s.schema
        if name is None or codec.message_class(name) is None:
            self._channels[key] = None
            return None
        schema = self._fg.Schema(name=name, encoding="protobuf", data=codec.file_descriptor_set(name))
        ch = self._fg.Channel(s.key, schema=schema, message_encoding="protobuf", context=self.context)
        self._channels[key] = ch
        self._by_id[int(ch.id())] = ch
        return ch

    def forward(self, s: Received) -> None:
        """Log one sample on its channel (made on first use) and keep it as the channel's latest."""
        self.resend_subscribed()
        ch = self._channel(s)
        if ch is None:
            self.stats.skipped[s.encoding] = self.stats.skipped.get(s.encoding, 0) + 1
            return
        t = s.log_time_ns
        ch.log(s.payload, log_time=t)
        self._latest[int(ch.id())] = (s.payload, t)
        self.stats.forwarded += 1

    def resend_subscribed(self) -> None:
        """Send the latest sample of every channel a client subscribed to since the last call
        (to every subscriber of the channel: foxglove-sdk logs to a channel, not to one client;
        the others see one repeated sample)."""
        while self._subscribed:
            cid = self._subscribed.popleft()
            latest = self._latest.get(cid)
            if latest is not None:
                self._by_id[cid].log(latest[0], log_time=latest[1])
                self.stats.resent += 1

    def close(self) -> None:
        """Close the front door (its clients are told the server is going away), then the sdk's server."""
        try:
            self._door.close()
        finally:
            self._sdk.stop()


class _QuietLog(logging.LoggerAdapter[logging.Logger]):
    """The front door's log, for ``websockets``: a warning or an error is one line through
    ``say`` (with its exception's message, never a traceback); the rest is dropped. Without it,
    ``websockets`` would print a traceback for, say, a port scanner's garbled handshake."""

    def __init__(self, say: Callable[[str], None]) -> None:
        super().__init__(logging.getLogger(__name__), {})
        self._say = say

    def isEnabledFor(self, level: int) -> bool:
        return level >= logging.WARNING

    def log(self, level: int, msg: object, *args: object, exc_info: object = None, **kwargs: object) -> None:
        if level < logging.WARNING:
            return
        text = str(msg) % args if args else str(msg)
        exc = sys.exc_info()[1] if exc_info is True else exc_info if isinstance(exc_info, BaseException) else None
        self._say(f"{text}: {exc}" if exc is not None and str(exc) else text)


def _peer(address: Any) -> str:
    if isinstance(address, tuple) and len(address) >= 2:
        host = str(address[0])
        return f"[{host}]:{address[1]}" if ":" in host else f"{host}:{address[1]}"
    return str(address)


class _FrontDoor:
    """The live view's listening socket: a ``websockets`` server on its own asyncio thread that
    accepts :data:`SUBPROTOCOLS` and relays every message both ways between a client and the
    foxglove-sdk server at ``upstream``, one upstream connection per client.

    Back-pressure passes through: a client that reads slowly makes the relay read the sdk slowly,
    and the sdk drops the oldest messages of that client as it would without the relay."""

    def __init__(self, host: str, port: int, upstream: str, say: Callable[[str], None], stats: BridgeStats) -> None:
        self._upstream = upstream
        self._say = say
        self._stats = stats
        self._log = _QuietLog(say)
        self._closing = False
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="cuppe-live-view", daemon=True)
        self._thread.start()
        try:
            self._server = asyncio.run_coroutine_threadsafe(self._open(host, port), self._loop).result(START_TIMEOUT_S)
        except OSError as exc:
            self._stop_loop()
            raise _listen_error(host, port, exc) from None
        except BaseException:
            self._stop_loop()
            raise
        self.port = int(self._server.sockets[0].getsockname()[1])

    async def _open(self, host: str, port: int) -> Any:
        from websockets.asyncio.server import serve
        from websockets.typing import Subprotocol

        return await serve(
            self._relay,
            host or None,
            port,
            subprotocols=[Subprotocol(p) for p in SUBPROTOCOLS],
            compression=None,
            logger=self._log,
        )  # foxglove-sdk compresses no frame either

    async def _relay(self, client: Any) -> None:
        from websockets.asyncio.client import connect
        from websockets.exceptions import ConnectionClosed, WebSocketException
        from websockets.typing import Subprotocol

        peer = _peer(client.remote_address)
        offered = str(client.subprotocol)
        self._stats.clients += 1
        self._say(f"client {peer} connected ({offered})")
        sent = 0

        async def down(sdk: Any) -> None:
            nonlocal sent
            try:
                async for message in sdk:
                    await client.send(message)
                    sent += 1
            except ConnectionClosed:
                pass

        async def up(sdk: Any) -> None:
            try:
                async for message in client:
                    await sdk.send(message)
            except ConnectionClosed:
                pass

        why = "it closed the connection"
        try:
            async with connect(
                self._upstream,
                subprotocols=[Subprotocol(_SDK_NAME.get(offered, offered))],
                compression=None,
                max_size=None,
                ping_interval=None,
                logger=self._log,
            ) as sdk:
                tasks = [asyncio.create_task(up(sdk)), asyncio.create_task(down(sdk))]
                done, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
                for t in pending:
                    t.cancel()
                await asyncio.gather(*pending, return_exceptions=True)
                if self._closing:
                    why = "the live view stops"
                elif tasks[0] in done:
                    if client.close_code in (None, 1006):  # no close frame came: 1006, "abnormal closure"
                        why = "connection lost"
                else:
                    why = "the server dropped it"
        except (TimeoutError, OSError, WebSocketException) as exc:
            why = f"cannot reach foxglove-sdk's server: {exc}"
        finally:
            self._say(f"client {peer} left ({why}; {sent} messages sent)")

    def close(self) -> None:
        async def shut() -> None:
            self._closing = True
            self._server.close()
            await self._server.wait_closed()

        try:
            asyncio.run_coroutine_threadsafe(shut(), self._loop).result(START_TIMEOUT_S)
        finally:
            self._stop_loop()

    def _stop_loop(self) -> None:
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(START_TIMEOUT_S)
        if not self._thread.is_alive():
            self._loop.close()
