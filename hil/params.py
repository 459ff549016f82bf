"""The controller's parameters for the rig: plant.params.ParamTable (the one table and its one contract:
errors are ConfigErrors, exit 2, naming the fix), --param assignments, the link's baud and clock.

Read from ``firmware/params.toml``, the one place parameters live; the firmware
build generates its C table from the same file.
"""

from __future__ import annotations

from plant.params import ParamSpec, ParamTable, param_table  # noqa: F401 (the one table, re-exported for the rig)

from .errors import ConfigError

__all__ = ["ParamSpec", "ParamTable", "param_table", "parse_assignments", "link_defaults", "DEFAULT_BAUD", "F_CPU_HZ"]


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


def link_defaults() -> tuple[int, int]:
    """(BAUD, F_CPU_HZ) of params.toml [constants]: the default link baud and the board's clock."""
    table = param_table()
    return int(table.constant("BAUD")), int(table.constant("F_CPU_HZ"))


DEFAULT_BAUD, F_CPU_HZ = link_defaults()
