"""Live view (issue 17 item 3): a real WebSocket client speaks the Foxglove protocol to ``hil run
--live``'s server during a simavr session, subscribes to /tf, and gets the plant's true poses."""

from __future__ import annotations

import asyncio
import json
import math
import struct
import threading

import pytest
import websockets             # a test dependency (pyproject [test]): missing is an error, not a skip

from hil.live.server import LiveConfig
from hil.record import open_recording
from hil.session import Session, SessionConfig


async def _watch(url_box: list, ready: threading.Event, topics: tuple[str, ...]):
    """Connect, subscribe to ``topics``, collect (topic, log_ns, payload) until the server goes away."""
    from websockets.asyncio.client import connect

    while not url_box:
        await asyncio.sleep(0.01)
    got, subs = [], {}
    async with connect(url_box[0], subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"]) as ws:
        try:
            async for frame in ws:
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg.get("op") == "advertise":
                        req = []
                        for ch in msg["channels"]:
                            if ch["topic"] in topics:
                                subs[len(subs) + 1] = ch
                                req.append({"id": len(subs), "channelId": ch["id"]})
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": req}))
                    continue
                assert frame[0] == 0x01                            # MessageData
                sub, log_ns = struct.unpack_from("<IQ", frame, 1)
                got.append((subs[sub]["topic"], log_ns, json.loads(frame[13:]), subs[sub]))
        except websockets.ConnectionClosed:
            pass
    return got


def test_a_websocket_client_receives_the_plants_true_poses(tmp_path, avr_elf):
    rec = tmp_path / "live.mcap"
    url: list[str] = []
    live = LiveConfig(port=0, announce=url.append, wait_for_viewer_s=30.0)
    session = Session(SessionConfig(profile="paper", scenario="rect", target="sim", duration_s=1.0, record=rec), live=live)
    out: dict = {}

    def client():
        out["got"] = asyncio.run(_watch(url, threading.Event(), ("/tf", "/pose/estimate", "/plant/truth",
                                                                  "/mavlink/rx/HIL_ACTUATOR", "/events")))

    t = threading.Thread(target=client)
    t.start()
    result = session.run()
    t.join(timeout=30)
    assert result.ok and not t.is_alive()
    assert session.live.url.startswith("ws://127.0.0.1:")
    got = out["got"]
    tf = [(log, m, ch) for topic, log, m, ch in got if topic == "/tf"]
    assert tf[0][2]["schemaName"] == "foxglove.FrameTransform" and tf[0][2]["encoding"] == "json"
    truth = {log: m["pose"] for _, log, _, m in open_recording(rec).iter_messages(["/plant/truth"])}
    assert session.live.dropped == 0 and len(tf) > 50     # (the last frames may still be in flight at stop)
    for log, m, _ in tf:
        x, y, th = truth[log]
        assert (m["translation"]["x"], m["translation"]["y"]) == (x, y)
        assert math.isclose(2 * math.atan2(m["rotation"]["z"], m["rotation"]["w"]), th, abs_tol=1e-12)
    assert any(topic == "/pose/estimate" for topic, *_ in got)
    # the recording's own channels too, the same payloads
    rec_truth = [(log, m) for _, log, _, m in open_recording(rec).iter_messages(["/plant/truth"])]
    live_truth = [(log, m) for topic, log, m, _ in got if topic == "/plant/truth"]
    recorded = dict(rec_truth)
    assert len(live_truth) > 50 and all(recorded[log] == m for log, m in live_truth)
    acts = [m for topic, _, m, ch in got if topic == "/mavlink/rx/HIL_ACTUATOR"]
    assert len(acts) > 50 and all(len(m["torque"]) == 4 for m in acts)
    rec_events = {m["message"] for _, _, _, m in open_recording(rec).iter_messages(["/events"])}
    live_events = [m["message"] for topic, _, m, _ in got if topic == "/events"]
    assert live_events and set(live_events) <= rec_events


def test_a_full_queue_drops_and_counts_instead_of_blocking():
    from hil.live.server import LiveServer
    from hil.record.foxglove import foxglove_channels

    spec = foxglove_channels()["/tf"]
    server = LiveServer(LiveConfig(port=0, queue_size=1), [spec])
    try:
        server._listener.viewers["/tf"] = 1      # as if a viewer watched /tf
        server._queue.put(None)                 # the pump thread stops: nothing drains the queue now
        server._thread.join(timeout=5)
        for k in range(100):                    # never blocks
            server.sink(spec, b"{}", k)
        assert server.dropped == 99
    finally:
        server._server.stop()


def test_a_topic_nobody_watches_is_not_even_queued():
    from hil.live.server import LiveServer
    from hil.record.foxglove import foxglove_channels

    spec = foxglove_channels()["/tf"]
    server = LiveServer(LiveConfig(port=0, queue_size=1), [spec])
    try:
        for k in range(100):
            server.sink(spec, b"{}", k)
        assert server.dropped == 0 and server._queue.qsize() == 0
    finally:
        server.close()


def test_a_taken_port_is_one_line_and_exit_2(tmp_path, avr_elf, capsys):
    import socket

    from hil.cli import main

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        rec = tmp_path / "r.mcap"
        assert main(["run", "--duration", "0.2", "--quiet", "--live", str(port), "--record", str(rec)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"could not listen on 127.0.0.1:{port}" in err[0] and "--live 0" in err[0]
    assert not rec.exists()
