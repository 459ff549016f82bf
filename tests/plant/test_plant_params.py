"""Parameters: params.toml is read, overrides are range-checked, unknown names are refused."""
import math

import pytest

from plant.errors import ParamError
from plant.params import ControllerParams, HilConstants, RobotParams, param_specs


def test_defaults_come_from_toml():
    specs = param_specs()
    cp = ControllerParams.from_toml()
    assert cp.BETA == specs["BETA"].default
    assert cp.CTRL_MODE in (0, 1) and isinstance(cp.CTRL_MODE, int)
    assert cp.lever == pytest.approx(math.sqrt(2) * 0.25)
    assert cp.constants.RANGER_CONE_DEG == 15.0


def test_unknown_name_and_out_of_range_raise_clear_errors():
    with pytest.raises(ParamError, match="unknown controller parameter 'BETTA'"):
        ControllerParams.from_toml(BETTA=1.0)
    with pytest.raises(ParamError, match=r"BETA=100.0 out of range"):
        ControllerParams.from_toml(BETA=100.0)
    with pytest.raises(ParamError, match="out of range"):
        ControllerParams.from_toml().replace(TAU_MAX=-1)


def test_robot_params_table1_and_validation():
    p = RobotParams()
    assert p.M0 == pytest.approx(4 * (0.35 + 6.25e-4 / 0.05 ** 2))
    assert p.J0 == pytest.approx(8 * 0.6 * 0.0625 * 0.5)
    assert p.lam[2] == pytest.approx(0.032 + 2 * 3.1 * 0.02 ** 2)
    with pytest.raises(ParamError, match="m_p"):
        RobotParams(m_p=-1)


def test_lam0_matches_table1():
    cp, p = ControllerParams.from_toml(), RobotParams()
    assert cp.lam0 == pytest.approx(p.lam, rel=1e-4)
    assert HilConstants.from_toml().RANGER_X[0] == 0.40


def test_params_toml_has_one_parser():
    """Only plant/params.py parses params.toml; the rig and the header generator call its loader."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    parsers = []
    for path in [*root.glob("hil/**/*.py"), *root.glob("plant/**/*.py"), *root.glob("tools/**/*.py")]:
        text = path.read_text()
        calls = [node for node in ast.walk(ast.parse(text))
                 if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                 and isinstance(node.func.value, ast.Name) and node.func.value.id == "tomllib"]
        # a file that parses TOML and names params.toml outside what it reads with the one loader: the
        # firmware's Makefile variables (tools/gen_params.py make-vars) parse hil/tolerances.toml, and take
        # params.toml's constants through plant.params' loader
        others = [c for c in calls if not any(isinstance(n, ast.Name) and "tolerances" in n.id for n in ast.walk(c))
                  and not _reads_tolerances(text, c)]
        if others and ("params.toml" in text or "PARAMS_TOML" in text):
            parsers.append(path.relative_to(root).as_posix())
    assert parsers == ["plant/params.py"]


def _reads_tolerances(text: str, call) -> bool:
    """The tomllib call reads a file opened from a tolerances path (``with open(tolerances_path) as fh``)."""
    lines = text.splitlines()
    return any("open(tolerances" in line for line in lines[max(0, call.lineno - 3):call.lineno])


def test_generator_and_rig_read_the_same_table():
    import importlib.util
    from pathlib import Path

    from hil.params import ParamTable as RigTable

    root = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("gen_params", root / "tools" / "gen_params.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    specs, constants = gen.load_params(root / "firmware" / "params.toml")
    assert {s.name: s for s in specs} == param_specs() == RigTable.load().specs
    assert constants == dict(RigTable.load().constants)
    assert [s.name for s in specs if s.integer] == ["CTRL_MODE", "TELEM_DIV", "LINK_LOSS_N", "LAM_PROJECT"]


def test_dataclass_defaults_are_not_copied_from_the_table():
    """ControllerParams and HilConstants take every value from params.toml, never from a literal."""
    import dataclasses

    for cls in (ControllerParams, HilConstants):
        with_default = [f.name for f in dataclasses.fields(cls)
                        if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING]
        assert with_default == [], cls.__name__
    from plant.world import WorldConfig
    assert WorldConfig().cpr == param_specs()["ENC_CPR"].default
