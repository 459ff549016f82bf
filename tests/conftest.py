"""Shared test set-up: paths of the built artefacts, skipped nowhere silently.

The firmware and the bridge are built by ``make test`` before pytest runs; a
test that needs one and finds it missing fails with the command to run.
"""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build"
AVR_ELF = BUILD / "avr" / "mecanum_hil.elf"
HOST_BIN = BUILD / "host" / "mecanum_hil_host"
BRIDGE = BUILD / "tools" / "simavr_bridge"


def require(path: Path) -> Path:
    if not path.exists():
        pytest.fail(f"{path.relative_to(ROOT)} is missing: run 'make build' (make test does it)")
    return path


@pytest.fixture(scope="session")
def avr_elf() -> Path:
    return require(AVR_ELF)


@pytest.fixture(scope="session")
def host_binary() -> Path:
    return require(HOST_BIN)


@pytest.fixture(scope="session")
def bridge_binary() -> Path:
    return require(BRIDGE)


@pytest.fixture(scope="module")
def core():
    """The host build's core library (ctypes), freshly built and reset to the defaults (AH2)."""
    from helpers.firmware import build_firmware, load_core

    build_firmware()
    lib = load_core()
    lib.mh_init()
    return lib


@pytest.fixture(scope="module")
def params():
    """The controller parameters' defaults from firmware/params.toml, as the reference reads them."""
    from plant.reference import ControllerParams

    return ControllerParams.from_toml()


@pytest.fixture(scope="session")
def robot_elf() -> Path:
    """The robot board's build (boards/robot: the drivers on pins), for --io pins."""
    return require(BUILD / "robot" / "mecanum_hil_robot.elf")


@pytest.fixture
def board_port(tmp_path, monkeypatch):
    """The serial port of the board a ``board``-marked test runs on: HIL_PORT (an Arduino Mega flashed with
    build/avr/mecanum_hil.hex) when set, else a virtual Mega (tools/virtual_mega: simavr with the stock
    bootloader on a real pty) started with that image. Never skipped: without a board, the virtual one."""
    import os

    port = os.environ.get("HIL_PORT", "").strip()
    if port:
        yield port
        return
    from hil.board import VirtualBoard, VirtualBoardConfig, write_image

    require(BUILD / "tools" / "virtual_mega")
    monkeypatch.setenv("HIL_BOARD_DIR", str(tmp_path / "boards"))
    image = tmp_path / "flash.img"
    write_image(image, require(BUILD / "avr" / "mecanum_hil.hex"))
    board = VirtualBoard(VirtualBoardConfig(flash=image, registry=tmp_path / "boards", log=tmp_path / "board.log"))
    board.start()
    try:
        yield board.port
    finally:
        board.stop()
