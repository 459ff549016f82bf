"""`hil run --profile`: the plant profile reaches the world, the board's ENC_CPR, the recording and the summary."""

from __future__ import annotations

import subprocess
import sys

from hil.record import open_recording
from hil.session import Session, SessionConfig

from conftest import ROOT


def test_robot_profile_session_sets_encoder_cpr_and_records_profile(tmp_path, host_binary):
    res = Session(SessionConfig(scenario="rect", target="host", profile="robot", duration_s=2.0, seed=3,
                                record=tmp_path / "robot.mcap")).run()
    assert res.timing["steps"] == 200
    assert res.flat()["profile"] == "robot" and res.metrics["profile"] == "robot"
    assert "saturation_s" in res.metrics and "slip_m" in res.metrics     # the robot plant ran
    rec = open_recording(res.record)
    meta = rec.metadata
    assert meta["hil.session"]["profile"] == "robot"
    assert float(meta["hil.params"]["ENC_CPR"]) == 3960.0                 # 11 ppr x 4 x 1:90
    assert float(meta["hil.params"]["HEAD_TAU"]) == 0.5                   # the heading filter is on (rect: no walls)
    assert float(meta["hil.params"]["WALL_GAIN"]) == 0.0
    flat = res.flat()
    # the firmware's own view: its estimate against the desired and against the true pose
    assert 0.0 < flat["rms_odometry_error_m"] < 0.01 and 0.0 < flat["rms_est_error_m"] < 0.1
    assert flat["est_samples"] >= 20                              # one HIL_TELEMETRY per 10 steps
    assert res.reference["ref_torque_max_abs_err"] < 1e-3
    # the board commands duties (it is told the battery) and the plant applied them; the float64 twin agrees
    fw = {p["time_us"]: p["duty"] for _, _, _, p in rec.iter_messages(["/mavlink/rx/HIL_ACTUATOR"])}
    ref = {p["time_us"]: p["duty"] for _, _, _, p in rec.iter_messages(["/reference/step"])}
    frames = [p for _, _, _, p in rec.iter_messages(["/mavlink/tx/HIL_SENSOR_FRAME"])]
    assert all(12_000 < f["battery_mv"] < 17_000 for f in frames)
    common = sorted(set(fw) & set(ref))
    assert len(common) >= 199 and sum(any(fw[t]) for t in common) > 150
    assert max(abs(a - b) for t in common for a, b in zip(fw[t], ref[t])) <= 1
    truth = [p for _, _, _, p in rec.iter_messages(["/plant/truth"])]
    assert [round(d * 255) for d in truth[-1]["duty"]] == fw[max(fw)]     # the plant ran on the board's duties


def test_paper_profile_keeps_the_parameter_cpr(tmp_path, host_binary):
    res = Session(SessionConfig(profile="paper", scenario="rect", target="host", duration_s=0.5, seed=3, record=tmp_path / "paper.mcap")).run()
    meta = open_recording(res.record).metadata
    assert meta["hil.session"]["profile"] == "paper"
    assert float(meta["hil.params"]["ENC_CPR"]) == 1320.0
    assert "profile" not in res.metrics and res.flat()["profile"] == "paper"
    rec = open_recording(res.record)
    assert all(p["duty"] == [0, 0, 0, 0] for _, _, _, p in rec.iter_messages(["/mavlink/rx/HIL_ACTUATOR"]))


def test_hil_run_summary_names_the_profile(host_binary):
    done = subprocess.run([sys.executable, "-m", "hil", "run", "--target", "host", "--quiet", "--profile", "robot",
                           "--duration", "0.5", "--max-rms-error", "10", "--max-position-error", "10"],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    row = [ln for ln in done.stdout.splitlines() if "plant profile" in ln]
    assert row and "robot" in row[0], done.stdout


def test_robot_profile_in_the_loop_under_simavr(tmp_path, avr_elf):
    """The AVR build under simavr drives the robot profile's motors: duties agree with the float64 twin
    within one step, the plant runs on them, and the step (now with stage 6) stays inside 20,000 cycles."""
    res = Session(SessionConfig(scenario="rect", target="sim", profile="robot", duration_s=2.0, seed=4,
                                record=tmp_path / "robot-sim.mcap")).run()
    assert res.timing["steps"] == 200 and res.identity["board"] == "avr"
    assert res.timing["step_cycles_max"] <= 20_000, res.timing["step_cycles_max"]
    assert res.reference["ref_torque_max_abs_err"] < 1e-3
    rec = open_recording(res.record)
    fw = {p["time_us"]: p["duty"] for _, _, _, p in rec.iter_messages(["/mavlink/rx/HIL_ACTUATOR"])}
    ref = {p["time_us"]: p["duty"] for _, _, _, p in rec.iter_messages(["/reference/step"])}
    common = sorted(set(fw) & set(ref))
    assert len(common) >= 199 and sum(any(fw[t]) for t in common) > 150
    assert max(abs(a - b) for t in common for a, b in zip(fw[t], ref[t])) <= 1
    assert float(rec.metadata["hil.params"]["LAM_PROJECT"]) == 1.0


def test_robot_profile_field_session_passes_the_default_verdict_under_simavr(tmp_path, avr_elf):
    """The AVR build under simavr on the robot profile's field (AH2, 20 %), the default verdict: the heading
    filter and the wall correction run on the board, and its estimate stays with the float64 twin's."""
    res = Session(SessionConfig(target="sim", profile="robot", scenario="field", duration_s=15.0, seed=1,
                                record=tmp_path / "field.mcap")).run()
    assert res.ok and res.verdict["passed"], res.failure
    assert res.timing["steps"] == 1500 and res.identity["board"] == "avr"
    m = res.flat()
    assert m["rms_position_error_m"] <= 0.10 and m["rms_odometry_error_m"] < 0.05
    assert res.reference["ref_torque_max_abs_err"] < 1e-3
    rec = open_recording(res.record)
    params = rec.metadata["hil.params"]
    assert float(params["WALL_GAIN"]) == 0.05 and float(params["ARENA_XMAX"]) == 5.0
    fw = {p["time_us"]: p["est_pos"] for _, _, _, p in rec.iter_messages(["/mavlink/rx/HIL_TELEMETRY"])}
    ref = {p["time_us"]: p["est_pos"] for _, _, _, p in rec.iter_messages(["/reference/step"])}
    common = sorted(set(fw) & set(ref))
    assert len(common) >= 140
    assert max(abs(a - b) for t in common for a, b in zip(fw[t][:2], ref[t][:2])) < 1e-4
