"""``hil ports``, ``hil flash`` and ``hil board virtual``: finding, programming and emulating boards."""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import sys
from pathlib import Path

from ..board.flash import avrdude_command
from ..errors import ConfigError
from ..paths import FIRMWARE_HEX

DEFAULT_HEX = FIRMWARE_HEX

# USB VID:PID -> what it is. Genuine Megas first, then the USB-serial chips clones use.
KNOWN_USB = {
    (0x2341, 0x0010): "Arduino Mega 2560",
    (0x2341, 0x0042): "Arduino Mega 2560 R3",
    (0x2A03, 0x0010): "Arduino Mega 2560 (arduino.org)",
    (0x2A03, 0x0042): "Arduino Mega 2560 R3 (arduino.org)",
    (0x1A86, 0x7523): "CH340 (common Mega clone)",
    (0x1A86, 0x55D4): "CH9102 (common Mega clone)",
    (0x0403, 0x6001): "FTDI FT232R (possible Mega clone)",
    (0x10C4, 0xEA60): "CP210x (possible Mega clone)",
}
GENUINE_VIDS = {0x2341, 0x2A03}


def classify(vid: int | None, pid: int | None) -> tuple[str, str]:
    """('mega' | 'clone' | '', description) for a USB VID:PID."""
    if vid is None or pid is None:
        return "", ""
    name = KNOWN_USB.get((vid, pid), "")
    if not name:
        return "", ""
    return ("mega" if vid in GENUINE_VIDS else "clone"), name


def list_ports() -> list[dict]:
    from serial.tools import list_ports as lp

    from ..board import running_boards

    out = [virtual_entry(st) for st in running_boards()]
    for p in sorted(lp.comports(), key=lambda p: p.device):
        kind, name = classify(p.vid, p.pid)
        out.append({"device": p.device, "vid": f"{p.vid:04x}" if p.vid is not None else None,
                    "pid": f"{p.pid:04x}" if p.pid is not None else None, "serial_number": p.serial_number,
                    "description": p.description, "board": name, "kind": kind})
    return out


def virtual_entry(status: dict) -> dict:
    """A running virtual board as a ``hil ports`` row."""
    pace = "real time" if status.get("realtime") else "free-running"
    desc = f"simavr, {pace}, {status.get('mode', '?')}"
    if status.get("link"):
        desc += f", link {status['link']}"
    if status.get("rfc2217"):
        desc += f", {status['rfc2217']}"
    return {"device": status["port"], "vid": None, "pid": None, "serial_number": None, "description": desc,
            "board": "Arduino Mega 2560 (virtual)", "kind": "virtual", "link": status.get("link", ""),
            "rfc2217": status.get("rfc2217", "")}


def add_ports_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the ports as JSON")
    p.add_argument("--all", action="store_true", help="also list ports with no USB identity")


def run_ports(args) -> int:
    ports = [p for p in list_ports() if args.all or p["vid"] is not None or p["kind"] == "virtual"]
    if args.json:
        json.dump(ports, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    if not ports:
        print("no USB serial ports found (plug the board in, or start one with 'hil board virtual'; "
              "'hil ports --all' lists the others)")
        return 0
    print(f"  {'device':<15} {'vid:pid':<10} {'board':<34} description")
    for p in ports:
        mark = {"mega": "*", "clone": "?", "virtual": "v"}.get(p["kind"], " ")
        vp = f"{p['vid']}:{p['pid']}" if p["vid"] else "-"
        print(f"{mark} {p['device']:<15} {vp:<10} {p['board'] or '-':<34} {p['description']}")
    print("* genuine Arduino Mega, ? likely clone, v virtual Mega (hil board virtual)")
    return 0


def add_flash_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--port", required=True,
                   help="serial port of the board, e.g. /dev/ttyACM0, or labgrid:PLACE (a labgrid farm's place)")
    p.add_argument("--coordinator", default=None, metavar="HOST:PORT",
                   help="--port labgrid:PLACE: the labgrid coordinator (default $LG_COORDINATOR, else 127.0.0.1:20408)")
    p.add_argument("file", nargs="?", type=Path, default=DEFAULT_HEX,
                   help="the firmware: an AVR ELF (converted to HEX with avr-objcopy) or an Intel HEX, "
                        "e.g. build/avr/mecanum_hil.elf or build/sketch/mecanum_hil.hex "
                        "(default build/avr/mecanum_hil.hex)")
    p.add_argument("--baud", type=int, default=115200, help="bootloader baud (default 115200)")
    p.add_argument("--quiet", action="store_true", help="no avrdude progress (its output only on failure)")
    p.add_argument("--dry-run", action="store_true", help="print the avrdude command and stop")


