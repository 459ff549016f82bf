"""Plant profiles: `paper` (the ideal robot of the paper's simulations) and `robot` (Table 6's parts).

One dataclass per model; the robot profile's values come from plant/robot.toml (the one place they live,
each with its source). The paper profile has no models at all: World runs today's code path unchanged.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from .errors import ConfigError

ROBOT_TOML = Path(__file__).resolve().parent / "robot.toml"
PROFILES = ("paper", "robot")
RPM = 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class BodyParams:
    """Table 6's body by its parts: chassis plate, wheels, motors, batteries, electronics; where the wheels sit.

    plant/robot_body.py derives the platform's mass, centre of mass and inertia (the true RobotParams)."""

    chassis_kg: float
    chassis_length_m: float
    chassis_width_m: float
    wheel_kg: float
    wheel_diameter_m: float
    wheel_gyration: float
    half_wheelbase_m: float
    half_track_m: float
    motor_kg: float
    motor_inset_m: float
    battery_motor_kg: float
    battery_logic_kg: float
    electronics_kg: float
    battery_offset_m: float

    @property
    def wheel_radius(self) -> float:
        """r (m): half the wheel diameter."""
        return 0.5 * self.wheel_diameter_m

    @property
    def lever(self) -> float:
        """L = half wheelbase + half track (m): the mecanum kinematics' yaw term for wheels on a rectangle."""
        return self.half_wheelbase_m + self.half_track_m


@dataclass(frozen=True)
class MotorParams:
    """DC gearmotor, everything referred to the output (wheel) shaft. R, Ke, Kt are derived."""

    v_nominal: float
    no_load_rpm: float
    no_load_current_a: float
    stall_current_a: float
    gear_ratio: float
    gear_efficiency: float
    rotor_inertia_kgm2: float

    @property
    def resistance(self) -> float:
        """Armature resistance (ohm): v_nominal / stall current."""
        return self.v_nominal / self.stall_current_a

    @property
    def ke(self) -> float:
        """Back-EMF constant at the output shaft (V s/rad): (V - I0 R) / w0."""
        return (self.v_nominal - self.no_load_current_a * self.resistance) / (self.no_load_rpm * RPM)

    @property
    def kt(self) -> float:
        """Torque constant at the output shaft before gear losses (N m/A); = ke in SI units."""
        return self.ke

    @property
    def reflected_inertia(self) -> float:
        """Rotor inertia seen at the wheel: J_rotor N^2 (kg m^2)."""
        return self.rotor_inertia_kgm2 * self.gear_ratio ** 2


@dataclass(frozen=True)
class DriverParams:
    """H-bridge (L298 class): drop v_drop_0 + r_drop |I| while conducting, current limit, PWM."""

    v_drop_0: float
    r_drop: float
    current_limit_a: float
    power_max_w: float
    pwm_bits: int
    pwm_hz: float

    @property
    def pwm_steps(self) -> int:
        """Largest analogWrite value (255 for 8 bits)."""
        return (1 << int(self.pwm_bits)) - 1


@dataclass(frozen=True)
class BatteryParams:
    """Motor battery: open-circuit voltage from state of charge, internal resistance, capacity."""

    cells: int
    capacity_ah: float
    cutoff_v: float
    internal_resistance_ohm: float
    soc_start: float
    ocv_soc: tuple
    ocv_cell_v: tuple


@dataclass(frozen=True)
class LogicBatteryParams:
    """The logic's pack (Table 6 battery (1)): like BatteryParams, with the board's steady load current."""

    cells: int
    capacity_ah: float
    cutoff_v: float
    internal_resistance_ohm: float
    soc_start: float
    load_a: float
    ocv_soc: tuple
    ocv_cell_v: tuple


@dataclass(frozen=True)
class WheelFrictionParams:
    """Karnopp stick-slip friction at each wheel axle (N m at the wheel)."""

    coulomb_nm: float
    viscous_nms: float
    breakaway_nm: float
    stick_band_rads: float


@dataclass(frozen=True)
class TractionParams:
    """Wheel-floor contact: mu N limit, regularised by a slip speed; centre-of-gravity height."""

    mu: float
    slip_speed_mps: float
    cog_height_m: float


@dataclass(frozen=True)
class PhysicsParams:
    """Integration rate of the robot profile and where the payload lands."""

    rate_hz: float
    payload_offset_m: float


@dataclass(frozen=True)
class ImuParams:
    """AHRS of the BNO055 class: rates, noise densities, offsets, bandwidths, heading drift and latency."""

    rate_hz: float
    acc_noise_ug_rthz: float
    acc_offset_mg: float
    acc_bandwidth_hz: float
    gyro_noise_dps_rthz: float
    gyro_bias_instability_dph: float
    gyro_bias_tau_s: float
    gyro_bandwidth_hz: float
    gyro_residual_bias_dps: float
    heading_noise_deg: float
    heading_lsb_deg: float
    heading_latency_s: float


