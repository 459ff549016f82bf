"""FaultLink: a Link wrapper that damages, delays, drops and stalls the bytes of both directions.

It sits outside the recorder's tap, so the recording holds the bytes that really went
to the firmware (tx) and what the firmware really sent (rx). Delays on a lockstep link
are emulated time: held bytes are released inside ``advance_to``, which runs the inner
link in pieces; on real-time links they are held in wall time.
"""

from __future__ import annotations

import collections
from typing import Callable

from hil.link.base import Link, LinkWrapper, RxChunk

from .wire import HEADER_LEN, Framer, flip_bits, garbage_burst, truncate

Log = Callable[[int, str], None]
RX_FRAME_KINDS = ("rx-corrupt", "rx-corrupt-payload", "rx-drop", "rx-delay", "rx-jitter")


class FaultLink(LinkWrapper):
    """Applies a FaultPlan's link faults to ``inner``; everything else passes through unchanged.

    ``plan`` is the hil.faults.plan.FaultPlan that made it (plan imports this module, not the other way)."""

    def __init__(self, inner: Link, plan, log: Log | None = None):
        super().__init__(inner)
        self.plan = plan
        self.log = log or (lambda level, text: None)
        self._tx: collections.deque[tuple[int, bytes]] = collections.deque()   # (due link ns, bytes)
        self._rx: collections.deque[RxChunk] = collections.deque()             # due = chunk.link_ns
        self._last_tx_due = 0
        self._last_rx_due = 0
        self._framer = Framer() if plan.has(*RX_FRAME_KINDS) else None
        self._resets_done: set[int] = set()
        self._stall_seen: set[tuple[int, str]] = set()

    # -- tx: rig -> firmware -------------------------------------------------
    def write(self, data: bytes) -> None:
        """One call = one frame (the session writes whole frames): apply the tx faults, queue, release."""
        data = bytes(data)
        now = self.inner.now_ns()
        t = self.plan.session_t(now)
        self._events(now)
        if t is None or not data:
            self._tx_release(now)
            if not self._tx:
                self.inner.write(data)
            else:
                self._tx.append((now, data))
            return
        pieces = self._tx_faults(data, t)
        delay_ns = self.plan.tx_delay_ns(t)
        if pieces:
            due = max(self._last_tx_due, now + delay_ns)
            if delay_ns:
                self.plan.count("inj_delayed_frames")
            self._last_tx_due = due
            for piece in pieces:
                self._tx.append((due, piece))
        self._tx_release(now)

    def _tx_faults(self, data: bytes, t: float) -> list[bytes]:
        plan, seq = self.plan, (data[4] if len(data) > 4 else -1)
        if plan.stalled(t):
            plan.count("inj_stalled_tx_frames")
            return []
        if plan.chance("drop", t):
            plan.count("inj_dropped_frames")
            plan.event(2, f"fault: dropped tx frame seq {seq}")
            return []
        if plan.chance("truncate", t):
            data = truncate(data, plan.rng("truncate"))
            plan.count("inj_truncated_frames")
            plan.event(2, f"fault: truncated tx frame seq {seq} to {len(data)} B")
        for kind, first in (("corrupt", 0), ("corrupt-payload", HEADER_LEN)):
            rate = plan.rate(kind, t)
            if rate:
                data, flips = flip_bits(data, rate, plan.rng(kind), first)
                if flips.hit:
                    plan.count("inj_corrupted_frames")
                    plan.count("inj_corrupted_bytes", len(flips.offsets))
                    if flips.header:
                        plan.count("inj_corrupted_header_frames")
                    plan.event(2, f"fault: corrupted tx frame seq {seq} at bytes {list(flips.offsets)}")
        out = [data]
        if plan.chance("garbage", t):
            burst = garbage_burst(plan.rng("garbage"))
            plan.count("inj_garbage_bursts")
            plan.count("inj_garbage_bytes", len(burst))
            plan.event(2, f"fault: {len(burst)} B of garbage before tx frame seq {seq}")
            out.insert(0, burst)
        if plan.chance("dup", t):
            plan.count("inj_duplicated_frames")
            plan.event(2, f"fault: duplicated tx frame seq {seq}")
            out.append(data)
        return out

    def _tx_release(self, now: int) -> None:
        while self._tx and self._tx[0][0] <= now:
            due, piece = self._tx.popleft()
            t = self.plan.session_t(due)
            if t is not None and self.plan.stalled(t):
                self.plan.count("inj_stalled_tx_frames")
                continue
            self.inner.write(piece)

    # -- rx: firmware -> rig -------------------------------------------------
    def _rx_in(self, chunks: list[RxChunk]) -> None:
        plan = self.plan
        for ch in chunks:
            if plan.session_t(ch.link_ns) is None and not self._rx and (self._framer is None or not self._framer.pending):
                self._rx.append(ch)
                continue
            times = self._byte_times(ch)
            data = ch.data
            if plan.has("stall"):
                keep = [i for i, tb in enumerate(times) if not plan.stalled(plan.session_t(tb))]
                lost = len(data) - len(keep)
                if lost:
                    plan.count("inj_stalled_rx_bytes", lost)
                    data = bytes(data[i] for i in keep)
                    times = [times[i] for i in keep]
                if not data:
                    continue
            if self._framer is None:
                self._rx.append(RxChunk(data, ch.host_ns, times[0], ch.cycles if len(data) == len(ch.data) else None))
                continue
            for piece, ptimes, is_frame in self._framer.feed(data, times):
                self._rx_frame(piece, ptimes, is_frame, ch.host_ns)

    def _rx_frame(self, piece: bytes, times: list[int], is_frame: bool, host_ns: int) -> None:
        plan = self.plan
        t = plan.session_t(times[0])
        if t is not None and is_frame:
            msgid = int.from_bytes(piece[7:10], "little") if len(piece) >= HEADER_LEN else -1
            if plan.chance("rx-drop", t):
                plan.count("inj_rx_dropped_frames")
                plan.event(2, f"fault: dropped rx frame msgid {msgid}")
                return
            for kind, first in (("rx-corrupt", 0), ("rx-corrupt-payload", HEADER_LEN)):
                rate = plan.rate(kind, t)
                if rate:
                    piece, flips = flip_bits(piece, rate, plan.rng(kind), first)
                    if flips.hit:
                        plan.count("inj_rx_corrupted_frames")
                        plan.count("inj_rx_corrupted_bytes", len(flips.offsets))
                        if flips.header:
                            plan.count("inj_rx_corrupted_header_frames")
                        plan.event(2, f"fault: corrupted rx frame msgid {msgid} at bytes {list(flips.offsets)}")
        delay = plan.rx_delay_ns(t) if t is not None else 0
        if delay:
            plan.count("inj_rx_delayed_frames")
        due = max(self._last_rx_due, times[-1] + delay)
        self._last_rx_due = due
        self._rx.append(RxChunk(piece, host_ns, due if delay else times[0], None))

    def _byte_times(self, ch: RxChunk) -> list[int]:
        to_ns = getattr(self.inner, "cycles_to_ns", None)
        if ch.cycles is not None and to_ns is not None and len(ch.cycles) == len(ch.data):
            return [to_ns(c) for c in ch.cycles]
        return [ch.link_ns] * len(ch.data)

    def _rx_out(self, now: int) -> list[RxChunk]:
        out = []
        while self._rx and self._rx[0].link_ns <= now:
            out.append(self._rx.popleft())
        return out

    # -- events (resets, stall edges) ---------------------------------------
    def _next_event_ns(self, now: int) -> int | None:
        times = [self._tx[0][0]] if self._tx else []
        if self._rx:
            times.append(self._rx[0].link_ns)
        for i, ns in self.plan.reset_times_ns():
            if i not in self._resets_done:
                times.append(ns)
        later = [x for x in times if x > now]
        return min(later) if later else None

    def _events(self, now: int) -> None:
        plan = self.plan
        t = plan.session_t(now)
        if t is None:
            return
        for i, ns in plan.reset_times_ns():
            if i not in self._resets_done and now >= ns:
                self._resets_done.add(i)
                plan.count("inj_resets")
                plan.event(3, f"fault: resetting the MCU at t={t:.3f} s")
                self.inner.reset()
                self._tx.clear()
        for i, spec in plan.windows("stall"):
            for edge, at in (("begin", spec.start_s), ("end", spec.end_s)):
                if t >= at and (i, edge) not in self._stall_seen:
                    self._stall_seen.add((i, edge))
                    if edge == "begin":
                        plan.count("inj_stalls")
                    plan.event(3, f"fault: stall {edge}s (no bytes pass) at t={at:.3f} s")

    # -- receiving -----------------------------------------------------------
    def advance_to(self, t_ns: int) -> list[RxChunk]:
        """Run the inner link to t_ns in pieces, releasing held tx bytes and firing resets on time."""
        self._check_open()
        while True:
            now = self.inner.now_ns()
            self._events(now)
            self._tx_release(now)
            nxt = self._next_event_ns(now)
            if nxt is None or nxt >= t_ns:
                break
            self._rx_in(self.inner.advance_to(nxt))
            if self.inner.now_ns() <= now:      # the MCU stopped: let the inner link raise next time
                break
        self._rx_in(self.inner.advance_to(t_ns))
        now = self.inner.now_ns()
        self._events(now)
        self._tx_release(now)
        return self._rx_out(now)

    def poll(self, timeout_s: float) -> list[RxChunk]:
        """Real-time links: wait up to timeout_s, but no longer than the next held byte's due time."""
        self._check_open()
        now = self.inner.now_ns()
        self._events(now)
        self._tx_release(now)
        wait = max(0.0, float(timeout_s))
        nxt = self._next_event_ns(now)
        if nxt is not None:
            wait = min(wait, max(0.0, (nxt - now) / 1e9))
        self._rx_in(self.inner.poll(wait))
        now = self.inner.now_ns()
        self._events(now)
        self._tx_release(now)
        return self._rx_out(now)
