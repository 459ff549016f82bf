"""The one recording point of a session: the firmware's end of the (possibly faulty) wire.

A ``TapLink`` sits directly on the transport, inside any fault injector, so each
direction is recorded once, raw and decoded from the same bytes: rig->firmware after
the tx faults (what the firmware received), firmware->rig before the rx faults (what
the firmware sent; the rig's damaged view shows in its own rig_* counters). The live
float64 twin is fed the frames decoded here, so /reference/step is computed from the
bytes on the wire, as ``hil check`` recomputes it.
"""

from __future__ import annotations

from typing import Callable

from ..protocol import FrameDecoder
from ..replay import TxRecord


class WireTap:
    """Callbacks for ``TapLink``: record raw and decoded bytes, feed the twin (either may be None)."""

    def __init__(self, recorder=None, twin=None, on_step: Callable[[dict], None] | None = None,
                 scene=None, forward=None):
        self.recorder = recorder
        self.scene = scene              # hil.record.foxglove.FoxgloveScene: Foxglove channels, or None
        self.forward = forward          # hil.live.forward.MavlinkForwarder: firmware bytes mirrored, or None
        self.twin = twin
        self.on_step = on_step
        self._board = twin is not None and twin.board is not None   # pins mode: the twin waits for the board
        self._tx_decoder = FrameDecoder() if twin is None or self._board else None
        self._rx_decoder = FrameDecoder()
        self._held: list[tuple[TxRecord, list[int]]] = []          # pins mode: writes waiting for the board

    def tx(self, data: bytes, host_ns: int, link_ns: int) -> None:
        rec, log_ns = self.recorder, max(0, link_ns)
        if rec is None and self.twin is None and self.scene is None:
            return
        if self._board:
            msgs, steps = self._tx_decoder.feed(data), []
            self._held.append((TxRecord(link_ns, host_ns, data),
                               [int(m.time_us) for m in msgs if m.get_type() == "HIL_SENSOR_FRAME"]))
        elif self.twin is not None:
            msgs, steps = self.twin.feed(TxRecord(link_ns, host_ns, data))
        else:
            msgs, steps = self._tx_decoder.feed(data), []
        if rec is not None:
            rec.raw("tx", data, host_ns, link_ns)
            for msg in msgs:
                rec.mavlink("tx", msg, log_ns)
            for step in steps:
                rec.json("/reference/step", step, log_ns)
        if self.scene is not None:
            for msg in msgs:
                self.scene.tx(msg, log_ns)
        if self.on_step is not None:
            for step in steps:
                self.on_step(step)

    def counters(self, link_ns: int, cycle: int, sleep_cycles: int) -> None:
        """The simavr bridge's cycle and slept-cycle counts at a write (hil check's awake cycles)."""
        if self.recorder is not None:
            self.recorder.json("/link/bridge", {"link_ns": link_ns, "cycle": cycle, "sleep_cycles": sleep_cycles},
                               max(0, link_ns))

    def rx(self, chunk, msgs=None) -> None:
        """What the firmware sent; ``msgs``: the messages already decoded from exactly this stream (the
        rig's own decoder, when nothing lies between it and the wire), else decoded here."""
        rec, scene = self.recorder, self.scene
        if self.forward is not None:
            self.forward.send(chunk.data)
        if rec is None and scene is None and not self._board:
            return
        if rec is not None:
            rec.raw("rx", chunk.data, chunk.host_ns, chunk.link_ns, chunk.cycles)
        log_ns = max(0, chunk.link_ns)
        for msg in self._rx_decoder.feed(chunk.data) if msgs is None else msgs:
            if rec is not None:
                rec.mavlink("rx", msg, log_ns)
            if scene is not None:
                scene.rx(msg, log_ns)
            if self._board and msg.get_type() == "HIL_BOARD_SENSORS":
                self._board_read(msg, log_ns)

    def _board_read(self, msg, log_ns: int) -> None:
        """Pins mode: the board's readings for one frame are in; the twin steps every write held up to
        that frame's (an earlier frame the board never answered is stepped on the link's values, as
        ``hil check`` does), recorded at this arrival."""
        t = int(msg.time_us)
        self.twin.board[t] = {"time_us": t, "enc": list(msg.enc), "gyro_z": msg.gyro_z, "heading": msg.heading,
                              "battery_mv": msg.battery_mv, "flags": msg.flags, "range_mm": list(msg.range_mm)}
        if not any(t in times for _, times in self._held):
            return
        while self._held:
            record, times = self._held.pop(0)
            _, steps = self.twin.feed(record)
            for fed in times:                   # stepped: its reading is no longer needed
                self.twin.board.pop(fed, None)
            for step in steps:
                if self.recorder is not None:
                    self.recorder.json("/reference/step", step, log_ns)
                if self.on_step is not None:
                    self.on_step(step)
            if t in times:
                break
