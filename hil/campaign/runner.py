"""The worker side: run one task (a list of RunSpecs) and return one row per run, never raising for a run.

Reference runs of the paper profile go through plant.batch together (bit-identical to running them one at a
time, so the row does not depend on how runs were split into tasks or onto workers); the batched kernel does
not model the robot profile (motors, drivers, battery, traction, its sensors), so robot-profile reference runs
take the one-at-a-time loop (plant.sim.run_closed_loop). The row's `loop` column says which ran: `batch`,
`per_run`, or `session`. Sim and host runs are one emulated Session each, on the firmware bytes that came with
the task (checked by sha256 here), with the task's plant profile.
"""
from __future__ import annotations

import functools
import json
import math
import os
import signal
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from .spec import RunSpec

CONFIG_KEYS = ("target", "scenario", "controller", "profile", "uncertainty", "variation", "seed", "duration_s",
               "rate_hz", "firmware", "firmware_sha256", "profile_sha256")


@dataclass
class CampaignTask:
    """What a worker needs: the runs, the firmware bytes by sha256 (name, bytes), where to put MCAP files."""

    key: str
    runs: list
    blobs: dict = field(default_factory=dict)
    record_dir: Optional[str] = None


class FailedOnPurpose(RuntimeError):
    """Raised by a run listed in the spec's fail_seeds: exercises the failure path end to end."""


@functools.lru_cache(maxsize=1)
def _git_revision() -> str:
    from ..session import git_revision

    return git_revision()


def base_row(run: RunSpec) -> dict:
    """The columns every row has, whatever happened: id, configuration, code revision."""
    row = {"run_id": run.run_id, "index": run.index}
    cfg = run.config()
    for key in CONFIG_KEYS:
        row[key] = cfg[key]
    if run.firmware:
        from ..session import portable_path

        row["firmware"] = portable_path(run.firmware)      # inside the checkout: relative to it
    row["params"] = json.dumps(cfg["params"], sort_keys=True)
    for name, value in run.params:
        row[f"param_{name}"] = value
    row["git_revision"] = _git_revision()
    return row


def _figures(figures: dict) -> dict:
    """A run's --json figures as flat columns: nested values as JSON text, NaN kept as NaN."""
    out = {}
    for key, value in figures.items():
        if key in CONFIG_KEYS:
            continue
        if isinstance(value, (dict, list, tuple)):
            value = json.dumps(value, default=str, sort_keys=True)
        elif value is not None and not isinstance(value, (bool, int, float, str)):
            value = str(value)
        out[key] = value
    return out


def _error_row(run: RunSpec, exc: BaseException, wall_s: float) -> dict:
    row = base_row(run)
    text = f"{type(exc).__name__}: {exc}".splitlines()[0] if str(exc) else type(exc).__name__
    row.update(status="error", error=text, wall_s=wall_s)
    return row


def _reference_jobs(run: RunSpec, params_by_set: dict):
    """(WorldConfig, ControllerParams) of a reference run; params_by_set: the task's parsed parameter sets."""
    from plant.params import ControllerParams
    from plant.world import WorldConfig

    if run.fail:
        raise FailedOnPurpose(f"seed {run.seed} is in the spec's fail_seeds")
    check_profile(run)
    cfg = WorldConfig(scenario=run.scenario, controller=run.controller, uncertainty=run.uncertainty,
                      variation=run.variation, seed=run.seed, control_rate_hz=run.rate_hz, duration_s=run.duration_s,
                      profile=run.profile, params=dict(run.params))      # the row's params win over the profile's
    if run.params not in params_by_set:
        params_by_set[run.params] = ControllerParams.from_toml(**dict(run.params))
    return cfg, params_by_set[run.params]


def loop_of(run: RunSpec) -> str:
    """Which loop runs it: `batch` (reference runs the kernel models: the paper profile), `per_run` (the others:
    the robot profile, or a parameter such as LAM_PROJECT=1 whose stage the kernel lacks) or `session` (sim, host)."""
    from plant.batch_scope import outside_scope

    if run.target != "reference":
        return "session"
    return "batch" if outside_scope(run.profile, dict(run.params)) is None else "per_run"


