"""plant.batch: many closed-loop runs at once give, run by run, exactly the metrics of the one-at-a-time loop."""
from __future__ import annotations

import pytest

from plant.batch import run_batch
from plant.params import ControllerParams
from plant.sim import run_closed_loop
from plant.world import World, WorldConfig

CP = ControllerParams.from_toml()
COMPARED = ("rms_position_error_m", "max_position_error_m", "rms_heading_error_deg", "energy_tau2",
            "final_position_error_m", "boundary_contacts", "sim_s")


def _same(cfg: WorldConfig, metrics: dict, cparams: ControllerParams = CP) -> None:
    want = run_closed_loop(cfg, cparams).metrics
    for key in COMPARED:
        assert metrics[key] == want[key], (cfg, key, metrics[key], want[key])


def test_batch_equals_the_per_run_loop_bit_for_bit():
    """Seeds, both controllers, every variation, both trajectories, across IMU-noise blocks and chunk edges."""
    cfgs = [WorldConfig(scenario="rect", controller="ah2", uncertainty=0.2, variation="const", seed=0, duration_s=25.0),
            WorldConfig(scenario="rect", controller="h2", uncertainty=0.2, variation="const", seed=1, duration_s=25.0),
            WorldConfig(scenario="rect", controller="ah2", uncertainty=0.35, variation="sin", seed=2, duration_s=25.0),
            WorldConfig(scenario="rect", controller="h2", uncertainty=0.0, variation="none", seed=3, duration_s=25.0),
            WorldConfig(scenario="rect", controller="ah2", uncertainty=0.1, variation="step", seed=4, duration_s=25.0,
                        scenario_overrides={"payload_time_frac": 0.02}),
            WorldConfig(scenario="triangle", controller="ah2", uncertainty=0.2, variation="sin", seed=5, duration_s=12.0)]
    res = run_batch([(c, CP) for c in cfgs], chunk_steps=700)      # chunks that cut the 1024-frame noise blocks
    for cfg, m in zip(cfgs, res.metrics):
        _same(cfg, m)
    # the payload step happened inside the run (otherwise "step" would test nothing new)
    assert World(cfgs[4]).uncertainty.config.step_time_s < cfgs[4].duration_s


def test_batch_other_timing_noise_off_and_params():
    """A 50 Hz loop (pings every 2.5 steps), 4 RK4 substeps, noise off, and per-run controller parameters."""
    slow = WorldConfig(scenario="rect", controller="ah2", seed=7, duration_s=10.0, control_rate_hz=50.0,
                       physics_rate_hz=200.0)
    quiet = WorldConfig(scenario="rect", controller="h2", seed=8, duration_s=10.0, sensor_noise=False,
                        physics_rate_hz=400.0)
    beta = CP.replace(BETA=0.4, GAMMA_1=2e-3)
    res = run_batch([(slow, CP), (quiet, beta), (quiet, CP)])
    _same(slow, res.metrics[0])
    _same(quiet, res.metrics[1], beta)
    _same(quiet, res.metrics[2])
    assert res.metrics[1]["rms_position_error_m"] != res.metrics[2]["rms_position_error_m"]


def test_field_rangers_guard_and_contacts_are_batched_exactly():
    """The field: rangers with noise, the boundary guard acting near the walls, a payload step; and a path
    into a wall with the guard's push off, so contacts are counted (as many as the per-run loop's)."""
    cfgs = [WorldConfig(scenario="field", controller="ah2", uncertainty=0.0, variation="step", seed=1),
            WorldConfig(scenario="field", controller="h2", uncertainty=0.2, variation="const", seed=2, duration_s=20.0),
            WorldConfig(scenario="field", controller="ah2", seed=3, duration_s=20.0,     # into the wall, twice
                        scenario_overrides={"waypoints": ((1.0, 1.0), (0.2, 1.0), (1.0, 1.0), (0.2, 1.0))})]
    no_push = CP.replace(GUARD_GAIN=0.0)       # the guard only removes force toward the wall: contacts happen
    params = [CP, CP, no_push]
    res = run_batch(list(zip(cfgs, params)), chunk_steps=900)
    for cfg, m, p in zip(cfgs, res.metrics, params):
        _same(cfg, m, p)
    assert res.metrics[2]["boundary_contacts"] == 2


@pytest.mark.parametrize("n", [1, 3])
def test_batch_size_does_not_change_a_run(n):
    """A run's metrics do not depend on which runs share its batch."""
    cfg = WorldConfig(scenario="rect", controller="ah2", seed=11, duration_s=5.0)
    others = [(WorldConfig(scenario="rect", controller="h2", seed=s, duration_s=5.0), CP) for s in range(n)]
    alone = run_batch([(cfg, CP)]).metrics[0]
    mixed = run_batch(others + [(cfg, CP)]).metrics[-1]
    assert {k: alone[k] for k in COMPARED} == {k: mixed[k] for k in COMPARED}


def test_configurations_outside_the_kernel_are_refused():
    """The kernel models the paper profile without the projection: a robot-profile job or LAM_PROJECT=1 is an
    error naming why, not a silently different result (campaigns run those one at a time)."""
    cp = ControllerParams.from_toml()
    with pytest.raises(ValueError, match="profile robot"):
        run_batch([(WorldConfig(duration_s=0.1), cp), (WorldConfig(duration_s=0.1, profile="robot"), cp)])
    with pytest.raises(ValueError, match="LAM_PROJECT=1"):
        run_batch([(WorldConfig(duration_s=0.1), cp.replace(LAM_PROJECT=1))])
    for name in ("HEAD_TAU", "WALL_GAIN"):           # the estimator's fusion stages are not in the kernel either
        with pytest.raises(ValueError, match=name):
            run_batch([(WorldConfig(duration_s=0.1), cp.replace(**{name: 0.5}))])
