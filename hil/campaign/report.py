"""The report of a results table: cell statistics and paired AH2/H2 comparisons as a terminal table and as
Markdown, the figures (distribution per cell, ratio against uncertainty with its band), and the gates."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from .spec import Gate
from .stats import axis_columns, cell_stats, gate_value, paired_stats, select, varying_axes

DEFAULT_METRICS = ("rms_position_error_m", "max_position_error_m", "final_position_error_m", "energy_tau2")


@dataclass
class Report:
    """Everything `hil campaign report` shows, computed once."""

    rows: list
    metrics: tuple
    axes: list           # all axes of the table
    shown: list          # the axes that vary (the columns of the tables)
    cells: dict          # metric -> [CellStats]
    pairs: dict          # metric -> [PairStats]
    n_ok: int
    n_failed: int
    mm: bool = False     # show metrics in metres (*_m) in millimetres

    def scale(self, metric: str) -> tuple[float, str]:
        """(factor, label) a metric is shown with."""
        if self.mm and metric.endswith("_m"):
            return 1000.0, f"{metric[:-2]} (mm)"
        return 1.0, metric


def build_report(rows: list, metrics: tuple = DEFAULT_METRICS, mm: bool = False) -> Report:
    axes = axis_columns(rows)
    ok = [r for r in rows if r.get("status") == "ok"]
    metrics = tuple(m for m in metrics if any(isinstance(r.get(m), (int, float)) for r in ok))
    shown = varying_axes(ok, axes) or ["scenario"]
    cells = {m: cell_stats(rows, m, shown) for m in metrics}
    pair_axes = shown if "controller" in shown else shown + ["controller"]
    pairs = {m: paired_stats(rows, m, pair_axes) for m in metrics}
    return Report(rows, metrics, axes, shown, cells, pairs, len(ok), len(rows) - len(ok), mm)


def _fmt(v: float) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.4g}"


def _key_text(v) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, str) and len(v) == 64:     # a sha256: its head is enough to tell builds apart
        return v[:12]
    return str(v)


def advantage(lo: float, hi: float) -> str:
    """Where AH2's advantage holds (the whole 95 % interval of AH2/H2 below 1: `yes`), is reversed (above 1:
    `no, H2`) or is not shown (the interval holds 1: `no difference`); `?` without an interval."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "?"
    return "yes" if hi < 1.0 else "no, H2" if lo > 1.0 else "no difference"


def tables(rep: Report) -> list[tuple[str, list, list]]:
    """(title, header, rows of text) for each table of the report."""
    out = []
    for m in rep.metrics:
        f, label = rep.scale(m)
        head = rep.shown + ["n", "mean", "std", "95 % CI"]
        body = [[_key_text(k) for k in c.key] + [str(c.n), _fmt(f * c.mean), _fmt(f * c.std),
                                                  f"[{_fmt(f * c.lo)}, {_fmt(f * c.hi)}]"]
                for c in rep.cells[m]]
        out.append((f"{label} per cell", head, body))
    for m in rep.metrics:
        if not rep.pairs[m]:
            continue
        f, label = rep.scale(m)
        other = [a for a in (rep.shown if "controller" in rep.shown else rep.shown + ["controller"]) if a != "controller"]
        head = other + ["seeds", "H2 mean", "AH2 mean", "AH2/H2", "95 % CI", "Wilcoxon p", "AH2 better?"]
        body = [[_key_text(k) for k in p.key] + [str(p.n), _fmt(f * p.mean_b), _fmt(f * p.mean_a), _fmt(p.ratio),
                                                  f"[{_fmt(p.lo)}, {_fmt(p.hi)}]", _fmt(p.p), advantage(p.lo, p.hi)]
                for p in rep.pairs[m]]
        out.append((f"{label}: AH2 / H2, paired by seed", head, body))
    return out


