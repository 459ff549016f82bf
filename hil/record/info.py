"""Summary of a recording for people and scripts: channels, counts, duration, metadata."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hil.record.reader import open_recording


def info(path: str | Path) -> dict[str, Any]:
    """Channels (topic, encoding, schema, count, first/last ns), totals, duration, metadata."""
    rec = open_recording(path)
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
    return {
        "path": str(rec.path), "bytes": rec.size, "truncated": rec.truncated,
        "damage": rec.damage, "bytes_lost": rec.bytes_lost, "library": rec.library,
        "message_count": rec.message_count, "start_ns": start, "end_ns": end,
        "duration_s": (end - start) / 1e9 if start is not None else 0.0,
        "channels": channels, "metadata": rec.metadata,
    }


def _t(ns: int | None) -> str:
    return "-" if ns is None else f"{ns / 1e9:.6f}"


def format_info(d: dict[str, Any]) -> str:
    """The info() dict as a table for a terminal."""
    state = "TRUNCATED" if d["truncated"] else "complete"
    lines = [f"file:      {d['path']} ({d['bytes']} bytes, {state})"]
    if d["truncated"]:
        lines.append(f"lost:      {d['bytes_lost']} bytes at the end"
                     + (f" ({d['damage']})" if d.get("damage") else "")
                     + "; `hil recover SRC DST` rewrites it complete")
    lines.append(f"messages:  {d['message_count']} over {d['duration_s']:.3f} s "
                 f"(log time {_t(d['start_ns'])} .. {_t(d['end_ns'])} s)")
    rows = [("topic", "encoding", "schema", "count", "first s", "last s")]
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
