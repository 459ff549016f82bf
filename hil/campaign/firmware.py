"""Firmware builds of a campaign: which file each sim/host run uses, its sha256, and on a worker the same
bytes checked by hash (shipped with the task, so a worker needs no copy of the build)."""
from __future__ import annotations

import hashlib
import os
import sys
import tempfile
from pathlib import Path

from ..errors import ConfigError
from ..session import DEFAULT_ELF, DEFAULT_HOST


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def build_target(path: Path) -> str:
    """Which target a build runs on, from its ELF header (not its name): sim for an AVR ELF, host for an ELF of
    this machine; ConfigError (exit 2) for a missing file, a file that is not an ELF, or another machine's."""
    from ..session.checks import AVR_MACHINE, _elf_machine, regular_file

    if not Path(path).exists():
        raise ConfigError(f"campaign firmware build {path} does not exist", "run 'make build' or fix the path")
    p = regular_file(path, "--firmware", "campaign firmware build")
    machine = _elf_machine(p)
    if machine is None:
        raise ConfigError(f"campaign firmware {p} is not an ELF build",
                          "give the AVR build (build/avr/mecanum_hil.elf) or the host build (build/host/mecanum_hil_host)")
    if machine == AVR_MACHINE:
        return "sim"
    here = _elf_machine(Path(sys.executable).resolve())
    if machine != here:
        raise ConfigError(f"campaign firmware {p} is an ELF for another machine (e_machine {machine})",
                          "give the AVR build or a host build made on this machine")
    return "host"


def firmware_for(target: str, builds: list) -> list[tuple[str, str]]:
    """(path, sha256) of each build a target runs: for sim the AVR ELFs listed, for host the host ELFs; none
    listed for it: the default build. ConfigError (exit 2) when a file is missing or not an ELF."""
    wanted = [b for b in builds if build_target(Path(b)) == target]
    paths = [Path(b) for b in wanted] or [DEFAULT_ELF if target == "sim" else DEFAULT_HOST]
    out = []
    for p in paths:
        if not p.is_file():
            raise ConfigError(f"firmware build {p} for target {target} does not exist", "run 'make build' or fix the path")
        out.append((str(p), sha256_file(p)))
    return out


def check_builds_used(targets: list, builds: list) -> None:
    """Every listed build runs on a target of the grid: a build no target takes would be dropped silently
    and the default build run in its place."""
    for b in builds:
        kind = build_target(Path(b))
        if kind not in targets:
            raise ConfigError(f"campaign firmware {b} is a {kind} build but the grid's targets are {', '.join(targets)}",
                              f"add --target {kind}, or drop --firmware {b}")


def materialize(name: str, data: bytes, sha256: str) -> Path:
    """On a worker: the shipped build as a file (cached by hash), after checking the bytes' sha256."""
    got = hashlib.sha256(data).hexdigest()
    if got != sha256:
        raise ConfigError(f"firmware {name}: sha256 {got[:12]} on the worker, {sha256[:12]} in the spec",
                          "the build changed while the campaign ran; rebuild and start again")
    folder = Path(tempfile.gettempdir()) / "hil-campaign-fw" / sha256
    path = folder / Path(name).name
    if path.is_file() and sha256_file(path) == sha256:
        return path
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / f".{path.name}.{os.getpid()}"
    tmp.write_bytes(data)
    tmp.chmod(0o755)
    os.replace(tmp, path)
    return path
