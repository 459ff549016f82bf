"""The live view never holds a session (issue 27): an idle TCP connection to the live port, or a
subscribed viewer that never reads, does not keep ``hil run`` from exiting; the stuck viewer is
disconnected with its drops counted for it alone; SIGINT ends a session that has one; an IPv6
live host is printed as a URL a client can use."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from helpers.wsraw import stuck_viewer
from hil.live.server import LiveConfig, LiveServer, ws_url
from hil.record import open_recording
from hil.record.foxglove import foxglove_channels
from hil.session import Session, SessionConfig

ROOT = Path(__file__).resolve().parents[3]
URL = re.compile(r"live view on (ws://\S+)")
HANG = 600      # what "never exits" means here: far past any load (the session itself takes seconds)


def _start_run(tmp_path: Path, *extra: str) -> tuple[subprocess.Popen, str, int]:
    """``hil run ... --live 0`` in its own process; returns it, once its live URL is printed, with host and port."""
    cmd = [sys.executable, "-m", "hil", "run", "--profile", "paper", "--scenario", "rect", "--quiet",
           "--record", str(tmp_path / "R.mcap"), "--live", "0", *extra]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stderr.readline()
    m = URL.search(line)
    assert m, f"no live URL in {line!r}"
    host, port = re.match(r"ws://\[?([^\]]+?)\]?:(\d+)$", m.group(1)).groups()
    return proc, host, int(port)


def _finish(proc: subprocess.Popen, conn: socket.socket) -> tuple[str, str]:
    """Wait for ``hil run`` to exit by itself (killed after HANG s), then close the viewer's connection."""
    try:
        return proc.communicate(timeout=HANG)
    finally:
        conn.close()
        if proc.poll() is None:
            proc.kill()


def test_an_idle_tcp_connection_does_not_keep_hil_run_from_exiting(tmp_path, avr_elf):
    proc, host, port = _start_run(tmp_path, "--duration", "5", "--json")
    idle = socket.create_connection((host, port))      # connected, never says a word
    out, err = _finish(proc, idle)
    assert proc.returncode == 0, err
    figures = json.loads(out)
    assert figures["steps"] >= 500
    assert (tmp_path / "R.mcap").exists() and not (tmp_path / "R.partial.mcap").exists()
    rec = open_recording(tmp_path / "R.mcap")           # closed and indexed: the whole session is in it
    assert sum(1 for _ in rec.iter_messages(["/plant/truth"])) >= 500


def test_sigint_ends_a_session_that_has_an_idle_connection(tmp_path, avr_elf):
    proc, host, port = _start_run(tmp_path, "--duration", "400")
    idle = socket.create_connection((host, port))
    try:
        with socket.create_connection((host, port)):   # a second, half-open handshake too
            pass
        partial = tmp_path / "R.partial.mcap"
        for _ in range(HANG * 20):                      # the loop is running: its first flush is on disk
            if partial.exists() and partial.stat().st_size > 64 * 1024 or proc.poll() is not None:
                break
            threading.Event().wait(0.05)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=HANG)
    finally:
        idle.close()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert (tmp_path / "R.partial.mcap").exists(), "the interrupted session's recording was not kept"
    assert not (tmp_path / "R.mcap").exists()


def test_a_viewer_that_never_reads_is_disconnected_and_its_drops_are_its_own(tmp_path, avr_elf):
    url: list[str] = []
    live = LiveConfig(port=0, announce=url.append, wait_for_viewer_s=60.0, backlog=128)
    session = Session(SessionConfig(target="sim", duration_s=5.0, record=tmp_path / "s.mcap"), live=live)
    got = {"tf": 0}
    holder: dict = {}

    def viewers():
        while not url:
            threading.Event().wait(0.01)
        port = int(url[0].rsplit(":", 1)[1])
        holder["stuck"] = stuck_viewer("127.0.0.1", port)        # subscribes to every channel, never reads
        from websockets.sync.client import connect

        with connect(url[0], subprotocols=["foxglove.websocket.v1"], max_size=None) as ws:
            subscribed = False
            try:
                for frame in ws:
                    if isinstance(frame, str):
                        msg = json.loads(frame)
                        if msg.get("op") == "advertise" and not subscribed:
                            tf = next(c for c in msg["channels"] if c["topic"] == "/tf")
                            ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": tf["id"]}]}))
                            subscribed = True
                    else:
                        got["tf"] += 1
            except Exception:  # the server going away at the end
                pass

    t = threading.Thread(target=viewers, daemon=True)
    t.start()
    result = session.run()
    t.join(timeout=HANG)
    holder["stuck"].close()
    assert result.ok
    stats = session.live.viewer_stats
    assert len(stats) == 2
    stuck, reader = stats
    assert stuck.disconnected == "too slow (did not read)"
    assert stuck.dropped >= live.backlog                    # a whole backlog lost before it was dropped
    assert reader.dropped == 0 and reader.disconnected in ("", "left")
    assert 0 < got["tf"] <= reader.sent                    # it kept getting /tf (the last few may be in flight at the stop)


def test_the_summary_counts_drops_per_viewer(tmp_path, avr_elf):
    proc, host, port = _start_run(tmp_path, "--duration", "5", "--json", "--live-wait", "60")
    out, err = _finish(proc, stuck_viewer(host, port))
    assert proc.returncode == 0, err
    viewers = json.loads(out)["live_viewers"]
    assert len(viewers) == 1 and viewers[0]["dropped"] > 0    # counted (it was 0 with the frames piling up)
    assert viewers[0]["sent"] > 0 and viewers[0]["disconnected"] in ("too slow (did not read)", "left")


def test_an_ipv6_live_host_is_printed_in_brackets_and_serves():
    if not socket.has_ipv6:
        pytest.skip("this Python has no IPv6")
    assert ws_url("::1", 8765) == "ws://[::1]:8765" and ws_url("127.0.0.1", 1) == "ws://127.0.0.1:1"
    printed: list[str] = []
    server = LiveServer(LiveConfig(host="::1", port=0, announce=printed.append), foxglove_channels().values())
    try:
        assert printed == [f"ws://[::1]:{server.port}"]
        from websockets.sync.client import connect

        with connect(printed[0], subprotocols=["foxglove.websocket.v1"]) as ws:
            assert json.loads(ws.recv(timeout=30))["op"] == "serverInfo"
            adv = json.loads(ws.recv(timeout=30))
            assert adv["op"] == "advertise" and "/tf" in {c["topic"] for c in adv["channels"]}
    finally:
        server.close()


def test_both_foxglove_subprotocols_are_accepted_and_others_refused():
    server = LiveServer(LiveConfig(port=0), foxglove_channels().values())
    try:
        from websockets.exceptions import InvalidStatus
        from websockets.sync.client import connect

        for proto in ("foxglove.websocket.v1", "foxglove.sdk.v1"):
            with connect(server.url, subprotocols=[proto]) as ws:
                assert ws.subprotocol == proto
                assert json.loads(ws.recv(timeout=30))["op"] == "serverInfo"
        with pytest.raises(InvalidStatus) as refused:
            connect(server.url, subprotocols=["chat"])
        assert refused.value.response.status_code == 400
    finally:
        server.close()
