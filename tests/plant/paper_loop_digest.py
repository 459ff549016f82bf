"""Digest of the paper profile's outputs: every per-step output of a set of closed-loop runs
(plant.sim.run_closed_loop: true pose, reference, estimate, torques, lambda_hat, true lambda, errors, status,
every metric but wall_s), the World's truth() and sensor frames along a run driven by hand, and the RK4 period
and right-hand side of the dynamics on random states; sha256 each. tests/plant/paper_loop_digests.json holds
them as the per-run loop, the batched kernel and the reference gave them before the paper plant's dynamics were
made one compiled source; tests/plant/test_paper_dynamics_source.py compares against it.

    python tests/plant/paper_loop_digest.py --write FILE.json     # before a change
    python tests/plant/paper_loop_digest.py --check FILE.json     # after it: exit 1 on any difference
"""
from __future__ import annotations

import hashlib
import json
import random
import struct
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import robot_loop_digest  # noqa: E402
from robot_loop_digest import digest  # noqa: E402,F401 (the same digest of a SimResult)

DIGESTS = Path(__file__).resolve().parent / "paper_loop_digests.json"

# (scenario, controller, uncertainty, variation, seed, duration_s, control Hz, physics Hz, noise, fric):
# both controllers, every variation, the walls of the field (rangers, guard), 1, 2 and 4 substeps, friction off
CASES = (("rect", "ah2", 0.2, "const", 0, 20.0, 100.0, 200.0, True, None),
         ("rect", "h2", 0.3, "sin", 1, 20.0, 100.0, 200.0, True, None),
         ("rect", "ah2", 0.1, "step", 2, 20.0, 100.0, 400.0, True, None),
         ("triangle", "ah2", 0.0, "none", 3, 10.0, 100.0, 100.0, False, None),
         ("field", "ah2", 0.2, "step", 4, 25.0, 100.0, 200.0, True, None),
         ("field", "h2", 0.2, "const", 5, 10.0, 50.0, 200.0, True, 0.0))


def _floats(h, values) -> None:
    h.update(struct.pack(f"<{len(values)}d", *values))


def _config(case):
    from plant.params import RobotParams
    from plant.world import WorldConfig

    sc, ctl, unc, var, seed, dur, rate, phys, noise, fric = case
    robot = RobotParams() if fric is None else RobotParams(fric=fric)
    return WorldConfig(scenario=sc, controller=ctl, uncertainty=unc, variation=var, seed=seed, duration_s=dur,
                       control_rate_hz=rate, physics_rate_hz=phys, sensor_noise=noise, robot=robot)


def world_digest() -> str:
    """A World stepped by hand as the rig steps it (sensor_frame, ranges_due, advance with given torques,
    truth): every frame, range set and truth, hashed."""
    from plant.world import World, WorldConfig

    h = hashlib.sha256()
    rnd = random.Random(17)
    for cfg in (WorldConfig(scenario="field", seed=9, duration_s=3.0, variation="sin"),
                WorldConfig(scenario="rect", seed=10, duration_s=3.0, physics_rate_hz=300.0)):
        w = World(cfg)
        while not w.done:
            rng = w.ranges_due()
            if rng is not None:
                h.update(json.dumps(rng, sort_keys=True).encode())
            h.update(json.dumps(w.sensor_frame(), sort_keys=True, default=list).encode())
            w.advance([rnd.uniform(-3.0, 3.0) for _ in range(4)])
            h.update(json.dumps(w.truth(), sort_keys=True, default=list).encode())
        h.update(json.dumps(w.metrics(), sort_keys=True).encode())
    return h.hexdigest()


def dynamics_digest() -> str:
    """The RK4 period (1-3 substeps) and derivs on random states, with and without friction."""
    from plant import dynamics as dyn
    from plant.params import RobotParams

    h = hashlib.sha256()
    rnd = random.Random(3)
    for prm in (RobotParams(), RobotParams(m_p=3.72, l=0.024, I_p=0.04), RobotParams(fric=0.0)):
        k = dyn.plant_coeffs(prm)
        for _ in range(500):
            s = ([rnd.uniform(-5, 5) for _ in range(3)] + [rnd.uniform(-1, 1) * 10 ** rnd.uniform(-6, 0.5) for _ in range(3)]
                 + [rnd.uniform(-100, 100) for _ in range(4)])
            tau = [rnd.uniform(-30, 30) for _ in range(4)]
            n = rnd.choice((1, 2, 3))
            _floats(h, dyn.rk4_period(s, tau, k, 0.01 / n, n))
            _floats(h, dyn.derivs(s[2], s[3], s[4], s[5], *tau, k))
            _floats(h, dyn.accel(s[0:3], s[3:6], tau, prm))
    return h.hexdigest()


def batch_digest() -> str:
    """The batched kernel's metrics of the CASES (run together), hashed."""
    from plant.batch import run_batch
    from plant.params import ControllerParams

    cp = ControllerParams.from_toml()
    res = run_batch([(_config(c), cp) for c in CASES])
    h = hashlib.sha256()
    for m in res.metrics:
        h.update(json.dumps({k: v for k, v in m.items() if k != "wall_s"}, sort_keys=True, default=repr).encode())
    return h.hexdigest()


def run_all(cases=CASES) -> dict:
    """Every digest: one per closed-loop case, the hand-stepped World, the dynamics, the batch."""
    from plant.params import ControllerParams
    from plant.sim import run_closed_loop

    cp = ControllerParams.from_toml()
    out = {}
    for case in cases:
        out["/".join(str(v) for v in case)] = digest(run_closed_loop(_config(case), cp))
    out["world"] = world_digest()
    out["dynamics"] = dynamics_digest()
    out["batch"] = batch_digest()
    return out


if __name__ == "__main__":
    sys.exit(robot_loop_digest.main(run=run_all, doc=__doc__))
