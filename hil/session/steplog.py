"""The control steps of a session in bounded memory: running figures over every step, the last steps as records.

A session of a day is millions of steps; a record kept per step grew the rig by ~250 B a step. The log
keeps what the summary and the verdict need over every step (counts, step-cycle and latency histograms,
the send interval's running mean and variance) and only the last ``window`` steps as StepRecords (for
tests and plots of the end of a session). Percentiles are exact for step cycles (whole numbers) and to the
0.5 % for latency (three significant digits: the histogram stays a few thousand bins).
"""
from __future__ import annotations

import math
from collections import Counter, deque
from typing import Iterator

from ..timing import counter_percentile
from .verdict import STATUS_BITS

WINDOW = 2_000           # StepRecords kept: 20 s at 100 Hz


class StepLog:
    """Append-only log of StepRecords: ``len`` counts every step, iteration gives the last ``window``."""

    def __init__(self, window: int = WINDOW):
        self._recent: deque = deque(maxlen=window)
        self.n = 0
        self.answered = 0
        self.misses = 0
        self.status = dict.fromkeys(STATUS_BITS, 0)
        self.cycles: Counter = Counter()          # step_cycles -> steps
        self.latency_us: Counter = Counter()      # reply - send, microseconds to 3 digits -> steps
        self._last_sent: int | None = None
        self._iv_n, self._iv_mean, self._iv_m2 = 0, 0.0, 0.0    # Welford over send intervals (ms)

    def append(self, rec) -> None:
        self._recent.append(rec)
        self.n += 1
        self.answered += bool(rec.answered)
        self.misses += bool(rec.deadline_miss)
        if rec.status:
            for name, bit in STATUS_BITS.items():
                if rec.status & bit:
                    self.status[name] += 1
        if rec.step_cycles is not None:
            self.cycles[rec.step_cycles] += 1
        if rec.sent_ns is not None:
            if rec.reply_ns is not None:
                self.latency_us[float(f"{(rec.reply_ns - rec.sent_ns) / 1e3:.3g}")] += 1
            if self._last_sent is not None:
                iv = (rec.sent_ns - self._last_sent) / 1e6
                self._iv_n += 1
                d = iv - self._iv_mean
                self._iv_mean += d / self._iv_n
                self._iv_m2 += d * (iv - self._iv_mean)
            self._last_sent = rec.sent_ns

    def __len__(self) -> int:
        return self.n

    def __iter__(self) -> Iterator:
        return iter(self._recent)

    def __getitem__(self, i):
        return list(self._recent)[i]

    def figures(self) -> dict:
        """The step part of hil.timing.timing_figures, over every step of the session."""
        cyc, lat = self.cycles, self.latency_us
        out = {"steps": self.n, "step_cycles_min": min(cyc) if cyc else None,
               "step_cycles_median": counter_percentile(cyc, 50) if cyc else None,
               "step_cycles_p99": counter_percentile(cyc, 99) if cyc else None,
               "step_cycles_max": max(cyc) if cyc else None,
               "deadline_misses": self.misses,
               "latency_ms_median": counter_percentile(lat, 50) / 1e3 if lat else None,
               "latency_ms_p99": counter_percentile(lat, 99) / 1e3 if lat else None,
               "latency_ms_max": max(lat) / 1e3 if lat else None,
               "period_jitter_ms": math.sqrt(self._iv_m2 / self._iv_n) if self._iv_n else 0.0}
        return out


FW_COUNTERS = ("frames_ok", "crc_errors", "rejected", "seq_gaps", "overruns", "link_losses")


class TelemetryLog:
    """The HIL_TELEMETRY a session received, in bounded memory: the firmware's wrapping counters unwrapped
    as they come, the loop-cycle histogram, the stack's high water, the count and the last ``window``
    messages; ``listener(msg)`` (the session's estimate figures) sees every message as it arrives."""

    def __init__(self, window: int = 256):
        self._recent: deque = deque(maxlen=window)
        self.n = 0
        self.totals = dict.fromkeys(FW_COUNTERS, 0)
        self._last = dict.fromkeys(FW_COUNTERS, 0)
        self.loop_cycles: Counter = Counter()
        self.stack_high_water = 0
        self.listener = None

    def append(self, msg) -> None:
        self._recent.append(msg)
        self.n += 1
        for name in FW_COUNTERS:
            v = getattr(msg, name, 0) or 0
            self.totals[name] += (v - self._last[name]) % 65536
            self._last[name] = v
        loops = getattr(msg, "loop_cycles", 0)
        if loops:
            self.loop_cycles[loops] += 1
        self.stack_high_water = max(self.stack_high_water, getattr(msg, "stack_high_water", 0) or 0)
        if self.listener is not None:
            self.listener(msg)

    def __len__(self) -> int:
        return self.n

    def __bool__(self) -> bool:
        return self.n > 0

    def __iter__(self) -> Iterator:
        return iter(self._recent)

    def __getitem__(self, i):
        return self._recent[i]
