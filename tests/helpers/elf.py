"""An AVR ELF's section sizes read from its ELF32 section headers: an oracle independent of avr-size."""
from __future__ import annotations

from pathlib import Path


def elf_section_sizes(elf: Path) -> dict:
    """Section name -> size, read from the ELF32 section headers here (not through avr-size, as the bench is)."""
    import struct

    data = elf.read_bytes()
    assert data[:4] == b"\x7fELF" and data[4] == 1 and data[5] == 1       # 32-bit, little-endian
    shoff, = struct.unpack_from("<I", data, 0x20)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x2E)
    headers = [struct.unpack_from("<IIIIIIIIII", data, shoff + i * shentsize) for i in range(shnum)]
    names_off = headers[shstrndx][4]
    out = {}
    for h in headers:
        start = names_off + h[0]
        out[data[start:data.index(b"\0", start)].decode()] = h[5]
    return out
