"""``hil flash``: what avrdude is handed and how it runs, for the Mega 2560's stk500v2 bootloader.

An ELF (what the build makes, what simavr runs) is turned into Intel HEX with avr-objcopy first
(the .text and .data sections, as the Arduino IDE does); a HEX is passed as it is; anything else is
refused by its first bytes, not its name. avrdude writes and then verifies (never ``-V``); its
output, with the progress bars, goes to the user's terminal as it comes, and a failure is told with
the lines that say why, not avrdude's closing "Thank you".
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..errors import ConfigError, HilError

ELF_MAGIC = b"\x7fELF"


@dataclass(frozen=True)
class FlashImage:
    """What avrdude programs: ``hex_path`` (``source`` itself, or the HEX made from the ELF ``source``)."""

    source: Path
    hex_path: Path
    kind: str               # 'hex' or 'elf'
    size: int               # bytes of flash the image fills


def image_kind(path: Path) -> str:
    """'elf' or 'hex' by the file's first bytes; ConfigError for anything else."""
    try:
        with open(path, "rb") as f:
            head = f.read(4)
    except OSError as exc:
        raise ConfigError(f"cannot read {path} ({exc.strerror})", "pass the build's .elf or .hex file") from None
    if head == ELF_MAGIC:
        return "elf"
    if head[:1] == b":" and re.fullmatch(rb":[0-9A-Fa-f]{3}", head):
        return "hex"
    raise ConfigError(f"{path} is neither an ELF nor an Intel HEX file",
                      "pass build/avr/mecanum_hil.elf or .hex (make firmware builds both)")


def hex_size(path: Path) -> int:
    """Bytes of data the HEX file's records carry."""
    from .image import parse_ihex

    try:
        return sum(len(d) for d in parse_ihex(path).values())
    except (ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path} is not a valid Intel HEX file ({exc})",
                          "rebuild it (make firmware), or pass the ELF") from None


def elf_to_hex(elf: Path, out: Path) -> None:
    """avr-objcopy -O ihex -R .eeprom: the flash content of an AVR ELF."""
    objcopy = shutil.which("avr-objcopy")
    if objcopy is None:
        raise ConfigError("avr-objcopy is not installed (it turns the ELF into the HEX avrdude writes)",
                          "run 'make setup' (tools/setup.sh installs binutils-avr), or pass a .hex")
    done = subprocess.run([objcopy, "-O", "ihex", "-R", ".eeprom", str(elf), str(out)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        why = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["no output"]
        raise ConfigError(f"{elf} is not an AVR ELF avr-objcopy can read ({why[0]})", "pass the build's .elf or .hex")


def prepare_image(path: Path, workdir: Path) -> FlashImage:
    """The HEX to program for ``path`` (an ELF converted into ``workdir``)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"firmware file {path} not found", "build it with 'make firmware'")
    kind = image_kind(path)
    hex_path = path
    if kind == "elf":
        hex_path = Path(workdir) / (path.stem + ".hex")
        elf_to_hex(path, hex_path)
    size = hex_size(hex_path)
    if size == 0:
        raise ConfigError(f"{path} holds no flash content", "pass the firmware's .elf or .hex")
    return FlashImage(path, hex_path, kind, size)


def avrdude_command(port: str, hex_path: Path, baud: int = 115200) -> list[str]:
    """avrdude for the Mega 2560's stk500v2 bootloader ('wiring' programmer); it verifies after writing."""
    return ["avrdude", "-p", "m2560", "-c", "wiring", "-P", port, "-b", str(baud), "-D",
            "-U", f"flash:w:{hex_path}:i"]


_WHY = re.compile(r"error|fail|mismatch|not in sync|timeout|can't|cannot|invalid|no such|denied|"
                  r"not respond|unable|refused", re.I)


def failure_lines(output: str, keep: int = 3) -> list[str]:
    """The lines of avrdude's output that say what went wrong (its last lines when none does)."""
    lines = [ln.strip() for ln in re.split(r"[\r\n]+", output) if ln.strip()]
    lines = [ln for ln in lines if not ln.lower().startswith("avrdude done")]
    why = [ln for ln in lines if _WHY.search(ln)]
    return (why or lines)[-keep:] or ["no output"]


def run_avrdude(cmd: list[str], echo: Callable[[str], None] | None = None) -> str:
    """Run avrdude, handing each chunk of its output to ``echo`` as it comes (its progress bars);
    returns the whole output; HilError with the lines that say why when it fails."""
    if shutil.which(cmd[0]) is None:
        raise ConfigError("avrdude is not installed", "run 'make setup' (tools/setup.sh installs it)")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    chunks = []
    try:
        while True:
            chunk = os.read(proc.stdout.fileno(), 4096)
            if not chunk:
                break
            text = chunk.decode(errors="replace")
            chunks.append(text)
            if echo is not None:
                echo(text)
        code = proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
    output = "".join(chunks)
    if code != 0:
        raise HilError(f"avrdude failed on {cmd[cmd.index('-P') + 1]}: " + " | ".join(failure_lines(output)),
                       "check the port and that nothing else (a serial monitor, a running 'hil run') holds it")
    return output


def flash(port: str, path: Path, baud: int = 115200, quiet: bool = False,
          say: Callable[[str], None] | None = None) -> FlashImage:
    """Program ``path`` (ELF or HEX) into the board on ``port`` and verify it; returns what was written."""
    say = say or (lambda text: print(text, file=sys.stderr, flush=True))
    with tempfile.TemporaryDirectory(prefix="hil-flash-") as tmp:
        image = prepare_image(path, Path(tmp))
        what = f"{image.source} ({image.size} B{', converted from ELF' if image.kind == 'elf' else ''})"
        say(f"hil flash: writing {what} to {port} at {baud} Bd, then verifying (avrdude's progress below)")
        echo = None if quiet else (lambda text: (sys.stderr.write(text), sys.stderr.flush()))
        output = run_avrdude(avrdude_command(port, image.hex_path, baud), echo=echo)
    if "verified" not in output:
        raise HilError(f"avrdude wrote {image.source} but did not report it verified",
                       "flash again; if it repeats, the board's bootloader may not support reading back")
    return image


__all__ = ["FlashImage", "avrdude_command", "failure_lines", "flash", "image_kind", "prepare_image"]
