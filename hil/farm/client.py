"""A labgrid coordinator seen from the rig: places, who holds them, acquire and release, a place's serial port.

labgrid's own ClientSession (the gRPC client labgrid-client uses) runs on an event loop in a thread of its
own, so the coordinator's updates keep arriving while a session runs; every call waits a bounded time and a
failure is a FarmError (one line, exit 2) saying what to do.
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import os
import threading
from dataclasses import dataclass

from ..errors import HilError

DEFAULT_COORDINATOR = "127.0.0.1:20408"      # labgrid's default (labgrid-client, labgrid-exporter)
CONNECT_TIMEOUT_S = 10.0
CALL_TIMEOUT_S = 20.0
GIVE_BACK_WAIT_S = 5.0                       # an interrupted acquire's answer, before its place is given back
PORT_TIMEOUT_S = 10.0                        # an acquired place's exporter starts ser2net within its 0.25 s poll


class FarmError(HilError):
    """The farm could not be used: no coordinator, an unknown or busy place, no serial port (exit 2)."""


def coordinator_address(given: str | None = None) -> str:
    """The coordinator's HOST:PORT: the option, else labgrid's LG_COORDINATOR, else labgrid's default."""
    address = (given or os.environ.get("LG_COORDINATOR") or DEFAULT_COORDINATOR).strip()
    if address.startswith("[") and "]:" in address or (address.count(":") == 1 and not address.startswith("[")):
        return address
    return f"{address}:20408"


def _labgrid():
    try:
        from labgrid.remote import client
        from labgrid.remote.generated import labgrid_coordinator_pb2 as pb2
    except ImportError as exc:
        raise FarmError(f"labgrid is not installed ({exc})",
                        "install the farm extra: pip install -e '.[farm]' (make setup does)") from None
    return client, pb2


def _quiet_root_logger() -> None:
    """labgrid's client logs 'coordinator is unavailable' on the root logger: with no handler there Python
    prints it to stderr, a second line beside the rig's own one-line error."""
    root = logging.getLogger()
    if not root.handlers:
        root.addHandler(logging.NullHandler())


@dataclass(frozen=True)
class SerialPort:
    """A place's NetworkSerialPort as the exporter published it (ser2net's RFC 2217 server)."""

    host: str
    port: int
    speed: int
    path: str                                # the device on the exporter's machine

    @property
    def url(self) -> str:
        # ign_set_control: ser2net does not confirm modem-line changes on a line without them (a pty), and
        # pyserial would wait for that confirmation forever; labgrid's SerialDriver opens it the same way
        return f"rfc2217://{self.host}:{self.port}?ign_set_control"


