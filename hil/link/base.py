"""What every transport to the firmware offers: bytes out, time-stamped bytes in, a clock.

Backends (simavr, host process, serial port) subclass ``Link``; ``TapLink`` wraps any
of them to observe both directions.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from hil.link.errors import LinkClosed


@dataclass(frozen=True)
class RxChunk:
    """Bytes the firmware sent, with when they arrived.

    ``host_ns``: host monotonic clock when the rig got them; ``link_ns``: the link's
    own clock at the first byte; ``cycles``: AVR cycle of each byte (simavr only).
    """

    data: bytes
    host_ns: int
    link_ns: int
    cycles: list[int] | None = None


class Link:
    """Base transport: subclasses implement ``_write``, ``poll`` and ``close``.

    ``kind`` is "sim", "host" or "serial"; ``lockstep`` is True when the link's clock
    only moves on ``advance_to`` (emulation), False when it is wall-clock time.
    """

    kind = "base"
    lockstep = False

    def __init__(self) -> None:
        self._closed = False

    # -- sending -----------------------------------------------------------
    def write(self, data: bytes) -> None:
        """Send bytes to the firmware."""
        self._check_open()
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise TypeError(f"Link.write needs bytes, got {type(data).__name__}")
        if data:
            self._write(bytes(data))

    def _write(self, data: bytes) -> None:
        raise NotImplementedError

    # -- receiving ---------------------------------------------------------
    def poll(self, timeout_s: float) -> list[RxChunk]:
        """Bytes received since the last call; waits up to timeout_s (link time) for at least one."""
        raise NotImplementedError

    def advance_to(self, t_ns: int) -> list[RxChunk]:
        """Lockstep links: run the link's clock to t_ns and return what arrived meanwhile."""
        raise NotImplementedError(
            f"{type(self).__name__} is not lockstep: use poll(timeout_s) instead of advance_to"
        )

    # -- clock and control -------------------------------------------------
    def now_ns(self) -> int:
        """The link's clock in ns: emulated time under simavr, host monotonic time otherwise."""
        return time.monotonic_ns()

    def reset(self) -> None:
        """Reset the MCU (or restart the process) if the transport can."""
        raise NotImplementedError(f"{type(self).__name__} cannot reset the firmware")

    def close(self) -> None:
        """Release the transport; further use raises LinkClosed."""
        self._closed = True

    @property
    def closed(self) -> bool:
        return self._closed

    def _check_open(self) -> None:
        if self._closed:
            raise LinkClosed(f"{type(self).__name__} is closed", "open a new link")

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class LinkWrapper(Link):
    """A link around another: everything not overridden passes straight to ``inner``.

    Taps and fault injectors build on it, so a wrapper stays transparent to the caller
    (kind, lockstep, clock, reset, close and backend extras such as ``peek``).
    """

    def __init__(self, inner: Link):
        super().__init__()
        self.inner = inner

    @property
    def kind(self) -> str:  # type: ignore[override]
        return self.inner.kind

    @property
    def lockstep(self) -> bool:  # type: ignore[override]
        return self.inner.lockstep

    def write(self, data: bytes) -> None:
        self.inner.write(data)

    def poll(self, timeout_s: float) -> list[RxChunk]:
        return self.inner.poll(timeout_s)

    def advance_to(self, t_ns: int) -> list[RxChunk]:
        return self.inner.advance_to(t_ns)

    def now_ns(self) -> int:
        return self.inner.now_ns()

    def reset(self) -> None:
        self.inner.reset()

    def close(self) -> None:
        self.inner.close()
        super().close()

    @property
    def closed(self) -> bool:
        return self.inner.closed

    def __getattr__(self, name):
        # only reached for attributes the wrapper lacks: peek, poke, cycle, state, process ...
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)
