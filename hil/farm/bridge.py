"""A local pty in front of an RFC 2217 port, for programs that open only device paths (avrdude).

The RFC 2217 connection is opened when the program first writes, and its DTR pulsed then: that is the
Arduino auto-reset (a Mega behind ser2net resets on DTR; a virtual Mega, whose pty has no DTR, resets when
ser2net opens it, which the connection does). The program's first bytes wait until the board is out of reset
and its bootloader listens, as they would on a Mega's own USB port.
"""

from __future__ import annotations

import os
import select
import threading
import time
import tty

import serial

RESET_HOLD_S = 0.15          # a Mega's reset start-up (16K CK + 65 ms), with margin, before the first byte goes


class PtyBridge:
    """``path`` is the pty to give the program; bytes go both ways to ``url`` until ``close()``."""

    def __init__(self, url: str, baud: int):
        self.url, self.baud = url, baud
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)           # kept open: the master never reads EIO between the program's opens
        self.path = os.ttyname(self._slave)
        self.port = None
        self.error: str | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="pty-bridge", daemon=True)
        self._thread.start()

    def _connect(self) -> None:
        port = serial.serial_for_url(self.url, baudrate=self.baud, timeout=0.01)
        port.dtr = False
        time.sleep(0.05)
        port.dtr = True
        time.sleep(RESET_HOLD_S)
        port.reset_input_buffer()
        self.port = port
        threading.Thread(target=self._from_port, name="pty-bridge-rx", daemon=True).start()

    def _run(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.master], [], [], 0.1)
            if not ready:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                continue
            try:
                if self.port is None:
                    self._connect()
                self.port.write(data)
            except (serial.SerialException, OSError) as exc:
                self.error = f"{self.url}: {exc}"
                return

    def _from_port(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.port.read(self.port.in_waiting or 1)
            except (serial.SerialException, OSError) as exc:
                self.error = f"{self.url}: {exc}"
                return
            if data:
                os.write(self.master, data)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        if self.port is not None:
            try:
                self.port.close()
            except (serial.SerialException, OSError):
                pass
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