def text_table(title: str, head: list, body: list) -> str:
    widths = [max(len(str(x)) for x in col) for col in zip(head, *body)] if body else [len(h) for h in head]
    line = lambda cells: "  ".join(str(c).ljust(w) for c, w in zip(cells, widths))
    return "\n".join([title, line(head), line(["-" * w for w in widths])] + [line(r) for r in body])


def markdown_table(title: str, head: list, body: list) -> str:
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)] + ["| " + " | ".join(r) + " |" for r in body]
    return f"### {title}\n\n" + "\n".join(rows) + "\n"


def render_text(rep: Report) -> str:
    parts = [f"{len(rep.rows)} runs: {rep.n_ok} ok, {rep.n_failed} failed"]
    parts += [text_table(*t) for t in tables(rep)]
    return "\n\n".join(parts) + "\n"


def render_markdown(rep: Report, command: Optional[str] = None) -> str:
    parts = []
    if command:
        parts.append(f"Produced by\n\n    {command}\n")
    parts.append(f"{len(rep.rows)} runs: {rep.n_ok} ok, {rep.n_failed} failed. Intervals: 95 % bootstrap (BCa, "
                 "2000 resamples) of the mean, or of the ratio of means paired by seed; p: Wilcoxon signed-rank.\n")
    parts += [markdown_table(*t) for t in tables(rep)]
    return "\n".join(parts)


@dataclass
class GateResult:
    gate: Gate
    passed: bool
    detail: str


def evaluate_gates(rep: Report, gates: list) -> list[GateResult]:
    """Each gate against every cell it selects: it passes only when at least one cell matched and all pass."""
    out = []
    for g in gates:
        if g.ratio:
            a, b = g.ratio.split("/")
            pair_axes = rep.shown if "controller" in rep.shown else rep.shown + ["controller"]
            other = [x for x in pair_axes if x != "controller"]
            items = [(p.key, gate_value(g.stat, p.ratio, p.lo, p.hi)) for p in
                     paired_stats(rep.rows, g.metric, pair_axes, a=a, b=b)]
            axes = other
        else:
            items = [(c.key, gate_value(g.stat, c.mean, c.lo, c.hi, c.values)) for c in
                     cell_stats(rep.rows, g.metric, rep.shown)]
            axes = rep.shown
        items = [(k, v) for k, v in items if select(k, axes, g.where)]
        lost = _nonfinite_run(rep.rows, g, axes)
        if lost is not None:              # the cell statistics leave such a run out: the gate must not
            out.append(GateResult(g, False, lost))
            continue
        if not items:
            out.append(GateResult(g, False, "no cell of the results matches it"))
            continue
        bad = [(k, v) for k, v in items if not (math.isfinite(v) and v < g.below)]
        if bad:
            k, v = bad[0]
            cell = ", ".join(f"{a}={_key_text(x)}" for a, x in zip(axes, k))
            out.append(GateResult(g, False, f"{_fmt(v)} at {cell or 'the whole table'}"))
        else:
            out.append(GateResult(g, True, f"worst {_fmt(max(v for _, v in items))} over {len(items)} cell(s)"))
    return out


def _nonfinite_run(rows: list, g: Gate, axes: list) -> Optional[str]:
    """'<metric> nan in run R (axis=value, ...)' for the first ok run the gate selects whose metric is NaN or inf."""
    for r in rows:
        v = r.get(g.metric)
        if r.get("status") != "ok" or not isinstance(v, float) or math.isfinite(v):
            continue
        key = tuple(r.get(a) for a in axes)
        if g.ratio and r.get("controller") not in g.ratio.split("/"):
            continue
        if select(key, axes, g.where):
            cell = ", ".join(f"{a}={_key_text(x)}" for a, x in zip(axes, key))
            return f"{g.metric} {v!r} in run {r.get('run_id', '?')} (seed {r.get('seed')}{', ' + cell if cell else ''})"
    return None


