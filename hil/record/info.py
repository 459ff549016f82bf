"""Summary of a recording for people and scripts: channels, counts, duration, metadata, damage.

Durations are session time (the plant's clock, from /plant/truth or the sensor frames' time_us),
whatever clock the log times follow: emulated time under simavr, the host's monotonic clock
(wall time) for the host build and boards.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hil.record.errors import RecordingError
from hil.record.reader import Recording, open_recording

EMULATED_TARGETS = ("sim",)


def log_clock(rec: Recording) -> str:
    """Which clock the log times follow: 'emulated' (simavr) or 'wall' (host build, boards)."""
    meta = rec.metadata.get("hil.session") or rec.metadata.get("hil.replay") or {}
    target = meta.get("target", "")
    if not target:
        return "unknown"
    return "emulated" if target in EMULATED_TARGETS else "wall"


def session_span(rec: Recording) -> tuple[float | None, float | None]:
    """(start, end) of the session time the control steps cover, in s: from /plant/truth t (the
    plant's time after each step), else the sensor frames' time_us (before each step); None if
    neither is there."""
    for topic, key, scale, after in (("/plant/truth", "t", 1.0, True),
                                     ("/mavlink/tx/HIL_SENSOR_FRAME", "time_us", 1e-6, False)):
        if topic not in rec.channels or not rec.summary()[topic].count:
            continue
        first = last = None
        n = 0
        try:
            for _, _, _, payload in rec.iter_messages([topic]):
                value = payload.get(key) if isinstance(payload, dict) else None
                if isinstance(value, (int, float)) and not isinstance(value, bool):
                    first = value * scale if first is None else first
                    last, n = value * scale, n + 1
        except RecordingError:
            return None, None
        if first is None:
            continue
        step = (last - first) / (n - 1) if n > 1 else 0.0
        return (first - step, last) if after else (first, last + step)
    return None, None


def info(path: str | Path) -> dict[str, Any]:
    """Channels (topic, encoding, schema, count, first/last ns), totals, session and log-time
    durations, the clock of the log times, damage and metadata. Reads damaged files too."""
    rec = open_recording(path, strict=False)
    summary = rec.summary()
    channels = []
    for topic, ch in sorted(rec.channels.items()):
        s = summary[topic]
        channels.append({"topic": topic, "message_encoding": ch.message_encoding,
                         "schema": ch.schema_name, "count": s.count,
                         "first_ns": s.first_ns, "last_ns": s.last_ns})
    firsts = [c["first_ns"] for c in channels if c["first_ns"] is not None]
    lasts = [c["last_ns"] for c in channels if c["last_ns"] is not None]
    start = min(firsts) if firsts else None
    end = max(lasts) if lasts else None
    s_first, s_last = session_span(rec)
    return {
        "path": str(rec.path), "bytes": rec.size, "truncated": rec.truncated,
        "damage": rec.damage, "bytes_lost": rec.bytes_lost, "damaged": rec.damaged,
        "foreign": rec.foreign, "library": rec.library,
        "message_count": rec.message_count, "start_ns": start, "end_ns": end,
        "duration_s": (end - start) / 1e9 if start is not None else 0.0,
        "log_clock": log_clock(rec), "session_start_s": s_first, "session_end_s": s_last,
        "session_s": (s_last - s_first) if s_first is not None else None,
        "channels": channels, "metadata": rec.metadata, "started_utc": started_utc(rec.metadata),
    }


def started_utc(metadata: dict) -> str | None:
    """When the session (or replay) that wrote the recording started, UTC ISO 8601; None in older recordings."""
    return (metadata.get("hil.session") or metadata.get("hil.replay") or {}).get("started_utc") or None


def _t(ns: int | None) -> str:
    return "-" if ns is None else f"{ns / 1e9:.6f}"


_CLOCK_WORDS = {"emulated": "emulated time since power-on", "wall": "the host's monotonic clock (wall time)",
                "unknown": "the writer's clock"}


def format_info(d: dict[str, Any]) -> str:
    """The info() dict as a table for a terminal."""
    state = "DAMAGED" if d.get("damaged") else ("TRUNCATED" if d["truncated"] else "complete")
    lines = [f"file:      {d['path']} ({d['bytes']} bytes, {state})"]
    for where in d.get("damaged") or ():
        lines.append(f"damage:    {where}")
    if d.get("damaged"):
        lines.append("           readers refuse this file; `hil recover SRC DST` keeps every intact chunk")
    elif d["truncated"]:
        lines.append(f"lost:      {d['bytes_lost']} bytes at the end"
                     + (f" ({d['damage']})" if d.get("damage") else "")
                     + "; `hil recover SRC DST` rewrites it complete")
    for why in d.get("foreign") or ():
        lines.append(f"foreign:   {why} (readers refuse this file)")
    clock = d.get("log_clock", "unknown")
    started = d.get("started_utc")
    if started:
        lines.append(f"started:   {started.replace('T', ' ').rstrip('Z')} UTC (wall clock; log times below are "
                     "session time from 0)")
    if d.get("session_s") is not None:
        lines.append(f"session:   {d['session_s']:.3f} s of session time "
                     f"({d['session_start_s']:.3f} .. {d['session_end_s']:.3f} s)")
    lines.append(f"messages:  {d['message_count']} over {d['duration_s']:.3f} s of log time "
                 f"({_t(d['start_ns'])} .. {_t(d['end_ns'])} s, {_CLOCK_WORDS.get(clock, clock)})")
    unit = {"emulated": "emul s", "wall": "wall s"}.get(clock, "s")
    rows = [("topic", "encoding", "schema", "count", f"first {unit}", f"last {unit}")]
    rows += [(c["topic"], c["message_encoding"], c["schema"] or "-", str(c["count"]),
              _t(c["first_ns"]), _t(c["last_ns"])) for c in d["channels"]]
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines.append("")
    for n, row in enumerate(rows):
        cells = [cell.rjust(w) if i >= 3 else cell.ljust(w)
                 for i, (cell, w) in enumerate(zip(row, widths))]
        lines.append("  ".join(cells).rstrip())
        if n == 0:
            lines.append("  ".join("-" * w for w in widths))
    for name, data in d["metadata"].items():
        lines.append("")
        lines.append(f"metadata {name}:")
        key_w = max((len(k) for k in data), default=0)
        for key, value in data.items():
            shown = value if len(value) <= 100 else value[:97] + "..."
            lines.append(f"  {key.ljust(key_w)}  {shown}")
    return "\n".join(lines)
