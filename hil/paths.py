"""Where the rig finds what the build makes: one place for every default path and build product.

Found relative to this package (not the working directory), so the rig works from any folder of the
checkout. Every module that needs a build product imports it from here.
"""

from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
BUILD_DIR = REPO_ROOT / "build"
FIRMWARE_ELF = BUILD_DIR / "avr" / "mecanum_hil.elf"           # the AVR build (simavr, check, replay)
ROBOT_ELF = BUILD_DIR / "robot" / "mecanum_hil_robot.elf"       # the robot board's build (drivers on pins: --io pins)
FIRMWARE_HEX = BUILD_DIR / "avr" / "mecanum_hil.hex"           # what hil flash programs into a board
HOST_BINARY = BUILD_DIR / "host" / "mecanum_hil_host"          # the host build on a pty
BRIDGE_BINARY = BUILD_DIR / "tools" / "simavr_bridge"          # the lockstep simavr runner
VIRTUAL_MEGA_BINARY = BUILD_DIR / "tools" / "virtual_mega"     # hil board virtual
VIRTUAL_MEGA_FLASH = BUILD_DIR / "virtual_mega" / "flash.img"  # its persistent flash image
GENERATED_PYTHON = BUILD_DIR / "gen" / "python"                # mavgen's Python module of the dialect
TEST_FIRMWARE_DIR = BUILD_DIR / "tools"                        # the bridge's small test firmwares
BRIDGE_SOURCE = REPO_ROOT / "tools" / "simavr_bridge"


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
