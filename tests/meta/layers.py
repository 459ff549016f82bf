"""The house rules as pure functions over a source tree (the real one, or a copy a test has broken on purpose).

- Python: every package's ``May import:`` sentence (its ``__init__`` docstring; tools/*.py their own) is read
  into a rule and every import of every module in the package is held to it: only the units it lists (its own
  unit always), none it says ``never``; a third-party package only if the sentence names one (plant's do);
  ``nothing imports it but X``; imports inside functions, under TYPE_CHECKING and through importlib or
  ``__import__`` count. A sentence with a word this module cannot read is itself a failure.
- Layers: no unit imports a unit of a higher layer (RANK).
- Circles: no module reaches itself through imports (of any kind above).
- Firmware: core/ includes only core/ headers, generated headers and the system's; a board only the core, the
  generated headers, its own headers and the boards it is built on (FIRMWARE_BOARDS); firmware/README.md
  says why (the core knows nothing of the board; boards are chosen at link time).
"""
from __future__ import annotations

import ast
import functools
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

# layers, lowest first (a module may import its own layer and those below)
RANK = {"plant": 0, "plant.reference": 0, "hil": 1, "hil.progress": 1, "hil.link": 2, "hil.record": 2,
        "hil.board": 2, "hil.faults": 3, "hil.replay": 4, "hil.plots": 4, "hil.live": 4, "hil.session": 5, "hil.farm": 5,
        "hil.check": 6, "hil.campaign": 6, "hil.pytest_plugin": 6, "hil.bench": 7, "hil.cli": 8, "hil.__main__": 8,
        "tools": 9}
HIL_BASE = ("errors", "paths", "params", "timeout", "elf", "dialect", "protocol", "signing", "timing", "summary", "settings", "fastcodec")
THIRD_PARTY = ("numpy", "scipy", "numba", "matplotlib", "labgrid", "grpc", "serial")
CONNECTORS = {"and", "or", "the", "its", "it", "of", "in", ""}
# a board may include the headers of the boards it is built on (the robot board is the AVR board plus drivers)
FIRMWARE_BOARDS = {"avr": (), "host": (), "robot": ("avr",)}
GENERATED_HEADERS = ("params_gen.h", "sin_table_gen.h", "build_id.h", "signing_key.h", "mecanum_hil/mavlink.h")
BOARD_GENERATED = {"robot": ("pins.h",)}      # the robot board's pins, from pinmap.toml (tools/gen_pins.py)


def unit(module: str) -> str | None:
    """The layer unit of a dotted module name: plant.reference, plant (the rest), hil (base), hil.X, tools."""
    parts = module.split(".")
    if parts[0] == "plant":
        return "plant.reference" if len(parts) > 1 and parts[1] == "reference" else "plant"
    if parts[0] == "tools":
        return "tools"
    if parts[0] != "hil":
        return None
    if len(parts) == 1 or parts[1] in HIL_BASE:
        return "hil"
    return f"hil.{parts[1]}"


def module_name(root: Path, path: Path) -> str:
    return ".".join(path.relative_to(root).with_suffix("").parts).removesuffix(".__init__")


def modules(root: Path) -> frozenset:
    """Every hil, plant and tools module of the tree, dotted (a package by its own name)."""
    return frozenset(module_name(root, p) for p in python_files(root))


def imports_of(root: Path, path: Path, mods: frozenset | None = None) -> list[tuple[int, str]]:
    """(line, absolute module) of every import in a source file: relative ones resolved, ``from P import m`` as
    P.m when m is a module, imports in functions and under TYPE_CHECKING, importlib.import_module and
    __import__ of a literal (or an f-string's literal start); for one of a computed name, every string in the
    file that names a hil or plant module. mods: modules(root), given by a caller that asks about many files
    (answers are cached by the file's text and the tree's modules: a copy of the tree parses what differs)."""
    mods = modules(root) if mods is None else mods
    rel = path.relative_to(root).with_suffix("")
    return list(_imports(tuple(rel.parts[:-1]), path.read_text(), mods))


@functools.lru_cache(maxsize=8192)
def _imports(package_parts: tuple, text: str, mods: frozenset) -> tuple:
    package = list(package_parts)
    tree = ast.parse(text)
    out = []
    dynamic = False
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            for a in node.names:
                out.append((node.lineno, f"{mod}.{a.name}" if f"{mod}.{a.name}" in mods else mod))
        elif isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
            if name not in ("import_module", "__import__") or not node.args:
                continue
            arg = node.args[0]
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                out.append((node.lineno, arg.value))
            elif isinstance(arg, ast.JoinedStr) and arg.values and isinstance(arg.values[0], ast.Constant):
                out.append((node.lineno, str(arg.values[0].value).rstrip(".")))
            else:
                dynamic = True
    if dynamic:
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and \
                    re.fullmatch(r"(hil|plant)(\.\w+)+", node.value):
                out.append((node.lineno, node.value))
    return tuple(out)


