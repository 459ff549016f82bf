"""The recording's work off the control loop: calls posted in order, run on one writer thread.

A session posts every call that records (the tap's decoding and MCAP writes, the float64 twin,
the Foxglove channels, /plant/truth) with ``post(fn, *args)``; ``hand_over()`` at the end of
each control period moves the period's calls onto a bounded queue (``max_batches`` periods: a
writer that falls behind holds the loop back instead of growing without bound), and the thread
runs them in the order posted, so the recording holds exactly the messages, in exactly the
order, that the same calls made in the loop would write. It runs while the loop waits for the
bridge (a blocking pipe read releases the GIL). The Recorder's flush-every-second runs on that
thread as before, so a killed session loses at most the last second and the few periods queued.

An error on the thread (a full disk: RecordingError) stops the work and is raised in the loop by
the next ``hand_over()``, ``drain()`` or ``close()``. ``threaded=False`` runs each call at once
(the session does so with a live view and in real time, where a GIL hand-over from the writer could
cost a deadline).
"""

from __future__ import annotations

import functools
import queue
import threading
from typing import Any, Callable


class RecordingWorker:
    """Runs posted calls in order, on a writer thread (``threaded``) or at once."""

    def __init__(self, threaded: bool = True, max_batches: int = 64):
        self.threaded = threaded
        self.error: BaseException | None = None     # raised once in the loop; the work stays stopped
        self.failed = False
        self._batch: list[tuple[Callable, tuple]] = []
        self._closed = False
        if threaded:
            self._queue: queue.Queue = queue.Queue(maxsize=max_batches)
            self._thread = threading.Thread(target=self._run, name="hil-recording", daemon=True)
            self._thread.start()

    def post(self, fn: Callable, *args: Any) -> None:
        """Call ``fn(*args)`` on the writer, after everything posted before."""
        if self.threaded:
            self._batch.append((fn, args))
        else:
            fn(*args)

    def hand_over(self) -> None:
        """End of a period: queue what was posted (blocks while ``max_batches`` periods wait); raises
        the writer's error, if it had one."""
        if self.error is not None:
            self._raise()
        if self._batch and self.threaded:
            batch, self._batch = self._batch, []
            self._queue.put(batch)

    def drain(self) -> None:
        """Wait until everything posted has run (then the recorder and the twin's figures are complete)."""
        if not self.threaded or self._closed:
            if self.error is not None:
                self._raise()
            return
        self.hand_over()
        self._queue.join()
        if self.error is not None:
            self._raise()

    def close(self) -> None:
        """Run what is left and stop the thread; raises the writer's error, if any."""
        if self._closed:
            return
        try:
            self.drain()
        finally:
            self._closed = True
            if self.threaded:
                self._batch = []
                self._queue.put(None)
                self._thread.join()

    def _raise(self) -> None:
        error, self.error = self.error, None
        raise error

    def _run(self) -> None:
        while True:
            batch = self._queue.get()
            try:
                if batch is None:
                    return
                if not self.failed:
                    for fn, args in batch:
                        fn(*args)
            except BaseException as exc:  # handed to the loop, which reports it
                self.failed = True
                self.error = exc
            finally:
                self._queue.task_done()


class Posted:
    """``obj``'s methods, each call posted to ``worker`` instead of run here (for the recorder: the
    loop and the handshake write through it)."""

    def __init__(self, obj, worker: RecordingWorker):
        self._obj = obj
        self._worker = worker

    def __getattr__(self, name: str):
        method = getattr(self._obj, name)
        post = self._worker.post

        def posted(*args, **kwargs):
            post(functools.partial(method, **kwargs) if kwargs else method, *args)

        return posted


__all__ = ["Posted", "RecordingWorker"]
