"""The robot board's driver tests' rig: tests/firmware/programs/pin_rig.c (libsimavr, built here) running
build/robot/robot_drivers.elf, driven by line commands. No tests here."""
from __future__ import annotations

import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from helpers.firmware import BUILD, ROOT, FirmwareTestError, build_firmware

PROGRAMS = ROOT / "tests" / "firmware" / "programs"
DRIVERS_ELF = BUILD / "robot" / "robot_drivers.elf"
F_CPU = 16_000_000
CMD_READ, CMD_PWM = 1, 2


def build_pin_rig(out_dir: Path) -> Path:
    """Compile pin_rig.c against libsimavr into out_dir; build the drivers' test ELF."""
    build_firmware(BUILD, "robot-drivers")
    exe = out_dir / "pin_rig"
    flags = subprocess.run(["pkg-config", "--cflags", "--libs", "simavr"], capture_output=True, text=True,
                           check=True, timeout=120).stdout.split()
    proc = subprocess.run(["cc", "-O2", "-Wall", "-o", str(exe), str(PROGRAMS / "pin_rig.c"), *flags, "-lelf"],
                          capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise FirmwareTestError(f"pin_rig did not build:\n{proc.stderr}")
    return exe


def symbols(elf: Path) -> dict[str, int]:
    """Data-space addresses of the ELF's SRAM symbols (avr-nm, 0x800000 stripped)."""
    out = subprocess.run([shutil.which("avr-nm") or "avr-nm", str(elf)], capture_output=True, text=True,
                         check=True, timeout=120).stdout
    syms = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3 and int(parts[0], 16) >= 0x800000:
            syms[parts[2]] = int(parts[0], 16) - 0x800000
    return syms


@dataclass
class RigRun:
    """What one script printed: events and the answers to its peeks, in order."""
    lines: list[str]
    peeks: list[bytes] = field(default_factory=list)
    cycle: int = 0
    slept: int = 0
    stats: list[tuple[int, int, int]] = field(default_factory=list)

    def events(self, kind: str) -> list[list[str]]:
        return [ln.split()[1:] for ln in self.lines if ln.split()[0] == kind]


class PinRig:
    """Builds one script of commands, runs it, returns the RigRun."""

    def __init__(self, exe: Path, elf: Path = DRIVERS_ELF):
        self.exe, self.elf = exe, elf
        self.sym = symbols(elf)
        self.cmds: list[str] = []

    def ev(self, cycle: int, port: str, bit: int, value: int) -> None:
        self.cmds.append(f"ev {cycle} {port} {bit} {value}")

    def ranger(self, i: int, delay: int, width: int) -> None:
        self.cmds.append(f"ranger {i} {delay} {width}")

    def imu_regs(self, reg: int, data: bytes) -> None:
        self.cmds.append(f"imu_reg {reg} {data.hex()}")

    def imu_nak(self, on: bool) -> None:
        self.cmds.append(f"imu_nak {int(on)}")

    def adc(self, ch: int, mv: int) -> None:
        self.cmds.append(f"adc {ch} {mv}")

    def run(self, cycle: int) -> None:
        self.cmds.append(f"run {cycle}")

    def stats(self, reset: bool = False) -> None:
        """stats_reset, or stats (answered as RigRun.stats: awake cycles, longest interrupts-off stretch)."""
        self.cmds.append("stats_reset" if reset else "stats")

    def poke(self, name: str, data: bytes, offset: int = 0) -> None:
        self.cmds.append(f"poke {self.sym[name] + offset} {data.hex()}")

    def peek(self, name_or_addr, n: int) -> None:
        addr = self.sym[name_or_addr] if isinstance(name_or_addr, str) else name_or_addr
        self.cmds.append(f"peek {addr} {n}")

    def command(self, cmd: int, seq: int, at: int, wait: int = 80_000) -> None:
        """Ask the test program for cmd at cycle at; it runs on its next wake (<= 65,536 cycles)."""
        self.run(at)
        self.poke("t_cmd", bytes([cmd]))
        self.poke("t_seq", bytes([seq & 0xFF]))
        self.run(at + wait)

    def go(self, timeout: float = 300.0) -> RigRun:
        script = "\n".join(self.cmds + ["quit"]) + "\n"
        proc = subprocess.run([str(self.exe), str(self.elf)], input=script, capture_output=True, text=True,
                              timeout=timeout)
        if proc.returncode != 0:
            raise FirmwareTestError(f"pin_rig exit {proc.returncode}: {proc.stderr[-2000:]}")
        lines = [ln for ln in proc.stdout.splitlines() if ln and not ln.startswith("Loaded")]
        res = RigRun(lines)
        for ln in lines:
            if ln.startswith("peek "):
                res.peeks.append(bytes.fromhex(ln[5:]) if len(ln) > 5 else b"")
            elif ln.startswith("at "):
                _, c, s = ln.split()
                res.cycle, res.slept = int(c), int(s)
            elif ln.startswith("stats "):
                _, aw, mx, pc = ln.split()
                res.stats.append((int(aw), int(mx), int(pc, 16)))
            elif ln.startswith("crashed"):
                raise FirmwareTestError(f"the AVR crashed: {ln}")
        return res
