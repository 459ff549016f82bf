"""A real 400 Hz session at 1,000,000 baud under simavr (issue 15 item 3): the AVR build made for that baud
closes the loop (the verdict passes), ``hil check`` on its recording holds the step and the loop iteration to
the 400 Hz budget, and the firmware's reply is back within the period (emulated time, from the recording)."""
from __future__ import annotations

import json
import statistics

import pytest

from hil.protocol import FrameDecoder
from hil.record import open_recording
from tests.helpers.firmware import build_firmware
from tests.helpers.sessions import hil

RATE_HZ, BAUD = 400, 1000000
PERIOD_NS = 1_000_000_000 // RATE_HZ


@pytest.fixture(scope="module")
def elf_1m(tmp_path_factory):
    build = tmp_path_factory.mktemp("fw1m")
    build_firmware(build, "avr", extra=(f"BAUD={BAUD}",))
    return build / "avr" / "mecanum_hil.elf"


@pytest.fixture(scope="module")
def session(elf_1m, tmp_path_factory):
    rec = tmp_path_factory.mktemp("rec400") / "run.mcap"
    proc = hil("run", "--target", "sim", "--profile", "paper", "--scenario", "rect", "--rate", RATE_HZ, "--baud", BAUD, "--firmware", elf_1m, "--duration", "1",
               "--record", rec, "--json", "--quiet")
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout), rec


def reply_latencies_ns(rec) -> tuple[list[int], list[int]]:
    """Sensor frame sent to its HIL_ACTUATOR's last byte written by the firmware (emulated ns), for periods
    without and with a HIL_RANGES frame before the sensor frame."""
    tx, rx = FrameDecoder(), FrameDecoder()
    plain, ranges = [], []
    sent_ns, had_ranges, pending_ranges = None, False, False
    for topic, _, _, p in open_recording(rec).iter_messages(["/link/tx", "/link/rx"]):
        if topic == "/link/tx":
            for m in tx.feed(p.data):
                if m.get_type() == "HIL_RANGES":
                    pending_ranges = True
                elif m.get_type() == "HIL_SENSOR_FRAME":
                    sent_ns, had_ranges, pending_ranges = p.link_ns, pending_ranges, False
            continue
        for i, b in enumerate(p.data):
            for m in rx.feed(bytes([b])):
                if m.get_type() == "HIL_ACTUATOR" and sent_ns is not None:
                    end_ns = p.cycles[i] * 1000 // 16          # 16 MHz cycles to ns
                    (ranges if had_ranges else plain).append(end_ns - sent_ns)
    return plain, ranges


def test_400hz_session_passes_its_verdict(session):
    out, _ = session
    assert out["verdict"]["passed"] and out["steps"] == RATE_HZ and out["rate_hz"] == RATE_HZ
    step = {c["name"]: c for c in out["verdict"]["criteria"]}["step_period_fraction"]
    assert step["passed"] and step["measured"] < 0.5     # the step is well inside its 2.5 ms period
    assert out["fw_crc_errors"] == 0 and out["rig_crc_errors"] == 0 and out["fw_overruns"] == 0


def test_hil_check_holds_the_recording_to_the_400hz_budget(session):
    _, rec = session
    proc = hil("check", rec, "--json")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    items = {i["name"]: i for i in json.loads(proc.stdout)["items"]}
    for name in ("budget.step_cycles", "budget.loop_cycles"):
        assert items[name]["passed"] and not items[name].get("skipped"), items[name]
        assert items[name]["limit"] <= 16_000_000 / RATE_HZ


def test_the_reply_is_back_within_the_period(session):
    """In emulated time: the HIL_ACTUATOR's last byte leaves within the period in the typical period (before
    this work it took 2.55 ms). A period whose HIL_RANGES come first carries their 28 bytes' line time (0.31 ms)."""
    _, rec = session
    plain, ranges = reply_latencies_ns(rec)
    assert len(plain) + len(ranges) >= RATE_HZ - 2 and ranges
    assert statistics.median(plain) < PERIOD_NS
    assert sum(t < PERIOD_NS for t in plain) >= 0.85 * len(plain)


def test_the_busiest_period_fits_a_400hz_period_at_16mhz(session, elf_1m):
    """Issue 15 item 3: the session's recording replayed into the same ELF (hil bench's busy_cycles_busiest:
    emulated cycles awake, exact, the same on every replay), every period, also those where a HIL_RANGES, the
    sensor frame and the previous step's HIL_TELEMETRY going out meet, within 16 MHz / 400 Hz = 40,000 cycles."""
    from hil.bench.profile import profile_recording

    _, rec = session
    prof = profile_recording(rec, elf_1m)
    busy = prof.busy_cycles[:-1]           # the last period is cut short by the replay's end
    assert len(busy) >= RATE_HZ - 5
    print(f"busiest period {max(busy)} cycles, median {statistics.median(busy)}")
    assert max(busy) <= 16_000_000 // RATE_HZ
    assert prof.identical_step_fraction >= 0.99   # the replay ran the session's steps


def test_the_plant_integrates_at_a_whole_multiple_of_the_control_rate():
    from hil.session.config import SessionConfig, physics_rate_for

    assert [physics_rate_for(r, 200.0) for r in (100.0, 50.0, 400.0, 30.0)] == [200.0, 200.0, 400.0, 210.0]
    assert SessionConfig(profile="paper", scenario="rect", target="sim", rate_hz=400.0).world_config().physics_rate_hz == 400.0
    assert SessionConfig(profile="paper", scenario="rect", target="sim").world_config().physics_rate_hz == 200.0   # 100 Hz as before
