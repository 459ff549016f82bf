"""A NaN or infinity in a figure ``hil check`` compares, in the baseline's or in the tolerances, fails the
check and names its source (never a silent pass: every comparison with NaN is False, and a skip is no pass)."""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path

from hil.check import Tolerances, figures, load_run, numerics_checks, tracking_checks

ROOT = Path(__file__).resolve().parents[3]
GOLDEN = ROOT / "recordings" / "golden" / "rect-ah2.mcap"


def _run_with_nan_torque():
    run = load_run(GOLDEN, 2.0)
    actuators = copy.deepcopy(run.actuators)        # the cached run stays as read
    actuators[50]["torque"][2] = float("nan")
    return dataclasses.replace(run, actuators=actuators)


def test_a_nan_torque_from_the_firmware_fails_naming_this_run():
    tol = Tolerances.load()
    fig = figures(_run_with_nan_torque(), tol)
    items = {i.name: i for i in numerics_checks(fig, None, tol)}
    item = items["numerics.torque.max_abs"]
    assert not item.passed and not item.skipped and math.isnan(item.value)
    assert "this run's figure is nan" in item.detail and "max |fw - ref|" in item.detail


def test_a_nan_in_the_baseline_fails_naming_the_baseline():
    tol = Tolerances.load()
    run = load_run(GOLDEN, 2.0)
    fig, base = figures(run, tol), copy.deepcopy(figures(run, tol))
    base["numerics"]["est_pos"]["ulp_p90"] = float("inf")
    base["tracking"]["rms_position_error_m"] = float("nan")
    failed = {i.name: i for i in numerics_checks(fig, base, tol) + tracking_checks(fig, base, tol) if not i.passed}
    assert set(failed) == {"numerics.est_pos.ulp_p90_vs_baseline", "tracking.rms_position_error_m_vs_baseline"}
    for item in failed.values():
        assert "the baseline's figure or the tolerance" in item.detail


def test_a_nan_tolerance_fails_naming_the_limit(tmp_path):
    text = (ROOT / "hil" / "tolerances.toml").read_text().replace("max_abs = 1.0e-4", "max_abs = nan", 1)
    path = tmp_path / "nan.toml"
    path.write_text(text)
    tol = Tolerances.load(path)
    fig = figures(load_run(GOLDEN, 2.0), tol)
    item = next(i for i in numerics_checks(fig, None, tol) if i.name == "numerics.torque.max_abs")
    assert not item.passed and "the limit is nan" in item.detail
