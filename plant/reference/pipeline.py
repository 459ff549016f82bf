"""The whole reference pipeline (estimator -> controller -> guard -> allocation, failsafe state),
with the API of PIPELINE.md: Pipeline(params).reset(pose), .set_ranges(...), .step(frame)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Mapping, Optional, Sequence

from ..errors import PlantError
from .. import wire
from ..params import ControllerParams
from ..wire import HilStatus
from . import allocation, controller, estimator, failsafe, guard, motor

# HIL_ACTUATOR.status bits and HIL_SENSOR_FRAME's fields, from the dialect (plant.wire), as plain ints
STATUS_ACTIVE = int(HilStatus.ACTIVE)
STATUS_LINK_LOSS = int(HilStatus.LINK_LOSS)
STATUS_BOUNDARY = int(HilStatus.BOUNDARY)
STATUS_SATURATED = int(HilStatus.SATURATED)
STATUS_OVERRUN = int(HilStatus.OVERRUN)
STATUS_RANGES_STALE = int(HilStatus.RANGES_STALE)
STATUS_DUTY_SATURATED = int(HilStatus.DUTY_SATURATED)

FRAME_FIELDS = wire.load().messages["HIL_SENSOR_FRAME"].fields
OPTIONAL_FIELDS = ("battery_mv",)        # a MAVLink 2 extension: absent = 0 (not measured, no duties)
_N_FIELDS = len(FRAME_FIELDS) - len(OPTIONAL_FIELDS)


@dataclass(frozen=True)
class StepOutput:
    """One control step's result (the board's HIL_ACTUATOR + telemetry state)."""

    torque: tuple
    status: int
    est_pos: tuple
    est_vel: tuple
    lambda_hat: tuple
    tau_bar: tuple        # generalized force after the guard, before allocation
    s: tuple
    time_us: int = 0
    duty: tuple = (0, 0, 0, 0)     # PWM duties, -PWM_MAX..PWM_MAX (all 0 without a battery reading)

    def to_json(self) -> dict:
        """Plain JSON-able dict (the /reference/step channel)."""
        return {"time_us": self.time_us, "torque": list(self.torque), "duty": list(self.duty), "status": self.status,
                "est_pos": list(self.est_pos), "est_vel": list(self.est_vel), "lambda_hat": list(self.lambda_hat),
                "tau_bar": list(self.tau_bar), "s": list(self.s)}


# The PIPELINE.md branches the reference counts when given a coverage dict (Pipeline.coverage): which a run
# exercised, and so which a golden never did (hil check reports them). Signing is the firmware's alone.
COVERAGE_BRANCHES = (
    "estimator.regular", "estimator.rebased", "controller.h2", "controller.ah2",
    "adaptation.applied", "adaptation.skipped", "projection.inside", "projection.clipped",
    "guard.no_ranges", "guard.stale", "guard.idle", "guard.acting",
    "allocation.within", "allocation.saturated",
    "motor.no_battery", "motor.within", "motor.duty_saturated",
    "wall.off", "wall.no_reading", "wall.gate_accept", "wall.gate_reject",
    "failsafe.link_loss",
)


class Pipeline:
    """Float64 reference of the firmware: holds estimator, Lambda_hat, last ranges and failsafe state.

    ``coverage``: None (the default: nothing counted), or a dict counting COVERAGE_BRANCHES as steps take them."""

    coverage: Optional[dict] = None

    def __init__(self, params: ControllerParams):
        """Start from the nominal Lambda and an estimator at the origin (call reset(pose) before a run)."""
        self.params = params
        self._motor_model()
        self.reset((0.0, 0.0, 0.0))

    def _motor_model(self) -> None:
        """The inverse motor model and the encoder scale as the firmware holds them (float32 parameters)."""
        f32 = estimator.as_float32
        p = self.params
        self.motor = motor.MotorModel(*(f32(v) for v in dataclasses.astuple(motor.model_of(p))))
        self.cpr32 = f32(p.ENC_CPR)
        self.pwm_max = int(p.constants.PWM_MAX)

    def reset(self, pose: Sequence[float]) -> None:
        """As HIL_RESET: set the pose, clear velocity, Lambda_hat = LAM0, forget nothing about ranges."""
        self.est = estimator.reset(pose)
        self.lambda_hat = self.params.lam0
        self.fold = 0                               # the firmware's Lambda_hat fold/projection schedule
        self.fs = failsafe.FailsafeState()
        self.tau_bar: tuple = (0.0, 0.0, 0.0)      # the last step's tau_bar after the guard, and its s
        self.s: tuple = (0.0, 0.0, 0.0)
        self.duty: tuple = (0, 0, 0, 0)
        if not hasattr(self, "range_mm"):
            self.range_mm: Optional[tuple] = None
            self.range_time_us = 0

    def set_params(self, params: ControllerParams) -> None:
        """Change parameters; a change of CTRL_MODE or LAM0_* resets Lambda_hat = LAM0."""
        old = self.params
        self.params = params
        self._motor_model()
        if old.CTRL_MODE != params.CTRL_MODE or old.lam0 != params.lam0:
            self.lambda_hat = params.lam0
            self.fold = 0

    def set_ranges(self, time_us: int, range_mm: Sequence[int]) -> None:
        """As HIL_RANGES: store the six ranges and their time."""
        if len(range_mm) != 6:
            raise PlantError(f"range_mm has {len(range_mm)} values; HIL_RANGES carries exactly 6")
        self.range_mm = tuple(int(v) for v in range_mm)
        self.range_time_us = int(time_us)

    def tick_without_frame(self) -> Optional[StepOutput]:
        """One control period with no frame: the failsafe output (zero torques, LINK_LOSS) once in loss, else None."""
        self.fs = failsafe.on_period_without_frame(self.fs, self.params)
        if not self.fs.in_loss:
            return None
        e = self.est
        return StepOutput((0.0, 0.0, 0.0, 0.0), STATUS_LINK_LOSS, e.pos, e.vel, self.lambda_hat, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def enter_link_loss(self) -> None:
        """The firmware declared a link loss here (its own clock decides one; a recording tells where): run the
        periods without a frame until in loss, so the next frame re-baselines the estimator as the firmware did."""
        while not self.fs.in_loss:
            self.tick_without_frame()
        self._cover("failsafe.link_loss")

    def _cover(self, *branches: str) -> None:
        if self.coverage is not None:
            for b in branches:
                self.coverage[b] = self.coverage.get(b, 0) + 1

    def step(self, frame: Mapping) -> StepOutput:
        """One control step on a HIL_SENSOR_FRAME dict -> StepOutput."""
        torque, status = self.step_torque(frame)
        e = self.est
        return StepOutput(torque, status, e.pos, e.vel, self.lambda_hat, self.tau_bar, self.s, int(frame["time_us"]),
                          self.duty)

    def step_torque(self, frame: Mapping) -> tuple[tuple, int]:
        """step() without building the StepOutput: (torque, status); est, lambda_hat, tau_bar, s and duty are
        left on the pipeline. The closed-loop simulator's hot path."""
        if len(frame) < _N_FIELDS or "enc" not in frame or "desired_acc" not in frame:
            missing = [k for k in FRAME_FIELDS if k not in frame and k not in OPTIONAL_FIELDS]
            if missing:
                raise PlantError(f"sensor frame lacks field {missing[0]!r}; pass all of {', '.join(FRAME_FIELDS)}")
        p = self.params
        fs = self.fs
        if fs.periods_without_frame != 0 or fs.in_loss:      # failsafe.on_frame is the identity otherwise
            self.fs, rebase = failsafe.on_frame(fs)
            if rebase:
                self.est = estimator.rebaseline(self.est)
        before = self.est
        est = estimator.update(before, frame, p)
        self.est = est
        pos = est.pos
        vr = frame["desired_vel"]
        ctl = controller.tau_bar(pos, est.vel, frame["desired_pos"], vr, frame["desired_acc"], self.lambda_hat, p, est.dt)
        self.s = ctl.s
        if self.range_mm is not None:
            g = guard.apply(ctl.tau_bar, pos[2], self.range_mm, guard.ranges_age_s(frame["time_us"], self.range_time_us), p)
        else:
            g = guard.apply(ctl.tau_bar, pos[2], None, None, p)
        self.tau_bar = g.tau_bar
        alloc = allocation.wheel_torques(g.tau_bar, pos[2], vr, p)
        status = STATUS_ACTIVE
        if g.boundary:
            status |= STATUS_BOUNDARY
        if g.stale:
            status |= STATUS_RANGES_STALE
        if alloc.saturated:
            status |= STATUS_SATURATED
        mv = int(frame.get("battery_mv", 0))
        duty_sat = False
        if mv:
            self.duty, duty_sat = motor.duty_counts(alloc.torque, wheel_ticks(before, frame), est.dt, mv, self.motor,
                                                    self.cpr32, self.pwm_max)
            if duty_sat:
                status |= STATUS_DUTY_SATURATED
        else:
            self.duty = (0, 0, 0, 0)
        # a re-baselined step measured no velocity, a saturated duty did not give the torque: no adaptation
        clipped = None                  # coverage only: None = no adaptation, else whether projection clipped
        if not est.rebased and not duty_sat and p.CTRL_MODE == 1:
            self.lambda_hat = controller.project(ctl.lambda_hat, self.fold, p)
            if self.coverage is not None:
                clipped = tuple(self.lambda_hat) != tuple(ctl.lambda_hat)
            self.fold = (self.fold + 1) % controller.fold_every(p)
        if self.coverage is not None:
            self._cover_step(est, g, alloc, mv, duty_sat, clipped)
        # after the reply (PIPELINE.md): the wall correction of this step's pose, seen from the next step on
        if self.range_mm is not None:
            self.est = estimator.walls(est, self.range_mm, self.range_time_us, p, self.coverage)
        elif self.coverage is not None:
            self._cover("wall.no_reading" if float(p.extra["WALL_GAIN"]) > 0.0 else "wall.off")
        return alloc.torque, status

    def _cover_step(self, est, g, alloc, mv: int, duty_sat: bool, clipped) -> None:
        """Count the branches one step took (COVERAGE_BRANCHES)."""
        self._cover("estimator.rebased" if est.rebased else "estimator.regular",
                    "controller.ah2" if self.params.CTRL_MODE == 1 else "controller.h2",
                    "guard.no_ranges" if self.range_mm is None else "guard.stale" if g.stale
                    else "guard.acting" if g.boundary else "guard.idle",
                    "allocation.saturated" if alloc.saturated else "allocation.within",
                    "motor.no_battery" if not mv else "motor.duty_saturated" if duty_sat else "motor.within")
        if self.params.CTRL_MODE == 1:
            self._cover("adaptation.skipped" if clipped is None else "adaptation.applied")
            if clipped is not None:
                self._cover("projection.clipped" if clipped else "projection.inside")


def wheel_ticks(before: estimator.EstimatorState, frame: Mapping) -> tuple:
    """Encoder ticks per wheel since the last frame (int32 wrap as on the board); 0 on the first frame."""
    if before.first:
        return (0, 0, 0, 0)
    e, p, diff = frame["enc"], before.enc_prev, estimator._int32_diff
    return (diff(int(e[0]), int(p[0])), diff(int(e[1]), int(p[1])), diff(int(e[2]), int(p[2])),
            diff(int(e[3]), int(p[3])))
