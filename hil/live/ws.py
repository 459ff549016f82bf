"""The live view's WebSocket side: the Foxglove WebSocket protocol on the ``websockets`` library, on its
own thread and event loop.

Viewers, their subscriptions, one bounded backlog each (a full one drops that viewer's frames and counts
them; a viewer that lost a whole backlog without taking a frame is disconnected), the latched topics'
last frames, and a stop that is bounded whatever the viewers do.
"""

from __future__ import annotations

import asyncio
import collections
import json
import struct
import threading
import time
from dataclasses import dataclass, field

SUBPROTOCOLS = ("foxglove.websocket.v1", "foxglove.sdk.v1")
_MESSAGE_DATA = struct.Struct("<BIQ")      # opcode 1, subscription id, log time (ns)


class TopicViewers:
    """Counts the viewers of each topic, notes the first subscription."""

    def __init__(self, event: threading.Event):
        self.event = event
        self.viewers: dict[str, int] = {}
        self._lock = threading.Lock()

    def on_subscribe(self, topic: str) -> None:
        with self._lock:
            self.viewers[topic] = self.viewers.get(topic, 0) + 1
        self.event.set()

    def on_unsubscribe(self, topic: str) -> None:
        with self._lock:
            self.viewers[topic] = max(0, self.viewers.get(topic, 0) - 1)


@dataclass
class ViewerStats:
    """What one viewer got: frames sent, frames dropped for it, and why it left (if it did)."""

    peer: str
    sent: int = 0
    dropped: int = 0
    disconnected: str = ""          # '' still connected at the end, 'left', 'too slow (did not read)'


@dataclass
class _Channel:
    id: int
    spec: object


@dataclass
class _Viewer:
    ws: object
    stats: ViewerStats
    backlog: int
    subs: dict[int, int] = field(default_factory=dict)        # subscription id -> channel id
    by_channel: dict[int, list[int]] = field(default_factory=dict)
    outbox: collections.deque = field(default_factory=collections.deque)
    wake: asyncio.Event = field(default_factory=asyncio.Event)
    dropped_since_sent: int = 0


