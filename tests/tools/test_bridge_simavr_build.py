"""The bridge on simavr built from source (-O3, LTO; tools/build_simavr.sh) is bit-identical to the same
bridge on Debian's libsimavr: every run reply of long real-firmware sessions, and the cycles spent at every
flash address.

The rig-to-firmware bytes of whole golden recordings (20 s, 2,000 control periods each) are queued at their
recorded emulated times into build/tools/simavr_bridge (the source build) and build/tools/simavr_bridge-debian
(Debian's shared libsimavr), as tests/tools/test_bridge_runloop.py does, and every reply is compared: cycle
reached, MCU state, RX bytes still queued, sleep counter, every transmitted byte and its cycle stamp.
When the set-up fell back to Debian's libsimavr there is only one build: that is a failure naming the
set-up's reason (build/simavr/failed; the fallback is kept until the key changes, so it is never retried
silently), unless HIL_SIMAVR_DEBIAN_ONLY=1 says that machine is meant to run on Debian's library alone.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from hil.bench.bridge_replay import recorded_tx, replay_runs
from hil.link.bridge import BridgeClient, BridgeConfig
from hil.paths import BRIDGE_BINARY, FIRMWARE_ELF, REPO_ROOT, make_bridge

GOLDEN = REPO_ROOT / "recordings" / "golden"
BRIDGE_DEBIAN = BRIDGE_BINARY.with_name("simavr_bridge-debian")
NS_PER_S = 1_000_000_000
TAIL_CYCLES = 320_000          # 20 ms after the last frame: its reply is complete
PROFILE_NS = 2 * NS_PER_S      # the part replayed with --profile (one instruction per avr_run: slower)


def version(binary: Path) -> str:
    return subprocess.run([str(binary), "--version"], capture_output=True, text=True, check=True, timeout=120).stdout.strip()


def replay(cfg: BridgeConfig, tx: list[tuple[int, bytes]]) -> list[tuple]:
    """Every run reply of the session, as tuples."""
    bridge = BridgeClient(cfg)
    try:
        return [(r.cycle, r.state, r.tx_queued, r.sleep_cycles, r.rx, r.rx_cycles)
                for r in replay_runs(bridge, tx, TAIL_CYCLES)]
    finally:
        bridge.close()


@pytest.fixture(scope="module")
def bridges():
    """(source build, Debian build); a failure when the set-up linked Debian's libsimavr (no source build)."""
    make_bridge()
    if not FIRMWARE_ELF.exists():
        pytest.fail(f"{FIRMWARE_ELF} is missing: run make build")
    if "built from its Debian source package" not in version(BRIDGE_BINARY):
        failed = REPO_ROOT / "build" / "simavr" / "failed"
        why = failed.read_text().strip().splitlines()[-1] if failed.exists() else "no build/simavr/failed"
        problem = f"the bridge links Debian's libsimavr ({version(BRIDGE_BINARY)}): no source build to compare"
        if os.environ.get("HIL_SIMAVR_DEBIAN_ONLY") == "1":
            pytest.skip(f"{problem} (HIL_SIMAVR_DEBIAN_ONLY=1)")
        pytest.fail(f"{problem}; the set-up said: {why}. Retry with 'rm -r build/simavr && make build', "
                    "or set HIL_SIMAVR_DEBIAN_ONLY=1 on a machine meant to run Debian's library alone")
    return BRIDGE_BINARY, BRIDGE_DEBIAN


def test_the_two_bridges_link_different_libraries(bridges):
    own, debian = bridges
    linked = {b: subprocess.run(["ldd", str(b)], capture_output=True, text=True, check=True, timeout=120).stdout
              for b in bridges}
    assert "libsimavr.so" not in linked[own]         # static: the source build
    assert "libsimavr.so" in linked[debian]
    assert "-O3" in version(own) and "-flto" in version(own)
    assert "from the Debian package (shared)" in version(debian)


@pytest.mark.parametrize("golden", ["rect-ah2", "field-ah2"])
def test_source_build_replies_match_debian_on_a_whole_golden_session(bridges, golden):
    own, debian = bridges
    tx = recorded_tx(GOLDEN / f"{golden}.mcap")
    a = replay(BridgeConfig(elf=FIRMWARE_ELF, bridge=own), tx)
    b = replay(BridgeConfig(elf=FIRMWARE_ELF, bridge=debian), tx)
    assert len(a) == len(b) > 1_900
    sent = sum(len(r[4]) for r in b)
    assert sent > 80_000 and all(r[1] in ("running", "sleeping") for r in b)   # the firmware ran and answered
    assert b[-1][0] > 20 * 16_000_000 and 0 < b[-1][3] < b[-1][0]                # 20 s emulated, awake and asleep
    for i, (x, y) in enumerate(zip(a, b)):
        assert x == y, f"run reply {i} differs: cycle {x[0]} vs {y[0]}, sleep {x[3]} vs {y[3]}, {len(x[4])} vs {len(y[4])} bytes"


def test_source_build_spends_the_same_cycles_at_every_address(bridges, tmp_path):
    """--profile (cycles per flash address, sleep taken out) over 2 s of the rect golden: equal line for line."""
    tx = recorded_tx(GOLDEN / "rect-ah2.mcap", PROFILE_NS)
    profiles = []
    for name, binary in zip(("own", "debian"), bridges):
        out = tmp_path / f"{name}.txt"
        replay(BridgeConfig(elf=FIRMWARE_ELF, bridge=binary, extra_args=("--profile", str(out))), tx)
        profiles.append(out.read_text().splitlines())
    own, debian = profiles
    assert len(debian) > 1_000 and debian[0].startswith("sleep ") and int(debian[0].split()[1]) > 0
    assert own == debian
