"""A transparent wrapper that reports both directions of a link (like pyserial's spy://)."""

from __future__ import annotations

import time
from typing import Callable

from hil.link.base import Link, LinkWrapper, RxChunk

OnTx = Callable[[bytes, int, int], None]
OnRx = Callable[[RxChunk], None]
OnCounters = Callable[[int, int, int], None]


def bridge_counters(link) -> tuple[int, int] | None:
    """(cycle, slept cycles) of a simavr link now (the bridge's own counts), None for any other link."""
    cycle, sleep = getattr(link, "cycle", None), getattr(link, "sleep_cycles", None)
    return None if cycle is None or sleep is None else (int(cycle), int(sleep))


class TapLink(LinkWrapper):
    """Passes everything to ``inner``, calling ``on_tx(data, host_ns, link_ns)`` for each write
    and ``on_rx(chunk)`` for each chunk read; the caller sees the inner link unchanged. On a simavr
    link, ``on_counters(link_ns, cycle, sleep_cycles)`` gets the bridge's counters at each write."""

    def __init__(self, inner: Link, on_tx: OnTx | None = None, on_rx: OnRx | None = None,
                 on_counters: OnCounters | None = None):
        super().__init__(inner)
        self.on_tx = on_tx
        self.on_rx = on_rx
        self.on_counters = on_counters

    def write(self, data: bytes) -> None:
        data = bytes(data)
        link_ns = self.inner.now_ns()
        if self.on_counters is not None and data:
            counters = bridge_counters(self.inner)
            if counters is not None:
                self.on_counters(link_ns, *counters)
        self.inner.write(data)
        if self.on_tx is not None and data:
            self.on_tx(data, time.monotonic_ns(), link_ns)

    def poll(self, timeout_s: float) -> list[RxChunk]:
        return self._seen(self.inner.poll(timeout_s))

    def advance_to(self, t_ns: int) -> list[RxChunk]:
        return self._seen(self.inner.advance_to(t_ns))

    def _seen(self, chunks: list[RxChunk]) -> list[RxChunk]:
        if self.on_rx is not None:
            for chunk in chunks:
                self.on_rx(chunk)
        return chunks
