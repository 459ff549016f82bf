"""Client of the simavr_bridge binary protocol (tools/simavr_bridge/README.md).

One job: start the bridge process, encode requests, decode replies. Time is in AVR
cycles here; ``SimavrLink`` maps it to nanoseconds.
"""

from __future__ import annotations

import os
import struct
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from hil.link.errors import BridgeDied, BridgeNotBuilt, FirmwareLoadError
from hil.params import DEFAULT_BAUD, F_CPU_HZ
from hil.paths import BRIDGE_BINARY

HELLO = struct.Struct("<4sHHIII")
RUN_HEAD = struct.Struct("<cQBIQI")
MAGIC = b"SBRG"
PROTOCOL_VERSION = 1
MCU_STATES = ("running", "sleeping", "crashed", "done")
EXIT_USAGE = 2


@dataclass(frozen=True)
class BridgeConfig:
    """How to start the bridge: binary, firmware, MCU name, clock and nominal baud."""

    elf: Path
    bridge: Path = BRIDGE_BINARY
    mcu: str = "atmega2560"
    freq: int = F_CPU_HZ
    baud: int = DEFAULT_BAUD
    extra_args: tuple[str, ...] = ()     # further bridge options, e.g. ("--count-calls", "0x1a2,0x3b4")


@dataclass(frozen=True)
class Hello:
    """What the bridge announces on start."""

    version: int
    ramend: int
    freq: int
    baud: int
    cycles_per_byte: int


@dataclass(frozen=True)
class RunReply:
    """Answer to a run request: where the MCU stopped and what it transmitted.

    Named from the rig's side, as everywhere in the rig: ``tx_queued`` bytes the rig sent that
    the MCU's receiver has not taken yet, ``rx`` what the MCU transmitted (the rig receives),
    ``rx_cycles`` the cycle of each of those bytes.
    """

    cycle: int
    state: str
    tx_queued: int
    sleep_cycles: int
    rx: bytes
    rx_cycles: tuple[int, ...]


