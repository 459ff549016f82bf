"""The user-facing errors of the plant and the rig: each message names the problem and the fix.

``UserError`` is the one base both packages raise to people (the rig's HilError derives from it), so
there is one ConfigError for a bad setting wherever it is found, and the command line prints any of
them as one line with its exit code (2: could not run).
"""


class UserError(Exception):
    """A problem a person can fix: ``problem`` and the ``fix``, printed as one line; ``exit_code`` for the CLI."""

    exit_code = 2

    def __init__(self, problem: str, fix: str | None = None):
        problem = " ".join(str(problem).splitlines())     # one line, whatever the caller passed
        fix = " ".join(str(fix).splitlines()) if fix else fix
        super().__init__(problem if not fix else f"{problem}; {fix}")
        self.problem = problem
        self.fix = fix


class PlantError(UserError, ValueError):
    """Base class for bad input to the plant simulator or the reference."""


class ScenarioError(PlantError):
    """An unknown scenario name or a bad scenario/trajectory option."""


class ConfigError(PlantError):
    """A setting out of range or unknown: a WorldConfig option, a session setting, a command-line value.

    The one ConfigError of the project: the rig re-exports it from hil.errors."""


class ParamError(ConfigError):
    """An unknown parameter name or an out-of-range parameter value (a bad setting: a ConfigError)."""
