"""What every replay target shares: the recorded records, the config and result, the output, and the
host and float64-reference targets (``sim`` has its own module, ``run`` picks one)."""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import HilError, LinkTimeout
from ..protocol import FrameDecoder
from plant.wire import HilStatus
from ..params import DEFAULT_BAUD, F_CPU_HZ
from .scene import replay_scene
from .pins import BOARD_RANGES_NEW, board_frame, check_board

TARGETS = ("sim", "host", "reference")
TX_TOPIC = "/link/tx"
RX_TOPIC = "/link/rx"
REPLAY_METADATA_NAME = "hil.replay"
STATUS_LINK_LOSS = int(HilStatus.LINK_LOSS)   # from the dialect (plant.wire)
# a request and the reply the host build is waited for (predicate on the reply)
_REPLY_OF = {
    "HEARTBEAT": lambda req, m: m.get_type() == "HIL_FIRMWARE_INFO",
    "PARAM_SET": lambda req, m: m.get_type() == "PARAM_VALUE",
    "HIL_RESET": lambda req, m: m.get_type() == "HIL_TELEMETRY",
    "HIL_SENSOR_FRAME": lambda req, m: (m.get_type() == "HIL_ACTUATOR" and m.frame_seq == req.get_seq()
                                        and not m.status & STATUS_LINK_LOSS),
}


class ReplayError(HilError):
    """A recording cannot be replayed (no rig->firmware bytes, unknown target, missing build)."""


class FirmwareCrashed(HilError):
    """The firmware reset or stopped while bytes were replayed into it: a regression (exit 1).

    ``step`` is the number of sensor frames it had answered, ``frame_time_s`` the frame time of the
    last one, ``simavr`` what the emulator reported."""

    exit_code = 1

    def __init__(self, problem: str, fix: str, step: int, frame_time_s: float | None, simavr: str):
        super().__init__(problem, fix)
        self.step, self.frame_time_s, self.simavr = step, frame_time_s, simavr


@dataclass
class ReplayConfig:
    """What to replay into what: source file, back-end, build, output file."""

    source: Path
    target: str = "sim"                   # sim | host | reference
    out: Path | None = None               # None: nothing recorded (the result still counts)
    overwrite: bool = False               # replace an existing out, only if the replay runs to its end
    elf: Path | None = None               # sim: AVR ELF (default build/avr/mecanum_hil.elf)
    host_binary: Path | None = None       # host: the host build
    baud: int | None = None               # None: the recording's
    tail_ns: int = 1_000_000              # sim: run this long past the source's last byte
    timeout_s: float = 5.0                # host: longest wait for one reply
    until_s: float | None = None          # stop before the first sensor frame later than this (frame time)

    def validate(self) -> None:
        """Reject unknown targets and missing builds with a message that says what to do."""
        if self.target not in TARGETS:
            raise ReplayError(f"unknown replay target '{self.target}'", "choose sim, host or reference")
        if self.until_s is not None and not (math.isfinite(self.until_s) and self.until_s > 0):
            raise ReplayError(f"--until {self.until_s!r} is not a positive number of seconds",
                              "give the frame time to stop at, e.g. --until 2.5")
        if self.target == "sim" and self.elf is not None and not Path(self.elf).exists():
            raise ReplayError(f"firmware ELF {self.elf} not found", "build it with 'make build' or give --firmware")
        if self.target == "host" and self.host_binary is not None and not Path(self.host_binary).exists():
            raise ReplayError(f"host build {self.host_binary} not found", "build it with 'make build'")


@dataclass
class ReplayResult:
    """What a replay fed and got back."""

    source: str
    target: str
    out: str | None
    tx_records: int = 0
    tx_bytes: int = 0
    rx_bytes: int = 0
    frames_sent: int = 0
    actuators: int = 0
    telemetry: int = 0
    reference_steps: int = 0
    source_truncated: bool = False
    firmware_file: str = ""
    firmware_sha256: str = ""
    wall_s: float = 0.0
    notes: list[str] = field(default_factory=list)
    match: dict = field(default_factory=dict)   # sim/host: the replies against the source's (hil.replay_match)
    source_io: str = "serial"             # how the source session fed its sensors: serial (frames) or pins


@dataclass(frozen=True)
class TxRecord:
    """One recorded rig->firmware write: its bytes and the link time it was written at."""

    link_ns: int
    host_ns: int
    data: bytes


def read_tx_records(recording) -> list[TxRecord]:
    """The /link/tx raw records of an open recording, in recorded (file) order."""
    if TX_TOPIC not in recording.channels:
        raise ReplayError(f"{recording.path} has no {TX_TOPIC} channel (the rig->firmware bytes)",
                          "record the session with this rig (hil run --record FILE)")
    out = [TxRecord(raw.link_ns, raw.host_ns, raw.data)
           for _, _, _, raw in recording.iter_messages([TX_TOPIC])]
    if not out:
        raise ReplayError(f"{recording.path}: {TX_TOPIC} holds no bytes", "record a session that ran")
    return out


