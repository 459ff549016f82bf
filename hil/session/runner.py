"""Session: opens the link stack and the recorder, runs handshake and loop, closes, returns the result.

The link stack, from the firmware out: the transport (simavr, the host build on session
time, a serial port), the one recording tap (raw and decoded bytes, the float64 twin),
then the fault injector, then the rig (``FirmwarePort``).
"""

from __future__ import annotations

import time
from functools import partial
from pathlib import Path
from typing import Callable

from ..errors import HilError, UserError
from ..params import ParamTable
from ..protocol import FrameEncoder
from .config import DEFAULT_ELF, DEFAULT_HOST, SessionConfig
from .handshake import prepare
from .loop import ControlLoop
from .metadata import session_metadata
from .port import FirmwarePort
from .result import SessionResult, build_result
from .twin import Agreement
from ..record.worker import Posted, RecordingWorker


class Session:
    """Runs one session; ``run()`` returns a SessionResult or raises a HilError."""

    def __init__(self, config: SessionConfig, progress: Callable[[float, float, dict], None] | None = None,
                 live=None, mavlink_forward: str | None = None, record_thread: bool = True,
                 pin_core: bool = True):
        self.cfg = config
        self.live_config = live                  # hil.live.server.LiveConfig: serve a live view, or None
        self.mavlink_forward = mavlink_forward   # 'udp:HOST:PORT': mirror the firmware's bytes, or None
        self.live = None
        self.forwarder = None
        self.pin_core = pin_core                 # simavr: the rig's loop and its bridge on one core
        self._unpinned: set[int] | None = None
        self.table = ParamTable.load()
        config.validate(self.table)
        self.progress = progress
        if config.signing_key is not None:
            from ..signing import SignedFrameEncoder, load_key

            encoder = SignedFrameEncoder(load_key(config.signing_key))
        else:
            encoder = FrameEncoder()
        self.events: list[str] = []
        self.recorder = None
        self.agreement = Agreement()
        self.faults = None
        if config.faults:
            from ..faults import FaultPlan

            self.faults = FaultPlan.parse(config.faults, seed=config.seed)
        self.port = FirmwarePort(config, encoder, self._log, self.faults)
        # the recording, the twin and the Foxglove channels on a writer thread; at once with a live view and in
        # real time (a GIL hand-over from the writer can take milliseconds: a deadline's worth at 100 Hz)
        self.worker = RecordingWorker(threaded=live is None and record_thread and not config.is_realtime)
        self.loop = ControlLoop(self.port, config, self.faults, self.agreement, progress=progress, worker=self.worker)

    @property
    def steps(self):
        return self.loop.steps

    @property
    def link(self):
        return self.port.link

    # ----------------------------------------------------------------- plumbing
    def _open(self) -> None:
        from ..link import TapLink, open_link
        from ..link.session_clock import SessionClockLink
        from .tap import WireTap
        from .twin import LiveReference

        cfg = self.cfg
        if cfg.record is not None:         # first: a bad path fails before anything is started
            from ..record import Recorder

            Path(cfg.record).parent.mkdir(parents=True, exist_ok=True)
            self.recorder = Recorder(Path(cfg.record), metadata=session_metadata(cfg), flush_interval_s=1.0,
                                     overwrite=cfg.overwrite,
                                     inputs=(cfg.elf or DEFAULT_ELF, cfg.host_binary or DEFAULT_HOST, cfg.signing_key))
        scene = self._open_watchers()
        self.loop.recorder = self._tee if self.live is not None else self.recorder
        if self.pin_core and cfg.kind == "sim":   # before the bridge starts: it inherits the core
            from .affinity import pin_calling_thread

            self._unpinned = pin_calling_thread()
        link = open_link(cfg.target, elf=cfg.elf or DEFAULT_ELF, host_binary=cfg.host_binary or DEFAULT_HOST,
                         baud=cfg.baud, clock="monotonic" if cfg.is_realtime else "frame",
                         reset_on_open=cfg.reset_on_open, boot_delay_s=cfg.boot_delay_s)
        self.raw_link = link
        if cfg.kind == "host" and not cfg.is_realtime:     # the host build fed in lockstep: on session time
            link = SessionClockLink(link)
        # one tap at the firmware's end of the wire (inside the faults), like pyserial's spy://
        twin = LiveReference({} if cfg.io == "pins" else None) if cfg.float64_twin else None  # pins: on the board's readings
        tap = WireTap(self.loop.recorder, twin, on_step=self.agreement.expect,
                      scene=scene, forward=self.forwarder)
        if self.worker.threaded and cfg.kind == "sim" and self.faults is None:
            # the rig's decoder sees exactly the tap's bytes, one chunk per run: the tap records its messages
            link = TapLink(link, on_tx=partial(self.worker.post, tap.tx),
                           on_counters=partial(self.worker.post, tap.counters))
            self.port.on_decoded = partial(self.worker.post, tap.rx)
        elif self.worker.threaded:
            link = TapLink(link, on_tx=partial(self.worker.post, tap.tx), on_rx=partial(self.worker.post, tap.rx),
                           on_counters=partial(self.worker.post, tap.counters))
        else:
            link = TapLink(link, on_tx=tap.tx, on_rx=tap.rx, on_counters=tap.counters)
        if self.faults is not None:
            link = self.faults.wrap_link(link, log=self._log)
        self.port.link = link

    def _open_watchers(self):
        """The Foxglove channels' encoder (for the recording and the live view) and the MAVLink mirror."""
        sinks = []
        if self.recorder is not None:
            from ..record.foxglove import recorder_sink

            sinks.append(recorder_sink(self.recorder))
        if self.live_config is not None:
            from ..live.server import LiveServer
            from ..live.tee import LiveTee
            from ..record.foxglove import STATIC_TOPICS, foxglove_channels

            self.live = LiveServer(self.live_config, foxglove_channels().values(), latched=STATIC_TOPICS)
            self._tee = LiveTee(self.recorder, self.live)
            sinks.append(self.live.sink)
            self.events.append(f"live view on {self.live.url}")
        if self.mavlink_forward is not None:
            from ..live.forward import ForwardTarget, MavlinkForwarder

            self.forwarder = MavlinkForwarder(ForwardTarget.parse(self.mavlink_forward))
        if not sinks:
            return None
        from ..record.foxglove import FoxgloveScene

        self.loop.scene = FoxgloveScene(sinks)
        return self.loop.scene

    def _writer(self):
        """Where the session writes: the recorder, or with --live the tee to recorder and live view
        (through the writer thread, in order with the loop's own recording)."""
        writer = self._tee if self.live is not None else self.recorder
        if writer is None or not self.worker.threaded:
            return writer
        return Posted(writer, self.worker)

    def _close(self) -> None:
        if self._unpinned is not None:           # the bridge keeps its core; this thread gets its own back
            from .affinity import unpin

            unpin(self._unpinned)
            self._unpinned = None
        try:
            self.worker.close()                  # what the writer thread still holds goes in first
        except Exception as exc:  # reported by drain() when the session itself went well
            self.events.append(f"the recording's writer failed: {exc}")
        try:
            if self.recorder is not None:        # before the watchers and the link: nothing they do keeps it open
                self.recorder.close()
        finally:
            self._close_watchers_and_link()

    def _close_watchers_and_link(self) -> None:
        for watcher in (self.live, self.forwarder):
            if watcher is not None:
                try:
                    watcher.close()
                except Exception as exc:  # a viewer's trouble must not hide the session's result
                    self.events.append(f"closing {type(watcher).__name__} failed: {exc}")
        if self.link is not None:
            try:
                self.link.close()
            except Exception as exc:  # closing must not hide the session's own error
                self.events.append(f"closing the link failed: {exc}")

    def _log(self, level: int, text: str) -> None:
        self.events.append(text)
        writer = self._writer()
        if writer is not None:
            writer.event(level, text, self.port.now_ns())

    def _log_end(self, text: str) -> None:
        """Why the session ends early, as an error event in /events before the file is closed."""
        try:
            self._log(4, text)
        except Exception as exc:  # a full disk must not hide the session's own error
            self.events.append(f"could not record the end: {exc}")

    # -------------------------------------------------------------------- run
    def run(self) -> SessionResult:
        from plant.world import World

        wall0 = time.monotonic()
        cfg = self.cfg
        world = World(cfg.world_config())
        world.reset()
        try:
            self._open()
            if self.live is not None and self.live_config.wait_for_viewer_s > 0:
                waited = time.monotonic()
                came = self.live.wait_for_viewer()
                wall0 += time.monotonic() - waited     # waiting for a viewer is not the session's time
                self._log(2 if came else 3, f"live view: {'a viewer subscribed' if came else 'no viewer'} "
                                            f"on {self.live.url}; starting")
            if cfg.io == "pins":                 # the robot's parts on the firmware's pins from power-on (hil.session.pins)
                from .pins import open_pin_world

                world = open_pin_world(world, self.raw_link, self._writer(), faults=cfg.pin_faults)
            from .estimate import EstimateFigures

            self.port.telemetry.estimate = est = EstimateFigures(world)   # as the messages come: the world
            self.port.telemetry.listener = est.add                        # keeps only its recent poses
            prepare(self.port, self.table, world.initial_pose(), self._writer())
            self.loop.run(world, wall0)
            self.worker.drain()                  # the twin's figures and the recording complete
            telem_div = int({**self.table.defaults(), **cfg.params}.get("TELEM_DIV", 10))
            result = build_result(cfg, world=world, port=self.port, steps=self.steps, agreement=self.agreement,
                                  faults=self.faults, telem_div=telem_div, wall_s=time.monotonic() - wall0,
                                  events=self.events)
            self._log(2 if result.ok else 4, f"verdict: {result.failure or 'pass'}")
        except KeyboardInterrupt:
            self._log_end("session interrupted (Ctrl-C)")
            raise
        except UserError as exc:
            self._log_end(f"session ended early: {exc}")
            raise
        except Exception as exc:
            self._log_end(f"session ended early: {type(exc).__name__}: {exc}")
            raise
        finally:
            self._close()
        return result