class WsServer:
    """The asyncio side: the listening socket, the viewers, fan-out of frames; runs on its own thread."""

    def __init__(self, owner):
        self.owner = owner
        self.cfg = owner.config
        self.loop = asyncio.new_event_loop()
        self.viewers: list[_Viewer] = []
        self.channels: dict[str, _Channel] = {}
        self.last: dict[str, tuple[bytes, int]] = {}   # latched topics' last frames
        self.server = None
        self.port = 0
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self.thread = threading.Thread(target=self._main, name="hil-live-ws", daemon=True)

    # -- the thread ------------------------------------------------------------------------
    def start(self) -> None:
        self.thread.start()
        self._ready.wait()
        if self._error is not None:
            raise self._error

    def _main(self) -> None:
        asyncio.set_event_loop(self.loop)
        try:
            self.loop.run_until_complete(self._listen())
        except BaseException as exc:  # a bind failure is told to start()
            self._error = exc
            self._ready.set()
            return
        self._ready.set()
        try:
            self.loop.run_forever()
        finally:
            self.loop.close()

    async def _listen(self) -> None:
        from websockets.asyncio.server import serve

        self.server = await serve(self._handle, self.cfg.host, self.cfg.port, subprotocols=list(SUBPROTOCOLS),
                                  select_subprotocol=_select_subprotocol, open_timeout=self.cfg.handshake_timeout_s,
                                  close_timeout=1.0, ping_interval=None, max_size=1 << 20,
                                  compression=None, server_header="mecanum-hil")
        self.port = self.server.sockets[0].getsockname()[1]

    # -- a viewer --------------------------------------------------------------------------
    async def _handle(self, ws) -> None:
        import socket

        sock = ws.transport.get_extra_info("socket")
        if sock is not None and self.cfg.send_buffer:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, self.cfg.send_buffer)
        peer = ws.remote_address
        v = _Viewer(ws, ViewerStats(f"{peer[0]}:{peer[1]}" if peer else "?"), self.cfg.backlog)
        # serverInfo and the channels so far first, then everything after them, in order (no await between)
        v.outbox.append(json.dumps({"op": "serverInfo", "name": "mecanum-hil", "capabilities": [],
                                    "supportedEncodings": [], "metadata": {}, "sessionId": self.owner.session_id}))
        if self.channels:
            v.outbox.append(json.dumps({"op": "advertise", "channels": [_advert(c) for c in self.channels.values()]}))
        self.viewers.append(v)
        self.owner.viewer_stats.append(v.stats)
        sender = asyncio.ensure_future(self._send_loop(v))
        try:
            async for text in ws:
                if isinstance(text, str):
                    self._on_client_message(v, text)
        except Exception:  # a viewer's broken connection ends that viewer only
            pass
        finally:
            sender.cancel()
            self._forget(v, "left")

    def _on_client_message(self, v: _Viewer, text: str) -> None:
        try:
            msg = json.loads(text)
        except ValueError:
            return
        op = msg.get("op") if isinstance(msg, dict) else None
        if op == "subscribe":
            by_id = {c.id: (t, c) for t, c in self.channels.items()}
            for sub in msg.get("subscriptions") or []:
                try:
                    sid, cid = int(sub["id"]), int(sub["channelId"])
                except (KeyError, TypeError, ValueError):
                    continue
                if cid not in by_id or sid in v.subs:
                    continue
                topic = by_id[cid][0]
                v.subs[sid] = cid
                v.by_channel.setdefault(cid, []).append(sid)
                self.owner._listener.on_subscribe(topic)
                if topic in self.last:                     # a late viewer gets the static scene at once
                    data, log_ns = self.last[topic]
                    self._enqueue(v, _MESSAGE_DATA.pack(1, sid, log_ns) + data)
        elif op == "unsubscribe":
            for sid in msg.get("subscriptionIds") or []:
                cid = v.subs.pop(sid, None) if isinstance(sid, int) else None
                if cid is None:
                    continue
                v.by_channel[cid].remove(sid)
                self.owner._listener.on_unsubscribe(self._topic_of(cid))

    def _topic_of(self, cid: int) -> str:
        return next(t for t, c in self.channels.items() if c.id == cid)

    def _forget(self, v: _Viewer, why: str) -> None:
        if v not in self.viewers:
            return
        self.viewers.remove(v)
        v.stats.disconnected = v.stats.disconnected or why
        for sid, cid in list(v.subs.items()):
            self.owner._listener.on_unsubscribe(self._topic_of(cid))
        v.subs.clear()
        v.by_channel.clear()
        v.outbox.clear()

    async def _send_loop(self, v: _Viewer) -> None:
        try:
            while True:
                while not v.outbox:
                    v.wake.clear()
                    await v.wake.wait()
                frame = v.outbox.popleft()
                await v.ws.send(frame)
                v.stats.sent += 1
                v.dropped_since_sent = 0
        except Exception:  # the connection closed under it: the handler forgets the viewer
            pass

    def _enqueue(self, v: _Viewer, frame) -> None:
        if len(v.outbox) >= v.backlog:
            v.stats.dropped += 1
            v.dropped_since_sent += 1
            if v.dropped_since_sent >= v.backlog:      # a whole backlog lost, not one frame taken: it does not read
                v.stats.disconnected = "too slow (did not read)"
                self._forget(v, v.stats.disconnected)
                v.ws.transport.abort()
            return
        v.outbox.append(frame)
        v.wake.set()

    # -- called on the loop by the pump thread ---------------------------------------------------
    def advertise(self, specs) -> None:
        new = []
        for spec in specs:
            if spec.topic not in self.channels:
                self.channels[spec.topic] = ch = _Channel(len(self.channels) + 1, spec)
                new.append(ch)
        if new:
            text = json.dumps({"op": "advertise", "channels": [_advert(c) for c in new]})
            for v in list(self.viewers):
                self._enqueue(v, text)

    def publish(self, batch) -> None:
        for spec, data, log_ns in batch:
            ch = self.channels.get(spec.topic)
            if ch is None:
                self.advertise([spec])
                ch = self.channels[spec.topic]
            if spec.topic in self.owner.latched:
                self.last[spec.topic] = (data, log_ns)
            for v in list(self.viewers):
                for sid in v.by_channel.get(ch.id, ()):
                    self._enqueue(v, _MESSAGE_DATA.pack(1, sid, log_ns) + data)

    # -- stopping --------------------------------------------------------------------------
    async def _stop(self, timeout_s: float) -> None:
        if self.server is None:
            return
        self.server.close()
        try:
            await asyncio.wait_for(self.server.wait_closed(), timeout=timeout_s)
        except (asyncio.TimeoutError, Exception):  # a connection that would not close in time: cut it
            for v in list(self.viewers):
                v.ws.transport.abort()
        tasks = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
        for t in tasks:
            t.cancel()
        await asyncio.wait(tasks, timeout=timeout_s) if tasks else None

    def stop(self, timeout_s: float = 3.0) -> bool:
        """Stop the server within ``timeout_s``; True if its thread ended."""
        if not self.thread.is_alive():
            return True
        deadline = time.monotonic() + timeout_s
        try:
            fut = asyncio.run_coroutine_threadsafe(self._stop(timeout_s / 3), self.loop)
            try:
                fut.result(timeout=max(0.1, deadline - time.monotonic()))
            except Exception:  # timed out or failed: the loop is stopped anyway below
                pass
            for v in list(self.viewers):
                self.loop.call_soon_threadsafe(v.ws.transport.abort)
            self.loop.call_soon_threadsafe(self.loop.stop)
        except RuntimeError:  # the loop already closed
            pass
        self.thread.join(timeout=max(0.1, deadline - time.monotonic()))
        return not self.thread.is_alive()


def _select_subprotocol(connection, offered):
    """foxglove.websocket.v1 or foxglove.sdk.v1, whichever the viewer offers (the published one first)."""
    from websockets.exceptions import NegotiationError

    for name in SUBPROTOCOLS:
        if name in offered:
            return name
    raise NegotiationError(f"offer one of the subprotocols {', '.join(SUBPROTOCOLS)} (Foxglove WebSocket protocol)")


def _advert(ch: _Channel) -> dict:
    spec = ch.spec
    return {"id": ch.id, "topic": spec.topic, "encoding": spec.message_encoding, "schemaName": spec.schema_name,
            "schema": spec.schema_bytes().decode(), "schemaEncoding": spec.schema_encoding}
