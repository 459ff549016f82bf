"""Benchmark: bridge builds side by side on one recorded session, interleaved, with the load printed.

Usage: .venv/bin/python -m hil.bench.bridge_sidebyside [--rounds N] [--recording F]
           NAME=BRIDGE[,ELF] NAME=BRIDGE[,ELF] ...

Each build gets the same input: the rig -> firmware bytes of a --target sim recording (default the
rect AH2 golden), queued at their recorded emulated times, as hil/bench/profile.py replays them.
The builds run one after another, round after round (A B A B ...), so load changes hit all alike.
Per run: the bridge process's own CPU time (user + sys, from /proc), awake AVR MHz (emulated
cycles the CPU was not asleep, per bridge CPU second) and the emulated-time factor (emulated
seconds per bridge CPU second); at the end the median of each build and its ratio to the first.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path


from hil.link.bridge import BridgeClient, BridgeConfig
from hil.bench.bridge_replay import recorded_tx, replay_runs
from hil.paths import FIRMWARE_ELF, REPO_ROOT

CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """user + sys time of a live process."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def run_once(bridge: Path, elf: Path, tx: list[tuple[int, bytes]]) -> dict:
    br = BridgeClient(BridgeConfig(elf=elf, bridge=bridge))
    try:
        freq, cycle, sleep = br.hello.freq, 0, 0
        wall0, cpu0 = time.perf_counter(), cpu_seconds(br._proc.pid)
        for r in replay_runs(br, tx):
            cycle, sleep = r.cycle, r.sleep_cycles
        cpu = cpu_seconds(br._proc.pid) - cpu0
        wall = time.perf_counter() - wall0
    finally:
        br.close()
    cpu = max(cpu, 1.0 / CLK_TCK)
    return {"cpu_s": cpu, "wall_s": wall, "awake_mhz": (cycle - sleep) / cpu / 1e6,
            "emulated_x": cycle / freq / cpu, "awake": cycle - sleep}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("builds", nargs="+", help="NAME=BRIDGE[,ELF] (ELF default build/avr/mecanum_hil.elf)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--recording", type=Path, default=REPO_ROOT / "recordings" / "golden" / "rect-ah2.mcap")
    args = parser.parse_args()
    builds = []
    for spec in args.builds:
        name, _, rest = spec.partition("=")
        bridge, _, elf = rest.partition(",")
        if not name or not bridge or not Path(bridge).is_file():
            print(f"bench_sidebyside: bad build '{spec}' (give NAME=BRIDGE[,ELF] with an existing bridge)")
            return 2
        builds.append((name, Path(bridge), Path(elf) if elf else FIRMWARE_ELF))
    tx = recorded_tx(args.recording)
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}; {args.recording.name}, "
          f"{len(tx)} writes, {args.rounds} rounds")
    results: dict[str, list[dict]] = {name: [] for name, _, _ in builds}
    for rnd in range(args.rounds):
        for name, bridge, elf in builds:
            r = run_once(bridge, elf, tx)
            results[name].append(r)
            print(f"round {rnd + 1} {name:>12}: bridge cpu {r['cpu_s']:.2f} s (wall {r['wall_s']:.2f} s), "
                  f"awake {r['awake_mhz']:.1f} AVR-MHz, {r['emulated_x']:.1f}x emulated time, awake cycles {r['awake']}")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    base = statistics.median(r["cpu_s"] for r in results[builds[0][0]])
    for name, _, _ in builds:
        cpu = statistics.median(r["cpu_s"] for r in results[name])
        mhz = statistics.median(r["awake_mhz"] for r in results[name])
        x = statistics.median(r["emulated_x"] for r in results[name])
        print(f"median {name:>12}: cpu {cpu:.2f} s, {mhz:.1f} AVR-MHz awake, {x:.1f}x emulated time, "
              f"speed x{base / cpu:.2f} vs {builds[0][0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
