"""Robot profile sensors against the parts' physics: AHRS noise and drift, HC-SR04 echoes, encoders."""
import dataclasses
import math

import numpy as np
import pytest

from plant.params import HilConstants
from plant.profiles import load_robot
from plant.robot_sensors import AhrsImu, HcSr04Array, RobotEncoders, direct_echo, multipath_echo
from plant.sensors import ray_to_walls

PROF = load_robot()
C = HilConstants.from_toml()
ARENA = (0.0, 0.0, 5.0, 5.0)


def _allan(x, fs, taus):
    """Overlapping Allan deviation of a rate record x sampled at fs, at cluster times taus (s)."""
    theta = np.cumsum(x) / fs
    out = []
    for tau in taus:
        m = int(round(tau * fs))
        d = theta[2 * m:] - 2 * theta[m:-m] + theta[:-2 * m]
        out.append(math.sqrt(np.mean(d ** 2) / (2 * tau ** 2)))
    return np.array(out)


def test_gyro_allan_deviation_has_the_angle_random_walk_slope_and_level():
    """At rest, bias terms off: the int16 gyro output's Allan deviation falls as tau^-1/2 at the level of the
    datasheet's noise density (N = ND / sqrt(2) for a one-sided density), after the part's low-pass."""
    p = dataclasses.replace(PROF.imu, gyro_bias_instability_dph=0.0, gyro_residual_bias_dps=0.0)
    imu = AhrsImu(p, C, 100.0, seed=3)
    rec = np.array([imu.sample((0.0, 0.0), 0.0, 0.0)[1] for _ in range(120_000)], float) / C.GYRO_LSB_PER_DPS
    taus = np.array([0.2, 0.5, 1.0, 2.0, 5.0])
    ad = _allan(rec, 100.0, taus)
    slope = np.polyfit(np.log(taus), np.log(ad), 1)[0]
    assert slope == pytest.approx(-0.5, abs=0.05)
    assert ad[2] == pytest.approx(p.gyro_noise_dps_rthz / math.sqrt(2.0), rel=0.1)


def test_gyro_bias_instability_flattens_the_allan_curve():
    p = dataclasses.replace(PROF.imu, gyro_residual_bias_dps=0.0, gyro_noise_dps_rthz=1e-4)
    imu = AhrsImu(p, C, 100.0, seed=4)
    rec = np.array([imu.sample((0.0, 0.0), 0.0, 0.0)[1] for _ in range(60_000)], float) / C.GYRO_LSB_PER_DPS
    taus = np.array([20.0, 50.0])
    ad = _allan(rec, 100.0, taus) * 3600.0
    assert np.all(ad > 0.3 * p.gyro_bias_instability_dph) and np.all(ad < 3.0 * p.gyro_bias_instability_dph)


def test_heading_drifts_with_the_residual_bias_and_lags():
    p = dataclasses.replace(PROF.imu, gyro_bias_instability_dph=0.0, gyro_noise_dps_rthz=0.0, heading_noise_deg=0.0,
                            acc_noise_ug_rthz=0.0)
    imu = AhrsImu(p, C, 100.0, seed=5)
    for _ in range(6000):                       # 60 s at rest
        out = imu.sample((0.0, 0.0), 0.0, 0.0)
    drift = out[2] * C.HEADING_RAD_PER_LSB
    assert drift == pytest.approx(imu.bias0 * 60.0, abs=math.radians(0.07))
    assert abs(imu.bias0) <= math.radians(p.gyro_residual_bias_dps) and abs(math.degrees(drift)) > 0.01
    imu = AhrsImu(dataclasses.replace(p, gyro_residual_bias_dps=0.0), C, 100.0, seed=5)
    got = [imu.sample((0.0, 0.0), 0.0 if k < 10 else 0.5, 0.0)[2] for k in range(14)]
    n_lat = round(p.heading_latency_s * 100)
    assert got[10 + n_lat - 1] == 0 and got[10 + n_lat] != 0   # the step shows after the latency


def test_ranger_sees_a_smooth_wall_only_inside_the_max_incidence():
    mx = math.radians(PROF.ranger.max_incidence_deg)
    px, py = 2.5, 1.0                           # 1 m from the wall y = 0, beam towards it
    for inc in (0.0, mx - 0.01):
        assert direct_echo(px, py, -math.pi / 2 + inc, ARENA, mx) == pytest.approx(1.0)
    assert direct_echo(px, py, -math.pi / 2 + mx + 0.01, ARENA, mx) == math.inf
    # the paper profile reads the cone edge there instead
    assert ray_to_walls(px, py, -math.pi / 2 + mx + 0.01, math.radians(7.5), ARENA) < 1.2
    # the late echo of two bounces is longer than the wall's distance
    assert multipath_echo(px, py, -math.pi / 2 + 0.7, ARENA) > 1.0 / math.cos(0.7)


