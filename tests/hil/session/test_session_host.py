"""End to end against the host build: over its pty, through mavutil, through RFC 2217."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import time

import pytest

from hil import dialect
from hil.session import Session, SessionConfig, VerdictCriteria

# real time on a shared, loaded machine: the rig itself can pause past a deadline, so these
# transport tests relax the real-time criteria explicitly (the verdict's defaults would fail them)
# (at load 15-18, 85 of 200 frames were answered in time over RFC 2217 and 0.5 failed: transport is judged
# by the replies that came, CRC errors and the numerics, not by how many beat the clock)
LOADED_MACHINE = VerdictCriteria(min_reply_fraction=0.1, max_deadline_miss_fraction=1.0)


@pytest.fixture
def host_pty(host_binary):
    """The host build on its own (real-time clock), and the path of its pty."""
    proc = subprocess.Popen([str(host_binary), "--clock", "monotonic"], stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline().strip()
        assert line.startswith("PTY "), f"host build said {line!r}"
        yield line.split(" ", 1)[1]
    finally:
        proc.terminate()
        proc.wait(timeout=5)


def test_host_lockstep_session_tracks_and_matches_reference(tmp_path, host_binary):
    res = Session(SessionConfig(profile="paper", target="host", scenario="rect", controller="ah2", duration_s=5.0, seed=3,
                                record=tmp_path / "host.mcap")).run()
    assert res.ok and res.identity["board"] == "host"
    assert res.timing["steps"] == 500
    assert res.link["crc_errors"] == 0 and res.link["seq_gaps"] == 0
    assert res.reference["ref_steps_compared"] == 500
    assert res.reference["ref_torque_max_abs_err"] < 1e-4
    from hil.record import open_recording

    summary = open_recording(res.record).summary()
    assert summary["/mavlink/rx/HIL_ACTUATOR"].count >= 500


def test_host_lockstep_torques_are_reproducible(tmp_path, host_binary):
    def torques(name):
        res = Session(SessionConfig(profile="paper", scenario="rect", target="host", duration_s=2.0, seed=5, record=tmp_path / name)).run()
        from hil.record import open_recording

        return [p["torque"] for _, _, _, p in open_recording(res.record).iter_messages(["/mavlink/rx/HIL_ACTUATOR"])]

    a, b = torques("a.mcap"), torques("b.mcap")
    assert len(a) == 200 and a == b


def test_mavutil_client_sees_heartbeat_and_telemetry(host_pty):
    """A stock MAVLink client (pymavlink's mavutil) talks to the host build's port."""
    name = dialect.enable_mavutil()
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(host_pty, baud=500000, dialect=name, source_system=250)
    try:
        hb = conn.wait_heartbeat(timeout=5)
        assert hb is not None and hb.get_type() == "HEARTBEAT"
        conn.mav.heartbeat_send(6, 8, 0, 0, 4)
        info = conn.recv_match(type="HIL_FIRMWARE_INFO", blocking=True, timeout=5)
        assert info is not None and info.dialect_hash == dialect.dialect_hash()
        conn.mav.hil_reset_send([1.0, 5.0, 0.0], 0)
        tel = conn.recv_match(type="HIL_TELEMETRY", blocking=True, timeout=5)
        assert tel is not None
        assert list(tel.est_pos)[:2] == pytest.approx([1.0, 5.0])
    finally:
        conn.close()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def listening(port: int) -> bool:
    """True once a TCP socket listens on 127.0.0.1:port (from /proc/net/tcp, state 0A)."""
    with open("/proc/net/tcp") as fh:
        for line in fh.readlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            if state == "0A" and int(local.split(":")[1], 16) == port:
                return True
    return False


@pytest.fixture
def rfc2217_url(host_pty):
    """ser2net serving the host build's pty as RFC 2217 on a loopback port."""
    exe = shutil.which("ser2net")
    if exe is None:
        pytest.fail("ser2net is missing: run 'make setup' (tools/setup.sh installs it)")
    port = free_port()
    yaml = (f"connection: &hil#  accepter: telnet(rfc2217),tcp,127.0.0.1,{port}#"
            f"  connector: serialdev,{host_pty},500000n81,local#  options:#    mdns: false")
    proc = subprocess.Popen([exe, "-n", "-Y", yaml], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:     # listening, seen without connecting (ser2net serves one client)
            if listening(port):
                break
            time.sleep(0.05)
        else:
            pytest.fail(f"ser2net did not listen on {port}: {proc.stdout.read1(2000) if proc.stdout else ''}")
        # a pty has no modem lines, so ser2net never acknowledges SET_CONTROL (DTR/RTS):
        # pyserial's ign_set_control option stops it waiting for that acknowledgement
        yield f"rfc2217://127.0.0.1:{port}?ign_set_control"
    finally:
        proc.terminate()
        proc.wait(timeout=5)


def test_rfc2217_session_against_host_build(rfc2217_url, tmp_path):
    res = Session(SessionConfig(profile="paper", target=rfc2217_url, scenario="rect", controller="h2", duration_s=2.0,
                                realtime=True, reset_on_open=False, record=tmp_path / "rfc.mcap",
                                verdict=LOADED_MACHINE)).run()
    assert res.ok and res.identity["board"] == "host"
    assert res.timing["steps"] == 200
    assert res.link["crc_errors"] == 0
    assert res.reference["ref_torque_max_abs_err"] < 1e-4


def test_realtime_session_is_paced_by_the_wall_clock(tmp_path, host_binary):
    res = Session(SessionConfig(profile="paper", scenario="rect", target="host", duration_s=1.0, seed=2, realtime=True,
                                record=tmp_path / "rt.mcap", verdict=LOADED_MACHINE)).run()
    assert res.ok and res.timing["steps"] == 100
    assert res.wall_s >= 0.95                     # 1 s of plant time takes 1 s of wall time
    for key in ("deadline_misses", "latency_ms_median", "latency_ms_p99", "period_jitter_ms"):
        assert res.timing[key] is not None and res.timing[key] >= 0
    # on a loaded machine the rig itself can pause for > 3 periods: the board then trips its
    # link-loss failsafe (real time is real), and its estimator re-baselines; otherwise it matches
    if res.link["fw_link_losses"] == 0:
        assert res.reference["ref_torque_max_abs_err"] < 1e-4
    # ...and unconditionally: every reply up to the first link-loss one matches the twin's step for the
    # same frame (the first frame is always answered before a loss can trip, so this is never empty)
    from hil.record import open_recording
    from hil.session.config import STATUS_LINK_LOSS

    rec = open_recording(res.record)
    twin = {p["time_us"]: p["torque"] for _, _, _, p in rec.iter_messages(["/reference/step"])}
    fw = []
    for _, _, _, p in rec.iter_messages(["/mavlink/rx/HIL_ACTUATOR"]):
        if p["status"] & STATUS_LINK_LOSS:        # the estimator re-baselines from here
            break
        if p["time_us"] in twin:
            fw.append((p["torque"], twin[p["time_us"]]))
    assert len(fw) >= 1
    assert all(abs(a - b) < 1e-4 for f, r in fw for a, b in zip(f, r))      # all(): a NaN fails, max() drops it
    if res.link["fw_link_losses"] == 0:
        assert len(fw) == res.reference["ref_steps_compared"] == 100
