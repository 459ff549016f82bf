"""The AVR build's MAVLink CRC (a table in flash, core/mavlink_cfg.h and core/crc_table.cpp) equals
the reference CRC-16/MCRF4XX (pymavlink's x25crc) and the generated C's formula on random data, and
costs fewer cycles.

Runs build/avr/crc_check.elf (``make -C firmware crc-check``, built here) under simavr: the host
sends random buffers of every length 1..256 plus random lengths, the firmware answers both CRCs
and the cycles each took.
"""
from __future__ import annotations

import random
import struct

import pytest
from pymavlink.mavutil import x25crc

from hil.link import SimavrLink
from helpers.firmware import BUILD, build_firmware

CHECK_ELF = BUILD / "avr" / "crc_check.elf"
REPLY = struct.Struct("<cHHII")
STEP_CYCLES = 200_000


def crc_reference(data: bytes) -> int:
    return x25crc(data).crc


def exchange(link: SimavrLink, data: bytes) -> tuple[int, int, int, int]:
    link.write(bytes([len(data) & 0xFF]) + data)
    got = b""
    for _ in range(50):
        for ch in link.advance_cycles(STEP_CYCLES):
            got += ch.data
        if len(got) >= REPLY.size:
            break
    tag, fast, formula, t_fast, t_formula = REPLY.unpack(got[:REPLY.size])
    assert tag == b"c"
    return fast, formula, t_fast, t_formula


@pytest.fixture(scope="module")
def link():
    build_firmware(BUILD, "crc-check")
    lk = SimavrLink(str(CHECK_ELF))
    text = b""
    for _ in range(200):
        for ch in lk.advance_cycles(STEP_CYCLES):
            text += ch.data
        if b"ready\n" in text:
            break
    assert text.endswith(b"ready\n"), text
    yield lk
    lk.close()


def test_crc_matches_reference_on_random_data(link):
    rnd = random.Random(15)
    cases = [bytes(rnd.getrandbits(8) for _ in range(n)) for n in range(1, 257)]
    cases += [bytes([0] * 256), bytes([0xFF] * 256), b"123456789"]
    for data in cases:
        fast, formula, _, _ = exchange(link, data)
        want = crc_reference(data)
        assert (fast, formula) == (want, want), f"{len(data)} bytes {data[:8].hex()}...: fast {fast:#06x} " \
                                                f"formula {formula:#06x} reference {want:#06x}"
    assert crc_reference(b"123456789") == 0x6F91  # CRC-16/MCRF4XX's check value


def test_crc_is_cheaper_than_the_generated_formula(link):
    data = bytes(random.Random(3).getrandbits(8) for _ in range(256))
    _, _, t_fast, t_formula = exchange(link, data)
    print(f"crc over 256 B: {t_fast} cycles ({t_fast / 256:.1f} a byte) vs the formula {t_formula} "
          f"({t_formula / 256:.1f} a byte)")
    assert t_fast * 10 <= t_formula * 7   # at most 70 %: the same C would give about 100 %
