"""``hil replay --target sim`` of a pins-mode recording: the recorded pin requests go to the bridge at
their recorded cycles (before the link bytes of the same cycle, as the rig sent them), and the
bridge's pin events are recorded again (/pins/out), so the two can be compared byte for byte; and the
board's own readings (HIL_BOARD_SENSORS) that the float64 reference steps on in pins mode."""

from __future__ import annotations

import struct

from ..errors import ConfigError
from ..link import pins as P
from ..record.pins import PINS_IN, PINS_OUT, RECORD


class PinReplay:
    """``hil replay --target sim`` of a pins-mode recording: the same pin requests at the same cycles."""

    def __init__(self, link, records: list[tuple[int, bytes]], recorder=None):
        self.link, self.recorder = link, recorder
        self.pending = list(records)
        self.fed = 0
        self.events = 0

    def next_cycle(self) -> int | None:
        return self.pending[0][0] if self.pending else None

    def feed_due(self, cycle: int) -> None:
        """Send every recorded request due at or before ``cycle`` (the link stands at cycle)."""
        while self.pending and self.pending[0][0] <= cycle:
            c, data = self.pending.pop(0)
            self.collect()
            self._write(PINS_IN, data, self.link.cycle)
            if data[:1] == b"G":             # the configuration answers 'g'
                if self.link._client.request(data, 1) != b"g":
                    raise ConfigError("the bridge refused the recorded pin configuration", "rebuild the bridge (make)")
            else:
                self.link._client.request(data, flush=False)
            self.fed += 1

    def collect(self) -> None:
        client = self.link._client
        (n,) = struct.unpack_from("<I", client.request(b"O", 5), 1)
        body = client.read_more(n * P.EVENT.size)
        self.events += n
        self._write(PINS_OUT, body, self.link.cycle)

    def _write(self, spec, data, cycle) -> None:
        if self.recorder is not None:
            self.recorder.write(spec, RECORD.pack(cycle) + data, self.link.cycles_to_ns(cycle))


BOARD_SENSORS_TOPIC = "/mavlink/rx/HIL_BOARD_SENSORS"
BOARD_RANGES_NEW = 1                 # HIL_BOARD_SENSORS.flags bit 0


def read_board_sensors(recording) -> dict[int, dict]:
    """HIL_BOARD_SENSORS of a recording (pins mode: what the board's drivers read), by frame time_us;
    empty for a recording whose board took its sensors from the link."""
    if BOARD_SENSORS_TOPIC not in recording.channels:
        return {}
    return {int(m["time_us"]): m for _, _, _, m in recording.iter_messages([BOARD_SENSORS_TOPIC])}


def board_frame(frame: dict, board: dict | None) -> dict:
    """The frame as the board stepped on it: its drivers' readings (HIL_BOARD_SENSORS) replace the link's."""
    if board is None:
        return frame
    return {**frame, "enc": [int(v) for v in board["enc"]], "gyro_z": int(board["gyro_z"]),
            "heading": int(board["heading"]), "battery_mv": int(board["battery_mv"])}


class WrongBoard(ConfigError):
    """The build replayed into is not a board of the recording's kind (exit 2)."""


def check_board(msg, result) -> None:
    """The build replayed into is a board of the source's kind (its HIL_FIRMWARE_INFO says which): the robot
    board steps on its pins, the others on the frames, so feeding one's bytes to the other proves nothing."""
    board = msg.board.decode("ascii", "replace") if isinstance(msg.board, (bytes, bytearray)) else str(msg.board)
    board = board.rstrip("\x00")
    if (board == "robot") == (result.source_io == "pins"):
        return
    if result.source_io == "pins":
        raise WrongBoard(f"{result.source} is a --io pins recording (the robot board) but {result.firmware_file} "
                         f"is board {board!r}", "replay it into the robot build: --target sim --firmware "
                         "build/robot/mecanum_hil_robot.elf (the default for a pins recording)")
    raise WrongBoard(f"{result.source} is a --io serial recording but {result.firmware_file} is the robot board "
                     "(it reads its sensors on pins)", "replay it into the serial board's build "
                     "(build/avr/mecanum_hil.elf, or the host build)")
