"""Digest of every per-step output of a set of robot-profile closed-loop runs (plant.sim.run_closed_loop):
the time series of SimResult (true pose, reference, estimate, torques, lambda_hat, true lambda, errors,
status) and every metric but wall_s, as sha256 per run. A performance change of the robot loop must leave
every digest unchanged:

    python tests/plant/robot_loop_digest.py --write before.json     # before the change
    python tests/plant/robot_loop_digest.py --check before.json     # after it: exit 1 on any difference
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time

import numpy as np

# (scenario, controller, uncertainty, variation, seed, duration_s): field runs full length (the +3 kg step
# lands half-way), rect runs cut short (no walls: the rangers time out; sin varies the parameters)
CASES = (("field", "h2", 0.3, "step", 1, None), ("field", "ah2", 0.0, "sin", 2, None),
         ("field", "ah2", 0.3, "const", 3, 25.0), ("field", "h2", 0.0, "const", 4, 25.0),
         ("rect", "ah2", 0.3, "sin", 5, 20.0), ("rect", "h2", 0.3, "step", 6, 20.0),
         ("rect", "ah2", 0.0, "step", 7, 20.0))


def digest(result) -> str:
    """sha256 over the result's arrays (their bytes, dtype and shape) and its metrics but wall_s."""
    h = hashlib.sha256()
    for name in ("t", "pose", "ref_pose", "est_pose", "torques", "lambda_hat", "true_lambda", "errors", "status"):
        a = np.ascontiguousarray(getattr(result, name))
        h.update(f"{name}:{a.dtype}:{a.shape}".encode())
        h.update(a.tobytes())
    metrics = {k: v for k, v in result.metrics.items() if k != "wall_s"}
    h.update(json.dumps(metrics, sort_keys=True, default=repr).encode())
    return h.hexdigest()


def run_all() -> dict:
    from plant.params import ControllerParams
    from plant.sim import run_closed_loop
    from plant.world import WorldConfig

    cp = ControllerParams.from_toml()
    out = {}
    for sc, ctl, unc, var, seed, dur in CASES:
        cfg = WorldConfig(scenario=sc, controller=ctl, uncertainty=unc, variation=var, seed=seed, duration_s=dur,
                          profile="robot")
        t0 = time.perf_counter()
        res = run_closed_loop(cfg, cp)
        key = f"{sc}/{ctl}/{unc}/{var}/{seed}/{dur}"
        out[key] = digest(res)
        print(f"{key}: {out[key][:16]} ({res.metrics['sim_s']:.1f} sim-s in {time.perf_counter() - t0:.1f} s)",
              file=sys.stderr)
    return out


def main(argv=None, run=None, doc=__doc__) -> int:
    """--write JSON: the digests of run() (default run_all) into JSON; --check JSON: exit 1 if any differs."""
    p = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", metavar="JSON")
    g.add_argument("--check", metavar="JSON")
    args = p.parse_args(argv)
    got = (run or run_all)()
    if args.write:
        with open(args.write, "w") as f:
            json.dump(got, f, indent=1)
        return 0
    with open(args.check) as f:
        want = json.load(f)
    bad = [k for k in want if got.get(k) != want[k]]
    for k in bad:
        print(f"DIFFERENT: {k}")
    print("identical" if not bad else f"{len(bad)} of {len(want)} runs differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
