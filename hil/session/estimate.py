"""The firmware's own view against the desired and the true pose: estimate figures of a session, from the
HIL_TELEMETRY it sent (est_pos at the telemetry rate, one every TELEM_DIV steps) and the world's pose log."""
from __future__ import annotations

import math
from typing import Sequence


class EstimateFigures:
    """estimate_figures accumulated as each HIL_TELEMETRY arrives (the world keeps only its recent poses)."""

    def __init__(self, world) -> None:
        self.world = world
        self.e_est2 = self.e_odo2 = self.e_th2 = 0.0
        self.n = 0
        self.last = None

    def add(self, msg) -> None:
        world = self.world
        k = int(round(msg.time_us * 1e-6 / world.dt))
        truth = world.pose_at(k)
        if truth is None:
            return
        pr, _, _ = world.trajectory.sample(k * world.dt)
        ex, ey, eth = msg.est_pos
        self.e_est2 += (ex - pr[0]) ** 2 + (ey - pr[1]) ** 2
        self.last = math.hypot(ex - truth[0], ey - truth[1])
        self.e_odo2 += self.last * self.last
        self.e_th2 += math.remainder(eth - truth[2], 2.0 * math.pi) ** 2
        self.n += 1

    def figures(self) -> dict:
        n = self.n
        if n == 0:
            return {}
        return {"rms_est_error_m": math.sqrt(self.e_est2 / n), "rms_odometry_error_m": math.sqrt(self.e_odo2 / n),
                "final_odometry_error_m": self.last,
                "rms_est_heading_error_deg": math.degrees(math.sqrt(self.e_th2 / n)), "est_samples": n}


def estimate_figures(telemetry: Sequence, world) -> dict:
    """rms_est_error_m (estimate - desired), rms_odometry_error_m and final_odometry_error_m (estimate - truth),
    rms_est_heading_error_deg (estimate - truth), est_samples; {} without telemetry. The same names as
    `hil sim --json` (plant.sim.estimate_metrics), there over every step, here over the telemetry samples."""
    acc = getattr(telemetry, "estimate", None)
    if acc is not None:                 # a session's log: accumulated as the messages came
        return acc.figures()
    acc = EstimateFigures(world)
    for msg in telemetry:
        acc.add(msg)
    return acc.figures()
