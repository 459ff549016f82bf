"""Precompiled MAVLink 2 layouts of the loop's hot messages: pack and parse without pymavlink's per-frame objects.

Each layout is derived once from the generated dialect class (its field order, C types, array lengths,
CRC_EXTRA and id; the derived payload format is checked against the class's own ``unpacker``), and a
pack/unpack pair is compiled from it. Packing follows pymavlink's MAVLink 2 rules byte for byte (trailing
zeros of the payload truncated, at least one byte kept; X.25 CRC over header and payload plus CRC_EXTRA);
parsing zero-extends a truncated payload and returns the dialect's own message objects with the header,
buffer and CRC pymavlink would set. Anything unusual (signing, other ids, a bad CRC, a partial frame) is
left to pymavlink by the caller (``hil.protocol``).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from types import ModuleType
from typing import Callable

HOT_MESSAGES = ("HIL_SENSOR_FRAME", "HIL_ACTUATOR", "HIL_RANGES", "HIL_BOARD_SENSORS")
MAGIC_V2 = 0xFD
HEADER = struct.Struct("<BBBBBBBHB")      # magic, len, incompat, compat, seq, sysid, compid, msgid (24 bit)
HEADER_LEN = HEADER.size                  # 10
CRC = struct.Struct("<H")
SIGNATURE_LEN = 13
IFLAG_SIGNED = 0x01

# MAVLink C type -> struct code (char arrays are 'Ns', unpacked as bytes)
_CODES = {"uint8_t": "B", "int8_t": "b", "uint16_t": "H", "int16_t": "h", "uint32_t": "I", "int32_t": "i",
          "uint64_t": "Q", "int64_t": "q", "float": "f", "double": "d", "char": "s", "uint8_t_mavlink_version": "B"}


class LayoutError(RuntimeError):
    """The generated dialect class does not describe the layout this module derives (pymavlink changed?)."""


@dataclass(frozen=True)
class Layout:
    """One message's wire layout: id, CRC_EXTRA, payload Struct and the compiled pack/unpack of its fields."""

    cls: type
    msg_id: int
    crc_extra: bytes                      # one byte, appended to the CRC's input
    payload: struct.Struct                # wire (sorted) order, as the generated unpacker
    pack_fields: Callable                 # (constructor-order field values) -> full-length payload bytes
    unpack_fields: Callable               # (payload tuple) -> constructor-order field values
    names: tuple                          # constructor-order field names
    template: dict                        # the attributes the class's __init__ sets besides the fields

    def message(self, fields, header, payload, msgbuf, crc):
        """A message object with the attributes the generated ``__init__`` and pymavlink's pack/decode set."""
        msg = object.__new__(self.cls)
        d = msg.__dict__
        d.update(self.template)
        d.update(zip(self.names, fields))
        d["_header"], d["_payload"], d["_msgbuf"], d["_crc"] = header, payload, msgbuf, crc
        return msg


def _wire_fields(cls) -> list[tuple[str, str, int]]:
    """(name, C base type, array length or 0) in wire order, from the class's tables."""
    types = dict(zip(cls.fieldnames, cls.fieldtypes))
    out = []
    for name, alen in zip(cls.ordered_fieldnames, cls.array_lengths):
        base = types[name]
        out.append((name, base, int(alen)))
    return out


