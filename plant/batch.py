"""Many closed-loop runs (World + the float64 reference Pipeline) integrated at once over a batch axis.

run_batch(jobs) returns, per run, the same metrics dict plant.sim.run_closed_loop returns (bit-identical:
tests/plant/test_batch.py), far faster: the runs' states are rows of numpy arrays advanced together by the
compiled kernel in plant.batch_kernel (with plant.batch_arena for rangers, guard and wall contacts), chunk
by chunk; the sensor noise each run draws comes from that run's own World (same seeded generator, same
draws in the same order). run_single(cfg, params) is one run with its time series recorded by the kernel: the
SimResult of plant.sim.run_closed_loop, bit for bit; closed_loop picks it when the kernel models the run
(`hil sim` does).
"""
from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .params import ControllerParams
from .reference import estimator
from .sim import SimResult, controller_params_for, estimate_metrics, run_closed_loop
from .world import CHASSIS_HALF
from .world import World, WorldConfig
from .dynamics import plant_coeffs
from .batch_scope import MODELLED_AT, outside_scope
from . import batch_arena as A
from . import batch_kernel as K

CHUNK_STEPS = 1024          # control steps per kernel call: bounds the per-run noise buffer (CHUNK x 5 floats)


@dataclass
class BatchResult:
    """Per run (input order): the metrics dict; and the whole batch's wall time."""

    metrics: list
    wall_s: float


def run_batch(jobs: Sequence[tuple[WorldConfig, ControllerParams]], chunk_steps: int = CHUNK_STEPS) -> BatchResult:
    """Run every (WorldConfig, ControllerParams) job; runs sharing a trajectory and timing are batched."""
    wall0 = time.perf_counter()
    metrics: list = [None] * len(jobs)
    groups: dict = {}
    for idx, (cfg, cparams) in enumerate(jobs):
        params = controller_params_for(cfg, cparams)
        why = outside_scope(cfg.profile, {n: params.as_dict()[n] for n in MODELLED_AT})
        if why is not None:      # fail closed: a result the kernel does not model would be silently wrong
            raise ValueError(f"plant.batch cannot run job {idx}: {why}; use plant.sim.run_closed_loop")
        world = World(cfg, params.constants)
        key = (cfg.scenario, repr(sorted(cfg.scenario_overrides.items())), cfg.control_rate_hz, cfg.physics_rate_hz,
               world.n_steps, world.sensor_config.ping_rate_hz, params.CTRL_RATE, params.LINK_LOSS_N)
        groups.setdefault(key, []).append((idx, world, params))
    for members in groups.values():
        for idx, m in zip((m[0] for m in members), _run_group(members, chunk_steps)):
            metrics[idx] = m
    wall = time.perf_counter() - wall0
    for m in metrics:
        m["wall_s"] = wall / max(len(jobs), 1)
    return BatchResult(metrics, wall)


def closed_loop(cfg: WorldConfig, controller_params: ControllerParams) -> SimResult:
    """One closed-loop run: through the compiled kernel (run_single) when it models the configuration, else
    plant.sim.run_closed_loop; the same SimResult either way (tests/plant/test_paper_dynamics_source.py)."""
    params = controller_params_for(cfg, controller_params)
    if outside_scope(cfg.profile, {n: params.as_dict()[n] for n in MODELLED_AT}) is None:
        return run_single(cfg, controller_params)
    return run_closed_loop(cfg, controller_params)


