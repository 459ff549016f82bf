"""The paper plant's dynamics have one source (plant/paper_kernel.py, compiled): the per-run loop, the batched
loop and plant.dynamics call it, no other module writes the formulas, and every output is bit for bit what the
plain-Python code gave before (the digests in paper_loop_digests.json were written by it)."""
import ast
import json
import sys
from pathlib import Path

import pytest

from plant import batch_kernel, dynamics, paper_kernel, world

sys.path.insert(0, str(Path(__file__).resolve().parent))
import paper_loop_digest as D  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
WANT = json.loads(D.DIGESTS.read_text())
# a line of the closed-form solve of G a = f and one of the RK4 update: in the kernel, nowhere else in plant/
FORMULAS = ("aw = (f2 - (ga * f0 + gb * f1) / Mt) / schur", "q0 += h6 * (p10 + 2.0 * (p20 + p30) + p40)")


@pytest.mark.parametrize("loop", ["per-run", "kernel"])
@pytest.mark.parametrize("case", D.CASES, ids=lambda c: "/".join(str(v) for v in c[:6]))
def test_closed_loop_runs_are_bit_identical_to_the_plain_python_loop(case, loop):
    """The per-run loop (World + Pipeline) and one run through the compiled kernel (plant.batch.run_single,
    what hil sim runs) give every time series and metric the plain-Python code gave."""
    from plant.batch import run_single
    from plant.params import ControllerParams
    from plant.sim import run_closed_loop

    run = run_closed_loop if loop == "per-run" else run_single
    got = D.digest(run(D._config(case), ControllerParams.from_toml()))
    assert got == WANT["/".join(str(v) for v in case)]


def test_hil_sim_runs_the_paper_profile_through_the_compiled_kernel(monkeypatch, capsys):
    """One `hil sim` run goes through plant.batch.run_single and prints the per-run loop's figures."""
    import plant.batch as B
    from hil.cli.sim import JSON_KEYS, main
    from plant.params import ControllerParams
    from plant.sim import run_closed_loop
    from plant.world import WorldConfig

    calls, real = [], B.run_single
    monkeypatch.setattr(B, "run_single", lambda *a: calls.append(a) or real(*a))
    assert main(["--profile", "paper", "--scenario", "field", "--controller", "ah2", "--duration", "6", "--seed", "4", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    want = run_closed_loop(WorldConfig(scenario="field", controller="ah2", duration_s=6.0, seed=4),
                           ControllerParams.from_toml()).metrics
    assert len(calls) == 1 and {k: got[k] for k in JSON_KEYS if k != "wall_s"} == \
        {k: want[k] for k in JSON_KEYS if k != "wall_s"}


def test_world_stepped_by_hand_and_the_dynamics_are_bit_identical():
    assert D.world_digest() == WANT["world"]
    assert D.dynamics_digest() == WANT["dynamics"]


def test_the_batched_loop_is_bit_identical():
    assert D.batch_digest() == WANT["batch"]


def test_every_loop_calls_the_one_compiled_source():
    assert batch_kernel.accel is paper_kernel.accel and batch_kernel.wheels is paper_kernel.wheels
    assert batch_kernel.rk4 is paper_kernel.rk4
    assert world.paper_kernel is paper_kernel and dynamics.paper_kernel is paper_kernel
    tree = ast.parse((ROOT / "plant" / "paper_kernel.py").read_text())
    for node in tree.body:                     # compiled once, then loaded from numba's on-disk cache
        if isinstance(node, ast.FunctionDef):
            assert [ast.unparse(d) for d in node.decorator_list] == ["njit(cache=True)"], node.name


def test_no_other_module_writes_the_dynamics():
    copies = []
    for path in sorted((ROOT / "plant").rglob("*.py")):
        if path.name == "paper_kernel.py":
            continue
        text = path.read_text()
        copies += [f"{path.relative_to(ROOT)}: {f}" for f in FORMULAS if f in text]
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef) and node.name in ("rk4_period_reference", "derivs_cs"):
                copies.append(f"{path.relative_to(ROOT)}: def {node.name}")
    assert copies == []
    kernel = (ROOT / "plant" / "paper_kernel.py").read_text()
    assert all(f in kernel for f in FORMULAS)          # the markers are real lines of the source
