"""Float64 reference of the firmware control pipeline (firmware/PIPELINE.md), stage by stage.

May import: plant's base modules (params, wire, errors), plant.sensors (wrap_pi), plant.profiles (the
motor and driver tables) and numpy; it mirrors the firmware, so never plant.world or plant.sim.
"""
from ..params import ControllerParams
from .pipeline import Pipeline, StepOutput, STATUS_ACTIVE, STATUS_LINK_LOSS, STATUS_BOUNDARY, \
    STATUS_SATURATED, STATUS_OVERRUN, STATUS_RANGES_STALE

__all__ = ["ControllerParams", "Pipeline", "StepOutput", "STATUS_ACTIVE", "STATUS_LINK_LOSS", "STATUS_BOUNDARY",
           "STATUS_SATURATED", "STATUS_OVERRUN", "STATUS_RANGES_STALE"]
