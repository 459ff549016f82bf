"""``hil run --live``: the session's Foxglove channels served over the Foxglove WebSocket protocol.

foxglove-sdk's server does the protocol. The control loop only puts bytes in a bounded queue
(never blocks: a full queue drops the frame and counts it); a thread hands them to the server,
which keeps its own bounded backlog per viewer. A slow viewer so never slows a lockstep session.
"""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass
from typing import Callable

from ..errors import HilError

DEFAULT_PORT = 8765


@dataclass
class LiveConfig:
    """Where the live view listens; port 0 picks a free one."""

    port: int = DEFAULT_PORT
    host: str = "127.0.0.1"
    queue_size: int = 4096          # frames between the loop and the server thread
    backlog: int = 1024             # frames the server buffers per viewer
    announce: Callable[[str], None] | None = None    # told the ws:// address once the server listens
    wait_for_viewer_s: float = 0.0  # hold the session's start until a viewer subscribes (at most this long)


class LiveError(HilError):
    """The live view's server could not start (the port is taken, the address is not this machine's)."""


class _Listener:
    """foxglove-sdk ServerListener: counts the viewers of each topic, notes the first subscription."""

    def __init__(self, event: threading.Event):
        self.event = event
        self.viewers: dict[str, int] = {}
        self._lock = threading.Lock()

    def on_subscribe(self, client, channel) -> None:
        with self._lock:
            self.viewers[channel.topic] = self.viewers.get(channel.topic, 0) + 1
        self.event.set()

    def on_unsubscribe(self, client, channel) -> None:
        with self._lock:
            self.viewers[channel.topic] = max(0, self.viewers.get(channel.topic, 0) - 1)


class LiveServer:
    """A Foxglove WebSocket server fed through a bounded queue; ``sink`` is a FoxgloveScene sink.

    ``specs``: the channels to advertise at once (so a viewer can subscribe before the first message)."""

    def __init__(self, config: LiveConfig, specs=()):
        import foxglove

        self.config = config
        self.subscribed = threading.Event()
        self._listener = _Listener(self.subscribed)
        self._advertised: set[str] = set()      # topics whose channel exists (a viewer can subscribe)
        self._foxglove = foxglove
        self._ctx = foxglove.Context()
        try:
            self._server = foxglove.start_server(name="mecanum-hil", host=config.host, port=config.port,
                                                 context=self._ctx, message_backlog_size=config.backlog,
                                                 server_listener=self._listener)
        except Exception as exc:  # the SDK raises its own error type for a bind failure
            raise LiveError(f"--live could not listen on {config.host}:{config.port} ({exc})",
                            "pick another port (--live 0 picks a free one)") from None
        self._port = self._server.port
        self._channels: dict[str, object] = {}
        for spec in specs:
            self._channel(spec)
        self._queue: queue.Queue = queue.Queue(maxsize=config.queue_size)
        self.sent = 0
        self.dropped = 0
        self._thread = threading.Thread(target=self._pump, name="hil-live", daemon=True)
        self._thread.start()
        if config.announce is not None:
            config.announce(self.url)

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return self._port

    @property
    def url(self) -> str:
        host = self.config.host
        return f"ws://[{host}]:{self.port}" if ":" in host else f"ws://{host}:{self.port}"

    def wait_for_viewer(self) -> bool:
        """Block until a viewer subscribed or ``wait_for_viewer_s`` ran out; True if one did."""
        return self.subscribed.wait(self.config.wait_for_viewer_s)

    def wanted(self, topic: str) -> bool:
        """False for an advertised topic nobody watches (its messages are not even queued)."""
        return topic not in self._advertised or self._listener.viewers.get(topic, 0) > 0

    def sink(self, spec, data: bytes, log_ns: int) -> None:
        """Queue one message; never blocks (a full queue drops it and counts the drop)."""
        if not self.wanted(spec.topic):
            return
        try:
            self._queue.put_nowait((spec, data, log_ns))
        except queue.Full:
            self.dropped += 1

    def submit(self, topic: str, encode: Callable[[], tuple], log_ns: int) -> None:
        """Queue a message for ``topic`` that ``encode()`` turns into (spec, bytes) on the server's thread;
        never blocks."""
        if not self.wanted(topic):
            return
        try:
            self._queue.put_nowait((None, encode, log_ns))
        except queue.Full:
            self.dropped += 1

    def _channel(self, spec):
        ch = self._channels.get(spec.topic)
        if ch is None:
            fg = self._foxglove
            schema = fg.Schema(name=spec.schema_name, encoding="jsonschema", data=spec.schema_bytes())
            ch = fg.Channel(spec.topic, schema=schema, message_encoding="json", context=self._ctx)
            self._channels[spec.topic] = ch
            self._advertised.add(spec.topic)
        return ch

    def _pump(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            spec, data, log_ns = item
            if spec is None:
                try:
                    spec, data = data()
                except Exception:  # a message the live view cannot encode is lost to it, not to the session
                    self.dropped += 1
                    continue
            self._channel(spec).log(data, log_time=log_ns)
            self.sent += 1

    def close(self) -> None:
        """Hand over what is queued, then stop the server."""
        self._queue.put(None)
        self._thread.join(timeout=5.0)
        self._server.stop()
