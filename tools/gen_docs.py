"""The result tables of docs/*.md, generated from the files they come from (campaign Parquet, measured JSON,
`hil bench --json`), so no figure in docs/ is copied by hand.

A generated block in a Markdown file reads

    <!-- generated: KIND SOURCE [ARG] -->
    ...the table...
    <!-- end generated -->

    python tools/gen_docs.py            rewrite every block from its source
    python tools/gen_docs.py --check    exit 1 naming each block that differs (tests/meta/test_docs.py)
    python tools/gen_docs.py --measure reference-robot|reference-paper|bench
                                        run `hil sim --table`'s configurations (or `hil bench --json`) and
                                        write docs/data/NAME.json

Kinds: `sim-table` (a docs/data/reference-*.json, as `hil sim --table` prints it), `ratios` (AH2/H2 of a
metric, paired by seed, from a campaign's Parquet), `loop` (in-the-loop sessions of a campaign's Parquet),
`bench` (the figures of a `hil bench --json` file).

May import: hil.cli, hil.campaign, hil.session and plant (the tables they compute), and the standard library.
"""
from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DOCS = ROOT / "docs"
BLOCK = re.compile(r"(<!-- generated: (?P<spec>[^>]*?) -->\n)(?P<body>.*?)(<!-- end generated -->)", re.S)


def _sig(v: float) -> str:
    """Three significant digits, trailing zeros kept (0.930, 11.0)."""
    return f"{v:#.3g}".rstrip(".")


def _p(p: float) -> str:
    return "-" if not math.isfinite(p) else re.sub(r"e-0*(\d)", r"e-\1", f"{p:.2g}")


def sim_table(source: Path) -> str:
    """A `hil sim --table` run kept as JSON: its title line and table, formatted by hil.cli.sim_table."""
    from hil.cli.sim_table import format_rows
    from plant.world import WorldConfig

    data = json.loads(source.read_text())
    cfgs = [WorldConfig(**run["config"]) for run in data["runs"]]
    return (f"Profile {data['profile']}, seed {data['seed']}, whole trajectories, the float64 reference in the loop "
            f"(`{data['command']}`, revision {data['git_revision']}):\n\n"
            + format_rows(cfgs, [run["figures"] for run in data["runs"]]) + "\n")


def ratios(source: Path, metric: str) -> str:
    """AH2/H2 of a metric per (profile, variation) row and uncertainty column, paired by seed, with its 95 %
    interval; bold where H2 is better (the whole interval above 1); Wilcoxon p over the row."""
    from hil.campaign.results import read_results
    from hil.campaign.stats import paired_stats

    rows, _ = read_results(source)
    pairs = paired_stats(rows, metric, ["profile", "variation", "uncertainty", "controller"])
    by_row: dict = {}
    for ps in pairs:
        by_row.setdefault(ps.key[:2], {})[ps.key[2]] = ps
    uncs = sorted({ps.key[2] for ps in pairs})
    revs = sorted({r["git_revision"] for r in rows})
    n = sorted({ps.n for ps in pairs})
    lines = [f"AH2/H2 {metric}, {len(rows):,} runs ({'-'.join(map(str, n))} seeds per cell) at revision "
             f"{', '.join(revs)}, from `{source.relative_to(ROOT)}`:", "",
             "| profile | variation | " + " | ".join(f"{u:.0%}" for u in uncs) + " | Wilcoxon p |",
             "|---|---|" + "---|" * (len(uncs) + 1)]
    for (prof, var), cells in sorted(by_row.items()):
        texts = []
        for u in uncs:
            ps = cells.get(u)
            if ps is None:
                texts.append("-")
                continue
            t = f"{_sig(ps.ratio)} [{_sig(ps.lo)}, {_sig(ps.hi)}]"
            texts.append(f"**{t}**" if ps.lo > 1.0 else t)
        ps_ = sorted(c.p for c in cells.values() if math.isfinite(c.p))
        p = "-" if not ps_ else _p(ps_[0]) if _p(ps_[0]) == _p(ps_[-1]) else f"{_p(ps_[0])} to {_p(ps_[-1])}"
        lines.append(f"| {prof} | {var} | " + " | ".join(texts) + f" | {p} |")
    return "\n".join(lines) + "\n"


LOOP_COLUMNS = (("RMS err (mm)", "rms_position_error_m", 1000.0), ("max err (mm)", "max_position_error_m", 1000.0),
                ("final err (mm)", "final_position_error_m", 1000.0), ("RMS heading (deg)", "rms_heading_error_deg", 1.0),
                ("energy", "energy_tau2", 1.0), ("wall contacts", "boundary_contacts", 1.0),
                ("fw vs float64 torque (N m)", "ref_torque_max_abs_err", 1.0),
                ("step cycles max", "step_cycles_max", 1.0), ("verdict", "ok", None))


