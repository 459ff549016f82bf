"""Campaign throughput of the reference target, in simulated seconds per wall second (printed, never asserted):

    python -m hil.bench.campaign_throughput [--duration S] [--runs N] [--rounds R] [--json]

- per_run_loop / per_run_loop_robot: plant.sim.run_closed_loop, one run at a time (the plain-Python loop), the
  paper profile and the robot profile (which campaigns run this way: the batched kernel does not model it; its
  plant substeps are compiled, plant/robot_kernel.py, loaded before the figure: robot_kernel_load_s)
- batched_n1 / n100 / n1000: plant.batch.run_batch of N runs at once in this process (numba's default threads)
- workers_start_1 / workers_start_2: seconds to start a pool of 1 / 2 pinned worker processes and warm them
  (spawn, imports, the kernel loaded from numba's cache), in parallel
- campaign_1_worker / campaign_2_workers: a whole `hil campaign run` of N runs (results file written) on a pool
  of 1 / 2 pinned workers already started: the pools are made once and reused by every round; the rounds
  alternate 1 and 2 workers side by side, the figure is their median, every round printed with its load
- campaign_2_workers_cold: the same campaign with its own fresh pool, start-up included (what one
  `hil campaign run --jobs 2` of this size costs a user)
- campaign_2_workers_full_rect: the issue's example, 1,000 whole rect runs (544 s each, H2 and AH2) with a
  fresh pool of 2 workers, start-up included (`--full-rect-runs`, 0 leaves it out); its wall time beside it

The machine may be shared: the 1-minute load average is taken with every figure (load_* keys).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path


def _jobs(n: int, duration_s: float, profile: str = "paper"):
    from plant.params import ControllerParams
    from plant.world import WorldConfig

    cp = ControllerParams.from_toml()
    return [(WorldConfig(scenario="rect", controller=("h2", "ah2")[i % 2], uncertainty=0.2, variation="const",
                         seed=i, duration_s=duration_s, profile=profile), cp) for i in range(n)]


def _load() -> float:
    return os.getloadavg()[0]


def measure(duration_s: float = 60.0, runs: int = 1000, big_n: int = 1000, rounds: int = 2,
            robot_duration_s: float = 5.0, full_rect_runs: int = 0) -> dict:
    """The figures (sim-s per wall-s, start-up in s) and how they were taken, each with its load average."""
    import numba

    from hil.campaign.driver import run_campaign
    from hil.campaign.executors import LocalExecutor
    from hil.campaign.spec import CampaignSpec
    from plant.batch import run_batch, warm_kernel
    from plant.robot_plant import warm_kernel as warm_robot_kernel
    from plant.sim import run_closed_loop

    out: dict = {"duration_s": duration_s, "cores": len(os.sched_getaffinity(0)), "numba_threads": numba.get_num_threads(),
                 "load_avg_1min": _load()}

    def put(key: str, value: float) -> None:
        out[key], out[f"load_{key}"] = value, _load()

    put("kernel_load_s", warm_kernel())
    out["robot_kernel_load_s"] = warm_robot_kernel()     # the robot loop's compiled substeps, before its figure
    for key, prof, dur in (("per_run_loop", "paper", duration_s), ("per_run_loop_robot", "robot", robot_duration_s)):
        cfg, cp = _jobs(1, dur, prof)[0]
        t0 = time.perf_counter()
        run_closed_loop(cfg, cp)
        put(key, dur / (time.perf_counter() - t0))
    for n in (1, 100, big_n):
        jobs = _jobs(n, duration_s)
        t0 = time.perf_counter()
        run_batch(jobs)
        put(f"batched_n{n}", n * duration_s / (time.perf_counter() - t0))
    spec = CampaignSpec(name="bench", profile=["paper"], scenario=["rect"], controller=["h2", "ah2"],
                        uncertainty=[0.2], duration_s=[duration_s], seeds=list(range(runs // 2)))
    out["campaign_runs"] = len(spec.expand())
    pools = {}
    try:
        for w in (1, 2):
            pools[w] = LocalExecutor(w)
            put(f"workers_start_{w}", pools[w].wait_ready())
        rates: dict = {1: [], 2: []}
        out["rounds"] = []
        with tempfile.TemporaryDirectory() as tmp:
            for r in range(rounds):
                for w in (1, 2):
                    res = run_campaign(spec, Path(tmp) / f"r{r}w{w}.parquet", [], progress=False, executor=pools[w])
                    rates[w].append(res.sim_rate)
                    out["rounds"].append({"workers": w, "sim_s_per_wall_s": res.sim_rate, "wall_s": res.wall_s,
                                          "load_avg_1min": _load()})
            for w, key in ((1, "campaign_1_worker"), (2, "campaign_2_workers")):
                put(key, statistics.median(rates[w]))
            cold = run_campaign(spec, Path(tmp) / "cold.parquet", [], jobs=2, progress=False)
            put("campaign_2_workers_cold", cold.sim_rate)
            if full_rect_runs > 0:
                whole = CampaignSpec(name="bench-full-rect", profile=["paper"], scenario=["rect"],
                                     controller=["h2", "ah2"], uncertainty=[0.2],
                                     seeds=list(range(max(1, full_rect_runs // 2))))
                res = run_campaign(whole, Path(tmp) / "full.parquet", [], jobs=2, progress=False)
                out["full_rect_runs"], out["full_rect_wall_s"] = len(whole.expand()), res.wall_s
                put("campaign_2_workers_full_rect", res.sim_rate)
    finally:
        for pool in pools.values():
            pool.close()
    return out


LABELS = (("kernel_load_s", "kernel load from numba's cache", "s"),
          ("per_run_loop", "one run at a time (plain Python), paper", "sim-s/wall-s"),
          ("per_run_loop_robot", "one run at a time, robot profile", "sim-s/wall-s"),
          ("batched_n1", "batched, N = 1", "sim-s/wall-s"), ("batched_n100", "batched, N = 100", "sim-s/wall-s"),
          ("workers_start_1", "start 1 worker (spawn, imports, kernel)", "s"),
          ("workers_start_2", "start 2 workers, in parallel", "s"),
          ("campaign_1_worker", "campaign, 1 started worker", "sim-s/wall-s"),
          ("campaign_2_workers", "campaign, 2 started workers", "sim-s/wall-s"),
          ("campaign_2_workers_cold", "campaign, 2 workers, start-up included", "sim-s/wall-s"),
          ("campaign_2_workers_full_rect", "1,000 whole rect runs, 2 workers, cold", "sim-s/wall-s"))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hil.bench.campaign_throughput", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--duration", type=float, default=60.0, help="simulated seconds per run (default 60)")
    p.add_argument("--runs", type=int, default=1000, help="runs of the campaign figures (default 1000)")
    p.add_argument("--big-n", type=int, default=1000, help="the largest batch (default 1000)")
    p.add_argument("--rounds", type=int, default=2, help="side-by-side rounds of 1 and 2 workers (default 2)")
    p.add_argument("--full-rect-runs", type=int, default=1000,
                   help="whole-rect runs of the cold 2-worker figure (default 1000; 0 leaves it out)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    if args.full_rect_runs < 0 or args.runs < 2 or args.big_n < 1 or args.duration <= 0:
        p.error("--runs must be at least 2, --big-n at least 1, --duration positive, --full-rect-runs >= 0")
    fig = measure(args.duration, args.runs, args.big_n, max(1, args.rounds), full_rect_runs=args.full_rect_runs)
    if args.json:
        json.dump(fig, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    print(f"reference target, rect, {args.duration:g} s runs; {fig['cores']} cores, numba threads "
          f"{fig['numba_threads']}; campaigns of {fig['campaign_runs']} runs; load average (1 min) with each figure")
    labels = list(LABELS)
    labels.insert(5, (f"batched_n{args.big_n}", f"batched, N = {args.big_n}", "sim-s/wall-s"))
    for key, label, unit in labels:
        if key not in fig:
            continue
        v = fig[key]
        text = f"{v:>10.2f}" if unit == "s" else f"{v:>10,.0f}"
        print(f"  {label:<42s} {text} {unit:<13s} load {fig['load_' + key]:.2f}")
    if "full_rect_wall_s" in fig:
        print(f"    {fig['full_rect_runs']} whole rect runs in {fig['full_rect_wall_s']:.1f} s of wall time")
    for r in fig["rounds"]:
        print(f"    round: {r['workers']} worker(s) {r['sim_s_per_wall_s']:>10,.0f} sim-s/wall-s in {r['wall_s']:.2f} s, "
              f"load {r['load_avg_1min']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
