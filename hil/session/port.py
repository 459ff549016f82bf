"""The rig's end of the link: sends frames, decodes what comes back, waits for a message.

It keeps the decoded messages not consumed yet, notices a firmware reset (boot counter)
and collects HIL_TELEMETRY. Every wait has a ``Timeout``, on the link's clock and the wall's.
"""

from __future__ import annotations

from typing import Callable

from ..errors import LinkTimeout, SessionFailed
from ..protocol import FirmwareIdentity, FrameDecoder
from ..timeout import Timeout
from .config import STATUS_LINK_LOSS
from .steplog import TelemetryLog

Log = Callable[[int, str], None]


class FirmwarePort:
    """One session's conversation with the firmware over ``link`` (set once the link is open)."""

    def __init__(self, cfg, encoder, log: Log, faults=None):
        self.cfg = cfg
        self.encoder = encoder
        self.decoder = FrameDecoder()
        self.log = log
        self.faults = faults
        self.link = None
        self.identity: FirmwareIdentity | None = None
        self.boot_count: int | None = None
        self.telemetry = TelemetryLog()     # every HIL_TELEMETRY's figures, the last messages (bounded)
        self.loop_telemetry_from = 0       # how many HIL_TELEMETRY came before the control loop (set by it)
        self.heard_ns = -1                 # link time anything last came from the firmware
        self._pending: list = []           # decoded messages not consumed yet, with their link time
        self.on_decoded = None             # f(chunk, msgs) for each chunk taken in (the tap, sharing the decoding)

    # -- clock ---------------------------------------------------------------
    def now_ns(self) -> int:
        if self.link is None:              # before the link is open (or it failed to open)
            return 0
        return self.link.now_ns()

    @property
    def scheduled(self) -> bool:
        """True when the link's clock is the session's (simavr's emulated time, the host build's session time)."""
        return self.link.lockstep or bool(getattr(self.link, "session_clock", False))

    # -- traffic -------------------------------------------------------------
    def send(self, packed) -> None:
        """Write one frame; the tap records it as it reaches the wire (after any faults)."""
        self.link.write(packed[1])

    def pump(self, until_ns: int) -> None:
        """Take in what arrives until link time ``until_ns`` (lockstep: run the link there; else poll)."""
        if self.link.lockstep:
            self.ingest(self.link.advance_to(until_ns))
        else:
            self.ingest(self.link.poll(min(0.05, max(0.0, (until_ns - self.now_ns()) / 1e9))))

    def ingest(self, chunks) -> None:
        on_decoded = self.on_decoded
        for ch in chunks:
            self.heard_ns = ch.link_ns
            msgs = self.decoder.feed(ch.data)
            if on_decoded is not None:
                on_decoded(ch, msgs)
            for msg in msgs:
                self._pending.append((ch.link_ns, msg))
                self._observe(msg)

    def _observe(self, msg) -> None:
        """Side effects of any firmware message: reset detection, telemetry."""
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            # the host build's boot HEARTBEAT can go out before the rig opened its pty: after an injected
            # reset, the first HEARTBEAT ever seen is the new boot's
            unknown_then_reset = (self.boot_count is None and self.faults is not None
                                  and self.faults.injected("inj_resets") > 0)
            if (self.boot_count is not None and msg.custom_mode != self.boot_count) or unknown_then_reset:
                was = self.boot_count if self.boot_count is not None else "unknown"
                self.log(4, f"firmware reset detected: boot counter {was} -> {msg.custom_mode}")
                self.boot_count = msg.custom_mode
                raise SessionFailed("the firmware reset during the session (boot counter changed)",
                                    "check power and the reset line; the recording keeps everything up to here")
            self.boot_count = msg.custom_mode
        elif kind == "HIL_TELEMETRY":
            self.telemetry.append(msg)

    # -- waiting -------------------------------------------------------------
    def wait_for(self, predicate, timeout_s: float, what: str, poll_s: float = 0.005):
        """Pump the link until a pending message satisfies ``predicate``; never hangs."""
        link_limit = Timeout(timeout_s, clock=self.now_ns)
        wall_limit = Timeout(max(timeout_s * 4, timeout_s + 10.0))
        while True:
            for i, (t_ns, msg) in enumerate(self._pending):
                if predicate(msg):
                    del self._pending[: i + 1]
                    return t_ns, msg
            self._pending.clear()
            if link_limit.expired() or wall_limit.expired():
                raise LinkTimeout(f"no {what} from the firmware within {timeout_s:g} s on {self.cfg.target}",
                                  self.silence_hint())
            if self.link.lockstep:
                self.ingest(self.link.advance_to(min(link_limit.target_ns, self.now_ns() + int(poll_s * 1e9))))
            else:
                self.ingest(self.link.poll(min(poll_s * 10, link_limit.time_left())))

    def silence_hint(self) -> str:
        if self.cfg.kind == "serial":
            return ("check the port, that the board runs this firmware (hil flash --port ...), "
                    f"and that --baud {self.cfg.baud} matches the firmware's")
        return "the firmware may have crashed or be built from other sources: rebuild with 'make' and retry"

    # -- the replies of the control loop -------------------------------------
    def take_actuator(self, seq: int):
        """(arrival ns, msg) of the HIL_ACTUATOR answering sensor frame ``seq``, if it came."""
        for i, (t_ns, msg) in enumerate(self._pending):
            if msg.get_type() == "HIL_ACTUATOR" and msg.frame_seq == seq and not (msg.status & STATUS_LINK_LOSS):
                del self._pending[: i + 1]
                return t_ns, msg
        return None

    def take_link_loss(self):
        """(arrival ns, msg) of a LINK_LOSS HIL_ACTUATOR (the firmware zeroed its torques), if one came."""
        for i, (t_ns, msg) in enumerate(self._pending):
            if msg.get_type() == "HIL_ACTUATOR" and msg.status & STATUS_LINK_LOSS:
                del self._pending[: i + 1]
                self.log(3, f"firmware reports link loss at frame seq {msg.frame_seq}: zero torques")
                return t_ns, msg
        return None

    def drain_unsolicited(self) -> None:
        """Forget what came between steps, logging link-loss reports."""
        for _, msg in self._pending:
            if msg.get_type() == "HIL_ACTUATOR" and msg.status & STATUS_LINK_LOSS:
                self.log(3, "firmware reports link loss: torques forced to zero")
        self._pending.clear()
