"""Where tasks run: in this process (--jobs 1), local worker processes pinned one per core (--jobs N, the
default), or a Dask distributed cluster (--dask tcp://HOST:8786, or --dask local for a LocalCluster).

Every executor yields (task, rows) as tasks complete; a task that dies on its worker comes back as error
rows for its runs, so a lost worker never ends the campaign.
"""
from __future__ import annotations

import itertools
import multiprocessing
import os
import signal
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Iterable, Iterator

from ..errors import ConfigError
from .runner import CampaignTask, _error_row, run_task, run_tracked, start_worker

MAX_TASK_RESTARTS = 3     # a task caught in this many pool restarts (never the one that died) becomes error rows


class WorkerLost(RuntimeError):
    """The campaign worker running a task died (killed, crashed): the task's runs are error rows."""


def keep_resource_tracker(stream=None) -> bool:
    """multiprocessing's resource tracker killed under a campaign: start its successor now, its stderr on
    /dev/null, and say so in one line. Left alone, multiprocessing relaunches it at the next semaphore
    unregistered, and the new one prints a KeyError traceback for each semaphore it never saw. True when a
    dead tracker was replaced."""
    import sys
    import warnings
    from multiprocessing import resource_tracker as rt

    tracker = getattr(rt, "_resource_tracker", None)
    check = getattr(tracker, "_check_alive", None)
    if tracker is None or check is None or getattr(tracker, "_fd", None) is None or check():
        return False
    old_pid = getattr(tracker, "_pid", None)
    saved = os.dup(2)
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 2)
        os.close(null)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tracker.ensure_running()
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    print(f"hil campaign: note: multiprocessing's resource tracker (pid {old_pid}) was killed; a new one runs "
          "(semaphores of this campaign may be left in /dev/shm)", file=stream or sys.stderr)
    return True


