"""The run settings: every choice list, default, range and unit in one place, so `hil run`, `hil sim`,
`hil campaign`, SessionConfig, campaign specs and the pytest plugin agree on them.

Precedence of a controller parameter (stated here once; tests/hil/test_settings.py tests it):

    built-in default (firmware/params.toml) < profile table ([profiles.NAME], the robot's encoder and walls)
        < spec or config file (a campaign spec's [campaign.params]) < explicit argument (--param, params=)

A run setting (profile, scenario, ...) is the built-in default below unless a spec or an argument gives it.
docs/settings.md is generated from this module (`python -m hil.settings --markdown`).
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional

from plant.profiles import PROFILES
from plant.scenarios import NAMES as SCENARIOS
from plant.uncertainty import VARIATIONS
from plant.wire import CONTROLLER_NAMES

from .errors import ConfigError
from .params import DEFAULT_BAUD, F_CPU_HZ, ParamTable

CONTROLLERS = tuple(CONTROLLER_NAMES)      # h2, ah2: the dialect's HIL_CONTROLLER
COMPARED = ("h2", "ah2")                  # what `hil sim` and a campaign run when no controller is named
UNCERTAINTY_MAX = 0.9                     # beyond it the true mass offset leaves the controller's model behind
MAX_DURATION_S = 1e6                      # 11.6 days of plant time: beyond it a typo, not a session
SEED_MAX = 2**32 - 1                      # the plant's and the faults' generators take 32-bit seeds
UBRR_MAX = 4095                           # the ATmega2560's 12-bit baud register


@dataclass(frozen=True)
class Setting:
    """One run setting: its SessionConfig field, option, default, unit, choices or range, and help."""

    field: str                     # the SessionConfig field (campaign axes use the same names)
    flag: str                      # the command-line option
    default: Any
    help: str
    unit: str = ""
    choices: tuple = ()
    low: Optional[float] = None
    high: Optional[float] = None
    parse: Callable[[str], Any] = str

    @property
    def dest(self) -> str:
        """The argparse attribute of the option (--robot-toml -> robot_toml)."""
        return self.flag.lstrip("-").replace("-", "_")

    def check(self, value: Any) -> Any:
        """The value if it is allowed, else ConfigError saying what to give (one line, exit 2)."""
        CHECKS.get(self.field, _check_generic)(self, value)
        return value

    def from_text(self, text: str) -> Any:
        """A command-line value as its type (argparse reports a non-number in one line); whether it is allowed
        is checked where every caller's value is, by check() (SessionConfig, CampaignSpec, `hil sim`)."""
        try:
            return self.parse(text)
        except ValueError as exc:
            if "must be" in str(exc):
                raise argparse.ArgumentTypeError(str(exc)) from None
            kind = {"float": "number", "int": "whole number", "positive_float": "positive number"}.get(
                self.parse.__name__, self.parse.__name__)
            raise argparse.ArgumentTypeError(f"{text!r} is not a {kind}") from None

    def allowed(self) -> str:
        """What the setting accepts, as the defaults table says it."""
        if self.field in ALLOWED_TEXT:
            return ALLOWED_TEXT[self.field]()
        if self.choices:
            return ", ".join(self.choices)
        if self.low is not None:
            return f"{self.low:g} to {self.high:g}" if self.high is not None else f"> {self.low:g}"
        return ""

    def shown_default(self) -> str:
        return DEFAULT_TEXT.get(self.field, "" if self.default is None else f"{self.default:g}"
                                if isinstance(self.default, float) else str(self.default))


def positive_float(text: str) -> float:
    """A number > 0 (a rate or a duration), else ValueError: argparse names the option."""
    value = float(text)
    if not value > 0:
        raise ValueError(f"{text} must be positive")
    return value


def _check_generic(s: Setting, value: Any) -> None:
    if s.choices and value not in s.choices:
        raise ConfigError(f"unknown {s.field} {value!r}", f"choose one of {', '.join(s.choices)}")


def finite_positive(value, flag: str, unit: str, upper: float | None = None) -> None:
    """A positive finite number (at most ``upper``), else ConfigError naming ``flag``."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0
    if not ok or (upper is not None and value > upper):
        limit = f" up to {upper:g}" if upper is not None else ""
        raise ConfigError(f"{flag} {value!r} is not a positive finite number{limit}", f"give {unit}, e.g. {flag} 5")


def _check_uncertainty(s: Setting, value) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and s.low <= value <= s.high
    if not ok:
        raise ConfigError(f"--uncertainty {value!r} is out of range",
                          f"give a fraction in [{s.low:g}, {s.high:g}], e.g. 0.2")


def _check_rate(s: Setting, value) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and s.low <= value <= s.high
    if not ok:
        raise ConfigError(f"--rate {value!r} Hz is out of range", f"give {s.low:g} to {s.high:g} Hz")


def _check_baud(s: Setting, baud) -> None:
    """Only a baud the firmware's UART runs at exactly (U2X, 12-bit UBRR), as its build asserts."""
    ok = isinstance(baud, int) and not isinstance(baud, bool) and baud > 0
    divisor = F_CPU_HZ // (8 * baud) if ok else 0
    if not divisor or F_CPU_HZ % (8 * baud) or not 0 <= divisor - 1 <= UBRR_MAX:
        raise ConfigError(f"--baud {baud!r} is not a rate the firmware's UART runs at exactly at {F_CPU_HZ / 1e6:g} MHz",
                          "use 250000, 500000 (the default build) or 1000000 (build with make BAUD=...)")


