"""The rig's side of the HIL protocol: building frames and parsing replies.

Thin over the mavgen-generated dialect: it packs the plant's sensor frames,
and parses the firmware's byte stream while counting what the link did wrong
(bad CRC, other rejects, sequence gaps), the same counters the firmware keeps.
The loop's hot messages go through precompiled layouts (``hil.fastcodec``, derived from
the same generated module); everything else, and anything unusual, through pymavlink.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from . import dialect
from .fastcodec import HotCodec

RIG_SYSTEM_ID = 255
RIG_COMPONENT_ID = 190
PARAM_TYPE_REAL32 = 9
PARAM_REJECTED_INDEX = 65535


@dataclass
class LinkCounters:
    """What one direction of the link delivered, as its receiver saw it."""

    frames: int = 0
    bytes: int = 0
    crc_errors: int = 0
    rejected: int = 0
    seq_gaps: int = 0
    duplicates: int = 0


def hot_codec(fast: bool) -> HotCodec | None:
    """The precompiled codec of the loop's hot messages, or None (``fast=False``: pymavlink for all)."""
    return HotCodec(dialect.load()) if fast else None


class FrameEncoder:
    """Packs rig-to-firmware messages; keeps the MAVLink sequence number.

    ``fast``: HIL_SENSOR_FRAME and HIL_RANGES through the precompiled layouts (same bytes as pymavlink's)."""

    def __init__(self, fast: bool = True) -> None:
        self.mod = dialect.load()
        self.mav = dialect.codec(RIG_SYSTEM_ID, RIG_COMPONENT_ID)
        self.counters = LinkCounters()
        self.hot = hot_codec(fast)

    @property
    def next_seq(self) -> int:
        return self.mav.seq

    def _pack(self, msg):
        data = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256   # pymavlink only advances it in send()
        self.counters.frames += 1
        self.counters.bytes += len(data)
        return msg, data

    def _pack_hot(self, name: str, cls, fields: tuple):
        """A hot message: the precompiled layout when it applies (unsigned), else pymavlink's pack."""
        mav = self.mav
        if self.hot is None or mav.signing.sign_outgoing:
            return self._pack(cls(*fields))
        msg, data = self.hot.pack(name, fields, mav.seq, mav.srcSystem, mav.srcComponent)
        mav.seq = (mav.seq + 1) % 256
        self.counters.frames += 1
        self.counters.bytes += len(data)
        return msg, data

    def heartbeat(self):
        # MAV_TYPE_GCS (6), MAV_AUTOPILOT_INVALID (8), MAV_STATE_ACTIVE (4)
        return self._pack(self.mod.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))

    def param_set(self, name: str, value: float):
        return self._pack(self.mod.MAVLink_param_set_message(
            1, 1, name.encode("ascii"), float(value), PARAM_TYPE_REAL32))

    def param_request_list(self):
        return self._pack(self.mod.MAVLink_param_request_list_message(1, 1))

    def reset(self, pose):
        return self._pack(self.mod.MAVLink_hil_reset_message([float(v) for v in pose], 0))

    def ranges(self, time_us: int, range_mm):
        return self._pack_hot("HIL_RANGES", self.mod.MAVLink_hil_ranges_message,
                              (int(time_us) & 0xFFFFFFFF, [int(v) for v in range_mm]))

    def sensor_frame(self, frame: dict):
        return self._pack_hot("HIL_SENSOR_FRAME", self.mod.MAVLink_hil_sensor_frame_message, (
            int(frame["time_us"]) & 0xFFFFFFFF,
            [float(v) for v in frame["desired_pos"]], [float(v) for v in frame["desired_vel"]],
            [float(v) for v in frame["desired_acc"]], [int(v) for v in frame["enc"]],
            [int(v) for v in frame["acc"]], int(frame["gyro_z"]), int(frame["heading"]),
            int(frame.get("battery_mv", 0))))


class FrameDecoder:
    """Parses a byte stream into dialect messages, counting CRC errors and gaps.

    ``fast``: whole unsigned hot frames with a good CRC are parsed by the precompiled layouts while
    pymavlink holds nothing back; every other frame, partial frame or stray byte goes to pymavlink,
    cut at the same frame boundaries pymavlink itself would use, so the messages are the same."""

    def __init__(self, fast: bool = True) -> None:
        self.mav = dialect.codec(RIG_SYSTEM_ID, RIG_COMPONENT_ID)
        self._unknown = dialect.load().MAVLink_unknown
        self.counters = LinkCounters()
        self._last_seq: int | None = None
        self.hot = hot_codec(fast)

    def feed(self, data: bytes) -> list:
        """Messages completed by ``data`` (bad frames are counted, not returned)."""
        self.counters.bytes += len(data)
        out: list = []
        hot, mav = self.hot, self.mav
        if hot is None or mav.signing.secret_key is not None:
            self._take(mav.parse_buffer(data), out)
            return out
        pos, end = 0, len(data)
        while pos < end:
            if mav.buf_len() or data[pos] != 0xFD:
                self._take(mav.parse_buffer(data[pos:]), out)
                break
            n = hot.frame_length(data, pos)
            if not n or pos + n > end:                       # not all in yet: pymavlink keeps it
                self._take(mav.parse_buffer(data[pos:]), out)
                break
            frame = bytes(data[pos:pos + n])
            msg = hot.parse(frame)
            if msg is None:
                self._take(mav.parse_buffer(frame), out)
            else:
                self._take((msg,), out)
            pos += n
        return out

    def _take(self, msgs, out: list) -> None:
        """Count ``msgs`` into the link counters; the good ones are appended to ``out``."""
        for msg in msgs or ():
            if msg.get_type() == "BAD_DATA":
                reason = getattr(msg, "reason", "")
                if "CRC" in reason.upper():
                    self.counters.crc_errors += 1
                else:
                    self.counters.rejected += 1
                continue
            if isinstance(msg, self._unknown):   # an id outside the dialect: its CRC cannot be checked
                self.counters.rejected += 1
                continue
            seq = msg.get_seq()
            if self._last_seq is not None:
                if seq == self._last_seq:
                    self.counters.duplicates += 1
                else:
                    self.counters.seq_gaps += (seq - self._last_seq - 1) % 256
            self._last_seq = seq
            self.counters.frames += 1
            out.append(msg)

    def resync(self) -> None:
        """Forget the sequence (after a firmware reset the numbering restarts)."""
        self._last_seq = None


@dataclass
class FirmwareIdentity:
    """What HIL_FIRMWARE_INFO said about the firmware at the other end."""

    fw_version: int
    dialect_hash: int
    build_id: int
    cycle_hz: int
    sram_static: int
    param_count: int
    board: str
    boot_count: int = 0
    extra: dict = field(default_factory=dict)

    @classmethod
    def from_msg(cls, msg, boot_count: int = 0) -> "FirmwareIdentity":
        board = msg.board
        if isinstance(board, (bytes, bytearray)):
            board = board.decode("ascii", "replace")
        return cls(msg.fw_version, msg.dialect_hash, msg.build_id, msg.cycle_hz,
                   msg.sram_static, msg.param_count, board.rstrip("\x00"), boot_count)

    @property
    def version_str(self) -> str:
        v = self.fw_version
        return f"{v // 10000}.{v // 100 % 100}.{v % 100}"
