"""The steppable closed-loop world: robot dynamics, desired trajectory, true-parameter variation,
sensors and metrics. The rig drives it with the firmware over a link; plant.sim with the reference.

Integrator: fixed-step classical RK4 at physics_rate_hz (default 200 Hz, 2 substeps per 10 ms
control period) with the wheel torques held (zero-order hold) over the control period and the true
parameters held at their value at the period's start. Fixed-step so a run is deterministic and
lockstep with the control rate; RK4 because the smoothed-friction dynamics are smooth, and at h = 5 ms
it is stable for the friction's stiffest mode (fric_eps = 0.1 rad/s gives |lambda| h ~ 1.4 < 2.78)
and its error is far below the sensor quantization (see plant/README.md).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence

from . import paper_kernel
from .dynamics import coeff_array, plant_coeffs
from .errors import ConfigError
from .params import HilConstants, RobotParams, param_table
from .profiles import PROFILES, profile as profile_models
from .robot_body import body_params, body_summary
from .robot_ideal import ideal_controller_values, normalize
from .scenarios import Scenario, make as make_scenario
from .sensors import SensorConfig, SensorSuite, wrap_pi
from .wire import CONTROLLER_NAMES
from .uncertainty import VARIATIONS, UncertaintyConfig, UncertaintyModel

CONTROLLERS = tuple(CONTROLLER_NAMES)   # h2, ah2: the dialect's HIL_CONTROLLER
CHASSIS_HALF = (0.40, 0.194)      # half length, half width of the 0.80 m x 0.388 m chassis
_TWO_PI = 2.0 * math.pi
POSE_WINDOW = 4096        # true poses kept for pose_at: a telemetry answering a frame comes within a few periods


@dataclass(frozen=True)
class WorldConfig:
    """Everything that defines one closed-loop run of the world."""

    scenario: str = "rect"
    controller: str = "ah2"
    uncertainty: float = 0.2
    variation: str = "const"
    seed: int = 0
    control_rate_hz: float = 100.0
    physics_rate_hz: float = 200.0
    duration_s: Optional[float] = None
    sensor_noise: bool = True
    scenario_overrides: dict = field(default_factory=dict)
    robot: RobotParams = field(default_factory=RobotParams)
    sensors: Optional[SensorConfig] = None
    cpr: float = field(default_factory=lambda: param_table().default("ENC_CPR"))   # encoder counts/rev
    profile: str = "paper"        # paper: the ideal robot; robot: Table 6's parts (plant/robot.toml)
    robot_toml: Optional[str] = None   # the robot profile's parameter file (default plant/robot.toml)
    params: dict = field(default_factory=dict)   # explicit controller parameters (a spec's, --param): over the profile's table
    ideal: tuple = ()             # robot profile: the non-idealities switched off (plant.robot_ideal.NONIDEALITIES)

    def __post_init__(self) -> None:
        if self.profile not in PROFILES:
            raise ConfigError(f"unknown profile {self.profile!r}; use one of {', '.join(PROFILES)}")
        if self.controller not in CONTROLLERS:
            raise ConfigError(f"unknown controller {self.controller!r}; use one of {', '.join(CONTROLLERS)}")
        if self.variation not in VARIATIONS:
            raise ConfigError(f"unknown variation {self.variation!r}; use one of {', '.join(VARIATIONS)}")
        if not 0.0 <= self.uncertainty < 1.0:
            raise ConfigError(f"uncertainty {self.uncertainty!r} must be in [0, 1); e.g. 0.2 for 20 %")
        if not self.control_rate_hz > 0.0:
            raise ConfigError(f"control_rate_hz={self.control_rate_hz!r} must be > 0")
        ratio = self.physics_rate_hz / self.control_rate_hz
        if ratio < 1.0 or abs(ratio - round(ratio)) > 1e-9:
            raise ConfigError(f"physics_rate_hz={self.physics_rate_hz!r} must be a whole multiple of control_rate_hz={self.control_rate_hz!r}")
        if self.duration_s is not None and not self.duration_s > 0.0:
            raise ConfigError(f"duration_s={self.duration_s!r} must be > 0 or None (the trajectory's length)")
        object.__setattr__(self, "ideal", normalize(self.ideal))
        if self.ideal and self.profile != "robot":
            raise ConfigError(f"ideal={','.join(self.ideal)!r} needs the robot profile (the paper profile is the ideal limit)")
        if self.profile == "robot" and self.robot != RobotParams():
            raise ConfigError("the robot profile's body comes from plant/robot.toml [body]; change a copy of it "
                              "(robot_toml) instead of passing robot=RobotParams(...)")


def profile_params(profile: str, robot_toml: Optional[str] = None, scenario: Optional[str] = None,
                   ideal: Sequence[str] = ()) -> dict:
    """Controller parameters a profile sets on the board: params.toml's [profiles.NAME] table (the robot's
    anti-windup and sensor fusion), the robot's encoder counts and, for a scenario with walls, the walls the
    estimator ranges against; none for the paper profile (its results stay as they were). With ideal
    (plant.robot_ideal) `sensors`: the paper's encoder counts; `gains`: of the table only the body."""
    if profile != "robot":
        return {}
    ideal = normalize(ideal)
    prof = profile_models(profile, robot_toml)
    # the firmware's speed of sound is its own RANGE_SCALE ([profiles.robot], an assumed temperature), never
    # the plant's air: the mismatch is a stated error (plant/robot.toml [ranger] temperature_c)
    out = {} if "sensors" in ideal else {"ENC_CPR": prof.cpr}
    out.update(ideal_controller_values(param_table().profile_values(profile), ideal))
    if "gains" in ideal:
        return out
    arena = make_scenario(scenario).arena if scenario is not None else None
    if arena is not None:
        out.update(ARENA_XMIN=arena[0], ARENA_YMIN=arena[1], ARENA_XMAX=arena[2], ARENA_YMAX=arena[3])
    else:
        out["WALL_GAIN"] = 0.0            # no known walls: the correction stays off
    return out


