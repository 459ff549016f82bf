"""No skip instruction in the AVR build lands on an instruction that simavr 1.6 skips wrongly.

simavr 1.6 decides whether a skip (SBRC, SBRS, SBIC, SBIS, CPSE) jumps one word or two by masking
the next opcode with 0xfc0f and comparing it with LDS, STS, JMP and CALL. ADIW and SBIW with a
constant whose low four bits are 12-15 match that mask (ADIW r24,13 is 0x960d; masked, 0x940d,
JMP), so simavr skips one word too many and runs on in the middle of the code. A real ATmega2560
is not affected. It happened in this firmware: ``if (signed) total += 13`` in link_bytes_needed
compiled to SBRC r20,0 / ADIW r24,13, simavr skipped the compare after it, and the loop woke on
every received byte (found by the bridge's --profile: the compare never ran).
"""
from __future__ import annotations

import re
import subprocess

from helpers.firmware import AVR_ELF, BUILD, build_firmware

SKIPS = {"sbrc", "sbrs", "sbic", "sbis", "cpse"}
TWO_WORD_IN_SIMAVR = {0x9000, 0x9200, 0x940C, 0x940D, 0x940E, 0x940F}   # opcode & 0xfc0f
LINE = re.compile(r"\s+([0-9a-f]+):\s+((?:[0-9a-f]{2} )+)\s*(\S+)")


def instructions(elf):
    out = subprocess.run(["avr-objdump", "-d", str(elf)], capture_output=True, text=True, check=True, timeout=120).stdout
    for line in out.splitlines():
        m = LINE.match(line)
        if m:
            yield int(m.group(1), 16), bytes.fromhex(m.group(2).replace(" ", "")), m.group(3)


def misread_skips(elf) -> list[str]:
    found, prev = [], None
    for addr, code, op in instructions(elf):
        if prev is not None and prev[2] in SKIPS and len(code) == 2:
            if (code[0] | code[1] << 8) & 0xFC0F in TWO_WORD_IN_SIMAVR:
                found.append(f"0x{prev[0]:x} {prev[2]} -> 0x{addr:x} {op} {code.hex()}")
        prev = (addr, code, op)
    return found


def test_the_mask_is_what_simavr_uses():
    assert 0x960D & 0xFC0F in TWO_WORD_IN_SIMAVR        # ADIW r24,13: a 1-word instruction
    assert 0x9610 & 0xFC0F not in TWO_WORD_IN_SIMAVR    # ADIW r26,0 is read right


def test_no_skip_before_an_instruction_simavr_misreads():
    build_firmware(BUILD, "avr")
    assert misread_skips(AVR_ELF) == []