def run_flash(args) -> int:
    from ..board.flash import flash, image_kind

    hex_path = Path(args.file)
    if not hex_path.is_file():
        raise ConfigError(f"firmware file {hex_path} not found", "build it with 'make firmware'")
    kind = image_kind(hex_path)
    if args.dry_run:
        written = Path("TMP") / f"{hex_path.stem}.hex" if kind == "elf" else hex_path
        if kind == "elf":
            print(f"avr-objcopy -O ihex -R .eeprom {hex_path} {written}")
        print(" ".join(avrdude_command(args.port, written, args.baud)))
        return 0
    if args.port.startswith("labgrid:"):      # the place held, its serial port on a local pty (hil.farm.flash)
        from ..farm.flash import flash_port

        with flash_port(args.port, args.baud, args.coordinator, say=lambda t: print(f"hil flash: {t}")) as device:
            return run_flash(argparse.Namespace(**{**vars(args), "port": device}))
    if not args.port.startswith("COM") and not os.path.exists(args.port):
        raise ConfigError(f"port {args.port} does not exist", "plug the board in and pick a port from 'hil ports'")
    if not os.access(args.port, os.R_OK | os.W_OK):
        raise ConfigError(f"permission denied on {args.port}",
                          "add yourself to the 'dialout' group (sudo usermod -aG dialout $USER) and log in again")
    if shutil.which("avrdude") is None:
        raise ConfigError("avrdude is not installed", "run 'make setup' (tools/setup.sh installs it)")
    port = os.path.realpath(args.port) if os.path.islink(args.port) else args.port   # avrdude gets the device
    image = flash(port, hex_path, args.baud, quiet=args.quiet)
    print(f"flashed {hex_path} to {args.port} ({image.size} B written and verified)")
    return 0


def add_board_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="board_command", metavar="KIND", parser_class=type(p))
    v = sub.add_parser("virtual", help="an emulated Arduino Mega 2560 on a pseudo-terminal",
                       description="An ATmega2560 under simavr with the stock stk500v2 bootloader and a persistent "
                                   "flash image, UART0 on a pty; it resets when the port is opened (and on DTR "
                                   "through --rfc2217). Program it with 'hil flash --port PTY', run sessions "
                                   "with 'hil run --target PTY'.")
    v.add_argument("--flash", type=Path, default=None, metavar="IMAGE",
                   help="persistent flash image, created erased when missing (default build/virtual_mega/flash.img)")
    v.add_argument("--load", type=Path, default=None, metavar="HEX",
                   help="program this HEX into the image first, as an ISP programmer would")
    v.add_argument("--free-run", action="store_true", help="emulated time as fast as it goes (default: real time)")
    v.add_argument("--link", type=Path, default=None, metavar="PATH", help="also make PATH a symlink to the pty")
    v.add_argument("--rfc2217", type=int, default=None, metavar="PORT",
                   help="serve the board as rfc2217://127.0.0.1:PORT too (DTR resets it; 0: any free port)")
    v.add_argument("--reset-on-rts", action="store_true", help="with --rfc2217: RTS resets the board as DTR does")


def run_board(args) -> int:
    if getattr(args, "board_command", None) != "virtual":
        raise ConfigError("say which board", "use 'hil board virtual' (see 'hil board virtual --help')")
    from ..board import VirtualBoard, VirtualBoardConfig, write_image
    from ..board.rfc2217_front import Rfc2217Front
    from ..board.virtual import DEFAULT_FLASH

    from ..board.image import check_image

    if args.rfc2217 is not None and not 0 <= args.rfc2217 <= 65535:
        raise ConfigError(f"--rfc2217 {args.rfc2217} is not a TCP port", "give 1 to 65535, or 0 for any free one")
    flash = Path(args.flash or DEFAULT_FLASH)
    check_image(flash)
    if args.load is not None:
        if not args.load.exists():
            raise ConfigError(f"HEX file {args.load} not found", "build it with 'make firmware'")
        try:
            write_image(flash, args.load)
        except ValueError as exc:
            raise ConfigError(f"cannot load {args.load}: {exc}", "pass an application HEX such as "
                                                                  "build/avr/mecanum_hil.hex") from None
    board = VirtualBoard(VirtualBoardConfig(flash=flash, free_run=args.free_run, link=args.link)).start()
    front = None
    signal.signal(signal.SIGTERM, _stop_on_sigterm)
    try:
        if args.rfc2217 is not None:
            lines = ("dtr", "rts") if args.reset_on_rts else ("dtr",)
            try:
                front = Rfc2217Front(board.port, on_reset=lambda line: board.command("dtr"), tcp_port=args.rfc2217,
                                     reset_lines=lines).start()
            except OSError as exc:
                raise ConfigError(f"--rfc2217 {args.rfc2217}: cannot listen on 127.0.0.1:{args.rfc2217} "
                                  f"({exc.strerror or exc})", "choose another port, or 0 for any free one") from None
            board.status_path.with_suffix(".rfc2217").write_text(front.url + "\n")
        pace = "free-running" if args.free_run else "real time"
        print(f"virtual Arduino Mega 2560 on {board.port} ({pace}), flash image {flash}")
        if args.link is not None:
            print(f"  also at {args.link}")
        if front is not None:
            print(f"  RFC 2217: {front.url}")
        print(f"  try: hil flash --port {board.device} ; hil run --target {board.device}")
        print("  Ctrl-C stops it (the flash image is kept)", flush=True)
        code = board.wait(timeout_s=None)
        return 0 if code == 0 else 1
    except _Stopped:
        return 0
    finally:
        if front is not None:
            front.stop()
        board.stop()


class _Stopped(Exception):
    """SIGTERM: stop the board cleanly (flash image written, registry entry removed)."""


def _stop_on_sigterm(signum, frame):
    raise _Stopped()
