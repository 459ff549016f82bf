"""Running a campaign: split the runs into tasks, hand them to an executor, collect rows, checkpoint the results
file every few seconds (atomically) and show progress: runs done of total, failures, ETA, sim-s per wall-s."""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from .executors import make_executor
from .farm import farm_executor
from .firmware import sha256_file
from .results import write_results
from .runner import CampaignTask, loop_of, sim_seconds
from .spec import CampaignSpec, RunSpec

MAX_BATCH = 64               # reference runs per task: enough to amortise a task's set-up, small enough to spread


@dataclass
class CampaignOutcome:
    """What the run did: all rows (kept and new), how many ran now, failures, wall time, aggregate sim rate."""

    rows: list
    ran: int
    failed: int
    wall_s: float
    sim_s: float

    @property
    def sim_rate(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else 0.0


def make_tasks(runs: list, jobs: int, batch: Optional[int] = None) -> list:
    """Paper-profile reference runs grouped by trajectory and timing, in batches; every other run (robot-profile
    reference runs take the one-at-a-time loop; sim and host runs are one session each) a task of its own."""
    blobs: dict = {}
    tasks, groups = [], {}
    for run in runs:
        if loop_of(run) == "batch":
            groups.setdefault((run.scenario, run.duration_s, run.rate_hz), []).append(run)
        elif run.target == "reference" or not run.firmware:    # a farm's boards run what they are flashed with
            tasks.append([run])
        else:
            if run.firmware_sha256 not in blobs:
                data = Path(run.firmware).read_bytes()
                blobs[run.firmware_sha256] = (Path(run.firmware).name, data)
            tasks.append([run])
    ref_total = sum(len(g) for g in groups.values())
    size = batch or max(1, min(MAX_BATCH, math.ceil(ref_total / max(1, 4 * jobs))))
    ref_tasks = [g[i:i + size] for g in groups.values() for i in range(0, len(g), size)]
    out = []
    for members in ref_tasks + tasks:
        shas = {r.firmware_sha256 for r in members if r.firmware_sha256}
        out.append(CampaignTask(key=members[0].run_id, runs=members, blobs={s: blobs[s] for s in shas}))
    return out


def format_rate(rate: float) -> str:
    """Simulated seconds per wall second: whole numbers with separators, three digits below 100."""
    return f"{rate:,.0f}" if rate >= 100 else f"{rate:.3g}"


def expected_sim_s(runs: list) -> list:
    """Simulated seconds each run will cover: its duration, or its scenario's whole trajectory (per profile)."""
    from plant.world import World, WorldConfig

    lengths: dict = {}
    out = []
    for run in runs:
        if run.duration_s is not None:
            out.append(run.duration_s)
            continue
        key = (run.scenario, run.profile, run.rate_hz)
        if key not in lengths:
            world = World(WorldConfig(scenario=run.scenario, profile=run.profile, control_rate_hz=run.rate_hz,
                                      physics_rate_hz=run.rate_hz * 2, sensor_noise=False))
            lengths[key] = world.n_steps / run.rate_hz
        out.append(lengths[key])
    return out


class CampaignProgress:
    """A progress line on stderr (a rewritten line on a terminal, a line every few seconds otherwise): runs done
    of total, failures, ETA, aggregate simulated seconds per wall second.

    The ETA weighs what is left by its cost, not its count: a batched paper-profile run costs ~400 times less
    wall time per simulated second than a robot-profile run on the one-at-a-time loop. Per loop kind, the
    worker seconds per simulated second of the finished rows (their wall_s over their sim_s) price the pending
    runs' expected simulated seconds; ETA = elapsed x priced remaining / worker seconds done (the ratio carries
    the parallelism). A kind with no finished row yet is priced at the dearest kind seen."""

    def __init__(self, total: int, stream=None, enabled: bool = True, every_s: float = 5.0, pending=None,
                 clock=time.monotonic):
        self.total, self.stream, self.enabled = total, stream or sys.stderr, enabled
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.clock = clock
        self.t0 = clock()
        self.every_s, self._last = every_s, -math.inf
        self.done = self.failed = 0
        self.sim_s = 0.0
        self.pending: dict = {}           # run_id -> (loop kind, expected sim-s) of runs not finished
        self.kind_wall: dict = {}         # loop kind -> worker seconds of finished rows
        self.kind_sim: dict = {}          # loop kind -> simulated seconds of finished ok rows
        for run_id, kind, sim in (pending or ()):
            self.pending[run_id] = (kind, sim)

    def eta_s(self) -> float:
        """Seconds left (NaN before anything finished)."""
        work_done = sum(self.kind_wall.values())
        if not self.done or work_done <= 0.0:
            return math.nan if self.done < self.total else 0.0
        if not self.pending:            # no cost model given: by count
            return (self.total - self.done) * (self.clock() - self.t0) / self.done
        price = {k: self.kind_wall[k] / self.kind_sim[k] for k in self.kind_sim if self.kind_sim[k] > 0}
        dearest = max(price.values(), default=0.0)
        left = sum(sim * price.get(kind, dearest) for kind, sim in self.pending.values())
        return (self.clock() - self.t0) * left / work_done

    def line(self) -> str:
        wall = self.clock() - self.t0
        rate = self.sim_s / wall if wall > 0 else 0.0
        eta = self.eta_s()
        eta_text = f"{eta:.0f} s" if math.isfinite(eta) else "?"
        return (f"campaign: {self.done}/{self.total} runs, {self.failed} failed, ETA {eta_text}, "
                f"{format_rate(rate)} sim-s/wall-s")

    def update(self, rows: list) -> None:
        self.done += len(rows)
        self.failed += sum(1 for r in rows if r.get("status") != "ok")
        self.sim_s += sum(sim_seconds(r) for r in rows)
        for r in rows:
            kind, _ = self.pending.pop(r.get("run_id"), (r.get("loop") or "batch", 0.0))
            wall = r.get("wall_s")
            self.kind_wall[kind] = self.kind_wall.get(kind, 0.0) + (float(wall) if isinstance(wall, (int, float))
                                                                    and math.isfinite(wall) else 0.0)
            self.kind_sim[kind] = self.kind_sim.get(kind, 0.0) + sim_seconds(r)
        if not self.enabled:
            return
        now = self.clock()
        if self.tty:
            self.stream.write("\r" + self.line())
        elif now - self._last >= self.every_s or self.done == self.total:
            self.stream.write(self.line() + "\n")
            self._last = now
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def check_builds(runs: list) -> None:
    """The firmware files still have the hash the spec expanded with (a rebuild mid-way is an error)."""
    from ..errors import ConfigError

    for path, sha in {(r.firmware, r.firmware_sha256) for r in runs if r.firmware}:
        if sha256_file(Path(path)) != sha:
            raise ConfigError(f"firmware {path} changed since the campaign was expanded", "start the campaign again")


def check_revisions(kept) -> None:
    """Kept rows (a resume) come from this checkout's revision: a run's id does not cover the code, so rows of
    another revision would be mixed in silently. ConfigError naming both, unless the caller allows it."""
    from ..errors import ConfigError
    from .runner import _git_revision

    now = _git_revision()
    other = sorted({str(r.get("git_revision")) for r in kept} - {now})
    if other:
        raise ConfigError(f"the results to resume come from revision {', '.join(other)}; this checkout is {now}",
                          "resume from that revision, start again with --overwrite, or add --mixed-revisions")


def run_campaign(spec: CampaignSpec, out: Path, kept: list, jobs: int = 1, dask: Optional[str] = None,
                 retry_errors: bool = False, progress: bool = True, checkpoint_s: float = 5.0,
                 mixed_revisions: bool = False,
                 record_dir: Optional[str] = None, batch: Optional[int] = None,
                 stream=None, dask_timeout_s: float = 10.0, executor=None,
                 coordinator: Optional[str] = None) -> CampaignOutcome:
    """Run every run of spec not already in kept (rows of an earlier, interrupted run), writing out as it goes.
    executor: one already started (a LocalExecutor kept across campaigns); the caller closes it. Otherwise one
    is made from jobs and dask (its start-up counts in the wall time) and closed at the end."""
    runs: list[RunSpec] = spec.expand()
    by_id = {r["run_id"]: r for r in kept}
    if retry_errors:
        by_id = {k: r for k, r in by_id.items() if r.get("status") == "ok"}
    if not mixed_revisions:
        check_revisions(by_id.values())
    todo = [r for r in runs if r.run_id not in by_id]
    index_of = {r.run_id: r.index for r in runs}
    for row in by_id.values():           # rows keep their place in this spec's order
        row["index"] = index_of.get(row["run_id"], row.get("index", 0))
    check_builds(todo)
    if executor is not None:
        jobs = getattr(executor, "jobs", jobs)
    tasks = make_tasks(todo, jobs, batch)
    for t in tasks:
        t.record_dir = record_dir
    pending = zip((r.run_id for r in todo), (loop_of(r) for r in todo), expected_sim_s(todo)) if progress else ()
    prog = CampaignProgress(len(todo), stream=stream, enabled=progress, pending=pending)
    t0 = time.monotonic()
    last_write = t0
    owned = executor is None
    if owned:
        executor = (farm_executor(todo, coordinator) or make_executor(jobs, dask, dask_timeout_s)) if tasks else None
    new_rows: list = []
    try:
        for _task, rows in (executor.map(tasks) if executor else ()):
            new_rows.extend(rows)
            for row in rows:
                by_id[row["run_id"]] = row
            prog.update(rows)
            if time.monotonic() - last_write >= checkpoint_s:
                write_results(by_id.values(), out, spec.source)
                last_write = time.monotonic()
    except BaseException:
        prog.close()
        write_results(by_id.values(), out, spec.source)   # an interrupt keeps what finished
        if executor is not None:
            executor.abort()
        raise
    prog.close()
    write_results(by_id.values(), out, spec.source)
    if executor is not None and owned:
        executor.close()
    wall = time.monotonic() - t0
    failed = sum(1 for r in new_rows if r.get("status") != "ok")
    return CampaignOutcome(sorted(by_id.values(), key=lambda r: r["index"]), len(new_rows), failed, wall,
                           sum(sim_seconds(r) for r in new_rows))
