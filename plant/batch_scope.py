"""What the batched kernel (plant.batch) models, and so may run: the paper profile, with the controller features
it transcribes. Anything else (the robot profile's motors and sensors; a parameter switching on a stage the
kernel does not transcribe) takes the one-at-a-time loop, plant.sim.run_closed_loop. Light on purpose (no
numba): campaign drivers ask it before choosing a loop."""
from __future__ import annotations

from typing import Mapping, Optional

# parameters the kernel transcribes only at these values (their stages are not in the kernel)
MODELLED_AT = {"LAM_PROJECT": 0.0,       # Lambda_hat's projection onto physical bounds (anti-windup)
               "HEAD_TAU": 0.0,          # the estimator's heading filter (gyro + AHRS heading), off
               "HEAD_LATENCY": 0.0,      # its latency compensation, off
               "WALL_GAIN": 0.0}         # the estimator's correction from the rangers against known walls, off


def outside_scope(profile: str, params: Mapping[str, float]) -> Optional[str]:
    """Why the kernel cannot run this configuration (None when it can): the profile, or the first parameter
    set to a value whose stage the kernel does not transcribe."""
    if profile != "paper":
        return f"profile {profile} (the batched kernel models the paper profile only)"
    for name, value in sorted(params.items()):
        if name in MODELLED_AT and float(value) != MODELLED_AT[name]:
            return f"{name}={value:g} (the batched kernel models {name}={MODELLED_AT[name]:g} only)"
    return None
