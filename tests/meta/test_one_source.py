"""Facts live in one place and everything else is generated from it or reads it: a hand copy fails here.

params.toml holds the parameters and the board's constants (F_CPU_HZ, BAUD): one ParamTable reads it, the
firmware build takes its clock and baud from it; hil/tolerances.toml holds the cycle and SRAM budgets: the
benchmarks and the firmware build read them; pinmap.toml holds the robot board's pins: pins.h is generated
from it at build time, and no header of it is committed.
"""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _classes(name: str) -> list[str]:
    out = []
    for path in sorted([*ROOT.glob("hil/**/*.py"), *ROOT.glob("plant/**/*.py"), *ROOT.glob("tools/*.py")]):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and node.name == name:
                out.append(str(path.relative_to(ROOT)))
    return out


def test_one_param_table_with_one_contract():
    import hil.params
    import plant.params
    from hil.errors import ConfigError
    from plant.errors import ParamError

    assert _classes("ParamTable") == ["plant/params.py"]
    assert hil.params.ParamTable is plant.params.ParamTable
    table = hil.params.ParamTable.load()
    for bad in (lambda: table["NOPE"], lambda: table.check("BETA", 1e9)):
        try:
            bad()
        except ParamError as exc:                        # the rig's ConfigError (exit 2) with a fix named
            assert isinstance(exc, ConfigError) and exc.exit_code == 2 and exc.fix
        else:
            raise AssertionError("a bad parameter passed")
