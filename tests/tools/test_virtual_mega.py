"""The virtual Arduino Mega (tools/virtual_mega): a real simavr board with the stock bootloader on
a real pty, driven by the real hil commands, avrdude and pyserial's RFC 2217 client.

Each test starts its own board with its own registry and flash image; sessions are short
(1-2 s of real time, the boot delay before them).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import serial

from hil.board import VirtualBoard, VirtualBoardConfig, write_image
from hil.board.image import BOOT_START, hex_bytes
from hil.record.info import info

from conftest import BUILD, ROOT, require
from helpers.waits import wait_s

FIRMWARE_HEX = BUILD / "avr" / "mecanum_hil.hex"
SLOW_READER_HEX = BUILD / "tools" / "testfw_slow_reader.hex"
RXSTAMP_HEX = BUILD / "tools" / "testfw_rxstamp.hex"
TXSTAMP_HEX = BUILD / "tools" / "testfw_tx_stamp.hex"
BYTE_CYCLES_500K = 10 * 32      # 8N1 at 500000 baud with U2X: 10 bits of 32 cycles


@pytest.fixture
def board_dir(tmp_path, monkeypatch):
    reg = tmp_path / "boards"
    monkeypatch.setenv("HIL_BOARD_DIR", str(reg))
    return reg


@pytest.fixture
def make_board(tmp_path, board_dir):
    """Starts a board with ``hex_path`` programmed into a fresh image (or an erased one)."""
    require(BUILD / "tools" / "virtual_mega")
    boards = []

    def make(hex_path: Path | None = FIRMWARE_HEX, free_run: bool = False, link: bool = False) -> VirtualBoard:
        image = tmp_path / f"flash{len(boards)}.img"
        if hex_path is not None:
            write_image(image, require(hex_path))
        cfg = VirtualBoardConfig(flash=image, free_run=free_run, registry=board_dir, log=tmp_path / "board.log",
                                 link=tmp_path / f"mega{len(boards)}" if link else None)
        board = VirtualBoard(cfg).start()
        boards.append(board)
        return board

    yield make
    for b in boards:
        b.stop()


# real time on a machine shared with other jobs: tests of flashing, boot and transport open the real-time
# criteria (a late deadline is the machine's load, not what they test) and judge the rest of the verdict
REALTIME_OPEN = ("--max-deadline-miss-fraction", "1", "--min-reply-fraction", "0.5")


def hil(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "hil", *args], capture_output=True, text=True,
                          timeout=wait_s(timeout), cwd=ROOT)


def board_log(tmp_path) -> str:
    return (tmp_path / "board.log").read_text()


# ------------------------------------------------------------------ the board itself

def test_hil_ports_lists_the_running_board_as_virtual(make_board):
    board = make_board(link=True)
    r = hil("ports", "--json")
    assert r.returncode == 0, r.stderr
    rows = [p for p in json.loads(r.stdout) if p["kind"] == "virtual"]
    assert [p["device"] for p in rows] == [board.port] and rows[0]["link"] == board.device
    table = hil("ports").stdout
    assert f"v {board.port} " in table and "Arduino Mega 2560 (virtual)" in table    # the mark apart from the device
    board.stop()
    assert not [p for p in json.loads(hil("ports", "--json").stdout) if p["kind"] == "virtual"]


def test_the_board_boots_the_application_through_the_bootloader(make_board):
    board = make_board(free_run=True)
    st = board.wait_status(lambda s: s["mode"] == "application")
    assert st["uart_baud"] == 500000 and st["ubrr0"] == 3 and st["u2x0"] == 1
    erased = make_board(hex_path=None, free_run=True)    # nothing at 0: the bootloader waits forever
    time.sleep(0.5)
    assert erased.status()["mode"] == "bootloader"


def test_opening_the_port_resets_the_board_even_briefly(make_board):
    board = make_board(free_run=True)
    board.wait_status(lambda s: s["mode"] == "application")
    os.close(os.open(board.port, os.O_RDWR | os.O_NOCTTY))   # open and close at once, as a port probe does
    st = board.wait_status(lambda s: s["resets"] == 1)
    assert st["last_reset"] == "port opened"


def test_hil_board_virtual_starts_serves_rfc2217_and_stops_cleanly(board_dir, tmp_path):
    require(BUILD / "tools" / "virtual_mega")
    image = tmp_path / "cli.img"
    proc = subprocess.Popen([sys.executable, "-m", "hil", "board", "virtual", "--flash", str(image), "--load",
                             str(require(FIRMWARE_HEX)), "--free-run", "--rfc2217", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        lines = [proc.stdout.readline() for _ in range(4)]
        assert lines[0].startswith("virtual Arduino Mega 2560 on /dev/pts/") and "free-running" in lines[0]
        url = lines[1].split("RFC 2217:")[1].strip()
        rows = [p for p in json.loads(hil("ports", "--json").stdout) if p["kind"] == "virtual"]
        assert len(rows) == 1 and rows[0]["rfc2217"] == url and rows[0]["device"] in lines[0]
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    assert proc.returncode == 0, proc.stderr.read()
    assert image.stat().st_size == 256 * 1024 and not list(board_dir.iterdir())


def test_hil_board_virtual_refuses_a_bad_image_in_one_line(board_dir, tmp_path):
    require(BUILD / "tools" / "virtual_mega")
    bad = tmp_path / "bad.img"
    bad.write_bytes(b"not a flash image")
    r = hil("board", "virtual", "--flash", str(bad))
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "is not a flash image" in r.stderr and bad.read_bytes() == b"not a flash image"


# ------------------------------------------------------------------ a UART as strict as the chip's

def test_received_bytes_arrive_one_frame_time_apart(make_board):
    """The RX_STAMP echo firmware sends TCNT1 at each RX interrupt: 10 bits of 32 cycles apart
    (simavr alone paces 11 bits a byte)."""
    board = make_board(hex_path=RXSTAMP_HEX, free_run=True)
    with serial.Serial(board.port, 500000, timeout=2) as port:
        board.wait_status(lambda s: s["mode"] == "application" and s["tx_bytes"] >= 1)
        port.reset_input_buffer()
        port.write(bytes(range(40)))
        data = port.read(80)
    assert len(data) == 80
    stamps = [data[i] | data[i + 1] << 8 for i in range(0, 80, 2)]
    gaps = sorted((b - a) % 65536 for a, b in zip(stamps, stamps[1:]))
    assert gaps[len(gaps) // 2] == BYTE_CYCLES_500K
    assert all(abs(g - BYTE_CYCLES_500K) <= 8 for g in gaps), gaps


def test_the_transmitter_takes_one_frame_time_per_byte(make_board):
    """The firmware writes UDR0 as fast as UDRE0 allows, stamping every other byte with TCNT1:
    back-to-back frames, as the chip's double-buffered UDR0 sends them."""
    board = make_board(hex_path=TXSTAMP_HEX, free_run=True)
    with serial.Serial(board.port, 500000, timeout=2) as port:
        board.wait_status(lambda s: s["mode"] == "application" and s["tx_bytes"] >= 1)
        port.reset_input_buffer()
        port.write(b"?")
        data = port.read(32)
    assert len(data) == 32
    stamps = [data[i] | data[i + 1] << 8 for i in range(0, 32, 2)]
    gaps = [(b - a) % 65536 for a, b in zip(stamps, stamps[1:])]
    # the first two bytes go at once (UDR0 and the shift register), then the line paces them;
    # simavr alone waits for an idle line before each byte (654 here: the loop's reaction added)
    assert gaps[0] < 1.25 * BYTE_CYCLES_500K
    assert all(abs(g - 2 * BYTE_CYCLES_500K) <= 6 for g in gaps[1:]), gaps


