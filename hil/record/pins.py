"""The pin traffic of a pins-mode session in a recording: /pins/in (the rig's G/E/S requests to the
bridge, each with the bridge cycle it was sent at) and /pins/out (the bridge's O events)."""

from __future__ import annotations

import struct

from .channels import ChannelSpec

PINS_LAYOUT = ("little-endian: u64 bridge cycle, then the bytes (in: the G/E/S requests as sent; "
               "out: O's n x (u64 cycle, u8 kind, u8 id, u16 value))")
PINS_IN = ChannelSpec("/pins/in", "hil.pins.v1", "", None, "pin requests rig -> bridge (tools/simavr_bridge pins.c)",
                      {"layout": PINS_LAYOUT})
PINS_OUT = ChannelSpec("/pins/out", "hil.pins.v1", "", None, "pin events bridge -> rig, each with its cycle",
                       {"layout": PINS_LAYOUT})
RECORD = struct.Struct("<Q")


def read_pin_records(recording) -> list[tuple[int, bytes]]:
    """The /pins/in records of an open recording: (bridge cycle, request bytes), in file order."""
    if PINS_IN.topic not in recording.channels:
        return []
    out = []
    for _, _, _, msg in recording.iter_messages([PINS_IN.topic]):
        data = bytes(msg.data)
        out.append((RECORD.unpack_from(data)[0], data[RECORD.size:]))
    return out


def read_pin_events(recording) -> bytes:
    """Every /pins/out event body of a recording, concatenated (n x 12 bytes, in cycle order)."""
    if PINS_OUT.topic not in recording.channels:
        return b""
    return b"".join(bytes(m.data)[RECORD.size:] for _, _, _, m in recording.iter_messages([PINS_OUT.topic]))

