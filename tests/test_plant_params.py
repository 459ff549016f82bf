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
