"""Facts live in one place and everything else is generated from it or reads it: a hand copy fails here.

params.toml holds the parameters and the board's constants (F_CPU_HZ, BAUD): one ParamTable reads it, the
firmware build takes its clock and baud from it; hil/tolerances.toml holds the cycle and SRAM budgets: the
benchmarks and the firmware build read them; pinmap.toml holds the robot board's pins: pins.h is generated
from it at build time, and no header of it is committed.
"""
import ast
import sys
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


def _make_n(tmp_path, target: str, **overrides) -> str:
    """What ``make -C firmware -n TARGET`` would run (nothing is built), with make variables overridden."""
    import subprocess

    args = ["make", "-C", str(ROOT / "firmware"), f"BUILD={tmp_path / 'build'}", f"PYTHON={sys.executable}", "-n",
            target, *(f"{k}={v}" for k, v in overrides.items())]
    done = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout


def _copy_with(tmp_path, src: Path, old: str, new: str) -> Path:
    text = src.read_text()
    assert text.count(old) == 1, f"{src.name}: '{old}' is not one line"
    out = tmp_path / src.name
    out.write_text(text.replace(old, new))
    return out


def test_the_firmware_build_takes_clock_baud_and_sram_budget_from_their_files(tmp_path):
    from plant.params import param_table

    c = param_table().constants
    assert f"-DF_CPU={c['F_CPU_HZ']}UL -DBAUD={c['BAUD']}UL" in _make_n(tmp_path, "avr")
    params = _copy_with(tmp_path, ROOT / "firmware" / "params.toml", f"F_CPU_HZ = {c['F_CPU_HZ']}\n", "F_CPU_HZ = 8000000\n")
    params.write_text(params.read_text().replace(f"\nBAUD = {c['BAUD']} ", "\nBAUD = 250000 "))
    assert "-DF_CPU=8000000UL -DBAUD=250000UL" in _make_n(tmp_path, "avr", PARAMS=params)
    tol = _copy_with(tmp_path, ROOT / "hil" / "tolerances.toml", "sram_static_bytes = 4096\n", "sram_static_bytes = 1000\n")
    assert "s>1000" in _make_n(tmp_path, "sizes", TOLERANCES=tol) and "s>4096" in _make_n(tmp_path, "sizes")


def _int_literals(path: Path) -> set:
    return {n.value for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.Constant)
            and isinstance(n.value, int) and not isinstance(n.value, bool)}


def test_no_second_literal_of_a_budget_or_the_clock():
    from hil.bench import budget, runner
    from hil.check.tolerances import Tolerances

    tol = Tolerances.load()
    step, loop = tol.budget(100.0)
    res = tol.data["resources"]
    assert (budget.STEP_BUDGET, budget.LOOP_BUDGET) == (step, loop)
    assert (runner.SRAM_STATIC_BUDGET, runner.FLASH_USABLE) == (res["sram_static_bytes"], res["flash_bytes"])
    facts = {int(step), int(loop), res["sram_static_bytes"], res["flash_bytes"]}
    for rel in ("hil/bench/budget.py", "hil/bench/runner.py"):
        assert not facts & _int_literals(ROOT / rel), f"{rel} copies a budget of hil/tolerances.toml"
    make = (ROOT / "firmware" / "Makefile").read_text()
    for copy in ("16000000", "-DBAUD=5", str(res["sram_static_bytes"]), "sed "):
        assert copy not in make, f"firmware/Makefile copies {copy!r} (params.toml / tolerances.toml hold it)"