@dataclass(frozen=True)
class RangerParams:
    """HC-SR04 class ranger: cone, incidence cut-off, multipath, sound speed, timing, resolution, the firing
    schedule (groups fired together, each listened to for listen_s)."""

    cone_deg: float
    max_incidence_deg: float
    multipath_prob: float
    temperature_c: float
    us_per_cm: float
    timeout_s: float
    gap_s: float
    resolution_mm: float
    noise_mm: float
    fire_mode: str
    groups: tuple
    listen_s: float
    trig_s: float

    @property
    def sound_speed(self) -> float:
        """True speed of sound (m/s) at temperature_c."""
        return 331.3 + 0.606 * self.temperature_c

    @property
    def assumed_speed(self) -> float:
        """The speed of sound the part's us/cm conversion assumes (m/s): 2 / us_per_cm cm/us."""
        return 2.0e4 / self.us_per_cm


@dataclass(frozen=True)
class EncoderParams:
    """Hall quadrature encoder on the motor shaft."""

    ppr_motor: int
    decoding: int
    max_edge_rate_hz: float


@dataclass(frozen=True)
class TrajectoryLimits:
    """The fastest desired motion this robot follows: each scenario's speeds are capped at these."""

    cruise_speed: float
    accel_limit: float
    yaw_rate: float
    yaw_accel: float

    def caps(self) -> dict:
        """The limits by Scenario field name."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class RobotProfile:
    """Every model of the robot profile."""

    body: BodyParams
    motor: MotorParams
    driver: DriverParams
    battery: BatteryParams
    logic_battery: LogicBatteryParams
    wheel_friction: WheelFrictionParams
    traction: TractionParams
    physics: PhysicsParams
    imu: ImuParams
    ranger: RangerParams
    encoder: EncoderParams
    trajectory: TrajectoryLimits

    @property
    def cpr(self) -> float:
        """Encoder counts per wheel revolution: ppr x decoding x gear ratio."""
        return float(self.encoder.ppr_motor * self.encoder.decoding * self.motor.gear_ratio)

    def replace(self, **sections) -> "RobotProfile":
        """A copy with whole sections replaced."""
        return dataclasses.replace(self, **sections)


_SECTIONS = {"motor": MotorParams, "driver": DriverParams, "battery": BatteryParams,
             "logic_battery": LogicBatteryParams,
             "wheel_friction": WheelFrictionParams, "traction": TractionParams, "physics": PhysicsParams,
             "imu": ImuParams, "ranger": RangerParams, "encoder": EncoderParams,
             "trajectory": TrajectoryLimits, "body": BodyParams}


def load_robot(path: Optional[Path] = None) -> RobotProfile:
    """Read robot.toml into a RobotProfile; a missing or unknown key is a one-line ConfigError."""
    p = Path(path) if path is not None else ROBOT_TOML
    try:
        with open(p, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"robot profile file {p} not found; pass an existing copy of plant/robot.toml") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p} is not valid TOML ({exc}); fix the file") from None
    out = {}
    for name, cls in _SECTIONS.items():
        raw = data.get(name)
        if raw is None:
            raise ConfigError(f"{p} lacks the [{name}] table; restore it")
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown, missing = set(raw) - fields, fields - set(raw)
        if unknown or missing:
            what = f"unknown key {sorted(unknown)[0]!r}" if unknown else f"missing key {sorted(missing)[0]!r}"
            raise ConfigError(f"{p} [{name}]: {what}; see plant/README.md 'Robot profile'")
        out[name] = cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in raw.items()})
    prof = RobotProfile(**out)
    for name, v in prof.trajectory.caps().items():
        if not (isinstance(v, (int, float)) and v > 0.0):
            raise ConfigError(f"{p} [trajectory] {name}={v!r} must be > 0")
    b = prof.body
    for name in ("chassis_kg", "chassis_length_m", "chassis_width_m", "wheel_kg", "wheel_diameter_m",
                 "wheel_gyration", "half_wheelbase_m", "half_track_m"):
        if not getattr(b, name) > 0.0:
            raise ConfigError(f"{p} [body] {name}={getattr(b, name)!r} must be > 0")
    for name in ("motor_kg", "motor_inset_m", "battery_motor_kg", "battery_logic_kg", "electronics_kg"):
        if not getattr(b, name) >= 0.0:
            raise ConfigError(f"{p} [body] {name}={getattr(b, name)!r} must be >= 0")
    if prof.ranger.fire_mode not in ("groups", "sequential", "together"):
        raise ConfigError(f"{p} [ranger] fire_mode={prof.ranger.fire_mode!r}; use groups, sequential or together")
    ids = sorted(j for g in prof.ranger.groups for j in g)
    if ids != list(range(6)) or not prof.ranger.listen_s > prof.ranger.timeout_s:
        raise ConfigError(f"{p} [ranger] groups must name each of the six rangers once and listen_s must exceed "
                          f"timeout_s (the part's no-echo pulse); got {prof.ranger.groups!r}, {prof.ranger.listen_s!r}")
    return prof


def profile(name: str, robot_toml: Optional[str] = None) -> Optional[RobotProfile]:
    """The models of a named profile: None for `paper` (the ideal robot), a RobotProfile for `robot`
    (from robot_toml when given: a copy of plant/robot.toml with measured values)."""
    if name == "paper":
        return None
    if name == "robot":
        return load_robot(Path(robot_toml) if robot_toml else None)
    raise ConfigError(f"unknown profile {name!r}; use one of {', '.join(PROFILES)}")
