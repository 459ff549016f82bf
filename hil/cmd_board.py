"""``hil ports`` and ``hil flash``: finding and programming real boards."""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from .errors import ConfigError, HilError

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_HEX = REPO_ROOT / "build" / "avr" / "mecanum_hil.hex"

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

    out = []
    for p in sorted(lp.comports(), key=lambda p: p.device):
        kind, name = classify(p.vid, p.pid)
        out.append({"device": p.device, "vid": f"{p.vid:04x}" if p.vid is not None else None,
                    "pid": f"{p.pid:04x}" if p.pid is not None else None, "serial_number": p.serial_number,
                    "description": p.description, "board": name, "kind": kind})
    return out


def add_ports_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the ports as JSON")
    p.add_argument("--all", action="store_true", help="also list ports with no USB identity")


def run_ports(args) -> int:
    ports = [p for p in list_ports() if args.all or p["vid"] is not None]
    if args.json:
        json.dump(ports, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    if not ports:
        print("no USB serial ports found (plug the board in; 'hil ports --all' lists the others)")
        return 0
    print(f"{'device':<16} {'vid:pid':<10} {'board':<34} description")
    for p in ports:
        mark = "*" if p["kind"] == "mega" else ("?" if p["kind"] == "clone" else " ")
        vp = f"{p['vid']}:{p['pid']}" if p["vid"] else "-"
        print(f"{mark}{p['device']:<15} {vp:<10} {p['board'] or '-':<34} {p['description']}")
    print("* genuine Arduino Mega, ? likely clone")
    return 0


def avrdude_command(port: str, hex_path: Path, baud: int = 115200) -> list[str]:
    """avrdude for the Mega 2560's stk500v2 bootloader ('wiring' programmer)."""
    return ["avrdude", "-p", "m2560", "-c", "wiring", "-P", port, "-b", str(baud), "-D",
            "-U", f"flash:w:{hex_path}:i"]


def add_flash_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--port", required=True, help="serial port of the board, e.g. /dev/ttyACM0")
    p.add_argument("file", nargs="?", type=Path, default=DEFAULT_HEX, help="HEX file (default build/avr/mecanum_hil.hex)")
    p.add_argument("--baud", type=int, default=115200, help="bootloader baud (default 115200)")
    p.add_argument("--dry-run", action="store_true", help="print the avrdude command and stop")


def run_flash(args) -> int:
    hex_path = Path(args.file)
    if not hex_path.exists():
        raise ConfigError(f"firmware file {hex_path} not found", "build it with 'make firmware'")
    if hex_path.suffix.lower() not in (".hex", ".elf"):
        raise ConfigError(f"{hex_path} is not a .hex or .elf file", "pass build/avr/mecanum_hil.hex")
    cmd = avrdude_command(args.port, hex_path, args.baud)
    if args.dry_run:
        print(" ".join(cmd))
        return 0
    if not args.port.startswith(("/dev/", "COM")) or not os.path.exists(args.port):
        raise ConfigError(f"port {args.port} does not exist", "plug the board in and pick a port from 'hil ports'")
    if not os.access(args.port, os.R_OK | os.W_OK):
        raise ConfigError(f"permission denied on {args.port}",
                          "add yourself to the 'dialout' group (sudo usermod -aG dialout $USER) and log in again")
    if shutil.which("avrdude") is None:
        raise ConfigError("avrdude is not installed", "run 'make setup' (tools/setup.sh installs it)")
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
        raise HilError(f"avrdude failed on {args.port}: {tail[0]}",
                       "check the port and that nothing else (a serial monitor, a running 'hil run') holds it")
    print(f"flashed {hex_path} to {args.port}")
    return 0
