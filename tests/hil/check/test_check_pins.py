"""`hil check` on a pins-mode recording: the float64 reference steps on what the robot board's drivers
read (HIL_BOARD_SENSORS), not on the frame's link values sampled ~1.6 ms before the board reads its pins."""

from __future__ import annotations

import pytest

from hil.check import CheckConfig, run_check
from hil.record import open_recording
from hil.replay import read_board_sensors, read_tx_records, reference_outputs
from hil.session import Session, SessionConfig

STEPS = 200


@pytest.fixture(scope="module")
def pins_recording(tmp_path_factory, robot_elf):
    path = tmp_path_factory.mktemp("rec") / "pins.mcap"
    result = Session(SessionConfig(target="sim", scenario="field", controller="ah2", duration_s=2.0, record=path,
                                   elf=robot_elf, profile="robot", io="pins")).run()
    assert result.ok, result.failure
    return path, result


def test_hil_check_passes_on_a_pins_recording(pins_recording):
    path, _ = pins_recording
    rep = run_check(CheckConfig(file=path))
    assert not rep.failed, [(i.name, i.value, i.limit) for i in rep.failed]
    names = {i.name for i in rep.items if not i.skipped}
    assert {"numerics.torque.max_abs", "numerics.est_pos.max_abs", "numerics.lambda_hat.max_abs",
            "budget.step_cycles"} <= names


def test_board_reports_what_its_drivers_read(pins_recording):
    """One HIL_BOARD_SENSORS per step; its encoder counts run ahead of the frame's (the board reads its
    pins later than t_k), and the rangers' new sets are reported (the reference stores them too)."""
    path, _ = pins_recording
    rec = open_recording(path)
    board = read_board_sensors(rec)
    frames = {int(m["time_us"]): m for _, _, _, m in rec.iter_messages(["/mavlink/tx/HIL_SENSOR_FRAME"])}
    assert len(board) == STEPS and set(board) == set(frames)
    ahead = sum(1 for t, b in board.items() if list(b["enc"]) != list(frames[t]["enc"]))
    assert ahead > STEPS // 2
    ranges = [b for b in board.values() if b["flags"] & 1]
    # a new set every 124 ms (two groups of the HC-SR04's 60 ms cycle + 2 ms): 16 in 2 s, plus the first at 0
    assert len(ranges) >= 16 and all(len(b["range_mm"]) == 6 and any(b["range_mm"]) for b in ranges)
    assert all(not any(b["range_mm"]) for b in board.values() if not b["flags"] & 1)


def test_reference_on_the_link_values_would_not_agree(pins_recording):
    """Without the board's readings the reference's torques differ from the firmware's far beyond the
    numerics tolerance (1e-4 N m): the check above passes because of them, not by accident."""
    path, _ = pins_recording
    rec = open_recording(path)
    fw = {int(m["time_us"]): m["torque"] for _, _, _, m in rec.iter_messages(["/mavlink/rx/HIL_ACTUATOR"])}

    def worst(ref):
        return max(abs(a - b) for r in ref for a, b in zip(r["torque"], fw[int(r["time_us"])]))

    tx = read_tx_records(rec)
    assert worst(reference_outputs(tx, read_board_sensors(rec))) < 1e-4
    assert worst(reference_outputs(tx)) > 1e-3


def test_live_twin_agrees_in_pins_mode(pins_recording):
    """The session's float64 twin waits for each step's HIL_BOARD_SENSORS: every reply compared, the
    agreement is the check's, and /reference/step is exactly what check recomputes."""
    path, result = pins_recording
    assert result.reference["ref_steps_compared"] == STEPS
    assert result.reference["ref_torque_max_abs_err"] < 1e-4
    rec = open_recording(path)
    live = [m for _, _, _, m in rec.iter_messages(["/reference/step"])]
    assert live == reference_outputs(read_tx_records(rec), read_board_sensors(rec))


def test_replay_into_the_reference_uses_the_board_readings(pins_recording, tmp_path):
    """`hil replay --target reference` of a pins recording gives the session's own /reference/step."""
    from hil.replay import ReplayConfig, replay

    path, _ = pins_recording
    out = tmp_path / "ref.mcap"
    replay(ReplayConfig(source=path, target="reference", out=out))
    steps = [m for _, _, _, m in open_recording(out).iter_messages(["/reference/step"])]
    assert len(steps) == STEPS
    assert steps == [m for _, _, _, m in open_recording(path).iter_messages(["/reference/step"])]