def plot_paths(rep: Report, folder: Path) -> list[tuple[Path, str, str]]:
    """(path, kind, metric) of every figure write_plots makes: kind 'cells' or 'ratio'."""
    out = []
    for m in rep.metrics:
        if not rep.cells[m]:
            continue
        out.append((folder / f"{m}_cells.png", "cells", m))
        pair_axes = [a for a in (rep.shown if "controller" in rep.shown else rep.shown + ["controller"]) if a != "controller"]
        if rep.pairs.get(m) and "uncertainty" in pair_axes:
            out.append((folder / f"{m}_ratio_vs_uncertainty.png", "ratio", m))
    return out


def check_plots_folder(folder: Path, inputs=()) -> None:
    """--plots names a folder (made when missing), never a file: OutputError (exit 2) before any work."""
    from ..record.output import OutputError, same_file

    folder = Path(folder)
    for src in inputs:
        if same_file(src, folder):
            raise OutputError(f"--plots {folder} is the input {src}", "give a folder for the figures")
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"--plots {folder} is a file, not a folder", "give a folder for the figures (made when missing)")


def check_plot_files(rep: Report, folder: Path, overwrite: bool = False, inputs=()) -> None:
    """Every figure's file through the output rule before the first is drawn (an existing one needs overwrite)."""
    from ..record.output import check_output

    check_plots_folder(folder, inputs)
    for path, _, _ in plot_paths(rep, Path(folder)):
        check_output(path, overwrite, inputs, what="figure")


def _png(fig) -> bytes:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def write_plots(rep: Report, folder: Path, overwrite: bool = False, inputs=()) -> list[Path]:
    """Per metric: the distribution per cell (box and points), and AH2/H2 against uncertainty with its band;
    each figure written through the output rule (beside its name, renamed when complete)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..record.output import write_output

    folder = Path(folder)
    check_plot_files(rep, folder, overwrite, inputs)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for p, kind, m in plot_paths(rep, folder):
        fig = _cells_figure(plt, rep, m) if kind == "cells" else _ratio_figure(plt, rep, m)
        try:
            write_output(p, _png(fig), overwrite, inputs, what="figure")
        finally:
            plt.close(fig)
        paths.append(p)
    return paths


def _cells_figure(plt, rep: Report, m: str):
    cells = rep.cells[m]
    fig, ax = plt.subplots(figsize=(max(6, 0.5 * len(cells) + 2), 4.5))
    ax.boxplot([c.values for c in cells], showfliers=False)
    for i, c in enumerate(cells, start=1):
        ax.plot([i] * len(c.values), c.values, ".", alpha=0.4, color="k", markersize=3)
    ax.set_xticks(range(1, len(cells) + 1))
    ax.set_xticklabels([" ".join(_key_text(k) for k in c.key) for c in cells], rotation=60, ha="right", fontsize=7)
    ax.set_ylabel(m)
    ax.set_title(f"{m}: distribution per cell")
    fig.tight_layout()
    return fig


def _ratio_figure(plt, rep: Report, m: str):
    pairs = rep.pairs.get(m) or []
    pair_axes = [a for a in (rep.shown if "controller" in rep.shown else rep.shown + ["controller"]) if a != "controller"]
    ui = pair_axes.index("uncertainty")
    lines: dict = {}
    for pr in pairs:
        label = " ".join(_key_text(k) for j, k in enumerate(pr.key) if j != ui) or m
        lines.setdefault(label, []).append((pr.key[ui], pr.ratio, pr.lo, pr.hi))
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for label, pts in lines.items():
        pts.sort()
        u = [100 * x[0] for x in pts]
        ax.plot(u, [x[1] for x in pts], "o-", label=label)
        ax.fill_between(u, [x[2] for x in pts], [x[3] for x in pts], alpha=0.2)
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xlabel("uncertainty (%)")
    ax.set_ylabel(f"AH2 / H2 {m}")
    ax.set_title("AH2 / H2 (paired by seed, 95 % interval)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
