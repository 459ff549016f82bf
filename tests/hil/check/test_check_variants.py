"""``hil check`` fails deliberately broken builds for the right reason: a busy delay (timing; a large one
and one of a few percent), a changed gain (numerics), a crude sin/cos (numerics ULP), a firmware that
resets, stops or hangs at step 300 (crash). Variants are built once into build/variants/NAME."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from hil.check import CheckConfig, format_report, run_check
from helpers.firmware import build_variants

ROOT = Path(__file__).resolve().parents[3]
GOLDEN = ROOT / "recordings" / "golden" / "rect-ah2.mcap"
# name -> the make arguments of its build (a preset of firmware/Makefile, or raw defines: the step's
# busy-wait hook MH_FAULT_SLOW_STEP takes any expression, so a statement expression can count steps)
_AT_STEP_300 = "({{ static unsigned n_; if (++n_ == 300) {{ {} }} 0; }})"
VARIANTS = {
    "slow_step": ["VARIANT=slow_step"],
    "gain": ["VARIANT=gain"],
    "cheap_trig": ["VARIANT=cheap_trig"],
    "step_plus_600": ["EXTRA_DEFS=-DMH_FAULT_SLOW_STEP=600"],          # ~4 % of a 14,500-cycle step
    "reset_at_300": ["EXTRA_DEFS='-DMH_FAULT_SLOW_STEP=" + _AT_STEP_300.format("((void (*)(void))0)();") + "'"],
    "hang_at_300": ["EXTRA_DEFS='-DMH_FAULT_SLOW_STEP=" + _AT_STEP_300.format('__asm__ volatile("1:rjmp\\t1b");')
                    + "'"],
    "stop_at_300": ["EXTRA_DEFS='-DMH_FAULT_SLOW_STEP=" + _AT_STEP_300.format('__asm__ volatile("cli\\n\\tsleep");')
                    + "'"],
}
UNTIL_S = 5.0          # the first 5 s of the golden run (file and baseline alike): fast, and enough


@pytest.fixture(scope="session")
def variant_elfs() -> dict[str, Path]:
    """Build the fault variants in parallel (incremental: a second run only relinks if needed)."""
    return build_variants(VARIANTS, ROOT)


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


def test_a_few_percent_slower_step_fails_the_timing_gate(variant_elfs, golden, capsys):
    """+600 cycles on a ~14,500-cycle step (+4 %) passed the old 10 % gate; the loop median was never gated."""
    rep = run_check(CheckConfig(file=golden, firmware=variant_elfs["step_plus_600"], until_s=UNTIL_S))
    assert rep.exit_code == 1 and rep.baseline == str(golden)      # the recording is its own baseline
    failing = _failing(rep, "timing")
    for key in ("step_cycles_median", "step_cycles_p99", "step_cycles_max", "loop_cycles_median"):
        assert f"timing.{key}_vs_baseline" in failing
    assert rep.reasons() == ["timing"]
    d = rep.timing_deltas["step_cycles"]
    assert d["matched"] == d["slower"] == rep.figures["run"]["actuators"] and d["smallest_change"] >= 500
    # a wider allowance passes it, and the deltas are printed whether or not the gate fails
    loose = run_check(CheckConfig(file=golden, firmware=variant_elfs["step_plus_600"], until_s=2.0,
                                  max_slowdown_pct=8.0))
    assert not _failing(loose, "timing")
    text = format_report(loose)
    assert re.search(r"step_cycles  median \d+ -> \d+ \(\+\d+, \+[0-9.]+ %\)", text), text
    assert re.search(r"step_cycles  step by step: \d+ matched, (\d+) slower", text)


def test_same_build_has_zero_timing_deltas(golden, avr_elf):
    rep = run_check(CheckConfig(file=golden, firmware=avr_elf, until_s=2.0))
    for series in ("step_cycles", "loop_cycles"):
        d = rep.timing_deltas[series]
        assert d["matched"] > 0 and d["slower"] == d["faster"] == 0, (series, d)
    unanswered = next(i for i in rep.items if i.name == "firmware.unanswered_frames")
    assert unanswered.passed and unanswered.value == 0


@pytest.mark.parametrize("variant, what", [("reset_at_300", "reset"), ("stop_at_300", "stopped")])
def test_firmware_that_crashes_is_a_regression(variant, what, variant_elfs, golden, tmp_path):
    """Exit 1 naming the step and what simavr saw, not exit 2 with a hint about power and reset lines."""
    rep = run_check(CheckConfig(file=golden, firmware=variant_elfs[variant], until_s=UNTIL_S))
    assert rep.exit_code == 1 and rep.reasons() == ["crash"]
    (item,) = rep.failed
    assert item.name == "firmware.ran_to_the_end" and item.value == 299
    assert "after 299 answered sensor frames (last at 2.98 s" in item.detail
    assert ("boot counter 1 -> 2" if what == "reset" else "done") in item.detail
    proc = hil_cli("replay", golden, "--target", "sim", "--firmware", variant_elfs[variant],
                   "--out", tmp_path / "r.mcap", "--until", UNTIL_S)
    assert proc.returncode == 1, proc.stderr
    assert f"{what} during the replay after step 299" in proc.stderr and "power" not in proc.stderr
    assert proc.stderr.count("\n") == 1
    proc = hil_cli("check", golden, "--firmware", variant_elfs[variant], "--until", UNTIL_S)
    assert proc.returncode == 1 and "REGRESSION" in proc.stdout and "crash" in proc.stdout.splitlines()[-1]


def test_firmware_that_hangs_fails_on_the_frames_it_left_unanswered(variant_elfs, golden):
    """A build stuck in a loop at step 300 sends no HEARTBEAT and no reply: the frames it left unanswered
    fail the check (exit 1), and no closed-loop re-run is attempted (that would time out: exit 2)."""
    rep = run_check(CheckConfig(file=golden, firmware=variant_elfs["hang_at_300"], until_s=4.0))
    assert rep.exit_code == 1 and "crash" in rep.reasons()
    item = next(i for i in rep.failed if i.name == "firmware.unanswered_frames")
    assert item.value == 401 - 299 and "first at 2.99 s" in item.detail
    assert any("no closed-loop re-run" in n for n in rep.notes)


def hil_cli(*args):
    return subprocess.run([str(ROOT / ".venv" / "bin" / "python"), "-m", "hil", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)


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
