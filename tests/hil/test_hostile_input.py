"""Hostile input, one case per attack of the review (issue 27): files destroyed, the wrong thing run, verdicts
that stay open, campaigns that hang or lose rows, raw exceptions instead of a line with the fix.

Every case runs the real command (in this process through ``hil.cli.main``, or in a subprocess where exit
paths and signals matter) and asserts what a user sees: the exit code, one line naming the problem, and the
files as they were. The module grows with each case found.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT
from hil.cli import main
from helpers.sessions import wait_for

PY = sys.executable
GRID = ["--target", "reference", "--scenario", "rect", "--controller", "h2,ah2", "--uncertainty", "0.2",
        "--duration", "2", "--jobs", "1", "--quiet"]


def digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def one_line_error(capsys, *words) -> str:
    """The one stderr line of a refused command; every word in it (case-insensitive), no traceback."""
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    lines = [ln for ln in err.strip().splitlines() if ln]
    assert len(lines) == 1, err
    for w in words:
        assert w.lower() in lines[0].lower(), lines[0]
    return lines[0]


def hil(*args, timeout=300, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([PY, "-m", "hil", *map(str, args)], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout, **kw)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """A small campaign's results table (8 reference runs), and the folder it is in."""
    d = tmp_path_factory.mktemp("camp")
    out = d / "R.parquet"
    assert main(["campaign", "run", "--out", str(out), *GRID, "--uncertainty", "0,0.2", "--seeds", "0..1"]) == 0
    return out


# ---- files destroyed or the wrong thing run ----------------------------------------------------------

def test_report_markdown_onto_its_own_results_is_refused(results, capsys):
    before = digest(results)
    capsys.readouterr()
    assert main(["campaign", "report", str(results), "--markdown", str(results)]) == 2
    one_line_error(capsys, "same file", str(results))
    assert digest(results) == before
    link = results.parent / "hard-link.md"      # by inode, not by name
    os.link(results, link)
    try:
        assert main(["campaign", "report", str(results), "--markdown", str(link), "--overwrite"]) == 2
        one_line_error(capsys, "same file")
        assert digest(results) == before
    finally:
        link.unlink()


def test_report_markdown_never_replaces_an_existing_file_unasked(results, tmp_path, capsys):
    rec = tmp_path / "rec.mcap"
    rec.write_bytes(b"a recording\n" * 100)
    before = digest(rec)
    capsys.readouterr()
    assert main(["campaign", "report", str(results), "--markdown", str(rec)]) == 2
    one_line_error(capsys, "already exists", "--overwrite")
    assert digest(rec) == before
    assert main(["campaign", "report", str(results), "--markdown", str(rec), "--overwrite"]) == 0
    assert rec.read_text().startswith("8 runs")
    assert main(["campaign", "report", str(results), "--markdown", str(tmp_path)]) == 2
    one_line_error(capsys, "is a folder")
    assert [p.name for p in tmp_path.iterdir()] == ["rec.mcap"]     # no partial left behind


def test_report_plots_never_replace_existing_figures_unasked(results, tmp_path, capsys):
    figs = tmp_path / "figs"
    assert main(["campaign", "report", str(results), "--plots", str(figs)]) == 0
    made = sorted(figs.iterdir())
    assert made and all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in made)
    made[0].write_bytes(b"my own figure")
    capsys.readouterr()
    assert main(["campaign", "report", str(results), "--plots", str(figs)]) == 2
    one_line_error(capsys, "already exists", "--overwrite")
    assert made[0].read_bytes() == b"my own figure"
    assert main(["campaign", "report", str(results), "--plots", str(figs), "--overwrite"]) == 0
    assert made[0].read_bytes()[:4] == b"\x89PNG"
    assert not [p for p in figs.iterdir() if ".partial" in p.name]
    capsys.readouterr()
    assert main(["campaign", "report", str(results), "--plots", str(made[0])]) == 2      # --plots FILE
    one_line_error(capsys, "not a folder")