def check_profile(run: RunSpec) -> None:
    """A robot-profile run uses the plant/robot.toml it was expanded with (same sha256 on this worker)."""
    if run.profile != "robot":
        return
    from plant.profiles import ROBOT_TOML
    from .firmware import sha256_file

    got = sha256_file(ROBOT_TOML)
    if got != run.profile_sha256:
        raise ValueError(f"plant/robot.toml here has sha256 {got[:12]}, the campaign was expanded with "
                         f"{run.profile_sha256[:12]}: the worker's checkout differs")


def _run_per_run(runs: list, rows: dict, params_by_set: dict) -> None:
    """Reference runs the batched kernel does not model (the robot profile): one at a time, plant.sim's loop."""
    from plant.sim import controller_params_for, run_closed_loop

    for run in runs:
        t0 = time.perf_counter()
        try:
            cfg, cparams = _reference_jobs(run, params_by_set)
            metrics = run_closed_loop(cfg, cparams).metrics
        except Exception as exc:      # noqa: BLE001 - a bad run is a row, never the end of the campaign
            rows[run.index] = _error_row(run, exc, time.perf_counter() - t0)
            continue
        rows[run.index] = _ok_row(run, metrics, controller_params_for(cfg, cparams), "per_run")


def _ok_row(run: RunSpec, metrics: dict, cparams, loop: str) -> dict:
    row = base_row(run)
    row.update(status="ok", error="", loop=loop)
    row.update(_figures(metrics))
    row["config"] = json.dumps({**run.config(), "controller_params": cparams.as_dict()}, sort_keys=True, default=str)
    return row


def _run_reference(runs: list) -> list:
    """Reference runs: the paper profile's through plant.batch, the robot profile's one at a time; a run whose
    set-up fails is an error row, the others still run."""
    from plant.batch import run_batch
    from plant.sim import controller_params_for

    rows: dict = {}
    jobs, ok_runs, params_by_set = [], [], {}
    _run_per_run([r for r in runs if loop_of(r) == "per_run"], rows, params_by_set)
    for run in runs:
        if loop_of(run) == "per_run":
            continue
        try:
            jobs.append(_reference_jobs(run, params_by_set))
            ok_runs.append(run)
        except Exception as exc:      # noqa: BLE001 - a bad run is a row, never the end of the campaign
            rows[run.index] = _error_row(run, exc, 0.0)
    if jobs:
        try:
            result = run_batch(jobs)
            outcomes = list(zip(ok_runs, jobs, result.metrics))
        except Exception:             # noqa: BLE001 - isolate the culprit: one at a time
            outcomes = []
            for run, job in zip(ok_runs, jobs):
                t0 = time.perf_counter()
                try:
                    outcomes.append((run, job, run_batch([job]).metrics[0]))
                except Exception as exc:  # noqa: BLE001
                    rows[run.index] = _error_row(run, exc, time.perf_counter() - t0)
        for run, (cfg, cparams), metrics in outcomes:
            rows[run.index] = _ok_row(run, metrics, controller_params_for(cfg, cparams), "batch")
    return [rows[r.index] for r in runs]


def recording_path(folder: Path, run_id: str) -> Path:
    """RUN_ID.mcap in folder, or RUN_ID.N.mcap when a run is run again (--retry-errors): a recording is never
    replaced (the session's output handling refuses an existing file)."""
    path, n = folder / f"{run_id}.mcap", 1
    while path.exists():
        path, n = folder / f"{run_id}.{n}.mcap", n + 1
    return path


