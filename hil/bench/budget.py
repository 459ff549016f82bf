"""The AVR step budget per plant profile: a recorded simavr session of the robot profile (stage 6's duties,
the guard near the field's walls) read back for its step and loop cycles, and the per-stage cycles of
the stage benchmark (hil.bench.stage_cycles) for both profiles; all exact (emulated cycles).

    fig = robot_session(20.0, elf, baud, path)   # {"step_cycles_max": ..., "step_cycles_p99": ..., ...}
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from hil.bench.errors import BenchError
from hil.bench.figures import HIGHER, LOWER
from hil.bench.profile import ReplayProfile



def tolerance_budgets() -> tuple[int, int, dict]:
    """(step, loop) cycles at 100 Hz ([timing.budget."100"], the issue's budget) and the [resources] table (flash
    and SRAM) of hil/tolerances.toml, the one place the budgets live (hil check holds recordings to the same)."""
    from hil.check.tolerances import Tolerances

    tol = Tolerances.load()
    step, loop = tol.budget(100.0)
    return int(step), int(loop), dict(tol.data["resources"])


STEP_BUDGET, LOOP_BUDGET, RESOURCES = tolerance_budgets()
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


def stage_figures(notes: list[str]) -> dict:
    """The stage benchmark's figures, or none (with a note) when its ELF is not built."""
    from hil.bench import stage_cycles

    try:
        return stage_cycles.measure()
    except BenchError as exc:
        notes.append(f"stage cycles not measured: {exc}")
        return {}


def figures(fig, prof: ReplayProfile, robot: dict, stages: dict, robot_s: float) -> None:
    """Step max / p99 and loop max per profile against the 100 Hz budget, the robot profile's headroom,
    and every stage's cycles per profile (stage 6, the motor, included)."""
    sec = "budget"
    paper_how = (f"HIL_ACTUATOR.step_cycles / HIL_TELEMETRY.loop_cycles of the paper-profile rect AH2 session "
                 f"replayed ({prof.periods} periods, no battery reading: stage 6 commands no duty)")
    robot_how = (f"a recorded robot-profile field AH2 session of {robot_s:g} s ({robot['steps']} steps; duties on "
                 "every step, the guard acting from about 12.5 s), its HIL_ACTUATOR / HIL_TELEMETRY cycles")
    for prof_name, values, how in (("paper", dict(step_cycles_max=max(prof.step_cycles, default=None),
                                                   step_cycles_p99=percentile(prof.step_cycles, 0.99),
                                                   loop_cycles_max=max(prof.loop_cycles, default=None)), paper_how),
                                   ("robot", robot, robot_how)):
        fig(f"step_cycles_max_{prof_name}", f"{prof_name} profile: step cycles, max", values["step_cycles_max"],
            "cycles", how, STEP_BUDGET, LOWER, sec)
        fig(f"step_cycles_p99_{prof_name}", f"{prof_name} profile: step cycles, p99", values["step_cycles_p99"],
            "cycles", how, None, LOWER, sec)
        fig(f"loop_cycles_max_{prof_name}", f"{prof_name} profile: loop cycles, max", values["loop_cycles_max"],
            "cycles", how, LOOP_BUDGET, LOWER, sec)
    fig("step_cycles_median_robot", "robot profile: step cycles, median", robot["step_cycles_median"], "cycles",
        robot_how, None, LOWER, sec)
    fig("step_headroom_robot", "robot profile: budget minus largest step", STEP_BUDGET - robot["step_cycles_max"],
        "cycles", f"{STEP_BUDGET} - step_cycles_max_robot (the estimator's fusion included: what is left "
        "for later stages)", None, HIGHER, sec)
    fig("stack_high_water_robot_bytes", "robot profile: stack high-water mark", robot["stack_high_water_bytes"], "B",
        "largest HIL_TELEMETRY.stack_high_water of the robot-profile session", None, LOWER, sec)
    stage_how = ("python -m hil.bench.stage_cycles (firmware/bench/stage_cycles.cpp): the largest of 47 steps "
                 "on a slow curve, each stage timed alone in pipeline_step's and pipeline_after_reply's sequence (52 cycles "
                 "of timer read included); robot: battery reading, the board settings of [profiles.robot], two "
                 "rangers inside GUARD_DIST")
    for prof_name in ("paper", "robot"):
        for stage in ("pipeline_step", AFTER_REPLY, *STAGES):
            fig(f"stage_cycles_{prof_name}_{stage}", f"{prof_name}: {stage}", stages.get(f"{prof_name}.{stage}"),
                "cycles", stage_how, STEP_BUDGET if stage == "pipeline_step" else None, LOWER, sec)
