"""``hil golden`` itself (issue 34 item 4): regenerate the rect-ah2 golden for its first 3 s and compare it
message by message with the committed one, with oracles of its own: the trajectory fields must be equal,
the frame times and sequence numbers equal, the torques within hil check's numerics tolerance, and the
flash/SRAM it stamps equal to the ELF's section headers read here (not through avr-size, as it does)."""
from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

from hil.record import open_recording
from helpers.elf import elf_section_sizes
from helpers.sessions import hil

ROOT = Path(__file__).resolve().parents[3]
GOLDEN = ROOT / "recordings" / "golden" / "rect-ah2.mcap"
SECONDS = 3.0


def _until(rec, topic: str, t_us: float) -> list[dict]:
    return [p for _, _, _, p in rec.iter_messages([topic]) if p["time_us"] < t_us]


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory, avr_elf):
    out = tmp_path_factory.mktemp("golden")
    done = hil("golden", "--out", out, "--only", "rect-ah2", "--duration", SECONDS, "--json")
    assert done.returncode == 0, done.stderr
    return out, json.loads(done.stdout)


def test_hil_golden_writes_only_the_asked_file_complete(regenerated):
    out, report = regenerated
    assert sorted(p.name for p in out.iterdir()) == ["rect-ah2.mcap"]     # no partial or temporary file left
    rec = open_recording(out / "rect-ah2.mcap")
    assert not rec.truncated and (out / "rect-ah2.mcap").stat().st_size <= 2 * 1024 * 1024
    assert "rect-ah2" in json.dumps(report)
    g = rec.metadata["hil.golden"]
    assert (g["scenario"], g["controller"], g["profile"], g["io"]) == ("rect", "ah2", "paper", "serial")
    assert float(g["duration_s"]) == SECONDS


def test_the_stamped_sizes_are_the_elf_s_own(regenerated, avr_elf):
    g = open_recording(regenerated[0] / "rect-ah2.mcap").metadata["hil.golden"]
    sec = elf_section_sizes(avr_elf)
    assert int(g["flash_bytes"]) == sec[".text"] + sec[".data"]
    assert int(g["sram_static_bytes"]) == sec[".data"] + sec[".bss"] + sec.get(".noinit", 0)


def test_regenerated_golden_matches_the_committed_one_message_by_message(regenerated):
    out, _ = regenerated
    new, old = open_recording(out / "rect-ah2.mcap"), open_recording(GOLDEN)
    assert set(new.summary()) == set(old.summary())                      # the same channels
    t_us = SECONDS * 1e6
    frames_new, frames_old = (_until(r, "/mavlink/tx/HIL_SENSOR_FRAME", t_us) for r in (new, old))
    assert len(frames_new) == len(frames_old) == int(SECONDS * 100)
    for a, b in zip(frames_new, frames_old):
        assert a["time_us"] == b["time_us"]
        for key in ("desired_pos", "desired_vel", "desired_acc"):           # the trajectory: the firmware's not in it
            assert a[key] == b[key], (a["time_us"], key)
    tol = tomllib.loads((ROOT / "hil" / "tolerances.toml").read_text())["numerics"]["torque"]["max_abs"]
    for topic in ("/mavlink/rx/HIL_ACTUATOR", "/reference/step"):
        new_msgs, old_msgs = _until(new, topic, t_us), _until(old, topic, t_us)
        assert len(new_msgs) == len(old_msgs) == int(SECONDS * 100), topic
        for a, b in zip(new_msgs, old_msgs):
            assert a["time_us"] == b["time_us"]
            assert all(abs(x - y) <= tol for x, y in zip(a["torque"], b["torque"])), (topic, a["time_us"])
            if topic == "/mavlink/rx/HIL_ACTUATOR":
                assert (a["frame_seq"], a["status"], a["mode"]) == (b["frame_seq"], b["status"], b["mode"])