def _run_session(run: RunSpec, blobs: dict, record_dir: Optional[str], target: Optional[str] = None) -> dict:
    """One emulated session (sim: the ELF under simavr; host: the host build), its SessionResult.flat();
    ``target``: a board's port instead (a labgrid place's, hil.campaign.farm), running what it is flashed with."""
    from ..session import Session, SessionConfig
    from .firmware import materialize

    t0 = time.perf_counter()
    try:
        if run.fail:
            raise FailedOnPurpose(f"seed {run.seed} is in the spec's fail_seeds")
        check_profile(run)
        path = materialize(*blobs[run.firmware_sha256], run.firmware_sha256) if run.firmware_sha256 else None
        record = recording_path(Path(record_dir), run.run_id) if record_dir else None
        cfg = SessionConfig(target=target or run.target, scenario=run.scenario, controller=run.controller,
                            uncertainty=run.uncertainty, variation=run.variation, rate_hz=run.rate_hz,
                            duration_s=run.duration_s, seed=run.seed, params=dict(run.params), record=record,
                            profile=run.profile,
                            elf=path if run.target == "sim" else None, host_binary=path if run.target == "host" else None)
        result = Session(cfg).run()
    except Exception as exc:          # noqa: BLE001 - a failed session is a row with its error
        return _error_row(run, exc, time.perf_counter() - t0)
    row = base_row(run)
    row.update(status="ok" if result.ok else "error", error="" if result.ok else "session reported failure",
               loop="session", recording=record.name if record is not None and record.exists() else "")
    row.update(_figures(result.flat()))
    row["config"] = json.dumps(result.config, sort_keys=True, default=str)
    return row


def run_task(task: CampaignTask) -> list:
    """Run a task's runs; one row each, in the task's order. Never raises for a run's own failure."""
    ref = [r for r in task.runs if r.target == "reference"]
    rows = {row["index"]: row for row in _run_reference(ref)} if ref else {}
    for run in task.runs:
        if run.target != "reference":
            rows[run.index] = _run_session(run, task.blobs, task.record_dir)
    return [rows[r.index] for r in task.runs]


_WORKER: dict = {}      # in a worker process only: its slot and the driver's table of running tasks


def die_with_parent() -> None:
    """Linux: this process is killed when the process that started it dies (a campaign's driver killed with
    SIGKILL leaves no worker running on); elsewhere nothing."""
    import ctypes

    parent = os.getppid()
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)          # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:                          # the driver died before the line above
        os._exit(1)


def run_tracked(task: CampaignTask, seq: int) -> list:
    """run_task on a local worker, its sequence number written in the driver's table while it runs: a worker
    that dies (SIGKILL, a crash) is matched to the task it held, which becomes error rows."""
    running, slot = _WORKER.get("running"), _WORKER.get("slot")
    if running is not None:
        running[slot] = seq
    try:
        return run_task(task)
    finally:
        if running is not None:
            running[slot] = -1


def start_worker(counter, ready, cores: list, warm: bool = True, running=None, pids=None) -> None:
    """Worker-process initializer: pin to its own core (round robin over the cores this process may use), keep
    numba to one thread (N workers use N cores without contending), then, with warm, import the loops and load
    the batched kernel from numba's on-disk cache, so the first task does not pay for it; count it ready.
    running, pids: the driver's tables (one entry per slot) of the task each worker runs and its pid."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # Ctrl-C is the driver's: it keeps the rows, stops us
    die_with_parent()
    with counter.get_lock():
        slot = counter.value
        counter.value += 1
    if running is not None:
        _WORKER.update(slot=slot % len(running), running=running)
        pids[slot % len(running)] = os.getpid()
    if cores and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {cores[slot % len(cores)]})
    os.environ["NUMBA_NUM_THREADS"] = "1"
    try:
        import numba

        numba.set_num_threads(1)
    except (ImportError, ValueError):
        pass
    if warm:
        from plant.batch import warm_kernel
        import plant.sim  # noqa: F401 - the one-at-a-time loop (robot-profile runs)

        warm_kernel()
    with ready.get_lock():
        ready.value += 1


def sim_seconds(row: dict) -> float:
    """Simulated seconds a row stands for (0 for an error row)."""
    v = row.get("sim_s")
    return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else 0.0


def format_exception(exc: BaseException) -> str:
    """The last line of a traceback (for task-level failures reported as rows)."""
    return traceback.format_exception_only(type(exc), exc)[-1].strip()
