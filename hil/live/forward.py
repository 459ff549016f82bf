"""``hil run --mavlink-forward udp:HOST:PORT``: the firmware's raw byte stream mirrored as UDP datagrams.

mavutil (``udpin:HOST:PORT``) and MAVProxy (``--master=udpin:...``) parse the datagrams as they
would a telemetry radio's stream. Sending never blocks the session: a datagram the OS refuses is
counted and dropped.
"""

from __future__ import annotations

import socket
from dataclasses import dataclass

from ..errors import HilError


class ForwardError(HilError):
    """A --mavlink-forward address that cannot be used."""

    exit_code = 2


@dataclass(frozen=True)
class ForwardTarget:
    host: str
    port: int

    @classmethod
    def parse(cls, text: str) -> "ForwardTarget":
        """'udp:HOST:PORT' (also 'udpout:HOST:PORT', as mavutil writes it; an IPv6 HOST in brackets)."""
        kind, _, rest = text.partition(":")
        host, _, port = rest.rpartition(":")
        if host.startswith("[") and host.endswith("]"):     # udp:[::1]:14550, an IPv6 address in brackets
            host = host[1:-1]
        if kind not in ("udp", "udpout") or not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ForwardError(f"--mavlink-forward {text!r} is not udp:HOST:PORT",
                               "e.g. --mavlink-forward udp:127.0.0.1:14550")
        return cls(host, int(port))


class MavlinkForwarder:
    """Sends each burst of firmware->rig bytes as one UDP datagram to ``target``."""

    def __init__(self, target: ForwardTarget):
        self.target = target
        try:
            self._addr = socket.getaddrinfo(target.host, target.port, type=socket.SOCK_DGRAM)[0]
        except socket.gaierror as exc:
            raise ForwardError(f"--mavlink-forward host {target.host!r} does not resolve ({exc})",
                               "pass an address such as 127.0.0.1") from None
        self._sock = socket.socket(self._addr[0], socket.SOCK_DGRAM)
        self._sock.setblocking(False)
        self.datagrams = 0
        self.bytes = 0
        self.dropped = 0

    def send(self, data: bytes) -> None:
        if not data:
            return
        try:
            self._sock.sendto(data, self._addr[4])
            self.datagrams += 1
            self.bytes += len(data)
        except OSError:          # nobody listening (ECONNREFUSED), a full buffer: drop, count
            self.dropped += 1

    def close(self) -> None:
        self._sock.close()
