"""``hil export``: a recording's link bytes for MAVLink users' tools.

- ``--tlog``: a MAVProxy telemetry log (what MAVProxy, MAVExplorer and mavlogdump read): each MAVLink
  packet of both directions, in link-time order, as an 8-byte big-endian time stamp (microseconds since
  the Unix epoch: the session's wall-clock start plus the packet's link time) and the packet's bytes as
  they crossed the wire. Bytes that are not a whole packet (line noise, a cut frame) are left out, counted.
- ``--raw-tx`` / ``--raw-rx``: the byte stream of one direction, every byte, in order (what a serial
  sniffer would save), from /link/tx and /link/rx.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

from .errors import RecordingError

DIRECTION_TOPICS = {"tx": "/link/tx", "rx": "/link/rx"}
_STAMP = struct.Struct(">Q")


@dataclass
class ExportCounts:
    """What an export wrote: packets per direction, raw bytes per direction, bytes that were no packet."""

    packets: dict = field(default_factory=lambda: {"tx": 0, "rx": 0})
    raw_bytes: dict = field(default_factory=lambda: {"tx": 0, "rx": 0})
    not_packets: dict = field(default_factory=lambda: {"tx": 0, "rx": 0})
    start_unix_us: int = 0


def start_unix_ns(recording) -> int:
    """The session's wall-clock start (hil.session started_unix_ns); 0 for a recording older than that."""
    meta = recording.metadata.get("hil.session") or recording.metadata.get("hil.replay") or {}
    try:
        return int(meta.get("started_unix_ns", 0))
    except ValueError:
        return 0


def raw_records(recording, direction: str):
    """(link_ns, bytes) of one direction's raw records, in recorded order."""
    topic = DIRECTION_TOPICS[direction]
    if topic not in recording.channels:
        raise RecordingError(f"{recording.path} has no {topic} channel (the link's raw bytes)",
                             "export a recording made by 'hil run --record' or 'hil replay --out'")
    for _, _, _, raw in recording.iter_messages([topic]):
        yield raw.link_ns, raw.data


def packets(recording, direction: str, counts: ExportCounts):
    """(link_ns, packet bytes) of each whole MAVLink packet one direction carried; the bytes that were
    no packet are counted in ``counts.not_packets`` once the generator is done."""
    from ..protocol import FrameDecoder

    dec = FrameDecoder()
    in_packets = 0
    for link_ns, data in raw_records(recording, direction):
        counts.raw_bytes[direction] += len(data)
        for msg in dec.feed(data):
            buf = bytes(msg.get_msgbuf())
            counts.packets[direction] += 1
            in_packets += len(buf)
            yield link_ns, buf
    counts.not_packets[direction] = counts.raw_bytes[direction] - in_packets


def tlog_bytes(recording) -> tuple[bytes, ExportCounts]:
    """The recording as a MAVProxy .tlog: both directions merged in link-time order (stable: tx before rx
    at the same instant, each direction in its own order)."""
    counts = ExportCounts()
    start_ns = start_unix_ns(recording)
    counts.start_unix_us = start_ns // 1000
    items = []
    for side, direction in enumerate(("tx", "rx")):
        items += [(max(0, link_ns), side, k, buf) for k, (link_ns, buf) in enumerate(packets(recording, direction,
                                                                                              counts))]
    items.sort(key=lambda item: item[:3])
    out = bytearray()
    for link_ns, _, _, buf in items:
        out += _STAMP.pack((start_ns + link_ns) // 1000)
        out += buf
    return bytes(out), counts


def raw_stream(recording, direction: str) -> bytes:
    """Every byte one direction carried, in order."""
    return b"".join(data for _, data in raw_records(recording, direction))
