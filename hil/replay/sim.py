"""``hil replay --target sim``: the recorded bytes into the AVR build under simavr, each at its recorded cycle.

Also watches for a firmware that resets or stops meanwhile (FirmwareCrashed, a regression).
"""

from __future__ import annotations

import time
from pathlib import Path

from ..protocol import FrameDecoder
from .core import (STATUS_LINK_LOSS, FirmwareCrashed, ReplayConfig, ReplayResult, TxRecord, _count_rx, _count_tx,
                     _Output, last_rx_ns)
from ..params import DEFAULT_BAUD


def _session_baud(rec, cfg: ReplayConfig) -> int:
    if cfg.baud:
        return int(cfg.baud)
    try:
        return int(rec.metadata.get("hil.session", {}).get("baud", str(DEFAULT_BAUD)))
    except ValueError:
        return DEFAULT_BAUD


# one instruction plus an interrupt entry is at most this many cycles: a run this far short of a
# target never passes it
_APPROACH_CYCLES = 16


def advance_exactly(link, cycle: int) -> list:
    """Run a SimavrLink to exactly ``cycle``, as any cycle a run of the session stopped at can be reached.

    The session writes at the cycle its last run stopped at. A run to target T stops at the first
    instruction boundary at or after T, but a sleeping CPU wakes for the target one cycle late (simavr
    adds 1 to every sleep), so running to a recorded write cycle C would stop at C + 1 and deliver
    the bytes a cycle late (the firmware then sees them at another point of its loop: a loop_cycles
    figure off by a whole wake). So: approach C in big runs, then one instruction at a time, and ask
    a sleeping CPU for C - 1. Where a run stops never changes the emulation itself, only when the
    queued bytes start to arrive."""
    chunks = []
    while link.cycle < cycle and not link.stopped:
        left = cycle - link.cycle
        if link.state == "sleeping":
            target = cycle - 1 if left > 1 else cycle
        elif left > _APPROACH_CYCLES:
            target = cycle - _APPROACH_CYCLES
        else:
            target = link.cycle + 1
        chunks.extend(link.advance_cycles(target - link.cycle))
    return chunks


def replay_sim(rec, records: list[TxRecord], all_records: list[TxRecord], cfg: ReplayConfig, elf: Path, out: _Output,
               result: ReplayResult) -> None:
    """Feed each record at its recorded cycle into ``elf`` under simavr, recording what comes back."""
    from ..link import SimavrLink
    from ..link.simavr import McuStopped

    from ..record.pins import read_pin_records
    from .pins import PinReplay

    link = SimavrLink(elf, baud=_session_baud(rec, cfg))
    pins = PinReplay(link, read_pin_records(rec), out.rec)    # a pins-mode recording: its pin traffic too
    tx_decoder = FrameDecoder()
    watch = _CrashWatch(elf)

    def take(chunks) -> None:
        for ch in chunks:
            result.rx_bytes += len(ch.data)
            msgs = out.rx(ch)
            _count_rx(msgs, result)
            watch.seen(msgs, ch.link_ns, link)

    try:
        try:
            for r in records:
                cycle = link.ns_to_cycles(r.link_ns)
                while pins.next_cycle() is not None and pins.next_cycle() <= cycle:   # pins first, as the rig sent them
                    take(advance_exactly(link, pins.next_cycle()))
                    pins.feed_due(link.cycle)
                take(advance_exactly(link, cycle))
                link_ns = link.now_ns()
                if out.rec is not None:     # the bridge's counters at the write: hil check's awake cycles
                    out.rec.json("/link/bridge", {"link_ns": link_ns, "cycle": link.cycle,
                                                  "sleep_cycles": link.sleep_cycles}, max(0, link_ns))
                link.write(r.data)
                out.tx(r.data, time.monotonic_ns(), link_ns, _count_tx(r.data, tx_decoder, result))
            end = (max(records[-1].link_ns, last_rx_ns(rec) or 0) if len(records) == len(all_records)
                   else records[-1].link_ns + 5_000_000) + cfg.tail_ns
            if _realtime_source(rec):       # its rx times are the host's: give the last frame a whole period
                end = max(end, records[-1].link_ns + _period_ns(rec) + cfg.tail_ns)
            take(link.advance_to(end))
            pins.collect()
            if link.stopped:                 # stopped in the tail: one more run says what simavr saw
                link.advance_cycles(1)
        except McuStopped as exc:
            watch.stopped(exc.problem)
    except FirmwareCrashed as exc:
        out.event(f"replay ended: {exc}", link.now_ns(), level=4)
        raise
    finally:
        link.close()


class _CrashWatch:
    """Spots a firmware reset (HEARTBEAT boot counter changed) or a stopped MCU during a sim replay."""

    FIX = "a regression of this build: look at the firmware ('hil replay --out FILE' keeps every byte up to here)"

    def __init__(self, elf: Path):
        self.elf = elf
        self.boot = None
        self.answered = 0
        self.last_frame_us = None

    def seen(self, msgs, link_ns: int, link) -> None:
        for m in msgs:
            kind = m.get_type()
            if kind == "HIL_ACTUATOR" and not m.status & STATUS_LINK_LOSS:
                self.answered += 1
                self.last_frame_us = int(m.time_us)
            elif kind == "HEARTBEAT":
                if self.boot is not None and m.custom_mode != self.boot:
                    report = f"boot counter {self.boot} -> {m.custom_mode}, MCU {link.state} at cycle {link.cycle}"
                    raise FirmwareCrashed(f"{self.elf} reset during the replay {self._where()} ({report})",
                                          self.FIX, self.answered, self._frame_s(), report)
                self.boot = m.custom_mode

    def stopped(self, simavr: str) -> None:
        raise FirmwareCrashed(f"{self.elf} stopped during the replay {self._where()} ({simavr})",
                              self.FIX, self.answered, self._frame_s(), simavr)

    def _frame_s(self):
        return None if self.last_frame_us is None else self.last_frame_us / 1e6

    def _where(self) -> str:
        if self.last_frame_us is None:
            return "before it answered any sensor frame"
        return f"after step {self.answered} (last answered frame at {self.last_frame_us / 1e6:.2f} s)"


def _realtime_source(rec) -> bool:
    """The source ran on a real-time clock (a board, the virtual Mega, RFC 2217, --realtime): its link times
    are the host's, so its last reply's time says nothing of when the emulated firmware answers."""
    session = rec.metadata.get("hil.session", {})
    if rec.metadata.get("hil.replay"):
        return False
    target = session.get("target") or ""
    return target not in ("sim", "host") or session.get("realtime") not in (None, "", "None", "False")


def _period_ns(rec) -> int:
    """The source session's control period in ns (100 Hz when its metadata does not say)."""
    try:
        rate = float(rec.metadata.get("hil.session", {}).get("rate_hz", 100.0))
    except (TypeError, ValueError):
        rate = 100.0
    return int(1e9 / rate) if rate > 0 else 10_000_000
