"""Bad input to 'python -m hil': exit code 2, one line on stderr naming the problem and the fix, no traceback.

Every case runs the real command line in a subprocess under a timeout. argparse's own errors
print the usage too; for those the last line is the one that names the problem.
"""

from __future__ import annotations

import fcntl
import os
import pty
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from conftest import ROOT

PY = sys.executable
TIMEOUT = 60


def hil(*args, timeout=TIMEOUT, **kw):
    return subprocess.run([PY, "-m", "hil", *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout, **kw)


def assert_one_line_error(done, *words, code=2, argparse_error=False):
    lines = done.stderr.strip().splitlines()
    assert done.returncode == code, done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    line = lines[-1] if argparse_error else (lines[0] if len(lines) == 1 else None)
    assert line is not None, f"expected exactly one line on stderr, got: {done.stderr!r}"
    assert "error" in line
    for w in words:
        assert w.lower() in line.lower(), line
    return line


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad")
    (d / "text.elf").write_text("not an elf\n")
    (d / "empty.mcap").write_bytes(b"")
    (d / "text.mcap").write_text("hello, not a recording\n" * 10)
    src = d / "tiny.c"
    src.write_text("int main(void) { for (;;) {} }\n")
    subprocess.run(["avr-gcc", "-mmcu=atmega328p", "-Os", "-o", str(d / "m328.elf"), str(src)], check=True,
                   capture_output=True, timeout=60)
    rec = d / "good.mcap"
    done = hil("run", "--profile", "paper", "--target", "sim", "--duration", "0.5", "--quiet", "--record", str(rec))
    assert done.returncode == 0, done.stderr
    data = rec.read_bytes()
    (d / "cut.mcap").write_bytes(data[: len(data) // 2])
    return d


CLI_CASES = {
    # name: (args, words the error line must hold, argparse error?)
    "firmware-not-avr": (["run", "--firmware", "/bin/true"], ["/bin/true"], False),
    "firmware-missing": (["run", "--firmware", "/nonexistent/fw.elf"], ["not found", "make"], False),
    "firmware-text": (["run", "--firmware", "{d}/text.elf"], ["text.elf"], False),
    "firmware-wrong-mcu": (["run", "--firmware", "{d}/m328.elf"], ["m328.elf", "avr5", "-mmcu=atmega2560"], False),
    "host-binary-missing": (["run", "--target", "host", "--host-binary", "/nonexistent/host"], ["not found"], False),
    "port-absent": (["run", "--target", "/dev/ttyNOPE9", "--no-reset"], ["does not exist", "hil ports"], False),
    "unknown-scenario": (["run", "--scenario", "moon"], ["moon"], True),
    "unknown-controller": (["run", "--controller", "pid"], ["pid"], True),
    "rate-zero": (["run", "--rate", "0"], ["--rate", "positive"], True),
    "rate-too-high": (["run", "--rate", "1e6"], ["--rate", "out of range"], False),
    "uncertainty-2": (["run", "--uncertainty", "2"], ["--uncertainty", "[0, 0.9]"], False),
    "duration-negative": (["run", "--duration", "-1"], ["--duration"], True),
    "baud-zero": (["run", "--baud", "0"], ["--baud", "250000"], False),
    "param-out-of-range": (["run", "--param", "BETA=-1"], ["BETA", "range"], False),
    "param-unknown": (["run", "--param", "NOPE=1"], ["NOPE", "known ones"], False),
    "param-not-assignment": (["run", "--param", "BETA"], ["NAME=VALUE"], False),
    "param-not-number": (["run", "--param", "BETA=fast"], ["not a number"], False),
    "fault-unknown": (["run", "--fault", "corupt=1e-3"], ["corupt", "--fault help"], False),
    "fault-no-start": (["run", "--fault", "stall=500ms"], ["start time", "stall=500ms@5s"], False),
    "fault-bad-rate": (["run", "--fault", "drop=1.5"], ["out of range", "[0, 1]"], False),
    "record-disk-full": (["run", "--duration", "2", "--record", "/dev/full"], ["/dev/full"], False),
    "info-missing": (["info", "/nonexistent/x.mcap"], ["x.mcap"], False),
    "info-empty": (["info", "{d}/empty.mcap"], ["empty.mcap"], False),
    "info-not-mcap": (["info", "{d}/text.mcap"], ["text.mcap"], False),
    "unknown-command": (["fly"], ["fly"], True),
    "seed-not-int": (["run", "--seed", "x"], ["--seed"], True),
}


@pytest.fixture(scope="module")
def cli_results(files):
    """All plain CLI cases at once (in parallel: each is a fresh interpreter)."""
    def clean(item):
        name, (args, w, a) = item
        return name, hil(*[x.format(d=files) for x in args] + (["--quiet"] if args[0] == "run" else []))

    with ThreadPoolExecutor(max_workers=4) as pool:
        return dict(pool.map(clean, CLI_CASES.items()))


@pytest.mark.parametrize("name", list(CLI_CASES))
def test_cli_bad_input(cli_results, name):
    _, words, argparse_error = CLI_CASES[name]
    line = assert_one_line_error(cli_results[name], *words, argparse_error=argparse_error)
    print(f"{name}: {line}")


def test_truncated_recording_is_read_with_a_note(files):
    done = hil("info", str(files / "cut.mcap"))
    assert done.returncode == 0 and "Traceback" not in done.stderr
    assert "truncated" in done.stdout.lower()


def test_debug_shows_the_traceback():
    done = hil("--debug", "run", "--uncertainty", "2")
    assert done.returncode != 0 and "Traceback" in done.stderr and "ConfigError" in done.stderr


def test_fault_help_lists_the_kinds():
    done = hil("run", "--fault", "help")
    assert done.returncode == 0 and "stall=500ms@5s" in done.stdout and "rx-corrupt" in done.stdout


class Pty:
    """A real pseudo-terminal pair; the slave path is what the rig opens."""

    def __init__(self):
        self.master, self.slave = pty.openpty()
        self.path = os.ttyname(self.slave)

    def close(self):
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass


@pytest.fixture
def a_pty():
    p = Pty()
    yield p
    p.close()


def test_silent_port_times_out_with_a_hint(a_pty):
    t0 = time.monotonic()
    done = hil("run", "--target", a_pty.path, "--no-reset", "--timeout", "0.5", "--quiet")
    line = assert_one_line_error(done, "HEARTBEAT", "--baud")
    print(f"silent port ({time.monotonic() - t0:.1f} s): {line}")


def test_busy_port_is_named(a_pty):
    fd = os.open(a_pty.path, os.O_RDWR | os.O_NOCTTY)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)       # what pyserial's exclusive=True takes
    try:
        done = hil("run", "--target", a_pty.path, "--no-reset", "--timeout", "0.5", "--quiet")
    finally:
        os.close(fd)
    assert_one_line_error(done, "busy", "close")


def test_permission_denied_is_named(a_pty):
    # root opens anything: run the rig without CAP_DAC_OVERRIDE (setpriv) so chmod 000 really denies
    os.chmod(a_pty.path, 0)
    prefix = ["setpriv", "--bounding-set=-dac_override,-dac_read_search"] if os.geteuid() == 0 else []
    done = subprocess.run([*prefix, PY, "-m", "hil", "run", "--target", a_pty.path, "--no-reset", "--timeout", "0.5",
                           "--quiet"], cwd=ROOT, capture_output=True, text=True, timeout=TIMEOUT)
    assert_one_line_error(done, "permission denied", "dialout")


def fake_firmware(master_fd, stop, dialect_hash):
    """A tiny firmware on a pty: HEARTBEATs, and HIL_FIRMWARE_INFO with the given hash to each rig HEARTBEAT."""
    from hil import dialect

    mod = dialect.load()
    mav = dialect.codec(1, 1)

    class Out:
        def write(self, b):
            os.write(master_fd, b)
    mav.file = Out()
    next_hb = 0.0
    while not stop.is_set():
        if time.monotonic() >= next_hb:
            mav.send(mod.MAVLink_heartbeat_message(2, 0, 0, 1, 4, 3))
            next_hb = time.monotonic() + 0.2
        import select
        r, _, _ = select.select([master_fd], [], [], 0.02)
        if r:
            try:
                data = os.read(master_fd, 512)
            except OSError:
                return
            for m in mav.parse_buffer(data) or ():
                if m.get_type() == "HEARTBEAT":
                    mav.send(mod.MAVLink_hil_firmware_info_message(100, dialect_hash, 1, 16000000, 0, 20, b"fake"))


def test_wrong_dialect_hash_is_named(a_pty):
    stop = threading.Event()
    th = threading.Thread(target=fake_firmware, args=(a_pty.master, stop, 0xDEADBEEF), daemon=True)
    th.start()
    try:
        # --timeout bounds the handshake: 2 s of wall time was missed at load 15; the error comes at the answer
        done = hil("run", "--target", a_pty.path, "--no-reset", "--timeout", "30", "--quiet")
    finally:
        stop.set()
        th.join(5)
    assert_one_line_error(done, "0xdeadbeef", "rebuild")
