"""The robot board's ELF in the loop (hil run --io pins, robot profile): its drivers read the rig's encoder
edges, rangers, BNO055 and battery on their pins and drive the motors by PWM; the session passes its verdict,
the firmware names its board, commands duties, and reports no sensor fault in any step (the parts are
declared, with their state, before it boots)."""
from __future__ import annotations

import shutil

import pytest

from helpers.firmware import BUILD, build_firmware

ROBOT_ELF = BUILD / "robot" / "mecanum_hil_robot.elf"
SENSOR_FAULT = 128
STARTUP_US = 0           # the rig declares the parts and their state before the firmware boots: no step
                         # reports a fault without a fault, the first included


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    from hil.session import Session, SessionConfig

    build_firmware(BUILD, "robot")
    folder = tmp_path_factory.mktemp("robot")
    elf = folder / "robot.elf"
    shutil.copy(ROBOT_ELF, elf)
    path = folder / "run.mcap"
    result = Session(SessionConfig(target="sim", scenario="field", controller="ah2", duration_s=2.0, record=path,
                                   elf=elf, profile="robot", io="pins")).run()
    assert result.ok, result.failure
    return path


def test_robot_board_in_the_loop(recording):
    from hil.record import open_recording

    rec = open_recording(recording)
    info = [m for _, _, _, m in rec.iter_messages(["/mavlink/rx/HIL_FIRMWARE_INFO"])]
    act = [m for _, _, _, m in rec.iter_messages(["/mavlink/rx/HIL_ACTUATOR"])]
    assert info and info[0]["board"] == "robot"
    assert len(act) >= 190
    assert sum(any(d != 0 for d in a["duty"]) for a in act) > len(act) // 2
    late = [a for a in act if a["time_us"] >= STARTUP_US]
    assert late and not any(a["status"] & SENSOR_FAULT for a in late)
    assert len(list(rec.iter_messages(["/pins/in"]))) >= 190
