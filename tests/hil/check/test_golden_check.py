"""The golden recordings are small, and a fresh firmware build passes ``hil check`` against them."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil.check import CheckConfig, run_check

ROOT = Path(__file__).resolve().parents[3]
GOLDEN_DIR = ROOT / "recordings" / "golden"
NAMES = ("rect-h2", "rect-ah2", "field-h2", "field-ah2", "field-ah2-robot", "field-ah2-robot-pins",
         "field-ah2-robot-branches")
STEPS = {"field-ah2-robot-pins": 700,       # 7 s (the pin traffic); the others 20 s
         "field-ah2-robot-branches": 1300 - 10}   # 13 s less the 100 ms stall's frames


@pytest.mark.parametrize("name", NAMES)
def test_golden_file_is_small_and_complete(name):
    from hil.record import open_recording

    path = GOLDEN_DIR / f"{name}.mcap"
    if not path.exists():
        pytest.fail(f"{path.relative_to(ROOT)} is missing: run 'make golden'")
    assert path.stat().st_size <= 2 * 1024 * 1024
    rec = open_recording(path)
    assert not rec.truncated
    assert rec.metadata["hil.golden"]["flash_bytes"].isdigit()
    assert rec.summary()["/mavlink/rx/HIL_ACTUATOR"].count >= STEPS.get(name, 2000)


@pytest.mark.parametrize("name, until_s", [("rect-ah2", None), ("field-ah2", 8.0), ("field-ah2-robot-branches", None)])
def test_fresh_build_passes_against_golden(name, until_s, avr_elf):
    golden = GOLDEN_DIR / f"{name}.mcap"
    rep = run_check(CheckConfig(file=golden, firmware=avr_elf, baseline=golden, until_s=until_s))
    # no allowance: a build over the cycle budget is a failure here (it was an imperative xfail)
    assert rep.exit_code == 0, [(i.name, i.value, i.limit) for i in rep.failed]
    assert rep.reasons() == []


def test_a_build_over_the_cycle_budget_fails_the_golden_check(avr_elf, tmp_path):
    """The same replay with the 100 Hz step budget set one cycle under the fresh build's largest step:
    exit 1, for the budget alone (what the removed xfail used to turn into a pass)."""
    golden = GOLDEN_DIR / "rect-ah2.mcap"
    rep = run_check(CheckConfig(file=golden, firmware=avr_elf, baseline=golden, until_s=4.0))
    worst = rep.figures["timing"]["step_cycles_max"]
    text = (ROOT / "hil" / "tolerances.toml").read_text()
    old = '[timing.budget."100"]\nstep_cycles = 20000'
    assert old in text
    tight = tmp_path / "tight.toml"
    tight.write_text(text.replace(old, f'[timing.budget."100"]\nstep_cycles = {worst - 1}', 1))
    over = run_check(CheckConfig(file=golden, firmware=avr_elf, baseline=golden, until_s=4.0, tolerances=tight))
    assert over.exit_code == 1 and over.reasons() == ["budget"]
    assert [i.name for i in over.failed] == ["budget.step_cycles"]


def test_robot_profile_step_is_judged_against_the_budget(avr_elf):
    """The robot profile's golden run (stage 6's duties, the guard at the field's walls) replayed into a
    fresh build: its largest step is judged against the 100 Hz step budget of 20,000 cycles, and a build
    over it fails the check (no allowance for the budget here, unlike the paper runs above)."""
    from hil.record import open_recording

    golden = GOLDEN_DIR / "field-ah2-robot.mcap"
    assert open_recording(golden).metadata["hil.session"]["profile"] == "robot"
    rep = run_check(CheckConfig(file=golden, firmware=avr_elf, baseline=golden))
    item = next(i for i in rep.items if i.name == "budget.step_cycles")
    assert item.limit == 20000
    assert item.value > 15000          # the replay ran the robot profile's step (duties included)
    assert item.passed, f"robot-profile step {item.value:.0f} cycles > budget {item.limit:.0f}"
    assert rep.exit_code == 0, [(i.name, i.value, i.limit) for i in rep.failed]


def test_cli_exit_code_matches_report(avr_elf, capsys):
    import json

    from hil.cli import main

    golden = GOLDEN_DIR / "rect-h2.mcap"
    code = main(["check", str(golden), "--firmware", str(avr_elf), "--baseline", str(golden), "--until", "4",
                 "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == report["exit_code"]
    assert report["exit_code"] in (0, 1) and set(report["regressions"]) <= {"budget"}
    assert report["figures"]["resources"]["flash_bytes"] > 0
    assert report["figures"]["run"]["actuators"] == 401       # frames at 0, 10 ms, ..., 4 s


def test_fresh_robot_build_passes_against_pins_golden(robot_elf):
    """The pins-mode golden (the robot board's build, its drivers on pins) replayed into a fresh robot
    build: the same pin requests at the same cycles, so numerics against the reference on the board's
    own readings (HIL_BOARD_SENSORS), step and loop cycles to the cycle, the pins-mode budget, and
    the closed-loop tracking in pins mode all hold."""
    from hil.record import open_recording

    golden = GOLDEN_DIR / "field-ah2-robot-pins.mcap"
    rec = open_recording(golden)
    assert rec.metadata["hil.session"]["io"] == "pins"
    assert rec.summary()["/mavlink/rx/HIL_BOARD_SENSORS"].count == STEPS["field-ah2-robot-pins"]
    rep = run_check(CheckConfig(file=golden, firmware=robot_elf, baseline=golden))
    assert rep.exit_code == 0, [(i.name, i.value, i.limit) for i in rep.failed]
    judged = {i.name: i for i in rep.items if not i.skipped}
    assert judged["numerics.torque.max_abs"].value < 1e-4
    assert judged["budget.step_cycles"].limit == 24400          # [timing.budget_pins."100"]
    assert judged["timing.step_cycles_max_vs_baseline"].value == rep.baseline_figures["timing"]["step_cycles_max"]
    assert "tracking.rms_position_error_m_vs_baseline" in judged

