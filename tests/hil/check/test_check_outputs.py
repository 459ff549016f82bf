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
# the robot profile's golden: it has a battery reading (duties), and its guard acts from 11.35 s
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
    assert "firmware 0" in item.detail and "first at 11.3" in item.detail
    assert set(rep.reasons()) == {"status"}
