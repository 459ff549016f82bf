"""Exception classes of the plant package: each message names the problem and the fix."""


class PlantError(ValueError):
    """Base class for bad input to the plant simulator or the reference."""


class ParamError(PlantError):
    """An unknown parameter name or an out-of-range parameter value."""


class ScenarioError(PlantError):
    """An unknown scenario name or a bad scenario/trajectory option."""


class ConfigError(PlantError):
    """A bad WorldConfig / sensor / uncertainty option."""
