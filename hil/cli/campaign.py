"""``hil campaign run SPEC --out RESULTS.parquet`` and ``hil campaign report RESULTS.parquet``.

run: exit 0 when every run finished and every gate passed, 1 when a run failed or a gate failed (one line
each), 2 when the spec or an option is bad, 130 on an interrupt (finished rows are kept: --resume continues).
report: exit 1 when a gate fails or the table holds failed runs, 2 when the file cannot be read.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

from .. import settings
from ..errors import ConfigError


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="action", metavar="ACTION", parser_class=type(p))
    r = sub.add_parser("run", help="run a campaign's grid of runs into a results table",
                       description="Run every run of a spec (a TOML file, a shipped spec name such as 'quick', or "
                                   "only options) into one results table.")
    r.add_argument("spec", nargs="?", default=None, help="spec TOML, or the name of a shipped spec (quick, readme)")
    r.add_argument("--out", type=Path, required=True, metavar="RESULTS", help="results file (.parquet, or .csv)")
    r.add_argument("--jobs", type=int, default=None, help="worker processes, each pinned to a core (default: cores)")
    r.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="run on a Dask cluster: tcp://HOST:8786 (an existing scheduler) or 'local' (a LocalCluster)")
    r.add_argument("--dask-timeout", type=float, default=10.0, metavar="SECONDS",
                   help="how long to try to reach the Dask scheduler (default 10)")
    r.add_argument("--coordinator", default=None, metavar="HOST:PORT",
                   help="target labgrid:* or labgrid:PLACE: the labgrid coordinator (default $LG_COORDINATOR)")
    r.add_argument("--resume", action="store_true", help="keep the rows already in RESULTS, run only the others")
    r.add_argument("--retry-errors", action="store_true", help="with --resume: run the failed rows again")
    r.add_argument("--mixed-revisions", action="store_true",
                   help="with --resume: keep rows made at another git revision (refused by default)")
    r.add_argument("--overwrite", action="store_true", help="replace an existing RESULTS")
    r.add_argument("--record-dir", type=Path, default=None, help="sim/host runs: one MCAP per run into this folder")
    r.add_argument("--batch", type=int, default=None, help="reference runs per task (default: from the size)")
    r.add_argument("--checkpoint", type=float, default=5.0, metavar="SECONDS",
                   help="rewrite RESULTS with the finished rows at most this often (default 5)")
    r.add_argument("--quiet", action="store_true", help="no progress line")
    r.add_argument("--json", action="store_true", help="print the outcome as JSON")
    g = r.add_argument_group("grid (each overrides the spec's axis; comma-separated values)")
    g.add_argument("--target", default=None, metavar="V[,V...]", help="reference, sim or host (default: the spec's, "
                                                                       "else reference)")
    settings.add_run_arguments(r, fields=(*settings.GRID_AXES, "rate_hz", "params"), grid=True,
                               controller_default=",".join(settings.COMPARED))
    g.add_argument("--seeds", default=None, metavar="A..B",
                   help=f"e.g. 0..99 (inclusive), or 0,5,7 (default: the spec's, else {settings.default('seed')})")
    g.add_argument("--firmware", action="append", default=[], metavar="FILE", help="a build to run (repeatable)")
    g.add_argument("--gate", action="append", default=[], metavar="METRIC[:A/B]:STAT<BOUND",
                   help="e.g. rms_position_error_m:ah2/h2:upper<0.5 (repeatable)")
    g.add_argument("--fail-seeds", default=None, metavar="SEEDS", help="runs of these seeds fail on purpose")
    rp = sub.add_parser("report", help="statistics, tables, figures and gates of a results table",
                        description="Per cell mean, std and 95 % bootstrap interval; AH2/H2 paired by seed; gates.")
    rp.add_argument("results", type=Path)
    rp.add_argument("--spec", default=None, help="take the gates from this spec (default: the one in RESULTS)")
    rp.add_argument("--metric", action="append", default=None, help="metrics to report (repeatable)")
    rp.add_argument("--markdown", type=Path, default=None, metavar="FILE", help="write the tables as Markdown")
    rp.add_argument("--plots", type=Path, default=None, metavar="DIR", help="write the figures (PNG)")
    rp.add_argument("--quote", default=None, metavar="COMMAND", help="the command to quote at the top of the Markdown")
    rp.add_argument("--mm", action="store_true", help="tables: metrics in metres (*_m) in millimetres")
    rp.add_argument("--json", action="store_true", help="print the statistics as JSON (SI units)")


def _clean(obj):
    """NaN and infinities as null: the JSON output stays standard JSON."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def _split(text: str) -> list:
    return [t.strip() for t in text.split(",") if t.strip()]


