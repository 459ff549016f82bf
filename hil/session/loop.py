"""The control loop: each period the plant's sensor frame goes out, the firmware's torques come back.

Lockstep links (simavr's emulated time, the host build's session time) are run to each
control instant (with --realtime, no sooner than the wall clock reaches it); real time is paced by
the wall clock. A clean lockstep link waits for
every reply; real time and any faulted link keep the fixed schedule (a reply counts until
the next control instant). ``--timeout`` bounds the longest run of unanswered frames.
"""

from __future__ import annotations

import math
import time

from ..errors import LinkTimeout, SessionFailed
from ..timeout import Timeout
from .config import STATUS_LINK_LOSS
from .metadata import jsonable
from .result import StepRecord
from .steplog import StepLog
from ..record.channels import PLANT_TRUTH
from ..record.worker import RecordingWorker
from ..record.writer import Recorder, plain_json


class ControlLoop:
    """Advances ``world`` and the firmware behind ``port`` together; ``steps`` is what each step saw."""

    def __init__(self, port, cfg, faults=None, agreement=None, recorder=None, progress=None, scene=None,
                 worker=None):
        self.port = port
        self.worker = worker if worker is not None else RecordingWorker(threaded=False)
        self.scene = scene              # hil.record.foxglove.FoxgloveScene, or None
        self.cfg = cfg
        self.faults = faults
        self.agreement = agreement
        self.recorder = recorder
        self.progress = progress
        self.steps = StepLog()              # every step's figures, the last steps' records (bounded)
        self.t0_ns = 0

    def run(self, world, wall0: float) -> None:
        port, cfg = self.port, self.cfg
        log = port.log
        dt_ns = int(round(1e9 / cfg.rate_hz))
        realtime = cfg.is_realtime
        now = port.now_ns()
        self.t0_ns = (now // 1_000_000 + 1) * 1_000_000   # control starts on the next whole ms
        port.loop_telemetry_from = len(port.telemetry)    # what came before (the answer to HIL_RESET) is not a step's
        post, hand_over = self.worker.post, self.worker.hand_over
        if self.recorder is not None:
            post(self.recorder.event, 2, f"control starts: {cfg.scenario} {cfg.controller} at {cfg.rate_hz:g} Hz, "
                                   f"t0_ns={self.t0_ns}", self.t0_ns)
        if self.scene is not None:
            from ..record.foxglove import SceneGeometry

            post(self.scene.start, SceneGeometry.from_world(world), self.t0_ns)
        torque = [0.0, 0.0, 0.0, 0.0]
        duty = [0, 0, 0, 0]
        slip_ns = 0
        k = 0
        last_progress = 0.0
        replies = Timeout(cfg.timeout_s, clock=port.now_ns)     # --timeout: longest run of unanswered frames
        answer_ns = now
        scheduled = port.scheduled
        paced_from = time.monotonic()     # --realtime on a lockstep link: emulated time kept to the wall clock
        while not world.done:
            t_k = self.t0_ns + k * dt_ns + slip_ns
            if scheduled:
                if realtime:
                    _pace(paced_from + (t_k - self.t0_ns) / 1e9)
                if port.now_ns() < t_k:
                    port.ingest(port.link.advance_to(t_k))
            elif realtime:
                self._sleep_until(t_k)
            else:
                t_k = port.now_ns()
            port.drain_unsolicited()
            ranges = world.ranges_due()
            if ranges is not None and self.faults is not None:
                ranges = self.faults.ranges(ranges, world.time_s, log=log)
            if ranges is not None:
                port.send(port.encoder.ranges(ranges["time_us"], ranges["range_mm"]))
            frame = world.sensor_frame()
            if self.faults is not None:
                frame = self.faults.sensor_frame(frame, world.time_s, log=log)
            seq = port.encoder.next_seq
            port.send(port.encoder.sensor_frame(frame))
            hand_over()                       # the recording of the period so far runs while the firmware does
            if realtime:
                t_k = port.now_ns()           # when it really left: jitter and latency are measured from here
            reply_ns, reply = self._await_actuator(seq, t_k, dt_ns, realtime)
            miss = reply_ns is None or reply_ns > t_k + dt_ns
            answered = reply is not None and not reply.status & STATUS_LINK_LOSS
            finite = True
            if reply is not None:
                finite = all(math.isfinite(v) for v in reply.torque)
                if finite:
                    torque = list(reply.torque)
                else:                         # a NaN must not reach the plant (its clamp would turn it into a limit)
                    log(3, f"step {k}: HIL_ACTUATOR torque {list(reply.torque)} is not finite; holding the last torques")
                duty = [int(n) for n in reply.duty]
                status = reply.status
                cycles = reply.step_cycles
            else:
                status, cycles = 0, None
                log(3, f"step {k}: no HIL_ACTUATOR before the deadline; holding the last torques")
            self.steps.append(StepRecord(k, t_k, reply_ns, cycles, status, miss, answered, finite))
            if answered:
                if self.agreement is not None:
                    post(self.agreement.add, reply)     # after the twin's step for this frame (the tap's)
                replies.restart()
                answer_ns = reply_ns
            elif replies.expired():
                self._no_replies(quiet=port.heard_ns <= answer_ns + dt_ns)
            if scheduled and reply_ns is not None and reply_ns > t_k + dt_ns:
                slip_ns += reply_ns - (t_k + dt_ns)      # the schedule waits for late replies
            world.actuate(torque, duty)      # the paper profile applies the torques, the robot the duties
            event = world.board_event()      # the plant's board events: the robot's logic battery browning out
            if event is not None:
                log(4, f"board event: {event}")
                raise SessionFailed(f"board event: {event}",
                                    "charge the logic battery (plant/robot.toml [logic_battery] soc_start)")
            if self.recorder is not None or self.scene is not None:
                truth = world.truth()
                desired = world.desired(truth["t"])[0] if self.scene is not None else None
                post(self._record_truth, truth, max(0, t_k + dt_ns), desired)
            k += 1
            if self.progress is not None:
                wall = time.monotonic()
                if wall - last_progress > 0.2 or world.done:
                    last_progress = wall
                    self.progress(world.time_s, world.n_steps * world.dt, {"rtf": world.time_s / max(1e-9, wall - wall0)})

    def _record_truth(self, truth: dict, log_ns: int, desired) -> None:
        """/plant/truth and the Foxglove pose channels (on the recording's writer)."""
        rec = self.recorder
        if rec is not None:
            data = plain_json(truth) if isinstance(rec, Recorder) else None
            if data is not None:               # the same bytes as jsonable()'s copy would give, without the walk
                rec.write(PLANT_TRUTH, data, log_ns)
            else:
                rec.json(PLANT_TRUTH.topic, jsonable(truth), log_ns)
        if self.scene is not None:
            self.scene.truth(truth["pose"], log_ns, desired=desired)

    def _await_actuator(self, seq: int, t_k: int, dt_ns: int, realtime: bool):
        """Wait for the HIL_ACTUATOR answering frame ``seq``: (arrival ns, msg) or (None, None)."""
        if realtime or self.faults is not None:
            return self._await_on_schedule(seq, t_k + dt_ns, take_loss=self.faults is not None)
        port, cfg = self.port, self.cfg
        limit = Timeout(cfg.timeout_s, clock=port.now_ns)
        horizon = t_k + dt_ns
        clock = " of emulated time" if port.link.lockstep else " of session time" if port.scheduled else ""
        while True:
            hit = port.take_actuator(seq)
            if hit is not None:
                return hit
            if limit.expired():
                raise LinkTimeout(f"no HIL_ACTUATOR for sensor frame seq {seq} within {cfg.timeout_s:g} s{clock}",
                                  port.silence_hint())
            if port.link.lockstep:
                now = port.now_ns()
                port.pump(horizon if now < horizon else now + dt_ns // 8)
            else:
                port.pump(limit.target_ns)

    def _await_on_schedule(self, seq: int, horizon: int, take_loss: bool):
        """The plant keeps its fixed schedule (real time, and any faulted link, as a board in real time does).

        The reply to ``seq`` counts if it arrives before the next control instant ``horizon``;
        with faults a LINK_LOSS HIL_ACTUATOR meanwhile is the reply (the motors are at zero);
        otherwise the reply is lost, (None, None), and the plant holds the last torques. A run
        of unanswered frames longer than ``--timeout`` ends the session (see ``run``).
        """
        port = self.port
        while True:
            hit = port.take_actuator(seq) or (port.take_link_loss() if take_loss else None)
            if hit is not None:
                return hit
            if port.now_ns() >= horizon:
                return None, None
            port.pump(horizon)

    def _no_replies(self, quiet: bool) -> None:
        """No sensor frame answered for ``--timeout``: end the session (LinkTimeout); ``quiet``: nothing at all came."""
        port, cfg = self.port, self.cfg
        clock = "emulated time" if port.link.lockstep else "wall time" if cfg.is_realtime else "session time"
        if quiet:
            raise LinkTimeout(f"nothing from the firmware for {cfg.timeout_s:g} s of {clock} "
                              f"on {cfg.target}", port.silence_hint())
        raise LinkTimeout(f"no HIL_ACTUATOR answered a sensor frame for {cfg.timeout_s:g} s of {clock} "
                          f"on {cfg.target} (the firmware still sends other messages)",
                          "see the link counters and /events of the recording; a faulted link may need a "
                          "longer --timeout")

    def _sleep_until(self, t_ns: int) -> None:
        """Real time: wait for the control instant, taking in what arrives meanwhile."""
        port = self.port
        while True:
            left = (t_ns - port.now_ns()) / 1e9
            if left <= 0:
                return
            port.ingest(port.link.poll(min(left, 0.002)))


def _pace(wall_s: float) -> None:
    """Sleep until the monotonic clock reads ``wall_s`` (a lockstep link run in real time)."""
    left = wall_s - time.monotonic()
    if left > 0:
        time.sleep(left)
