"""Mutation testing of the verdict-bearing modules (cosmic-ray), each with its own fast tests, in a copy.

    python tools/mutate.py [MODULE ...]        (make mutate; make mutate MUTATE=hil/session/verdict.py)

Each module's mutants run against the tests listed for it in MODULES (the fast tests that guard it: a run
stays within minutes on a shared 2-core machine). The work is done in a fresh copy of the checkout (tracked
and new files, build/ linked), never in the tree itself, so a run cannot leave a mutant behind or disturb
tests running beside it. Per module, build/mutate/<module>.txt lists every survivor with its diff, and one
summary line is printed. docs/mutation-equivalent.md justifies each survivor that is equivalent (no test can
tell it from the original); the score leaves those out. Exit 0 when every module reaches --min-score
(default 90) % killed, 1 when one does not, 2 when a run could not start.

May import: the standard library (cosmic-ray is run and read, not the rig).
"""
from __future__ import annotations

import argparse
import ast
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "build" / "mutate"
EQUIVALENT = ROOT / "docs" / "mutation-equivalent.md"
# module -> pytest arguments of the tests each mutant is run against (seconds each: a few hundred mutants)
MODULES: dict[str, list[str]] = {
    "hil/session/verdict.py": ["tests/hil/session/test_verdict_judge.py"],
    "hil/session/twin.py": ["tests/hil/session/test_twin_agreement.py"],
}


