"""`hil sim`: closed loop with the float64 reference (no link); prints metrics, optionally plots."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from plant.errors import PlantError
from plant.params import ControllerParams
from plant.profiles import profile
from plant.robot_ideal import IDEAL_HELP, parse_ideal
from plant.world import WorldConfig

from .. import settings
from ..session.config import physics_rate_for
from ..settings import CONTROLLERS, COMPARED

# the true errors (true - desired) and the estimate's (estimate - desired: what the controller believes;
# estimate - true: odometry), for either profile
JSON_KEYS = ("rms_position_error_m", "max_position_error_m", "rms_heading_error_deg", "energy_tau2",
             "final_position_error_m", "boundary_contacts", "sim_s", "wall_s", "rms_est_error_m",
             "rms_odometry_error_m", "final_odometry_error_m", "rms_est_heading_error_deg")
# the body that ran (plant.world.config_body): wheel_radius_m, mass_total_kg, wheelbase_m, track_m, either profile
BODY_JSON_KEY = "body"
# printed in addition for --profile robot
ROBOT_JSON_KEYS = ("profile", "ideal", "heading_drift_deg", "saturation_s", "current_limit_s", "driver_peak_w", "slip_time_s",
                   "slip_m", "electrical_energy_j", "battery_v_final", "battery_soc_used", "logic_battery_v_final",
                   "brownout_s", "encoder_edges_lost",
                   "ranger_timeouts", "lambda_hat_final", "lambda_hat_peak", "lambda_true_final")


# the run settings `hil sim` takes (no link: no baud)
SIM_SETTINGS = ("profile", "scenario", "controller", "uncertainty", "variation", "rate_hz", "duration_s", "seed",
                "params", "robot_toml")


class _ArgError(Exception):
    """An argument error to report in one line with exit code 2."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the `hil sim` options to a parser."""
    settings.add_run_arguments(parser, fields=SIM_SETTINGS, controllers=(*CONTROLLERS, "both"),
                               controller_default="both")
    parser.add_argument("--ideal", nargs="?", const="all", default=None, metavar="LIST", help=IDEAL_HELP)
    parser.add_argument("--cruise", type=float, default=None, metavar="M/S",
                        help="cruise speed of the trajectory (default: the scenario's, 0.5 m/s, field 0.3; the robot "
                             "profile caps it at the 0.3 m/s its motors can follow, plant/robot.toml [trajectory])")
    parser.add_argument("--physics-rate", type=float, default=None,
                        help="RK4 rate in Hz, a whole multiple of --rate (default 200, or the next multiple of --rate)")
    parser.add_argument("--no-noise", action="store_true", help="turn all sensor noise off")
    parser.add_argument("--json", action="store_true", help="print metrics as JSON")
    parser.add_argument("--plot", metavar="DIR", default=None, help="write the comparison figures (PNG) to DIR")
    parser.add_argument("--overwrite", action="store_true", help="with --plot: replace figures already in DIR")
    parser.add_argument("--table", action="store_true",
                        help="print the profile's results table (markdown): every scenario, H2 and AH2, uncertainty "
                             "0 and 20 %%, whole trajectories (other run options are ignored but --seed, --robot-toml, --duration)")
    parser.add_argument("--jobs", type=int, default=1, metavar="N", help="with --table: runs in parallel (default 1)")


def _controllers(name: str) -> list[str]:
    if name == "both":
        return list(COMPARED)
    if name in CONTROLLERS:
        return [name]
    raise _ArgError(f"--controller {name!r} unknown; use {', '.join(CONTROLLERS)} or both")


def _overrides(items: list[str]) -> dict[str, float]:
    out = {}
    for it in items:
        name, sep, val = it.partition("=")
        if not sep:
            raise _ArgError(f"--param {it!r} must look like NAME=VALUE, e.g. BETA=0.4")
        try:
            out[name.strip()] = float(val)
        except ValueError:
            raise _ArgError(f"--param {it!r}: {val!r} is not a number") from None
    return out


