"""Seed corpus for the firmware fuzzer, cut from a HIL recording's rig-to-firmware bytes.

Reads ``/link/tx`` of an MCAP made by ``python -m hil run --target host --record X.mcap``,
splits the byte stream into MAVLink 2 frames and writes a few seeds per message type plus
short multi-frame sessions (reset, parameter change, sensor frames) as files named by their
SHA-1, the way libFuzzer names corpus entries.

    .venv/bin/python firmware/fuzz/make_corpus.py X.mcap firmware/fuzz/corpus
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from dataclasses import dataclass
from pathlib import Path

MAVLINK2_STX = 0xFD
HEADER_LEN = 10        # STX, len, incompat, compat, seq, sysid, compid, msgid x3
CRC_LEN = 2
SIGNATURE_LEN = 13
IFLAG_SIGNED = 0x01
TX_TOPIC = "/link/tx"


class CorpusError(RuntimeError):
    """The recording cannot give a seed corpus (missing, no rig bytes, not MAVLink 2)."""


@dataclass(frozen=True)
class CorpusConfig:
    """How many seeds to cut: per message id, and multi-frame sessions of a given length."""

    per_message: int = 4
    sessions: int = 12
    session_frames: int = 8


def split_frames(stream: bytes) -> list[bytes]:
    """MAVLink 2 frames of a byte stream, in order; bytes outside frames are skipped."""
    frames, i = [], 0
    while i < len(stream):
        if stream[i] != MAVLINK2_STX or i + HEADER_LEN > len(stream):
            i += 1
            continue
        size = HEADER_LEN + stream[i + 1] + CRC_LEN
        if stream[i + 2] & IFLAG_SIGNED:
            size += SIGNATURE_LEN
        if i + size > len(stream):
            break
        frames.append(bytes(stream[i:i + size]))
        i += size
    return frames


def msgid(frame: bytes) -> int:
    """Message id of a MAVLink 2 frame (24 bits, little-endian)."""
    return frame[7] | frame[8] << 8 | frame[9] << 16


def rig_bytes(mcap_path: Path) -> bytes:
    """All bytes the rig sent to the firmware in a recording, in order."""
    from hil.record import open_recording

    if not mcap_path.is_file():
        raise CorpusError(
            f"{mcap_path}: no such recording; make one with "
            "'.venv/bin/python -m hil run --target host --duration 3 --record X.mcap'")
    rec = open_recording(mcap_path)
    data = b"".join(m.data for _, _, _, m in rec.iter_messages([TX_TOPIC]))
    if not data:
        raise CorpusError(f"{mcap_path}: no {TX_TOPIC} bytes; record a session with --record")
    return data


def select_seeds(frames: list[bytes], cfg: CorpusConfig) -> list[bytes]:
    """Single frames (the first few of each message id) and multi-frame sessions spread over
    the stream (the first starts at the beginning: handshake, parameters, reset)."""
    seeds: list[bytes] = []
    taken: dict[int, int] = {}
    for f in frames:
        n = taken.get(msgid(f), 0)
        if n < cfg.per_message:
            taken[msgid(f)] = n + 1
            seeds.append(f)
    span = max(1, len(frames) - cfg.session_frames)
    for k in range(cfg.sessions):
        start = 0 if k == 0 else span * k // cfg.sessions
        seeds.append(b"".join(frames[start:start + cfg.session_frames]))
    unique = {hashlib.sha1(s).hexdigest(): s for s in seeds if s}
    return [unique[k] for k in sorted(unique)]


def write_corpus(seeds: list[bytes], out_dir: Path) -> int:
    """Write each seed as out_dir/<sha1>; returns the total byte count."""
    out_dir.mkdir(parents=True, exist_ok=True)
    total = 0
    for s in seeds:
        (out_dir / hashlib.sha1(s).hexdigest()).write_bytes(s)
        total += len(s)
    return total


def main(argv: list[str] | None = None) -> int:
    """CLI: make_corpus.py RECORDING.mcap OUT_DIR [--per-message N] [--sessions N]."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recording", type=Path)
    ap.add_argument("out_dir", type=Path)
    ap.add_argument("--per-message", type=int, default=CorpusConfig.per_message)
    ap.add_argument("--sessions", type=int, default=CorpusConfig.sessions)
    ap.add_argument("--session-frames", type=int, default=CorpusConfig.session_frames)
    args = ap.parse_args(argv)
    cfg = CorpusConfig(args.per_message, args.sessions, args.session_frames)
    try:
        frames = split_frames(rig_bytes(args.recording))
    except CorpusError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not frames:
        print(f"error: {args.recording}: {TX_TOPIC} holds no MAVLink 2 frames", file=sys.stderr)
        return 2
    seeds = select_seeds(frames, cfg)
    total = write_corpus(seeds, args.out_dir)
    print(f"{len(seeds)} seeds, {total} bytes from {len(frames)} frames -> {args.out_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
