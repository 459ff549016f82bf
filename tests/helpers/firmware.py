"""Shared helpers of the firmware tests: build the firmware, drive the host binary over its pty.

No tests here; the test_firmware_*.py files import these (pytest puts tests/ on sys.path).
"""
from __future__ import annotations

import contextlib
import ctypes
import importlib.util
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from helpers.waits import wait_s

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "build"
PYTHON = ROOT / ".venv" / "bin" / "python"
DIALECT_XML = ROOT / "hil" / "dialect" / "mecanum_hil.xml"
AVR_ELF = BUILD / "avr" / "mecanum_hil.elf"
HOST_BIN = BUILD / "host" / "mecanum_hil_host"
HOST_LIB = BUILD / "host" / "libmecanum_core.so"
if str(ROOT) not in sys.path:  # plant/ and hil/ import from the checkout even if not pip-installed
    sys.path.insert(0, str(ROOT))
RIG_SYSID, RIG_COMPID = 255, 190
REPLY_TIMEOUT_S = wait_s(30.0)  # a safety net against hangs, not a speed requirement (scaled in helpers.waits)


class FirmwareTestError(AssertionError):
    """The firmware under test misbehaved (no reply, wrong banner, failed build)."""


def build_firmware(build: Path = BUILD, *targets: str, extra: tuple[str, ...] = ()) -> None:
    """Run the firmware Makefile for targets into build (make is a no-op when up to date)."""
    python = PYTHON if PYTHON.exists() else Path(sys.executable)
    cmd = ["make", "-s", "-C", str(ROOT / "firmware"), f"BUILD={build}", f"PYTHON={python}",
           *extra, *(targets or ("avr", "host"))]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise FirmwareTestError(f"firmware build failed ({' '.join(cmd)}):\n{proc.stdout}\n{proc.stderr}")


def load_dialect(out_dir: Path | None = None) -> ModuleType:
    """The generated Python dialect module (hil.dialect generates it from the XML, once)."""
    from hil import dialect

    return dialect.load()


