"""The bridge's --irq-off (tools/simavr_bridge): the longest stretch the MCU runs with interrupts disabled,
against testfw_irqoff.elf, whose cli ... sei stretches are known to the cycle (1000 and 300 delay cycles)."""

from __future__ import annotations

import subprocess

import pytest

from hil.link.bridge import BridgeClient, BridgeConfig
from hil.paths import TEST_FIRMWARE_DIR, make_bridge

FW = TEST_FIRMWARE_DIR / "testfw_irqoff.elf"


@pytest.fixture(scope="module", autouse=True)
def built():
    make_bridge()


def _main_range() -> tuple[int, int]:
    out = subprocess.run(["avr-nm", "-S", str(FW)], capture_output=True, text=True, check=True, timeout=120).stdout
    for line in out.splitlines():
        p = line.split()
        if len(p) == 4 and p[3] == "main":
            return int(p[0], 16), int(p[0], 16) + int(p[1], 16)
    raise AssertionError("no main in testfw_irqoff.elf")


def test_longest_stretch_to_the_cycle():
    """1000 delay cycles between cli and sei: the stretch is those plus the sei (1 cycle), from the
    instruction after the cli; each read starts the figure again."""
    br = BridgeClient(BridgeConfig(elf=FW, extra_args=("--irq-off",)))
    try:
        br.run(20_000)
        cycles, pc = br.irq_off()
        lo, hi = _main_range()
        assert cycles == 1001 and lo < pc < hi
        assert br.irq_off() == (0, 0)          # nothing ran since the read
        br.run(40_000)
        assert br.irq_off()[0] == 1001
    finally:
        br.close()


def test_without_the_flag_nothing_is_tracked():
    br = BridgeClient(BridgeConfig(elf=FW))
    try:
        br.run(20_000)
        assert br.irq_off() == (0, 0)
    finally:
        br.close()
