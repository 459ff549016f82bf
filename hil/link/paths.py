"""Default locations of build products, found relative to this package (not the cwd)."""

from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
BUILD_DIR = REPO_ROOT / "build"
BRIDGE_BINARY = BUILD_DIR / "tools" / "simavr_bridge"
FIRMWARE_ELF = BUILD_DIR / "avr" / "mecanum_hil.elf"
HOST_BINARY = BUILD_DIR / "host" / "mecanum_hil_host"
BRIDGE_SOURCE = REPO_ROOT / "tools" / "simavr_bridge"
TEST_FIRMWARE_DIR = BUILD_DIR / "tools"


def make_bridge() -> Path:
    """Build (or bring up to date) the bridge and its test firmware; returns the bridge path.

    For tests and benchmarks; raises RuntimeError with make's output when the build fails.
    """
    import subprocess

    done = subprocess.run(["make", "-s", "-C", str(BRIDGE_SOURCE), f"BUILD={BUILD_DIR}"],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"building tools/simavr_bridge failed: {(done.stderr or done.stdout).strip()[-500:]}")
    return BRIDGE_BINARY
