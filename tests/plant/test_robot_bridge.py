"""The plant's averaged bridge model against an independent switching-circuit computation over duty x speed x
armature inductance, at the board's PWM frequency (plant/robot.toml [driver] pwm_hz).

The circuit: L di/dt = v_bridge(t, i) - R i - Ke w, integrated exactly over each step with the bridge's
voltage held, for 40 PWM periods (periodic steady state: L/R <= 1 ms), then averaged over the last 10.
- slow decay (sign-magnitude: PWM on one input, the other low, EN high): on, the bus through two conducting
  switches (drop v_drop_0 + r_drop |i|); off, the low sides short the motor (no drop). This is the bridge the
  plant's averaged model (plant.motor) describes: the tests hold it to that map.
- fast decay (as the robot board is wired today: PWM on EN, firmware/boards/robot/motor_pwm.cpp): off, every
  switch opens; the current returns to the bus through two flyback diodes (-(V + 2 V_f)) until it reaches 0,
  then the motor is open (coasts). The plant does not model it: the last test measures how far apart they are
  (docs/robot.md, "The bridge"), which is the documented mismatch of issue 28 item 2.
"""
import math

import numpy as np
import pytest

from plant.motor import armature_current, fast_decay_average, motor_torque, motor_consts
from plant.profiles import load_robot

PROF = load_robot()
M, DRV = PROF.motor, PROF.driver
V_BUS = 15.5
V_F = 1.0                                 # CLASS: the flyback diodes' drop at ~1 A (1N4007 / UF400x class)
DUTIES = np.array([0.05, 0.15, 0.3, 0.45, 0.6, 0.8, 0.95])
SPEEDS = np.array([-6.0, -2.0, 0.0, 2.0, 6.0, 10.0])   # rad/s at the wheel
INDUCTANCES = np.array([0.5e-3, 1e-3, 2e-3, 4e-3])     # H: the 0.5-4 mH of 37 mm gearmotors (CLASS)


def _switching_average(duty, omega, L, mode, periods=40, steps=400, keep=10):
    """Mean current (A), mean output torque (N m), and the current's least and largest value in the periodic
    steady state, of the switching circuit, vectorised over the inputs."""
    duty, omega, L = np.broadcast_arrays(np.asarray(duty, float), np.asarray(omega, float), np.asarray(L, float))
    R, ke, eta = M.resistance, M.ke, M.gear_efficiency
    T = 1.0 / DRV.pwm_hz
    h = T / steps
    i = np.zeros(duty.shape)
    s_i = np.zeros(duty.shape)
    s_t = np.zeros(duty.shape)
    lo, hi = np.full(duty.shape, np.inf), np.full(duty.shape, -np.inf)
    a = np.exp(-R * h / L)
    e = ke * omega
    for p in range(periods):
        for k in range(steps):
            on = (k + 0.5) / steps < duty
            sg = np.sign(i)
            drop = (DRV.v_drop_0 + DRV.r_drop * np.abs(i)) * sg
            if mode == "slow":
                v = np.where(on, V_BUS - drop, 0.0)
            else:
                v = np.where(on, V_BUS - drop, -(V_BUS + 2 * V_F) * sg)
            target = (v - e) / R                              # the current the held voltage drives towards
            new = target + (i - target) * a                   # exact over h with v held
            if mode == "fast":                                # the diodes block: an open bridge holds i at 0
                crossed = (~on) & (np.sign(new) != sg) & (sg != 0)
                idle = (~on) & (sg == 0) & (np.abs(e) <= V_BUS + 2 * V_F)
                new = np.where(crossed | idle, 0.0, new)
            i = new
            if p >= periods - keep:
                s_i += i
                drive = i * omega >= 0.0
                s_t += np.where(drive, eta * M.kt * i, M.kt * i / eta)
                lo, hi = np.minimum(lo, i), np.maximum(hi, i)
    n = keep * steps
    return s_i / n, s_t / n, lo, hi


def _plant_map():
    mc = motor_consts(M, DRV)
    d, w = np.meshgrid(DUTIES, SPEEDS, indexing="ij")
    cur = np.vectorize(lambda dd, ww: armature_current(dd, ww, V_BUS, M, DRV))(d, w)
    tor = np.vectorize(lambda dd, ww: motor_torque(dd, ww, V_BUS, mc))(d, w)
    return d, w, cur, tor


def test_the_pwm_frequency_is_the_boards():
    assert DRV.pwm_hz == pytest.approx(16e6 / 64 / 256)