def _check_duration(s: Setting, value) -> None:
    if value is not None:
        finite_positive(value, "--duration", "seconds of simulated time", MAX_DURATION_S)


def _check_seed(s: Setting, value) -> None:
    if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value <= SEED_MAX:
        raise ConfigError(f"--seed {value!r} is not a whole number in [0, {SEED_MAX}]", "give e.g. --seed 1")


def _check_params(s: Setting, values) -> None:
    table = ParamTable.load()
    for name, value in dict(values).items():
        table.check(name, value)


def _check_path(s: Setting, value) -> None:
    """--robot-toml: checked for being readable where the profile is known (SessionConfig, hil sim)."""


CHECKS = {"uncertainty": _check_uncertainty, "rate_hz": _check_rate, "baud": _check_baud,
          "duration_s": _check_duration, "seed": _check_seed, "params": _check_params, "robot_toml": _check_path}


def _rate_range() -> tuple[float, float, float]:
    spec = ParamTable.load()["CTRL_RATE"]
    return spec.default, spec.min, spec.max


_RATE, _RATE_MIN, _RATE_MAX = _rate_range()

SETTINGS: tuple[Setting, ...] = (
    Setting("profile", "--profile", "robot", choices=PROFILES,
            help="plant profile: robot (Table 6's motors, drivers, battery, slipping wheels and parts' sensors; the "
                 "board gets params.toml [profiles.robot]) or paper (the ideal robot of the paper's simulations)"),
    Setting("scenario", "--scenario", "field", choices=SCENARIOS,
            help="desired path: field (the arena whose walls the robot's rangers see, which bounds its dead "
                 "reckoning), rect (the paper's rectangle) or triangle; on the open-floor rect and triangle the "
                 "robot profile drifts from its path over a long run"),
    Setting("controller", "--controller", "ah2", choices=CONTROLLERS,
            help="h2 (fixed gains) or ah2 (adaptive H2, the paper's law)"),
    Setting("uncertainty", "--uncertainty", 0.2, unit="fraction", low=0.0, high=UNCERTAINTY_MAX, parse=float,
            help="parameter offset of the true robot from nominal, on m_p, l and I_p"),
    Setting("variation", "--variation", "const", choices=VARIATIONS,
            help="how the true parameters differ from nominal over the run"),
    Setting("rate_hz", "--rate", _RATE, unit="Hz", low=_RATE_MIN, high=_RATE_MAX, parse=positive_float,
            help="control rate (params.toml CTRL_RATE's range)"),
    Setting("baud", "--baud", DEFAULT_BAUD, unit="bit/s", parse=int,
            help="link baud rate, one the UART runs at exactly at F_CPU (params.toml BAUD)"),
    Setting("duration_s", "--duration", None, unit="s", low=0.0, high=MAX_DURATION_S, parse=positive_float,
            help="simulated seconds"),
    Setting("seed", "--seed", 1, low=0, high=SEED_MAX, parse=int,
            help="seed of the sensor noise, the parameter variation and the faults"),
    Setting("params", "--param", (), unit="NAME=VALUE",
            help="set a controller parameter of firmware/params.toml over the profile's table (repeatable)"),
    Setting("robot_toml", "--robot-toml", None, unit="file", parse=Path,
            help="the robot profile's parameters (copy plant/robot.toml to change values)"),
)
DEFAULT_TEXT = {"duration_s": "the whole trajectory", "params": "params.toml, under the profile's table",
                "robot_toml": "plant/robot.toml"}
ALLOWED_TEXT = {"duration_s": lambda: f"> 0, at most {MAX_DURATION_S:g}", "seed": lambda: f"0 to {SEED_MAX}",
                "baud": lambda: ", ".join(str(b) for b in exact_bauds()) + " (exact at F_CPU)",
                "params": lambda: "a [[param]] name, inside its range", "robot_toml": lambda: "a copy of plant/robot.toml"}
BY_FIELD = {s.field: s for s in SETTINGS}
GRID_AXES = ("scenario", "controller", "profile", "uncertainty", "variation", "duration_s")   # campaign axes


