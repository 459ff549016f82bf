"""Campaign runs on a labgrid farm: a target of 'labgrid:*' (every free place) or of places ('labgrid:a',
'labgrid:b', ...) is one pool; its runs are spread over the pool's places, one session per place at a time.

Each place is held by a thread of the driver for the whole campaign (acquired, or used when this user holds
it; released at the end, on an interrupt too) and its sessions run in a worker process of its own (real-time
sessions of two places do not share a GIL). A place that fails (its board or port gone, no answer, its
exporter vanished) turns the run it had into a failed row and leaves the pool; the others go on; when no
place is left the runs still waiting become failed rows saying so. A row's target is the pool (its run id
stays the same whichever place ran it: --resume works), its ``place`` column the place that ran it.
"""
from __future__ import annotations

import multiprocessing
import queue
import sys
import threading
from concurrent.futures import ProcessPoolExecutor
from typing import Iterable, Iterator, Optional

from ..errors import ConfigError
from ..farm.pool import POOL_PREFIX, is_pool
from .runner import CampaignTask, _error_row, _run_session

# a failed row whose error starts with one of these means the place, not the run, failed
RELEASE_WAIT_S = 30.0
PLACE_FAILURES = ("PortLost", "PortError", "LinkTimeout", "HandshakeError", "PlaceLost", "FarmError",
                  "BrokenProcessPool")


def run_on_place(task: CampaignTask, url: str, place: str) -> list:
    """On a place's worker: the task's runs as sessions on the place's serial port, one row each."""
    rows = []
    for run in task.runs:
        row = _run_session(run, task.blobs, task.record_dir, target=url)
        row["place"] = place
        rows.append(row)
    return rows


def place_failed(rows: list) -> Optional[str]:
    """The error of the first row that says the place failed, or None."""
    for row in rows:
        if row.get("status") != "ok" and str(row.get("error", "")).startswith(PLACE_FAILURES):
            return str(row["error"])
    return None


class FarmExecutor:
    """Tasks over a labgrid pool's places (see the module's docstring)."""

    name = "labgrid"

    def __init__(self, pool: str, coordinator: Optional[str] = None, stream=None):
        from ..farm.client import FarmClient

        self.pool, self.stream = pool, stream or sys.stderr
        self.client = FarmClient(coordinator)       # one for every place's thread (one gRPC event loop)
        try:
            self.coordinator = self.client.address
            self.places = self._resolve(self.client, pool[len(POOL_PREFIX):])
        except BaseException:
            self.client.close()
            raise
        self.jobs = len(self.places)
        self._stop = threading.Event()
        self._workers: dict = {}
        self._threads: list = []

    def _resolve(self, client, names: str) -> list:
        places = client.places()
        if names != "*":
            wanted = [n for n in names.split(",") if n]
            for n in wanted:
                client.place(n)                  # an unknown place: FarmError, exit 2, before anything ran
            return wanted
        free = [n for n, p in sorted(places.items())
                if any("NetworkSerialPort" in str(m) for m in p.matches) and p.acquired in (None, "", client.who)]
        if not free:
            raise ConfigError(f"no free place on the labgrid coordinator at {client.address}",
                              "wait for one, or start a farm (hil farm up --virtual N)")
        return free

    def _say(self, text: str) -> None:
        self.stream.write(f"campaign: {text}\n")
        self.stream.flush()

    def _serve(self, place: str, todo: "queue.Queue", done: "queue.Queue") -> None:
        """One place's thread: hold it, run tasks from todo until it is empty, stopped, or the place fails."""
        from ..farm.hold import hold_place

        try:
            with hold_place(place, client=self.client) as hold:
                ctx = multiprocessing.get_context("spawn")
                worker = self._workers[place] = ProcessPoolExecutor(max_workers=1, mp_context=ctx)
                hold.watch(lambda why: _kill(worker))
                try:
                    while not self._stop.is_set():
                        try:
                            task = todo.get_nowait()
                        except queue.Empty:
                            return
                        try:
                            rows = worker.submit(run_on_place, task, hold.url, place).result()
                        except Exception as exc:  # noqa: BLE001 - the worker killed or dead: the place failed
                            why = hold.lost or f"{type(exc).__name__}: {exc}"
                            rows = [dict(_error_row(r, _Lost(why), 0.0), place=place) for r in task.runs]
                        done.put((task, rows))
                        if self._stop.is_set():
                            return
                        failed = place_failed(rows) or (hold.lost and f"PlaceLost: {hold.lost}")
                        if failed and not self._stop.is_set():      # an interrupt's killed worker is no failure
                            self._say(f"place {place} failed ({failed}); the other places go on")
                            return
                finally:
                    worker.shutdown(wait=True, cancel_futures=True)
        except Exception as exc:  # noqa: BLE001 - could not hold the place: it leaves the pool
            self._say(f"place {place} is not used: {exc}")
        finally:
            done.put(None)

    def map(self, tasks: Iterable[CampaignTask]) -> Iterator[tuple[CampaignTask, list]]:
        todo: queue.Queue = queue.Queue()
        tasks = list(tasks)
        for t in tasks:
            todo.put(t)
        done: queue.Queue = queue.Queue()
        threads = self._threads = [threading.Thread(target=self._serve, args=(p, todo, done), name=f"place-{p}",
                                                    daemon=True) for p in self.places]
        for t in threads:
            t.start()
        running = len(threads)
        while running:
            item = done.get()
            if item is None:
                running -= 1
                continue
            yield item
        while True:                               # no place left: what still waits is a failed row each
            try:
                task = todo.get_nowait()
            except queue.Empty:
                break
            why = _Lost(f"no place of {self.pool} left to run it (every place failed or was busy)")
            yield task, [_error_row(r, why, 0.0) for r in task.runs]

    def close(self) -> None:
        self.client.close()

    def abort(self) -> None:
        """Interrupted: stop the workers now; each place's thread then releases its place."""
        self._stop.set()
        for worker in list(self._workers.values()):
            _kill(worker)
        for t in self._threads:                # each releases its place on the way out
            t.join(RELEASE_WAIT_S)
        self.client.close()


class _Lost(RuntimeError):
    """A place gone from under its run (its row's error starts with PlaceLost)."""


_Lost.__name__ = "PlaceLost"


def _kill(worker: ProcessPoolExecutor) -> None:
    for proc in list(getattr(worker, "_processes", {}).values()):
        proc.terminate()


def farm_executor(runs: list, coordinator: Optional[str] = None):
    """A FarmExecutor when the runs target a labgrid pool, else None; ConfigError when they mix it with
    other targets (a farm campaign runs its places only)."""
    pools = {r.target for r in runs if is_pool(r.target)}
    if not pools:
        return None
    if len(pools) > 1 or any(not is_pool(r.target) for r in runs):
        raise ConfigError("a campaign on a labgrid farm runs only on its places",
                          "run the farm's target (labgrid:* or its places) and the others as separate campaigns")
    return FarmExecutor(pools.pop(), coordinator)