def derive(cls) -> Layout:
    """Compile the layout of one generated message class; refuses a class whose tables disagree."""
    wire = _wire_fields(cls)
    fmt = "<"
    pack_args: list[str] = []             # expressions over f (constructor-order values)
    slots: dict[str, str] = {}            # field name -> expression over t (unpacked tuple)
    pos = 0
    index = {name: i for i, name in enumerate(cls.fieldnames)}
    for name, base, alen in wire:
        code = _CODES.get(base)
        if code is None:
            raise LayoutError(f"{cls.msgname}.{name}: no struct code for C type {base!r}")
        i = index[name]
        if code == "s":                   # char[N]: one bytes item, NULs stripped on parse
            fmt += f"{max(alen, 1)}s"
            pack_args.append(f"f[{i}]")
            slots[name] = f"t[{pos}].rstrip(b'\\x00')"
            pos += 1
        elif alen:
            fmt += f"{alen}{code}"
            pack_args += [f"f[{i}][{k}]" for k in range(alen)]
            # pymavlink: an array of length 1 decodes to its scalar
            slots[name] = f"t[{pos}]" if alen == 1 else "[" + ", ".join(f"t[{pos + k}]" for k in range(alen)) + "]"
            pos += alen
        else:
            fmt += code
            pack_args.append(f"f[{i}]")
            slots[name] = f"t[{pos}]"
            pos += 1
    payload = struct.Struct(fmt)
    if payload.format != cls.unpacker.format:
        raise LayoutError(f"{cls.msgname}: derived payload format {payload.format!r} differs from the "
                          f"generated unpacker's {cls.unpacker.format!r}")
    scope = {"_pack": payload.pack}
    src = (f"def pack_fields(f):\n    return _pack({', '.join(pack_args)})\n"
           f"def unpack_fields(t):\n    return ({', '.join(slots[n] for n in cls.fieldnames)},)\n")
    exec(compile(src, f"<layout {cls.msgname}>", "exec"), scope)   # generated from the tables above only
    unpack = scope["unpack_fields"]
    proto = cls(*unpack(payload.unpack(bytes(payload.size))))       # what __init__ sets, once
    per_message = set(cls.fieldnames) | {"_header", "_payload", "_msgbuf", "_crc"}
    template = {k: v for k, v in proto.__dict__.items() if k not in per_message}
    if any(isinstance(v, (list, dict, set, bytearray)) for k, v in template.items() if k != "_fieldnames"):
        raise LayoutError(f"{cls.msgname}: __init__ sets a mutable attribute a template cannot share")
    return Layout(cls, int(cls.id), bytes([cls.crc_extra]), payload, scope["pack_fields"], unpack,
                  tuple(cls.fieldnames), template)


class HotCodec:
    """Pack and parse the hot messages of one dialect module with precompiled layouts."""

    def __init__(self, mod: ModuleType, names: tuple[str, ...] = HOT_MESSAGES) -> None:
        self.mod = mod
        by_name = {cls.msgname: cls for cls in mod.mavlink_map.values()}
        self.by_name = {n: derive(by_name[n]) for n in names}
        self.by_id = {lay.msg_id: lay for lay in self.by_name.values()}
        mcrf4xx = getattr(mod, "mcrf4xx", None)
        if mcrf4xx is not None:
            self.crc = lambda data, extra: mcrf4xx(extra, mcrf4xx(data, 0xFFFF))
        else:                              # pymavlink's pure-Python X.25
            def crc(data, extra, _x25=mod.x25crc):
                c = _x25(data)
                c.accumulate(extra)
                return c.crc
            self.crc = crc
        self._header_cls = mod.MAVLink_header

    def pack(self, name: str, fields: tuple, seq: int, sysid: int, compid: int):
        """(message object, frame bytes) as pymavlink's ``msg.pack`` (unsigned MAVLink 2) would give them."""
        lay = self.by_name[name]
        payload = lay.pack_fields(fields)
        plen = len(payload)
        while plen > 1 and payload[plen - 1] == 0:
            plen -= 1
        body = payload[:plen]
        mid = lay.msg_id
        head = HEADER.pack(MAGIC_V2, plen, 0, 0, seq, sysid, compid, mid & 0xFFFF, mid >> 16)
        crc = self.crc(head[1:] + body, lay.crc_extra)
        frame = head + body + CRC.pack(crc)
        header = self._header_cls(mid, 0, 0, plen, seq, sysid, compid)
        return lay.message(fields, header, body, bytearray(frame), crc), frame

    def frame_length(self, data, pos: int) -> int:
        """Length of the MAVLink 2 frame starting at ``pos`` (0 when the header is not all in yet)."""
        if len(data) - pos < 3:
            return 0
        n = data[pos + 1] + HEADER_LEN + 2
        return n + SIGNATURE_LEN if data[pos + 2] & IFLAG_SIGNED else n

    def parse(self, frame: bytes):
        """The message of one complete, unsigned hot frame with a good CRC; None for anything else."""
        if len(frame) < HEADER_LEN + 2 or frame[0] != MAGIC_V2 or frame[2] != 0:
            return None
        _, mlen, _, compat, seq, sysid, compid, lo, hi = HEADER.unpack_from(frame)
        mid = lo | hi << 16
        lay = self.by_id.get(mid)
        if lay is None or mlen != len(frame) - HEADER_LEN - 2:
            return None
        crc = CRC.unpack_from(frame, len(frame) - 2)[0]
        if crc != self.crc(frame[1:-2], lay.crc_extra):
            return None
        body = frame[HEADER_LEN:-2]
        size = lay.payload.size
        if mlen < size:
            body = body + bytes(size - mlen)
        buf = bytearray(frame)
        header = self._header_cls(mid, 0, compat, mlen, seq, sysid, compid)
        # _payload as pymavlink's decode sets it (from its MAVLink 1 offset)
        return lay.message(lay.unpack_fields(lay.payload.unpack_from(body)), header, buf[6:-2], buf, crc)
