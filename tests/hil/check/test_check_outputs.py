"""``hil check`` compares every output the reference computes: wheel duties and the HIL_STATUS bits (guard,
saturation, stale ranges), not only torques and estimates. Builds perturbed on purpose: a duty dead band one
count wider, a guard that pushes but no longer sets HIL_STATUS_BOUNDARY; each fails naming its check, and an
unchanged rebuild passes them all."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil.check import CheckConfig, format_report, run_check
from helpers.firmware import build_variants

ROOT = Path(__file__).resolve().parents[3]
# the robot profile's golden: it has a battery reading (duties), and its guard acts in it (from 11.5 s)
GOLDEN = ROOT / "recordings" / "golden" / "field-ah2-robot.mcap"
UNTIL_S = 14.0
VARIANTS = {
    "unchanged": [],
    "duty_deadband": ["EXTRA_DEFS=-DMH_FAULT_DUTY_DEADBAND=1"],
    "guard_no_status": ["EXTRA_DEFS=-DMH_FAULT_GUARD_NO_STATUS"],
}


@pytest.fixture(scope="module")
def elfs() -> dict[str, Path]:
    return build_variants(VARIANTS, ROOT)


@pytest.fixture(scope="module")
def reports(elfs) -> dict:
    return {name: run_check(CheckConfig(file=GOLDEN, firmware=elf, until_s=UNTIL_S)) for name, elf in elfs.items()}


def _discrete(rep) -> dict:
    return {i.name: i for i in rep.items if i.name.startswith(("numerics.duty", "status."))}


def test_an_unchanged_rebuild_matches_every_duty_and_status_bit(reports):
    rep = reports["unchanged"]
    items = _discrete(reports["unchanged"])
    assert {"numerics.duty.max_abs_counts", "numerics.duty.dead_band_mismatches", "status.BOUNDARY",
            "status.DUTY_SATURATED", "status.RANGES_STALE"} <= set(items)
    assert all(i.passed and not i.skipped for i in items.values()), format_report(rep)
    assert rep.figures["discrete"]["status"]["BOUNDARY"]["reference_set"] > 0     # the guard did act
    assert rep.figures["discrete"]["duty"]["nonzero_in_reference"] > 0
    assert rep.exit_code == 0, format_report(rep)


def test_a_wider_duty_dead_band_fails_the_duty_check(reports):
    rep = reports["duty_deadband"]
    failed = {i.name: i for i in rep.failed}
    assert "numerics.duty.dead_band_mismatches" in failed, format_report(rep)
    assert failed["numerics.duty.dead_band_mismatches"].value >= 3
    assert "numerics.torque.max_abs" not in failed            # the torques are the same: only duties tell


def test_a_guard_without_its_status_bit_fails_the_status_check(reports):
    rep = reports["guard_no_status"]
    failed = {i.name: i for i in rep.failed}
    assert "status.BOUNDARY" in failed, format_report(rep)
    item = failed["status.BOUNDARY"]
    assert item.value == rep.figures["discrete"]["status"]["BOUNDARY"]["reference_set"] > 0
    # the first step the golden's own float64 reference flagged (read from the file, not from the check)
    from hil.record import open_recording
    from plant.wire import HilStatus

    first = min(p["time_us"] for _, _, _, p in open_recording(GOLDEN).iter_messages(["/reference/step"])
                if int(p["status"]) & int(HilStatus.BOUNDARY)) / 1e6
    assert "firmware 0" in item.detail and f"first at {first:.2f}" in item.detail
    assert set(rep.reasons()) == {"status"}


PINS_GOLDEN = ROOT / "recordings" / "golden" / "field-ah2-robot-pins.mcap"


@pytest.fixture(scope="module")
def robot_elfs() -> dict[str, Path]:
    return build_variants({"robot_unchanged": [], "robot_duty_deadband": ["EXTRA_DEFS=-DMH_FAULT_DUTY_DEADBAND=1"],
                           "robot_enc_lose_1e2": ["EXTRA_DEFS=-DMH_FAULT_ENC_LOSE_ONE_IN=100"]}, ROOT, target="robot")


def test_pins_mode_compares_the_replayed_pin_outputs_with_the_recordings(robot_elfs):
    """The robot board's build drives its motors on pins (OCR values, direction pins): the replay's pin events
    must be the recording's, event for event; a dead band one count wider changes them."""
    same = run_check(CheckConfig(file=PINS_GOLDEN, firmware=robot_elfs["robot_unchanged"], until_s=3.0))
    item = next(i for i in same.items if i.name == "pins.outputs_vs_recording")
    assert item.passed and item.value == 0 and "in order, over " in item.detail, format_report(same)
    rep = run_check(CheckConfig(file=PINS_GOLDEN, firmware=robot_elfs["robot_duty_deadband"], until_s=3.0))
    failed = {i.name: i for i in rep.failed}
    assert "pins.outputs_vs_recording" in failed, format_report(rep)
    assert failed["pins.outputs_vs_recording"].value > 0 and "this build" in failed["pins.outputs_vs_recording"].detail


def test_pins_mode_judges_the_encoder_driver_at_the_pins(robot_elfs):
    """A driver that loses one count in 100 is copied into the reference (which steps on the board's readings),
    so numerics pass; the counts against the rig's counts at the frame and the next catch it (a band of one
    period's edges: one count in 10,000 stays inside it, docs/check.md). The unchanged build passes."""
    same = run_check(CheckConfig(file=PINS_GOLDEN, firmware=robot_elfs["robot_unchanged"]))
    pins = {i.name: i for i in same.items if i.name.startswith("pins.")}
    assert {"pins.encoder_counts", "pins.imu_heading", "pins.imu_gyro_z", "pins.battery_mv"} <= set(pins)
    assert all(i.passed for i in pins.values()), format_report(same)
    rep = run_check(CheckConfig(file=PINS_GOLDEN, firmware=robot_elfs["robot_enc_lose_1e2"]))
    failed = {i.name: i for i in rep.failed}
    assert "pins.encoder_counts" in failed, format_report(rep)
    assert not [i for i in rep.failed if i.group == "numerics"]       # the reference took the driver's word