@pytest.mark.parametrize("L", INDUCTANCES)
def test_slow_decay_switching_averages_are_the_plants_map(L):
    """Over duty x speed, at each inductance, below the driver's 2 A (the plant's limit acts there; the L298 has
    none, so those points are left out): where the current keeps its sign through the period, the switching
    circuit's mean current and torque are the plant's averaged ones (1 % + 5 mA, 1 % + 5 mN m) where the ripple
    is small, and within the ripple's share of the driver's resistive drop, d r_drop (i_max - i_min) / R, else. Where the ripple crosses zero the drop (and the gear's efficiency) flip inside a period: the mean
    current is still (<v> - Ke w) / R exactly (L di/dt averages to 0), so the averaged model is off by at most
    what the drop's mean can differ, d (2 v_drop_0 + r_drop (i_max - i_min)) / R: the stated error of averaging
    (its dead band, no current while d V - Ke w is inside d v_drop_0, is such an artefact)."""
    d, w, cur, tor = _plant_map()
    i_sw, t_sw, lo, hi = _switching_average(d, w, L, "slow")
    valid = (np.abs(cur) < DRV.current_limit_a - 0.05) & (np.maximum(np.abs(lo), np.abs(hi)) < 3 * DRV.current_limit_a)
    strict = valid & (np.sign(lo) == np.sign(hi))
    loose = valid & ~strict
    assert strict.sum() >= 5 and valid.sum() >= 0.5 * valid.size
    print(f"L {L * 1e3:.1f} mH: {strict.sum()} of {valid.sum()} points keep the current's sign through the period")
    # the drop's resistive part is d r_drop <i>_on, the model's d r_drop <i>: they differ by the ripple's share
    ripple = d * DRV.r_drop * (hi - lo) / M.resistance
    assert np.all(np.abs(i_sw - cur)[strict] <= (0.01 * np.abs(cur) + 0.005 + ripple)[strict])
    assert np.all(np.abs(t_sw - tor)[strict] <= (0.01 * np.abs(tor) + 0.005 + M.kt / M.gear_efficiency * ripple)[strict])
    small = strict & (hi - lo < 0.2)                                     # little ripple: the average is exact
    assert small.sum() >= (2 if L >= 4e-3 else 0)
    assert np.all(np.abs(i_sw - cur)[small] <= (0.01 * np.abs(cur) + 0.005)[small])
    bound = d * (2 * DRV.v_drop_0 + DRV.r_drop * (hi - lo)) / M.resistance + 0.005
    assert np.all(np.abs(i_sw - cur)[loose] <= bound[loose])


def test_fast_decay_as_wired_is_far_from_the_plants_map():
    """The board as wired (EN-PWM): at duty 0 the motor coasts where the plant brakes, and at 6 rad/s and duty
    0.45 (inside the averaged model's dead band: 0 N m) the wired bridge drives forward with a torque that moves
    with the inductance, while a slow-decay bridge would brake; the printed table is docs/robot.md's."""
    d, w, cur, tor = _plant_map()
    rows = []
    for L in INDUCTANCES:
        _, t_fast, _, _ = _switching_average(d, w, L, "fast")
        _, t_slow, _, _ = _switching_average(d, w, L, "slow")
        j = list(SPEEDS).index(6.0)
        k = list(DUTIES).index(0.45)
        rows.append((L, tor[k, j], t_slow[k, j], t_fast[k, j]))
        print(f"L {L * 1e3:.1f} mH, 6 rad/s, duty 0.45: plant {tor[k, j]:+.3f} N m, slow decay {t_slow[k, j]:+.3f}, "
              f"fast decay {t_fast[k, j]:+.3f}")
    fast = np.array([r[3] for r in rows])
    assert np.all(np.abs(fast - rows[0][1]) > 0.05)                      # fast decay: not
    assert np.ptp(fast) > 0.05                                            # and it moves with L
    i0, t0, _, _ = _switching_average(0.0, 6.0, 1e-3, "fast")
    brake = motor_torque(0.0, 6.0, V_BUS, motor_consts(M, DRV))
    assert abs(float(t0)) < 1e-9 and brake < -1.0                         # coast against the plant's brake
    print(f"duty 0 at 6 rad/s: the plant brakes with {brake:+.2f} N m, the wired bridge coasts ({float(t0):+.2f})")
    assert math.isfinite(float(i0))


@pytest.mark.parametrize("L", INDUCTANCES)
def test_the_fast_decay_average_is_the_wired_switching_circuit(L):
    """plant.motor.fast_decay_average (exact piecewise exponentials, iterated to the periodic steady state) against
    the switching circuit above in its wired (fast-decay) mode, over duty x speed, at each inductance: mean current
    within 0.5 % + 3 mA and mean torque within 0.5 % + 5 mN m (the circuit's 400 steps a period put the duty's edge
    and the diodes' cut-off to within 1/400 of a period: ~0.25 % of the current). Both signs of the duty (the
    bridge is symmetric), duty 0 coasts, and nothing caps the current at the L298's 2 A rating."""
    d, w = np.meshgrid(DUTIES, SPEEDS, indexing="ij")
    i_sw, t_sw, _, _ = _switching_average(d, w, L, "fast")
    avg = np.vectorize(lambda dd, ww: fast_decay_average(dd, ww, V_BUS, L, M, DRV, V_F), otypes=[float, float])
    i_av, t_av = avg(d, w)
    assert np.all(np.abs(i_av - i_sw) <= 0.005 * np.abs(i_sw) + 0.003), np.max(np.abs(i_av - i_sw))
    assert np.all(np.abs(t_av - t_sw) <= 0.005 * np.abs(t_sw) + 0.005), np.max(np.abs(t_av - t_sw))
    i_neg, t_neg = avg(-d, -w)
    assert np.array_equal(i_neg, -i_av) and np.array_equal(t_neg, -t_av)
    assert fast_decay_average(0.0, 6.0, V_BUS, L, M, DRV, V_F) == (0.0, 0.0)
    if L <= 1e-3:                                   # low inductance: full duty against the motion exceeds 2 A
        assert np.max(np.abs(i_av)) > DRV.current_limit_a + 0.5
    print(f"L {L * 1e3:.1f} mH: fast-decay average within {np.max(np.abs(i_av - i_sw)) * 1e3:.2f} mA and "
          f"{np.max(np.abs(t_av - t_sw)) * 1e3:.2f} mN m of the circuit")
