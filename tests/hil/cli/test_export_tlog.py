"""Issue 32 item 7: ``hil export FILE --tlog`` writes a MAVProxy telemetry log that pymavlink's own
mavlogdump reads with ``--dialect mecanum_hil`` (installed by ``hil dialect --install``), message for
message and time for time; ``--raw-tx`` / ``--raw-rx`` are each direction's bytes; the output rule holds."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT
from hil.protocol import FrameDecoder
from hil.record import open_recording
from hil.session import Session, SessionConfig

MAVLOGDUMP = Path(sys.executable).with_name("mavlogdump.py")


def hil(*args):
    return subprocess.run([sys.executable, "-m", "hil", *args], cwd=ROOT, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def recording(tmp_path_factory, avr_elf):
    path = tmp_path_factory.mktemp("export") / "session.mcap"
    Session(SessionConfig(target="sim", duration_s=1.0, record=path)).run()
    return path


def mavlogdump(tlog: Path, types: str) -> list[dict]:
    r = subprocess.run([sys.executable, str(MAVLOGDUMP), "--dialect", "mecanum_hil", "--format", "json",
                        "--types", types, str(tlog)], capture_output=True, text=True, timeout=300,
                       env={**os.environ, "MAVLINK20": "1"})
    assert r.returncode == 0, r.stderr
    return [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]


def test_mavlogdump_reads_the_exported_tlog_message_for_message(tmp_path, recording):
    assert hil("dialect", "--install").returncode == 0
    assert "state here: current" in hil("dialect").stdout
    tlog = tmp_path / "session.tlog"
    r = hil("export", str(recording), "--tlog", str(tlog))
    assert r.returncode == 0, r.stderr
    assert "packets rig->firmware" in r.stdout and "1970" not in r.stdout
    rec = open_recording(recording)
    start_ns = int(rec.metadata["hil.session"]["started_unix_ns"])
    for topic, kind in (("/mavlink/rx/HIL_ACTUATOR", "HIL_ACTUATOR"), ("/mavlink/tx/HIL_SENSOR_FRAME",
                                                                          "HIL_SENSOR_FRAME")):
        recorded = [(log_ns, m) for _, log_ns, _, m in rec.iter_messages([topic])]
        dumped = mavlogdump(tlog, kind)
        assert len(dumped) == len(recorded) >= 100, kind
        for (log_ns, m), d in zip(recorded, dumped):
            assert d["meta"]["type"] == kind
            # the session's UTC start plus link time, to the tlog's microsecond
            assert abs(d["meta"]["timestamp"] * 1e6 - (start_ns + log_ns) / 1e3) <= 2.0   # us; the float print
            for field in ("time_us",) + (("frame_seq", "torque", "step_cycles") if kind == "HIL_ACTUATOR" else ()):
                assert d["data"][field] == m[field], (kind, field)


def test_raw_streams_are_each_directions_bytes(tmp_path, recording):
    tx, rx = tmp_path / "tx.bin", tmp_path / "rx.bin"
    r = hil("export", str(recording), "--raw-tx", str(tx), "--raw-rx", str(rx), "--json")
    assert r.returncode == 0, r.stderr
    rec = open_recording(recording)
    for path, topic in ((tx, "/link/tx"), (rx, "/link/rx")):
        assert path.read_bytes() == b"".join(raw.data for _, _, _, raw in rec.iter_messages([topic]))
    kinds = [m.get_type() for m in FrameDecoder().feed(rx.read_bytes())]
    assert kinds.count("HIL_ACTUATOR") == rec.summary()["/mavlink/rx/HIL_ACTUATOR"].count


def test_export_keeps_to_the_output_rule(tmp_path, recording):
    tlog = tmp_path / "mine.tlog"
    tlog.write_bytes(b"keep me")
    r = hil("export", str(recording), "--tlog", str(tlog))
    assert r.returncode == 2 and "--overwrite" in r.stderr and tlog.read_bytes() == b"keep me"
    before = recording.read_bytes()
    r = hil("export", str(recording), "--tlog", str(recording), "--overwrite")
    assert r.returncode == 2 and "same file as the input" in r.stderr and recording.read_bytes() == before
    r = hil("export", str(recording))
    assert r.returncode == 2 and "--tlog" in r.stderr
