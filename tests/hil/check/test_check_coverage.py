"""``hil check`` says which PIPELINE.md branches its input never exercised (counted by the float64 reference as it
steps): no golden's wall reading comes near the wall correction's innovation gate, and a build may change what
no input exercises. A session made to exercise them (a tiny WALL_GATE, a cut-cable stall) shows the counters
move, and that a stall's link loss, re-baseline and skipped adaptation are then covered."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil.check import CheckConfig, load_run, run_check
from hil.session import Session, SessionConfig
from hil.session.verdict import VerdictCriteria
from plant.reference.pipeline import COVERAGE_BRANCHES

ROOT = Path(__file__).resolve().parents[3]
GOLDEN = ROOT / "recordings" / "golden"


def _coverage_item(rep):
    return next(i for i in rep.items if i.name == "coverage.unexercised_branches")


def test_the_goldens_leave_the_wall_gate_unexercised_and_the_check_says_so():
    rep = run_check(CheckConfig(file=GOLDEN / "field-ah2-robot.mcap"))
    cov = rep.figures["coverage"]
    assert set(cov["counts"]) == set(COVERAGE_BRANCHES)
    assert cov["counts"]["wall.gate_accept"] > 0 and cov["counts"]["guard.acting"] > 0
    # Table 6's body (issue 28) reads walls 1.4 % short (the board's assumed 20 C): the largest innovation is
    # 0.067 m, still under the 0.2 m gate
    assert "wall.gate_reject" in cov["never"] and 0.0 < cov["max_wall_innovation_m"] < cov["wall_gate_m"]
    item = _coverage_item(rep)
    assert item.passed and item.value == len(cov["never"]) and "wall.gate_reject" in item.detail
    assert f"largest wall innovation {cov['max_wall_innovation_m']:.3f} m (WALL_GATE 0.2 m)" in item.detail
    # without the branches golden no golden rejects a wall reading, loses the link or clips Lambda_hat; with
    # it, what none exercises is named in docs/check.md
    never = set(COVERAGE_BRANCHES)
    for path in sorted(GOLDEN.glob("*.mcap")):
        if "branches" not in path.name:
            never &= set(run_check(CheckConfig(file=path)).figures["coverage"]["never"])
    assert {"wall.gate_reject", "failsafe.link_loss", "projection.clipped", "guard.stale"} <= never
    never &= set(run_check(CheckConfig(file=GOLDEN / "field-ah2-robot-branches.mcap")).figures["coverage"]["never"])
    assert never == {"guard.no_ranges", "allocation.saturated", "motor.duty_saturated"}


@pytest.fixture(scope="module")
def exercised(tmp_path_factory, avr_elf) -> Path:
    path = tmp_path_factory.mktemp("cov") / "cov.mcap"
    Session(SessionConfig(target="sim", scenario="field", controller="ah2", profile="robot", duration_s=4.0,
                          record=path, elf=avr_elf, params={"WALL_GATE": 0.002},
                          faults=["stall=100ms@1.5s"], verdict=VerdictCriteria(min_reply_fraction=0.5))).run()
    return path


def test_a_session_made_to_exercise_them_moves_the_counters(exercised):
    run = load_run(exercised)
    assert run.losses, "the stall should have made the firmware declare a link loss"
    rep = run_check(CheckConfig(file=exercised))
    cov = rep.figures["coverage"]["counts"]
    for branch in ("wall.gate_reject", "failsafe.link_loss", "estimator.rebased", "adaptation.skipped"):
        assert cov[branch] > 0, (branch, cov)
    assert "wall.gate_reject" not in _coverage_item(rep).detail.split(";")[0]
    assert not [i for i in rep.failed if i.group in ("numerics", "status")]       # the reference followed the firmware