def cut_records(records: list[TxRecord], until_s: float | None) -> list[TxRecord]:
    """The records up to (not including) the first carrying a sensor frame later than until_s (frame time)."""
    if until_s is None:
        return records
    limit_us = until_s * 1e6
    dec = FrameDecoder()
    for i, r in enumerate(records):
        if any(m.get_type() == "HIL_SENSOR_FRAME" and m.time_us > limit_us for m in dec.feed(r.data)):
            return records[:i]
    return records


def last_rx_ns(recording) -> int | None:
    """Link time of the last byte the firmware sent in the recording (None if it sent none)."""
    s = recording.summary().get(RX_TOPIC)
    if s is None or not s.count:
        return None
    last = None
    for _, _, _, raw in recording.iter_messages([RX_TOPIC]):
        last = raw
    if last.cycles:
        freq = F_CPU_HZ
        return last.cycles[-1] * 1_000_000_000 // freq
    return last.link_ns


def frame_dict(msg) -> dict:
    """A decoded HIL_SENSOR_FRAME as the reference Pipeline's frame dict."""
    return {"time_us": int(msg.time_us), "desired_pos": list(msg.desired_pos), "desired_vel": list(msg.desired_vel),
            "desired_acc": list(msg.desired_acc), "enc": list(msg.enc), "acc": list(msg.acc),
            "gyro_z": int(msg.gyro_z), "heading": int(msg.heading), "battery_mv": int(getattr(msg, "battery_mv", 0))}


def _param_name(msg) -> str:
    pid = msg.param_id.decode() if isinstance(msg.param_id, bytes) else msg.param_id
    return pid.rstrip("\x00")


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest() if Path(path).exists() else ""


class _Output:
    """The replay's recording (or nothing): raw bytes, decoded messages, reference steps, events."""

    def __init__(self, path: Path | None, metadata: dict[str, str], overwrite: bool = False, inputs=()):
        self.rec = None
        if path is not None:
            from ..record import Recorder
            from ..record.writer import session_metadata

            Path(path).parent.mkdir(parents=True, exist_ok=True)
            self.rec = Recorder(Path(path), metadata=None, flush_interval_s=1.0, overwrite=overwrite, inputs=inputs)
            self.rec._guard(self.rec._writer.add_metadata, REPLAY_METADATA_NAME, session_metadata(**metadata))
        self.decoder_rx = FrameDecoder()
        # the Foxglove channels of what the firmware says (hil.replay_scene)
        self.scene = None if self.rec is None else replay_scene(metadata.get("source_session"), self.rec)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        if self.rec is not None:
            from ..record.writer import session_metadata

            self.rec._guard(self.rec._writer.add_metadata, name, session_metadata(**data))

    def tx(self, data: bytes, host_ns: int, link_ns: int, msgs) -> None:
        if self.rec is not None:
            self.rec.raw("tx", data, host_ns, link_ns)
            for m in msgs:
                self.rec.mavlink("tx", m, max(0, link_ns))
                self.scene is not None and self.scene.tx(m, max(0, link_ns))

    def rx(self, chunk, log_ns: int | None = None) -> list:
        msgs = self.decoder_rx.feed(chunk.data)
        if self.rec is not None:
            self.rec.raw("rx", chunk.data, chunk.host_ns, chunk.link_ns, chunk.cycles)
            at = max(0, chunk.link_ns if log_ns is None else log_ns)
            for m in msgs:
                self.rec.mavlink("rx", m, at)
                self.scene is not None and self.scene.rx(m, at)
        return msgs

    def step(self, payload: dict, log_ns: int) -> None:
        if self.rec is not None:
            self.rec.json("/reference/step", payload, max(0, log_ns))

    def event(self, text: str, log_ns: int, level: int = 2) -> None:
        if self.rec is not None:
            self.rec.event(level, text, max(0, log_ns), name="hil.replay")

    def close(self) -> None:
        if self.rec is not None:
            self.rec.close()


def _count_rx(msgs, result: ReplayResult) -> None:
    replies = getattr(result, "replies", None)      # (frame_seq, torques) for the match report
    for m in msgs:
        kind = m.get_type()
        if kind == "HIL_FIRMWARE_INFO":
            check_board(m, result)
        if kind == "HIL_ACTUATOR" and not m.status & STATUS_LINK_LOSS:
            result.actuators += 1
            if replies is not None:
                replies.append((int(m.frame_seq), tuple(float(t) for t in m.torque)))
        elif kind == "HIL_TELEMETRY":
            result.telemetry += 1


def _count_tx(data: bytes, decoder: FrameDecoder, result: ReplayResult) -> list:
    msgs = decoder.feed(data)
    result.tx_records += 1
    result.tx_bytes += len(data)
    result.frames_sent += sum(1 for m in msgs if m.get_type() == "HIL_SENSOR_FRAME")
    return msgs


