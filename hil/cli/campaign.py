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
    rp.add_argument("--overwrite", action="store_true", help="replace an existing --markdown file or figures")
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


def spec_path(name):
    """The spec file a SPEC argument names: the file, or a shipped spec by name (None for no spec)."""
    from ..campaign.spec import default_spec_path

    if not name:
        return None
    path = Path(name)
    if not path.exists() and default_spec_path(name).exists():
        return default_spec_path(name)
    return path


def spec_from_args(args):
    """The spec file (or shipped name) with the command line's axes over it; validated."""
    from ..campaign.spec import CampaignSpec, load_spec, parse_seeds, to_toml

    path = spec_path(args.spec)
    if path is not None:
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


DASK_ADDRESS_RE = re.compile(r"^((tcp|tls|inproc|ucx|ws|wss)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):[0-9]{1,5}$")


def check_run_options(args) -> None:
    """The options no spec validation sees, each refused with one line (exit 2) before anything runs."""
    if args.jobs is not None and args.jobs < 1:
        raise ConfigError(f"--jobs {args.jobs} must be at least 1", "e.g. --jobs 2")
    if args.batch is not None and args.batch < 1:
        raise ConfigError(f"--batch {args.batch} must be at least 1", "e.g. --batch 16, or leave it out")
    if not (math.isfinite(args.checkpoint) and args.checkpoint >= 0):
        raise ConfigError(f"--checkpoint {args.checkpoint!r} is not a number of seconds >= 0", "e.g. --checkpoint 5")
    if not (math.isfinite(args.dask_timeout) and args.dask_timeout > 0):
        raise ConfigError(f"--dask-timeout {args.dask_timeout!r} is not a positive number of seconds",
                          "e.g. --dask-timeout 10")
    if args.dask is not None and args.dask != "local" and not DASK_ADDRESS_RE.match(args.dask):
        raise ConfigError(f"--dask {args.dask!r} is not a scheduler address",
                          "give tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786) or 'local'")
    if args.retry_errors and not args.resume:
        raise ConfigError("--retry-errors needs --resume", "add --resume")
    if args.record_dir is not None and args.record_dir.exists() and not args.record_dir.is_dir():
        raise ConfigError(f"--record-dir {args.record_dir} is a file, not a folder",
                          "give a folder (it is created when missing)")


def _inputs(args, spec) -> list:
    """The files a campaign reads: no output may be one of them."""
    found = [spec_path(args.spec)] if args.spec else []
    return found + [Path(f) for f in spec.firmware]


def _run(args) -> int:
    from ..campaign.driver import format_rate, run_campaign
    from ..campaign.executors import available_cores
    from ..campaign.report import build_report, evaluate_gates
    from ..campaign.results import check_target

    check_run_options(args)
    spec = spec_from_args(args)
    jobs = args.jobs or len(available_cores())
    kept = check_target(args.out, args.resume, args.overwrite, inputs=_inputs(args, spec))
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
    from ..campaign.report import (DEFAULT_METRICS, build_report, check_plot_files, check_plots_folder,
                                   evaluate_gates, render_markdown, render_text, write_plots)
    from ..campaign.results import read_results
    from ..campaign.spec import load_spec, spec_from_dict
    from ..record.output import check_output, write_output
    import tomllib

    rows, spec_text = read_results(args.results)
    inputs = [args.results] + ([spec_path(args.spec)] if args.spec else [])
    if args.markdown is not None:
        check_output(args.markdown, args.overwrite, inputs, what="--markdown")
    if args.plots is not None:
        check_plots_folder(args.plots, inputs)
    if args.spec:
        spec = load_spec(spec_path(args.spec))
    elif spec_text:
        spec = spec_from_dict(tomllib.loads(spec_text), source=spec_text, origin=str(args.results))
    else:
        spec = None
    if args.metric:
        check_metrics(rows, args.metric)
    rep = build_report(rows, tuple(args.metric) if args.metric else DEFAULT_METRICS, mm=args.mm)
    if args.plots is not None:
        check_plot_files(rep, args.plots, args.overwrite, inputs)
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
    if args.markdown is not None:
        write_output(args.markdown, render_markdown(rep, args.quote), args.overwrite, inputs, what="--markdown")
    if args.plots is not None:
        write_plots(rep, args.plots, args.overwrite, inputs)
    return _verdict([r for r in rows if r.get("status") != "ok"], gates)


def check_metrics(rows: list, metrics: list) -> None:
    """Each --metric is a numeric column of the table: an unknown name is refused, not reported as nothing."""
    known = sorted({k for r in rows for k in r})
    for m in metrics:
        if m not in known:
            shown = ", ".join(k for k in known if k.endswith(("_m", "_tau2")))[:200] or ", ".join(known)[:200]
            raise ConfigError(f"--metric {m!r} is not a figure of the results table", f"choose one of {shown}")


def run(args) -> int:
    if args.action == "run":
        return _run(args)
    if args.action == "report":
        return _report(args)
    print("hil campaign: give an action: run or report (see 'hil campaign --help')", file=sys.stderr)
    return 2
