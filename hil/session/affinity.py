"""The rig and its bridge on one core: they take turns (lockstep), so a hand-off on one core skips the wake-up
of another core (os.sched_setaffinity; Linux only, a no-op elsewhere or when the process has one core)."""

from __future__ import annotations

import os
from pathlib import Path


def current_cpu() -> int | None:
    """The core the calling thread runs on now (/proc/thread-self/stat, field 39), or None."""
    try:
        fields = Path("/proc/thread-self/stat").read_text().rsplit(")", 1)[1].split()
        return int(fields[36])
    except (OSError, IndexError, ValueError):
        return None


def pin_calling_thread() -> set[int] | None:
    """Pin the calling thread, and every process it starts from now on, to the core it is on; returns the
    cores it was allowed before (for ``unpin``), None when nothing was done."""
    try:
        before = os.sched_getaffinity(0)
    except (AttributeError, OSError):
        return None
    if len(before) <= 1:
        return None
    cpu = current_cpu()
    if cpu not in before:
        cpu = min(before)
    try:
        os.sched_setaffinity(0, {cpu})
    except OSError:
        return None
    return before


def unpin(before: set[int] | None) -> None:
    """Undo ``pin_calling_thread``."""
    if before:
        try:
            os.sched_setaffinity(0, before)
        except OSError:
            pass