def test_campaign_out_onto_its_spec_is_refused_even_with_overwrite(tmp_path, capsys):
    spec = tmp_path / "c.toml"
    spec.write_text('[campaign]\nname = "c"\nduration_s = 2.0\nseeds = "0..1"\n')
    before = digest(spec)
    assert main(["campaign", "run", str(spec), "--out", str(spec), "--overwrite", "--jobs", "1", "--quiet"]) == 2
    one_line_error(capsys, "same file", "input")
    assert digest(spec) == before


def test_campaign_out_a_folder_is_refused_before_running(tmp_path, capsys):
    t0 = time.monotonic()
    assert main(["campaign", "run", "--out", str(tmp_path), "--overwrite", *GRID, "--duration", "500",
                 "--seeds", "0..3"]) == 2
    one_line_error(capsys, "is a folder")
    assert list(tmp_path.iterdir()) == []
    assert time.monotonic() - t0 < 60            # refused, not 8 runs of 500 s and then lost


def test_board_virtual_never_turns_a_recording_into_a_flash_image(tmp_path, capsys):
    from hil.paths import FIRMWARE_HEX

    rec = tmp_path / "rec.mcap"
    rec.write_bytes(b"\x89MCAP0\r\n" + b"\0" * 5000)
    before = digest(rec)
    assert main(["board", "virtual", "--flash", str(rec), "--load", str(FIRMWARE_HEX)]) == 2
    one_line_error(capsys, "not a flash image", str(rec))
    assert digest(rec) == before
    assert main(["board", "virtual", "--flash", str(rec)]) == 2
    one_line_error(capsys, "not a flash image")
    assert digest(rec) == before


def test_flash_image_is_written_beside_and_never_over_its_hex(tmp_path):
    from hil.board.image import FLASH_SIZE, write_image
    from hil.paths import FIRMWARE_HEX
    from hil.record.output import OutputError

    img = tmp_path / "flash.img"
    write_image(img, FIRMWARE_HEX)
    assert img.stat().st_size == FLASH_SIZE
    write_image(img, FIRMWARE_HEX)                 # an image is replaced by an image
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flash.img"]
    hex_copy = tmp_path / "fw.hex"
    shutil.copy(FIRMWARE_HEX, hex_copy)
    with pytest.raises(OutputError):
        write_image(hex_copy, hex_copy)
    assert hex_copy.read_bytes() == Path(FIRMWARE_HEX).read_bytes()


def test_campaign_firmware_that_is_not_an_elf_is_refused(tmp_path, capsys, avr_elf, host_binary):
    echo = tmp_path / "echo_fw"
    echo.write_text("#!/bin/sh\necho hi\n")
    echo.chmod(0o755)
    out = tmp_path / "r.parquet"
    for target in ("sim", "host"):
        assert main(["campaign", "run", "--out", str(out), "--target", target, "--firmware", str(echo),
                     "--duration", "1", "--jobs", "1", "--quiet"]) == 2
        one_line_error(capsys, "not an elf", str(echo))
    # an AVR build given to a host-only grid would be dropped and the default host build run: refused
    assert main(["campaign", "run", "--out", str(out), "--target", "host", "--firmware", str(avr_elf),
                 "--duration", "1", "--jobs", "1", "--quiet"]) == 2
    one_line_error(capsys, "sim build", "--target sim")
    assert not out.exists()
    from hil.campaign.firmware import build_target

    assert build_target(avr_elf) == "sim" and build_target(host_binary) == "host"


@pytest.fixture(scope="module")
def serial_and_pins_recordings(tmp_path_factory, avr_elf, robot_elf):
    from hil.session import Session, SessionConfig

    d = tmp_path_factory.mktemp("boards")
    serial, pins = d / "serial.mcap", d / "pins.mcap"
    Session(SessionConfig(target="sim", duration_s=0.3, record=serial, elf=avr_elf)).run()
    Session(SessionConfig(target="sim", scenario="field", duration_s=0.3, record=pins, elf=robot_elf,
                          profile="robot", io="pins")).run()
    return serial, pins


