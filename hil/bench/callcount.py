"""The simavr bridge started with ``--count-calls``: exact dynamic counts of soft-float calls.

``CountingBridge`` is a ``BridgeClient`` whose bridge counts, after every instruction, entries
into given flash addresses (top-level calls only, with the cycles to their return); see
tools/simavr_bridge/README.md, request ``C``.
"""

from __future__ import annotations

import os
import struct
import subprocess
import tempfile
from dataclasses import dataclass

from hil.link.bridge import EXIT_USAGE, HELLO, MAGIC, PROTOCOL_VERSION, BridgeClient, BridgeConfig, Hello
from hil.link.errors import BridgeDied, BridgeNotBuilt, FirmwareLoadError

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
        self.config = config
        bridge = config.bridge
        if not bridge.is_file() or not os.access(bridge, os.X_OK):
            raise BridgeNotBuilt(f"simavr bridge not found at {bridge}", "run make build first")
        self._stderr = tempfile.TemporaryFile()
        self._proc = subprocess.Popen(
            [str(bridge), "--mcu", config.mcu, "--freq", str(config.freq), "--baud", str(config.baud),
             "--count-calls", ",".join(f"0x{a:x}" for a in addresses), str(config.elf)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr)
        raw = self._proc.stdout.read(HELLO.size)
        if len(raw) < HELLO.size:
            code = self._proc.wait()
            message = self.stderr_tail() or f"bridge exited with code {code} before its hello"
            if "--count-calls" in message or "unexpected argument" in message:
                message += " (rebuild the bridge: make build)"
            raise (FirmwareLoadError if code == EXIT_USAGE else BridgeDied)(message)
        magic, version, ramend, freq, baud, cpb = HELLO.unpack(raw)
        if magic != MAGIC or version != PROTOCOL_VERSION:
            self.close()
            raise BridgeDied(f"{bridge} speaks {magic!r} v{version}, expected {MAGIC!r} v{PROTOCOL_VERSION}",
                             "rebuild it with make build")
        self.hello = Hello(version, ramend, freq, baud, cpb)

    def call_counts(self) -> list[CallCount]:
        """Calls and cycles per counted address, cumulative since power-on."""
        self._send(b"C")
        tag, n = struct.unpack("<cH", self._read(3))
        self._expect(tag, b"c")
        body = self._read(COUNT_ENTRY.size * n)
        return [CallCount(*COUNT_ENTRY.unpack_from(body, i * COUNT_ENTRY.size)) for i in range(n)]
