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
    run = load_run(realtime_recording)
    assert len(run.losses) >= 2
    rep = run_check(CheckConfig(file=realtime_recording))
    assert not [i for i in rep.failed if i.group == "numerics"], format_report(rep)
    assert next(i for i in rep.items if i.name == "link.losses").value == len(run.losses)


def test_a_loss_the_bytes_do_not_show_changes_the_reference():
    """A firmware that declared a link loss while the frames' times ran on without a gap (its rig was late, as on a
    loaded host) re-baselines at the next frame and skips that step's adaptation: the reference told of the loss
    does the same, and differs from one that was not told (which is the false alarm the check used to raise)."""
    from hil.record import open_recording
    from hil.replay import read_tx_records, reference_outputs

    rec = open_recording(ROOT / "recordings" / "golden" / "rect-ah2.mcap")
    tx = read_tx_records(rec)
    told = reference_outputs(tx, losses={1_990_000})
    blind = reference_outputs(tx)
    at = {s["time_us"]: i for i, s in enumerate(told)}[1_990_000]
    assert told[:at] == blind[:at]
    assert told[at]["lambda_hat"] == told[at - 1]["lambda_hat"] != blind[at]["lambda_hat"]   # adaptation skipped
    worst = max(abs(a - b) for s, t in zip(told[at:], blind[at:]) for a, b in zip(s["lambda_hat"], t["lambda_hat"]))
    assert worst > 5e-4           # past [numerics.lambda_hat] max_abs: the old false alarm