@dataclass
class Rule:
    """What a ``May import:`` sentence allows: units, single modules, third-party packages (None: any), bans."""

    units: set = field(default_factory=set)
    modules: set = field(default_factory=set)
    third_party: set | None = None
    never: set = field(default_factory=set)
    only_importers: set | None = None

    def allows(self, target: str) -> bool:
        u = unit(target)
        if u is None:
            top = target.split(".")[0]
            return self.third_party is None or top in self.third_party or top in sys.stdlib_module_names \
                or top == "__future__"
        # a listed module and what is inside it ("hil" alone is the package's own __init__, not all of hil)
        return u in self.units or any(target == m or ("." in m and target.startswith(m + ".")) for m in self.modules)

    def bans(self, target: str) -> bool:
        return any(target == n or target.startswith(n + ".") or unit(target) == n for n in self.never)


def _names(text: str, what: str) -> list[str]:
    """The unit or module names of a list ('hil.link, record and the session'); ValueError on a word it cannot
    read."""
    out = []
    for item in re.split(r",|\band\b|\bor\b", text):
        words = [w for w in item.strip().split() if w not in CONNECTORS]
        if not words:
            continue
        name = " ".join(words)
        if re.fullmatch(r"(hil|plant|tools)(\.\w+)*", name):
            out.append(name)
        elif re.fullmatch(r"\w+", name) and (unit(f"hil.{name}") or "").startswith("hil."):
            out.append(f"hil.{name}")
        elif name in ("cmd_*",):
            out.append("hil.cli")
        else:
            raise ValueError(f"{what}: cannot read {name!r}")
    return out


def parse_may_import(doc: str, own: str) -> Rule:
    """The Rule of a docstring's ``May import:`` paragraph (own: the unit it belongs to)."""
    i = doc.find("May import:")
    if i < 0:
        raise ValueError("no 'May import:' sentence")
    text = " ".join(doc[i + len("May import:"):].split("\n\n")[0].split())
    text = text.split(". Layers")[0].rstrip(".")
    rule = Rule(units={own} | {u for u in RANK if u.startswith(own + ".")})     # its own subpackages too
    clauses = [c.strip() for c in text.split(";")]
    allowed = clauses[0]
    for extra in clauses[1:]:
        if m := re.fullmatch(r"(?:[^;]*, so )?never (.+)", extra):      # "it mirrors the firmware, so never X"
            rule.never |= set(_names(re.sub(r"\([^)]*\)", "", m.group(1)), "never"))
        elif m := re.fullmatch(r"nothing imports it but (.+)", extra):
            rule.only_importers = set(_names(m.group(1), "importers"))
        elif extra in ("nothing above them",):
            pass
        else:
            raise ValueError(f"cannot read the clause {extra!r}")
    if re.search(r"\banything in hil and plant\b", allowed):
        rule.units |= set(RANK)
        allowed = allowed.replace("anything in hil and plant", "")
    if m := re.search(r"every layer of hil but the command line \((hil\.\w+)\)", allowed):
        rule.units |= set(RANK) - {m.group(1), "hil.__main__"}
        allowed = allowed.replace(m.group(0), "")
    for m in re.finditer(r"(hil\.\w+) and below", allowed):
        rule.units |= {u for u, r in RANK.items() if r <= RANK[m.group(1)] and u != "tools"} - {"hil.pytest_plugin"}
    allowed = re.sub(r"(hil\.\w+) and below", r"\1", allowed)
    for m in re.finditer(r"(hil|plant)'s base modules(?: \(([^)]*)\))?", allowed):
        pkg, listed = m.group(1), m.group(2)
        names = [n.strip() for n in listed.split(",")] if listed else (HIL_BASE if pkg == "hil" else ())
        if pkg == "hil" and not listed:
            rule.units.add("hil")
        rule.modules |= {f"{pkg}.{n}" for n in names}
        if pkg == "hil":
            rule.modules.add("hil")                  # the package itself (its __version__)
    allowed = re.sub(r"(hil|plant)'s base modules(?: \([^)]*\))?", "", allowed)
    allowed = re.sub(r"\([^)]*\)", "", allowed)      # remarks: "(the Foxglove channels it serves)"
    named = [t for t in THIRD_PARTY if re.search(rf"\b{t}\b", allowed)]
    if named:
        rule.third_party = set(named)
    for t in THIRD_PARTY:
        allowed = re.sub(rf"\b{t}\b", "", allowed)
    allowed = allowed.replace("the standard library", "")
    for name in _names(allowed, "May import"):
        if name == "plant":
            rule.units |= {"plant", "plant.reference"}
        elif name in RANK:
            rule.units.add(name)
        else:
            rule.modules.add(name)
    return rule