def run_single(cfg: WorldConfig, controller_params: ControllerParams) -> SimResult:
    """plant.sim.run_closed_loop through the compiled kernel: the same SimResult, bit for bit (its time series
    recorded by the kernel step by step), for a configuration the kernel models (ValueError otherwise)."""
    wall0 = time.perf_counter()
    params = controller_params_for(cfg, controller_params)
    why = outside_scope(cfg.profile, {n: params.as_dict()[n] for n in MODELLED_AT})
    if why is not None:
        raise ValueError(f"plant.batch cannot run this configuration: {why}; use plant.sim.run_closed_loop")
    world = World(cfg, params.constants)
    n, dt = world.n_steps, world.dt
    R = np.zeros((1, n, K.N_R))
    metrics = _run_group([(0, world, params)], CHUNK_STEPS, R)[0]
    rec = R[0]
    ref = _shared_arrays(world, params)[0][:n, 0:3]
    pose, est = rec[:, K.R_POSE:K.R_POSE + 3], rec[:, K.R_EST:K.R_EST + 3]
    lam = rec[:, K.R_LAM:K.R_LAM + 3]
    unc = world.uncertainty             # the true parameters in force at step k: those World.advance set at k - 1
    if unc.time_varying:
        true_lams = [unc.true_params(max(k - 1, 0) * dt).lam for k in range(n)]
    else:
        true_lams = [unc.true_params(0.0).lam] * n
    err = pose - ref
    err[:, 2] = np.remainder(err[:, 2] + math.pi, 2 * math.pi) - math.pi
    metrics.update(estimate_metrics(pose, ref, est))
    true_lam = np.array(true_lams, dtype=float).reshape(n, 3)
    if n:
        metrics["lambda_hat_final"] = [float(v) for v in lam[-1]]
        metrics["lambda_hat_peak"] = [float(v) for v in np.max(np.abs(lam), axis=0)]
        metrics["lambda_true_final"] = [float(v) for v in true_lams[-1]]
    metrics["wall_s"] = time.perf_counter() - wall0
    return SimResult(cfg, metrics, np.array([k * dt for k in range(n)], dtype=float), pose.copy(), ref.copy(),
                     est.copy(), rec[:, K.R_TORQUE:K.R_TORQUE + 4].copy(), lam.copy(), true_lam, err,
                     rec[:, K.R_BITS].astype(np.uint8))


def warm_kernel() -> float:
    """Load the compiled kernel (numba's on-disk cache; a compile on a fresh checkout) with a one-step run, so a
    worker pays for it once, before its first task; the seconds it took."""
    t0 = time.perf_counter()
    job = (WorldConfig(duration_s=0.01, sensor_noise=False), ControllerParams.from_toml())
    run_batch([job, job])            # the parallel kernel of many runs (advance_chunk)
    run_single(*job)                 # the kernel of one run (advance_one), with its record
    return time.perf_counter() - t0


class _SharedKey:
    """What the shared arrays depend on (hash and equality), carrying a world and params that compute them."""

    def __init__(self, world: World, params: ControllerParams):
        self.world, self.params = world, params
        c = world.config
        self.key = (c.scenario, repr(sorted(c.scenario_overrides.items())), world.dt, world.n_steps,
                    params.CTRL_RATE, params.LINK_LOSS_N)

    def __hash__(self) -> int:
        return hash(self.key)

    def __eq__(self, other) -> bool:
        return isinstance(other, _SharedKey) and self.key == other.key


def _shared_arrays(world: World, params: ControllerParams):
    """The per-step arrays of a group, memoised (they are pure functions of the key; the kernel only reads
    them): a worker running many tasks of one scenario computes them once."""
    return _shared_memo(_SharedKey(world, params))


@functools.lru_cache(maxsize=4)
def _shared_memo(skey: _SharedKey):
    """Per step, the same for every run of a group: reference (p, v, a), frame interval and no-adaptation flag."""
    world, params = skey.world, skey.params
    n, dt = world.n_steps, world.dt
    traj = world.trajectory
    ref = np.empty((n + 1, 9))
    for k in range(n + 1):
        p, v, a = traj.sample(k * dt)
        ref[k] = (*p, *v, *a)
    time_us = np.array([int(round(k * dt * 1e6)) & 0xFFFFFFFF for k in range(n)], dtype=np.int64)
    dtk = np.empty(n)
    noadapt = np.zeros(n, dtype=np.bool_)
    if n:
        # frame_interval depends on the frame only through the uint32 difference to the previous one:
        # ask it once per distinct difference (the first frame has its own answer)
        dtk[0], noadapt[0] = estimator.frame_interval(estimator.EstimatorState(), int(time_us[0]), params)
        diffs = (time_us[1:] - time_us[:-1]) & 0xFFFFFFFF
        later = estimator.EstimatorState(first=False, prev_time_us=0)
        for d in np.unique(diffs):
            sel = np.flatnonzero(diffs == d) + 1
            dtk[sel], noadapt[sel] = estimator.frame_interval(later, int(d), params)
    return ref, time_us, dtk, noadapt


def _ping_steps(world: World) -> np.ndarray:
    """The control steps at which World.ranges_due() fires (its own schedule, replayed)."""
    every = world._ping_every
    out, nxt = [], 0
    for k in range(world.n_steps):
        if k >= nxt:
            out.append(k)
            nxt = int(math.ceil((math.floor(k / every) + 1) * every - 1e-9))
    return np.array(out, dtype=np.int64)