def loop(source: Path) -> str:
    """In-the-loop sessions (a campaign on --target sim): one row each."""
    from hil.campaign.results import read_results

    rows, _ = read_results(source)
    rows = sorted(rows, key=lambda r: (r["profile"], r["scenario"], r["controller"] != "h2", r["seed"]))
    revs = sorted({r["git_revision"] for r in rows})
    lines = [f"{len(rows)} sessions of the AVR build under simavr at revision {', '.join(revs)}, from "
             f"`{source.relative_to(ROOT)}`:", "",
             "| profile | scenario | controller | unc. | variation | s | " + " | ".join(h for h, _, _ in LOOP_COLUMNS) + " |",
             "|---|---|---|---|---|---|" + "---|" * len(LOOP_COLUMNS)]
    for r in rows:
        cells = []
        for _, key, scale in LOOP_COLUMNS:
            v = r.get(key)
            if scale is None:
                cells.append("pass" if r.get("status") == "ok" else "fail")
            elif not isinstance(v, (int, float)) or not math.isfinite(v):
                cells.append("-")
            elif key in ("boundary_contacts", "step_cycles_max"):
                cells.append(f"{int(v):,}")
            else:
                cells.append(_sig(scale * v) if abs(scale * v) >= 1e-3 else f"{scale * v:.1g}")
        lines.append(f"| {r['profile']} | {r['scenario']} | {r['controller'].upper()} | {r['uncertainty']:.0%} | "
                     f"{r['variation']} | {r['sim_s']:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def bench(source: Path) -> str:
    """The figures of one `hil bench --json` run, by key (units as its keys name them), with their targets."""
    data = json.loads(source.read_text())
    meta, targets = data.get("meta", {}), data.get("targets", {})
    lines = [f"`hil bench --json` at revision {meta.get('git_revision', '?')}, {meta.get('date', '?')[:10]}, load "
             f"average {meta.get('load_avg_1min', '?')} at its end, from `{source.relative_to(ROOT)}`:", "",
             "| key | value | target | met |", "|---|---|---|---|"]
    for key in sorted(k for k in data if k not in BENCH_PARTS):
        v, t = data[key], targets.get(key, {})
        goal = "" if t.get("target") is None else f"{'<=' if t.get('better') == 'lower' else '>='} {_num(t['target'])}"
        met = "" if t.get("met") is None else "yes" if t["met"] else "**no**"
        lines.append(f"| `{key}` | {_num(v)} | {goal} | {met} |")
    return "\n".join(lines) + "\n"


BENCH_PARTS = ("targets", "float_ops", "meta", "notes", "hotspots", "hotspots_busiest")


def _num(v) -> str:
    if isinstance(v, bool) or v is None:
        return "-" if v is None else str(v)
    if isinstance(v, int):
        return f"{v:,}"
    if isinstance(v, float):
        return "-" if not math.isfinite(v) else f"{v:,.0f}" if abs(v) >= 1000 else _sig(v)
    return str(v)


def measure_bench() -> Path:
    """`hil bench --json` into docs/data/bench.json, without this machine's name and paths."""
    done = subprocess.run([sys.executable, "-m", "hil", "bench", "--json", "--quiet"], cwd=ROOT, capture_output=True,
                          text=True)
    if done.returncode not in (0, 1):
        raise SystemExit(f"hil bench failed: {done.stderr.strip()}")
    data = json.loads(done.stdout)
    meta = data.get("meta", {})
    meta.pop("host", None)
    if "elf" in meta:
        meta["elf"] = str(Path(meta["elf"]).resolve().relative_to(ROOT)) if Path(meta["elf"]).is_absolute() else meta["elf"]
    out = DOCS / "data" / "bench.json"
    out.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    return out


KINDS = {"sim-table": sim_table, "ratios": ratios, "loop": loop, "bench": bench}


def render(spec: str) -> str:
    kind, source, *args = spec.split()
    return KINDS[kind](ROOT / source, *args)


def regenerate(text: str) -> str:
    """The Markdown text with every generated block rewritten from its source."""
    return BLOCK.sub(lambda m: m.group(1) + render(m.group("spec")) + m.group(4), text)


def blocks(path: Path) -> list[tuple[str, str, str]]:
    """(spec, body as written, body regenerated) of each generated block of a file."""
    return [(m.group("spec"), m.group("body"), render(m.group("spec"))) for m in BLOCK.finditer(path.read_text())]


def git_revision() -> str:
    """The revision as a campaign row and a recording state it (with -dirty for uncommitted changes)."""
    from hil.session import git_revision as revision

    return revision()


def measure_reference(profile: str, jobs: int = 2) -> Path:
    """`hil sim --table --profile PROFILE --seed 0` with every run's figures kept (docs/data/reference-PROFILE.json)."""
    from concurrent.futures import ProcessPoolExecutor
    from dataclasses import asdict

    from hil.cli.sim_table import configs, row_figures

    cfgs = configs(profile, 0)
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        figures = list(pool.map(row_figures, cfgs))
    keep = ("scenario", "controller", "uncertainty", "variation", "seed", "profile")
    runs = [{"config": {k: asdict(c)[k] for k in keep},
             "figures": {k: v for k, v in f.items() if isinstance(v, (int, float)) and k != "wall_s"}}
            for c, f in zip(cfgs, figures)]
    out = DOCS / "data" / f"reference-{profile}.json"
    data = {"profile": profile, "seed": 0, "command": f"hil sim --table --profile {profile} --seed 0",
            "git_revision": git_revision(), "runs": runs}
    out.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    return out


def main(argv: list[str]) -> int:
    if argv[:1] == ["--measure"] and len(argv) == 2 and argv[1].startswith("reference-"):
        print(measure_reference(argv[1].split("-", 1)[1]))
        return 0
    if argv == ["--measure", "bench"]:
        print(measure_bench())
        return 0
    check = argv == ["--check"]
    if argv and not check:
        print(__doc__, file=sys.stderr)
        return 2
    stale = []
    for path in sorted(DOCS.glob("*.md")):
        text = path.read_text()
        new = regenerate(text)
        if new != text:
            stale.append(path.relative_to(DOCS.parent))
            if not check:
                path.write_text(new)
    if check and stale:
        print("docs differ from their sources: " + ", ".join(map(str, stale))
              + " (run python tools/gen_docs.py)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