def rules(root: Path) -> dict[str, Rule]:
    """unit -> Rule for every unit whose package or tools script states one."""
    out = {}
    for init in sorted([*root.glob("hil/**/__init__.py"), *root.glob("plant/**/__init__.py")]):
        me = module_name(root, init)
        if unit(me) != me:
            continue                               # a package inside a unit: the unit's rule holds
        doc = ast.get_docstring(ast.parse(init.read_text())) or ""
        out[me] = parse_may_import(doc, me)
    for script in sorted(root.glob("tools/*.py")):         # each tools script is held to its own sentence
        doc = ast.get_docstring(ast.parse(script.read_text())) or ""
        r = parse_may_import(doc, "tools")
        r.units.add("tools")
        out[module_name(root, script)] = r
    return out


def python_files(root: Path) -> list[Path]:
    return sorted([*root.glob("hil/**/*.py"), *root.glob("plant/**/*.py"), *root.glob("tools/*.py")])


def python_violations(root: Path) -> list[str]:
    """Every import that breaks its package's May import, a ban, an only-importers clause or the layers."""
    table = rules(root)
    mods = modules(root)
    bad = []
    for path in python_files(root):
        me = module_name(root, path)
        mine = unit(me) if not me.startswith("tools.") else "tools"
        where = path.relative_to(root)
        for line, target in imports_of(root, path, mods):
            theirs = unit(target)
            if theirs is not None and theirs != mine and RANK[theirs] > RANK[mine]:
                bad.append(f"{where}:{line} ({mine}, layer {RANK[mine]}) imports {target} (layer {RANK[theirs]})")
            rule = table.get(me if mine == "tools" else mine)
            if rule is not None and theirs != mine:
                if rule.bans(target):
                    bad.append(f"{where}:{line} imports {target}, which {mine}'s docstring says never")
                elif not rule.allows(target):
                    bad.append(f"{where}:{line} imports {target}, not in {mine}'s 'May import'")
            if theirs is not None and theirs != mine:
                them = table.get(theirs)
                if them is not None and them.only_importers is not None and mine not in them.only_importers:
                    bad.append(f"{where}:{line} imports {target}, which only {sorted(them.only_importers)} may")
    return bad


def import_graph(root: Path) -> dict[str, set[str]]:
    """module -> the hil/plant/tools modules it imports (a package's name stands for its __init__)."""
    graph = {}
    mods = modules(root)
    for path in python_files(root):
        me = module_name(root, path)
        graph[me] = {t for _, t in imports_of(root, path, mods) if unit(t) is not None and t != me}
    return {m: {t for t in ts if t in graph} for m, ts in graph.items()}


def cycles(root: Path) -> list[list[str]]:
    """The import circles: each strongly connected set of more than one module (or a module importing itself)."""
    graph = import_graph(root)
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10000))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def firmware_violations(root: Path) -> list[str]:
    """#include "..." lines that break the firmware's layering (core knows nothing of the boards)."""
    fw = root / "firmware"
    core = {p.name for p in (fw / "core").glob("*.h")}
    boards = {b: {p.name for p in (fw / "boards" / b).glob("*.h")} for b in FIRMWARE_BOARDS}
    bad = []
    for path in sorted([*(fw / "core").glob("*.[ch]*"), *(fw / "boards").glob("*/*.[ch]*")]):
        if path.suffix not in (".h", ".cpp", ".c"):
            continue
        where = path.relative_to(root)
        if path.parent.name == "core":
            allowed, who = core, "the core"
        else:
            board = path.parent.name
            if board not in FIRMWARE_BOARDS:
                bad.append(f"{where}: board {board!r} has no entry in FIRMWARE_BOARDS (tests/meta/layers.py)")
                continue
            allowed = core | boards[board] | {h for b in FIRMWARE_BOARDS[board] for h in boards[b]} \
                | set(BOARD_GENERATED.get(board, ()))
            who = f"the {board} board"
        for m in INCLUDE.finditer(path.read_text()):
            name = m.group(1)
            if name in allowed or name in GENERATED_HEADERS:
                continue
            line = path.read_text()[:m.start()].count("\n") + 1
            bad.append(f"{where}:{line} includes {name!r}, which {who} may not")
    return bad
