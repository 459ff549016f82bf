"""Holding a labgrid place for the length of a session or a flash: acquire it (or use it when this user already
holds it), take its serial port, watch that its exporter stays, and release what was acquired on every way out.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from dataclasses import dataclass, field
from typing import Callable, Iterator

from ..errors import HilError
from .client import FarmClient, FarmError, SerialPort

from .pool import POOL_PREFIX as PREFIX, is_pool as is_farm_target

WATCH_PERIOD_S = 0.5


def place_name(target: str) -> str:
    """The PLACE of 'labgrid:PLACE'; FarmError when it is empty."""
    name = target[len(PREFIX):].strip()
    if not name or "*" in name or "," in name:
        raise FarmError(f"{target!r} names no single place",
                        "write labgrid:PLACE (see 'labgrid-client places'; hil farm up prints its places)")
    return name


class PlaceLost(HilError):
    """The place's exporter or the coordinator went away mid-session (exit 1: the recording is complete)."""

    exit_code = 1


@dataclass
class PlaceHold:
    """A place held for one job: its serial port, and why it was lost mid-way (None while it is fine)."""

    name: str
    client: FarmClient
    port: SerialPort
    acquired: bool                         # False: this user already held it, so it is left held
    lost: str | None = None
    _stop: threading.Event = field(default_factory=threading.Event)
    _thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        return self.port.url

    def watch(self, on_lost: Callable[[str], None]) -> None:
        """Check the place's port every WATCH_PERIOD_S; when it vanishes call ``on_lost(reason)`` once."""

        def run():
            while not self._stop.wait(WATCH_PERIOD_S):
                try:
                    why = self.client.port_alive(self.name)
                except Exception as exc:  # noqa: BLE001 - a watch that cannot look says so instead of dying
                    why = str(exc) or type(exc).__name__
                if why:
                    self.lost = why
                    on_lost(why)
                    return

        self._thread = threading.Thread(target=run, name=f"labgrid-watch-{self.name}", daemon=True)
        self._thread.start()

    def stop_watching(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(WATCH_PERIOD_S * 4)


@contextlib.contextmanager
def hold_place(name: str, coordinator: str | None = None, client: FarmClient | None = None) -> Iterator[PlaceHold]:
    """The place acquired (or reused) with its NetworkSerialPort; released on the way out if acquired here,
    whatever the way out (an error, Ctrl-C, SIGTERM turned into an exception). ``client``: a connection to share
    (labgrid's gRPC client wants one event loop a process: threads holding places share it); else one of its own."""
    own = client is None
    client = client if client is not None else FarmClient(coordinator)
    try:
        with _sigterm_as_interrupt():
            acquired = client.acquire(name)
            hold = None
            try:
                hold = PlaceHold(name, client, client.serial_port(name), acquired)
                yield hold
            finally:
                if hold is not None:
                    hold.stop_watching()
                if acquired and client.connected:
                    with contextlib.suppress(FarmError, Exception):
                        client.release(name)
    finally:
        if own:
            client.close()


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """In the main thread, SIGTERM raises KeyboardInterrupt while a place is held, so the way out releases it
    (Python's default for SIGTERM ends the process where it stands, with the place still acquired)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt("SIGTERM")

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def shut_link(session) -> Callable[[str], None]:
    """An ``on_lost`` that ends the session's serial link at once (its next read fails: the session ends
    with the recording complete) instead of waiting for the board's silence to time out."""
    import socket

    def cut(_why: str) -> None:
        link = getattr(session, "raw_link", None)
        sock = getattr(getattr(link, "_port", None), "_socket", None)
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.shutdown(socket.SHUT_RDWR)

    return cut


@contextlib.contextmanager
def session_on_place(cfg, coordinator: str | None = None, say=None) -> Iterator[PlaceHold | None]:
    """For a 'labgrid:PLACE' target: hold the place and point ``cfg.target`` at its serial port (the recording's
    metadata then names the port that ran); any other target passes through (yields None)."""
    if not is_farm_target(cfg.target):
        yield None
        return
    name = place_name(cfg.target)
    with hold_place(name, coordinator) as hold:
        cfg.target = hold.url
        if say is not None:
            say(f"labgrid place {name} {'acquired' if hold.acquired else 'already held by you'} "
                f"on {hold.client.address}: {hold.url}")
        try:
            yield hold
        except HilError as exc:
            if not hold.lost:
                raise
            lost = PlaceLost(f"{hold.lost} mid-session ({exc})",
                             "restart the exporter (or hil farm up) and run again")
            for note in getattr(exc, "__notes__", ()):
                lost.add_note(note)
            raise lost from exc
