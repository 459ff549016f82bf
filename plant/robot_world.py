"""The robot profile's side of World: motors, slipping wheels, battery and the parts' sensors.

The firmware commands PWM duties (HIL_ACTUATOR.duty, from its inverse motor model with the measured wheel
speed and the battery voltage of HIL_SENSOR_FRAME.battery_mv): World.actuate / advance_duty() apply them
to the forward model, so the motor limits (back-EMF, current limit, battery sag) act where the motor puts
them, and the fixed torque clip (RobotParams.tau_max) of the paper profile does not. advance(torque4) is
kept for a controller that sends torques only: it turns them into the duty a board would command (the
reference's inverse model at the wheel's true speed and the battery's terminal voltage, 8-bit).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional, Sequence

from .errors import ConfigError
from .motor import battery_ocv, quantize_duty
from .reference.motor import MotorModel, duty_for_torque
from .robot_ideal import ideal_physics_rate, ideal_profile
from .robot_plant import RobotPlant
from .robot_sensors import AhrsImu, HcSr04Array, RobotEncoders


# the drive's figures a torque source (--ideal motor) does not have: null in the metrics
ELECTRICAL_METRICS = ("current_limit_s", "driver_peak_w", "electrical_energy_j", "battery_v_final", "battery_soc_used")
# the parts' sensor figures the paper's sensors (--ideal sensors) do not have
SENSOR_METRICS = ("encoder_edges_lost", "ranger_timeouts", "heading_drift_deg")


class RobotSide:
    """Owned by a World whose profile is `robot`; World delegates its physics and sensors here."""

    def __init__(self, world):
        cfg = world.config
        self.ideal = ideal = tuple(cfg.ideal)      # the non-idealities switched off (plant.robot_ideal)
        prof = ideal_profile(world.profile, ideal)
        self.world, self.prof = world, prof
        self.torque_source = "motor" in ideal
        if "friction" in ideal and "traction" not in ideal:   # the paper's Coulomb magnitude, no viscous, no stiction
            c = world._params.fric * world._params.r
            prof = prof.replace(wheel_friction=dataclasses.replace(prof.wheel_friction, coulomb_nm=c, viscous_nms=0.0,
                                                                   breakaway_nm=c))
            self.prof = prof
        if "traction" in ideal:
            from .robot_tied import TiedDrive
            self.plant = TiedDrive(prof, world._params, world.trajectory.start_pose, cfg.physics_rate_hz,
                                   self.torque_source, "friction" in ideal)
        else:
            rate = ideal_physics_rate(prof, world._params, ideal, cfg.control_rate_hz)
            self.plant = RobotPlant(prof, world._params, world.trajectory.start_pose, rate, self.torque_source)
        self.ideal_sensors = "sensors" in ideal     # the paper profile's SensorSuite (World._sensors)
        self.model = MotorModel.from_parts(prof.motor, prof.driver)
        noise = world.sensor_config.noise
        self.imu = AhrsImu(prof.imu, world.constants, cfg.control_rate_hz, cfg.seed, noise,
                           theta0=world.trajectory.start_pose[2])
        self.rangers = HcSr04Array(prof.ranger, world.constants, cfg.seed, noise)
        self.encoders = RobotEncoders(prof.encoder, prof.cpr, world.dt)
        self.steps = prof.driver.pwm_steps
        self.duty = (0.0, 0.0, 0.0, 0.0)
        self.saturation_s = 0.0
        self.step_payload = cfg.variation == "step"
        self.logic_soc = prof.logic_battery.soc_start
        self.logic_v = self._logic_voltage()
        self.brownout_s: Optional[float] = None   # when the logic pack fell below its cutoff (the board died)
        self.events: list = []                    # board events not yet taken (World.board_event)
        self._step_params: dict = {}          # step variation: before (False) / after (True) the step time

    def duties_for(self, torque4: Sequence[float]) -> tuple[float, float, float, float]:
        """The quantised duties a board would command for these wheel torques (N m) now."""
        om, vbus, mm, steps = self.plant.om, self.plant.v_bus, self.model, self.steps
        return tuple(quantize_duty(duty_for_torque(float(torque4[i]), om[i], vbus, mm), steps)
                     for i in range(4))  # type: ignore[return-value]

    def advance(self, torque4: Sequence[float]) -> None:
        """One control period from the firmware's torque command (through the inverse motor model)."""
        vals = [float(t) for t in torque4]
        if not all(math.isfinite(t) for t in vals):
            raise ConfigError(f"advance() got a non-finite torque {list(torque4)!r}; check the controller output")
        if self.torque_source:
            self.advance_torque(vals)
            return
        self.advance_duty(self.duties_for(vals), vals)

    def advance_torque(self, torque4: Sequence[float]) -> None:
        """One control period of the torque source (the `motor` switch): the torques clipped at tau_max, as the
        paper profile's World.advance applies them."""
        lim = self.world._params.tau_max
        T = [min(lim, max(-lim, float(t))) for t in torque4]
        if len(T) != 4 or not all(math.isfinite(t) for t in T):
            raise ConfigError(f"advance() needs 4 finite wheel torques, got {list(torque4)!r}")
        self._period(T, T)

    def advance_duty(self, duty4: Sequence[float], torque4: Optional[Sequence[float]] = None) -> None:
        """One control period with four signed duties in [-1, 1] held (what a board's PWM pins give)."""
        if len(duty4) != 4:
            raise ConfigError(f"advance_duty() needs 4 finite duties in [-1, 1], got {list(duty4)!r}")
        d0, d1, d2, d3 = float(duty4[0]), float(duty4[1]), float(duty4[2]), float(duty4[3])
        if not (-1.0 <= d0 <= 1.0 and -1.0 <= d1 <= 1.0 and -1.0 <= d2 <= 1.0 and -1.0 <= d3 <= 1.0):
            raise ConfigError(f"advance_duty() needs 4 finite duties in [-1, 1], got {list(duty4)!r}")   # NaN too
        steps = self.steps
        if self.torque_source:
            raise ConfigError("advance_duty() with the motor switched off (--ideal motor): the torque source takes "
                              "torques; use advance()")
        duty = (quantize_duty(d0, steps), quantize_duty(d1, steps), quantize_duty(d2, steps), quantize_duty(d3, steps))
        self._period(duty, torque4)

    def _period(self, u: Sequence[float], torque4: Optional[Sequence[float]]) -> None:
        """One control period with u held: quantised duties, or (torque source) wheel torques."""
        w, plant = self.world, self.plant
        dt = w.dt
        self._drain_logic(dt)
        if self.brownout_s is not None:          # no logic supply: the bridges are off, the motors coast
            u = (0.0, 0.0, 0.0, 0.0)
        duty = u if not self.torque_source else (0.0, 0.0, 0.0, 0.0)
        self.duty = tuple(duty)
        if abs(duty[0]) >= 1.0 or abs(duty[1]) >= 1.0 or abs(duty[2]) >= 1.0 or abs(duty[3]) >= 1.0:
            self.saturation_s += dt
        if w._time_varying:
            new = self._true_params(w._k * dt)
            if new is not plant.params and new != plant.params:
                plant.set_params(new, impulsive=self.step_payload and new.m_p != plant.params.m_p)
            w._params = new
        plant.advance(u, dt)
        s = plant.state10()
        # the torque the wheels actually got at the period end, for the energy figure when no torque was asked
        T = tuple(torque4) if torque4 is not None else tuple(
            plant.prof.motor.kt * i * plant.prof.motor.gear_efficiency for i in plant.currents)
        w._torque = T
        w._account(s, T[0], T[1], T[2], T[3])
        if not self.ideal_sensors:
            self.rangers.tick(w.time_s, s[:3], w.scenario.arena)

    def _logic_voltage(self) -> float:
        """The logic pack's terminal voltage (V) at its steady load."""
        lb = self.prof.logic_battery
        return battery_ocv(self.logic_soc, lb) - lb.internal_resistance_ohm * lb.load_a

    def _drain_logic(self, dt: float) -> None:
        """One period of the board's load on the logic pack; a brown-out (below the cutoff) once, as a board event."""
        lb = self.prof.logic_battery
        if self.brownout_s is not None:
            return
        self.logic_soc -= lb.load_a * dt / (3600.0 * lb.capacity_ah)
        self.logic_v = self._logic_voltage()
        if self.logic_v < lb.cutoff_v:
            t = self.world.time_s
            self.brownout_s = t
            self.events.append(f"brown-out: the logic battery is at {self.logic_v:.3f} V, below its "
                               f"{lb.cutoff_v:g} V cutoff, at t={t:.2f} s: the board lost power")

    def _true_params(self, t: float):
        """The uncertainty model's true parameters at t; for `step` (one set before the step time, another
        from it on: plant.uncertainty) each set is made once and the same object returned after."""
        unc = self.world.uncertainty
        if not self.step_payload:
            return unc.true_params(t)
        after = not t < unc.config.step_time_s
        got = self._step_params.get(after)
        if got is None:
            got = self._step_params[after] = unc.true_params(t)
        return got

    def sensor_frame(self, ref) -> dict:
        """HIL_SENSOR_FRAME fields from the parts' models at the current time."""
        w, plant = self.world, self.plant
        pr, vr, ar = ref
        s = plant.body
        if self.ideal_sensors:                   # the paper profile's sensors (World.sensor_frame's)
            sensors = w._sensors
            acc, gyro, heading = sensors.imu(plant.acc_world, s[2], s[5])
            return {"time_us": int(round(w._k * w.dt * 1e6)) & 0xFFFFFFFF, "desired_pos": pr, "desired_vel": vr,
                    "desired_acc": ar, "enc": sensors.encoders(plant.psi), "acc": acc, "gyro_z": gyro,
                    "heading": heading, "battery_mv": self.battery_mv()}
        acc, gyro, heading = self.imu.sample(plant.acc_world, s[2], s[5])
        return {"time_us": int(round(w._k * w.dt * 1e6)) & 0xFFFFFFFF, "desired_pos": pr, "desired_vel": vr, "desired_acc": ar,
                "enc": self.encoders.read(plant.psi), "acc": acc, "gyro_z": gyro, "heading": heading,
                "battery_mv": self.battery_mv()}

    def battery_mv(self) -> int:
        """The battery's terminal voltage as the board measures it (mV, uint16; the last substep's sag)."""
        return max(1, min(65535, int(round(self.plant.v_bus * 1000.0))))

    def ranges(self) -> list[int]:
        """The rangers' latest delivered readings (the paper profile's rangers with the sensors switched off)."""
        if self.ideal_sensors:
            w = self.world
            return w._sensors.ranges(self.plant.state10()[:3], w.scenario.arena)
        return self.rangers.ranges()

    def metrics(self) -> dict:
        """The robot profile's extra run figures."""
        p = self.plant
        from .robot_ideal import ideal_text
        return {"profile": "robot", "ideal": ideal_text(self.ideal), "saturation_s": self.saturation_s, "current_limit_s": p.current_limit_s,
                "driver_peak_w": p.driver_peak_w,
                "slip_time_s": p.slip_time_s, "slip_m": p.slip_dist_m, "electrical_energy_j": p.energy_j,
                "battery_v_final": p.v_bus, "battery_soc_used": self.prof.battery.soc_start - p.soc,
                "logic_battery_v_final": self.logic_v, "brownout_s": self.brownout_s,
                "encoder_edges_lost": self.encoders.lost, "ranger_timeouts": self.rangers.timeouts,
                "heading_drift_deg": math.degrees(self.imu.drift),
                **({k: None for k in ELECTRICAL_METRICS} if self.torque_source else {}),
                **({k: None for k in SENSOR_METRICS} if self.ideal_sensors else {})}