def _death(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with status {code}"


def available_cores() -> list[int]:
    """The cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return sorted(os.sched_getaffinity(0))
    return list(range(os.cpu_count() or 1))


def _task_failed(task: CampaignTask, exc: BaseException) -> list:
    return [_error_row(run, exc, 0.0) for run in task.runs]


class InlineExecutor:
    """Runs tasks one after another in this process (no set-up; a traceback is local)."""

    name = "inline"

    def map(self, tasks: Iterable[CampaignTask]) -> Iterator[tuple[CampaignTask, list]]:
        for task in tasks:
            yield task, run_task(task)

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass


def _ready() -> int:
    return os.getpid()


class LocalExecutor:
    """N spawned worker processes, each pinned to its own core (os.sched_setaffinity) with numba on one thread,
    started at once and warmed (imports, kernel load) in parallel; they stay up for every task of the campaign,
    and for several campaigns when the caller passes the executor to run_campaign (it then closes it itself)."""

    name = "local"

    def __init__(self, jobs: int, warm: bool = True):
        ctx = multiprocessing.get_context("spawn")     # no fork of a process that may hold numba threads
        self.ctx, self.warm, self.jobs = ctx, warm, jobs
        self.counter, self.ready = ctx.Value("i", 0), ctx.Value("i", 0)
        self.running = ctx.RawArray("q", [-1] * jobs)      # slot -> sequence number of the task it runs
        self.pids = ctx.RawArray("q", [0] * jobs)          # slot -> pid of the worker
        self._seq = itertools.count()
        self.restarts = 0                                  # pools started again after a worker died
        self.t0 = time.monotonic()
        self.pool = self._new_pool()
        self.startup_s: float | None = None
        # each submit to a pool without an idle worker starts one: all start (and warm) now, in parallel
        self._hello = [self.pool.submit(_ready) for _ in range(jobs)]

    def wait_ready(self, timeout_s: float = 300.0) -> float:
        """Block until every worker is started and warm; the seconds since the executor was made."""
        while self.ready.value < self.jobs:
            for fut in self._hello:
                if fut.done() and fut.exception() is not None:     # a worker died starting (BrokenProcessPool)
                    raise fut.exception()
            if time.monotonic() - self.t0 > timeout_s:
                raise TimeoutError(f"{self.jobs - self.ready.value} campaign worker(s) not ready after {timeout_s:g} s")
            time.sleep(0.01)
        if self.startup_s is None:
            self.startup_s = time.monotonic() - self.t0
        return self.startup_s

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=self.jobs, mp_context=self.ctx, initializer=start_worker,
                                   initargs=(self.counter, self.ready, available_cores(), self.warm,
                                             self.running, self.pids))

    def map(self, tasks: Iterable[CampaignTask]) -> Iterator[tuple[CampaignTask, list]]:
        """Tasks as they complete. A worker that dies takes only its own task (error rows naming how it
        died); the pool is started again and the other tasks it held run again there."""
        pending: dict = {}
        queue = [(t, 0) for t in tasks]
        queue.reverse()
        procs: dict = {}             # pid -> Process of the current pool (kept: a broken pool forgets them)
        while queue or pending:
            broken = False
            while queue and len(pending) < 2 * self.jobs:      # a short queue: an interrupt loses little
                task, tries = queue[-1]
                seq = next(self._seq)
                try:
                    fut = self.pool.submit(run_tracked, task, seq)
                except BrokenProcessPool:                       # it broke since the last wait
                    broken = True
                    break
                queue.pop()
                pending[fut] = (task, seq, tries)
                procs.update(getattr(self.pool, "_processes", None) or {})
            done: set = set(pending)
            if broken:
                wait(pending)
            else:
                done = set()
                while not done:         # wakes each second: a killed resource tracker is replaced at once
                    done = wait(pending, timeout=1.0, return_when=FIRST_COMPLETED)[0]
                    keep_resource_tracker()
            caught = []
            for fut in done:
                task, seq, tries = pending.pop(fut)
                try:
                    rows = fut.result()
                except BrokenProcessPool:
                    caught.append((task, seq, tries))
                    continue
                except Exception as exc:      # noqa: BLE001 - a task that could not come back: error rows
                    rows = _task_failed(task, exc)
                yield task, rows
            if not caught and not broken:
                continue
            caught += list(pending.values())     # a broken pool fails every task it held
            pending.clear()
            lost = self._lost(procs)
            for task, seq, tries in caught:
                if seq in lost or tries + 1 >= MAX_TASK_RESTARTS:
                    why = lost.get(seq, f"its worker pool broke {tries + 1} times")
                    yield task, _task_failed(task, WorkerLost(f"campaign worker {why}"))
                else:
                    queue.append((task, tries + 1))     # never started, or stopped with the pool: run again
            self._restart()
            procs = {}

    def _lost(self, procs: dict) -> dict:
        """{sequence number: how its worker died} for the tasks held by workers that died on their own (the
        pool stops the others with SIGTERM); every slot marked idle afterwards."""
        lost, abrupt = {}, False
        slot_of = {pid: i for i, pid in enumerate(self.pids) if pid}
        for pid, proc in procs.items():
            proc.join(timeout=5.0)
            code = proc.exitcode
            if code in (None, 0, -signal.SIGTERM):
                continue
            abrupt = True
            seq = self.running[slot_of[pid]] if pid in slot_of else -1
            if seq >= 0:
                lost[seq] = f"pid {pid} {_death(code)} while running it"
        if not abrupt:      # the one that died cannot be told apart: the tasks that were running are lost
            for i, seq in enumerate(self.running):
                if seq >= 0:
                    lost[seq] = f"pid {self.pids[i]} stopped (a worker died) while running it"
        for i in range(len(self.running)):
            self.running[i] = -1
        return lost

    def _restart(self) -> None:
        keep_resource_tracker()
        self.pool.shutdown(wait=True, cancel_futures=True)
        self.restarts += 1
        self.pool = self._new_pool()

    def close(self) -> None:
        keep_resource_tracker()
        self.pool.shutdown(wait=True, cancel_futures=True)

    def abort(self) -> None:
        """Interrupted: stop the workers now instead of letting them finish their tasks (the pool has no
        public way to do that; its processes are in _processes)."""
        keep_resource_tracker()
        for proc in list(getattr(self.pool, "_processes", {}).values()):
            proc.terminate()
        self.pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor:
    """Tasks submitted to a Dask distributed scheduler (an existing one by address, or a LocalCluster)."""

    name = "dask"

    def __init__(self, address: str, jobs: int, connect_timeout_s: float = 10.0):
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:
            raise ConfigError(f"--dask needs the distributed package ({exc})", "pip install 'dask[distributed]'") from None
        self.cluster = None
        self.futures: dict = {}
        try:
            if address == "local":
                self.cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                            dashboard_address=":0")
                self.client = Client(self.cluster)
            else:
                self.client = Client(address, timeout=connect_timeout_s)
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"cannot reach the Dask scheduler at {address}: {exc}",
                              "start one with 'dask scheduler' and 'dask worker ADDRESS', or use --dask local") from None
        self.pinned = pin_dask_workers(self.client)

    def map(self, tasks: Iterable[CampaignTask]) -> Iterator[tuple[CampaignTask, list]]:
        from distributed import as_completed

        futures = self.futures
        for task in tasks:
            fut = self.client.submit(run_task, task, key=f"hil-campaign-{task.key}", pure=False)
            futures[fut] = task
        for fut in as_completed(list(futures)):
            task = futures[fut]
            try:
                rows = fut.result()
            except Exception as exc:          # noqa: BLE001 - KilledWorker and the like: error rows
                rows = _task_failed(task, exc)
            yield task, rows

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def abort(self) -> None:
        """Interrupted: cancel what the cluster still has of this campaign, then disconnect."""
        if self.futures:
            self.client.cancel(list(self.futures))
        self.close()


def _where() -> tuple:
    """(host name, cores this process may use) of a Dask worker."""
    import socket

    return socket.gethostname(), available_cores()


def _pin_to(core: int) -> int:
    """Pin the calling Dask worker process to one core, numba to one thread, and load the batched kernel (as
    the local workers do at start: the first task does not pay for it)."""
    os.sched_setaffinity(0, {core})
    os.environ["NUMBA_NUM_THREADS"] = "1"
    try:
        import numba

        numba.set_num_threads(1)
    except (ImportError, ValueError):
        pass
    from plant.batch import warm_kernel

    warm_kernel()
    return core


def pin_dask_workers(client) -> dict:
    """Each single-threaded worker pinned to its own core of its host (round robin per host, in address
    order), like the local workers; workers with several threads are left as they are. {address: core}."""
    if not hasattr(os, "sched_setaffinity"):
        return {}
    info = client.scheduler_info().get("workers", {})
    single = sorted(a for a, w in info.items() if w.get("nthreads") == 1)
    if not single:
        return {}
    where = client.run(_where, workers=single)
    per_host: dict = {}
    pinned = {}
    for addr in single:
        host, cores = where[addr]
        slot = per_host.get(host, 0)
        per_host[host] = slot + 1
        if cores:
            pinned[addr] = cores[slot % len(cores)]
    for addr, core in pinned.items():
        client.run(_pin_to, core, workers=[addr])
    return pinned


def make_executor(jobs: int, dask: str | None, dask_timeout_s: float = 10.0):
    """The executor the options ask for."""
    if dask:
        return DaskExecutor(dask, jobs, dask_timeout_s)
    if jobs <= 1:
        return InlineExecutor()
    return LocalExecutor(jobs)
