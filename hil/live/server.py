"""``hil run --live``: the session's Foxglove channels served over the Foxglove WebSocket protocol.

The rig's own server of the published protocol (``foxglove.websocket.v1``; ``foxglove.sdk.v1``,
what newer Foxglove apps ask for, is accepted too), on the ``websockets`` library, so that it can
promise what a session needs of it (foxglove-sdk's server promises none of these):

- the control loop only puts messages in a bounded queue, never blocks (a full queue drops the
  frame and counts it); a thread encodes them and hands them to the server's event loop;
- each viewer has its own bounded backlog: a full backlog drops that viewer's frames and counts
  them for it; a viewer that lost a whole backlog's worth without taking one frame (it does not
  read) is disconnected, never holding the others or the session;
- the static channels (arena, robot, desired path) are latched: a viewer that subscribes after
  they were published gets the last one at once;
- ``close()`` is bounded: a connection that never finished its handshake, or never reads, is
  aborted, and the server's thread is given up on after ``stop_timeout_s``.
"""

from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass
from typing import Callable

from ..errors import HilError
from .ws import SUBPROTOCOLS, ViewerStats, TopicViewers, WsServer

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
    handshake_timeout_s: float = 10.0   # a connection that has not finished its handshake by then is closed
    stop_timeout_s: float = 3.0     # close() waits at most this long for the server's thread
    send_buffer: int = 64 * 1024    # SO_SNDBUF of each viewer's socket (what a viewer that never reads can hold)


class LiveError(HilError):
    """The live view's server could not start (the port is taken, the address is not this machine's)."""


def ws_url(host: str, port: int) -> str:
    """ws://HOST:PORT, an IPv6 address in brackets (RFC 3986)."""
    return f"ws://[{host}]:{port}" if ":" in host else f"ws://{host}:{port}"


class LiveServer:
    """A Foxglove WebSocket server fed through a bounded queue; ``sink`` is a FoxgloveScene sink.

    ``specs``: the channels to advertise at once (so a viewer can subscribe before the first message);
    ``latched``: topics whose last message a viewer that subscribes later gets at once."""

    def __init__(self, config: LiveConfig, specs=(), latched=()):
        self.config = config
        self.latched = frozenset(latched)
        self.subscribed = threading.Event()
        self._listener = TopicViewers(self.subscribed)
        self.session_id = f"mecanum-hil-{time.time_ns()}"
        self.viewer_stats: list[ViewerStats] = []    # one per viewer that connected, in order
        self._advertised: set[str] = {spec.topic for spec in specs}
        self._server = WsServer(self)
        try:
            self._server.start()
        except OSError as exc:
            raise LiveError(f"--live could not listen on {config.host}:{config.port} ({exc.strerror or exc})",
                            "pick another port (--live 0 picks a free one)") from None
        self._port = self._server.port
        self._call(self._server.advertise, list(specs))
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
        return ws_url(self.config.host, self.port)

    @property
    def viewer_dropped(self) -> int:
        """Frames dropped for viewers (their own backlogs full), all viewers together."""
        return sum(v.dropped for v in self.viewer_stats)

    def wait_for_viewer(self) -> bool:
        """Block until a viewer subscribed or ``wait_for_viewer_s`` ran out; True if one did."""
        return self.subscribed.wait(self.config.wait_for_viewer_s)

    def wanted(self, topic: str) -> bool:
        """False for an advertised topic nobody watches (its messages are not even queued); a latched
        topic is always wanted (a viewer may subscribe later)."""
        return (topic not in self._advertised or topic in self.latched
                or self._listener.viewers.get(topic, 0) > 0)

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

    def _call(self, fn, *args) -> None:
        try:
            self._server.loop.call_soon_threadsafe(fn, *args)
        except RuntimeError:  # the server's loop is gone (stopped): the frames are lost to the view only
            pass

    def _pump(self) -> None:
        done = False
        while not done:
            batch = []
            item = self._queue.get()
            while True:
                if item is None:
                    done = True
                    break
                spec, data, log_ns = item
                if spec is None:
                    try:
                        spec, data = data()
                    except Exception:  # a message the live view cannot encode is lost to it, not to the session
                        self.dropped += 1
                        spec = None
                if spec is not None:
                    batch.append((spec, data, log_ns))
                    self._advertised.add(spec.topic)     # advertised with this batch: queued only if watched
                if len(batch) >= 256:
                    break
                try:
                    item = self._queue.get_nowait()
                except queue.Empty:
                    break
            if batch:
                self._call(self._server.publish, batch)
                self.sent += len(batch)

    def close(self) -> None:
        """Hand over what is queued, then stop the server; bounded by the config's stop_timeout_s."""
        deadline = time.monotonic() + self.config.stop_timeout_s
        try:
            self._queue.put_nowait(None)
        except queue.Full:   # the pump is behind: what is still queued is lost to the view
            with self._queue.mutex:
                self._queue.queue.clear()
            self._queue.put_nowait(None)
        self._thread.join(timeout=max(0.1, (deadline - time.monotonic()) / 2))
        self._server.stop(max(0.5, deadline - time.monotonic()))

__all__ = ["DEFAULT_PORT", "SUBPROTOCOLS", "LiveConfig", "LiveError", "LiveServer", "ViewerStats", "ws_url"]
