"""Every test is bounded (issue 34 item 5): a hang is a named failure, not a hung CI.

pytest-timeout gives each test a default limit (pyproject's ``timeout``), and every call in
tests/ that waits on a child process (subprocess.run, check_output, check_call, call, and a
Popen's wait or communicate) passes its own ``timeout=``, so the failure names the command.
"""
from __future__ import annotations

import ast
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
WAITS = {"run", "check_output", "check_call", "call"}     # subprocess.<name>(...)
METHODS = {"wait", "communicate"}                         # <popen>.<name>(...)


def unbounded_calls(source: str) -> list[int]:
    """Line numbers of the calls in ``source`` that wait on a child process without a timeout."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Call) or not isinstance(node.func, ast.Attribute):
            continue
        f = node.func
        on_subprocess = isinstance(f.value, ast.Name) and f.value.id == "subprocess" and f.attr in WAITS
        on_popen = f.attr in METHODS and not (isinstance(f.value, ast.Name) and f.value.id in {"asyncio", "threading"})
        if not (on_subprocess or on_popen):
            continue
        if any(k.arg == "timeout" for k in node.keywords) or any(k.arg is None for k in node.keywords):
            continue                                  # timeout= given (or passed through **kwargs)
        if on_popen and node.args:                    # wait(5) / communicate(data, 5): positional timeout
            if f.attr == "wait" or len(node.args) >= 2:
                continue
        out.append(node.lineno)
    return out


def test_the_checker_sees_a_missing_timeout():
    assert unbounded_calls("import subprocess\nsubprocess.run(['x'])\np.wait()\np.communicate(b'')\n") == [2, 3, 4]
    assert unbounded_calls("subprocess.run(['x'], timeout=5)\np.wait(timeout=1)\np.wait(3)\n"
                           "p.communicate(b'', 5)\nsubprocess.run(x, **kw)\n") == []


def test_every_child_process_wait_in_the_tests_has_a_timeout():
    bad = []
    for path in sorted((ROOT / "tests").rglob("*.py")):
        for line in unbounded_calls(path.read_text()):
            bad.append(f"{path.relative_to(ROOT)}:{line}")
    assert not bad, "calls waiting on a child process without timeout=: " + ", ".join(bad)


def test_pytest_timeout_bounds_every_test():
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())
    opts = conf["tool"]["pytest"]["ini_options"]
    assert 0 < float(opts["timeout"]) <= 900
    assert any(d.startswith("pytest-timeout>=") for d in conf["project"]["optional-dependencies"]["test"])
    import pytest_timeout  # noqa: F401  (installed by make build: the limit is enforced, not only configured)
