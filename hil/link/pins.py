"""The bridge's pin requests (tools/simavr_bridge/pins.c; README "Pins"): encode G/E/S, decode O.

One job: bytes. What to declare and when to send edges is the rig's (hil.session.pins).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from hil.link.bridge import BridgeClient

EV_IN, EV_OUT, EV_TRIG, EV_REG, EV_TWI_READ, EV_TWI_WRITE, EV_ECHO = range(1, 8)
EVENT_KINDS = {EV_IN: "in", EV_OUT: "out", EV_TRIG: "trig", EV_REG: "reg", EV_TWI_READ: "twi_read",
               EV_TWI_WRITE: "twi_write", EV_ECHO: "echo"}
RANGE_TIMEOUT = 0xFFFFFFFF     # the part's ~38 ms pulse when nothing returns
RANGE_SILENT = 0xFFFFFFFE      # no pulse at all (a dead ranger)
EVENT = struct.Struct("<QBBH")
EDGE = struct.Struct("<QBB")


@dataclass(frozen=True)
class PinEvent:
    """One thing the bridge saw or did, at its cycle: kind (EV_*), the id within its kind, a value."""

    cycle: int
    kind: int
    id: int
    value: int


def _port(name: str) -> tuple[int, int]:
    """'B3' -> (ord('B'), 3)."""
    if len(name) != 2 or not name[0].isalpha() or not name[1].isdigit() or int(name[1]) > 7:
        raise ValueError(f"bad pin name {name!r} (expected a port letter and a bit, e.g. 'B3')")
    return ord(name[0].upper()), int(name[1])


class PinConfig:
    """The G request under construction; ids are the order of declaration within each kind."""

    def __init__(self) -> None:
        self.records = bytearray()
        self.n_in = self.n_out = self.n_ranger = self.n_reg = 0

    def driven_input(self, pin: str, level: int = 0) -> int:
        port, bit = _port(pin)
        self.records += bytes((ord("i"), port, bit, level & 1))
        self.n_in += 1
        return self.n_in - 1

    def watched_output(self, pin: str) -> int:
        port, bit = _port(pin)
        self.records += bytes((ord("o"), port, bit))
        self.n_out += 1
        return self.n_out - 1

    def ranger(self, trig_pin: str, echo_input: int) -> int:
        port, bit = _port(trig_pin)
        self.records += bytes((ord("r"), port, bit, echo_input))
        self.n_ranger += 1
        return self.n_ranger - 1

    def watched_register(self, addr: int) -> int:
        self.records += b"w" + struct.pack("<H", addr)
        self.n_reg += 1
        return self.n_reg - 1

    def ranger_timing(self, echo_delay: int, timeout: int, trig_min: int, ns_per_cm: int) -> None:
        """Cycles from TRIG's falling edge to ECHO, of the no-echo pulse, of the shortest TRIG; ns per cm."""
        self.records += b"p" + struct.pack("<IIII", echo_delay, timeout, trig_min, ns_per_cm)

    def twi_slave(self, addr7: int) -> None:
        self.records += bytes((ord("t"), addr7 & 0x7F))


def configure(client: BridgeClient, config: PinConfig) -> None:
    """Send G and wait for its 'g'."""
    reply = client.request(b"G" + struct.pack("<H", len(config.records)) + bytes(config.records), 1)
    if reply != b"g":
        raise ValueError(f"bridge answered {reply!r} to the pin configuration")


def encode_edges(edges) -> bytes:
    """E request for (cycle, input id, level) triples, split to fit the u16 length."""
    out = bytearray()
    edges = list(edges)
    per = 0xFFFF // EDGE.size
    for i in range(0, len(edges), per):
        body = b"".join(EDGE.pack(cycle, pin, level & 1) for cycle, pin, level in edges[i:i + per])
        out += b"E" + struct.pack("<H", len(body)) + body
    return bytes(out)


class StateRecords:
    """The S request under construction: ranges, IMU samples, ADC millivolts, IMU NAK."""

    def __init__(self) -> None:
        self.body = bytearray()

    def range_um(self, ranger: int, value: int) -> None:
        self.body += b"r" + struct.pack("<BI", ranger, value)

    def imu_sample(self, latch_cycle: int, offset: int, data: bytes) -> None:
        self.body += b"i" + struct.pack("<QBB", latch_cycle, offset, len(data)) + bytes(data)

    def adc_mv(self, channel: int, mv: int) -> None:
        self.body += b"a" + struct.pack("<BH", channel, max(0, min(0xFFFF, int(mv))))

    def imu_nak(self, on: bool) -> None:
        self.body += b"n" + bytes((1 if on else 0,))

    def encode(self) -> bytes:
        return b"S" + struct.pack("<H", len(self.body)) + bytes(self.body) if self.body else b""


def collect(client: BridgeClient) -> list[PinEvent]:
    """O: every event since the last O, in the order they happened."""
    head = client.request(b"O", 5)
    if head[:1] != b"o":
        raise ValueError(f"bridge answered {head[:1]!r} to O")
    (n,) = struct.unpack_from("<I", head, 1)
    body = client.read_more(n * EVENT.size)
    return [PinEvent(*EVENT.unpack_from(body, k * EVENT.size)) for k in range(n)]
