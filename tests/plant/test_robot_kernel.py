"""The robot profile's compiled substeps (plant/robot_kernel.py): the plant's attributes are views of the kernel's
state array, and a run does not depend on what ran before it in the process (no state left in shared arrays)."""
import sys
from pathlib import Path

from plant.params import ControllerParams, RobotParams
from plant.profiles import load_robot
from plant.robot_plant import RobotPlant, warm_kernel
from plant.sim import run_closed_loop
from plant.world import WorldConfig

sys.path.insert(0, str(Path(__file__).resolve().parent))
from robot_loop_digest import digest  # noqa: E402

PROF = load_robot()


def test_attributes_write_the_state_and_reads_are_copies():
    assert warm_kernel() > 0.0
    p = RobotPlant(PROF, RobotParams(), (1.0, 2.0, 0.5), PROF.physics.rate_hz)
    assert p.body == (1.0, 2.0, 0.5, 0.0, 0.0, 0.0) and p.stuck == [True] * 4 and p.limited == [False] * 4
    p.body = (1.0, 2.0, 0.5, 0.2, 0.0, 0.0)          # moving forward: the next period starts from it
    p.om[0] = 99.0                                   # a copy: the state keeps its wheel rate
    assert p.om == [0.0] * 4
    p.advance((0.0,) * 4, 0.01)
    assert 1.0 < p.body[0] < 1.0 + 0.2 * 0.01 and p.body[3] < 0.2      # it coasted and was braked
    assert isinstance(p.psi, list) and isinstance(p.body, tuple) and all(isinstance(s, bool) for s in p.stuck)


def test_a_run_does_not_depend_on_the_runs_before_it():
    cp = ControllerParams.from_toml()
    a = WorldConfig(scenario="field", controller="ah2", uncertainty=0.3, variation="sin", seed=3, duration_s=3.0,
                    profile="robot")
    b = WorldConfig(scenario="field", controller="h2", uncertainty=0.5, variation="step", seed=4, duration_s=3.0,
                    profile="robot")
    first = digest(run_closed_loop(a, cp))
    other = digest(run_closed_loop(b, cp))
    assert digest(run_closed_loop(a, cp)) == first != other
