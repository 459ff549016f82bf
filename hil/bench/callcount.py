"""The simavr bridge started with ``--count-calls``: exact dynamic counts of soft-float calls.

``CountingBridge`` is a ``BridgeClient`` whose bridge counts, after every instruction, entries
into given flash addresses (top-level calls only, with the cycles to their return); see
tools/simavr_bridge/README.md, request ``C``.
"""

from __future__ import annotations

import dataclasses

import struct
from dataclasses import dataclass

from hil.link.bridge import BridgeClient, BridgeConfig

COUNT_ENTRY = struct.Struct("<IQQ")


@dataclass(frozen=True)
class CallCount:
    """Totals for one counted address since power-on."""

    addr: int
    calls: int
    cycles: int


class CountingBridge(BridgeClient):
    """A bridge process that also counts calls into ``addresses`` (flash byte addresses)."""

    def __init__(self, config: BridgeConfig, addresses: list[int]):  # noqa: D107 - starts the process
        if not addresses:
            raise ValueError("CountingBridge needs at least one address; use BridgeClient otherwise")
        counting = ("--count-calls", ",".join(f"0x{a:x}" for a in addresses))
        super().__init__(dataclasses.replace(config, extra_args=config.extra_args + counting))

    def call_counts(self) -> list[CallCount]:
        """Calls and cycles per counted address, cumulative since power-on."""
        self._send(b"C")
        tag, n = struct.unpack("<cH", self._read(3))
        self._expect(tag, b"c")
        body = self._read(COUNT_ENTRY.size * n)
        return [CallCount(*COUNT_ENTRY.unpack_from(body, i * COUNT_ENTRY.size)) for i in range(n)]
