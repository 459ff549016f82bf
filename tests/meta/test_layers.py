"""The house rules: no module imports a layer above its own, every package says what it may import and its
modules keep to it, no import circle, the firmware core includes nothing of the boards. Each rule is shown
failing: a copy of the tree gets one violation at a time and the check must name it.

Layers, lowest first (a module may import its own layer and those below; tests/meta/layers.py has them):
  0 plant (simulator and float64 reference; imports nothing of the rig)
  1 hil's base modules: errors, paths, params, timeout, elf, dialect, protocol, signing, timing, summary, settings
  2 hil.link, hil.record, hil.board       3 hil.faults
  4 hil.replay, hil.plots, hil.live       5 hil.session, hil.farm
  6 hil.check, hil.campaign, hil.pytest_plugin
  7 hil.bench                             8 hil.cli, hil.__main__
"""
import ast
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import layers as L  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
RANK = L.RANK


def test_no_module_imports_a_higher_layer():
    upward = [v for v in L.python_violations(ROOT) if "(layer" in v]
    for path in L.python_files(ROOT):
        mine = L.unit(L.module_name(ROOT, path))
        assert mine in RANK, f"{path.relative_to(ROOT)}: give its unit a layer in tests/meta/layers.py"
    assert upward == []


def test_every_package_says_what_it_holds_and_may_import():
    for init in sorted([*ROOT.glob("hil/**/__init__.py"), *ROOT.glob("plant/**/__init__.py")]):
        doc = ast.get_docstring(ast.parse(init.read_text())) or ""
        assert doc, f"{init.relative_to(ROOT)} has no opening docstring"
        assert "May import:" in doc, f"{init.relative_to(ROOT)}: its docstring does not say what it may import"


def test_every_may_import_sentence_is_read_as_a_rule():
    table = L.rules(ROOT)              # a sentence with a word the reader does not know raises
    packages = {L.module_name(ROOT, p) for p in [*ROOT.glob("hil/*/__init__.py"), *ROOT.glob("plant/**/__init__.py")]}
    scripts = {L.module_name(ROOT, p) for p in ROOT.glob("tools/*.py")}     # each tools script its own rule
    assert packages | {"hil"} | scripts <= set(table)
    assert table["hil.record"].never >= {"hil.link", "hil.session"} and "numpy" in table["plant"].third_party


def test_every_import_keeps_to_its_package_may_import():
    assert L.python_violations(ROOT) == []


def test_no_import_circle():
    assert L.cycles(ROOT) == []


def test_firmware_core_includes_nothing_of_the_boards():
    assert L.firmware_violations(ROOT) == []
    assert (ROOT / "firmware" / "core" / "board.h").exists()        # the one interface the boards implement


def test_no_python_file_over_400_lines_without_a_reason():
    long = [p for p in [*ROOT.glob("hil/**/*.py"), *ROOT.glob("plant/**/*.py")]
            if len(p.read_text().splitlines()) > 400 and "Over 400 lines because" not in p.read_text()[:2000]]
    assert long == []


# ---- each rule fails: one violation injected into a copy of the tree at a time ------------------------------

def _copy_sources(dst: Path) -> None:
    keep = shutil.ignore_patterns("__pycache__", "*.pyc", "*.png", "*.parquet", "*.mcap", "corpus")
    for d in ("hil", "plant", "firmware/core", "firmware/boards"):
        shutil.copytree(ROOT / d, dst / d, ignore=keep)
    (dst / "tools").mkdir()
    for f in ROOT.glob("tools/*.py"):
        shutil.copy(f, dst / "tools" / f.name)