def copy_tree(dest: Path) -> None:
    """The checkout's tracked and new (not ignored) files into dest, with build/ linked."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, check=True,
                           capture_output=True, timeout=60).stdout.split(b"\0")
    for raw in files:
        if not raw:
            continue
        src = ROOT / raw.decode()
        if src.is_file():
            (dest / raw.decode()).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / raw.decode())
    (dest / "build").symlink_to(ROOT / "build")


def equivalents(module: str) -> set[tuple[str, str]]:
    """(operator, original line) pairs justified as equivalent for module in docs/mutation-equivalent.md."""
    if not EQUIVALENT.exists():
        return set()
    out = set()
    for m in re.finditer(r"^\| `([^`]+)` \| `([^`]+)` \| `(.+?)` \|", EQUIVALENT.read_text(), re.M):
        if m.group(1) == module:
            out.add((m.group(2), m.group(3).strip()))
    return out


def annotation_spans(source: str) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """(start, end) of every annotation in source, when the module has 'from __future__ import annotations'
    (then no annotation is evaluated: a mutant inside one, such as 'dict | None' -> 'dict // None', is the
    original program). Empty without that import."""
    tree = ast.parse(source)
    if not any(isinstance(n, ast.ImportFrom) and n.module == "__future__" and any(a.name == "annotations" for a in n.names)
               for n in tree.body):
        return []
    found = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = node.args
            found += [node.returns] + [x.annotation for x in (*a.posonlyargs, *a.args, *a.kwonlyargs, a.vararg, a.kwarg)
                                       if x is not None]
        elif isinstance(node, ast.AnnAssign):
            found.append(node.annotation)
    return [((n.lineno, n.col_offset), (n.end_lineno, n.end_col_offset)) for n in found if n is not None]


def skip_annotation_mutants(db, source: str) -> int:
    """Mark the work items whose mutation lies inside an annotation as skipped; how many."""
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    spans = annotation_spans(source)
    n = 0
    for item in db.work_items:
        m = item.mutations[0]
        if any(a <= tuple(m.start_pos) and tuple(m.end_pos) <= b for a, b in spans):
            db.set_result(item.job_id, WorkResult(worker_outcome=WorkerOutcome.SKIPPED))
            n += 1
    return n


def forget_survivors(db_path: Path) -> int:
    """Drop the results of the surviving mutants of a finished run (their tests are run again); how many."""
    import sqlite3

    con = sqlite3.connect(db_path)
    try:
        n = con.execute("DELETE FROM work_results WHERE test_outcome = 'SURVIVED' OR test_outcome = 'survived'").rowcount
        con.commit()
    finally:
        con.close()
    return n


def run_module(module: str, tests: list[str], timeout_s: float, min_score: float, label: str = "",
               rerun_from: Path | None = None) -> int:
    """Mutate one module in a copy of the tree; write its report; 0 when the score is reached, 1 if not, 2 if
    it could not run."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    name = module.removesuffix(".py").replace("/", ".") + (f".{label}" if label else "")
    OUT.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="mecanum-mutate.") as tmp:
        tree = Path(tmp)
        copy_tree(tree)
        command = shlex.join([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests])
        (tree / "mutate.toml").write_text(
            f'[cosmic-ray]\nmodule-path = "{module}"\ntimeout = {timeout_s}\nexcluded-modules = []\n'
            f'test-command = "{command}"\n\n[cosmic-ray.distributor]\nname = "local"\n')
        base = subprocess.run(command, shell=True, cwd=tree, capture_output=True, text=True, timeout=timeout_s)
        if base.returncode != 0:
            (OUT / f"{name}.baseline.log").write_text(base.stdout + base.stderr)
            print(f"mutate: {module}: its tests fail unmutated (build/mutate/{name}.baseline.log)", file=sys.stderr)
            return 2
        cr = Path(sys.executable).with_name("cosmic-ray")
        text = (tree / module).read_text()
        steps = [["init", "mutate.toml", "session.sqlite"], ["exec", "mutate.toml", "session.sqlite"]]
        if rerun_from is not None:                 # the same mutants: only the survivors are tested again
            if (OUT / f"{rerun_from}.source").read_text() != text:
                print(f"mutate: {module} changed since {rerun_from}'s run: run it whole", file=sys.stderr)
                return 2
            shutil.copy(OUT / f"{rerun_from}.sqlite", tree / "session.sqlite")
            print(f"mutate: {module}: {forget_survivors(tree / 'session.sqlite')} survivors of {rerun_from} run again")
            steps = steps[1:]
        for step in steps:
            if step[0] == "exec" and rerun_from is None:
                with use_db(str(tree / "session.sqlite"), WorkDB.Mode.open) as db:
                    skip_annotation_mutants(db, text)
            done = subprocess.run([str(cr), *step], cwd=tree, capture_output=True, text=True)
            if done.returncode != 0:
                print(f"mutate: cosmic-ray {step[0]} failed on {module}: {done.stderr.strip()[-300:]}", file=sys.stderr)
                return 2
        shutil.copy(tree / "session.sqlite", OUT / f"{name}.sqlite")
        (OUT / f"{name}.source").write_text(text)          # what these mutants were made from
        source = text.splitlines()
        with use_db(str(tree / "session.sqlite"), WorkDB.Mode.open) as db:
            done_items = list(db.completed_work_items)
    equiv = equivalents(module)
    killed = survived = incompetent = justified = annotations = 0
    lines = []
    for item, result in done_items:
        mut = item.mutations[0]
        original = source[mut.start_pos[0] - 1].strip()
        if result.worker_outcome == WorkerOutcome.SKIPPED:
            annotations += 1
        elif result.test_outcome == TestOutcome.INCOMPETENT:
            incompetent += 1
        elif result.is_killed:
            killed += 1
        elif (mut.operator_name, original) in equiv:
            justified += 1
        else:
            survived += 1
            lines += [f"SURVIVED {mut.operator_name} line {mut.start_pos[0]}: {original}", result.diff or "", ""]
    judged = killed + survived
    score = 100.0 * killed / judged if judged else 0.0
    summary = (f"{module}: {len(done_items) - annotations} mutants ({annotations} more inside annotations, not "
               f"run), {killed} killed, {survived} survived, {justified} equivalent (justified in "
               f"docs/mutation-equivalent.md), {incompetent} incompetent; {score:.1f} % killed "
               f"({time.monotonic() - t0:.0f} s; tests: {' '.join(tests)})")
    (OUT / f"{name}.txt").write_text(summary + "\n\n" + "\n".join(lines))
    print(summary)
    return 0 if score >= min_score else 1


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("modules", nargs="*", help=f"modules to mutate (default all: {', '.join(MODULES)})")
    p.add_argument("--min-score", type=float, default=90.0, help="percent of mutants to kill (default 90)")
    p.add_argument("--timeout", type=float, default=300.0, help="seconds per mutant's test run (default 300)")
    p.add_argument("--tests", metavar="ARGS", default=None,
                   help="pytest arguments (one string) instead of the module's listed tests, e.g. for a 'before' figure")
    p.add_argument("--label", default="", help="suffix of the report files (e.g. after)")
    p.add_argument("--rerun-survivors", metavar="RUN", default=None,
                   help="take the mutants of a finished run (build/mutate/RUN.sqlite) and test only its survivors "
                        "again, with the tests as they are now: the 'after' of added tests")
    args = p.parse_args(argv)
    unknown = [m for m in args.modules if m not in MODULES]
    if unknown:
        print(f"mutate: no tests listed for {unknown[0]}; give one of {', '.join(MODULES)}", file=sys.stderr)
        return 2
    worst = 0
    for module in args.modules or list(MODULES):
        tests = shlex.split(args.tests) if args.tests else MODULES[module]
        worst = max(worst, run_module(module, tests, args.timeout, args.min_score, args.label,
                                      args.rerun_survivors))
    return worst


if __name__ == "__main__":
    sys.exit(main())
