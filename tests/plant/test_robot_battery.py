"""The robot's two packs (Table 6 batteries (1) and (2)): the cells read from the cutoffs, a worn motor pack that
sags far enough to saturate the duties, and the logic pack's brown-out at its cutoff as a board event."""
import dataclasses

import pytest

from plant.motor import battery_ocv
from plant.params import ControllerParams
from plant.profiles import ROBOT_TOML, load_robot
from plant.sim import run_closed_loop
from plant.world import World, WorldConfig

PROF = load_robot()


def test_the_packs_are_read_from_table_6_cutoffs():
    """12 V over 4 cells is LiPo's 3.0 V floor (4S); 5 V over 2 is Li-ion's 2.5 V floor (2S2P of 3.2 Ah cells)."""
    b, lb = PROF.battery, PROF.logic_battery
    assert (b.cells, b.capacity_ah, b.cutoff_v) == (4, 5.5, 12.0) and b.cutoff_v / b.cells == 3.0
    assert (lb.cells, lb.capacity_ah, lb.cutoff_v) == (2, 6.4, 5.0) and lb.cutoff_v / lb.cells == 2.5
    assert battery_ocv(1.0, b) == pytest.approx(16.8) and battery_ocv(0.0, lb) == pytest.approx(5.0)
    assert lb.capacity_ah / lb.load_a > 20.0                   # a full logic pack lasts the day


def _toml(tmp_path, soc: float, r_int: float):
    text = ROBOT_TOML.read_text()
    old_soc = "soc_start = 0.9             # ASSUMED: charged, rested\n"
    old_r = "internal_resistance_ohm = 0.1   # CLASS: 4 x ~15 mOhm"
    assert old_soc in text and old_r in text
    text = text.replace(old_soc, f"soc_start = {soc}\n", 1).replace(old_r, f"internal_resistance_ohm = {r_int}   # ", 1)
    path = tmp_path / f"robot-{soc}-{r_int}.toml"
    path.write_text(text)
    assert load_robot(path).battery.internal_resistance_ohm == r_int and load_robot(path).battery.soc_start == soc
    return str(path)


def test_a_worn_pack_sags_far_enough_to_saturate_the_duties(tmp_path):
    """rect at the robot's top speed (0.72 m/s, --cruise), a nearly empty pack (5 % charge): with a healthy
    0.1 ohm the duties keep headroom; with a worn pack's 1 ohm the same charge sags under the same demand and
    the duties saturate (and the tracking suffers). The charge is the same: the internal drop decides."""
    def run(r_int):
        cfg = WorldConfig(scenario="rect", controller="ah2", profile="robot", duration_s=40.0,
                          robot_toml=_toml(tmp_path, 0.05, r_int), scenario_overrides={"cruise_speed": 0.72})
        return run_closed_loop(cfg, ControllerParams.from_toml()).metrics
    healthy, worn = run(0.1), run(1.0)
    print(f"saturated {healthy['saturation_s']:.2f} s / {worn['saturation_s']:.2f} s, rms "
          f"{healthy['rms_position_error_m']:.3f} / {worn['rms_position_error_m']:.3f} m")
    assert healthy["saturation_s"] == 0.0
    assert worn["saturation_s"] > 5.0
    assert worn["rms_position_error_m"] > 1.5 * healthy["rms_position_error_m"]


def test_the_logic_pack_browns_out_at_its_cutoff_as_a_board_event():
    """A logic pack started nearly empty: the board's 0.3 A takes it below 5 V when 2 OCV(soc) - R I = 5 V;
    on the table's first segment (2.5 -> 3.0 V per cell over 5 % charge) that is soc* = 0.05 (R I / 2) / 0.5,
    reached at t* = (soc0 - soc*) 3600 C / I. The world raises it once; the motors coast from then on."""
    lb = dataclasses.replace(PROF.logic_battery, soc_start=0.0017)
    w = World(WorldConfig(scenario="field", controller="ah2", profile="robot", duration_s=30.0))
    side = w._robot
    side.prof = side.prof.replace(logic_battery=lb)
    side.logic_soc = lb.soc_start
    soc_star = 0.05 * (lb.internal_resistance_ohm * lb.load_a / 2.0) / 0.5
    t_star = (lb.soc_start - soc_star) * 3600.0 * lb.capacity_ah / lb.load_a
    assert 5.0 < t_star < 25.0
    events = []
    while not w.done:
        w.advance_duty((0.4, 0.4, 0.4, 0.4))
        ev = w.board_event()
        if ev is not None:
            events.append((w.time_s, ev))
    assert len(events) == 1
    t_ev, text = events[0]
    assert "brown-out" in text and "5 V cutoff" in text
    assert side.brownout_s == pytest.approx(t_star, abs=w.dt)
    assert w.metrics()["brownout_s"] == side.brownout_s
    assert w.truth()["duty"] == (0.0, 0.0, 0.0, 0.0)            # no logic supply: the bridges are off
    fresh = World(WorldConfig(scenario="field", controller="ah2", profile="robot", duration_s=2.0))
    while not fresh.done:
        fresh.advance_duty((0.4, 0.4, 0.4, 0.4))
        assert fresh.board_event() is None
    assert fresh.metrics()["brownout_s"] is None and fresh.metrics()["logic_battery_v_final"] > 7.5
    assert World(WorldConfig(scenario="field", duration_s=1.0)).board_event() is None     # paper: no board