def test_replay_refuses_a_build_of_the_other_board(serial_and_pins_recordings, robot_elf, host_binary, avr_elf,
                                                   capsys):
    serial, pins = serial_and_pins_recordings
    capsys.readouterr()
    assert main(["replay", str(serial), "--target", "sim", "--firmware", str(robot_elf)]) == 2
    one_line_error(capsys, "--io serial", "robot board")
    assert main(["replay", str(pins), "--target", "host", "--firmware", str(host_binary)]) == 2
    one_line_error(capsys, "--io pins", "robot build")
    assert main(["replay", str(pins), "--target", "sim", "--firmware", str(avr_elf)]) == 2
    one_line_error(capsys, "--io pins")
    # the right builds still replay
    assert main(["replay", str(serial), "--target", "sim", "--firmware", str(avr_elf)]) == 0
    assert main(["replay", str(pins), "--target", "sim", "--firmware", str(robot_elf)]) == 0


# ---- verdicts that stay open -------------------------------------------------------------------------

@pytest.mark.parametrize("fault", ["imu_nak@1", "encoder_stuck:1@1"])
def test_a_sensor_fault_the_firmware_raises_fails_the_session_by_name(fault, robot_elf, capsys):
    rc = main(["run", "--target", "sim", "--io", "pins", "--profile", "robot", "--scenario", "field",
               "--duration", "3", "--firmware", str(robot_elf), "--pin-fault", fault, "--quiet", "--json"])
    out = capsys.readouterr()
    assert rc == 1, out.err
    result = json.loads(out.out)
    crit = {c["name"]: c for c in result["verdict"]["criteria"]}["sensor_fault_fraction"]
    n = result["status_steps"]["sensor_fault"]
    assert crit["passed"] is False and n >= 100 and crit["note"].startswith(f"{n} of 300 steps")
    assert "sensor_fault_fraction" in result["failure"] and "HIL_STATUS_SENSOR_FAULT" in out.err
    # asked for: a session expected to degrade relaxes it explicitly
    rc = main(["run", "--target", "sim", "--io", "pins", "--profile", "robot", "--scenario", "field",
               "--duration", "3", "--firmware", str(robot_elf), "--pin-fault", fault, "--quiet", "--json",
               "--max-status-fraction", "sensor_fault=1", "--max-rms-error", "100", "--max-position-error", "100"])
    assert rc == 0, capsys.readouterr().err


def test_status_bits_are_judged_with_their_counts():
    from hil.session.verdict import VerdictCriteria, count_status, judge

    counts = count_status([0, 1, 1 | 128, 8, 8, 8, 4, 2, 2] + [1] * 11)
    assert counts == {"sensor_fault": 1, "link_loss": 2, "saturated": 3, "duty_saturated": 0, "boundary": 1}
    common = dict(steps=20, answered=20, misses=0, rms_m=0.01, max_m=0.02, realtime=False, board="avr",
                  step_cycles_max=1.0, cycles_per_period=10.0)
    v = judge(VerdictCriteria(), status_counts=counts, **common)
    assert [c.name for c in v.failed] == ["sensor_fault_fraction", "link_loss_fraction"]
    assert "1 of 20 steps flagged HIL_STATUS_SENSOR_FAULT" in v.reason()
    healthy = judge(VerdictCriteria(), status_counts=count_status([1] * 20), **common)
    assert healthy.passed
    saturated = judge(VerdictCriteria(), status_counts=count_status([9] * 20), **common)
    assert [c.name for c in saturated.failed] == ["saturated_fraction"]


# ---- campaigns ---------------------------------------------------------------------------------------

def test_a_fifo_as_the_spec_is_refused_not_waited_on(tmp_path):
    fifo = tmp_path / "c.toml"
    os.mkfifo(fifo)
    done = hil("campaign", "run", fifo, "--out", tmp_path / "r.parquet", timeout=120)
    assert done.returncode == 2 and "FIFO" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize("args, words", [
    (["--seeds", "0..999999999"], ["1,000,000,000 seeds", "smaller range"]),
    (["--seeds", "0..150000", "--uncertainty", "0,0.1"], ["600,004 runs", "split"]),
    (["--batch", "-1"], ["--batch -1", "at least 1"]),
    (["--batch", "0"], ["--batch 0"]),
    (["--rate", "0"], ["--rate", "0 must be positive"]),     # hil.settings' argument group: argparse refuses it
    (["--checkpoint", "nan"], ["--checkpoint nan"]),
    (["--dask", "nonsense"], ["--dask 'nonsense'", "tcp://"]),
    (["--dask-timeout", "-1"], ["--dask-timeout -1"]),
    (["--duration", "inf"], ["duration_s", "positive"]),
])
def test_campaign_options_that_cannot_run_are_refused_at_once(args, words, tmp_path, capsys):
    out = tmp_path / "r.parquet"
    try:
        rc = main(["campaign", "run", "--out", str(out), "--quiet", *args])
    except SystemExit as exc:         # refused by the argument parser (one line, exit 2), as the command line does
        rc = exc.code
    assert rc == 2
    one_line_error(capsys, *words)
    assert not out.exists()


