"""``hil check`` of a real-time recording (the virtual Mega: the firmware on a free-running simavr board behind a
pty, the rig on the host's clock) raises no false alarm: the firmware's link losses (two cut-cable stalls, and
any the host's lateness adds) are named and counted, the reference re-baselines where the firmware did, and its
timing is judged on the AVR's cycle medians, not on p99/max figures set by when the host's bytes landed."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hil.board import VirtualBoard, VirtualBoardConfig, write_image
from hil.check import CheckConfig, format_report, load_run, run_check

from conftest import BUILD, ROOT, require


@pytest.fixture(scope="module")
def realtime_recording(tmp_path_factory) -> Path:
    require(BUILD / "tools" / "virtual_mega")
    folder = tmp_path_factory.mktemp("vmega")
    image = folder / "flash.img"
    write_image(image, require(BUILD / "avr" / "mecanum_hil.hex"))
    board = VirtualBoard(VirtualBoardConfig(flash=image, registry=folder / "boards", log=folder / "board.log")).start()
    rec = folder / "vm.mcap"
    try:
        # the session's own verdict may fail on deadline misses on a loaded machine: the recording is what counts
        subprocess.run([sys.executable, "-m", "hil", "run", "--profile", "paper", "--target", board.port,
                        "--duration", "10", "--record", str(rec), "--quiet", "--fault", "stall=100ms@3s",
                        "--fault", "stall=100ms@6s"], capture_output=True, text=True, cwd=ROOT, timeout=300,
                       env={**__import__("os").environ, "HIL_BOARD_DIR": str(folder / "boards")})
    finally:
        board.stop()
    assert rec.exists() and not load_run(rec).truncated
    return rec


def test_a_virtual_mega_recording_checked_against_its_own_firmware_passes(realtime_recording, avr_elf):
    rep = run_check(CheckConfig(file=realtime_recording, firmware=avr_elf))
    assert rep.exit_code == 0, format_report(rep)
    assert rep.baseline_figures["run"]["realtime"] and not rep.figures["run"]["realtime"]
    losses = next(i for i in rep.items if i.name == "link.losses")
    assert losses.value >= 2 and "LINK_LOSS replies left out" in losses.detail and "re-baselined" in losses.detail
    items = {i.name: i for i in rep.items}
    assert items["timing.step_cycles_median_vs_baseline"].passed and not items[
        "timing.step_cycles_median_vs_baseline"].skipped                     # AVR-cycle medians are gated
    assert items["timing.step_cycles_p99_vs_baseline"].skipped and "real time" in items[
        "timing.step_cycles_p99_vs_baseline"].detail
    assert not [i for i in rep.failed]


def test_the_recording_alone_passes_its_numerics_because_the_reference_follows_the_losses(realtime_recording):
    """Without the losses the reference would not re-baseline where the firmware did, and Lambda_hat drifts
    apart past its tolerance (the false alarm the check raised before)."""
    from hil.record import open_recording
    from hil.replay import read_board_sensors, read_tx_records, reference_outputs

    run = load_run(realtime_recording)
    assert len(run.losses) >= 2
    rep = run_check(CheckConfig(file=realtime_recording))
    assert not [i for i in rep.failed if i.group == "numerics"], format_report(rep)
    rec = open_recording(realtime_recording)
    blind = {s["time_us"]: s for s in reference_outputs(read_tx_records(rec), read_board_sensors(rec))}
    worst = max(max(abs(a - b) for a, b in zip(t["lambda_hat"], blind[t["time_us"]]["lambda_hat"]))
                for t in run.telemetry if t["time_us"] in blind)
    assert worst > 5e-4        # [numerics.lambda_hat] max_abs: what the check used to fail on
