"""Named scenarios: rect (paper Table 2), triangle (Table 4) and field (5 m x 5 m arena with walls)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Optional

from .errors import ScenarioError
from .trajectory import Trajectory, TrajectoryConfig

RECT_WAYPOINTS = ((1, 5), (10, 5), (20, 5), (30, 5), (40, 5), (50, 5), (60, 5), (70, 5), (80, 5), (90, 5),
                  (100, 5), (100, 15), (100, 25), (100, 35), (90, 35), (80, 35), (70, 35), (60, 35), (50, 35),
                  (40, 35), (30, 35), (20, 35), (10, 35), (1, 35), (1, 25), (1, 15), (1, 5))
TRIANGLE_WAYPOINTS = ((0, 10), (10, 20), (20, 30), (30, 40), (40, 50), (50, 60), (60, 50), (70, 40), (80, 30),
                      (90, 20), (100, 10), (110, 20), (120, 30), (130, 40), (140, 50), (150, 60), (160, 50),
                      (170, 40), (180, 30), (190, 20), (200, 10))
# Field: start (1, 1), end (2.5, 2.5), heading constant 0; the corners bring a ranger 0.30-0.31 m
# from the x = 5, y = 0, y = 5 and x = 0 walls (inside GUARD_DIST = 0.35 m), so the guard acts.
FIELD_WAYPOINTS = ((1.0, 1.0), (4.3, 0.5), (4.3, 4.5), (0.7, 4.5), (0.7, 2.5), (2.5, 2.5))
FIELD_ARENA = (0.0, 0.0, 5.0, 5.0)


@dataclass(frozen=True)
class Scenario:
    """A desired path and its world: waypoints, trajectory options, arena walls, payload step."""

    name: str
    waypoints: tuple
    cruise_speed: float = 0.5
    accel_limit: float = 0.25
    yaw_rate: float = 0.5
    yaw_accel: float = 0.5
    heading_rule: str = "tangent"
    start_heading: float = 0.0
    end_hold_s: float = 2.0
    arena: Optional[tuple] = None            # (xmin, ymin, xmax, ymax) of the four walls, or None
    payload_kg: float = 3.0                  # used by variation "step"
    payload_time_frac: float = 0.5           # step time as a fraction of the motion time

    def __post_init__(self) -> None:
        if self.arena is not None and not (len(self.arena) == 4 and self.arena[0] < self.arena[2] and self.arena[1] < self.arena[3]):
            raise ScenarioError(f"arena {self.arena!r} must be (xmin, ymin, xmax, ymax) with min < max")
        if not 0.0 <= self.payload_time_frac <= 1.0:
            raise ScenarioError(f"payload_time_frac={self.payload_time_frac!r} must be in [0, 1]")

    def trajectory_config(self) -> TrajectoryConfig:
        """The TrajectoryConfig of this scenario."""
        return TrajectoryConfig(cruise_speed=self.cruise_speed, accel_limit=self.accel_limit, yaw_rate=self.yaw_rate,
                                yaw_accel=self.yaw_accel, heading_rule=self.heading_rule,
                                start_heading=self.start_heading, end_hold_s=self.end_hold_s)

    def trajectory(self) -> Trajectory:
        """Build the C2 desired trajectory."""
        return Trajectory(self.waypoints, self.trajectory_config())


_BUILTIN = {
    "rect": Scenario("rect", RECT_WAYPOINTS),
    "triangle": Scenario("triangle", TRIANGLE_WAYPOINTS),
    "field": Scenario("field", FIELD_WAYPOINTS, cruise_speed=0.3, accel_limit=0.2, heading_rule="constant",
                      arena=FIELD_ARENA),
}
NAMES = tuple(_BUILTIN)


def make(name: str, **overrides: Any) -> Scenario:
    """The named scenario with fields overridden; ScenarioError on an unknown name or field."""
    if name not in _BUILTIN:
        raise ScenarioError(f"unknown scenario {name!r}; valid scenarios: {', '.join(NAMES)}")
    fields = {f.name for f in dataclasses.fields(Scenario)} - {"name"}
    bad = [k for k in overrides if k not in fields]
    if bad:
        raise ScenarioError(f"unknown scenario option {bad[0]!r}; valid options: {', '.join(sorted(fields))}")
    return dataclasses.replace(_BUILTIN[name], **overrides)