class _Noise:
    """One run's sensor draws, replayed in World's order: six range normals per ping, IMU blocks of 1024x5."""

    def __init__(self, world: World, pings: np.ndarray):
        s = world._sensors
        self.rng, self.on = s.rng, bool(s.config.noise)
        self.n_rangers = len(world.constants.RANGER_X)
        self.pings, self.ptr = pings, 0
        self.buf, self.pos = np.empty((0, 5)), 0

    def fill(self, k0: int, k1: int, out: np.ndarray, rout: np.ndarray) -> None:
        """IMU normals of steps k0..k1-1 into out[:k1 - k0], the pings' ranger normals of those steps into
        rout (at the ping's row), drawn in World's order."""
        if not self.on:
            return
        k, pings = k0, self.pings
        while k < k1:
            if self.pos == len(self.buf):             # a refill at step k, after that step's ping
                if self.ptr < len(pings) and pings[self.ptr] == k:
                    rout[k - k0, :self.n_rangers] = self.rng.standard_normal(self.n_rangers)
                    self.ptr += 1
                self.buf, self.pos = self.rng.standard_normal((1024, 5)), 0
            take = min(len(self.buf) - self.pos, k1 - k)
            out[k - k0:k - k0 + take] = self.buf[self.pos:self.pos + take]
            self.pos += take
            end = np.searchsorted(pings, k + take, side="left")   # pings before the next refill
            if end > self.ptr:
                draws = self.rng.standard_normal((end - self.ptr) * self.n_rangers).reshape(-1, self.n_rangers)
                rout[pings[self.ptr:end] - k0, :self.n_rangers] = draws
                self.ptr = end
            k += take


def _pack(world: World, params: ControllerParams) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's per-run parameter row P and initial state row S."""
    P = np.zeros(K.N_P)
    S = np.zeros(K.N_S)
    unc = world.uncertainty
    ucfg, nom = unc.config, unc.nominal
    P[K.P_VAR] = {"sin": K.VAR_SIN, "step": K.VAR_STEP}.get(ucfg.variation, K.VAR_FIXED)
    P[K.P_TLIM] = world._params.tau_max
    P[K.P_STEP_T] = ucfg.step_time_s
    P[K.P_NM], P[K.P_NL], P[K.P_NI], P[K.P_U] = nom.m_p, nom.l, nom.I_p, ucfg.fraction
    P[K.P_PER0:K.P_PER0 + 3] = unc.periods
    P[K.P_PH0:K.P_PH0 + 3] = unc.phases
    P[K.P_M0], P[K.P_J0], P[K.P_TWO] = nom.M0, nom.J0, 2.0
    P[K.P_CB:K.P_CB + 8] = plant_coeffs(unc.true_params(ucfg.step_time_s - 1.0))
    P[K.P_CA:K.P_CA + 8] = plant_coeffs(unc.true_params(ucfg.step_time_s))
    s = world._sensors
    cfg = s.config
    P[K.P_NOISE], P[K.P_ALPHA] = float(cfg.noise), s.alpha
    P[K.P_AB0:K.P_AB0 + 3] = s.acc_bias
    P[K.P_GB], P[K.P_SA], P[K.P_GSIG], P[K.P_HN] = s.gyro_bias, cfg.acc_noise_mps2, s._gyro_sigma, cfg.heading_noise_rad
    c = world.constants
    P[K.P_KACC], P[K.P_GLSB], P[K.P_RADLSB], P[K.P_KENC] = s._k_acc, c.GYRO_LSB_PER_DPS, s._rad_per_lsb, s._k_enc
    P[K.P_GRAV] = c.GRAVITY
    P[K.P_MODE], P[K.P_K], P[K.P_CM0], P[K.P_CJ0] = params.CTRL_MODE, params.PD_RATIO, params.M0, params.J0
    P[K.P_KB] = 1.0 / params.BETA ** 2
    P[K.P_G1], P[K.P_G2], P[K.P_G3] = params.GAMMA_1, params.GAMMA_2, params.GAMMA_3
    P[K.P_L00:K.P_L00 + 3] = params.lam0
    P[K.P_LEV], P[K.P_RW] = params.lever, params.R_WHEEL
    P[K.P_R32] = estimator.as_float32(params.R_WHEEL)
    P[K.P_KE] = 2.0 * math.pi / estimator.as_float32(params.ENC_CPR)
    P[K.P_FRIC], P[K.P_DB], P[K.P_TMAX] = params.FRIC, params.FRIC_DEADBAND * params.R_WHEEL, params.TAU_MAX
    pc = params.constants
    P[K.P_HRAD], P[K.P_GLSBC] = pc.HEADING_RAD_PER_LSB, pc.GYRO_LSB_PER_DPS
    arena = world.scenario.arena
    P[A.P_ARENA] = 0.0 if arena is None else 1.0
    if arena is not None:
        P[A.P_AX:A.P_AX + 4] = arena
    P[A.P_HALF] = math.radians(c.RANGER_CONE_DEG) / 2.0
    P[A.P_RSIG], P[A.P_NOECHO], P[A.P_RMIN], P[A.P_RMAX] = cfg.range_noise_m, c.RANGE_NO_ECHO, c.RANGE_MIN_MM, c.RANGE_MAX_MM
    P[A.P_GDIST], P[A.P_GGAIN], P[A.P_RTO] = params.GUARD_DIST, params.GUARD_GAIN, params.RANGE_TIMEOUT
    if len(c.RANGER_X) != A.N_RANGERS:
        raise ValueError(f"plant.batch models {A.N_RANGERS} rangers; the constants list {len(c.RANGER_X)}")
    P[A.P_RX:A.P_RX + 6], P[A.P_RY:A.P_RY + 6], P[A.P_RB:A.P_RB + 6] = c.RANGER_X, c.RANGER_Y, c.RANGER_BEARING
    P[A.P_RCB:A.P_RCB + 6] = [math.cos(b) for b in pc.RANGER_BEARING]
    P[A.P_RSB:A.P_RSB + 6] = [math.sin(b) for b in pc.RANGER_BEARING]
    P[A.P_CHX], P[A.P_CHY] = CHASSIS_HALF
    S[A.S_INC] = 1.0 if world._in_contact else 0.0
    S[0:10] = world._s
    S[K.S_EP:K.S_EP + 3] = world.initial_pose()
    S[K.S_FIRST] = 1.0
    S[K.S_LAM:K.S_LAM + 3] = params.lam0
    S[K.S_C:K.S_C + 8] = world._coeffs
    return P, S


