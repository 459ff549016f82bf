"""The live float64 twin: the reference pipeline fed the bytes that actually went on the wire.

It runs ``hil.replay.iter_reference`` (what ``hil check`` uses to recompute the
reference from a recording's /link/tx) one write at a time, so the /reference/step a
session records is, by construction, what check recomputes: bit for bit, faults included.
"""

from __future__ import annotations

import collections
import math

from ..replay import TxRecord, iter_reference


class LiveReference:
    """``feed(TxRecord) -> (decoded messages, reference steps)`` for each write to the firmware.

    ``board``: the HIL_BOARD_SENSORS seen so far by time_us (pins mode, filled by the tap), which
    iter_reference steps each frame on; the tap then feeds a frame only once its reading is in."""

    def __init__(self, board: dict | None = None) -> None:
        self.notes: list[str] = []          # values the reference refused (the board refuses them too)
        self.board = board
        self._inbox: collections.deque[TxRecord] = collections.deque()
        self._run = iter_reference(self._records(), self.notes, board)

    def _records(self):
        """The records iter_reference reads: exactly the one ``feed`` just queued, each time it asks."""
        while True:
            yield self._inbox.popleft()

    def feed(self, record: TxRecord) -> tuple[list, list[dict]]:
        self._inbox.append(record)
        _, msgs, steps = next(self._run)
        return msgs, steps


class Agreement:
    """Running agreement of the firmware's torques with the twin's for the same sensor frame (time_us)."""

    KEEP = 256                               # twin steps kept waiting for their reply

    def __init__(self) -> None:
        self.n = 0
        self.max_abs = 0.0
        self.sum_sq = 0.0
        self.nonfinite = 0                   # compared pairs with a NaN or inf on either side
        self.nonfinite_twin = 0              # of which the twin's side was not finite (the firmware's was)
        self.first_nonfinite: str | None = None   # where the first came from (which side, frame, wheel)
        self._torque: dict[int, list[float]] = {}
        self._replies: dict[int, list[float]] = {}   # replies in before their twin step (pins mode: the
                                                     # twin waits for the board's HIL_BOARD_SENSORS)

    def expect(self, step: dict) -> None:
        """A twin step, to be compared with the firmware's reply to the same frame."""
        t = int(step["time_us"])
        fw = self._replies.pop(t, None)
        if fw is not None:
            self._compare(fw, step["torque"], t)
            return
        self._torque[t] = step["torque"]
        self._trim(self._torque)

    def add(self, reply) -> None:
        """The firmware's answering HIL_ACTUATOR."""
        t = int(reply.time_us)
        ref = self._torque.pop(t, None)
        if ref is None:
            self._replies[t] = list(reply.torque)
            self._trim(self._replies)
            return
        self._compare(reply.torque, ref, t)

    def _trim(self, waiting: dict) -> None:
        while len(waiting) > self.KEEP:
            del waiting[next(iter(waiting))]

    def _compare(self, fw, ref, time_us: int) -> None:
        self.n += 1
        where = _nonfinite(fw, "firmware's HIL_ACTUATOR")
        if where is None:
            where = _nonfinite(ref, "float64 twin")
            self.nonfinite_twin += where is not None
        if where is not None:                # max() would swallow a NaN (max(0.0, nan) == 0.0): count it
            self.nonfinite += 1
            if self.first_nonfinite is None:
                self.first_nonfinite = f"{where} for the frame at time_us={time_us}"
            return
        diff = 0.0
        for a, b in zip(fw, ref):
            d = abs(a - b)
            if d > diff:
                diff = d
        if diff > self.max_abs:
            self.max_abs = diff
        self.sum_sq += diff * diff

    def figures(self) -> dict:
        """The agreement figures; the error figures are None (not measured) once a non-finite torque was seen."""
        finite = self.n - self.nonfinite
        bad = self.nonfinite > 0
        return {"ref_torque_max_abs_err": None if bad else self.max_abs,
                "ref_torque_rms_err": None if bad else ((self.sum_sq / finite) ** 0.5 if finite else 0.0),
                "ref_steps_compared": self.n,
                "ref_torque_nonfinite": self.nonfinite,
                "ref_torque_first_nonfinite": self.first_nonfinite}


WHEELS = ("FL", "FR", "RL", "RR")


def _nonfinite(torque, side: str) -> str | None:
    """'<side> torque <wheel> = nan' for the first non-finite wheel torque, None when all four are finite."""
    for i, v in enumerate(torque):
        if not math.isfinite(v):
            return f"{side} torque {WHEELS[i] if i < len(WHEELS) else i} = {v!r}"
    return None
