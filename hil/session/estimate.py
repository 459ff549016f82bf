"""The firmware's own view against the desired and the true pose: estimate figures of a session, from the
HIL_TELEMETRY it sent (est_pos at the telemetry rate, one every TELEM_DIV steps) and the world's pose log."""
from __future__ import annotations

import math
from typing import Sequence


def estimate_figures(telemetry: Sequence, world) -> dict:
    """rms_est_error_m (estimate - desired), rms_odometry_error_m and final_odometry_error_m (estimate - truth),
    rms_est_heading_error_deg (estimate - truth), est_samples; {} without telemetry. The same names as
    `hil sim --json` (plant.sim.estimate_metrics), there over every step, here over the telemetry samples."""
    e_est2 = e_odo2 = e_th2 = 0.0
    n = 0
    last = None
    dt = world.dt
    for msg in telemetry:
        k = int(round(msg.time_us * 1e-6 / dt))
        truth = world.pose_at(k)
        if truth is None:
            continue
        pr, _, _ = world.trajectory.sample(k * dt)
        ex, ey, eth = msg.est_pos
        e_est2 += (ex - pr[0]) ** 2 + (ey - pr[1]) ** 2
        last = math.hypot(ex - truth[0], ey - truth[1])
        e_odo2 += last * last
        e_th2 += math.remainder(eth - truth[2], 2.0 * math.pi) ** 2
        n += 1
    if n == 0:
        return {}
    return {"rms_est_error_m": math.sqrt(e_est2 / n), "rms_odometry_error_m": math.sqrt(e_odo2 / n),
            "final_odometry_error_m": last, "rms_est_heading_error_deg": math.degrees(math.sqrt(e_th2 / n)),
            "est_samples": n}