def exact_bauds() -> list[int]:
    """The fastest bauds the firmware's UART runs at exactly at F_CPU (U2X: F_CPU / (8 (UBRR + 1)))."""
    return sorted({F_CPU_HZ // (8 * n) for n in (1, 2, 4, 8) if F_CPU_HZ % (8 * n) == 0})


def setting(field: str) -> Setting:
    return BY_FIELD[field]


def default(field: str) -> Any:
    """The one built-in default of a setting (what every command, SessionConfig and spec start from)."""
    return BY_FIELD[field].default


def check(field: str, value: Any) -> Any:
    """A setting's value, checked (ConfigError naming the option and what to give)."""
    return BY_FIELD[field].check(value)


def check_run(**values: Any) -> None:
    """Check every setting given (field=value), in the table's order."""
    for s in SETTINGS:
        if s.field in values:
            s.check(values[s.field])


def add_run_arguments(p: argparse.ArgumentParser, fields: tuple = tuple(BY_FIELD), grid: bool = False,
                      controllers: tuple = CONTROLLERS, controller_default: Any = None) -> None:
    """The shared option group of `hil run`, `hil sim` and `hil campaign run`, built from SETTINGS. The values
    are checked by check() where the command builds its configuration, so a bad one reads the same on the
    command line as from SessionConfig or a spec.

    grid: campaign axes (comma-separated values, default None: the spec's axis, else the built-in default).
    controllers / controller_default: `hil sim` also takes `both` (the default there: it compares them)."""
    g = p.add_argument_group("run settings (defaults and ranges: docs/settings.md)")
    for s in SETTINGS:
        if s.field not in fields:
            continue
        shown = s.shown_default() if s.field != "controller" or controller_default is None else controller_default
        where = f" [{s.allowed()}{' ' + s.unit if s.unit and s.low is not None else ''}]" if s.allowed() else ""
        if grid and s.field == "params":
            g.add_argument(s.flag, dest=s.dest, action="append", default=[], metavar="NAME=V[,V...]",
                           help=f"{s.help}; comma-separated values make an axis (over the spec's values)")
        elif grid:
            axis = s.field in GRID_AXES
            g.add_argument(s.flag, dest=s.dest, default=None, metavar="V[,V...]" if axis else None,
                           type=None if axis else s.from_text,
                           help=f"{s.help}{where}" + ("; comma-separated values make an axis " if axis else " ")
                                + f"(default: the spec's, else {shown})")
        elif s.field == "params":
            g.add_argument(s.flag, dest=s.dest, action="append", default=[], metavar="NAME=VALUE", help=s.help)
        elif s.choices:
            choices = controllers if s.field == "controller" else s.choices
            g.add_argument(s.flag, dest=s.dest, default=controller_default if s.field == "controller" and
                           controller_default is not None else s.default, metavar="{" + ",".join(choices) + "}",
                           help=f"{s.help} (default {shown})")
        else:
            g.add_argument(s.flag, dest=s.dest, type=s.from_text, default=s.default,
                           metavar="FILE" if s.field == "robot_toml" else None, help=f"{s.help}{where} (default {shown})")


def defaults_markdown() -> str:
    """The defaults table of docs/settings.md (tests/hil/test_settings.py checks the file matches)."""
    lines = ["# Run settings", "",
             "Generated by `python -m hil.settings --markdown > docs/settings.md` from `hil/settings.py`, the one",
             "place these live: `hil run`, `hil sim` and `hil campaign run` build their options from it, and",
             "`SessionConfig`, campaign specs and the pytest plugin take their defaults and checks from it.", "",
             "| setting | option | default | allowed | unit |", "|---|---|---|---|---|"]
    for s in SETTINGS:
        lines.append(f"| {s.field} | `{s.flag}` | {s.shown_default()} | {s.allowed()} | {s.unit} |")
    lines += ["", f"`hil sim` and a campaign with no controller named run both ({', '.join(COMPARED)}): their job "
                  "is the comparison. `plant.world.WorldConfig`, the plant library's own constructor, keeps its",
              "defaults (the paper profile on rect, seed 0) for the plant's tests; `hil sim`, campaigns and",
              "`SessionConfig.world_config()` give it every setting explicitly.", "",
              "## Precedence", "",
              "A controller parameter takes, lowest first: the built-in default (`firmware/params.toml`), the",
              "profile's table (`[profiles.NAME]`, with the robot's encoder counts and the field's walls), the spec",
              "or config file (a campaign spec's `[campaign.params]`), then an explicit argument (`--param`,",
              "`params=`). A run setting is its built-in default unless a spec or an argument gives it; on",
              "`hil campaign run` an option replaces the spec's axis. A recording's metadata and a campaign row",
              "state the values after this, the ones that ran.", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    if sys.argv[1:] != ["--markdown"]:
        sys.exit("usage: python -m hil.settings --markdown")
    sys.stdout.write(defaults_markdown())
