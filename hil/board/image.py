"""The virtual board's persistent flash image: 256 KiB raw, erased bytes 0xFF, as avrdude would leave it."""

from __future__ import annotations

from pathlib import Path

FLASH_SIZE = 256 * 1024
BOOT_START = 0x3E000


def parse_ihex(path: Path) -> dict[int, bytes]:
    """Intel HEX records as {address: data}, with extended segment/linear addresses applied."""
    out: dict[int, bytes] = {}
    base = 0
    for lineno, line in enumerate(Path(path).read_text().splitlines(), 1):
        line = line.strip()
        if not line:
            continue
        if not line.startswith(":"):
            raise ValueError(f"{path}:{lineno}: not an Intel HEX record")
        raw = bytes.fromhex(line[1:])
        if sum(raw) & 0xFF:
            raise ValueError(f"{path}:{lineno}: checksum error")
        n, addr, kind, data = raw[0], int.from_bytes(raw[1:3], "big"), raw[3], raw[4:4 + raw[0]]
        if kind == 0:
            out[base + addr] = bytes(data[:n])
        elif kind == 1:
            break
        elif kind == 2:
            base = int.from_bytes(data, "big") << 4
        elif kind == 4:
            base = int.from_bytes(data, "big") << 16
    return out


def hex_bytes(path: Path) -> bytearray:
    """A HEX file laid out in an erased flash (the application section only)."""
    image = bytearray(b"\xff" * FLASH_SIZE)
    for addr, data in parse_ihex(path).items():
        if addr + len(data) > BOOT_START:
            raise ValueError(f"{path} reaches into the boot section at 0x{BOOT_START:x}")
        image[addr:addr + len(data)] = data
    return image


def check_image(image_path: Path) -> None:
    """An existing --flash file is a flash image (a regular file of FLASH_SIZE bytes): anything else (a
    recording, a HEX, a folder) is refused with OutputError, never replaced by an image."""
    import os
    import stat

    from ..record.output import OutputError

    try:
        st = os.stat(image_path)
    except FileNotFoundError:
        return
    if not stat.S_ISREG(st.st_mode) or st.st_size != FLASH_SIZE:
        what = "a folder" if stat.S_ISDIR(st.st_mode) else (
            f"{st.st_size} bytes" if stat.S_ISREG(st.st_mode) else "not a regular file")
        raise OutputError(f"--flash {image_path} is not a flash image ({what}; an image is {FLASH_SIZE} bytes)",
                          "give a new file name or an image a virtual board made (it is never replaced by one)")


def write_image(image_path: Path, hex_path: Path) -> None:
    """Programs a HEX into the image as an ISP programmer would (the bootloader is added by the board):
    through the output rule (written beside, renamed; never over the HEX, never over a file that is not an image)."""
    from ..record.output import write_output

    image_path = Path(image_path)
    check_image(image_path)
    data = hex_bytes(hex_path)
    image_path.parent.mkdir(parents=True, exist_ok=True)
    write_output(image_path, bytes(data), overwrite=True, inputs=[hex_path], what="flash image --flash")
