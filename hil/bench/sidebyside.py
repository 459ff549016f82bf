"""Sessions of two checkouts side by side: the same ``hil run`` in each, alternately, with the load printed.

Usage: .venv/bin/python -m hil.bench.sidebyside --baseline DIR [--rounds N] [-- HIL RUN ARGS...]

DIR is another checkout of this repository with its own build (``make build``, or at least
``make -C firmware avr`` and ``make -C tools/simavr_bridge``), e.g. an older commit exported with
``git archive REV | tar -x -C DIR``. Each round runs ``python -m hil run ARGS --json --quiet`` first in
DIR, then here (this interpreter, each tree's own code, firmware and bridge), so load changes hit
both alike; a recording path in ARGS gets the tree's name added. Default ARGS: the full rect AH2 run
with recording (``--target sim --scenario rect --controller ah2 --uncertainty 0.2 --variation const
--record F``; a tree with plant profiles gets ``--profile paper`` unless ARGS names one). Prints each run's real-time factor, wall time and CPU time (the rig and its bridge, user + sys: on a
loaded machine the wall time is mostly waiting for a core, the CPU time much less so), the load average
before each run, the medians and the ratios new / baseline. Exit 0 when every run passed, 1 if one failed, 2 on bad
arguments.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[2]
DEFAULT_ARGS = ["--target", "sim", "--scenario", "rect", "--controller", "ah2", "--uncertainty", "0.2",
                "--variation", "const", "--record", "F"]


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def tree_args(tree: Path, args: list[str]) -> list[str]:
    """``args`` for ``tree``: a tree that has plant profiles (robot the default of ``hil run``) runs the
    paper profile unless ARGS names one, so it runs the same robot as a tree from before profiles."""
    args = list(args)
    if (tree / "plant" / "profiles.py").exists() and "--profile" not in args:
        args += ["--profile", "paper"]
    return args


def run_once(tree: Path, args: list[str], tmp: Path, name: str) -> dict:
    """One ``hil run`` in ``tree``; returns its JSON summary plus the wall time measured here."""
    args = tree_args(tree, args)
    if "--record" in args:
        i = args.index("--record") + 1
        args[i] = str(tmp / f"{name}-{Path(args[i]).name}.mcap")
        Path(args[i]).unlink(missing_ok=True)
    t0 = time.perf_counter()
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run([sys.executable, "-m", "hil", "run", *args, "--json", "--quiet"], cwd=tree,
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    try:
        out = json.loads(proc.stdout)
    except json.JSONDecodeError:
        out = {"ok": False, "error": (proc.stderr or proc.stdout).strip()[-300:]}
    out["process_wall_s"] = wall
    # the rig and its bridge (a child it waits for): CPU seconds, user + sys; load-proof where the wall is not
    out["cpu_s"] = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    out["exit"] = proc.returncode
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, required=True, help="the other checkout (built)")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--new", type=Path, default=HERE,
                        help="the checkout measured against the baseline (default: this one); a snapshot keeps "
                             "edits made while it runs out of the figures")
    parser.add_argument("run_args", nargs="*", help="hil run arguments (after --)")
    ns = parser.parse_args(argv)
    base = ns.baseline.resolve()
    if not (base / "hil" / "__main__.py").exists():
        print(f"sidebyside: {base} is not a checkout of this repository (no hil/__main__.py)")
        return 2
    args = ns.run_args or DEFAULT_ARGS
    new = ns.new.resolve()
    if not (new / "hil" / "__main__.py").exists():
        print(f"sidebyside: {new} is not a checkout of this repository (no hil/__main__.py)")
        return 2
    trees = [("baseline", base), ("new", new)]
    results: dict[str, list[dict]] = {name: [] for name, _ in trees}
    failed = 0
    with tempfile.TemporaryDirectory(prefix="sidebyside-") as tmp:
        for rnd in range(ns.rounds):
            for name, tree in trees:
                load = _load()
                r = run_once(tree, args, Path(tmp), name)
                results[name].append(r)
                ok = r.get("exit") == 0
                failed += not ok
                print(f"round {rnd + 1} {name:>8}: rtf {r.get('rtf', 0):6.2f} x, wall {r['process_wall_s']:6.1f} s "
                      f"(session {r.get('wall_s', 0):.1f} s), CPU {r['cpu_s']:5.1f} s, sim {r.get('sim_s', 0):.0f} s, "
                      f"load before {load}"
                      + ("" if ok else f"  FAILED (exit {r.get('exit')}): {r.get('error', '')}"), flush=True)
    print(f"load average after: {_load()}")
    med = {name: statistics.median(r.get("rtf", 0.0) for r in rs) for name, rs in results.items()}
    cpu = {name: statistics.median(r["cpu_s"] for r in rs) for name, rs in results.items()}
    for name, _ in trees:
        print(f"median {name:>8}: rtf {med[name]:.2f} x, CPU {cpu[name]:.1f} s")
    if med["baseline"]:
        print(f"ratio new / baseline: x{med['new'] / med['baseline']:.2f} (real-time factor), "
              f"x{cpu['baseline'] / max(1e-9, cpu['new']):.2f} (CPU seconds, baseline / new)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
