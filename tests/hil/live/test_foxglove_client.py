"""Issue 32 item 2 with Foxglove's own client (npm @foxglove/ws-protocol, tools/ws-client/watch.cjs):
a viewer that joins ``hil run --live`` after the start gets the static scene (arena walls, robot,
desired path) at once, speaking the published subprotocol foxglove.websocket.v1."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from conftest import ROOT, require
from hil.record import open_recording

WATCH = ROOT / "tools" / "ws-client" / "watch.cjs"
HANG = 600


@pytest.fixture(scope="module")
def watch() -> list[str]:
    require(ROOT / "tools" / "ws-client" / "node_modules" / "@foxglove" / "ws-protocol" / "package.json")
    node = shutil.which("node")
    if node is None:
        pytest.fail("node is missing: run 'make setup' (tools/setup.sh installs nodejs and tools/ws-client)")
    return [node, str(WATCH)]


def _wait_for(cond) -> None:
    for _ in range(HANG * 20):
        if cond():
            return
        threading.Event().wait(0.05)
    raise AssertionError("timed out")


def test_a_viewer_that_joins_after_the_start_gets_the_scene(tmp_path, avr_elf, watch):
    rec = tmp_path / "R.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "hil", "run", "--profile", "paper", "--scenario", "field",
                             "--duration", "300", "--quiet", "--record", str(rec), "--live", "0"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = proc.stderr.readline().split("live view on ")[1].split()[0]
        partial = tmp_path / "R.partial.mcap"
        # well past the start: the scene was published once, seconds of session ago
        _wait_for(lambda: proc.poll() is not None or partial.exists() and partial.stat().st_size > 256 * 1024)
        assert proc.poll() is None, proc.stderr.read()
        viewer = subprocess.run([*watch, url, "/scene/arena", "/scene/robot", "/path/desired", "/tf",
                                 "--timeout", "120"], capture_output=True, text=True, timeout=HANG)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=HANG)
    assert viewer.returncode == 0, viewer.stdout[-2000:] + viewer.stderr
    events = [json.loads(line) for line in viewer.stdout.splitlines()]
    assert events[0]["event"] == "serverInfo" and events[0]["subprotocol"] == "foxglove.websocket.v1"
    assert events[-1] == {"event": "done", "reason": "all topics received"}
    got = {e["topic"]: e for e in events if e["event"] == "message"}
    assert got["/scene/arena"]["schemaName"] == "foxglove.SceneUpdate"
    assert got["/path/desired"]["schemaName"] == "foxglove.PosesInFrame"
    walls = got["/scene/arena"]["data"]["entities"][0]["lines"]
    assert len(walls) == 2 and len(walls[0]["points"]) == 4             # the field's four walls, floor and top
    assert got["/scene/robot"]["data"]["entities"][0]["cubes"]
    first_tf = min(int(e["logTime"]) for e in events if e.get("topic") == "/tf")
    assert first_tf > 1_000_000_000           # it joined after the start: its first pose is a second or more in
    # the very messages the recording holds, not a look-alike
    kept = next(p for p in (rec, tmp_path / "R.partial.mcap") if p.exists())
    recorded = {topic: m for topic, _, _, m in open_recording(kept).iter_messages(
        ["/scene/arena", "/scene/robot", "/path/desired"])}
    for topic in ("/scene/arena", "/scene/robot", "/path/desired"):
        assert got[topic]["data"] == recorded[topic], topic
