"""Closed loop without a link: World + the float64 reference Pipeline, recording time series."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .params import ControllerParams
from .reference import Pipeline
from .world import World, WorldConfig, effective_cpr, profile_params
from .wire import CONTROLLER_NAMES


@dataclass
class SimResult:
    """Metrics (incl. wall_s) and time series (numpy arrays, one row per control step)."""

    config: WorldConfig
    metrics: dict[str, Any]
    t: np.ndarray
    pose: np.ndarray          # (N, 3) true pose
    ref_pose: np.ndarray      # (N, 3)
    est_pose: np.ndarray      # (N, 3) estimator output
    torques: np.ndarray       # (N, 4) wheel torques applied (N.m)
    lambda_hat: np.ndarray    # (N, 3)
    true_lambda: np.ndarray   # (N, 3)
    errors: np.ndarray        # (N, 3) pose - ref_pose (heading wrapped)
    status: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.uint8))


def controller_params_for(cfg: WorldConfig, params: ControllerParams) -> ControllerParams:
    """The parameters the run's controller uses: ``params`` (params.toml's defaults, or a table of the caller's)
    under the profile's table (the robot's encoder counts, [profiles.NAME], the arena's walls), under the run's
    explicit ones (cfg.params: a spec's, --param), which win; CTRL_MODE and CTRL_RATE from the WorldConfig."""
    mode = CONTROLLER_NAMES[cfg.controller]
    return params.replace(**{"CTRL_MODE": mode, "CTRL_RATE": cfg.control_rate_hz, "ENC_CPR": effective_cpr(cfg),
                             **profile_params(cfg.profile, cfg.robot_toml, cfg.scenario, cfg.ideal), **cfg.params})


def run_closed_loop(cfg: WorldConfig, controller_params: ControllerParams) -> SimResult:
    """Run World with the reference controller in the loop until done; SimResult with metrics and series."""
    wall0 = time.perf_counter()
    params = controller_params_for(cfg, controller_params)
    world = World(cfg, params.constants)
    pipe = Pipeline(params)
    pipe.reset(world.initial_pose())
    n = world.n_steps
    # per step: t, true state, ref pose, est pose, torque, lambda_hat, true lambda, status (one list each:
    # appending references to immutable per-step objects is the cheapest record; arrays are built at the end)
    ts, states, refs, ests, torques, lams, true_lams, statuses = [], [], [], [], [], [], [], []
    ranges_due, sensor_frame, advance, actuate = world.ranges_due, world.sensor_frame, world.advance, world.actuate
    robot = world.profile is not None          # the firmware's duties drive the motors
    step, set_ranges = pipe.step_torque, pipe.set_ranges
    dt = world.dt
    params_obj, true_lam = None, None
    for k in range(n):
        rng = ranges_due()
        if rng is not None:
            set_ranges(rng["time_us"], rng["range_mm"])
        frame = sensor_frame()
        torque, status = step(frame)
        ts.append(k * dt)
        states.append(world._s)
        refs.append(frame["desired_pos"])
        ests.append(pipe.est.pos)
        torques.append(torque)
        lams.append(pipe.lambda_hat)
        if world._params is not params_obj:
            params_obj = world._params
            true_lam = params_obj.lam
        true_lams.append(true_lam)
        statuses.append(status)
        if robot:
            actuate(torque, pipe.duty)
        else:
            advance(torque)
    pose = np.array(states, dtype=float).reshape(n, 10)[:, 0:3]
    ref = np.array(refs, dtype=float).reshape(n, 3)
    err = pose - ref
    err[:, 2] = np.remainder(err[:, 2] + math.pi, 2 * math.pi) - math.pi
    metrics = world.metrics()
    est = np.array(ests, dtype=float).reshape(n, 3)
    metrics.update(estimate_metrics(pose, ref, est))
    if n:
        lam = np.array(lams, dtype=float).reshape(n, 3)
        metrics["lambda_hat_final"] = [float(v) for v in lam[-1]]
        metrics["lambda_hat_peak"] = [float(v) for v in np.max(np.abs(lam), axis=0)]   # windup shows here
        metrics["lambda_true_final"] = [float(v) for v in true_lams[-1]]
    metrics["wall_s"] = time.perf_counter() - wall0
    return SimResult(cfg, metrics, np.array(ts, dtype=float), pose, ref, est,
                     np.array(torques, dtype=float).reshape(n, 4), np.array(lams, dtype=float).reshape(n, 3),
                     np.array(true_lams, dtype=float).reshape(n, 3), err, np.array(statuses, dtype=np.uint8))


def estimate_metrics(pose: np.ndarray, ref: np.ndarray, est: np.ndarray) -> dict[str, float]:
    """What the controller believes against what happened: the estimated error (estimate - desired) and
    the odometry error (estimate - truth), RMS and final, in m; the estimate's heading error in deg."""
    if len(pose) == 0:
        return {}
    e_est = np.hypot(est[:, 0] - ref[:, 0], est[:, 1] - ref[:, 1])
    e_odo = np.hypot(est[:, 0] - pose[:, 0], est[:, 1] - pose[:, 1])
    dth = np.remainder(est[:, 2] - pose[:, 2] + math.pi, 2 * math.pi) - math.pi
    return {"rms_est_error_m": float(np.sqrt(np.mean(e_est ** 2))), "rms_odometry_error_m": float(np.sqrt(np.mean(e_odo ** 2))),
            "final_odometry_error_m": float(e_odo[-1]), "rms_est_heading_error_deg": float(np.degrees(np.sqrt(np.mean(dth ** 2))))}
