"""The recording's writer thread: calls run in the order posted, errors reach the loop, the queue is bounded,
and a session recorded through it writes the same messages, in the same order, as one recorded in the loop."""

from __future__ import annotations

import threading
import time

import pytest

from hil.record import Recorder, open_recording
from hil.record.errors import RecordingError
from hil.record.worker import Posted, RecordingWorker
from helpers.waits import wait_s


def test_calls_run_in_posted_order_on_another_thread():
    seen, threads = [], set()
    worker = RecordingWorker(max_batches=2)
    for period in range(50):
        for i in range(3):
            worker.post(lambda p, i: (seen.append((p, i)), threads.add(threading.get_ident())), period, i)
        worker.hand_over()
    worker.drain()
    assert seen == [(p, i) for p in range(50) for i in range(3)]
    assert threads and threading.get_ident() not in threads
    worker.close()


def test_not_threaded_runs_at_once():
    seen = []
    worker = RecordingWorker(threaded=False)
    worker.post(seen.append, 1)
    assert seen == [1]
    worker.close()


def test_an_error_on_the_writer_is_raised_in_the_loop_and_stops_the_work():
    seen = []

    def fail():
        raise RecordingError("disk full", "free space")

    worker = RecordingWorker()
    worker.post(fail)
    worker.post(seen.append, "after the error")
    with pytest.raises(RecordingError, match="disk full"):
        worker.drain()
    worker.post(seen.append, "later")
    worker.close()
    assert seen == []                     # nothing runs after the failed call


def test_the_queue_holds_the_loop_back_when_the_writer_is_behind():
    gate = threading.Event()
    worker = RecordingWorker(max_batches=1)
    worker.post(gate.wait)
    worker.hand_over()                    # taken by the thread, which now waits on the gate
    worker.post(lambda: None)
    worker.hand_over()                    # the one queue slot
    returned = threading.Event()
    blocked = threading.Thread(target=lambda: (worker.post(lambda: None), worker.hand_over(), returned.set()))
    blocked.start()
    # not "still running after 0.3 s" (true of a thread that is merely slow to start): wait until it is
    # one of the queue's waiters for room, a count the queue keeps, then check it did not get through
    waiters = worker._queue.not_full._waiters        # threading.Condition: the threads blocked in put()
    until = time.monotonic() + wait_s(30)
    while not waiters and blocked.is_alive() and time.monotonic() < until:
        time.sleep(0.001)
    assert len(waiters) == 1 and not returned.is_set()   # the third period waits for room
    blocked.join(0.3)
    assert blocked.is_alive()             # the third period waits for room
    gate.set()
    blocked.join(wait_s(5))
    assert not blocked.is_alive() and returned.is_set() and not waiters
    worker.close()


def test_posted_recorder_writes_on_the_thread(tmp_path):
    rec = Recorder(tmp_path / "w.mcap")
    worker = RecordingWorker()
    posted = Posted(rec, worker)
    for k in range(100):
        posted.event(2, f"event {k}", k * 1000, name="test")
        worker.hand_over()
    worker.close()
    rec.close()
    texts = [m["message"] for _, _, _, m in open_recording(tmp_path / "w.mcap").iter_messages(["/events"])]
    assert texts == [f"event {k}" for k in range(100)]


def _messages(path):
    """Every message of a recording in file order: topic, log time and payload (raw: without the host clock)."""
    out = []
    for topic, log_ns, _, payload in open_recording(path).iter_messages():
        if topic in ("/link/tx", "/link/rx"):       # raw records (/link/bridge is JSON: compared whole)
            payload = (payload.link_ns, payload.data, tuple(payload.cycles or ()))
        out.append((topic, log_ns, payload))
    return out


def test_session_through_the_writer_thread_records_what_the_loop_did(tmp_path, avr_elf):
    from hil.session import Session, SessionConfig

    paths = {}
    for threaded in (False, True):
        paths[threaded] = tmp_path / f"t{int(threaded)}.mcap"
        result = Session(SessionConfig(profile="paper", target="sim", scenario="rect", controller="ah2", duration_s=1.0,
                                       record=paths[threaded], elf=avr_elf), record_thread=threaded).run()
        assert result.ok
    assert _messages(paths[True]) == _messages(paths[False])
    assert len(_messages(paths[True])) > 1000