def test_record_dir_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "notes.txt"
    f.write_text("mine\n")
    assert main(["campaign", "run", "--out", str(tmp_path / "r.parquet"), "--record-dir", str(f), *GRID]) == 2
    one_line_error(capsys, "--record-dir", "is a file")
    assert f.read_text() == "mine\n"


def _running(ex, deadline_s=300.0) -> int:
    """A slot whose worker is running a task (the driver's own table), waiting for one."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < deadline_s:
        busy = [i for i, seq in enumerate(ex.running) if seq >= 0]
        if busy:
            return busy[0]
        time.sleep(0.01)
    pytest.fail("no campaign worker started a task")


def test_a_worker_killed_mid_task_is_a_failed_row_and_the_campaign_goes_on(tmp_path):
    """SIGKILL of one local worker while it runs a task: that task's runs are error rows naming the signal,
    every other run completes on a restarted pool, the results table holds every row."""
    import threading

    from hil.campaign.driver import run_campaign
    from hil.campaign.executors import LocalExecutor
    from hil.campaign.spec import CampaignSpec

    spec = CampaignSpec(controller=["h2", "ah2"], duration_s=[100.0], seeds=[0, 1, 2])
    ex = LocalExecutor(2)
    killed = {}

    def kill_one():
        slot = _running(ex)
        killed["pid"], killed["seq"] = ex.pids[slot], ex.running[slot]
        os.kill(ex.pids[slot], signal.SIGKILL)

    try:
        ex.wait_ready()
        killer = threading.Thread(target=kill_one)
        killer.start()
        outcome = run_campaign(spec, tmp_path / "r.parquet", [], progress=False, executor=ex, batch=1)
        killer.join()
        assert ex.restarts == 1
    finally:
        ex.close()
    bad = [r for r in outcome.rows if r["status"] != "ok"]
    assert len(outcome.rows) == 6 and len(bad) == 1, bad
    assert bad[0]["error"] == f"WorkerLost: campaign worker pid {killed['pid']} killed by SIGKILL while running it"
    from hil.campaign.results import read_results

    assert len(read_results(tmp_path / "r.parquet")[0]) == 6


def _descendants(pid: int) -> list:
    import psutil

    return psutil.Process(pid).children(recursive=True)


def _alive(procs) -> list:
    import psutil

    out = []
    for p in procs:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p.pid)
        except psutil.NoSuchProcess:
            pass
    return out


def _campaign_proc(out: Path) -> subprocess.Popen:
    return subprocess.Popen([PY, "-m", "hil", "campaign", "run", "--out", str(out), "--controller", "h2,ah2",
                             "--duration", "100", "--seeds", "0..5", "--jobs", "2", "--batch", "1", "--quiet",
                             "--checkpoint", "0"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(pred, what: str, deadline_s: float = 300.0):
    wait_for(pred, deadline_s, what)


def test_no_process_outlives_a_campaign_whose_driver_is_killed(tmp_path):
    out = tmp_path / "r.parquet"
    proc = _campaign_proc(out)
    try:
        _wait_for(out.exists, "the first checkpoint")
        kids = _descendants(proc.pid)
        assert len(kids) >= 3                      # two workers and the resource tracker
    finally:
        proc.kill()
        proc.communicate(timeout=60)
    _wait_for(lambda: not _alive(kids), f"the campaign's processes to end ({_alive(kids)} left)", 120)


def test_killing_the_resource_tracker_is_one_line_not_tracebacks(tmp_path):
    out = tmp_path / "r.parquet"
    proc = _campaign_proc(out)
    try:
        _wait_for(out.exists, "the first checkpoint")
        tracker = [k for k in _descendants(proc.pid) if "resource_tracker" in " ".join(k.cmdline())]
        assert len(tracker) == 1
        tracker[0].send_signal(signal.SIGKILL)
        _, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "KeyError" not in err, err
    assert "resource tracker" in err and len(err.strip().splitlines()) == 1, err


# ---- memory over a long session ----------------------------------------------------------------------

def test_a_long_session_does_not_grow_the_rig():
    """A 240 s emulated session (24,000 steps) on the host build, RSS sampled: after the first half (the
    bounded logs full) the rig grows by far less than the ~560 B a step it grew before (a StepRecord, a pose
    and a HIL_TELEMETRY kept per step: 6.7 MB over this half). Memory, not speed: load does not change it."""
    from hil.bench.soak import run_soak

    soak = run_soak("host", duration_s=240.0, every_s=5.0, warmup=0.5)
    fig = soak.figures()
    assert fig["samples"] >= 20
    assert fig["slope_b_per_step"] < 100, fig
    assert fig["rss_growth_after_warmup_mb"] < 2.0, fig
    assert fig["fds_max"] - fig["fds_start"] <= 8, fig


def test_the_step_and_telemetry_logs_are_bounded_and_count_every_step():
    from hil.session.result import StepRecord
    from hil.session.steplog import StepLog, TelemetryLog
    from hil.timing import timing_figures

    log = StepLog(window=100)
    recs = [StepRecord(k, 10_000_000 * k, 10_000_000 * k + 1_000_000 + 1000 * (k % 7), 900 + k % 5, 1 | (128 * (k == 3)),
                       k % 50 == 0, k % 10 != 0) for k in range(1000)]
    for r in recs:
        log.append(r)
    assert len(log) == 1000 and len(list(log)) == 100 and list(log)[0].k == 900
    assert log.answered == 900 and log.misses == 20 and log.status["sensor_fault"] == 1
    full = timing_figures(recs, [])
    mine = timing_figures(log, [])
    for key in ("steps", "step_cycles_min", "step_cycles_median", "step_cycles_p99", "step_cycles_max",
                "deadline_misses", "latency_ms_median", "latency_ms_p99", "latency_ms_max"):
        assert mine[key] == pytest.approx(full[key], rel=5e-3), key
    assert mine["period_jitter_ms"] == pytest.approx(full["period_jitter_ms"], abs=1e-9)
    tel = TelemetryLog(window=4)

    class Msg:
        def __init__(self, i):
            self.frames_ok, self.crc_errors, self.rejected = (i * 1000) % 65536, 0, 0
            self.seq_gaps = self.overruns = self.link_losses = 0
            self.loop_cycles, self.stack_high_water, self.time_us = 500 + i, 100 + i % 3, i

    for i in range(200):
        tel.append(Msg(i))
    assert len(tel) == 200 and len(list(tel)) == 4 and tel.totals["frames_ok"] == 199_000
    assert tel.stack_high_water == 102


# ---- smaller: one line with the fix and exit 2, not a raw exception or silent acceptance ---------------

def test_golden_out_a_file_is_one_line(tmp_path, capsys):
    f = tmp_path / "golden.txt"
    f.write_text("mine\n")
    assert main(["golden", "--out", str(f)]) == 2
    one_line_error(capsys, "--out", "is a file")
    assert f.read_text() == "mine\n"


def test_foreign_parquet_for_report_and_resume_is_one_line(tmp_path, capsys):
    import pyarrow as pa
    import pyarrow.parquet as pq

    foreign = tmp_path / "other.parquet"
    pq.write_table(pa.table({"x": [1, 2, 3]}), foreign)
    before = digest(foreign)
    assert main(["campaign", "report", str(foreign)]) == 2
    one_line_error(capsys, "not a campaign results table", "run_id")
    assert main(["campaign", "run", "--out", str(foreign), "--resume", *GRID]) == 2
    one_line_error(capsys, "not a campaign results table")
    assert digest(foreign) == before


def test_report_on_a_fifo_or_a_folder_says_what_it_is(tmp_path, capsys):
    fifo = tmp_path / "r.parquet"
    os.mkfifo(fifo)
    assert main(["campaign", "report", str(fifo)]) == 2
    one_line_error(capsys, "FIFO")
    assert main(["campaign", "report", str(tmp_path)]) == 2
    one_line_error(capsys, "is a folder")


def test_report_metric_that_is_no_column_is_refused(results, capsys):
    capsys.readouterr()
    assert main(["campaign", "report", str(results), "--metric", "nope"]) == 2
    one_line_error(capsys, "--metric 'nope'", "rms_position_error_m")
    assert main(["campaign", "report", str(results), "--metric", "rms_position_error_m"]) == 0


@pytest.mark.parametrize("until", ["-1", "nan", "0", "inf"])
def test_replay_until_must_be_a_positive_time(until, serial_and_pins_recordings, capsys):
    serial, _ = serial_and_pins_recordings
    capsys.readouterr()
    assert main(["replay", str(serial), "--target", "reference", "--until", until]) == 2
    one_line_error(capsys, "--until")


@pytest.mark.parametrize("spec", ["", " ", ","])
def test_an_empty_fault_is_refused(spec, capsys):
    assert main(["run", "--target", "host", "--duration", "0.5", "--fault", spec, "--quiet"]) == 2
    one_line_error(capsys, "--fault", "names no fault")


def test_board_virtual_rfc2217_on_a_busy_port_is_one_line(tmp_path):
    import socket

    busy = socket.create_server(("127.0.0.1", 0))
    port = busy.getsockname()[1]
    try:
        done = hil("board", "virtual", "--flash", tmp_path / "f.img", "--rfc2217", port, "--free-run", timeout=120)
    finally:
        busy.close()
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr and f"cannot listen on 127.0.0.1:{port}" in done.stderr
    assert "choose another port" in done.stderr
    assert hil("board", "virtual", "--rfc2217", "-1", timeout=60).returncode == 2


def test_mavlink_forward_to_an_ipv6_address_in_brackets_reaches_it():
    import socket

    from hil.live.forward import ForwardTarget, MavlinkForwarder

    rx = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
    rx.bind(("::1", 0))
    rx.settimeout(30)
    try:
        target = ForwardTarget.parse(f"udp:[::1]:{rx.getsockname()[1]}")
        assert target.host == "::1"
        fwd = MavlinkForwarder(target)
        fwd.send(b"\xfd hello")
        assert rx.recvfrom(100)[0] == b"\xfd hello"
    finally:
        rx.close()


def test_live_view_on_ipv6_prints_a_url_a_browser_takes():
    from hil.live.server import LiveConfig, LiveServer

    try:
        server = LiveServer(LiveConfig(host="::1", port=0))
    except Exception as exc:      # noqa: BLE001 - no IPv6 loopback here: say so, do not pass silently
        pytest.fail(f"cannot listen on ::1: {exc}")
    try:
        assert server.url == f"ws://[::1]:{server.port}"
    finally:
        server.close()


def test_hil_sim_plot_goes_through_the_output_rule(tmp_path, capsys):
    """`hil sim --plot DIR` never replaces a figure unasked, refuses a file as DIR before running, and writes
    every figure whole (issue 26: every file a command writes goes through the output module)."""
    figs = tmp_path / "figs"
    args = ["sim", "--profile", "paper", "--scenario", "rect", "--duration", "1", "--plot", str(figs)]
    assert main(args) == 0
    capsys.readouterr()
    written = sorted(p.name for p in figs.iterdir())
    assert written == sorted(["path.png", "pose.png", "errors.png", "torques.png", "lambda.png"])
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in figs.iterdir())
    (figs / "path.png").write_bytes(b"mine")
    assert main(args) == 2
    one_line_error(capsys, "path.png already exists", "--overwrite")
    assert (figs / "path.png").read_bytes() == b"mine"
    assert main([*args, "--overwrite"]) == 0
    assert (figs / "path.png").read_bytes()[:4] == b"\x89PNG"
    capsys.readouterr()
    f = tmp_path / "notes.txt"
    f.write_text("mine\n")
    assert main(["sim", "--profile", "paper", "--duration", "1", "--plot", str(f)]) == 2
    one_line_error(capsys, "is a file, not a folder")
    assert f.read_text() == "mine\n"
