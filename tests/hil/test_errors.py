"""One ConfigError for the plant and the rig, and every user-facing error prints as one line."""
import pytest

import hil.errors
import plant.errors
from hil.session import SessionConfig
from hil.params import ParamTable
from plant.world import WorldConfig


def test_there_is_one_config_error():
    assert hil.errors.ConfigError is plant.errors.ConfigError
    with pytest.raises(hil.errors.ConfigError):
        WorldConfig(variation="wobble")                       # raised by the plant
    with pytest.raises(plant.errors.ConfigError):
        SessionConfig(profile="paper", scenario="rect", variation="wobble").validate(ParamTable.load())   # raised by the rig


def test_user_errors_are_one_line_with_the_exit_code():
    for cls in (hil.errors.ConfigError, hil.errors.LinkTimeout, hil.errors.SessionFailed, plant.errors.ParamError):
        exc = cls("the port went away\nmid-session", "plug it back\nand retry")
        assert "\n" not in str(exc) and str(exc) == "the port went away mid-session; plug it back and retry"
        assert isinstance(exc, plant.errors.UserError) and exc.exit_code in (1, 2)
    assert hil.errors.SessionFailed("x").exit_code == 1


def test_no_rig_file_copies_the_baud_or_the_clock():
    """The default baud and the board's clock come from params.toml (hil.params), not literals."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    copies = []
    for path in root.glob("hil/**/*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and node.value in (500_000, 16_000_000, "500000", "16000000"):
                copies.append(f"{path.relative_to(root)}:{node.lineno} {node.value!r}")
    assert copies == []
