"""``hil replay --target sim`` of a pins-mode recording: the recorded pin requests go to the bridge at
their recorded cycles (before the link bytes of the same cycle, as the rig sent them), and the
bridge's pin events are recorded again (/pins/out), so the two can be compared byte for byte."""

from __future__ import annotations

import struct

from .errors import ConfigError
from .link import pins as P
from .record.pins import PINS_IN, PINS_OUT, RECORD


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

