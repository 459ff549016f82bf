"""Run-configuration errors (issue 13 item 8): each is one line naming the fix and exit 2, from the
command line, and the same ConfigError from SessionConfig for API users (validation lives there)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from hil.errors import ConfigError
from hil.params import ParamTable
from hil.session import Session, SessionConfig

from conftest import AVR_ELF, ROOT

# name -> (hil run arguments, SessionConfig fields, words the one line must hold)
CASES = {
    "duration-inf": (["--duration", "inf"], {"duration_s": float("inf")}, ["--duration", "finite"]),
    "duration-huge": (["--duration", "1e300"], {"duration_s": 1e300}, ["--duration"]),
    "timeout-inf": (["--timeout", "inf"], {"timeout_s": float("inf")}, ["--timeout", "finite"]),
    "seed-negative": (["--seed", "-1"], {"seed": -1}, ["--seed", "whole number"]),
    "target-empty": (["--target", ""], {"target": ""}, ["--target", "sim, host"]),
    "host-binary-is-the-avr-elf": (["--target", "host", "--host-binary", str(AVR_ELF)],
                                   {"target": "host", "host_binary": AVR_ELF}, ["AVR build", "--target sim"]),
    "host-binary-not-executable": (["--target", "host", "--host-binary", str(ROOT / "README.md")],
                                   {"target": "host", "host_binary": ROOT / "README.md"}, ["not executable"]),
    "firmware-is-a-directory": (["--firmware", str(ROOT)], {"elf": ROOT}, ["not a regular file"]),
    "baud-1": (["--baud", "1"], {"baud": 1}, ["--baud 1", "exactly", "500000"]),
    "baud-115200": (["--baud", "115200"], {"baud": 115200}, ["--baud 115200", "exactly"]),
    "baud-zero": (["--baud", "0"], {"baud": 0}, ["--baud 0"]),
    "ctrl-rate-against-rate": (["--param", "CTRL_RATE=50", "--rate", "100"], {"params": {"CTRL_RATE": 50.0}},
                               ["CTRL_RATE=50", "--rate 100", "--rate 50"]),
    "robot-toml-with-paper": (["--profile", "paper", "--robot-toml", str(ROOT / "plant" / "robot.toml")],
                              {"profile": "paper", "robot_toml": ROOT / "plant" / "robot.toml"}, ["--robot-toml", "--profile robot"]),
    "robot-toml-missing": (["--profile", "robot", "--robot-toml", str(ROOT / "no-such.toml")],
                           {"profile": "robot", "robot_toml": ROOT / "no-such.toml"}, ["robot profile file", "not found"]),
    "robot-toml-incomplete": (["--profile", "robot", "--robot-toml", str(ROOT / "firmware" / "params.toml")],
                              {"profile": "robot", "robot_toml": ROOT / "firmware" / "params.toml"}, ["lacks the [motor]"]),
    "ctrl-mode-against-controller": (["--param", "CTRL_MODE=0", "--controller", "ah2"],
                                     {"params": {"CTRL_MODE": 0.0}, "controller": "ah2"}, ["CTRL_MODE", "--controller"]),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_hil_run_refuses_with_one_line_and_exit_2(name, avr_elf):
    args, _, words = CASES[name]
    done = subprocess.run([sys.executable, "-m", "hil", "run", "--quiet", "--duration", "0.1", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2, done.stderr
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert "Error:" not in lines[0], lines[0]          # not the catch-all "OverflowError: ..." line
    for w in words:
        assert w in lines[0], lines[0]


@pytest.mark.parametrize("name", sorted(CASES))
def test_session_config_refuses_the_same(name, avr_elf):
    _, fields, words = CASES[name]
    with pytest.raises(ConfigError) as exc:
        Session(SessionConfig(**fields))
    assert words[0] in str(exc.value)


@pytest.mark.parametrize("baud", [250000, 500000, 1000000, 2000000])
def test_exact_bauds_are_accepted(baud):
    SessionConfig(profile="paper", scenario="rect", baud=baud).validate(ParamTable.load())


def test_ctrl_rate_equal_to_rate_is_accepted():
    SessionConfig(profile="paper", scenario="rect", rate_hz=50.0, params={"CTRL_RATE": 50.0}).validate(ParamTable.load())
