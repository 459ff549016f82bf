"""The AVR soft-float routines a control step calls, their cost in cycles, and where they sit in an ELF.

Costs are the cycles per call measured in this run (the firmware links its own add, sub and mul,
boards/avr/fast_float.S); beside them, the per-call figures of shared/notes/toolchain.md for
avr-libc's routines, to show what the same calls would cost with the library's.
"""

from __future__ import annotations

import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from hil.bench.errors import BenchError


@dataclass(frozen=True)
class FloatOp:
    """One soft-float operation: its avr-libc symbols (aliases share an address) and table cost."""

    name: str
    symbols: tuple[str, ...]
    table_cycles: float | None    # toolchain.md per-call cost; None: not in the table


# toolchain.md: add 129, mul 140, div 484, sqrtf 487, sinf ~1800-2100, cosf ~1800, atan2f ~2900,
# float->int32->float 287 (a round trip: no figure for one conversion, so those are costed as
# measured, like every routine the table does not list). The floor takes the low end of ranges.
FLOAT_OPS: tuple[FloatOp, ...] = (
    FloatOp("add", ("__addsf3",), 129),
    FloatOp("sub", ("__subsf3",), 129),
    FloatOp("mul", ("__mulsf3",), 140),
    FloatOp("div", ("__divsf3",), 484),
    FloatOp("sqrt", ("sqrt", "sqrtf"), 487),
    FloatOp("sin", ("sin", "sinf"), 1800),
    FloatOp("cos", ("cos", "cosf"), 1800),
    FloatOp("atan2", ("atan2", "atan2f"), 2900),
    FloatOp("atan", ("atan", "atanf"), None),
    FloatOp("tan", ("tan", "tanf"), None),
    FloatOp("float->int", ("__fixsfsi", "__fixunssfsi"), None),
    FloatOp("int->float", ("__floatsisf", "__floatunsisf"), None),
    FloatOp("compare", ("__cmpsf2", "__eqsf2", "__nesf2", "__ltsf2", "__lesf2", "__gesf2", "__gtsf2",
                        "__unordsf2"), None),
    FloatOp("floor/ceil", ("floor", "floorf", "ceil", "ceilf"), None),
    FloatOp("round", ("lrint", "lrintf", "lround", "lroundf", "round", "roundf"), None),
    FloatOp("fmod", ("fmod", "fmodf"), None),
)


@dataclass(frozen=True)
class CountedAddress:
    """One address to count: the routine it starts and the operation it belongs to."""

    addr: int
    symbol: str
    op: FloatOp


def elf_symbols(elf: Path) -> dict[str, int]:
    """Symbols of an AVR ELF, name -> address as avr-nm prints it (flash byte address; data 0x800000 + SRAM)."""
    nm = shutil.which("avr-nm")
    if nm is None:
        raise BenchError("avr-nm not found", "install binutils-avr (apt-get install binutils-avr)")
    if not Path(elf).exists():
        raise BenchError(f"firmware ELF {elf} not found", "build it with 'make build'")
    out = subprocess.run([nm, str(elf)], capture_output=True, text=True, timeout=30)
    if out.returncode != 0:
        raise BenchError(f"avr-nm could not read {elf}: {out.stderr.strip()}", "pass the AVR build's .elf")
    table: dict[str, int] = {}
    for line in out.stdout.splitlines():
        parts = line.split()
        if len(parts) == 3:
            table.setdefault(parts[2], int(parts[0], 16))
    return table


def counted_addresses(symbols: dict[str, int], ops: tuple[FloatOp, ...] = FLOAT_OPS) -> list[CountedAddress]:
    """The distinct entry addresses of the routines present in the ELF (an alias counts once)."""
    seen: dict[int, CountedAddress] = {}
    for op in ops:
        for sym in op.symbols:
            addr = symbols.get(sym)
            if addr is not None and addr not in seen:
                seen[addr] = CountedAddress(addr, sym, op)
    return sorted(seen.values(), key=lambda c: c.addr)


@dataclass(frozen=True)
class OpCost:
    """Per control step: calls of one operation, its cost per call, and what it adds to the floor."""

    name: str
    calls_per_step: float
    measured_cycles_per_call: float | None
    cost_cycles: float            # measured in this build
    cost_source: str              # "measured"
    avr_libc_cycles: float        # toolchain.md's avr-libc figure, or the measured cost where it has none

    @property
    def floor_cycles(self) -> float:
        return self.calls_per_step * self.cost_cycles

    @property
    def avr_libc_floor_cycles(self) -> float:
        return self.calls_per_step * self.avr_libc_cycles


def op_costs(per_op_calls: dict[str, float], per_op_cycles: dict[str, float]) -> list[OpCost]:
    """Cost rows for the operations that were called: measured cost, and avr-libc's from toolchain.md."""
    rows = []
    for op in FLOAT_OPS:
        calls = per_op_calls.get(op.name, 0.0)
        if calls <= 0:
            continue
        measured = per_op_cycles.get(op.name, 0.0) / calls if per_op_cycles.get(op.name) else None
        cost = float(measured or 0.0)
        libc = float(op.table_cycles) if op.table_cycles is not None else cost
        rows.append(OpCost(op.name, calls, measured, cost, "measured", libc))
    return rows


def step_floor(costs: list[OpCost]) -> float:
    """Cycles the step's float operations need at the least: sum of calls x cost per call."""
    return sum(c.floor_cycles for c in costs)


def avr_libc_floor(costs: list[OpCost]) -> float:
    """The same calls at avr-libc's costs (toolchain.md): what the board's own routines save."""
    return sum(c.avr_libc_floor_cycles for c in costs)