def _numbers(axis: str, text: str) -> list:
    try:
        return [float(t) for t in _split(text)]
    except ValueError:
        raise ConfigError(f"--{axis} {text!r}: not a list of numbers", f"write e.g. --{axis} 0,0.1,0.2") from None


GATE_RE = re.compile(r"^(?P<metric>[A-Za-z0-9_]+)(:(?P<ratio>[a-z0-9]+/[a-z0-9]+))?:(?P<stat>[a-z]+)<(?P<bound>[-+0-9.eE]+)$")


def parse_gate(text: str):
    from ..campaign.spec import Gate

    m = GATE_RE.match(text.strip())
    if not m:
        raise ConfigError(f"--gate {text!r} is not METRIC[:A/B]:STAT<BOUND", "write e.g. rms_position_error_m:ah2/h2:upper<0.5")
    return Gate(metric=m["metric"], below=float(m["bound"]), stat=m["stat"], ratio=m["ratio"])


def spec_from_args(args):
    """The spec file (or shipped name) with the command line's axes over it; validated."""
    from ..campaign.spec import CampaignSpec, default_spec_path, load_spec, parse_seeds, to_toml

    if args.spec:
        path = Path(args.spec)
        if not path.exists() and default_spec_path(args.spec).exists():
            path = default_spec_path(args.spec)
        spec = load_spec(path)
    else:
        spec = CampaignSpec()
    for axis in ("target", "scenario", "controller", "profile", "variation"):
        if getattr(args, axis) is not None:
            setattr(spec, axis, _split(getattr(args, axis)))
    if args.uncertainty is not None:
        spec.uncertainty = _numbers("uncertainty", args.uncertainty)
    if args.duration is not None:
        spec.duration_s = _numbers("duration", args.duration)
    if args.seeds is not None:
        spec.seeds = parse_seeds(_split(args.seeds) if "," in args.seeds else args.seeds)
    if args.fail_seeds is not None:
        spec.fail_seeds = parse_seeds(_split(args.fail_seeds) if "," in args.fail_seeds else args.fail_seeds)
    if args.rate is not None:
        spec.rate_hz = args.rate
    if args.firmware:
        spec.firmware = list(args.firmware)
    for item in args.param:
        name, sep, values = item.partition("=")
        if not sep:
            raise ConfigError(f"--param {item!r} is not NAME=V[,V...]", "write e.g. --param BETA=0.4,0.5")
        try:
            spec.params[name.strip()] = [float(t) for t in _split(values)]
        except ValueError:
            raise ConfigError(f"--param {item!r}: not a list of numbers", "write e.g. --param BETA=0.4,0.5") from None
    spec.gates = list(spec.gates) + [parse_gate(g) for g in args.gate]
    changed = any(getattr(args, a) is not None for a in ("target", "scenario", "controller", "profile", "variation",
                                                         "uncertainty", "duration", "seeds", "fail_seeds", "rate"))
    spec.validate()
    if changed or args.param or args.firmware or args.gate or not spec.source:
        spec.source = to_toml(spec)      # the results file keeps the grid that actually ran
    return spec


