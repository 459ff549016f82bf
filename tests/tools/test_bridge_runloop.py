"""The bridge's run loop (avr_run_one running on to the next cycle timer) is bit-identical to one
instruction per avr_run: every run reply of a long real-firmware session is the same.

The rig-to-firmware bytes of the first 10 s (1,000 control periods) of the rect AH2 golden recording are queued at their recorded
emulated times into two bridges, the default one and one started with ``--per-instruction`` (the
loop as it was: ``avr_run`` executes exactly one instruction), and every reply is compared: the
cycle reached, the MCU state, the RX bytes still queued, the sleep counter, every transmitted byte
and its cycle stamp. Set SIMAVR_BRIDGE_REFERENCE to an older bridge binary to compare against it
instead of ``--per-instruction``.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from hil.bench.bridge_replay import recorded_tx, replay_runs
from hil.link.bridge import BridgeClient, BridgeConfig
from hil.paths import BRIDGE_BINARY, FIRMWARE_ELF, REPO_ROOT, make_bridge

GOLDEN = REPO_ROOT / "recordings" / "golden" / "rect-ah2.mcap"
NS_PER_S = 1_000_000_000
TAIL_CYCLES = 320_000          # 20 ms after the last frame: its reply is complete
SESSION_NS = 10 * NS_PER_S     # the part of the recording replayed


def replay(bridge: BridgeClient, tx: list[tuple[int, bytes]]) -> list[tuple]:
    """Every run reply of the session, as tuples."""
    return [(r.cycle, r.state, r.tx_queued, r.sleep_cycles, r.rx, r.rx_cycles)
            for r in replay_runs(bridge, tx, TAIL_CYCLES)]


@pytest.fixture(scope="module")
def session_tx():
    make_bridge()
    if not FIRMWARE_ELF.exists():
        pytest.fail(f"{FIRMWARE_ELF} is missing: run make build")
    return recorded_tx(GOLDEN, SESSION_NS)


def test_run_loop_matches_one_instruction_per_run(session_tx):
    reference = os.environ.get("SIMAVR_BRIDGE_REFERENCE")
    ref_cfg = (BridgeConfig(elf=FIRMWARE_ELF, bridge=Path(reference)) if reference else
               BridgeConfig(elf=FIRMWARE_ELF, bridge=BRIDGE_BINARY, extra_args=("--per-instruction",)))
    runs = {}
    for name, cfg in (("fast", BridgeConfig(elf=FIRMWARE_ELF, bridge=BRIDGE_BINARY)), ("reference", ref_cfg)):
        br = BridgeClient(cfg)
        try:
            runs[name] = replay(br, session_tx)
        finally:
            br.close()
    fast, ref = runs["fast"], runs["reference"]
    assert len(fast) == len(ref)
    sent = sum(len(r[4]) for r in ref)
    assert sent > 40_000 and all(r[1] in ("running", "sleeping") for r in ref)  # the firmware ran and answered
    for i, (a, b) in enumerate(zip(fast, ref)):
        assert a == b, f"run reply {i} differs: cycle {a[0]} vs {b[0]}, sleep {a[3]} vs {b[3]}, {len(a[4])} vs {len(b[4])} bytes"
