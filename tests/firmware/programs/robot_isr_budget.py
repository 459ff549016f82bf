"""Interrupt budget of the robot board's drivers under simavr 1.6 (figures, not a test):
    .venv/bin/python tests/firmware/programs/robot_isr_budget.py
- cycles per encoder edge: awake cycles with N edges on one channel less the same span without them
  (simavr takes 0 cycles to enter an interrupt; the chip 5, and 5 more from sleep: see PINMAP.md);
- the longest stretch run with interrupts disabled (worst-case latency an edge can meet), idle and under
  full load (four wheels at top speed, six rangers, an IMU + battery read each 10 ms period);
- the edge rate at which counts start to be lost: four wheels with edges in phase, spacing decreasing."""
from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests"))
from helpers.pin_rig import CMD_READ, F_CPU, PinRig, build_pin_rig  # noqa: E402

A_PINS = [("D", 2), ("D", 3), ("E", 4), ("E", 5)]
B_PINS = [("B", 0), ("B", 1), ("B", 2), ("B", 3)]
PHASES = [(0, 0), (1, 0), (1, 1), (0, 1)]
START = 300_000
TOP_COUNTS_PER_S = 100 / 60 * 3960          # 100 rpm no-load at 3960 counts per wheel turn: 6,600 counts/s


def wheel_edges(w: int, start: int, spacing: float, n: int):
    out, count = [], 0
    for k in range(n):
        old = PHASES[count % 4]
        count += 1
        new = PHASES[count % 4]
        c = start + int(round((k + 1) * spacing))
        out.append((c, *A_PINS[w], new[0]) if old[0] != new[0] else (c, *B_PINS[w], new[1]))
    return out


def awake_for(exe, events, span):
    rig = PinRig(exe)
    for e in sorted(events):
        rig.ev(*e)
    rig.run(START)
    rig.stats(reset=True)
    rig.run(START + span)
    rig.stats()
    return rig.go().stats[-1][0]


def per_edge(exe, port, bit, n=2000, spacing=4000):
    events = [(START + (k + 1) * spacing, port, bit, (k + 1) & 1) for k in range(n)]
    span = (n + 2) * spacing
    return (awake_for(exe, events, span) - awake_for(exe, [], span)) / n


def max_cli(exe, load: bool):
    rig = PinRig(exe)
    period = F_CPU // 100
    span = 50 * period
    if load:
        for i in range(6):
            rig.ranger(i, 7_200, 20_000 + 50_000 * i)
        events = []
        for w in range(4):
            events += wheel_edges(w, START + 37 * w, F_CPU / TOP_COUNTS_PER_S, int(TOP_COUNTS_PER_S * span / F_CPU))
        for e in sorted(events):
            rig.ev(*e)
    rig.run(START)
    rig.stats(reset=True)
    if load:
        for k in range(1, 50):
            rig.command(CMD_READ, k, START + k * period, wait=period // 2)
    rig.run(START + span)
    rig.stats()
    return rig.go().stats[-1]


def lost_at(exe, spacing, wheels=4, n=400):
    rig = PinRig(exe)
    events = []
    for w in range(wheels):
        events += wheel_edges(w, START, spacing, n)
    for e in sorted(events):
        rig.ev(*e)
    rig.run(START + int(spacing * (n + 4)) + 5000)
    rig.peek("robot_enc_lost", 2)
    rig.peek("robot_enc_count", 16)
    res = rig.go()
    lost = int.from_bytes(res.peeks[0], "little")
    counts = [int.from_bytes(res.peeks[1][4 * w:4 * w + 4], "little", signed=True) for w in range(wheels)]
    return lost, counts


def main() -> None:
    exe = build_pin_rig(Path(tempfile.mkdtemp(prefix="pinrig")))
    print(f"load average {os.getloadavg()[0]:.2f} (cycle figures are exact, independent of load)")
    a = per_edge(exe, "D", 2)
    b = per_edge(exe, "B", 0)
    print(f"encoder edge, A channel (INT2 ISR): {a:.1f} cycles awake per edge under simavr (+5 entry on the chip)")
    print(f"encoder edge, B channel (PCINT0 ISR): {b:.1f} cycles per edge (+5 on the chip)")
    top = 4 * TOP_COUNTS_PER_S
    print(f"top speed: {top:.0f} edges/s on four wheels -> {top * (a + b) / 2 / F_CPU * 100:.2f} % of the CPU")
    idle = max_cli(exe, False)
    busy = max_cli(exe, True)
    print(f"longest interrupts-off stretch: idle {idle[1]} cycles (from 0x{idle[2]:x}), "
          f"full load {busy[1]} cycles (from 0x{busy[2]:x}), awake {busy[0] / (50 * F_CPU // 100) * 100:.2f} %")
    for wheels in (1, 4):
        good = None
        for spacing in (2000, 1000, 600, 400, 300, 250, 200, 170, 150, 130, 110, 90, 70, 50):
            lost, counts = lost_at(exe, spacing, wheels)
            if lost or counts != [400] * wheels:
                print(f"{wheels} wheel(s) in phase: first loss at {spacing} cycles between a wheel's edges "
                      f"({F_CPU / spacing:.0f} edges/s per wheel; lost transitions {lost}); none at {good} "
                      f"({F_CPU / good:.0f}/s per wheel, {F_CPU / good / TOP_COUNTS_PER_S:.1f}x top speed)")
                break
            good = spacing


if __name__ == "__main__":
    main()
