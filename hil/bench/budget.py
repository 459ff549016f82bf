"""The AVR step budget per plant profile: a recorded simavr session of the robot profile (stage 6's duties,
the guard near the field's walls) read back for its step and loop cycles, and the per-stage cycles of
the stage benchmark (hil.bench.stage_cycles) for both profiles; all exact (emulated cycles).

    fig = robot_session(20.0, elf, baud, path)   # {"step_cycles_max": ..., "step_cycles_p99": ..., ...}
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from hil.bench.errors import BenchError

STEP_BUDGET = 20000        # cycles at 100 Hz (tolerances' [timing.budget."100"], the issue's budget)
HEADROOM_TARGET = 18000    # the robot profile's step with room for the estimator's fusion (issue 14 item 5)
# the stages of firmware/bench/stage_cycles.cpp, in pipeline order: pipeline_step's (frame in -> reply
# out, the step budget's), then pipeline_after_reply's (after the reply, in the loop's budget only)
STAGES = ("estimator_update", "control_heading", "controller_tau_bar", "guard_apply", "allocation", "motor_duties",
          "estimator_walls", "controller_adapt")
AFTER_REPLY = "pipeline_after_reply"  # its whole: estimator_walls, controller_adapt


def percentile(values: list[int], q: float) -> int | None:
    """The q-quantile by rank (nearest rank, as hil check's timing figures): exact cycles, no interpolation."""
    if not values:
        return None
    s = sorted(values)
    return s[min(len(s) - 1, int(q * len(s)))]


def recorded_cycles(path: Path) -> dict:
    """Step and loop cycles (min, median, p99, max) and the stack high-water of a session recording."""
    from hil.record import open_recording

    steps, loops, stack = [], [], []
    for topic, _, _, p in open_recording(path).iter_messages(["/mavlink/rx/HIL_ACTUATOR", "/mavlink/rx/HIL_TELEMETRY"]):
        if topic.endswith("HIL_ACTUATOR") and p.get("step_cycles"):
            steps.append(int(p["step_cycles"]))
        elif topic.endswith("HIL_TELEMETRY") and p.get("loop_cycles"):
            loops.append(int(p["loop_cycles"]))
            stack.append(int(p.get("stack_high_water") or 0))
    if not steps:
        raise BenchError(f"{path} has no HIL_ACTUATOR.step_cycles", "record a --target sim session")
    out = {f"step_cycles_{k}": percentile(steps, q) for k, q in (("min", 0.0), ("median", 0.5), ("p99", 0.99))}
    out.update(step_cycles_max=max(steps), loop_cycles_max=max(loops) if loops else None,
               loop_cycles_p99=percentile(loops, 0.99), stack_high_water_bytes=max(stack) if stack else None,
               steps=len(steps))
    return out


def robot_session(duration_s: float, elf: Path | None, baud: int, record: Path) -> dict:
    """A lockstep field AH2 session of the robot profile, recorded to ``record``, and its cycle figures.

    Its tracking is not judged here (the robot profile's verdict is issue 14's open work): the session
    must run and answer its frames, its cycles are what is measured."""
    from hil.session import Session, SessionConfig, VerdictCriteria

    verdict = replace(VerdictCriteria(), max_rms_position_error_m=1000.0, max_position_error_m=1000.0)
    cfg = SessionConfig(target="sim", scenario="field", controller="ah2", duration_s=duration_s, record=record,
                        elf=elf, baud=baud, rate_hz=100.0, profile="robot", verdict=verdict, overwrite=True)
    result = Session(cfg).run()
    if not result.ok:
        raise BenchError(f"the robot-profile benchmark session failed: {result.failure}",
                         "run 'hil run --target sim --profile robot --scenario field' to see why")
    return recorded_cycles(record)