def run(args: argparse.Namespace) -> int:
    """Run the simulation(s) of the parsed arguments; 0 on success, 2 on an argument error."""
    from plant.batch import closed_loop      # the compiled kernel where it models the run, else the per-run loop
    try:             # hil.settings' checks, as hil run's and a campaign spec's
        settings.check_run(**{f: getattr(args, settings.setting(f).dest) for f in SIM_SETTINGS
                              if f not in ("controller", "params")})
    except PlantError as exc:
        print(f"hil sim: error: {exc}", file=sys.stderr)
        return 2
    if args.plot:            # every figure through the output rule, refused before anything runs
        from plant.plots import FIGURES

        from ..record.output import OutputError, check_output
        folder = Path(args.plot)
        if folder.exists() and not folder.is_dir():
            raise OutputError(f"--plot {folder} is a file, not a folder", "give a folder for the figures (made when missing)")
        for name in FIGURES:
            check_output(folder / name, args.overwrite, what="figure")
    if args.table:
        if args.jobs < 1:
            print(f"hil sim: error: --jobs {args.jobs} must be >= 1", file=sys.stderr)
            return 2
        from .sim_table import table
        try:
            print(table(args.profile, args.seed, str(args.robot_toml) if args.robot_toml else None, args.jobs, duration_s=args.duration))
        except PlantError as exc:
            print(f"hil sim: error: {exc}", file=sys.stderr)
            return 2
        return 0
    try:
        ctrls = _controllers(args.controller)
        if args.cruise is not None and not args.cruise > 0.0:
            raise _ArgError(f"--cruise {args.cruise!r} must be > 0 (m/s)")
        overrides = {} if args.cruise is None else {"cruise_speed": args.cruise}
        explicit = _overrides(args.param)                    # over the profile's table (hil.settings' precedence)
        cparams = ControllerParams.from_toml(**explicit)
        toml = str(args.robot_toml) if args.robot_toml is not None else None
        ideal = parse_ideal(args.ideal)
        if ideal and args.profile != "robot":
            raise _ArgError("--ideal needs --profile robot (the paper profile is the ideal limit)")
        if args.profile == "robot" and "rotor" not in ideal:  # a bad file or rate is an argument error, before any run
            from plant.robot_body import body_params
            from plant.robot_plant import check_physics_rate
            prof = profile(args.profile, toml)
            check_physics_rate(prof, body_params(prof), prof.physics.rate_hz)
        physics = args.physics_rate if args.physics_rate is not None else physics_rate_for(args.rate, 200.0)
        cfgs = [WorldConfig(scenario=args.scenario, controller=c, uncertainty=args.uncertainty, variation=args.variation,
                            seed=args.seed, control_rate_hz=args.rate, duration_s=args.duration, physics_rate_hz=physics,
                            sensor_noise=not args.no_noise, profile=args.profile, robot_toml=toml,
                            scenario_overrides=overrides, params=explicit, ideal=ideal) for c in ctrls]
    except (_ArgError, PlantError) as exc:
        print(f"hil sim: error: {exc}", file=sys.stderr)
        return 2
    results = {c.controller: closed_loop(c, cparams) for c in cfgs}
    keys = JSON_KEYS + (ROBOT_JSON_KEYS if args.profile == "robot" else ())
    from plant.world import config_body
    body = config_body(cfgs[0])                              # the body that ran (the same for every controller)
    if args.json:
        objs = {k: {**{key: r.metrics[key] for key in keys}, BODY_JSON_KEY: body} for k, r in results.items()}
        print(json.dumps(objs[ctrls[0]] if len(objs) == 1 else objs, indent=2))
    else:
        print(f"scenario {args.scenario}, uncertainty {args.uncertainty:g} ({args.variation}), seed {args.seed}, "
              f"profile {args.profile}" + (f", ideal {results[ctrls[0]].metrics['ideal']}" if args.profile == "robot" else ""))
        print("body: " + ", ".join(f"{k} {v:.4g}" for k, v in body.items()))
        print(f"{'metric':28s}" + "".join(f"{k.upper():>14s}" for k in results))
        for key in keys:
            if key not in ("profile", "ideal", "lambda_hat_final", "lambda_hat_peak", "lambda_true_final"):
                print(f"{key:28s}" + "".join(f"{r.metrics[key]:14.6g}" if r.metrics[key] is not None else f"{'-':>14s}"
                                             for r in results.values()))
    if args.plot:
        from plant.plots import plot_comparison

        from ..record.output import write_output
        paths = plot_comparison({k.upper(): r for k, r in results.items()}, Path(args.plot),
                                write=lambda path, png: write_output(path, png, args.overwrite, what="figure"))
        if not args.json:
            print("figures: " + ", ".join(str(p) for p in paths))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry point: python -m hil.cli.sim ..."""
    parser = argparse.ArgumentParser(prog="hil sim", description=__doc__)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
