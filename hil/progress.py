"""A progress line on stderr for long runs (a bar on a terminal, sparse lines otherwise)."""

from __future__ import annotations

import sys
import time


class Progress:
    """Call with (done, total, extra); ``close()`` ends the line."""

    def __init__(self, label: str, stream=None, enabled: bool = True):
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._last_decile = -1
        self._t0 = time.monotonic()

    def __call__(self, done: float, total: float | None, extra: dict | None = None) -> None:
        if not self.enabled:
            return
        frac = min(1.0, done / total) if total else 0.0
        info = "  ".join(f"{k} {v:.1f}" if isinstance(v, float) else f"{k} {v}" for k, v in (extra or {}).items())
        if self.tty:
            bar = "#" * int(frac * 30)
            self.stream.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%  {done:7.1f}/{total or 0:.1f} s  {info}")
            self.stream.flush()
        else:
            decile = int(frac * 10)
            if decile != self._last_decile:
                self._last_decile = decile
                self.stream.write(f"{self.label}: {100 * frac:3.0f}%  {done:.1f}/{total or 0:.1f} s  {info}\n")
                self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()
