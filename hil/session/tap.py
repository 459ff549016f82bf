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
        self._tx_decoder = FrameDecoder() if twin is None else None
        self._rx_decoder = FrameDecoder()

    def tx(self, data: bytes, host_ns: int, link_ns: int) -> None:
        rec, log_ns = self.recorder, max(0, link_ns)
        if rec is None and self.twin is None and self.scene is None:
            return
        if self.twin is not None:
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

    def rx(self, chunk, msgs=None) -> None:
        """What the firmware sent; ``msgs``: the messages already decoded from exactly this stream (the
        rig's own decoder, when nothing lies between it and the wire), else decoded here."""
        rec, scene = self.recorder, self.scene
        if self.forward is not None:
            self.forward.send(chunk.data)
        if rec is None and scene is None:
            return
        if rec is not None:
            rec.raw("rx", chunk.data, chunk.host_ns, chunk.link_ns, chunk.cycles)
        log_ns = max(0, chunk.link_ns)
        for msg in self._rx_decoder.feed(chunk.data) if msgs is None else msgs:
            if rec is not None:
                rec.mavlink("rx", msg, log_ns)
            if scene is not None:
                scene.rx(msg, log_ns)