def test_ranger_latency_sound_speed_and_timeout():
    r = HcSr04Array(dataclasses.replace(PROF.ranger, noise_mm=0.0, multipath_prob=0.0, fire_mode="sequential"), C, seed=0)
    pose = (2.5, 3.0 - 0.40, 0.0)               # front ranger (x = +0.40) 2 m from nothing... face wall x=5
    pose = (5.0 - 0.40 - 3.0, 2.5, 0.0)         # front ranger 3 m from the wall x = 5
    r.tick(0.0, pose, ARENA)
    assert r.ranges()[0] == C.RANGE_NO_ECHO     # fired, echo still in flight
    te = 2 * 3.0 / PROF.ranger.sound_speed
    r.tick(te - 1e-4, pose, ARENA)
    assert r.ranges()[0] == C.RANGE_NO_ECHO
    r.tick(te + 1e-4, pose, ARENA)
    expect = 3000.0 * PROF.ranger.assumed_speed / PROF.ranger.sound_speed     # the part assumes 344.8 m/s
    assert r.ranges()[0] == pytest.approx(expect, abs=PROF.ranger.resolution_mm)
    assert abs(r.ranges()[0] - 3000) > 15                   # a 28 deg C room reads ~1 % short
    far = HcSr04Array(dataclasses.replace(PROF.ranger, multipath_prob=0.0, fire_mode="sequential"), C, seed=0)
    big = (0.0, 0.0, 20.0, 20.0)
    far.tick(0.0, (10.0, 10.0, 0.0), big)
    far.tick(0.05, (10.0, 10.0, 0.0), big)
    assert far.ranges()[0] == C.RANGE_NO_ECHO and far.timeouts >= 1   # beyond 4 m: 65535 after the timeout


def test_rangers_fired_together_hear_each_other():
    """Two left-facing rangers 0.4 m apart, the robot turned 15 deg, 0.5 m from the wall: fired together, the far one hears the
    near one's echo first and reads short; fired in sequence it reads its own distance."""
    pose = (2.5, 4.3, math.radians(15.0))
    p = dataclasses.replace(PROF.ranger, noise_mm=0.0, multipath_prob=0.0)
    seq = HcSr04Array(dataclasses.replace(p, fire_mode="sequential"), C, seed=0)
    tog = HcSr04Array(dataclasses.replace(p, fire_mode="together"), C, seed=0)
    own = [seq.true_distance(j, pose, ARENA) for j in range(6)]
    both = tog.crosstalk_distances(pose, ARENA)
    far = 3 if own[3] > own[2] else 2
    assert both[far] < own[far] - 0.005
    assert all(b <= o + 1e-12 for b, o in zip(both, own))


def test_encoder_cpr_and_lost_edges():
    e = RobotEncoders(PROF.encoder, PROF.cpr, 0.01)
    assert PROF.cpr == 11 * 4 * 90
    assert e.read([2 * math.pi, 0.0, 0.0, 0.0])[0] == 300   # max 30 kHz x 10 ms: 3660 of 3960 edges lost
    assert e.lost == 3660
    assert e.read([2 * math.pi + 0.01, 0.0, 0.0, 0.0])[0] == 300 + math.floor(0.01 * PROF.cpr / (2 * math.pi))


def test_serial_mode_fires_the_rangers_on_the_board_schedule():
    """fire_mode groups (the default): rangers 0, 2, 4 fired together at 0, published when the board's 60 ms
    window closes; 1, 3, 5 fired 2 ms later; each ranger every 2 x 62 ms, never inside the datasheet's cycle."""
    import re
    import tomllib
    from pathlib import Path

    p = dataclasses.replace(PROF.ranger, noise_mm=0.0, multipath_prob=0.0)
    assert p.fire_mode == "groups"
    root = Path(__file__).resolve().parents[2]
    pins = tomllib.loads((root / "firmware/boards/robot/pinmap.toml").read_text())["ranger"]
    src = (root / "firmware/boards/robot/ranger.cpp").read_text()
    listen_ms = int(re.search(r"#define LISTEN_CYCLES \((\d+)UL \* 16000UL\)", src).group(1))
    gap_ms = int(re.search(r"#define GAP_CYCLES \((\d+)UL \* 16000UL\)", src).group(1))
    assert [list(g) for g in p.groups] == pins["groups"] and p.listen_s * 1000 == pins["listen_ms"] == listen_ms
    assert p.gap_s * 1000 == gap_ms and listen_ms >= 60          # the HC-SR04's measurement cycle
    r = HcSr04Array(p, C, seed=0)
    pose = (2.5, 2.5, 0.0)                      # every ranger sees a wall within 2.3 m
    window = p.trig_s + p.listen_s
    r.tick(0.0, pose, ARENA)
    r.tick(window - 1e-6, pose, ARENA)
    assert r.ranges() == [C.RANGE_NO_ECHO] * 6   # the echoes are in, but the board publishes at the window's end
    r.tick(window + 1e-6, pose, ARENA)
    got = r.ranges()
    assert all(got[j] != C.RANGE_NO_ECHO for j in (0, 2, 4)) and all(got[j] == C.RANGE_NO_ECHO for j in (1, 3, 5))
    assert r.next_fire == pytest.approx(window + p.gap_s) and r.pings == 3
    r.tick(2 * (window + p.gap_s) - 1e-6, pose, ARENA)
    assert all(v != C.RANGE_NO_ECHO for v in r.ranges()) and r.pings == 6
    # the true 2.1 m to the front wall read with the part's 58 us/cm rule in 28 deg C air
    assert got[0] == pytest.approx(2100.0 * p.assumed_speed / p.sound_speed, abs=p.resolution_mm)
