"""The robot board's encoder interrupt load under the real bridge's pins (boards/robot, #20 item 5).

The robot ELF runs under simavr_bridge with its encoder inputs declared (pinmap.toml); the same span is run
twice from power-on, once without and once with edges, so every other interrupt (Timer1, the rangers'
schedule) is identical in both and the difference in awake cycles (cycles less the bridge's sleep counter)
is the edges' own cost, return to sleep included. simavr enters an interrupt in 0 cycles (the chip: 5, and
5 more from sleep: firmware/boards/robot/PINMAP.md). Losses: all four wheels with edges in phase at a
shrinking spacing until robot_enc_lost moves or a count is off. Worst-case latency: the bridge's --irq-off
tracks the longest stretch run with interrupts disabled (an ISR included), idle and with four wheels at
top speed (the latency an edge can meet; no link traffic, so the rangers' and the IMU's transfers of a
session are not in it).
"""

from __future__ import annotations

import subprocess
import tomllib
from pathlib import Path

from hil.link import pins as P
from hil.link.bridge import BridgeClient, BridgeConfig
from hil.params import F_CPU_HZ
from hil.paths import REPO_ROOT, ROBOT_ELF

PINMAP = REPO_ROOT / "firmware" / "boards" / "robot" / "pinmap.toml"
PHASES = ((0, 0), (1, 0), (1, 1), (0, 1))     # count mod 4 -> (A, B), pinmap.toml [encoder] phases
START = 400_000                                # after board_init
TOP_RPM, COUNTS_PER_TURN = 100.0, 3960         # plant/robot.toml: 100 rpm no-load, 11 x 4 x 90 counts
SPACINGS = (2000, 1000, 600, 400, 300, 250, 200, 170, 150, 130, 110, 90, 70, 50)


def _symbol(elf: Path, name: str) -> int:
    out = subprocess.run(["avr-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        p = line.split()
        if len(p) == 3 and p[2] == name:
            return int(p[0], 16) - 0x800000
    raise KeyError(f"{name} not in {elf}")


class _Robot:
    """The robot ELF under the bridge with its eight encoder inputs declared, driven low."""

    def __init__(self, elf: Path, extra_args: tuple[str, ...] = ()):
        enc = tomllib.loads(PINMAP.read_text())["encoder"]
        self.br = BridgeClient(BridgeConfig(elf=elf, extra_args=extra_args))
        cfg = P.PinConfig()
        self.ids = [(cfg.driven_input(a, 0), cfg.driven_input(b, 0)) for a, b in zip(enc["a"], enc["b"])]
        P.configure(self.br, cfg)

    def awake(self, c0: int, c1: int) -> int:
        r0 = self.br.run(c0)
        r1 = self.br.run(c1)
        return (r1.cycle - r0.cycle) - (r1.sleep_cycles - r0.sleep_cycles)

    def close(self) -> None:
        self.br.close()


def _wheel_edges(ids, start: int, spacing: float, n: int, channel: int | None = None):
    """n counts forward from phase 0 (every edge, or only those of one channel when channel is set)."""
    out, count = [], 0
    for k in range(n):
        old = PHASES[count % 4]
        count += 1
        new = PHASES[count % 4]
        ch = 0 if old[0] != new[0] else 1
        if channel is None or ch == channel:
            out.append((start + round((k + 1) * spacing), ids[ch], new[ch]))
    return out


def _per_edge(elf: Path, channel: int, n: int = 1000, spacing: int = 4000) -> float:
    span = (2 * n + 4) * spacing
    base = _Robot(elf)
    try:
        quiet = base.awake(START, START + span)
    finally:
        base.close()
    rig = _Robot(elf)
    try:
        edges = _wheel_edges(rig.ids[0], START, spacing, 2 * n, channel)
        rig.br.request(P.encode_edges(edges), flush=False)
        busy = rig.awake(START, START + span)
    finally:
        rig.close()
    return (busy - quiet) / len(edges)


def _loss_onset(elf: Path, wheels: int, n: int = 400) -> tuple[int, int | None]:
    """(largest spacing with a loss, smallest spacing without one before it), cycles between a wheel's edges."""
    lost_at, clean = None, None
    addr_lost, addr_cnt = _symbol(elf, "robot_enc_lost"), _symbol(elf, "robot_enc_count")
    for s in SPACINGS:
        rig = _Robot(elf)
        try:
            edges = []
            for w in range(wheels):
                edges += _wheel_edges(rig.ids[w], START, s, n)
            rig.br.request(P.encode_edges(sorted(edges)), flush=False)
            rig.br.run(START + s * (n + 4) + 10_000)
            lost = int.from_bytes(rig.br.peek(addr_lost, 2), "little")
            raw = rig.br.peek(addr_cnt, 16)
        finally:
            rig.close()
        counts = [int.from_bytes(raw[4 * w:4 * w + 4], "little", signed=True) for w in range(wheels)]
        if lost or counts != [n] * wheels:
            lost_at = s
            break
        clean = s
    return lost_at, clean


def irq_off_max(elf: Path, wheels: int, span: int = F_CPU_HZ // 2) -> tuple[int, int]:
    """(cycles, flash byte address) of the longest interrupts-off stretch over ``span`` cycles after
    board_init, with ``wheels`` wheels turning at top speed (edges staggered by 37 cycles per wheel)."""
    rig = _Robot(elf, ("--irq-off",))
    try:
        spacing = F_CPU_HZ / (TOP_RPM / 60.0 * COUNTS_PER_TURN)
        edges = []
        for w in range(wheels):
            edges += _wheel_edges(rig.ids[w], START + 37 * w, spacing, int(span / spacing))
        rig.br.run(START)
        rig.br.irq_off()                          # board_init's own stretches are not the running board's
        if edges:
            rig.br.request(P.encode_edges(sorted(edges)), flush=False)
        rig.br.run(START + span + 10_000)
        return rig.br.irq_off()
    finally:
        rig.close()


def measure_robot_isr(elf: Path = ROBOT_ELF) -> dict:
    """Awake cycles per A and B edge, CPU share at the motors' top speed, first losses (per-wheel edges/s)."""
    a = _per_edge(elf, 0)
    b = _per_edge(elf, 1)
    top = 4 * TOP_RPM / 60.0 * COUNTS_PER_TURN
    lost1, clean1 = _loss_onset(elf, 1)
    lost4, clean4 = _loss_onset(elf, 4)
    rate = lambda s: F_CPU_HZ / s if s else None  # noqa: E731
    idle, _ = irq_off_max(elf, 0)
    busy, busy_pc = irq_off_max(elf, 4)
    return {"robot_irq_off_idle_cycles": idle, "robot_irq_off_top_cycles": busy, "robot_irq_off_top_pc": busy_pc,
            "robot_enc_edge_a_cycles": a, "robot_enc_edge_b_cycles": b, "robot_top_edges_per_s": top,
            "robot_enc_cpu_at_top": top * (a + b) / 2 / F_CPU_HZ,
            "robot_enc_lossless_rate_1": rate(clean1), "robot_enc_loss_rate_1": rate(lost1),
            "robot_enc_lossless_rate_4": rate(clean4), "robot_enc_loss_rate_4": rate(lost4)}


if __name__ == "__main__":
    for k, v in measure_robot_isr().items():
        print(f"{k:28s} {v}")