def config_body(config: WorldConfig) -> dict[str, float]:
    """The body a configuration runs (plant.robot_body.body_summary): wheel radius, total mass, wheelbase, track."""
    prof = profile_models(config.profile, config.robot_toml)
    return body_summary(prof, config.robot if prof is None else body_params(prof, config.robot))


def profile_scenario(config: WorldConfig, prof=None) -> Scenario:
    """The scenario as this profile runs it: the robot profile caps its speeds at what the robot can follow
    (plant/robot.toml [trajectory]); an explicit scenario override (e.g. --cruise) wins."""
    base = make_scenario(config.scenario, **config.scenario_overrides)
    if config.profile != "robot":
        return base
    prof = prof if prof is not None else profile_models(config.profile, config.robot_toml)
    caps = {k: min(getattr(base, k), v) for k, v in prof.trajectory.caps().items() if k not in config.scenario_overrides}
    return make_scenario(config.scenario, **{**config.scenario_overrides, **caps})


def effective_cpr(config: WorldConfig) -> float:
    """The encoder counts per revolution the world's encoders give (the robot profile's gearmotor encoder)."""
    if config.profile != "robot" or "sensors" in config.ideal:
        return config.cpr
    return profile_models(config.profile, config.robot_toml).cpr


class World:
    """One robot in one scenario: sensor_frame() / ranges_due() out, advance(torque4) in."""

    def __init__(self, config: WorldConfig, constants: Optional[HilConstants] = None):
        """Build scenario, trajectory, uncertainty and sensors; then reset()."""
        self.config = config
        self.constants = constants or HilConstants.from_toml()
        self.profile = profile_models(config.profile, config.robot_toml)       # None for paper
        self.cpr = effective_cpr(config)
        self.scenario: Scenario = profile_scenario(config, self.profile)
        self.trajectory = self.scenario.trajectory()
        self.dt = 1.0 / config.control_rate_hz
        self.n_sub = int(round(config.physics_rate_hz / config.control_rate_hz))
        dur = config.duration_s if config.duration_s is not None else self.trajectory.duration_s
        self.n_steps = int(math.ceil(dur * config.control_rate_hz - 1e-9))
        self.nominal = config.robot if self.profile is None else body_params(self.profile, config.robot)
        self.uncertainty = UncertaintyModel(self.nominal, UncertaintyConfig(
            fraction=config.uncertainty, variation=config.variation, seed=config.seed,
            step_time_s=self.scenario.payload_time_frac * self.trajectory.motion_s,
            payload_kg=self.scenario.payload_kg, **({} if self.profile is None else
                                                   {"payload_offset_m": self.profile.physics.payload_offset_m})))
        self.sensor_config = config.sensors or SensorConfig(noise=config.sensor_noise, seed=config.seed)
        self.reset()
        if self.profile is None:       # load the compiled dynamics now, not in the first control period of a session
            paper_kernel.derivs(*self._s[2:6], 0.0, 0.0, 0.0, 0.0, self._C, 0)
            paper_kernel.period(self._s, 0.0, 0.0, 0.0, 0.0, self.dt / self.n_sub, self.n_sub, self._C)

    # ---- run control -------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to t = 0 at the start pose, at rest; new sensor realisation from the seed; metrics cleared."""
        x, y, th = self.trajectory.start_pose
        self._s = (float(x), float(y), float(th), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)   # float64s, as the kernel takes them
        self._k = 0
        self._poses = deque([(x, y, th)], maxlen=POSE_WINDOW)   # the true pose at the last instants k (pose_at)
        self._torque = (0.0, 0.0, 0.0, 0.0)
        self._params = self.uncertainty.true_params(0.0)
        self._coeffs = plant_coeffs(self._params)
        self._C = coeff_array(self._coeffs)         # the same, as plant.paper_kernel takes them
        self._sensors = SensorSuite(self.sensor_config, self.constants, self.config.cpr, self.config.control_rate_hz)
        self._next_ping_k = 0
        self._ping_every = self.config.control_rate_hz / self.sensor_config.ping_rate_hz
        self._frame_cache: Optional[tuple[int, dict]] = None
        self._ref_cache: Optional[tuple[int, tuple]] = None
        self._time_varying = self.uncertainty.time_varying
        self._arena = self.scenario.arena
        self._sum_e2 = 0.0
        self._max_e = 0.0
        self._sum_th2 = 0.0
        self._n_err = 0
        self._energy = 0.0
        self._contacts = 0
        self._in_contact = self._corner_contact()
        self._robot = None
        if self.profile is not None:
            from .robot_world import RobotSide
            self._robot = RobotSide(self)

    def initial_pose(self) -> tuple[float, float, float]:
        """The pose to send in HIL_RESET (the robot's true start pose)."""
        return tuple(self.trajectory.start_pose)  # type: ignore[return-value]

    @property
    def time_s(self) -> float:
        """Simulation time (s)."""
        return self._k * self.dt

    @property
    def time_us(self) -> int:
        """Simulation time in whole microseconds, wrapped to uint32 as on the wire."""
        return int(round(self._k * self.dt * 1e6)) & 0xFFFFFFFF

    @property
    def done(self) -> bool:
        """True once duration_s (or the trajectory's length) has been simulated."""
        return self._k >= self.n_steps

    # ---- sensors -----------------------------------------------------------------------------
    def desired(self, t: Optional[float] = None):
        """Desired (p, v, a) at time t (default now)."""
        return self.trajectory.sample(self.time_s if t is None else t)

    def sensor_frame(self) -> dict:
        """The HIL_SENSOR_FRAME fields at the current time (one IMU sample per control period; cached)."""
        cache = self._frame_cache
        if cache is not None and cache[0] == self._k:
            return cache[1]
        s = self._s
        pr, vr, ar = self._reference_now()
        if self._robot is not None:
            frame = self._robot.sensor_frame((pr, vr, ar))
            self._frame_cache = (self._k, frame)
            return frame
        k = self._coeffs
        r = k.r
        T = self._torque
        th, w = s[2], s[5]
        ax, ay, _aw, _w0, _w1, _w2, _w3 = paper_kernel.derivs(th, s[3], s[4], w, T[0] / r, T[1] / r, T[2] / r, T[3] / r,
                                                              self._C, 0)
        sensors = self._sensors
        acc, gyro, heading = sensors.imu((ax, ay), th, w)
        frame = {"time_us": int(round(self._k * self.dt * 1e6)) & 0xFFFFFFFF, "desired_pos": pr, "desired_vel": vr,
                 "desired_acc": ar, "enc": sensors.encoders(s[6:10]), "acc": acc, "gyro_z": gyro, "heading": heading}
        self._frame_cache = (self._k, frame)
        return frame

    def _reference_now(self):
        """trajectory.sample(time_s), computed once per control instant (advance() fills it for the next one)."""
        cache = self._ref_cache
        if cache is not None and cache[0] == self._k:
            return cache[1]
        ref = self.trajectory.sample(self._k * self.dt)
        self._ref_cache = (self._k, ref)
        return ref

    def ranges_due(self) -> Optional[dict]:
        """A HIL_RANGES dict (time_us, range_mm[6]) when a ping is due at the current time, else None."""
        if self._k < self._next_ping_k:
            return None
        n = math.floor(self._k / self._ping_every) + 1
        self._next_ping_k = int(math.ceil(n * self._ping_every - 1e-9))
        if self._robot is not None:
            return {"time_us": self.time_us, "range_mm": self._robot.ranges()}
        return {"time_us": self.time_us, "range_mm": self._sensors.ranges(self._s[:3], self.scenario.arena)}

    # ---- physics -----------------------------------------------------------------------------
    def advance(self, torque4: Sequence[float]) -> None:
        """Integrate one control period with the four wheel torques (N.m, FL FR RL RR) held."""
        if len(torque4) != 4:
            raise ConfigError(f"advance() needs 4 wheel torques (FL, FR, RL, RR), got {len(torque4)}")
        if self._robot is not None:
            self._robot.advance(torque4)
            return
        lim = self._params.tau_max
        nlim = -lim
        T0, T1, T2, T3 = float(torque4[0]), float(torque4[1]), float(torque4[2]), float(torque4[3])
        isfinite = math.isfinite      # before the clamp: max(-lim, nan) is -lim, a NaN would pass as a limit
        if not (isfinite(T0) and isfinite(T1) and isfinite(T2) and isfinite(T3)):
            raise ConfigError(f"advance() got a non-finite torque {list(torque4)!r}; check the controller output")
        T0 = min(lim, max(nlim, T0))
        T1 = min(lim, max(nlim, T1))
        T2 = min(lim, max(nlim, T2))
        T3 = min(lim, max(nlim, T3))
        self._torque = (T0, T1, T2, T3)
        dt = self.dt
        if self._time_varying:
            self._params = self.uncertainty.true_params(self._k * dt)
            self._coeffs = plant_coeffs(self._params)
            self._C = coeff_array(self._coeffs)
        ir = 1.0 / self._coeffs.r
        n_sub = self.n_sub
        self._account(paper_kernel.period(self._s, T0 * ir, T1 * ir, T2 * ir, T3 * ir, dt / n_sub, n_sub, self._C),
                      T0, T1, T2, T3)

    def advance_duty(self, duty4: Sequence[float]) -> None:
        """Integrate one control period with four signed PWM duties in [-1, 1] held (robot profile only)."""
        if self._robot is None:
            raise ConfigError("advance_duty() needs the robot profile (the paper profile has no motors); use advance()")
        self._robot.advance_duty(duty4)

    def actuate(self, torque4: Sequence[float], duty4: Sequence[int]) -> None:
        """One control period from a HIL_ACTUATOR's torques and duty counts: the paper profile applies the
        torques, the robot profile the duties (counts / PWM_MAX, what the board's PWM pins give)."""
        if self._robot is None or self._robot.torque_source:     # the paper profile, or --ideal motor
            self.advance(torque4)
            return
        full = float(self.constants.PWM_MAX)
        if len(duty4) != 4:
            raise ConfigError(f"actuate() needs 4 duty counts in [-{full:g}, {full:g}], got {list(duty4)!r}")
        n0, n1, n2, n3 = duty4
        if not (isinstance(n0, int) and isinstance(n1, int) and isinstance(n2, int) and isinstance(n3, int)
                and -full <= n0 <= full and -full <= n1 <= full and -full <= n2 <= full and -full <= n3 <= full):
            raise ConfigError(f"actuate() needs 4 duty counts in [-{full:g}, {full:g}], got {list(duty4)!r}")
        self._robot.advance_duty((n0 / full, n1 / full, n2 / full, n3 / full), [float(t) for t in torque4])

    def board_event(self) -> Optional[str]:
        """The oldest board event not yet taken (the robot profile's logic brown-out), else None."""
        if self._robot is None or not self._robot.events:
            return None
        return self._robot.events.pop(0)

    def _account(self, s: tuple, T0: float, T1: float, T2: float, T3: float) -> None:
        """Take the period's end state s; advance time; accumulate energy, errors and contacts."""
        dt = self.dt
        self._s = s
        self._k = kk = self._k + 1
        self._poses.append((s[0], s[1], s[2]))
        self._energy += (T0 * T0 + T1 * T1 + T2 * T2 + T3 * T3) * dt
        ref = self.trajectory.sample(kk * dt)
        self._ref_cache = (kk, ref)
        pr = ref[0]
        ex, ey = s[0] - pr[0], s[1] - pr[1]
        e2 = ex * ex + ey * ey
        self._sum_e2 += e2
        if e2 > self._max_e:
            self._max_e = e2
        eth = math.remainder(s[2] - pr[2], _TWO_PI)      # wrap_pi, whose -pi -> pi does not change eth^2
        self._sum_th2 += eth * eth
        self._n_err += 1
        if self._arena is not None:
            c = self._corner_contact()
            if c and not self._in_contact:
                self._contacts += 1
            self._in_contact = c

    def _corner_contact(self) -> bool:
        """True when a chassis corner is at or beyond a wall."""
        arena = self.scenario.arena
        if arena is None:
            return False
        x, y, th = self._s[0], self._s[1], self._s[2]
        cs, sn = math.cos(th), math.sin(th)
        for sx in (-1.0, 1.0):
            for sy in (-1.0, 1.0):
                bx, by = sx * CHASSIS_HALF[0], sy * CHASSIS_HALF[1]
                px, py = x + cs * bx - sn * by, y + sn * bx + cs * by
                if px <= arena[0] or px >= arena[2] or py <= arena[1] or py >= arena[3]:
                    return True
        return False

    # ---- read-outs ---------------------------------------------------------------------------
    def pose_at(self, k: int) -> Optional[tuple]:
        """The true pose (x, y, theta) at control instant k (time k dt), None if not simulated (yet) or more than
        POSE_WINDOW instants ago (a day-long session keeps a bounded log)."""
        i = k - (self._k + 1 - len(self._poses))
        return self._poses[i] if 0 <= i < len(self._poses) else None

    def truth(self) -> dict:
        """True state: t, pose, vel, true params (dict) and wheel rates (rad/s)."""
        s, p = self._s, self._params
        _, _, _, w0, w1, w2, w3 = paper_kernel.derivs(s[2], s[3], s[4], s[5], 0.0, 0.0, 0.0, 0.0, self._C, 0)
        out = {"t": self.time_s, "pose": tuple(s[0:3]), "vel": tuple(s[3:6]), "wheel_angles": tuple(s[6:10]),
               "params": {"m_p": p.m_p, "l": p.l, "I_p": p.I_p, "lambda": p.lam, "fric": p.fric},
               "wheel_rates": (w0, w1, w2, w3)}
        if self._robot is not None:         # the wheels slip: their own rates, and the drive's state
            rp = self._robot.plant
            out.update(wheel_rates=rp.wheel_rates(), battery_v=rp.v_bus, currents=tuple(rp.currents),
                       duty=self._robot.duty, stuck=tuple(rp.stuck))
        return out

    def metrics(self) -> dict[str, Any]:
        """Run metrics so far (errors sampled at every control instant after the first advance)."""
        n = max(self._n_err, 1)
        pr, _, _ = self.trajectory.sample(self.time_s)
        s = self._s
        extra = self._robot.metrics() if self._robot is not None else {}
        return {
            **extra,
            "scenario": self.config.scenario, "controller": self.config.controller,
            "uncertainty": self.config.uncertainty, "variation": self.config.variation, "seed": self.config.seed,
            "rms_position_error_m": math.sqrt(self._sum_e2 / n),
            "max_position_error_m": math.sqrt(self._max_e),
            "rms_heading_error_deg": math.degrees(math.sqrt(self._sum_th2 / n)),
            "energy_tau2": self._energy,
            "final_position_error_m": math.hypot(s[0] - pr[0], s[1] - pr[1]),
            "boundary_contacts": self._contacts,
            "sim_s": self.time_s,
        }

    def body(self) -> dict[str, float]:
        """The body that ran (nominal, before the uncertainty model): wheel radius, total mass, wheelbase, track."""
        return body_summary(self.profile, self.nominal)      # = config_body(self.config)
