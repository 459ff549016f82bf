"""Benchmark: run build/avr/stage_cycles.elf under the simavr bridge and read its per-stage cycles.

Usage: .venv/bin/python -m hil.bench.stage_cycles [ELF]   (build it with make -C firmware bench-avr)

The ELF (firmware/bench/stage_cycles.cpp) times every pipeline stage for the paper and the robot
profile and prints "PROFILE.STAGE CYCLES" lines; ``measure`` returns them as {"robot.motor_duties": N, ...}.
"""
from __future__ import annotations

import sys
from pathlib import Path

from hil.bench.errors import BenchError
from hil.link import SimavrLink
from hil.paths import BUILD_DIR

STAGE_ELF = BUILD_DIR / "avr" / "stage_cycles.elf"


def run_text(elf: Path) -> str:
    """Advance the emulated MCU until it prints 'done'; its output as text."""
    text = b""
    with SimavrLink(elf) as link:
        for _ in range(100):
            for ch in link.advance_cycles(1_600_000):
                text += ch.data
            if b"done" in text:
                break
    return text.decode(errors="replace")


def parse(text: str) -> dict[str, int]:
    """The "PROFILE.STAGE CYCLES" lines as a dict; a run that did not finish, or whose staged run
    disagreed with pipeline_step, is an error (its figures would not be the pipeline's)."""
    if "done" not in text:
        raise BenchError("the stage benchmark did not finish", "run python -m hil.bench.stage_cycles to see its output")
    if "mismatch" in text or "bad param" in text:
        raise BenchError("the stage benchmark's staged run disagrees with pipeline_step",
                         "firmware/bench/stage_cycles.cpp must follow pipeline.cpp's sequence")
    out: dict[str, int] = {}
    for line in text.splitlines():
        name, _, value = line.strip().partition(" ")
        if "." in name and value.isdigit():
            out[name] = int(value)
    return out


def measure(elf: Path = STAGE_ELF) -> dict[str, int]:
    """Per-stage cycles of the stage benchmark ELF (BenchError if it is not built)."""
    if not Path(elf).exists():
        raise BenchError(f"{elf} is not built", "make -C firmware bench-avr (make build does it)")
    return parse(run_text(Path(elf)))


def main() -> None:
    """Print the benchmark's lines."""
    elf = Path(sys.argv[1]) if len(sys.argv) > 1 else STAGE_ELF
    print(run_text(elf).strip())


if __name__ == "__main__":
    main()
