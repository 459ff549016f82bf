"""Pure byte-level faults on MAVLink v2 frames: bit flips, truncation, bursts, and a framer.

Every function takes the random generator explicitly, so results depend only on the seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAGIC_V2 = 0xFD
HEADER_LEN = 10          # magic, len, incompat, compat, seq, sysid, compid, msgid[3]
CRC_LEN = 2
SIGNATURE_LEN = 13


@dataclass(frozen=True)
class Flips:
    """Where bits were flipped in one frame: byte offsets, split by what a receiver will make of them."""

    offsets: tuple[int, ...]

    @property
    def header(self) -> bool:
        """A flip in bytes 0-9: the frame may lose sync or be read as another id (not always a CRC error)."""
        return any(o < HEADER_LEN for o in self.offsets)

    @property
    def hit(self) -> bool:
        return bool(self.offsets)


def flip_bits(data: bytes, rate: float, rng: np.random.Generator, first: int = 0) -> tuple[bytes, Flips]:
    """Each byte at offset >= first flips one random bit with probability rate."""
    n = len(data)
    if rate <= 0 or n <= first:
        return data, Flips(())
    hits = np.nonzero(rng.random(n - first) < rate)[0] + first
    if hits.size == 0:
        return data, Flips(())
    out = bytearray(data)
    bits = rng.integers(0, 8, size=hits.size)
    for off, bit in zip(hits.tolist(), bits.tolist()):
        out[off] ^= 1 << bit
    return bytes(out), Flips(tuple(hits.tolist()))


def truncate(data: bytes, rng: np.random.Generator) -> bytes:
    """The frame cut after a random number of bytes (at least 1, at most len-1)."""
    if len(data) < 2:
        return data
    return data[: int(rng.integers(1, len(data)))]


def garbage_burst(rng: np.random.Generator, lo: int = 1, hi: int = 40) -> bytes:
    """lo..hi uniformly random bytes (line noise; may contain the 0xFD start marker)."""
    return rng.integers(0, 256, size=int(rng.integers(lo, hi + 1)), dtype=np.uint8).tobytes()


def frame_length(buf: bytes | bytearray, start: int = 0) -> int | None:
    """Wire length of the v2 frame starting at buf[start] (0xFD), or None if the header is incomplete."""
    if len(buf) - start < 3:
        return None
    signed = buf[start + 2] & 0x01
    return HEADER_LEN + buf[start + 1] + CRC_LEN + (SIGNATURE_LEN if signed else 0)


class Framer:
    """Splits a clean byte stream (the firmware's output) into whole v2 frames, keeping partial tails.

    Bytes before a 0xFD come out as their own piece (``is_frame`` False), so nothing is lost.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self._times: list[int] = []

    def feed(self, data: bytes, times: list[int]) -> list[tuple[bytes, list[int], bool]]:
        """Append bytes with per-byte times; return complete pieces (bytes, times, is_frame)."""
        self._buf += data
        self._times += times
        out = []
        while self._buf:
            if self._buf[0] != MAGIC_V2:
                j = self._buf.find(bytes([MAGIC_V2]))
                j = len(self._buf) if j < 0 else j
                out.append(self._take(j, False))
                continue
            n = frame_length(self._buf)
            if n is None or len(self._buf) < n:
                break
            out.append(self._take(n, True))
        return out

    def _take(self, n: int, is_frame: bool) -> tuple[bytes, list[int], bool]:
        piece, times = bytes(self._buf[:n]), self._times[:n]
        del self._buf[:n]
        del self._times[:n]
        return piece, times, is_frame

    @property
    def pending(self) -> int:
        return len(self._buf)
