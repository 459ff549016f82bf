"""Stage 3, boundary guard: remove force toward a near wall and push back (PIPELINE.md stage 3)."""
from __future__ import annotations

import math
from typing import NamedTuple, Optional, Sequence

from ..params import ControllerParams


class GuardOutput(NamedTuple):
    """tau_bar after the guard, whether any ranger acted, whether ranges are stale."""

    tau_bar: tuple
    boundary: bool
    stale: bool


def ranges_age_s(now_us: int, ranges_time_us: int) -> float:
    """Age of the last ranges in seconds (uint32 time difference)."""
    return ((int(now_us) - int(ranges_time_us)) & 0xFFFFFFFF) * 1e-6


def apply(tb: Sequence[float], theta: float, range_mm: Optional[Sequence[int]], age_s: Optional[float],
          params: ControllerParams) -> GuardOutput:
    """Guard stage on tau_bar; range_mm None means no HIL_RANGES ever arrived (guard off, not stale)."""
    if range_mm is None:
        return GuardOutput(tuple(tb), False, False)
    if age_s is None or age_s > params.RANGE_TIMEOUT:
        return GuardOutput(tuple(tb), False, True)
    c = params.constants
    lo, no_echo, dist = c.RANGE_MIN_MM, c.RANGE_NO_ECHO, params.GUARD_DIST
    f0, f1 = float(tb[0]), float(tb[1])
    acted = False
    for i, mm in enumerate(range_mm):
        if not (lo <= mm < no_echo):
            continue
        d = mm / 1000.0
        if d >= dist:
            continue
        if not acted:
            cs, sn = math.cos(theta), math.sin(theta)
            acted = True
        b = c.RANGER_BEARING[i]
        cb, sb = math.cos(b), math.sin(b)
        u0, u1 = cs * cb - sn * sb, sn * cb + cs * sb
        push = f0 * u0 + f1 * u1
        if push > 0.0:
            f0 -= push * u0
            f1 -= push * u1
        k = params.GUARD_GAIN * (dist - d)
        f0 -= k * u0
        f1 -= k * u1
    return GuardOutput((f0, f1, float(tb[2])), acted, False)
