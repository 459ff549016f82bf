"""``python -m hil.bench.soak``: one long emulated session with the rig's memory and file descriptors sampled.

A day on a board must not grow the rig: this runs a session (default a 1-hour one on the host build; --target
sim for simavr) and samples this process's resident memory (RSS) and open file descriptors every few
simulated seconds. After the warm-up (the first --warmup fraction of the session: imports, caches, the
bounded logs filling) the growth is the least-squares slope of RSS over control steps, in bytes per step and
MB per hour of session. Exit 0 when the growth after warm-up stays within --max-growth-mb, 1 when it does
not, 2 when the session could not run.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import asdict, dataclass, field


def rss_bytes() -> int:
    """Resident set size of this process (Linux /proc)."""
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


@dataclass
class Soak:
    """Samples (sim seconds, steps, RSS bytes, fds) and the growth after warm-up."""

    target: str
    duration_s: float
    rate_hz: float
    samples: list = field(default_factory=list)
    warmup: float = 0.25
    wall_s: float = 0.0

    def after_warmup(self) -> list:
        cut = self.warmup * self.duration_s
        return [s for s in self.samples if s[0] >= cut]

    def slope_b_per_step(self) -> float:
        """Least-squares slope of RSS over steps, after warm-up (nan with fewer than 3 samples)."""
        pts = self.after_warmup()
        if len(pts) < 3:
            return float("nan")
        xs, ys = [p[1] for p in pts], [p[2] for p in pts]
        mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
        sxx = sum((x - mx) ** 2 for x in xs)
        return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx else float("nan")

    def figures(self) -> dict:
        pts = self.after_warmup()
        slope = self.slope_b_per_step()
        first, last = self.samples[0], self.samples[-1]
        return {"target": self.target, "duration_s": self.duration_s, "steps": last[1], "wall_s": self.wall_s,
                "rss_start_mb": first[2] / 1e6, "rss_warm_mb": pts[0][2] / 1e6 if pts else None,
                "rss_end_mb": last[2] / 1e6, "rss_growth_after_warmup_mb": (last[2] - pts[0][2]) / 1e6 if pts else None,
                "slope_b_per_step": slope, "slope_mb_per_hour": slope * self.rate_hz * 3600 / 1e6,
                "fds_start": first[3], "fds_end": last[3], "fds_max": max(s[3] for s in self.samples),
                "samples": len(self.samples)}


def run_soak(target: str = "host", duration_s: float = 3600.0, every_s: float = 10.0, warmup: float = 0.25,
             scenario: str = "rect", rate_hz: float = 100.0) -> Soak:
    """One session of duration_s simulated seconds, sampled every every_s simulated seconds."""
    from ..session import Session, SessionConfig, VerdictCriteria

    soak = Soak(target, duration_s, rate_hz, warmup=warmup)
    next_at = [0.0]

    def sample(t: float, total: float, extra: dict) -> None:
        if t >= next_at[0]:
            soak.samples.append((t, int(round(t * rate_hz)), rss_bytes(), open_fds()))
            next_at[0] = t + every_s

    # memory is what this measures, not tracking: the verdict's error limits are opened
    cfg = SessionConfig(target=target, scenario=scenario, duration_s=duration_s, rate_hz=rate_hz,
                        verdict=VerdictCriteria(max_rms_position_error_m=1e3, max_position_error_m=1e3,
                                                min_reply_fraction=0.5))
    t0 = time.monotonic()
    Session(cfg, progress=sample).run()
    soak.samples.append((duration_s, int(round(duration_s * rate_hz)), rss_bytes(), open_fds()))
    soak.wall_s = time.monotonic() - t0
    return soak


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hil.bench.soak", description=__doc__.splitlines()[0])
    p.add_argument("--target", default="host", choices=("host", "sim"), help="emulated board (default host)")
    p.add_argument("--duration", type=float, default=3600.0, help="simulated seconds (default 3600: one hour)")
    p.add_argument("--every", type=float, default=10.0, help="sample every this many simulated seconds")
    p.add_argument("--warmup", type=float, default=0.25, help="fraction of the session counted as warm-up")
    p.add_argument("--scenario", default="rect")
    p.add_argument("--max-growth-mb", type=float, default=5.0,
                   help="RSS growth after warm-up that fails the soak (default 5 MB)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    if not (args.duration > 0 and args.every > 0 and 0 <= args.warmup < 1):
        print("soak: error: --duration and --every must be positive, --warmup in [0, 1)", file=sys.stderr)
        return 2
    from ..errors import UserError

    try:
        soak = run_soak(args.target, args.duration, args.every, args.warmup, args.scenario)
    except UserError as exc:
        print(f"soak: error: {exc}", file=sys.stderr)
        return 2
    fig = soak.figures()
    if args.json:
        json.dump({**fig, "samples_raw": soak.samples}, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(f"{'sim s':>8} {'steps':>9} {'RSS MB':>8} {'fds':>4}")
        for t, k, rss, fds in soak.samples[:: max(1, len(soak.samples) // 20)] + soak.samples[-1:]:
            print(f"{t:8.0f} {k:9d} {rss / 1e6:8.2f} {fds:4d}")
        print(f"soak {fig['target']} {fig['duration_s']:g} s ({fig['steps']} steps, {fig['wall_s']:.0f} s wall): "
              f"RSS {fig['rss_start_mb']:.1f} -> {fig['rss_warm_mb']:.1f} (warm) -> {fig['rss_end_mb']:.1f} MB, "
              f"growth after warm-up {fig['rss_growth_after_warmup_mb']:.2f} MB, slope {fig['slope_b_per_step']:.1f} "
              f"B/step ({fig['slope_mb_per_hour']:.2f} MB/h); fds {fig['fds_start']} -> {fig['fds_end']} "
              f"(max {fig['fds_max']}); load {os.getloadavg()[0]:.1f}")
    growth = fig["rss_growth_after_warmup_mb"]
    return 0 if growth is not None and growth <= args.max_growth_mb else 1


if __name__ == "__main__":
    sys.exit(main())