class BridgeClient:
    """A running simavr_bridge process and its request/reply protocol."""

    def __init__(self, config: BridgeConfig):
        self.config = config
        bridge = Path(config.bridge)
        if not bridge.is_file() or not os.access(bridge, os.X_OK):
            raise BridgeNotBuilt(
                f"simavr bridge not found at {bridge}",
                "run make -C tools/simavr_bridge (or make) first",
            )
        self._stderr = tempfile.TemporaryFile()
        self._proc = subprocess.Popen(
            [str(bridge), "--mcu", config.mcu, "--freq", str(config.freq),
             "--baud", str(config.baud), *config.extra_args, str(config.elf)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr,
        )
        raw = self._proc.stdout.read(HELLO.size)
        if len(raw) < HELLO.size:
            code = self._proc.wait()
            message = self.stderr_tail() or f"bridge exited with code {code} before its hello"
            if code == EXIT_USAGE:
                raise FirmwareLoadError(message)
            raise BridgeDied(f"simavr bridge exited with code {code}: {message}")
        magic, version, ramend, freq, baud, cpb = HELLO.unpack(raw)
        if magic != MAGIC or version != PROTOCOL_VERSION:
            self.close()
            raise BridgeDied(
                f"{bridge} speaks {magic!r} v{version}, expected {MAGIC!r} v{PROTOCOL_VERSION}",
                "rebuild it with make",
            )
        self.hello = Hello(version, ramend, freq, baud, cpb)

    # -- requests ------------------------------------------------------------
    def queue_tx(self, data: bytes) -> None:
        """Queue bytes the rig sends to the MCU's UART0 receiver (sent with the next flush)."""
        for i in range(0, len(data), 0xFFFF):
            part = data[i:i + 0xFFFF]
            self._send(b"I" + struct.pack("<H", len(part)) + part, flush=False)

    def run(self, target_cycle: int, idle_stop: int = 0) -> RunReply:
        """Run to target_cycle (or until idle_stop cycles of TX silence after a TX byte)."""
        self._send(struct.pack("<cQI", b"R", max(0, int(target_cycle)), int(idle_stop)))
        tag, cycle, state, tx_queued, sleep_cycles, n = RUN_HEAD.unpack(self._read(RUN_HEAD.size))
        self._expect(tag, b"r")
        body = self._read(9 * n) if n else b""
        cycles = struct.unpack_from(f"<{n}Q", body, n) if n else ()
        return RunReply(cycle, MCU_STATES[state] if state < len(MCU_STATES) else f"state{state}",
                        tx_queued, sleep_cycles, body[:n], cycles)

    def reset(self) -> int:
        """Reset the MCU (avr_reset); returns the cycle counter after the reset."""
        self._send(b"X")
        tag, cycle = struct.unpack("<cQ", self._read(9))
        self._expect(tag, b"x")
        return cycle

    def peek(self, addr: int, n: int) -> bytes:
        """Read n bytes of the data space (registers, I/O, SRAM) at addr."""
        self._send(struct.pack("<cHH", b"P", addr, n))
        tag, count = struct.unpack("<cH", self._read(3))
        self._expect(tag, b"p")
        return self._read(count)

    def irq_off(self) -> tuple[int, int]:
        """(cycles, flash byte address) of the longest stretch run with interrupts disabled since the last
        call (a bridge started with --irq-off; (0, 0) without it), then the figure starts again."""
        self._send(b"L")
        tag, cycles, pc = struct.unpack("<cQI", self._read(13))
        self._expect(tag, b"l")
        return cycles, pc

    def poke(self, addr: int, data: bytes) -> None:
        """Write bytes into SRAM at addr (no reply)."""
        self._send(struct.pack("<cHH", b"W", addr, len(data)) + bytes(data), flush=False)

    def close(self) -> int | None:
        """Ask the bridge to quit and wait for it; returns its exit code."""
        proc = self._proc
        if proc.poll() is None:
            try:
                proc.stdin.write(b"Q")
                proc.stdin.close()
            except (BrokenPipeError, OSError, ValueError):
                pass
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for stream in (proc.stdin, proc.stdout):
            try:
                stream.close()
            except (OSError, ValueError):
                pass
        if not self._stderr.closed:
            self._stderr.close()
        return proc.returncode

    def stderr_tail(self, limit: int = 2000) -> str:
        """The last lines the bridge wrote on stderr, stripped."""
        if self._stderr.closed:
            return ""
        self._stderr.seek(0, os.SEEK_END)
        size = self._stderr.tell()
        self._stderr.seek(max(0, size - limit))
        return self._stderr.read().decode(errors="replace").strip()

    def request(self, data: bytes, reply_size: int = 0, flush: bool = True) -> bytes:
        """Send a raw request (e.g. hil.link.pins' G/E/S/O) and read reply_size bytes of its reply."""
        self._send(data, flush=flush or reply_size > 0)
        return self._read(reply_size) if reply_size else b""

    def read_more(self, n: int) -> bytes:
        """The next n bytes of a reply whose length its head gave."""
        return self._read(n) if n else b""

    # -- plumbing ------------------------------------------------------------
    def _send(self, data: bytes, flush: bool = True) -> None:
        try:
            self._proc.stdin.write(data)
            if flush:
                self._proc.stdin.flush()
        except (BrokenPipeError, OSError, ValueError):
            self._died()

    def _read(self, n: int) -> bytes:
        data = self._proc.stdout.read(n)
        if len(data) < n:
            self._died()
        return data

    def _expect(self, tag: bytes, want: bytes) -> None:
        if tag != want:
            raise BridgeDied(f"bridge reply tag {tag!r}, expected {want!r}", "the protocol is out of sync: rebuild the bridge")

    def _died(self):
        code = self._proc.wait()
        tail = self.stderr_tail() or "(no message)"
        raise BridgeDied(f"simavr bridge died with exit code {code}: {tail.splitlines()[-1]}")
