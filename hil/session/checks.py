"""Checks of a session's settings that the dataclass alone cannot express, each a one-line ConfigError.

Used by ``SessionConfig.validate``, so API users get them as the command line does.
"""

from __future__ import annotations

import os
import stat
import sys
from pathlib import Path

from ..errors import ConfigError
from ..settings import finite_positive   # the run settings' own checks live in hil.settings

AVR_MACHINE = 83                 # ELF e_machine of an AVR


def target(value) -> None:
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"--target {value!r} names no target",
                          "give sim, host, or a serial port / pyserial URL such as /dev/ttyACM0")


def regular_file(path, flag: str, what: str, missing_fix: str | None = None) -> Path:
    """An existing regular file (a FIFO or device would hang the session), else ConfigError."""
    p = Path(path)
    try:
        st = p.stat()
    except OSError:
        raise ConfigError(f"{what} {p} not found", missing_fix or f"build it with 'make' (or give {flag} FILE)") from None
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(f"{what} {p} is not a regular file", f"give {flag} the built file itself")
    return p


def _elf_machine(path: Path) -> int | None:
    """ELF e_machine of a file, None when it is not an ELF."""
    with open(path, "rb") as fh:
        head = fh.read(20)
    if len(head) < 20 or head[:4] != b"\x7fELF":
        return None
    return int.from_bytes(head[18:20], "little" if head[5] == 1 else "big")


def host_executable(path) -> None:
    """The host build: a regular, executable file built for this machine (not the AVR ELF)."""
    p = regular_file(path, "--host-binary", "host build")
    machine = _elf_machine(p)
    if machine == AVR_MACHINE:
        raise ConfigError(f"--host-binary {p} is the AVR build",
                          "run it with --target sim --firmware FILE, or give the host build (build/host/mecanum_hil_host)")
    here = _elf_machine(Path(sys.executable).resolve())
    if machine is not None and here is not None and machine != here:
        raise ConfigError(f"--host-binary {p} is built for another machine (ELF machine {machine})",
                          "rebuild the host build here with 'make'")
    if not os.access(p, os.X_OK):
        raise ConfigError(f"--host-binary {p} is not executable", f"chmod +x {p} or rebuild it with 'make'")


def one_rate_one_controller(params: dict, rate_hz: float, controller_mode: int) -> None:
    """--param CTRL_RATE / CTRL_MODE must agree with --rate / --controller: plant and firmware run one rate."""
    if "CTRL_RATE" in params and float(params["CTRL_RATE"]) != float(rate_hz):
        raise ConfigError(f"--param CTRL_RATE={params['CTRL_RATE']:g} differs from --rate {rate_hz:g}: the plant "
                          "and the firmware would run at different rates",
                          f"give the rate once, with --rate {params['CTRL_RATE']:g}")
    if "CTRL_MODE" in params and int(params["CTRL_MODE"]) != controller_mode:
        raise ConfigError(f"--param CTRL_MODE={params['CTRL_MODE']:g} differs from --controller",
                          "choose the controller once, with --controller h2 or ah2")


def profile(name, robot_toml) -> None:
    """A known plant profile; --robot-toml only with the robot profile, and a readable, complete file."""
    from plant.profiles import PROFILES

    if name not in PROFILES:
        raise ConfigError(f"unknown profile {name!r}", f"choose one of {', '.join(PROFILES)}")
    if robot_toml is not None:
        if name != "robot":
            raise ConfigError(f"--robot-toml {robot_toml} is given with --profile {name}",
                              "add --profile robot, or drop --robot-toml")
        regular_file(robot_toml, "--robot-toml", "robot profile file", "give a copy of plant/robot.toml")
        profile_params(name, robot_toml)


def ideal(text, profile_name: str, io: str) -> str:
    """--ideal checked (plant.robot_ideal) and named as a recording names it: 'none', 'all' or the list."""
    from plant.errors import PlantError
    from plant.robot_ideal import ideal_text, parse_ideal

    try:
        switches = parse_ideal(text)
    except PlantError as exc:
        raise ConfigError(str(exc).split(";")[0], "use all, a comma list of the plant.robot_ideal names, or all,-NAME") from None
    if switches and profile_name != "robot":
        raise ConfigError(f"--ideal {text} needs --profile robot", "add --profile robot (the paper profile is the ideal limit)")
    if switches and io == "pins":
        raise ConfigError(f"--ideal {text} with --io pins", "use --io serial: on the pins the parts' models drive the board")
    return ideal_text(switches)


def profile_params(name, robot_toml, scenario=None, ideal=()) -> dict:
    """The parameters the plant profile sets on the board (plant.world.profile_params), as a ConfigError."""
    from plant.errors import PlantError
    from plant.world import profile_params as params_of

    try:
        return params_of(name, str(robot_toml) if robot_toml is not None else None, scenario, ideal)
    except PlantError as exc:
        raise ConfigError(str(exc).split(";")[0], "fix the file (see plant/README.md 'Robot profile')") from None
