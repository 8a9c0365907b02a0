"""The live view: what is on the bus, served to the Foxglove app over foxglove-sdk's WebSocket server.

Each zenoh key becomes one Foxglove channel (topic = key, message encoding ``protobuf``, schema =
the FileDescriptorSet of the sample's message, as in the logs); each sample is logged on it with
its own log time, payload bytes as received. The WebSocket protocol has no latched topics: a
Foxglove app that connects (or subscribes) after the map went by would never see it, so the bridge
keeps the latest sample of every channel and sends it again when a client subscribes. Samples in
an encoding the project does not know are counted and skipped (the app needs a schema to show
them).

The bridge imports foxglove-sdk (module ``foxglove``) and never zenoh: samples reach it as
:class:`cuppe_runtime.bus.Received` from a :class:`cuppe_runtime.bus.SampleChannel`.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any

from cuppe_runtime import codec
from cuppe_runtime.bus import Received
from cuppe_runtime.errors import CuppeError

__all__ = ["FoxgloveBridge", "BridgeStats"]


@dataclass
class BridgeStats:
    forwarded: int = 0
    resent: int = 0
    skipped: dict[str, int] = field(default_factory=dict)
    """Samples without a schema the project knows, by encoding."""


class FoxgloveBridge:
    """A foxglove-sdk WebSocket server fed with bus samples (:meth:`forward`, one thread)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8765, name: str = "cuppe") -> None:
        import foxglove

        self._fg = foxglove
        self.context = foxglove.Context()
        self._subscribed: deque[int] = deque()
        bridge = self

        class _Listener:
            def on_subscribe(self, client: Any, channel: Any) -> None:
                bridge._subscribed.append(int(channel.id))  # resent by the forwarding thread

        try:
            self.server = foxglove.start_server(
                name=name, host=host, port=port, context=self.context, server_listener=_Listener(),  # type: ignore[arg-type]
            )
        except Exception as exc:  # foxglove-sdk raises its own error for a port in use
            raise CuppeError(f"--host {host} --port {port}: cannot serve the Foxglove WebSocket there: {exc}") from None
        self.host, self.port = host, int(self.server.port)
        self.stats = BridgeStats()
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
        self.server.stop()