class FarmClient:
    """One connection to a coordinator (``close()`` it); ``who`` is this user as labgrid names holders."""

    def __init__(self, address: str | None = None, timeout_s: float = CONNECT_TIMEOUT_S):
        client, self._pb2 = _labgrid()
        _quiet_root_logger()
        self.address = coordinator_address(address)
        self.loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self.loop.run_forever, name="labgrid-client", daemon=True)
        self._thread.start()
        args = argparse.Namespace(place=None, allow_unmatched=False, kick=False)

        async def start():
            session = client.ClientSession(self.address, self.loop, args=args)
            await session.start()
            return session

        try:
            self.session = self._call(start(), timeout_s, "connect to")
        except FarmError:
            self._stop_loop()
            raise
        except client.Error as exc:
            self._stop_loop()
            raise FarmError(f"the labgrid coordinator at {self.address} does not answer ({exc})",
                            "start it (hil farm up, or labgrid-coordinator) or fix --coordinator / LG_COORDINATOR") from None
        self.who = f"{self.session.gethostname()}/{self.session.getuser()}"

    # -- plumbing ------------------------------------------------------------
    def _call(self, coro, timeout_s: float = CALL_TIMEOUT_S, what: str = "talk to"):
        return self._wait(asyncio.run_coroutine_threadsafe(coro, self.loop), timeout_s, what)

    def _wait(self, future, timeout_s: float, what: str):
        try:
            return future.result(timeout_s)
        except TimeoutError:
            future.cancel()
            raise FarmError(f"the labgrid coordinator at {self.address} does not answer "
                            f"(could not {what} it within {timeout_s:g} s)",
                            "start it (hil farm up, or labgrid-coordinator) or fix --coordinator / LG_COORDINATOR") from None

    def _stop_loop(self) -> None:
        self.loop.call_soon_threadsafe(self.loop.stop)
        self._thread.join(5)

    def close(self) -> None:
        if not self.loop.is_running():
            return

        async def stop():
            await self.session.stop()
            await self.session.close()

        try:
            self._call(stop(), 5.0, "disconnect from")
        except (FarmError, Exception):  # noqa: BLE001 - closing must not hide what happened before
            pass
        self._stop_loop()

    def __enter__(self) -> "FarmClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def connected(self) -> bool:
        return not self.session.stopping.is_set()

    async def _sync(self) -> None:
        await self.session.sync_with_coordinator()

    def refresh(self) -> None:
        """Wait until the coordinator has sent everything up to now."""
        self._call(self._sync())

    # -- places --------------------------------------------------------------
    def places(self) -> dict:
        """name -> labgrid Place, as the coordinator has them now."""
        self.refresh()
        return dict(self.session.places)

    def place(self, name: str):
        places = self.places()
        if name not in places:
            known = ", ".join(sorted(places)) or "none"
            raise FarmError(f"no place {name!r} on the labgrid coordinator at {self.address} (places: {known})",
                            "pick one of those, or create it (labgrid-client -p NAME create; hil farm up does)")
        return places[name]

    def holder(self, name: str) -> str | None:
        """'host/user' holding the place, or None when it is free."""
        return self.place(name).acquired or None

    def acquire(self, name: str) -> bool:
        """Acquire the place; False when this user already holds it (then it is used as it is, and not
        released by us). FarmError when someone else holds it or the coordinator refuses."""
        import grpc

        place = self.place(name)
        if place.acquired:
            if place.acquired == self.who:
                return False
            raise FarmError(f"place {name} is held by {place.acquired}",
                            f"wait until they release it, pick a free place, or ask them to run "
                            f"'labgrid-client -p {name} release'")

        async def acquire():
            await self.session.stub.AcquirePlace(self._pb2.AcquirePlaceRequest(placename=name))
            await self.session.sync_with_coordinator()

        future = asyncio.run_coroutine_threadsafe(acquire(), self.loop)
        try:
            self._wait(future, CALL_TIMEOUT_S, "acquire a place from")
        except grpc.aio.AioRpcError as exc:
            raise FarmError(f"the coordinator refused to acquire place {name}: {exc.details()}",
                            "check 'labgrid-client -p NAME show' (a resource may be held through another place)") from None
        except FarmError:
            raise                                # no answer in time: the coordinator is not there to ask again
        except BaseException:
            self._give_back(name, future)
            raise
        return True

    def _give_back(self, name: str, future) -> None:
        """An acquire cut short (Ctrl-C, or SIGTERM turned into one) while its request was in flight: the
        coordinator grants it all the same, and nobody would release it; wait for its answer, then release the
        place if this user holds it now (not when the coordinator refused it: then the hold is someone else's,
        another of this user's programs perhaps)."""
        import grpc

        try:
            future.result(GIVE_BACK_WAIT_S)
        except grpc.aio.AioRpcError:
            return                               # refused: nothing was granted
        except BaseException:  # noqa: BLE001 - cancelled or no answer yet: whether it was granted is asked below
            pass
        try:
            if self.connected and self.place(name).acquired == self.who:
                self.release(name)
        except BaseException:  # noqa: BLE001 - the way out must not hide why it was taken
            pass

    def release(self, name: str) -> None:
        """Release the place (only this user's hold; errors are swallowed by the caller's cleanup)."""

        async def release():
            await self.session.stub.ReleasePlace(self._pb2.ReleasePlaceRequest(placename=name))
            await self.session.sync_with_coordinator()

        self._call(release(), what="release a place on")

    def serial_port(self, name: str, timeout_s: float = PORT_TIMEOUT_S) -> SerialPort:
        """The acquired place's NetworkSerialPort, once its exporter serves it (ser2net started)."""
        import time

        deadline = time.monotonic() + timeout_s
        while True:
            found = self._network_serial(name)
            if found is not None and found.port:
                return found
            if time.monotonic() > deadline:
                why = "has no NetworkSerialPort" if found is None else "is not served (its exporter started no ser2net)"
                raise FarmError(f"place {name} {why}",
                                "check the place's match and its exporter: 'labgrid-client -p NAME show'")
            time.sleep(0.1)

    def _network_serial(self, name: str) -> SerialPort | None:
        place = self.place(name)
        try:
            resources = self.session.get_target_resources(place)
            for (_, cls), entry in sorted(resources.items()):
                if entry.data.get("cls") == "NetworkSerialPort" and entry.data.get("avail"):
                    params = entry.data.get("params", {})
                    return SerialPort(host=str(params.get("host")), port=int(params.get("port") or 0),
                                      speed=int(params.get("speed") or 0),
                                      path=str(params.get("extra", {}).get("path", "")))
        except Exception:  # noqa: BLE001 - not acquired, or a resource deleted (its exporter gone): none
            return None
        return None

    def port_alive(self, name: str) -> str | None:
        """None while the place's serial port is still exported; else why not (for the mid-session watch)."""
        if not self.connected:
            return f"the labgrid coordinator at {self.address} went away"
        try:
            found = self._network_serial(name)
        except FarmError as exc:
            return str(exc)
        if found is None or not found.port:
            return f"the exporter of place {name} vanished (its NetworkSerialPort is gone)"
        return None
