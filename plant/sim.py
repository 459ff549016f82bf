"""Closed loop without a link: World + the float64 reference Pipeline, recording time series."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .params import ControllerParams
from .reference import Pipeline
from .world import World, WorldConfig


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
    """The controller params with CTRL_MODE and CTRL_RATE set from the WorldConfig."""
    mode = 1 if cfg.controller == "ah2" else 0
    return params.replace(CTRL_MODE=mode, CTRL_RATE=cfg.control_rate_hz, ENC_CPR=cfg.cpr)


def run_closed_loop(cfg: WorldConfig, controller_params: ControllerParams) -> SimResult:
    """Run World with the reference controller in the loop until done; SimResult with metrics and series."""
    wall0 = time.perf_counter()
    params = controller_params_for(cfg, controller_params)
    world = World(cfg, params.constants)
    pipe = Pipeline(params)
    pipe.reset(world.initial_pose())
    n = world.n_steps
    rows: list = []          # per step: t, pose(3), ref(3), est(3), torque(4), lambda_hat(3), true lambda(3), status
    append = rows.append
    for _ in range(n):
        rng = world.ranges_due()
        if rng is not None:
            pipe.set_ranges(rng["time_us"], rng["range_mm"])
        frame = world.sensor_frame()
        out = pipe.step(frame)
        s = world._s
        append((world.time_s, s[0], s[1], s[2], *frame["ref_pos"], *out.est_pos, *out.torque, *out.lambda_hat,
                *world._params.lam, out.status))
        world.advance(out.torque)
    a = np.array(rows, dtype=float).reshape(n, 21)
    pose, ref = a[:, 1:4], a[:, 4:7]
    err = pose - ref
    err[:, 2] = np.remainder(err[:, 2] + math.pi, 2 * math.pi) - math.pi
    metrics = world.metrics()
    metrics["wall_s"] = time.perf_counter() - wall0
    return SimResult(cfg, metrics, a[:, 0], pose, ref, a[:, 7:10], a[:, 10:14], a[:, 14:17], a[:, 17:20], err,
                     a[:, 20].astype(np.uint8))
