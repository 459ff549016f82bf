"""Where the firmware's awake cycles go: the bridge's per-address cycle counts (``--profile``) mapped to
source lines and functions with avr-addr2line (inlined code is charged to the line it came from).

    rows = hotspots(Path("prof.txt"), elf, periods=2500)   # -> HotProfile
"""

from __future__ import annotations

import bisect
import os
import shutil
import subprocess
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from hil.bench.errors import BenchError


@dataclass(frozen=True)
class HotLine:
    """One source line (or function) and the awake cycles it took, per control period."""

    where: str
    function: str
    cycles_per_period: float
    share: float              # of all awake cycles


@dataclass
class HotProfile:
    """The profile of one replay: totals and the lines and functions that took most."""

    periods: int
    awake_cycles: int
    sleep_cycles: int
    lines: list[HotLine] = field(default_factory=list)
    functions: list[HotLine] = field(default_factory=list)


def read_pc_profile(path: Path) -> tuple[dict[int, int], int]:
    """The bridge's --profile file: {flash byte address: cycles}, cycles asleep."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise BenchError(f"cannot read the bridge profile {path}: {exc.strerror}",
                         "the bridge writes it when it exits; was it started with --profile?")
    cycles, sleep = {}, 0
    for line in text.splitlines():
        key, _, value = line.partition(" ")
        if key == "sleep":
            sleep = int(value)
        elif key:
            cycles[int(key, 16)] = int(value)
    return cycles, sleep


def _symbols(elf: Path) -> list[tuple[int, int, str]]:
    """Code symbols with a size, (start, end, demangled name), sorted: the function each address is in."""
    tool = shutil.which("avr-nm")
    if tool is None:
        raise BenchError("avr-nm not found", "install binutils-avr (tools/setup.sh does)")
    out = subprocess.run([tool, "-S", "-C", "--defined-only", str(elf)], check=True, capture_output=True,
                         text=True).stdout
    syms = []
    for line in out.splitlines():
        parts = line.split(None, 3)
        if len(parts) == 4 and parts[2] in "tTwW" and int(parts[1], 16) > 0:
            start = int(parts[0], 16)
            syms.append((start, start + int(parts[1], 16), parts[3]))
    return sorted(syms)


def _base(name: str) -> str:
    """A function name without clone suffixes and argument list."""
    return name.split(" [clone")[0].split("(")[0]


def _locate(elf: Path, addresses: list[int]) -> dict[int, tuple[str, str, str]]:
    """address -> (file:line of the innermost inlined frame, its function, the symbol the address lies
    in), via avr-addr2line and avr-nm; the line only when addr2line's outermost frame is that symbol
    (code without debug info, libgcc and avr-libc, would otherwise be charged to a neighbouring unit)."""
    tool = shutil.which("avr-addr2line")
    if tool is None:
        raise BenchError("avr-addr2line not found", "install binutils-avr (tools/setup.sh does)")
    out = subprocess.run([tool, "-f", "-i", "-C", "-a", "-e", str(elf), *(f"0x{a:x}" for a in addresses)],
                         check=True, capture_output=True, text=True).stdout.splitlines()
    frames: dict[int, list[tuple[str, str]]] = {}
    addr = None
    i = 0
    while i < len(out):
        if out[i].startswith("0x"):
            addr = int(out[i], 16)
            frames[addr] = []
            i += 1
            continue
        if addr is not None and i + 1 < len(out):
            frames[addr].append((out[i], out[i + 1].split(" (discriminator")[0]))
        i += 2
    syms = _symbols(elf)
    starts = [s[0] for s in syms]
    where: dict[int, tuple[str, str, str]] = {}
    for a in addresses:
        k = bisect.bisect_right(starts, a) - 1
        symbol = syms[k][2] if k >= 0 and a < syms[k][1] else "??"
        chain = frames.get(a, [])
        if chain and _base(chain[-1][0]) == _base(symbol) and not chain[0][1].startswith("??"):
            func = chain[0][0] if len(chain) == 1 else f"{_base(chain[0][0])} in {symbol}"
            where[a] = (_short(chain[0][1]), func, symbol)
        else:
            where[a] = (f"{symbol} (no line info)", symbol, symbol)
    return where


def _short(loc: str) -> str:
    """A path shortened to what follows firmware/ (or the file name), with its line."""
    path, _, line = loc.rpartition(":")
    for marker in ("/firmware/", "/build/gen/", "/avr/include/", "/avr/lib/"):
        if marker in path:
            path = path.split(marker, 1)[1]
            break
    else:
        path = Path(path).name or path
    return f"{os.path.normpath(path)}:{line}"


def hotspots(profile: Path, elf: Path, periods: int, top: int = 20) -> HotProfile:
    """Aggregate a --profile file by source line and by function; the ``top`` largest of each."""
    cycles, sleep = read_pc_profile(profile)
    return _aggregate(cycles, sleep, elf, periods, top)


def period_hotspots(before: Path, after: Path, elf: Path, top: int = 20) -> HotProfile:
    """One period's profile: ``after`` (a replay that stopped at the period's end) minus ``before`` (one
    that stopped at its start); raises BenchError when a count went down (the replays differ)."""
    c0, s0 = read_pc_profile(before)
    c1, s1 = read_pc_profile(after)
    diff = {a: c - c0.get(a, 0) for a, c in c1.items() if c != c0.get(a, 0)}
    if any(v < 0 for v in diff.values()) or any(a not in c1 for a in c0):
        raise BenchError("the two replays of the busiest period disagree (a cycle count went down)",
                         "the firmware should be deterministic: replay the recording twice to see why")
    return _aggregate(diff, s1 - s0, elf, 1, top)


def _aggregate(cycles: dict[int, int], sleep: int, elf: Path, periods: int, top: int) -> HotProfile:
    """Cycles by address, summed by source line and by function: the ``top`` largest of each."""
    awake = sum(cycles.values())
    per = max(periods, 1)
    where = _locate(elf, sorted(cycles)) if cycles else {}
    by_line: dict[tuple[str, str], int] = defaultdict(int)
    by_func: dict[str, int] = defaultdict(int)
    for addr, c in cycles.items():
        loc, func, symbol = where[addr]
        by_line[(loc, func)] += c
        by_func[symbol] += c

    def top_rows(totals: dict) -> list:
        return sorted(totals.items(), key=lambda kv: -kv[1])[:top]

    prof = HotProfile(periods=periods, awake_cycles=awake, sleep_cycles=sleep)
    prof.lines = [HotLine(loc, func, c / per, c / awake if awake else 0.0) for (loc, func), c in top_rows(by_line)]
    prof.functions = [HotLine(sym, sym, c / per, c / awake if awake else 0.0) for sym, c in top_rows(by_func)]
    return prof


def format_hotspots(prof: HotProfile) -> str:
    """Two tables: functions, then source lines, by awake cycles per control period."""
    lines = [f"awake cycles per period {prof.awake_cycles / max(prof.periods, 1):,.0f} "
             f"over {prof.periods} periods (asleep {prof.sleep_cycles / max(prof.periods, 1):,.0f})", "",
             f"  {'cycles/period':>13} {'share':>6}  function"]
    lines += [f"  {h.cycles_per_period:>13,.0f} {100 * h.share:>5.1f}%  {h.function}" for h in prof.functions]
    lines += ["", f"  {'cycles/period':>13} {'share':>6}  source line (function)"]
    lines += [f"  {h.cycles_per_period:>13,.0f} {100 * h.share:>5.1f}%  "
              + (h.where if h.where.endswith("(no line info)") else f"{h.where} ({h.function})") for h in prof.lines]
    return "\n".join(lines)
