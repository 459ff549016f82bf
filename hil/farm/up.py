"""``hil farm up``: labgrid's own coordinator and one labgrid exporter per virtual Mega, on loopback.

Each board (tools/virtual_mega) is exported as a RawSerialPort, which labgrid's exporter serves as a
NetworkSerialPort through ser2net (RFC 2217) while its place is acquired; a place per board matches it.
Every program runs in a process group of its own (an exporter's ser2net children with it), so stopping the
farm leaves nothing behind. The coordinator keeps its places in a state folder that goes with the farm.
"""

from __future__ import annotations

import os
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..board import VirtualBoard, VirtualBoardConfig, write_image
from ..errors import ConfigError
from ..params import DEFAULT_BAUD
from .client import FarmClient, FarmError

START_TIMEOUT_S = 30.0
STOP_TIMEOUT_S = 10.0


@dataclass
class FarmConfig:
    """What ``hil farm up`` starts."""

    boards: int = 2
    host: str = "127.0.0.1"               # the coordinator listens, and ser2net is published, here
    port: int = 20408                     # the coordinator's port (0: any free one)
    load: Path | None = None              # program each board's flash image with this HEX first
    free_run: bool = False
    prefix: str = "mega"                  # places PREFIX-0 .. PREFIX-(N-1)
    state_dir: Path | None = None         # default: a temporary folder, removed at the end
    baud: int = DEFAULT_BAUD              # the exported ports' initial speed (clients set their own)


def _tool(name: str) -> str:
    """A labgrid program beside this interpreter (the venv's bin), else on PATH."""
    here = Path(sys.executable).parent / name
    if here.exists():
        return str(here)
    found = shutil.which(name)
    if found is None:
        raise FarmError(f"{name} is not installed", "install the farm extra: pip install -e '.[farm]' (make setup does)")
    return found