@pytest.fixture(scope="module")
def clean_copy(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("tree")
    _copy_sources(base)
    assert L.python_violations(base) == [] and L.cycles(base) == [] and L.firmware_violations(base) == []
    return base


@pytest.fixture()
def tree(clean_copy, tmp_path) -> Path:
    dst = tmp_path / "t"
    shutil.copytree(clean_copy, dst)
    return dst


def _append(tree: Path, rel: str, text: str) -> None:
    p = tree / rel
    p.write_text(p.read_text() + "\n" + text + "\n")


# (what the issue lists, file, line appended, what the check must say)
PYTHON_CASES = [
    ("record imports link", "hil/record/writer.py", "from ..link import base as _injected",
     "hil/record/writer.py:", "imports hil.link.base, which hil.record's docstring says never"),
    ("check imports campaign (same layer)", "hil/check/figures.py", "from ..campaign import spec as _injected",
     "hil/check/figures.py:", "imports hil.campaign.spec, which hil.check's docstring says never"),
    ("link imports board (same layer)", "hil/link/serial_link.py", "from hil.board import image as _injected",
     "hil/link/serial_link.py:", "imports hil.board.image, not in hil.link's 'May import'"),
    ("plant.reference imports plant.world (plant's own units)", "plant/reference/guard.py",
     "from ..world import World as _injected",
     "plant/reference/guard.py:", "imports plant.world, which plant.reference's docstring says never"),
    ("an importlib import", "hil/record/info.py",
     "import importlib\n_injected = importlib.import_module('hil.session.config')",
     "hil/record/info.py:", "imports hil.session.config, which hil.record's docstring says never"),
    ("an importlib import of a computed name", "hil/live/tee.py",
     "import importlib\n_NAME = 'hil.check.run'\n_injected = importlib.import_module(_NAME)",
     "hil/live/tee.py:", "imports hil.check.run, which hil.live's docstring says never"),
    ("an __import__ upward", "hil/faults/spec.py", "_injected = __import__('hil.session.config')",
     "hil/faults/spec.py:", "(hil.faults, layer 3) imports hil.session.config (layer 5)"),
    ("an import inside a function", "hil/board/image.py", "def _injected():\n    from hil import signing",
     "hil/board/image.py:", "imports hil.signing, not in hil.board's 'May import'"),
    ("plant imports the rig", "plant/world.py", "import hil.errors as _injected",
     "plant/world.py:", "imports hil.errors, which plant's docstring says never"),
    ("plant imports a package it does not name", "plant/trajectory.py", "import pandas as _injected",
     "plant/trajectory.py:", "imports pandas, not in plant's 'May import'"),
    ("tools import the rig", "tools/gen_params.py", "from hil.session import config as _injected",
     "tools/gen_params.py:", "imports hil.session.config, not in tools's 'May import'"),
    ("only hil.__main__ imports the command line", "hil/bench/report.py", "from hil.cli import sim as _injected",
     "hil/bench/report.py:", "imports hil.cli.sim, which only ['hil.__main__', 'tools'] may"),
]


CIRCLES = [
    ("hil/faults/link.py <-> plan.py, under TYPE_CHECKING", "hil/faults/link.py",
     "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .plan import FaultPlan", ["hil.faults.link", "hil.faults.plan"]),
    ("hil/replay: pins <-> run", "hil/replay/pins.py", "def _injected():\n    from .run import replay",
     ["hil.replay.pins", "hil.replay.run"]),
    ("plant: sensors -> world -> sensors", "plant/sensors.py", "def _injected():\n    from .world import World",
     ["plant.sensors", "plant.world"]),
]


@pytest.mark.parametrize("case", CIRCLES, ids=[c[0] for c in CIRCLES])
def test_an_injected_import_circle_fails(tree, case):
    _, rel, text, members = case
    _append(tree, rel, text)
    found = L.cycles(tree)
    assert any(set(members) <= set(c) for c in found), found


def test_the_old_replay_module_pair_is_a_circle(tree):
    """hil/replay.py and hil/replay_sim.py as they were (each importing the other): the check finds it."""
    shutil.rmtree(tree / "hil" / "replay")
    (tree / "hil" / "replay.py").write_text("def replay():\n    from .replay_sim import replay_sim\n")
    (tree / "hil" / "replay_sim.py").write_text("from .replay import replay\n")
    assert ["hil.replay", "hil.replay_sim"] in L.cycles(tree)


FIRMWARE_CASES = [
    ("the core includes a board header", "firmware/core/app.cpp", '#include "board_avr.h"',
     "firmware/core/app.cpp:", "includes 'board_avr.h', which the core may not"),
    ("a board includes another board's header", "firmware/boards/host/board_host.cpp", '#include "robot.h"',
     "firmware/boards/host/board_host.cpp:", "includes 'robot.h', which the host board may not"),
]


INJECTED = [(c, L.python_violations) for c in PYTHON_CASES] + [(c, L.firmware_violations) for c in FIRMWARE_CASES]


@pytest.mark.parametrize("case,check", INJECTED, ids=[c[0] for c, _ in INJECTED])
def test_an_injected_import_or_include_fails_the_check(tree, case, check):
    _, rel, line, where, says = case
    _append(tree, rel, line)
    bad = check(tree)
    assert any(v.startswith(where) and says in v for v in bad), bad


def test_a_may_import_sentence_the_check_cannot_read_fails(tree):
    p = tree / "hil" / "live" / "__init__.py"
    p.write_text(p.read_text().replace("May import: hil.record", "May import: hil.record, whatever it likes"))
    with pytest.raises(ValueError, match="cannot read 'whatever likes'"):
        L.rules(tree)
