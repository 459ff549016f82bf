"""hil campaign executors: a real Dask scheduler and two workers (separate processes on loopback), local worker
processes and this process give identical tables; an interrupted campaign resumes without redoing rows."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hil.campaign.firmware import sha256_file
from hil.campaign.results import read_results
from hil.cli import main
from helpers.sessions import wait_for as _wait_for

pytestmark = pytest.mark.slow
BIN = Path(sys.executable).parent
GRID = ["--target", "reference", "--profile", "paper", "--scenario", "rect", "--controller", "h2,ah2", "--uncertainty", "0,0.2",
        "--duration", "4", "--seeds", "0..2", "--quiet"]




@pytest.fixture(scope="module")
def dask_address(tmp_path_factory):
    """`dask scheduler` and two `dask worker` processes on 127.0.0.1; their address."""
    folder = tmp_path_factory.mktemp("dask")
    sched = folder / "scheduler.json"
    logs = open(folder / "dask.log", "wb")
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(sched)], stdout=logs, stderr=logs)]
    try:
        _wait_for(sched.exists, 60, "the Dask scheduler's file")
        _wait_for(lambda: "address" in sched.read_text(), 10, "the scheduler's address")
        address = json.loads(sched.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for i in range(2):
            procs.append(subprocess.Popen([str(BIN / "dask"), "worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                                           "--no-dashboard", "--no-nanny", "--name", f"hil-{i}"], stdout=logs, stderr=logs))
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=90)
            assert len(client.scheduler_info()["workers"]) == 2
        yield address
    finally:
        for p in procs[1:]:              # the workers (no nanny: nothing else to stop) hold nothing to keep
            p.kill()
        procs[0].send_signal(signal.SIGTERM)
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=60)
        logs.close()


def _rows(path: Path) -> list:
    rows, _ = read_results(path)
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def test_local_dask_and_inline_give_identical_tables(tmp_path, dask_address, capsys):
    """Same spec, three executors: the same rows, value for value, except wall time."""
    assert main(["campaign", "run", "--out", str(tmp_path / "inline.parquet"), "--jobs", "1", *GRID]) == 0
    assert main(["campaign", "run", "--out", str(tmp_path / "local.parquet"), "--jobs", "2", "--batch", "2", *GRID]) == 0
    assert main(["campaign", "run", "--out", str(tmp_path / "dask.parquet"), "--dask", dask_address, "--batch", "1",
                 *GRID]) == 0
    from distributed import Client

    with Client(dask_address, timeout=30) as client:     # the campaign pinned each worker to its own core
        where = client.run(lambda: sorted(os.sched_getaffinity(0)))
    assert sorted(len(c) for c in where.values()) == [1, 1]
    if len(os.sched_getaffinity(0)) >= 2:
        assert len({tuple(c) for c in where.values()}) == 2
    inline = _rows(tmp_path / "inline.parquet")
    assert len(inline) == 12 and all(r["status"] == "ok" for r in inline)
    assert _rows(tmp_path / "local.parquet") == inline
    assert _rows(tmp_path / "dask.parquet") == inline


def test_sim_target_on_dask_workers_runs_the_shipped_elf(tmp_path, dask_address, avr_elf, bridge_binary):
    """A sim run on a Dask worker: the ELF travels with the task and is checked by sha256 there."""
    out = tmp_path / "sim.parquet"
    rc = main(["campaign", "run", "--out", str(out), "--dask", dask_address, "--target", "sim", "--profile", "paper", "--scenario", "rect",
               "--controller", "ah2", "--duration", "1", "--seeds", "0", "--quiet", "--firmware", str(avr_elf),
               "--record-dir", str(tmp_path / "mcap")])
    rows, _ = read_results(out)
    assert rc == 0, rows[0].get("error")
    (row,) = rows
    assert row["status"] == "ok" and row["firmware_sha256"] == sha256_file(avr_elf)
    assert row["sim_s"] == pytest.approx(1.0) and row["ref_torque_max_abs_err"] < 1e-4
    # its recording, one MCAP per run named by the run id, reads back with the rig's reader
    mcap = tmp_path / "mcap" / f"{row['run_id']}.mcap"
    assert main(["info", str(mcap)]) == 0


def test_dask_local_cluster(tmp_path):
    assert main(["campaign", "run", "--out", str(tmp_path / "lc.parquet"), "--dask", "local", "--jobs", "2",
                 *GRID[:-5], "--seeds", "0", "--duration", "2", "--quiet"]) == 0
    assert len(read_results(tmp_path / "lc.parquet")[0]) == 4


def test_unreachable_scheduler_is_exit_2(tmp_path, capsys):
    rc = main(["campaign", "run", "--out", str(tmp_path / "x.parquet"), "--dask", "tcp://127.0.0.1:1", "--dask-timeout", "2",
               *GRID])
    assert rc == 2 and "cannot reach the Dask scheduler" in capsys.readouterr().err
    assert not (tmp_path / "x.parquet").exists()


def test_interrupted_campaign_resumes_without_redoing_rows(tmp_path):
    """SIGINT mid-way: exit 130 with the finished rows on disk; --resume runs only the rest; the final table
    equals an uninterrupted campaign's."""
    out = tmp_path / "r.parquet"
    grid = ["--target", "reference", "--profile", "paper", "--scenario", "rect", "--controller", "h2,ah2", "--uncertainty", "0.2",
            "--duration", "200", "--seeds", "0..19", "--jobs", "1", "--batch", "1", "--quiet"]
    proc = subprocess.Popen([str(BIN / "hil"), "campaign", "run", "--out", str(out), "--checkpoint", "0", *grid],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for(out.exists, 120, "the first checkpoint")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    done = len(read_results(out)[0])
    assert 0 < done < 40
    res = subprocess.run([str(BIN / "hil"), "campaign", "run", "--out", str(out), "--resume", "--json", *grid],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["ran"] == 40 - done
    assert main(["campaign", "run", "--out", str(tmp_path / "whole.parquet"), *grid]) == 0
    assert _rows(out) == _rows(tmp_path / "whole.parquet")


def _affinity_and_threads(_):
    import numba

    return sorted(os.sched_getaffinity(0)), numba.get_num_threads(), "plant.batch" in sys.modules, os.getpid()


def test_local_workers_are_pinned_one_per_core_and_started_warm():
    """Each local worker process runs on its own core with numba on one thread; all are started and have the
    batched kernel loaded before the first task is handed to them."""
    from concurrent.futures import wait as wait_all

    from hil.campaign.executors import LocalExecutor, available_cores

    cores = available_cores()
    ex = LocalExecutor(2)
    try:
        assert ex.wait_ready() > 0 and ex.ready.value == 2 and ex.counter.value == 2
        futs = [ex.pool.submit(_affinity_and_threads, i) for i in range(8)]
        wait_all(futs)
        seen = {tuple(f.result()[0]) for f in futs}
        assert all(len(s) == 1 and s[0] in cores for s in seen)
        assert all(f.result()[1] == 1 and f.result()[2] for f in futs)
        assert len({f.result()[3] for f in futs}) <= 2
    finally:
        ex.close()


def test_one_started_pool_serves_several_campaigns(tmp_path):
    """A LocalExecutor passed to run_campaign stays up for the next campaign (no new worker starts), and its
    tables equal those of this process."""
    from hil.campaign.driver import run_campaign
    from hil.campaign.executors import LocalExecutor
    from hil.campaign.spec import CampaignSpec

    spec = CampaignSpec(controller=["h2", "ah2"], uncertainty=[0.0, 0.2], duration_s=[2.0], seeds=[0, 1, 2])
    inline = run_campaign(spec, tmp_path / "inline.parquet", [], jobs=1, progress=False)
    ex = LocalExecutor(2)
    try:
        ex.wait_ready()
        first = run_campaign(spec, tmp_path / "a.parquet", [], progress=False, executor=ex, batch=2)
        second = run_campaign(spec, tmp_path / "b.parquet", [], progress=False, executor=ex, batch=3)
        assert ex.counter.value == 2                      # the same two workers served both
        assert first.ran == second.ran == 12 and first.failed == second.failed == 0
    finally:
        ex.close()
    assert _rows(tmp_path / "a.parquet") == _rows(tmp_path / "b.parquet") == _rows(tmp_path / "inline.parquet")
    assert inline.ran == 12
