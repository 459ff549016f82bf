"""``hil check`` fails deliberately broken builds for the right reason: a busy delay (timing), a changed
gain (numerics), a crude sin/cos (numerics ULP). Variants are built once into build/variants/NAME."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from hil.check import CheckConfig, run_check

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "recordings" / "golden" / "rect-ah2.mcap"
VARIANTS = ("slow_step", "gain", "cheap_trig")
UNTIL_S = 5.0          # the first 5 s of the golden run (file and baseline alike): fast, and enough


@pytest.fixture(scope="session")
def variant_elfs() -> dict[str, Path]:
    """Build the three fault variants in parallel (incremental: a second run only relinks if needed)."""
    procs = {}
    for name in VARIANTS:
        build = ROOT / "build" / "variants" / name
        procs[name] = (build, subprocess.Popen(
            ["make", "--no-print-directory", "-C", str(ROOT / "firmware"), f"BUILD={build}",
             f"PYTHON={ROOT / '.venv' / 'bin' / 'python'}", f"VARIANT={name}", "avr"],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
    elfs = {}
    for name, (build, proc) in procs.items():
        out, _ = proc.communicate(timeout=300)
        if proc.returncode != 0:
            pytest.fail(f"building firmware VARIANT={name} failed:\n{out[-2000:]}")
        elfs[name] = build / "avr" / "mecanum_hil.elf"
    return elfs


@pytest.fixture(scope="session")
def golden() -> Path:
    if not GOLDEN.exists():
        pytest.fail(f"{GOLDEN.relative_to(ROOT)} is missing: run 'make golden'")
    return GOLDEN


def _failing(rep, group):
    return [i.name for i in rep.failed if i.group == group]


def test_busy_delay_is_a_timing_regression(variant_elfs, golden):
    rep = run_check(CheckConfig(file=golden, firmware=variant_elfs["slow_step"], baseline=golden, until_s=UNTIL_S))
    assert rep.exit_code == 1
    assert "timing.step_cycles_max_vs_baseline" in _failing(rep, "timing")
    assert "timing.loop_cycles_max_vs_baseline" in _failing(rep, "timing")
    assert not _failing(rep, "numerics")       # the delay changes no number


def test_changed_gain_is_a_numerics_regression(variant_elfs, golden):
    rep = run_check(CheckConfig(file=golden, firmware=variant_elfs["gain"], baseline=golden, until_s=UNTIL_S))
    assert rep.exit_code == 1
    failing = _failing(rep, "numerics")
    assert "numerics.torque.max_abs" in failing and "numerics.torque.max_rel" in failing
    assert "timing.step_cycles_max_vs_baseline" not in _failing(rep, "timing")   # same step cost
    # the closed-loop re-run of the altered build is there, and a quarter of the gain tracks worse
    tracking = {i.name: i for i in rep.items if i.group == "tracking"}
    assert "tracking.rms_position_error_m_vs_baseline" in tracking
    assert tracking["tracking.rms_position_error_m_vs_baseline"].value > rep.baseline_figures["tracking"][
        "rms_position_error_m"]


def test_cheap_trig_is_a_ulp_regression(variant_elfs, golden):
    rep = run_check(CheckConfig(file=golden, firmware=variant_elfs["cheap_trig"], baseline=golden, until_s=UNTIL_S))
    assert rep.exit_code == 1
    failing = _failing(rep, "numerics")
    assert "numerics.torque.ulp_p50_vs_baseline" in failing
    assert "numerics.est_vel.ulp_p99_vs_baseline" in failing
    # the crude trig is wrong by a few ULP-thousands, not by a changed law: torques stay within max_abs
    assert "numerics.torque.max_abs" not in failing


def test_cli_names_the_reason_and_exits_1(variant_elfs, golden, tmp_path, capsys):
    from hil.cli import main

    junit = tmp_path / "check.xml"
    code = main(["check", str(golden), "--firmware", str(variant_elfs["slow_step"]), "--baseline", str(golden),
                 "--until", str(UNTIL_S), "--junit", str(junit)])
    out = capsys.readouterr().out
    assert code == 1
    assert "REGRESSION" in out and "timing" in out.splitlines()[-1]
    import xml.etree.ElementTree as ET

    suite = ET.parse(junit).getroot().find("testsuite")
    failed = [c.get("name") for c in suite.findall("testcase") if c.find("failure") is not None]
    assert "timing.step_cycles_max_vs_baseline" in failed