def _run(args) -> int:
    from ..campaign.driver import format_rate, run_campaign
    from ..campaign.executors import available_cores
    from ..campaign.report import build_report, evaluate_gates
    from ..campaign.results import check_target

    spec = spec_from_args(args)
    if args.jobs is not None and args.jobs < 1:
        raise ConfigError(f"--jobs {args.jobs} must be at least 1", "e.g. --jobs 2")
    if args.retry_errors and not args.resume:
        raise ConfigError("--retry-errors needs --resume", "add --resume")
    jobs = args.jobs or len(available_cores())
    kept = check_target(args.out, args.resume, args.overwrite)
    if args.record_dir is not None:
        args.record_dir.mkdir(parents=True, exist_ok=True)
    outcome = run_campaign(spec, args.out, kept, jobs=jobs, dask=args.dask, retry_errors=args.retry_errors,
                           mixed_revisions=args.mixed_revisions,
                           progress=not args.quiet, record_dir=str(args.record_dir) if args.record_dir else None,
                           batch=args.batch, checkpoint_s=args.checkpoint,
                           dask_timeout_s=args.dask_timeout, coordinator=args.coordinator)
    failed_rows = [r for r in outcome.rows if r.get("status") != "ok"]
    gates = evaluate_gates(build_report(outcome.rows), spec.gates) if spec.gates else []
    if args.json:
        json.dump(_clean({"out": str(args.out), "rows": len(outcome.rows), "ran": outcome.ran, "failed": len(failed_rows),
                   "wall_s": outcome.wall_s, "sim_s": outcome.sim_s, "sim_s_per_wall_s": outcome.sim_rate,
                   "gates": [{"gate": g.gate.describe(), "passed": g.passed, "detail": g.detail} for g in gates]}),
                  sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(f"wrote {args.out}: {len(outcome.rows)} rows ({outcome.ran} run now, {len(outcome.rows) - outcome.ran} kept), "
              f"{len(failed_rows)} failed, {outcome.wall_s:.1f} s wall, {format_rate(outcome.sim_rate)} sim-s/wall-s")
    return _verdict(failed_rows, gates)


def _verdict(failed_rows: list, gates: list) -> int:
    """Exit 1 with one line per failed criterion (failed runs, then each failed gate); else 0."""
    code = 0
    if failed_rows:
        first = failed_rows[0]
        print(f"hil campaign: {len(failed_rows)} run(s) failed; first: run {first['run_id']} "
              f"(seed {first.get('seed')}): {first.get('error')}", file=sys.stderr)
        code = 1
    for g in gates:
        if not g.passed:
            print(f"hil campaign: gate failed: {g.gate.describe()}: {g.detail}", file=sys.stderr)
            code = 1
    return code


def _report(args) -> int:
    from ..campaign.report import DEFAULT_METRICS, build_report, evaluate_gates, render_markdown, render_text, write_plots
    from ..campaign.results import read_results
    from ..campaign.spec import load_spec, default_spec_path, spec_from_dict
    import tomllib

    rows, spec_text = read_results(args.results)
    if args.spec:
        path = Path(args.spec)
        spec = load_spec(path if path.exists() or not default_spec_path(args.spec).exists() else default_spec_path(args.spec))
    elif spec_text:
        spec = spec_from_dict(tomllib.loads(spec_text), source=spec_text, origin=str(args.results))
    else:
        spec = None
    rep = build_report(rows, tuple(args.metric) if args.metric else DEFAULT_METRICS, mm=args.mm)
    gates = evaluate_gates(rep, spec.gates) if spec is not None and spec.gates else []
    if args.json:
        out = {"rows": len(rows), "ok": rep.n_ok, "failed": rep.n_failed, "axes": rep.shown,
               "cells": {m: [{"key": list(c.key), "n": c.n, "mean": c.mean, "std": c.std, "ci": [c.lo, c.hi]}
                             for c in rep.cells[m]] for m in rep.metrics},
               "pairs": {m: [{"key": list(p.key), "n": p.n, "ratio": p.ratio, "ci": [p.lo, p.hi], "wilcoxon_p": p.p,
                              "mean_a": p.mean_a, "mean_b": p.mean_b}
                             for p in rep.pairs[m]] for m in rep.metrics},
               "gates": [{"gate": g.gate.describe(), "passed": g.passed, "detail": g.detail} for g in gates]}
        json.dump(_clean(out), sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(render_text(rep))
        for g in gates:
            print(f"gate {'passed' if g.passed else 'FAILED'}: {g.gate.describe()}: {g.detail}")
    if args.markdown:
        args.markdown.write_text(render_markdown(rep, args.quote))
    if args.plots:
        write_plots(rep, args.plots)
    return _verdict([r for r in rows if r.get("status") != "ok"], gates)


def run(args) -> int:
    if args.action == "run":
        return _run(args)
    if args.action == "report":
        return _report(args)
    print("hil campaign: give an action: run or report (see 'hil campaign --help')", file=sys.stderr)
    return 2
