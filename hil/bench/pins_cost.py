"""What pin-level emulation costs: `--io pins` beside `--io serial`, same scenario, rounds alternated.

Per simulated second: wall time, the bridge process's CPU time (simavr executing the firmware and
serving its pins), the rig's own CPU time; and for pins mode the input edges, TRIG pulses and the CPU's
awake fraction. Run side by side in one process so the machine's load touches both alike.

    python -m hil.bench.pins_cost [--duration 10] [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import resource
import time
from pathlib import Path

from hil.bench.errors import BenchError
from hil.paths import FIRMWARE_ELF, ROBOT_ELF


def one_session(io: str, duration_s: float, elf: Path) -> dict:
    """One field AH2 session on the robot profile; its cost per simulated second."""
    from hil.session import Session, SessionConfig

    cfg = SessionConfig(target="sim", scenario="field", controller="ah2", duration_s=duration_s, elf=elf,
                        profile="robot", io=io, float64_twin=False)
    self0, kids0 = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    wall0 = time.perf_counter()
    result = Session(cfg).run()
    wall = time.perf_counter() - wall0
    self1, kids1 = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    if not result.timing.get("steps") or result.timing.get("replies") != result.timing["steps"]:
        # the cost counts only when the firmware answered every period (the tracking verdict is not the point:
        # the robot profile's serial mode misses it on field beyond ~4 s, see README "Pins")
        raise BenchError(f"the {io} benchmark session left periods unanswered", f"run 'hil run --io {io}' to see why")
    sim_s = result.metrics["sim_s"]
    out = {"wall_per_sim_s": wall / sim_s,
           "bridge_cpu_per_sim_s": (kids1.ru_utime + kids1.ru_stime - kids0.ru_utime - kids0.ru_stime) / sim_s,
           "rig_cpu_per_sim_s": (self1.ru_utime + self1.ru_stime - self0.ru_utime - self0.ru_stime) / sim_s,
           "step_cycles_max": result.timing.get("step_cycles_max"), "sim_s": sim_s,
           "rms_position_error_m": result.metrics["rms_position_error_m"]}
    if io == "pins":
        m = result.metrics
        out.update(edges_per_sim_s=m["pin_edges_in"] / sim_s, trig_per_sim_s=m["trig_pulses"] / sim_s,
                   awake_fraction=m["awake_fraction"])
    return out


def measure(duration_s: float = 10.0, rounds: int = 3, serial_elf: Path = FIRMWARE_ELF,
            pins_elf: Path = ROBOT_ELF) -> dict:
    """Rounds of (serial, pins) alternated; each figure the median over rounds; ratios pins / serial."""
    if not Path(pins_elf).exists():
        raise BenchError(f"{pins_elf} is missing (the robot board's build)", "run make build")
    runs: dict[str, list[dict]] = {"serial": [], "pins": []}
    for _ in range(max(1, rounds)):
        runs["serial"].append(one_session("serial", duration_s, serial_elf))
        runs["pins"].append(one_session("pins", duration_s, pins_elf))
    out: dict = {"duration_s": duration_s, "rounds": len(runs["pins"]), "load_avg_1min": os.getloadavg()[0]}
    for io, rows in runs.items():
        for key in rows[0]:
            vals = sorted(r[key] for r in rows if r[key] is not None)
            if vals:
                out[f"{io}_{key}"] = vals[len(vals) // 2]
    out["pins_over_serial_bridge_cpu"] = out["pins_bridge_cpu_per_sim_s"] / out["serial_bridge_cpu_per_sim_s"]
    out["pins_over_serial_wall"] = out["pins_wall_per_sim_s"] / out["serial_wall_per_sim_s"]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hil.bench.pins_cost", description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds per session")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    res = measure(args.duration, args.rounds)
    for key, value in res.items():
        print(f"{key:36s} {value:.4g}" if isinstance(value, float) else f"{key:36s} {value}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
