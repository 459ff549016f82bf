"""hil.bench.pins_cost: the pin-level emulation's cost per simulated second, beside serial mode."""

from __future__ import annotations

from hil.bench import pins_cost


def test_pins_cost_figures(avr_elf, robot_elf):
    res = pins_cost.measure(duration_s=2.0, rounds=1, serial_elf=avr_elf, pins_elf=robot_elf)
    assert res["rounds"] == 1 and res["pins_sim_s"] == res["serial_sim_s"] == 2.0
    for io in ("serial", "pins"):
        assert res[f"{io}_wall_per_sim_s"] > 0 and res[f"{io}_bridge_cpu_per_sim_s"] > 0
    # four wheels' x4 edges once the robot moves (it barely does in the first second), the rangers' groups every ~32 ms, a sleeping CPU
    assert res["pins_edges_per_sim_s"] > 1000
    assert res["pins_trig_per_sim_s"] > 20
    assert 0.0 < res["pins_awake_fraction"] < 1.0
    assert res["pins_over_serial_bridge_cpu"] == res["pins_bridge_cpu_per_sim_s"] / res["serial_bridge_cpu_per_sim_s"]
