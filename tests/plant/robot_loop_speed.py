"""Side by side: the robot profile's one-at-a-time loop (plant.sim.run_closed_loop) of two checkouts, alternately,
in fresh processes on the same machine, with the 1-minute load average of each measurement (printed, never
asserted). OLD is any other checkout of the repository (e.g. `git archive REV | tar -x -C OLD`):

    python tests/plant/robot_loop_speed.py OLD [--rounds 3]

Per process, as `python -m hil.bench.campaign_throughput` takes per_run_loop_robot: the batched kernel (and, where
there is one, the robot's compiled substeps) loaded first, then one 5 s rect run (h2, uncertainty 0.2, const,
seed 0; the first run in the process), then a whole 62.4 s field run (ah2, 0.3, step, seed 1): sim-s per wall-s
of each, and the ratio new / old per round.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

SNIPPET = r"""
import json, os, time
from plant.batch import warm_kernel
warm_kernel()
try:                                   # a checkout with the compiled robot substeps: loaded first, as the bench does
    from plant.robot_plant import warm_kernel as warm_robot
    warm_robot()
except ImportError:
    pass
from plant.params import ControllerParams
from plant.sim import run_closed_loop
from plant.world import WorldConfig
cp = ControllerParams.from_toml()
out = {}
for key, kw in (("bench_rect_5s", dict(scenario="rect", controller="h2", uncertainty=0.2, variation="const", seed=0,
                                       duration_s=5.0)),
                ("field_full", dict(scenario="field", controller="ah2", uncertainty=0.3, variation="step", seed=1))):
    cfg = WorldConfig(profile="robot", **kw)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    res = run_closed_loop(cfg, cp)
    out[key] = {"sim_s_per_wall_s": res.metrics["sim_s"] / (time.perf_counter() - t0), "load_avg_1min": load}
print(json.dumps(out))
"""


def measure(tree: Path) -> dict:
    """One fresh process in tree: its figures."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-c", SNIPPET], cwd=tree, env={**env, "PYTHONPATH": str(tree)},
                         capture_output=True, text=True, timeout=600, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("old", type=Path, help="the other checkout")
    p.add_argument("--rounds", type=int, default=3)
    args = p.parse_args(argv)
    new = Path(__file__).resolve().parents[2]
    ratios: dict = {}
    for r in range(args.rounds):
        figs = {label: measure(tree) for label, tree in (("old", args.old.resolve()), ("new", new))}
        for key in figs["new"]:
            o, n = figs["old"][key], figs["new"][key]
            ratio = n["sim_s_per_wall_s"] / o["sim_s_per_wall_s"]
            ratios.setdefault(key, []).append(ratio)
            print(f"round {r}: {key}: old {o['sim_s_per_wall_s']:.1f} (load {o['load_avg_1min']:.2f}), "
                  f"new {n['sim_s_per_wall_s']:.1f} (load {n['load_avg_1min']:.2f}) sim-s/wall-s: {ratio:.2f}x")
    for key, rs in ratios.items():
        print(f"{key}: new/old median {statistics.median(rs):.2f}x over {len(rs)} rounds")
    return 0


if __name__ == "__main__":
    sys.exit(main())
