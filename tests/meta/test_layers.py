"""The house rules: no module imports a layer above its own, and every folder says what it may import.

Layers, lowest first (a module may import its own layer and those below):
  0 plant (simulator and float64 reference; imports nothing of the rig)
  1 hil's base modules: errors, paths, params, timeout, elf, dialect, protocol, signing, timing, summary
  2 hil.link, hil.record, hil.board       3 hil.faults
  4 hil.replay, hil.plots, hil.live       5 hil.session
  6 hil.check, hil.campaign, hil.pytest_plugin
  7 hil.bench                             8 hil.cli, hil.__main__
"""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RANK = {"plant": 0, "hil": 1, "hil.errors": 1, "hil.paths": 1, "hil.params": 1, "hil.timeout": 1, "hil.elf": 1,
        "hil.dialect": 1, "hil.fastcodec": 1, "hil.protocol": 1, "hil.signing": 1, "hil.timing": 1, "hil.summary": 1,
        "hil.progress": 1, "hil.link": 2, "hil.record": 2, "hil.board": 2, "hil.faults": 3, "hil.replay": 4,
        "hil.replay_sim": 4, "hil.replay_pins": 4, "hil.plots": 4, "hil.live": 4, "hil.session": 5, "hil.check": 6, "hil.campaign": 6,
        "hil.pytest_plugin": 6, "hil.bench": 7, "hil.cli": 8, "hil.__main__": 8}


def unit(module: str) -> str | None:
    """The layer unit a dotted module name belongs to (plant.* is one unit)."""
    parts = module.split(".")
    if parts[0] == "plant":
        return "plant"
    if parts[0] != "hil":
        return None
    return "hil" if len(parts) == 1 else f"hil.{parts[1]}"


def imports_of(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every import in a source file, relative ones resolved."""
    rel = path.relative_to(ROOT).with_suffix("")
    package = list(rel.parts[:-1]) if rel.name != "__init__" else list(rel.parts[:-1])
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            # `from hil import dialect` imports the module hil.dialect
            out += [(node.lineno, f"{mod}.{a.name}" if unit(f"{mod}.{a.name}") in RANK else mod) for a in node.names]
    return out


def test_no_module_imports_a_higher_layer():
    upward = []
    for path in sorted([*ROOT.glob("hil/**/*.py"), *ROOT.glob("plant/**/*.py")]):
        mine = unit(".".join(path.relative_to(ROOT).with_suffix("").parts).replace(".__init__", ""))
        assert mine in RANK, f"{path.relative_to(ROOT)}: give its unit a layer in this test"
        for line, target in imports_of(path):
            theirs = unit(target)
            if theirs is not None and theirs != mine and RANK[theirs] > RANK[mine]:
                upward.append(f"{path.relative_to(ROOT)}:{line} ({mine}, layer {RANK[mine]}) imports {target} "
                              f"(layer {RANK[theirs]})")
    assert upward == []


def test_every_package_says_what_it_holds_and_may_import():
    for init in sorted([*ROOT.glob("hil/**/__init__.py"), *ROOT.glob("plant/**/__init__.py")]):
        doc = ast.get_docstring(ast.parse(init.read_text())) or ""
        assert doc, f"{init.relative_to(ROOT)} has no opening docstring"
        assert "May import:" in doc, f"{init.relative_to(ROOT)}: its docstring does not say what it may import"


def test_no_python_file_over_400_lines_without_a_reason():
    long = [p for p in [*ROOT.glob("hil/**/*.py"), *ROOT.glob("plant/**/*.py")]
            if len(p.read_text().splitlines()) > 400 and "Over 400 lines because" not in p.read_text()[:2000]]
    assert long == []