def _run_group(members: list, chunk_steps: int, R: np.ndarray | None = None) -> list:
    """Run one group (same trajectory and timing) through the kernel; the metrics of each member. R (members x
    steps x K.N_R), if given, gets every step's record."""
    _, world0, params0 = members[0]
    ref, time_us, dtk, noadapt = _shared_arrays(world0, params0)
    pings = _ping_steps(world0)
    rows = [_pack(w, p) for _, w, p in members]
    P = np.ascontiguousarray(np.stack([r[0] for r in rows]))
    S = np.ascontiguousarray(np.stack([r[1] for r in rows]))
    I = np.zeros((len(members), 4), dtype=np.int64)
    feeds = [_Noise(w, pings) for _, w, _ in members]
    n = world0.n_steps
    noise = np.zeros((len(members), min(chunk_steps, max(n, 1)), 5))
    rnoise = np.zeros((len(members), noise.shape[1], A.N_RANGERS))
    ping_flags = np.zeros(n, dtype=np.bool_)
    ping_flags[pings] = True
    if R is None:
        R = np.zeros((len(members), 0, K.N_R))
    for k0 in range(0, n, chunk_steps):
        k1 = min(n, k0 + chunk_steps)
        for i, feed in enumerate(feeds):
            feed.fill(k0, k1, noise[i], rnoise[i])
        step = K.advance_one if len(members) == 1 else K.advance_chunk
        step(P, S, I, noise, rnoise, k0, k1, ref, time_us, dtk, noadapt, ping_flags, world0.dt, world0.n_sub, R)
    out = []
    for i, (_, world, _) in enumerate(members):
        out.append(_metrics(world, S[i]))
    return out


def _metrics(world: World, s: np.ndarray) -> dict:
    """World.metrics() of a world holding the kernel's final state and accumulators (one set of formulas)."""
    world._s = tuple(float(v) for v in s[0:10])
    world._k = world.n_steps
    world._sum_e2, world._max_e = float(s[K.S_SE2]), float(s[K.S_MAXE])
    world._sum_th2, world._energy = float(s[K.S_STH2]), float(s[K.S_EN])
    world._n_err = int(s[K.S_NERR])
    world._contacts = int(s[A.S_CONT])
    return world.metrics()