@dataclass
class HostFirmware:
    """A running mecanum_hil_host and a pymavlink connection to its pty."""

    proc: subprocess.Popen
    port: object
    mav: object
    pending: list

    @classmethod
    def start(cls, dialect: ModuleType, clock: str = "monotonic", binary: Path = HOST_BIN) -> "HostFirmware":
        """Launch the binary, read its 'PTY <path>' line and open that path with pyserial."""
        import serial

        proc = subprocess.Popen([str(binary), "--clock", clock], stdout=subprocess.PIPE, text=True)
        line = proc.stdout.readline().strip()
        if not line.startswith("PTY /"):
            proc.kill()
            raise FirmwareTestError(f"host firmware printed {line!r}, expected 'PTY <slave path>'")
        port = serial.Serial(line.split(" ", 1)[1], timeout=0.05)
        mav = dialect.MAVLink(port, srcSystem=RIG_SYSID, srcComponent=RIG_COMPID)
        mav.robust_parsing = True
        return cls(proc, port, mav, [])

    def messages(self, duration_s: float) -> list:
        """Everything that arrives during duration_s (plus what was already parsed)."""
        end = time.monotonic() + duration_s
        out, self.pending = self.pending, []
        while time.monotonic() < end:
            data = self.port.read(4096)
            if data:
                out.extend(m for m in (self.mav.parse_buffer(data) or []) if m.get_type() != "BAD_DATA")
        return out

    def until(self, msg_type: str, predicate=lambda m: True, timeout_s: float = REPLY_TIMEOUT_S) -> tuple[list, object]:
        """(every message that came before it, the first message of msg_type satisfying predicate); what came
        after it is kept for later. The firmware answers its input in order, so a reply to anything sent
        before the awaited request is in the first list: a negative check bounded by an answer, not a clock."""
        end = time.monotonic() + timeout_s
        before = []
        while time.monotonic() < end:
            for i, m in enumerate(self.pending):
                if m.get_type() == msg_type and predicate(m):
                    self.pending = self.pending[i + 1:]
                    return before, m
                before.append(m)
            self.pending = []
            data = self.port.read(4096)
            if data:
                self.pending = [m for m in (self.mav.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]
        self.pending = before
        raise FirmwareTestError(f"no {msg_type} from the firmware within {timeout_s} s")

    def wait_for(self, msg_type: str, predicate=lambda m: True, timeout_s: float = REPLY_TIMEOUT_S):
        """The first message of msg_type satisfying predicate; other messages are kept for later."""
        before, msg = self.until(msg_type, predicate, timeout_s)
        self.pending = before + self.pending
        return msg

    def drain(self) -> None:
        """Forget buffered and pending input."""
        self.pending = []
        self.port.reset_input_buffer()

    def close(self) -> int:
        """Close the pty (the firmware exits 0 on hang-up) and return its exit code."""
        self.port.close()
        try:
            return self.proc.wait(timeout=REPLY_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=60)
            raise FirmwareTestError("host firmware did not exit after the pty was closed")


def sensor_frame_args(time_us: int, enc=(0, 0, 0, 0), desired_pos=(0.0, 0.0, 0.0), desired_vel=(0.0, 0.0, 0.0),
                      desired_acc=(0.0, 0.0, 0.0), gyro_z: int = 0, heading: int = 0) -> tuple:
    """Positional arguments of mav.hil_sensor_frame_send."""
    return (time_us, list(desired_pos), list(desired_vel), list(desired_acc), list(enc), [0, 0, 4096], gyro_z, heading)


F3 = ctypes.c_float * 3
F4 = ctypes.c_float * 4
I4 = ctypes.c_int32 * 4
S3 = ctypes.c_int16 * 3
U6 = ctypes.c_uint16 * 6
D4 = ctypes.c_int16 * 4


def core_step(core: ctypes.CDLL, f: dict) -> tuple[list[float], int]:
    """One mh_step on a HIL_SENSOR_FRAME dict (the reference pipeline's frame): (torques, status)."""
    torque, status = F4(), ctypes.c_uint8()
    core.mh_step(f["time_us"], F3(*f["desired_pos"]), F3(*f["desired_vel"]), F3(*f["desired_acc"]), I4(*f["enc"]),
                 S3(*f["acc"]), f["gyro_z"], f["heading"], torque, ctypes.byref(status))
    return list(torque), status.value


def core_state(core: ctypes.CDLL) -> tuple[list[float], ...]:
    """mh_state: (est_pos, est_vel, lambda_hat, tau_bar, s), each three floats."""
    out = F3(), F3(), F3(), F3(), F3()
    core.mh_state(*out)
    return tuple(list(v) for v in out)


def load_core(path: Path = HOST_LIB) -> ctypes.CDLL:
    """Load libmecanum_core.so with the PIPELINE.md C API signatures declared."""
    lib = ctypes.CDLL(str(path))
    lib.mh_init.argtypes = []
    lib.mh_reset.argtypes = [F3]
    lib.mh_set_param.argtypes = [ctypes.c_char_p, ctypes.c_float]
    lib.mh_set_param.restype = ctypes.c_int
    lib.mh_set_ranges.argtypes = [ctypes.c_uint32, U6]
    lib.mh_step.argtypes = [ctypes.c_uint32, F3, F3, F3, I4, S3, ctypes.c_int16, ctypes.c_int16, F4,
                            ctypes.POINTER(ctypes.c_uint8)]
    lib.mh_state.argtypes = [F3, F3, F3, F3, F3]
    lib.mh_control.argtypes = [F3, F3, F3, F3, F3, F4, F3]
    lib.mh_set_battery.argtypes = [ctypes.c_uint16]
    lib.mh_duty.argtypes = [D4]
    lib.mh_motor_duty.argtypes = [ctypes.c_float, ctypes.c_int32, ctypes.c_uint16]
    lib.mh_motor_duty.restype = ctypes.c_int16
    return lib


def core_duty(core: ctypes.CDLL) -> list[int]:
    """mh_duty: the last step's four PWM duty counts (HIL_ACTUATOR.duty)."""
    out = D4()
    core.mh_duty(out)
    return list(out)



@contextlib.contextmanager
def booted_avr(boot_ns: int = 50_000_000):
    """The AVR build (built first) under the simavr bridge, run past its boot: (link, encoder, decoder)."""
    build_firmware()
    from hil.link import SimavrLink
    from hil.protocol import FrameDecoder, FrameEncoder

    with SimavrLink(str(AVR_ELF)) as link:
        link.advance_to(boot_ns)
        yield link, FrameEncoder(), FrameDecoder()


VARIANT_ELF = {"avr": Path("avr") / "mecanum_hil.elf", "robot": Path("robot") / "mecanum_hil_robot.elf"}


def build_variants(variants: dict[str, list[str]], root: Path = ROOT, target: str = "avr") -> dict[str, Path]:
    """Build firmware variants (name -> make arguments, e.g. ["EXTRA_DEFS=-DMH_FAULT_SLOW_STEP=600"]) in
    parallel into build/variants/NAME, incrementally; the ELF of each (target avr, or robot: the robot board's
    build). A failed build fails the test."""
    import pytest

    procs = {}
    for name, args in variants.items():
        build = root / "build" / "variants" / name
        procs[name] = (build, subprocess.Popen(
            ["make", "--no-print-directory", "-C", str(root / "firmware"), f"BUILD={build}",
             f"PYTHON={root / '.venv' / 'bin' / 'python'}", *args, target],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
    elfs = {}
    for name, (build, proc) in procs.items():
        out, _ = proc.communicate(timeout=600)
        if proc.returncode != 0:
            pytest.fail(f"building firmware variant {name} failed:\n{out[-2000:]}")
        elfs[name] = build / VARIANT_ELF[target]
    return elfs
