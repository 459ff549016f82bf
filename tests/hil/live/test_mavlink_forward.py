"""MAVLink tools (issue 17 item 4): ``hil dialect --path`` names the generated module, and a mavutil
listener set up by its recipe (udpin on loopback) receives the firmware's HIL_ACTUATOR stream that
``--mavlink-forward`` mirrors during a simavr session: the same frames the recording holds."""

from __future__ import annotations

import json
import socket
import subprocess
import sys

import pytest

from hil.cli import main
from hil.live.forward import ForwardError, ForwardTarget
from hil.record import open_recording
from hil.session import Session, SessionConfig

LISTENER = r"""
import json, os, select, sys
os.environ["MAVLINK20"] = "1"
import pymavlink.dialects.v20 as v20
v20.__path__.append(os.path.dirname(sys.argv[1]))
from pymavlink import mavutil
m = mavutil.mavlink_connection("udpin:127.0.0.1:" + sys.argv[2], dialect="mecanum_hil")
print("ready", flush=True)
seen, done = [], False
while True:
    msg = m.recv_match(type="HIL_ACTUATOR", blocking=True, timeout=0.2)
    if msg is not None:
        seen.append(msg.time_us)
    elif done:
        break
    if not done and select.select([sys.stdin], [], [], 0)[0]:
        done = bool(sys.stdin.readline())
print(json.dumps(seen), flush=True)
"""


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_dialect_path_names_the_generated_module(capsys):
    assert main(["dialect", "--path"]) == 0
    path = capsys.readouterr().out.strip()
    assert path.endswith("mecanum_hil.py") and "HIL_ACTUATOR" in open(path).read()


def test_mavutil_receives_the_forwarded_firmware_stream(tmp_path, avr_elf, capsys):
    main(["dialect", "--path"])
    module = capsys.readouterr().out.strip()
    port = free_udp_port()
    listener = subprocess.Popen([sys.executable, "-c", LISTENER, module, str(port)], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, text=True)
    try:
        assert listener.stdout.readline().strip() == "ready"
        rec = tmp_path / "fwd.mcap"
        session = Session(SessionConfig(profile="paper", scenario="rect", target="sim", duration_s=0.5, record=rec),
                          mavlink_forward=f"udp:127.0.0.1:{port}")
        assert session.run().ok
        listener.stdin.write("done\n")
        listener.stdin.flush()
        seen = json.loads(listener.stdout.readline())
    finally:
        listener.kill()
        listener.wait(timeout=60)
    recorded = [m["time_us"] for _, _, _, m in open_recording(rec).iter_messages(["/mavlink/rx/HIL_ACTUATOR"])]
    assert session.forwarder.dropped == 0 and session.forwarder.datagrams > 0
    assert seen == recorded and len(seen) >= 45


@pytest.mark.parametrize("text", ["tcp:127.0.0.1:1", "udp:127.0.0.1", "udp::14550", "udp:h:99999"])
def test_a_bad_forward_address_is_refused(text):
    with pytest.raises(ForwardError):
        ForwardTarget.parse(text)
