"""The real firmware (build/avr/mecanum_hil.elf) under the bridge: boots, speaks MAVLink v2.

Independent of the rig's dialect code: frames are cut and CRC-checked here at byte level.
"""

from __future__ import annotations

import struct
import subprocess

import pytest
from pymavlink.generator.mavcrc import x25crc

from hil.link import SimavrLink
from hil.paths import FIRMWARE_ELF, make_bridge
from hil.link.simavr import paint_stack, stack_high_water

from conftest import require

HEARTBEAT_CRC_EXTRA = 50


@pytest.fixture(scope="module", autouse=True)
def built():
    require(FIRMWARE_ELF)      # not built is a failure naming 'make build' (it was a silent skip)
    make_bridge()


def v2_frames(data: bytes, cycles: list[int]):
    """(msgid, payload, cycle of the start byte, crc ok) of each complete MAVLink v2 frame."""
    i, out = 0, []
    while i + 12 <= len(data):
        if data[i] != 0xFD:
            i += 1
            continue
        n = data[i + 1]
        end = i + 12 + n + (13 if data[i + 2] & 1 else 0)
        if end > len(data):
            break
        msgid = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
        crc = x25crc(data[i + 1:i + 10 + n])
        if msgid == 0:
            crc.accumulate(bytes([HEARTBEAT_CRC_EXTRA]))
        (wire_crc,) = struct.unpack_from("<H", data, i + 10 + n)
        out.append((msgid, data[i + 10:i + 10 + n], cycles[i], crc.crc == wire_crc))
        i = end
    return out


def heartbeats(link: SimavrLink, until_ns: int):
    data, cycles = b"", []
    for ch in link.advance_to(until_ns):
        data += ch.data
        cycles += ch.cycles
    return [f for f in v2_frames(data, cycles) if f[0] == 0]


def test_boots_and_sends_a_valid_heartbeat_within_1_5_s():
    with SimavrLink(FIRMWARE_ELF) as link:
        beats = heartbeats(link, 1_500_000_000)
        assert link.state == "sleeping"
    assert beats, "no HEARTBEAT within 1.5 s of emulated time"
    msgid, payload, cycle, crc_ok = beats[0]
    assert crc_ok
    assert cycle < 1.5 * 16_000_000
    assert len(payload) <= 9  # v2 truncates trailing zero bytes


def test_heartbeats_are_one_second_of_emulated_time_apart():
    with SimavrLink(FIRMWARE_ELF) as link:
        beats = heartbeats(link, 3_600_000_000)
    stamps = [cycle for _, _, cycle, _ in beats]
    assert len(stamps) >= 3
    for a, b in zip(stamps, stamps[1:]):
        assert b - a == pytest.approx(16_000_000, rel=0.01)


def test_stack_high_water_seen_from_outside():
    nm = subprocess.run(["avr-nm", str(FIRMWARE_ELF)], capture_output=True, text=True, check=True, timeout=120).stdout
    symbols = {p[2]: int(p[0], 16) for p in (line.split() for line in nm.splitlines()) if len(p) == 3}
    lo = symbols["__heap_start"] & 0xFFFF
    with SimavrLink(FIRMWARE_ELF) as link:
        paint_stack(link, lo)
        link.advance_to(1_500_000_000)
        used = stack_high_water(link, lo)
    assert 16 < used < link.ramend + 1 - lo  # something used, not everything overwritten
