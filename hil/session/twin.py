"""The live float64 twin: the reference pipeline fed the bytes that actually went on the wire.

It runs ``hil.replay.iter_reference`` (what ``hil check`` uses to recompute the
reference from a recording's /link/tx) one write at a time, so the /reference/step a
session records is, by construction, what check recomputes: bit for bit, faults included.
"""

from __future__ import annotations

import collections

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
        self._torque: dict[int, list[float]] = {}
        self._replies: dict[int, list[float]] = {}   # replies in before their twin step (pins mode: the
                                                     # twin waits for the board's HIL_BOARD_SENSORS)

    def expect(self, step: dict) -> None:
        """A twin step, to be compared with the firmware's reply to the same frame."""
        t = int(step["time_us"])
        fw = self._replies.pop(t, None)
        if fw is not None:
            self._compare(fw, step["torque"])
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
        self._compare(reply.torque, ref)

    def _trim(self, waiting: dict) -> None:
        while len(waiting) > self.KEEP:
            del waiting[next(iter(waiting))]

    def _compare(self, fw, ref) -> None:
        diff = max(abs(a - b) for a, b in zip(fw, ref))
        self.n += 1
        self.max_abs = max(self.max_abs, diff)
        self.sum_sq += diff * diff

    def figures(self) -> dict:
        return {"ref_torque_max_abs_err": self.max_abs,
                "ref_torque_rms_err": (self.sum_sq / self.n) ** 0.5 if self.n else 0.0,
                "ref_steps_compared": self.n}
