"""What an AVR ELF costs: flash and static SRAM, as avr-size reports them."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from .errors import ConfigError


def avr_sizes(elf: Path) -> dict:
    """Flash (.text + .data) and static SRAM (.data + .bss + .noinit) of an AVR ELF, by avr-size -A."""
    tool = shutil.which("avr-size")
    if tool is None:
        raise ConfigError("avr-size is not installed", "install binutils-avr (make setup does it)")
    if not Path(elf).exists():
        raise ConfigError(f"firmware ELF {elf} not found", "build it with 'make build'")
    proc = subprocess.run([tool, "-A", str(elf)], capture_output=True, text=True, timeout=30)
    if proc.returncode != 0:
        raise ConfigError(f"avr-size could not read {elf}: {proc.stderr.strip()[:120]}", "pass the AVR build's .elf")
    sec = {}
    for line in proc.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            sec[parts[0]] = int(parts[1])
    text, data = sec.get(".text", 0), sec.get(".data", 0)
    return {"flash_bytes": text + data, "sram_static_bytes": data + sec.get(".bss", 0) + sec.get(".noinit", 0)}
