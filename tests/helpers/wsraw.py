"""A bare WebSocket client on a raw socket (tests only): handshake, read the first text frames, send
a subscription, and then never read again, as a stuck viewer does."""

from __future__ import annotations

import base64
import json
import os
import socket
import struct


def _read_exact(sock: socket.socket, n: int) -> bytes:
    out = b""
    while len(out) < n:
        chunk = sock.recv(n - len(out))
        if not chunk:
            raise ConnectionError("closed")
        out += chunk
    return out


def read_frame(sock: socket.socket) -> tuple[int, bytes]:
    """One unmasked server frame: (opcode, payload)."""
    b0, b1 = _read_exact(sock, 2)
    n = b1 & 0x7F
    if n == 126:
        n = struct.unpack(">H", _read_exact(sock, 2))[0]
    elif n == 127:
        n = struct.unpack(">Q", _read_exact(sock, 8))[0]
    return b0 & 0x0F, _read_exact(sock, n)


def send_text(sock: socket.socket, text: str) -> None:
    data, mask = text.encode(), os.urandom(4)
    head = bytes([0x81])
    head += bytes([0x80 | len(data)]) if len(data) < 126 else bytes([0x80 | 126]) + struct.pack(">H", len(data))
    sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))


def stuck_viewer(host: str, port: int, subprotocol: str = "foxglove.websocket.v1",
                 rcvbuf: int = 4096) -> socket.socket:
    """Connect, take serverInfo and advertise, subscribe to every channel; the caller never reads again."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)     # before connect: the window stays small
    sock.connect((host, port))
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                  f"Sec-WebSocket-Protocol: {subprotocol}\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        head += _read_exact(sock, 1)
    assert head.startswith(b"HTTP/1.1 101"), head
    channels = []
    while not channels:
        op, payload = read_frame(sock)
        if op == 1:
            msg = json.loads(payload)
            if msg.get("op") == "advertise":
                channels = msg["channels"]
    send_text(sock, json.dumps({"op": "subscribe",
                                "subscriptions": [{"id": k + 1, "channelId": ch["id"]} for k, ch in enumerate(channels)]}))
    return sock