def test_a_late_reader_overruns_and_sees_dor(make_board):
    """A firmware that polls every 2 ms (100 byte times) keeps 3 bytes of a burst (two in the
    buffer, one in the shift register); the rest are lost and DOR0 is set, as on the chip."""
    board = make_board(hex_path=SLOW_READER_HEX, free_run=True)
    with serial.Serial(board.port, 500000, timeout=3) as port:
        board.wait_status(lambda s: s["mode"] == "application" and s["tx_bytes"] >= 1)
        port.reset_input_buffer()
        port.write(b"x" * 200)
        board.wait_status(lambda s: s["rx_bytes"] >= 200)
        port.write(b"\n")
        reply = port.readline().decode()
    received, overruns = (int(part[1:]) for part in reply.split())
    st = board.status()
    assert received + st["rx_overruns"] == 201          # every byte either read or lost
    assert 0 < received <= 12 and overruns >= 1          # simavr's own 64-byte FIFO would keep 64


def test_a_baud_mismatch_is_reported_and_garbles_the_line(make_board, tmp_path):
    board = make_board(free_run=True)
    with serial.Serial(board.port, 115200, timeout=0.2) as port:
        board.wait_status(lambda s: s["mode"] == "application")
        port.write(b"\xfd" * 20)
        st = board.wait_status(lambda s: s["garbled"] > 0)
    assert st["baud_mismatch"] is True and st["port_baud"] == 115200 and st["uart_baud"] == 500000
    assert ("baud mismatch: the port is set to 115200 baud, the firmware's UBRR0=3 (U2X0=1) gives 500000 baud"
            in board_log(tmp_path))


