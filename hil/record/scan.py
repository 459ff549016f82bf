"""Sequential, truncation-tolerant walk over the records of an MCAP file.

Reads record by record (opcode, length, body) like mcap's stream reader, but
checks every length against what is left of the file first, so a file cut
anywhere (killed writer, full disk) yields every complete record, chunks
CRC-checked and broken up, and tells exactly where the valid data ends.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import BinaryIO, Iterator, Union

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Attachment, Channel, Chunk, DataEnd, Footer, Header, Message, Metadata, Schema,
)
from mcap.stream_reader import breakup_chunk

from hil.record.errors import RecordingError

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
_RECORD_HEAD = struct.Struct("<BQ")

Record = Union[Header, Schema, Channel, Message, Metadata, Attachment, DataEnd, Footer]


@dataclass
class ScanEnd:
    """How a walk ended: complete (footer + closing magic) or where the valid data stops."""

    size: int = 0
    valid_end: int = 0          # offset just past the last complete, parsed record
    complete: bool = False      # footer and closing magic found
    damage: str | None = None   # why the walk stopped early, None for a clean end

    @property
    def bytes_lost(self) -> int:
        """Bytes after the last complete record (0 for a complete file)."""
        return 0 if self.complete else self.size - self.valid_end


def open_checked(path: str | Path) -> tuple[BinaryIO, int]:
    """Open a recording for reading; RecordingError if missing, empty or not MCAP."""
    path = Path(path)
    if not path.exists():
        raise RecordingError(f"recording {path} does not exist", "check the path")
    if path.is_dir():
        raise RecordingError(f"recording {path} is a folder", "pass the .mcap file inside it")
    try:
        f = open(path, "rb")
    except OSError as exc:
        raise RecordingError(f"cannot open recording {path}: {exc.strerror}",
                             "check its permissions") from None
    size = os.fstat(f.fileno()).st_size
    head = f.read(len(MAGIC))
    if size == 0:
        f.close()
        raise RecordingError(f"recording {path} is empty (0 bytes)",
                             "the writer died before writing anything; record again")
    if head != MAGIC:
        f.close()
        if len(head) < len(MAGIC) and MAGIC.startswith(head):
            raise RecordingError(f"recording {path} ends inside the MCAP magic ({size} bytes)",
                                 "it holds no data; record again")
        raise RecordingError(f"{path} is not an MCAP file (starts with {head[:8]!r})",
                             "pass a recording written by hil (.mcap)")
    return f, size


def _name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower()
    except ValueError:
        return f"unknown (opcode 0x{opcode:02x})"


def _parse(opcode: int, body: bytes) -> list[Record]:
    stream = ReadDataStream(BytesIO(body))
    if opcode == Opcode.MESSAGE:
        return [Message.read(stream, len(body))]
    if opcode == Opcode.CHUNK:
        return breakup_chunk(Chunk.read(stream), validate_crc=True)
    if opcode == Opcode.SCHEMA:
        return [Schema.read(stream)]
    if opcode == Opcode.CHANNEL:
        return [Channel.read(stream)]
    if opcode == Opcode.METADATA:
        return [Metadata.read(stream)]
    if opcode == Opcode.ATTACHMENT:
        return [Attachment.read(stream)]
    if opcode == Opcode.HEADER:
        return [Header.read(stream)]
    if opcode == Opcode.DATA_END:
        return [DataEnd.read(stream)]
    if opcode == Opcode.FOOTER:
        return [Footer.read(stream)]
    return []  # indexes, statistics, summary offsets: rebuilt, never needed to read


def walk(f: BinaryIO, size: int, end: ScanEnd) -> Iterator[Record]:
    """Yield every complete record after the magic (chunks broken up); fill ``end`` when done."""
    end.size = size
    pos = len(MAGIC)
    end.valid_end = pos
    f.seek(pos)
    while True:
        head = f.read(_RECORD_HEAD.size)
        if not head:
            return  # clean cut at a record boundary (or a file without footer)
        if len(head) < _RECORD_HEAD.size:
            end.damage = f"cut inside a record header at byte {pos}"
            return
        opcode, length = _RECORD_HEAD.unpack(head)
        body_start = pos + _RECORD_HEAD.size
        if length > size - body_start:
            end.damage = (f"cut inside a {_name(opcode)} record ({length} bytes) at byte {pos}")
            return
        body = f.read(length)
        try:
            records = _parse(opcode, body)
        except Exception as exc:  # noqa: BLE001 - any parse failure of untrusted bytes is damage
            end.damage = f"damaged {_name(opcode)} record at byte {pos}: {exc}"
            return
        pos = body_start + length
        end.valid_end = pos
        yield from records
        if opcode == Opcode.FOOTER:
            if f.read(len(MAGIC)) == MAGIC:
                end.complete = True
                end.valid_end = pos + len(MAGIC)
            else:
                end.damage = f"footer at byte {pos - length - 9} is not followed by the magic"
            return
