"""What a session measured (SessionResult) and how it is put together from the parts' figures."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from ..summary import link_figures, telemetry_freshness, timing_figures
from .estimate import estimate_figures
from .verdict import count_status, judge


@dataclass
class StepRecord:
    """One control step as the rig saw it (kept for the summary and plots)."""

    k: int
    sent_ns: int
    reply_ns: int | None
    step_cycles: int | None
    status: int
    deadline_miss: bool
    answered: bool = False               # answered by its own HIL_ACTUATOR (not a link-loss reply)
    finite: bool = True                  # the reply's four torques were finite numbers (no NaN, no inf)


@dataclass
class SessionResult:
    """What a session measured: tracking, link health, firmware timing, the float64 twin's agreement."""

    config: dict
    identity: dict
    metrics: dict
    link: dict
    timing: dict
    reference: dict                      # the float64 twin's agreement with the firmware
    events: list[str]
    record: Path | None                  # the recording written (None: not recorded)
    wall_s: float
    ok: bool = True
    verdict: dict = field(default_factory=dict)   # Verdict.to_json(): every criterion, measured and limit
    failure: str | None = None                    # the one line naming the failed criterion (None: passed)

    def flat(self) -> dict:
        """All figures as one flat dict (the ``--json`` output)."""
        out: dict = {}
        for part in (self.metrics, self.link, self.timing, self.reference):
            out.update(part)
        out.update(wall_s=self.wall_s, record=str(self.record) if self.record is not None else None,
                   target=self.config["target"],
                   scenario=self.config["scenario"], controller=self.config["controller"],
                   profile=self.config.get("profile", "paper"),
                   firmware_version=self.identity.get("version"), board=self.identity.get("board"),
                   ok=self.ok, events=self.events, verdict=self.verdict,
                   failure=self.failure)
        return out


def identity_figures(identity) -> dict:
    """HIL_FIRMWARE_INFO as the result's identity dict (empty before a handshake)."""
    if identity is None:
        return {}
    return dict(version=identity.version_str, board=identity.board, build_id=f"0x{identity.build_id:08x}",
                cycle_hz=identity.cycle_hz, sram_static=identity.sram_static,
                dialect_hash=f"0x{identity.dialect_hash:08x}")


def nonfinite_torques(steps, agreement) -> tuple[int, str | None]:
    """(how many non-finite torques the firmware or the float64 twin gave, where the first came from)."""
    bad = [s for s in steps if not s.finite]       # the firmware's own are counted by the loop, every reply
    twin = agreement.nonfinite_twin if agreement is not None else 0
    first = f"the firmware's HIL_ACTUATOR at step {bad[0].k}" if bad else None
    if first is None and twin:
        first = agreement.first_nonfinite
    return len(bad) + twin, first


def build_result(cfg, *, world, port, steps, agreement, faults, telem_div: int, wall_s: float,
                 events: list[str]) -> SessionResult:
    """The SessionResult of a finished loop, with its verdict (decided in ``verdict.judge``)."""
    ident = identity_figures(port.identity)
    metrics = dict(world.metrics())
    metrics.update(estimate_figures(port.telemetry, world))
    sim_s = metrics.get("sim_s", world.time_s)
    link = link_figures(port.encoder.counters, port.decoder.counters, port.telemetry,
                        sim_s if not cfg.is_realtime else wall_s, cfg.baud, sim=cfg.kind == "sim")
    timing = timing_figures(steps, port.telemetry, port.identity.cycle_hz if port.identity else 0, cfg.rate_hz)
    timing["rtf"] = sim_s / wall_s if wall_s > 0 else 0.0
    link.update(telemetry_freshness(port.telemetry, world.time_s, len(steps), telem_div, before=port.loop_telemetry_from))
    if faults is not None:
        link.update(faults.figures())
    answered = steps.answered if hasattr(steps, "answered") else sum(s.answered for s in steps)
    status = dict(steps.status) if hasattr(steps, "status") else count_status(s.status for s in steps)
    timing["status_steps"] = status
    criteria = cfg.verdict
    if cfg.profile == "robot" and "motor" in cfg.ideal_switches:
        # --ideal motor: the plant is a torque source, the firmware's duties drive nothing, so their
        # saturation is reported (the count is in the verdict's line) but not judged
        criteria = replace(criteria, max_status_fraction={**criteria.max_status_fraction, "duty_saturated": 1.0})
    verdict = judge(criteria, steps=len(steps), answered=answered,
                    misses=timing["deadline_misses"], rms_m=metrics.get("rms_position_error_m"),
                    max_m=metrics.get("max_position_error_m"), realtime=cfg.is_realtime,
                    board=ident.get("board"), step_cycles_max=timing.get("step_cycles_max"),
                    cycles_per_period=timing.get("cycles_per_period"), status_counts=status,
                    nonfinite=nonfinite_torques(steps, agreement))
    timing["replies"] = answered
    record = str(cfg.record) if cfg.record else None
    return SessionResult(config={**asdict(cfg), "record": record}, identity=ident, metrics=metrics, link=link,
                         timing=timing, reference=agreement.figures(), events=events,
                         record=Path(cfg.record) if cfg.record else None,
                         wall_s=wall_s, ok=verdict.passed, verdict=verdict.to_json(), failure=verdict.reason())