def _replay_host(records: list[TxRecord], cfg: ReplayConfig, binary: Path, out: _Output,
                 result: ReplayResult) -> None:
    from ..link import HostProcessLink

    link = HostProcessLink(binary, clock="frame", baud=cfg.baud or DEFAULT_BAUD)
    tx_decoder = FrameDecoder()
    try:
        for r in records:
            link.write(r.data)
            msgs = _count_tx(r.data, tx_decoder, result)
            out.tx(r.data, time.monotonic_ns(), r.link_ns, msgs)
            for req in msgs:
                want = _REPLY_OF.get(req.get_type())
                if want is not None:
                    _await_host_reply(link, lambda m: want(req, m), req.get_type(), r.link_ns, cfg, out, result)
        # a short drain for trailing telemetry
        for ch in link.poll(0.05):
            result.rx_bytes += len(ch.data)
            _count_rx(out.rx(ch, records[-1].link_ns), result)
    finally:
        link.close()


def _await_host_reply(link, predicate, what: str, log_ns: int, cfg: ReplayConfig, out: _Output,
                      result: ReplayResult) -> None:
    deadline = time.monotonic() + cfg.timeout_s
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise LinkTimeout(f"the host build did not answer a replayed {what} within {cfg.timeout_s:g} s",
                              "rebuild it from this checkout ('make build') and retry")
        hit = False
        for ch in link.poll(min(left, 0.05)):
            result.rx_bytes += len(ch.data)
            msgs = out.rx(ch, log_ns)
            _count_rx(msgs, result)
            hit = hit or any(predicate(m) for m in msgs)
        if hit:
            return


def reference_params(changes: dict[str, float]):
    """ControllerParams from params.toml with the recorded PARAM_SETs applied."""
    from plant.reference import ControllerParams

    return ControllerParams.from_toml(**changes)


def iter_reference(records: list[TxRecord], notes: list[str] | None = None, board: dict[int, dict] | None = None,
                   losses: set[int] | None = None, coverage: dict | None = None):
    """Run the float64 reference on recorded rig->firmware bytes: yields (record, messages, step or None).

    ``board``: HIL_BOARD_SENSORS by time_us (pins mode): each frame is stepped on what the board's drivers
    read, and the ranges they report as new are stored for that step first, as the firmware does.
    ``losses``: time_us of the frames the firmware stepped first after declaring a link loss (its clock's
    decision, which the bytes do not carry): the reference enters loss before them, as the firmware had.
    ``coverage``: a dict the reference counts the PIPELINE.md branches it takes in (Pipeline.coverage)."""
    from plant.reference import Pipeline

    changes: dict[str, float] = {}
    pipe = Pipeline(reference_params(changes))
    pipe.coverage = coverage
    dec = FrameDecoder()
    for r in records:
        msgs = dec.feed(r.data)
        steps = []
        for m in msgs:
            kind = m.get_type()
            if kind == "PARAM_SET":
                name = _param_name(m)
                changes[name] = float(m.param_value)
                try:
                    pipe.set_params(reference_params(changes))
                except Exception as exc:  # the board rejects such a value too: keep the old one
                    del changes[name]
                    if notes is not None:
                        notes.append(f"reference rejected {name}={m.param_value:g}: {exc}")
            elif kind == "HIL_RESET":
                pipe.reset(list(m.pose))
            elif kind == "HIL_RANGES":
                pipe.set_ranges(int(m.time_us), list(m.range_mm))
            elif kind == "HIL_SENSOR_FRAME":
                frame = frame_dict(m)
                if losses and frame["time_us"] in losses:
                    pipe.enter_link_loss()
                read = board.get(frame["time_us"]) if board else None
                if read is not None and int(read["flags"]) & BOARD_RANGES_NEW:
                    pipe.set_ranges(frame["time_us"], [int(v) for v in read["range_mm"]])
                steps.append(pipe.step(board_frame(frame, read)).to_json())
        yield r, msgs, steps


def _replay_reference(records: list[TxRecord], out: _Output, result: ReplayResult, board=None) -> None:
    for r, msgs, steps in iter_reference(records, result.notes, board):
        result.tx_records += 1
        result.tx_bytes += len(r.data)
        result.frames_sent += len(steps)
        out.tx(r.data, r.host_ns, r.link_ns, msgs)
        for step in steps:
            out.step(step, r.link_ns)
            result.reference_steps += 1


def reference_outputs(records: list[TxRecord], board: dict[int, dict] | None = None,
                      losses: set[int] | None = None, coverage: dict | None = None) -> list[dict]:
    """The float64 reference's step outputs (JSON dicts) on the recorded rig->firmware bytes (and, in
    pins mode, the board's own readings: ``board``; the firmware's link losses: ``losses``; see iter_reference)."""
    return [step for _, _, steps in iter_reference(records, board=board, losses=losses, coverage=coverage)
            for step in steps]
