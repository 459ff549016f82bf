"""Reading a recording for ``hil check``: the series it needs, its metadata numbers, CheckError.

Cached per (file, size, mtime), so a baseline checked against several builds is read once."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

from .. import dialect
from ..errors import HilError, UserError
from plant.wire import HilStatus

ACTUATOR = "/mavlink/rx/HIL_ACTUATOR"
TELEMETRY = "/mavlink/rx/HIL_TELEMETRY"
SENSOR_FRAME = "/mavlink/tx/HIL_SENSOR_FRAME"
TRUTH = "/plant/truth"
REQUIRED = ("/link/tx", ACTUATOR, TELEMETRY)
STATUS_LINK_LOSS = int(HilStatus.LINK_LOSS)   # from the dialect (plant.wire)


class CheckError(HilError):
    """The recording cannot be checked (unreadable, missing channels, wrong dialect, missing ELF): exit 2."""

    exit_code = 2



@dataclass
class RunData:
    """The series one check needs, pulled out of a recording."""

    actuators: list[dict]
    telemetry: list[dict]            # only telemetry sent right after a control step
    frames: list[dict]
    truth: list[dict]
    reference: list[dict]
    session: dict[str, str]
    replay: dict[str, str]
    golden: dict[str, str]
    truncated: bool
    damage: str | None
    measured: dict | None = None     # hil.check.measured.measure: wire latency and awake cycles (simavr runs)
    losses: dict | None = None       # frame time_us stepped first after a firmware link loss -> its LINK_LOSS replies
    coverage: dict | None = None     # PIPELINE.md branches the reference took on this input (whole file), counted
    pin_events: list | None = None   # pins mode: the bridge's /pins/out events (cycle, kind, id, value), in order
    board: dict | None = None        # pins mode: HIL_BOARD_SENSORS (what the drivers read) by frame time_us
    firmware: dict | None = None     # the hil.firmware metadata (board, cycle_hz, ...)


def load_run(path: Path, until_s: float | None = None) -> RunData:
    """Read what the check needs from a recording (up to frame time until_s); CheckError when unusable.

    Cached per (file, size, mtime): a baseline checked against several builds is read once."""
    path = Path(path)
    try:
        st = path.stat()
    except OSError as exc:
        raise CheckError(f"cannot read recording {path}: {exc.strerror}", "check the path")
    run = _load_run_cached(str(path.resolve()), st.st_size, st.st_mtime_ns)
    return run if until_s is None else _until(run, until_s)


def clear_cache() -> None:
    """Forget the recordings load_run has read (for timing it, or after a file changed in place)."""
    _load_run_cached.cache_clear()


def _until(run: RunData, until_s: float) -> RunData:
    """The part of a run whose frame time is at most until_s."""
    lim = until_s * 1e6
    keep = [m for m in run.actuators if m["time_us"] <= lim]
    return RunData(keep, [m for m in run.telemetry if m["time_us"] <= lim],
                   [m for m in run.frames if m["time_us"] <= lim],
                   [m for m in run.truth if m["t"] * 1e6 <= lim + 0.5],
                   [m for m in run.reference if m["time_us"] <= lim],
                   run.session, run.replay, run.golden, run.truncated, run.damage,
                   measured=_measured_until(run.measured, lim), firmware=run.firmware,
                   losses={t: n for t, n in (run.losses or {}).items() if t <= lim}, coverage=run.coverage,
                   pin_events=run.pin_events, board={t: b for t, b in (run.board or {}).items() if t <= lim})


def _measured_until(measured: dict | None, lim: float) -> dict | None:
    if not measured or not measured.get("available"):
        return measured
    return {**measured, "latency": [m for m in measured["latency"] if m["time_us"] <= lim],
            # a period runs from its frame to the next one: the one starting at lim ends past it
            "periods": [m for m in measured["periods"] if m["time_us"] < lim]}


@functools.lru_cache(maxsize=8)
def _load_run_cached(path_str: str, size: int, mtime_ns: int) -> RunData:
    path = Path(path_str)
    from ..record import RecordingError, open_recording
    from ..replay import read_board_sensors, read_tx_records, reference_outputs

    try:
        rec = open_recording(path)
    except RecordingError as exc:
        raise CheckError(f"cannot read recording {path}: {exc.problem}", exc.fix or "check the path")
    missing = [t for t in REQUIRED if rec.summary().get(t) is None or not rec.summary()[t].count]
    if missing:
        raise CheckError(f"{path} lacks channel {missing[0]}" + (" (the file is truncated)" if rec.truncated else ""),
                         "check a recording made by 'hil run --record' or 'hil replay --out'")
    meta_session = rec.metadata.get("hil.session", {})
    meta_replay = rec.metadata.get("hil.replay", {})
    recorded_hash = meta_replay.get("dialect_hash") or meta_session.get("dialect_hash")
    want = f"0x{dialect.dialect_hash():08x}"
    if recorded_hash and recorded_hash != want:
        raise CheckError(f"{path} was recorded with dialect {recorded_hash}, this rig speaks {want}",
                         "check it with the rig revision that recorded it, or re-record it (hil golden)")
    actuators, telemetry = [], []
    last_was_step = in_loss = False
    losses: dict[int, int] = {}          # frame time_us the firmware stepped first after a loss -> loss replies
    loss_replies = 0
    for topic, _, _, msg in rec.iter_messages([ACTUATOR, TELEMETRY]):
        if topic == ACTUATOR:
            last_was_step = not msg["status"] & STATUS_LINK_LOSS
            if last_was_step:
                actuators.append(msg)
                if in_loss:
                    losses[int(msg["time_us"])] = loss_replies
                in_loss, loss_replies = False, 0
            else:
                in_loss, loss_replies = True, loss_replies + 1
        else:
            if last_was_step and msg.get("loop_cycles", 1) != 0:
                telemetry.append(msg)
            last_was_step = False
    frames = [m for _, _, _, m in rec.iter_messages([SENSOR_FRAME])] if SENSOR_FRAME in rec.channels else []
    truth = [m for _, _, _, m in rec.iter_messages([TRUTH])] if TRUTH in rec.channels else []
    try:
        coverage: dict = {}
        board = read_board_sensors(rec)
        reference = reference_outputs(read_tx_records(rec), board, set(losses), coverage)
    except UserError as exc:
        raise CheckError(f"cannot recompute the reference for {path}: {exc.problem}", exc.fix)
    firmware = rec.metadata.get("hil.firmware", {})
    return RunData(actuators, telemetry, frames, truth, reference, meta_session, meta_replay,
                   rec.metadata.get("hil.golden", {}), rec.truncated, rec.damage,
                   measured=_measure(rec, meta_session, meta_replay, firmware), firmware=firmware, losses=losses,
                   coverage=coverage, pin_events=_pin_events(rec), board=board)


def _pin_events(rec) -> list[tuple[int, int, int, int]]:
    """The pin outputs the board drove (OCR values, direction pins, triggers: hil.record.pins /pins/out)."""
    import struct

    from ..record.pins import read_pin_events

    body = read_pin_events(rec)
    return list(struct.iter_unpack("<QBBH", body[: len(body) - len(body) % 12]))


def _measure(rec, session: dict, replay: dict, firmware: dict) -> dict:
    """The rig's own timing figures of a recording (hil.check.measured), from its raw bytes and counters."""
    from ..params import DEFAULT_BAUD, F_CPU_HZ
    from ..replay import read_tx_records
    from .measured import BRIDGE_TOPIC, measure

    rx = [p for _, _, _, p in rec.iter_messages(["/link/rx"])] if "/link/rx" in rec.channels else []
    counters = {}
    if BRIDGE_TOPIC in rec.channels:
        for _, _, _, m in rec.iter_messages([BRIDGE_TOPIC]):
            counters[int(m["cycle"])] = (int(m["cycle"]), int(m["sleep_cycles"]))
    freq = meta_number(firmware, "hil.firmware", "cycle_hz", int, F_CPU_HZ, minimum=1)
    baud = (meta_number(replay, "hil.replay", "baud", int, None, minimum=1)
            or meta_number(session, "hil.session", "baud", int, DEFAULT_BAUD, minimum=1))
    tx = [(r.link_ns, r.data) for r in read_tx_records(rec)]
    return measure(tx, rx, counters, freq, baud)


def meta_number(meta: dict, section: str, key: str, cast=float, default=None, minimum: float | None = None):
    """A number from a recording's metadata; CheckError naming the key if it is not one (or below minimum).

    Absent or empty gives ``default``; 'nan', 'inf', '0' for a rate or words are refused, as a
    tampered or foreign file must not reach a division or a comparison that nan always fails."""
    raw = meta.get(key)
    if raw in (None, "", "None"):
        return default
    try:
        value = cast(raw)
        ok = math.isfinite(value) and (minimum is None or value >= minimum)
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        need = "a finite number" + (f" >= {minimum:g}" if minimum is not None else "")
        raise CheckError(f"the recording's metadata {section}.{key} is {raw!r}, not {need}",
                         "re-record the file (hil run --record, hil golden) or restore its metadata")
    return value


def rate_hz(run: RunData) -> float:
    """The control rate the recording ran at (its session metadata; 100 Hz if absent)."""
    for section, meta in (("hil.session", run.session), ("hil.replay", run.replay)):
        value = meta_number(meta, section, "rate_hz", float, None, minimum=1e-3)
        if value is not None:
            return value
    return 100.0
