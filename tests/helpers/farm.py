"""Farms for the farm tests (tests/hil/farm): `hil farm up` itself (labgrid's coordinator, its exporters, ser2net, virtual Megas),
started as a user starts it and stopped with a signal; and what the tests ask of it with labgrid's own client."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HEX = ROOT / "build" / "avr" / "mecanum_hil.hex"
BIN = Path(sys.executable).parent
HIL = [sys.executable, "-m", "hil"]
# the loop at 25 Hz: the farm tests judge the plumbing (acquire, port, reset, release), not the deadlines of a
# real-time session on a loaded 2-core machine; the verdict's timing criteria are relaxed where a test says so
SESSION = ["--profile", "paper", "--scenario", "rect", "--rate", "25", "--quiet"]
RELAXED = ["--max-deadline-miss-fraction", "1", "--min-reply-fraction", "0.5"]


def descendants(pid: int) -> set[int]:
    """Every live process below pid (by parent links in /proc)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(entry))
    out, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.add(c)
            todo.append(c)
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


class RunningFarm:
    """A `hil farm up` process and what it printed (coordinator, places, state_dir)."""

    def __init__(self, *args: str):
        self.proc = subprocess.Popen([*HIL, "farm", "up", "--port", "0", "--json", *args], cwd=ROOT,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        ready, _, _ = select.select([self.proc.stdout], [], [], 120)
        line = self.proc.stdout.readline() if ready else ""
        if not line:
            self.proc.kill()
            raise AssertionError(f"hil farm up printed nothing: {self.proc.communicate(timeout=30)[1][-2000:]}")
        info = json.loads(line)
        self.address, self.places, self.state = info["coordinator"], info["places"], Path(info["state_dir"])
        self.env = {**os.environ, "LG_COORDINATOR": self.address}

    def client(self, *args: str, user: str | None = None) -> subprocess.CompletedProcess:
        """labgrid's own labgrid-client against this farm (as USER when given)."""
        env = dict(self.env)
        if user:
            env["LG_USERNAME"] = user
        return subprocess.run([str(BIN / "labgrid-client"), "-x", self.address, *args], env=env,
                              capture_output=True, text=True, timeout=60)

    def holder(self, place: str) -> str:
        """'acquired: ...' of labgrid-client show."""
        out = self.client("-p", place, "show").stdout
        return next(line.split(":", 1)[1].strip() for line in out.splitlines() if line.strip().startswith("acquired:"))

    def hil(self, *args: str, timeout: float = 240, **kw) -> subprocess.CompletedProcess:
        return subprocess.run([*HIL, *args], cwd=ROOT, env=self.env, capture_output=True, text=True,
                              timeout=timeout, **kw)

    def board_status(self, place: str) -> tuple[dict, Path]:
        """The virtual board's status behind a place, and its control socket."""
        port = (self.state / f"{place}.yaml").read_text().split("port:")[1].split()[0]
        for path in (self.state / "boards").glob("*.json"):
            status = json.loads(path.read_text())
            if status.get("port") == port:
                return status, path.with_suffix(".sock")
        raise AssertionError(f"no board status for {place}")

    def exporter_pid(self, place: str) -> int:
        for pid in descendants(self.proc.pid):
            try:
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if any(b"labgrid-exporter" in c for c in cmd) and f"farm-{place}".encode() in cmd:
                return pid
        raise AssertionError(f"no exporter for {place}")

    def stop(self, sig: int) -> tuple[int, set[int]]:
        """Signal the farm; (its exit code, the processes below it that are still alive after it ended)."""
        below = descendants(self.proc.pid)
        self.proc.send_signal(sig)
        try:
            code = self.proc.wait(60)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait(timeout=30)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and any(alive(p) for p in below):
            time.sleep(0.1)
        return code, {p for p in below if alive(p)}


def kill_leftovers(farm: RunningFarm) -> None:
    """A farm a test did not stop (a subset of the tests ran): SIGTERM as a user would, then whatever is left
    is killed and its state folder removed."""
    import shutil

    if farm.proc.poll() is None:
        below = descendants(farm.proc.pid)
        farm.proc.send_signal(signal.SIGTERM)
        try:
            farm.proc.wait(60)
        except subprocess.TimeoutExpired:
            farm.proc.kill()
            farm.proc.wait(timeout=30)
        for pid in below:                    # only the farm's own programs, still there
            try:
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
                if alive(pid) and any(k in cmd for k in (b"labgrid-", b"ser2net", b"virtual_mega")):
                    os.kill(pid, signal.SIGKILL)
            except (OSError, ProcessLookupError):
                pass
    shutil.rmtree(farm.state, ignore_errors=True)
