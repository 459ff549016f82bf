"""docs/robot.md's ideal-limit table: the field scenario's H2 and AH2 errors with each non-ideality switched alone
(plant.robot_ideal), from the ideal limit and from the robot as built. Usage: .venv/bin/python tools/ideal_table.py [SEED]

May import: plant and the standard library.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from plant.params import ControllerParams  # noqa: E402
from plant.robot_ideal import NONIDEALITIES, parse_ideal  # noqa: E402
from plant.sim import run_closed_loop  # noqa: E402
from plant.world import WorldConfig  # noqa: E402


def rows() -> list[tuple[str, str]]:
    """(--ideal value, label) of each row: all, all but each, each only, none."""
    return ([("all", "all")] + [(f"all,-{n}", f"all but {n}") for n in NONIDEALITIES]
            + [(n, f"{n} only") for n in NONIDEALITIES] + [("none", "none")])


def main(seed: int = 0) -> None:
    """Print the markdown table, one row as it is measured."""
    print("| ideal | H2 rms | AH2 rms | AH2/H2 | H2 final | AH2 final |")
    print("| --- | --- | --- | --- | --- | --- |")
    for spec, label in rows():
        m = {c: run_closed_loop(WorldConfig(scenario="field", controller=c, profile="robot", ideal=parse_ideal(spec),
                                            seed=seed), ControllerParams.from_toml()).metrics for c in ("h2", "ah2")}
        h, a = m["h2"], m["ah2"]
        print(f"| {label} | {h['rms_position_error_m']:.4f} | {a['rms_position_error_m']:.4f} | "
              f"{a['rms_position_error_m'] / h['rms_position_error_m']:.2f} | {h['final_position_error_m']:.4f} | "
              f"{a['final_position_error_m']:.4f} |", flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 0)
