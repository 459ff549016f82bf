"""The controller's parameter table as the rig sees it (names, ranges, constants).

Read from ``firmware/params.toml``, the one place parameters live; the firmware
build generates its C table from the same file.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from plant.params import PARAMS_TOML, ParamSpec, param_specs

from .errors import ConfigError


@dataclass(frozen=True)
class ParamTable:
    """All parameters by name, plus the shared compile-time constants."""

    specs: dict[str, ParamSpec]
    constants: dict

    @classmethod
    def load(cls, path: Path = PARAMS_TOML) -> "ParamTable":
        """Read through plant.params, the one parser of params.toml."""
        with open(path, "rb") as fh:
            constants = dict(tomllib.load(fh).get("constants", {}))
        return cls(param_specs(path), constants)

    def __getitem__(self, name: str) -> ParamSpec:
        try:
            return self.specs[name]
        except KeyError:
            raise ConfigError(f"unknown parameter '{name}'",
                              f"known ones: {', '.join(self.specs)}") from None

    def check(self, name: str, value: float) -> None:
        spec = self[name]
        if not spec.min <= float(value) <= spec.max:
            raise ConfigError(f"parameter {name}={value} is out of range",
                              f"give a value in [{spec.min:g}, {spec.max:g}] {spec.unit}".rstrip())

    def defaults(self) -> dict[str, float]:
        return {n: s.default for n, s in self.specs.items()}


def parse_assignments(items: list[str] | None, table: ParamTable) -> dict[str, float]:
    """``["BETA=0.3", ...]`` from the command line, checked against the table."""
    out: dict[str, float] = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        if not sep:
            raise ConfigError(f"--param '{item}' is not NAME=VALUE", "write e.g. --param BETA=0.3")
        try:
            number = float(value)
        except ValueError:
            raise ConfigError(f"--param {name}: '{value}' is not a number", "write e.g. --param BETA=0.3") from None
        table.check(name.strip(), number)
        out[name.strip()] = number
    return out
