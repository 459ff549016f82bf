"""The channels of a HIL recording: topics, schema names, encodings and JSON schemas.

One table for writer, reader and docs. JSON channels carry jsonschema schemas so
Foxglove can plot every numeric field; raw link bytes use the binary layout
``hil.raw.v1`` below (no schema, the layout is stated in the channel metadata).
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from typing import Any

from hil.record.errors import RecordingError

JSON_ENCODING = "json"
JSONSCHEMA_ENCODING = "jsonschema"
RAW_ENCODING = "hil.raw.v1"
SESSION_METADATA_NAME = "hil.session"
# Keys the session metadata record is expected to carry (all values strings).
DIRECTIONS = ("tx", "rx")  # tx: rig -> firmware, rx: firmware -> rig

# hil.raw.v1, little-endian:
#   u8 version (=1) | u8 direction (0 tx, 1 rx) | u16 flags (bit 0: cycles present)
#   | u32 n (byte count) | u64 host_ns (host CLOCK_MONOTONIC) | i64 link_ns (sim/link time,
#   signed: bytes stamped just before the session's time origin are negative)
#   | n x u64 AVR cycle of each byte (only if flag bit 0) | n bytes of link data
RAW_HEADER = struct.Struct("<BBHIQq")
RAW_VERSION = 1
RAW_FLAG_CYCLES = 1
RAW_LAYOUT_DOC = (
    "little-endian: u8 version=1, u8 direction (0 tx rig->firmware, 1 rx firmware->rig), "
    "u16 flags (bit0 cycles present), u32 n, u64 host_ns (monotonic), i64 link_ns, "
    "[n x u64 avr cycle per byte if bit0], n bytes data"
)


@dataclass(frozen=True)
class RawRecord:
    """One burst of link bytes in one direction, with its host and link time stamps."""

    direction: str
    host_ns: int
    link_ns: int
    cycles: list[int] | None
    data: bytes


def encode_raw(direction: str, data: bytes, host_ns: int, link_ns: int,
               cycles: list[int] | None = None) -> bytes:
    """Pack one raw link record in the hil.raw.v1 layout."""
    try:
        dir_code = DIRECTIONS.index(direction)
    except ValueError:
        raise RecordingError(f"raw direction {direction!r} is unknown",
                             "use 'tx' (rig->firmware) or 'rx' (firmware->rig)") from None
    n = len(data)
    try:
        if cycles is None:
            return RAW_HEADER.pack(RAW_VERSION, dir_code, 0, n, host_ns, link_ns) + bytes(data)
        if len(cycles) != n:
            raise RecordingError(f"raw record has {n} bytes but {len(cycles)} cycle stamps",
                                 "pass one AVR cycle per byte, or cycles=None")
        return (RAW_HEADER.pack(RAW_VERSION, dir_code, RAW_FLAG_CYCLES, n, host_ns, link_ns)
                + struct.pack(f"<{n}Q", *cycles) + bytes(data))
    except struct.error as exc:
        raise RecordingError(f"raw record time stamp out of range ({exc})",
                             "host_ns and cycles must be integers in 0..2**64-1, link_ns a signed 64-bit integer") from None


def decode_raw(buf: bytes) -> RawRecord:
    """Unpack a hil.raw.v1 record; RecordingError if it is short or of another version."""
    if len(buf) < RAW_HEADER.size:
        raise RecordingError(f"raw record is {len(buf)} bytes, shorter than its "
                             f"{RAW_HEADER.size}-byte header", "the file is damaged; try hil recover")
    version, dir_code, flags, n, host_ns, link_ns = RAW_HEADER.unpack_from(buf)
    if version != RAW_VERSION or dir_code > 1:
        raise RecordingError(f"raw record has version {version}, direction {dir_code}",
                             f"this reader knows {RAW_ENCODING} only")
    pos = RAW_HEADER.size
    cycles = None
    if flags & RAW_FLAG_CYCLES:
        cycles = list(struct.unpack_from(f"<{n}Q", buf, pos))
        pos += 8 * n
    data = bytes(buf[pos:pos + n])
    if len(data) != n:
        raise RecordingError(f"raw record announces {n} bytes but holds {len(data)}",
                             "the file is damaged; try hil recover")
    return RawRecord(DIRECTIONS[dir_code], host_ns, link_ns, cycles, data)


@dataclass(frozen=True)
class ChannelSpec:
    """A fixed channel: topic, message encoding and (for JSON) its schema."""

    topic: str
    message_encoding: str
    schema_name: str
    schema: dict[str, Any] | None = None
    description: str = ""
    metadata: dict[str, str] = field(default_factory=dict)

    @property
    def schema_encoding(self) -> str:
        """MCAP schema encoding: jsonschema for JSON channels, none for raw."""
        return JSONSCHEMA_ENCODING if self.schema is not None else ""

    def schema_bytes(self) -> bytes:
        """The schema as stored in the MCAP Schema record."""
        return json.dumps(self.schema).encode() if self.schema is not None else b""


def _vec(n: int, what: str) -> dict[str, Any]:
    return {"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n,
            "description": what}


_NUM = {"type": "number"}

PLANT_TRUTH_SCHEMA = {
    "title": "hil.PlantTruth",
    "description": "Plant ground truth at one simulation instant.",
    "type": "object",
    "properties": {
        "t": {"type": "number", "description": "simulation time (s)"},
        "pose": _vec(3, "true pose x (m), y (m), theta (rad)"),
        "vel": _vec(3, "true world-frame velocity x', y', theta'"),
        "params": {"type": "object",
                   "additionalProperties": {"anyOf": [_NUM, {"type": "array", "items": _NUM}]},
                   "description": "true plant parameters by name (numbers or number arrays)"},
    },
    "required": ["t", "pose", "vel"],
}

REFERENCE_STEP_SCHEMA = {
    "title": "hil.ReferenceStep",
    "description": "The float64 reference pipeline's outputs on the firmware's inputs.",
    "type": "object",
    "properties": {
        "t": {"type": "number", "description": "simulation time (s)"},
        "time_us": {"type": "integer", "description": "time_us of the sensor frame"},
        "torque": _vec(4, "wheel torques FL, FR, RL, RR (N.m)"),
        "status": {"type": "integer", "description": "HIL_STATUS bits"},
        "est_pos": _vec(3, "estimated pose"),
        "est_vel": _vec(3, "estimated velocity"),
        "lambda_hat": _vec(3, "parameter estimate"),
        "tau_bar": _vec(3, "generalized force before allocation"),
        "s": _vec(3, "sliding variable"),
    },
    "required": ["torque", "status", "est_pos", "est_vel", "lambda_hat", "tau_bar"],
}

# Foxglove's standard Log schema (level: 0 UNKNOWN, 1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, 5 FATAL).
FOXGLOVE_LOG_SCHEMA = {
    "title": "foxglove.Log",
    "description": "A log message",
    "type": "object",
    "properties": {
        "timestamp": {"type": "object", "title": "time",
                      "properties": {"sec": {"type": "integer", "minimum": 0},
                                     "nsec": {"type": "integer", "minimum": 0,
                                              "maximum": 999999999}},
                      "required": ["sec", "nsec"]},
        "level": {"type": "integer", "enum": [0, 1, 2, 3, 4, 5]},
        "message": {"type": "string"},
        "name": {"type": "string"},
        "file": {"type": "string"},
        "line": {"type": "integer", "minimum": 0},
    },
    "required": ["timestamp", "level", "message", "name", "file", "line"],
}
LOG_LEVELS = {"DEBUG": 1, "INFO": 2, "WARNING": 3, "ERROR": 4, "FATAL": 5}

RAW_TX = ChannelSpec("/link/tx", RAW_ENCODING, "", None, "raw bytes rig -> firmware",
                     {"layout": RAW_LAYOUT_DOC})
RAW_RX = ChannelSpec("/link/rx", RAW_ENCODING, "", None, "raw bytes firmware -> rig",
                     {"layout": RAW_LAYOUT_DOC})
PLANT_TRUTH = ChannelSpec("/plant/truth", JSON_ENCODING, "hil.PlantTruth", PLANT_TRUTH_SCHEMA,
                          "plant ground truth")
REFERENCE_STEP = ChannelSpec("/reference/step", JSON_ENCODING, "hil.ReferenceStep",
                             REFERENCE_STEP_SCHEMA, "float64 reference outputs")
EVENTS = ChannelSpec("/events", JSON_ENCODING, "foxglove.Log", FOXGLOVE_LOG_SCHEMA,
                     "faults, resets, parameter changes")
# the simavr bridge's own counters at each rig write: what hil check measures awake cycles from
BRIDGE_COUNTERS_SCHEMA = {
    "title": "hil.BridgeCounters",
    "description": "The simavr bridge's cycle counter and its count of cycles the CPU slept, at one rig write.",
    "type": "object",
    "properties": {
        "link_ns": {"type": "integer", "description": "emulated ns of the write"},
        "cycle": {"type": "integer", "description": "AVR cycle of the write (since power-on)"},
        "sleep_cycles": {"type": "integer", "description": "cycles the CPU slept since power-on (bridge count)"},
    },
    "required": ["link_ns", "cycle", "sleep_cycles"],
}
BRIDGE_COUNTERS = ChannelSpec("/link/bridge", JSON_ENCODING, "hil.BridgeCounters", BRIDGE_COUNTERS_SCHEMA,
                              "simavr bridge: cycle and slept cycles at each rig write")

RAW_CHANNELS = {"tx": RAW_TX, "rx": RAW_RX}
JSON_CHANNELS = {spec.topic: spec for spec in (PLANT_TRUTH, REFERENCE_STEP, EVENTS, BRIDGE_COUNTERS)}
FIXED_CHANNELS = (RAW_TX, RAW_RX, PLANT_TRUTH, REFERENCE_STEP, EVENTS, BRIDGE_COUNTERS)


def mavlink_topic(direction: str, msg_name: str) -> str:
    """Topic of a decoded MAVLink message: /mavlink/<tx|rx>/<NAME>."""
    if direction not in DIRECTIONS:
        raise RecordingError(f"MAVLink direction {direction!r} is unknown",
                             "use 'tx' (rig->firmware) or 'rx' (firmware->rig)")
    return f"/mavlink/{direction}/{msg_name}"


def mavlink_schema_name(msg_name: str) -> str:
    """Schema name of one MAVLink message type."""
    return f"mecanum_hil.{msg_name}"


_HEADER_SCHEMA = {
    "type": "object",
    "description": "MAVLink frame header",
    "properties": {"seq": {"type": "integer"}, "sysid": {"type": "integer"},
                   "compid": {"type": "integer"}},
}
HEADER_KEY = "_header"


def _field_schema(ftype: str, array_len: int) -> dict[str, Any]:
    base = "number" if ftype in ("float", "double") else "integer"
    if ftype.startswith("char"):
        return {"type": "string", "maxLength": array_len or 1}
    if array_len:
        return {"type": "array", "items": {"type": base}, "minItems": array_len,
                "maxItems": array_len}
    return {"type": base}


@dataclass(frozen=True)
class MavlinkLayout:
    """How one MAVLink message type becomes JSON: field list, char fields, and its schema."""

    name: str
    fields: tuple[str, ...]
    char_fields: frozenset[str]
    schema: dict[str, Any]


def mavlink_layout(msg: Any) -> MavlinkLayout:
    """Build the JSON layout and jsonschema of a pymavlink message's type from its class tables."""
    name = msg.get_type()
    fields = tuple(getattr(msg, "fieldnames", None) or msg._fieldnames)
    ftypes = getattr(type(msg), "fieldtypes", None)
    props: dict[str, Any] = {}
    chars: set[str] = set()
    if ftypes is not None and len(ftypes) == len(fields):
        ordered = list(type(msg).ordered_fieldnames)
        lengths = list(type(msg).array_lengths)
        for fname, ftype in zip(fields, ftypes):
            alen = lengths[ordered.index(fname)]
            props[fname] = _field_schema(ftype, alen)
            if ftype.startswith("char"):
                chars.add(fname)
    else:  # BAD_DATA, UNKNOWN_n: no type tables; describe by value
        for fname in fields:
            value = getattr(msg, fname)
            if isinstance(value, str):
                props[fname] = {"type": "string"}
            elif isinstance(value, (bytes, bytearray, list, tuple)):
                props[fname] = {"type": "array", "items": {"type": "integer"}}
            else:
                props[fname] = {"type": "number"}
    props[HEADER_KEY] = _HEADER_SCHEMA
    schema = {"title": mavlink_schema_name(name), "type": "object", "properties": props,
              "required": list(fields)}
    return MavlinkLayout(name, fields, frozenset(chars), schema)


def mavlink_payload(layout: MavlinkLayout, msg: Any) -> dict[str, Any]:
    """A pymavlink message as a JSON-ready dict: arrays as lists, char arrays as strings."""
    out: dict[str, Any] = {}
    for fname in layout.fields:
        value = getattr(msg, fname)
        if isinstance(value, (bytes, bytearray)):
            value = (value.decode("utf-8", "backslashreplace").rstrip("\x00")
                     if fname in layout.char_fields else list(value))
        elif isinstance(value, tuple):
            value = list(value)
        out[fname] = value
    try:
        out[HEADER_KEY] = {"seq": msg.get_seq(), "sysid": msg.get_srcSystem(),
                           "compid": msg.get_srcComponent()}
    except AttributeError:  # a message built in Python and never packed has no header
        pass
    return out
