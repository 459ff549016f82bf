"""The README is a newcomer's path and docs/ holds the rest: every result table in docs/ is generated from
the file it came from (tools/gen_docs.py) and fails here when a figure differs; nothing cites notes that
are not in the repository."""
from __future__ import annotations

import importlib.util
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _gen():
    spec = importlib.util.spec_from_file_location("gen_docs", ROOT / "tools" / "gen_docs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_generated_table_is_the_file_it_came_from():
    gen = _gen()
    found = []
    for path in sorted((ROOT / "docs").glob("*.md")):
        for spec, written, regenerated in gen.blocks(path):
            found.append(spec)
            assert written == regenerated, f"{path.relative_to(ROOT)}: block '{spec}' differs from its source; " \
                                           "run python tools/gen_docs.py"
            assert regenerated.count("\n|") >= 3, spec          # a table, not an empty block
    kinds = {s.split()[0] for s in found}
    assert kinds >= {"sim-table", "ratios", "loop", "bench"}, kinds
    assert subprocess.run([str(ROOT / ".venv" / "bin" / "python"), str(ROOT / "tools" / "gen_docs.py"), "--check"],
                          cwd=ROOT, timeout=300).returncode == 0


def test_a_figure_changed_by_hand_is_caught(tmp_path, monkeypatch):
    """One cell of a generated table edited in a copy of docs/: the check names the file and exits 1."""
    gen = _gen()
    docs = tmp_path / "docs"
    docs.mkdir()
    text = (ROOT / "docs" / "results.md").read_text()
    m = re.search(r"\| (0\.\d{3}) \[", text)              # a ratio of the generated campaign table
    assert m, "no ratio cell found"
    (docs / "results.md").write_text(text[:m.start(1)] + "0.123" + text[m.end(1):])
    monkeypatch.setattr(gen, "DOCS", docs)
    assert gen.main(["--check"]) == 1
    assert any(w != r for _, w, r in gen.blocks(docs / "results.md"))


def test_readme_is_a_short_path_with_make_test():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    assert "make test" in text and "make demo" in text and ".venv/bin" in text     # hil on the PATH
    for doc in ("docs/settings.md", "docs/results.md", "docs/benchmarks.md", "docs/design.md", "docs/model.md"):
        assert doc in text and (ROOT / doc).exists(), doc


def test_paths_the_readme_and_docs_name_exist():
    missing = []
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for name in re.findall(r"`((?:docs|hil|plant|firmware|tools|tests|recordings)/[\w./-]+?)`", path.read_text()):
            if not (ROOT / name.rstrip("/")).exists() and not any(c in name for c in "*<"):
                missing.append(f"{path.relative_to(ROOT)}: {name}")
    assert missing == []


def test_nothing_cites_notes_outside_the_repository():
    """The model notes are docs/model.md; nothing in the repository points at a file beside the checkout."""
    bad = []
    for path in [*ROOT.glob("*.md"), *ROOT.glob("docs/*.md"), *ROOT.glob("hil/**/*"), *ROOT.glob("plant/**/*"),
                 *ROOT.glob("firmware/**/*"), *ROOT.glob("tools/**/*")]:
        if path.is_file() and path.suffix in (".md", ".py", ".toml", ".cpp", ".h", ".sh", ".txt"):
            text = path.read_text(errors="replace")
            if re.search(r"shared/notes/model|shared model notes|notes/model\.md", text):
                bad.append(str(path.relative_to(ROOT)))
    assert bad == []


pytest_plugins = ["pytester"]


def test_the_readmes_pytest_example_runs_as_written(pytester, avr_elf, bridge_binary):
    """The README's own HIL test, copied out of it, passes against the AVR build under simavr."""
    import textwrap

    text = (ROOT / "README.md").read_text()
    m = re.search(r"\n((?:    def test_.*\n)(?:    .*\n)+)", text)
    assert m, "the README has no example test"
    pytester.makepyfile(textwrap.dedent(m.group(1)))
    pytester.runpytest_subprocess("--hil-target", "sim").assert_outcomes(passed=1)
