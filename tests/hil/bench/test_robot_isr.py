"""hil.bench.robot_isr on the robot ELF under the real bridge's pins: the encoders' interrupt load is that of
small ISRs, the robot's top speed loses no count with all four wheels' edges in phase, and the loss onset it
reports is a real loss (the spacing just below the lossless one); the worst-case interrupt latency (the
longest interrupts-off stretch) is shorter than a wheel's edge spacing at top speed."""
from __future__ import annotations

import pytest

from helpers.firmware import BUILD, build_firmware


@pytest.fixture(scope="module")
def figures():
    from hil.bench.robot_isr import measure_robot_isr
    from hil.paths import make_bridge

    make_bridge()
    build_firmware(BUILD, "robot")
    return measure_robot_isr(BUILD / "robot" / "mecanum_hil_robot.elf")


def test_edge_costs_are_those_of_small_isrs(figures):
    assert 40 < figures["robot_enc_edge_a_cycles"] < 120
    assert 40 < figures["robot_enc_edge_b_cycles"] < 160
    assert figures["robot_enc_cpu_at_top"] < 0.25


def test_no_count_lost_at_the_robots_speeds(figures):
    per_wheel_top = figures["robot_top_edges_per_s"] / 4
    assert figures["robot_enc_lossless_rate_4"] > 2 * per_wheel_top
    assert figures["robot_enc_lossless_rate_1"] >= figures["robot_enc_lossless_rate_4"]
    for n in (1, 4):
        assert figures[f"robot_enc_loss_rate_{n}"] > figures[f"robot_enc_lossless_rate_{n}"]


def test_worst_latency_is_shorter_than_an_edge_spacing_at_top_speed(figures):
    """An edge that arrives at the start of the longest interrupts-off stretch is still served before the
    same wheel's next edge at 100 rpm (a lost count needs two edges within it)."""
    spacing = 16_000_000 / (figures["robot_top_edges_per_s"] / 4)
    assert 0 < figures["robot_irq_off_idle_cycles"] <= figures["robot_irq_off_top_cycles"] < spacing
    assert figures["robot_irq_off_top_pc"] > 0