# ------------------------------------------------------------------ the board workflow

def flash_and_check(board, hex_path: Path) -> None:
    """hil flash through the board's symlink (avrdude -c wiring -D, with verify); the image is written back."""
    r = hil("flash", "--port", board.device, str(require(hex_path)), timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"flashed {hex_path}" in r.stdout
    board.wait_status(lambda s: s["mode"] == "application", timeout_s=30)
    board.stop()                                          # writes the image back
    image = Path(board.cfg.flash).read_bytes()
    assert image[:BOOT_START] == bytes(hex_bytes(hex_path)[:BOOT_START])
    assert image[BOOT_START:] != b"\xff" * (len(image) - BOOT_START)   # the bootloader is still there


def test_hil_flash_programs_through_the_bootloader(make_board):
    flash_and_check(make_board(hex_path=None, free_run=True, link=True), SLOW_READER_HEX)


def test_hil_flash_writes_an_elf_as_the_hex_made_from_it_verifies_it_and_shows_progress(make_board):
    """Issue 32 item 1: an ELF (what the build makes) is converted, not handed to avrdude as HEX; avrdude's
    write and read-back progress bars reach the user, and 'verified' is checked, not assumed."""
    board = make_board(hex_path=None, free_run=True, link=True)
    elf = require(SLOW_READER_HEX.with_suffix(".elf"))               # the ELF that HEX was made from
    r = hil("flash", "--port", board.device, str(elf), timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"flashed {elf}" in r.stdout and "written and verified" in r.stdout
    assert "converted from ELF" in r.stderr
    assert "Writing |" in r.stderr and "Reading |" in r.stderr and "bytes of flash verified" in r.stderr
    board.wait_status(lambda s: s["mode"] == "application", timeout_s=30)
    board.stop()
    image = Path(board.cfg.flash).read_bytes()
    assert image[:BOOT_START] == bytes(hex_bytes(SLOW_READER_HEX)[:BOOT_START])


def test_hil_flash_refuses_a_file_that_is_neither_elf_nor_hex(tmp_path):
    bogus = tmp_path / "firmware.elf"
    bogus.write_bytes(b"MZ\x90\x00 not an AVR image")
    r = hil("flash", "--port", "/dev/ttyACM0", str(bogus))
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "neither an ELF nor an Intel HEX" in r.stderr


def test_a_failed_flash_says_why_not_thank_you():
    """avrdude's own output of a board that never answers (recorded from avrdude 7.1 on a silent pty)."""
    from hil.board.flash import failure_lines

    out = ('avrdude OS error: ioctl("TIOCMGET"): Inappropriate ioctl for device\n' + "avrdude error: timeout\n" * 6
           + "avrdude error: timeout communicating with programmer\n"
           + "avrdude error: unable to open programmer wiring on port /dev/pts/1\n\navrdude done.  Thank you.\n\n")
    why = failure_lines(out)
    assert why[-1] == "avrdude error: unable to open programmer wiring on port /dev/pts/1"
    assert "timeout communicating with programmer" in why[-2] and not any("Thank you" in w for w in why)


@pytest.mark.slow
def test_hil_flash_programs_the_sketchs_hex_and_verifies_it(make_board):
    """The Arduino sketch build (tools/arduino_build.sh) writes the HEX an upload needs, and it flashes."""
    from helpers.firmware import build_firmware

    build_firmware(BUILD, "sketch-elf")
    sketch_hex = require(BUILD / "sketch" / "mecanum_hil.hex")
    board = make_board(hex_path=None, free_run=True, link=True)
    r = hil("flash", "--port", board.device, str(sketch_hex), timeout=600)
    assert r.returncode == 0, r.stderr
    assert "Writing |" in r.stderr and "bytes of flash verified" in r.stderr
    board.wait_status(lambda s: s["mode"] == "application", timeout_s=60)
    board.stop()
    image = Path(board.cfg.flash).read_bytes()
    assert image[:BOOT_START] == bytes(hex_bytes(sketch_hex)[:BOOT_START])


@pytest.mark.slow
def test_hil_flash_programs_the_whole_firmware_and_it_runs(make_board, tmp_path):
    """The 95 KB firmware through the bootloader (about 20 s free-running here), then a session on it."""
    board = make_board(hex_path=None, free_run=True, link=True)
    flash_and_check(board, FIRMWARE_HEX)
    again = VirtualBoard(VirtualBoardConfig(flash=board.cfg.flash, registry=board.registry,
                                            log=tmp_path / "board.log")).start()
    try:
        r = hil("run", "--profile", "paper", "--target", again.port, "--duration", "1", "--quiet", "--json",
                *REALTIME_OPEN)
    finally:
        again.stop()
    assert r.returncode == 0, r.stderr
    assert session_figures(r.stdout)["ok"]


def session_figures(stdout: str) -> dict:
    return json.loads(stdout)


def test_realtime_session_over_the_pty_after_the_boot_delay(make_board, tmp_path):
    board = make_board()
    rec = tmp_path / "vmega.mcap"
    r = hil("run", "--profile", "paper", "--target", board.port, "--duration", "1.5", "--quiet", "--json", "--record", str(rec),
            *REALTIME_OPEN)
    assert r.returncode == 0, r.stderr
    out = session_figures(r.stdout)
    assert out["ok"] and out["board"] == "avr" and out["steps"] == 150
    for key in ("deadline_misses", "latency_ms_median", "latency_ms_p99", "period_jitter_ms"):
        assert out[key] is not None and out[key] >= 0
    assert out["crc_errors"] == 0
    st = board.status()
    assert st["resets"] >= 1 and st["rx_overruns"] == 0 and st["garbled"] == 0
    assert not info(rec)["truncated"]


def test_session_over_the_rfc2217_front_resets_with_the_rigs_dtr_pulse(make_board):
    from hil.board.rfc2217_front import Rfc2217Front
    from hil.session import Session, SessionConfig

    from hil.session import VerdictCriteria

    board = make_board()
    front = Rfc2217Front(board.port, on_reset=lambda line: board.command("dtr")).start()
    # a test of the reset, not of real-time speed: on a loaded machine the rig can pause past deadlines
    # (6 of 100 failed the default 5 % once), so the real-time criteria are open and the reset is judged
    anytime = VerdictCriteria(min_reply_fraction=0.0, max_deadline_miss_fraction=1.0)
    try:
        res = Session(SessionConfig(profile="paper", target=front.url, scenario="rect", controller="h2", duration_s=1.0,
                                    realtime=True, verdict=anytime)).run()
    finally:
        front.stop()
    assert res.ok and res.identity["board"] == "avr" and res.timing["steps"] == 100
    assert res.timing["replies"] > 0                          # the application answered after the pulse
    st = board.status()
    assert st["last_reset"] == "DTR" and st["resets"] >= 2     # the front's open, then the rig's pulse


# ------------------------------------------------------------------ faults a real board has

def run_in_background(board, tmp_path, name):
    rec = tmp_path / f"{name}.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "hil", "run", "--profile", "paper", "--target", board.port, "--duration", "30",
                             "--quiet", "--record", str(rec)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=ROOT)
    board.wait_status(lambda s: s["rx_bytes"] > 2000, timeout_s=30)    # in the control loop
    return proc, rec


@pytest.mark.parametrize("fault", ["unplug", "reset"])
def test_a_board_fault_ends_the_session_with_one_line_and_a_complete_recording(make_board, tmp_path, fault):
    """Unplugging (the pty goes away) or pressing reset (the bootloader takes over; the rig holds
    its writes so the application starts again and reports a new boot counter)."""
    board = make_board()
    proc, rec = run_in_background(board, tmp_path, fault)
    board.unplug() if fault == "unplug" else board.reset()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    expected = {"unplug": f"the board on {board.port} went away",
                "reset": "the firmware reset during the session (boot counter changed)"}[fault]
    assert err.count("\n") == 1 and expected in err
    meta = info(rec)
    assert not meta["truncated"] and meta["message_count"] > 100