def _read_line(proc: subprocess.Popen, prefix: str, timeout_s: float, what: str, log: Path) -> str:
    """The first stdout line of proc starting with prefix (the program announcing it is ready)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        ready, _, _ = select.select([proc.stdout], [], [], 0.2)
        if ready:
            line = proc.stdout.readline().decode(errors="replace")
            if not line:
                break
            if line.startswith(prefix):
                return line.strip()
        elif proc.poll() is not None:
            break
    tail = log.read_text(errors="replace").strip().splitlines()[-1:] if log.exists() else []
    raise FarmError(f"{what} did not start{': ' + tail[0] if tail else ''}", f"see {log}")


@dataclass
class Farm:
    """A running farm: ``start()``, then ``address`` and ``places``; ``stop()`` ends every program."""

    cfg: FarmConfig
    address: str = ""
    places: list = field(default_factory=list)
    boards: list = field(default_factory=list)
    procs: list = field(default_factory=list)        # (name, Popen), in start order
    state: Path | None = None
    _own_state: bool = False

    def start(self) -> "Farm":
        cfg = self.cfg
        if cfg.boards < 1:
            raise ConfigError(f"--virtual {cfg.boards}: a farm needs at least one board", "e.g. --virtual 2")
        if cfg.load is not None and not Path(cfg.load).is_file():
            raise ConfigError(f"HEX file {cfg.load} not found", "build it with 'make firmware'")
        for tool in ("labgrid-coordinator", "labgrid-exporter"):
            _tool(tool)
        if shutil.which("ser2net") is None and not Path("/usr/sbin/ser2net").exists():
            raise FarmError("ser2net is not installed (labgrid's exporter serves serial ports with it)",
                            "run 'make setup' (tools/setup.sh installs it)")
        self._own_state = cfg.state_dir is None
        self.state = Path(cfg.state_dir or tempfile.mkdtemp(prefix="hil-farm-"))
        self.state.mkdir(parents=True, exist_ok=True)
        try:
            self._start_coordinator()
            for i in range(cfg.boards):
                self._start_board(i)
            with FarmClient(self.address) as client:
                for i in range(cfg.boards):
                    self._make_place(client, i)
        except BaseException:
            self.stop()
            raise
        return self

    # -- the programs --------------------------------------------------------
    def _spawn(self, name: str, cmd: list, log: Path) -> subprocess.Popen:
        out = open(log, "ab")
        try:
            proc = subprocess.Popen(cmd, cwd=self.state, stdout=subprocess.PIPE, stderr=out,
                                    stdin=subprocess.DEVNULL, start_new_session=True)
        finally:
            out.close()
        self.procs.append((name, proc))
        return proc

    def _start_coordinator(self) -> None:
        log = self.state / "coordinator.log"
        proc = self._spawn("coordinator", [_tool("labgrid-coordinator"), "--listen", f"{self.cfg.host}:{self.cfg.port}"],
                           log)
        line = _read_line(proc, "listening on ", START_TIMEOUT_S, "labgrid-coordinator", log)
        self.address = line.removeprefix("listening on ").strip()

    def _start_board(self, i: int) -> None:
        cfg = self.cfg
        name = f"{cfg.prefix}-{i}"
        flash = self.state / f"{name}.img"
        if cfg.load is not None:
            write_image(flash, Path(cfg.load))
        board = VirtualBoard(VirtualBoardConfig(flash=flash, free_run=cfg.free_run, registry=self.state / "boards",
                                                log=self.state / f"{name}.log")).start()
        self.boards.append(board)
        resources = self.state / f"{name}.yaml"
        resources.write_text(f"{name}:\n  RawSerialPort:\n    port: {board.port}\n    speed: {cfg.baud}\n")
        log = self.state / f"exporter-{name}.log"
        proc = self._spawn(f"exporter {name}", [_tool("labgrid-exporter"), "--coordinator", self.address,
                                                "--name", f"farm-{name}", "--hostname", cfg.host, str(resources)], log)
        _read_line(proc, "Exporter ready", START_TIMEOUT_S, f"labgrid-exporter for {name}", log)

    def _make_place(self, client: FarmClient, i: int) -> None:
        name = f"{self.cfg.prefix}-{i}"
        pb2 = client._pb2
        pattern = f"farm-{name}/{name}/NetworkSerialPort"
        deadline = time.monotonic() + START_TIMEOUT_S
        while not client.session.resources.get(f"farm-{name}"):    # the exporter's resource has arrived
            if time.monotonic() > deadline:
                raise FarmError(f"the exporter of {name} published no resource", f"see {self.state}/exporter-{name}.log")
            client.refresh()
            time.sleep(0.1)

        async def create():
            stub = client.session.stub
            place = client.session.places.get(name)     # kept from an earlier farm in the same --state-dir
            if place is None:
                await stub.AddPlace(pb2.AddPlaceRequest(name=name))
            if place is None or not place.hasmatch(pattern.split("/")):
                await stub.AddPlaceMatch(pb2.AddPlaceMatchRequest(placename=name, pattern=pattern))
            await client.session.sync_with_coordinator()

        client._call(create(), what="create places on")
        self.places.append(name)

    # -- stopping ------------------------------------------------------------
    def stop(self) -> None:
        """Exporters first (they stop their ser2net), then the coordinator, then the boards; any process group
        still there after STOP_TIMEOUT_S is killed."""
        procs = list(reversed(self.procs))
        for _, proc in procs:
            _signal_group(proc, signal.SIGTERM)
        deadline = time.monotonic() + STOP_TIMEOUT_S
        for _, proc in procs:
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        for _, proc in procs:                 # the group too: an exporter's ser2net outlives a killed exporter
            _signal_group(proc, signal.SIGKILL)
            if proc.poll() is None:
                proc.wait(5)
            if proc.stdout is not None:
                proc.stdout.close()
        self.procs.clear()
        for board in self.boards:
            board.stop()
        self.boards.clear()
        if self._own_state and self.state is not None:
            shutil.rmtree(self.state, ignore_errors=True)

    def __enter__(self) -> "Farm":
        return self.start() if not self.procs else self

    def __exit__(self, *exc) -> None:
        self.stop()


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass
