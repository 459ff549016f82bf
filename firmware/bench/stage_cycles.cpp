/* AVR benchmark: board cycles of each pipeline stage, for the paper and the robot profile, printed as
 * text on UART0 ("PROFILE.STAGE CYCLES" lines, then "done\n"), then the MCU halts. Built by
 * `make bench-avr`; read by hil.bench.stage_cycles (hil bench's stage_cycles_* keys).
 *
 * Each profile runs STEPS control steps on a slow curve (encoders, heading and the desired trajectory
 * moving). On every step the whole pipeline_step is timed, then the same step is run again from the same
 * state stage by stage (the sequence of pipeline.cpp), each stage timed on its own; a stage's figure is
 * its largest over the steps (the fold schedule of Lambda_hat and of the position repeats within them).
 * The staged run must give the same torques and duties as pipeline_step ("mismatch" otherwise).
 *   paper: the defaults, no battery reading (no duties: stage 6 returns at once), no ranges
 *   robot: the robot profile's board parameters (plant/world.py profile_params: ENC_CPR 3960 of
 *          plant/robot.toml, LAM_PROJECT 1, the fusion gains of params.toml [profiles.robot]), a battery reading (stage 6 computes the four duties) and
 *          HIL_RANGES with two rangers inside GUARD_DIST (the guard acts, as near the field's walls) */
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include <stdio.h>
#include <string.h>
#include "board.h"
#include "fault_inject.h"
#include "motor.h"
#include "pipeline.h"

static const uint8_t STEPS = 48;

static void put_line(const char *profile, const char *name, uint32_t cycles)
{
    char buf[64];
    const int n = snprintf(buf, sizeof buf, "%s.%s %lu\n", profile, name, (unsigned long)cycles);
    board_uart_write((const uint8_t *)buf, (uint16_t)n);
}

static volatile float sink;

/* S_STEP and S_AFTER time pipeline_step and pipeline_after_reply whole; the others are their stages
 * (estimator_walls and controller_adapt are the after-reply part's) */
enum Stage { S_STEP, S_AFTER, S_EST, S_HEAD, S_TAU, S_GUARD, S_ALLOC, S_MOTOR, S_WALLS, S_ADAPT, S_COUNT };
static const char *const STAGE_NAMES[S_COUNT] = {"pipeline_step", "pipeline_after_reply", "estimator_update",
                                                 "control_heading", "controller_tau_bar", "guard_apply",
                                                 "allocation", "motor_duties", "estimator_walls", "controller_adapt"};

/** One frame of the slow curve at step k (10 ms apart). */
static void frame_at(uint8_t k, StepInput &in, const float pose[3])
{
    const float t = 0.01f * (float)k;
    in.time_us = 10000UL * k;
    in.desired_pos[0] = pose[0] + 0.1f + 0.2f * t;
    in.desired_pos[1] = pose[1] + 0.1f + 0.1f * t;
    in.desired_pos[2] = pose[2] + 0.1f;
    for (uint8_t i = 0; i < 3; ++i) {
        in.desired_vel[i] = 0.2f;
        in.desired_acc[i] = 0.05f;
    }
    for (uint8_t i = 0; i < 4; ++i) in.sensors.enc[i] = (int32_t)(3 * k + i) * (i & 1 ? -1 : 1);
    in.sensors.gyro_z = 300;
    in.sensors.heading = (int16_t)(2000 + 10 * k);
}

/** The stages of pipeline_step and pipeline_after_reply one by one (pipeline.cpp's sequence), each
 *  timed into worst[]. */
static uint8_t staged_step(Pipeline &pl, const Model &m, const StepInput &in, float torque[4], uint32_t worst[])
{
    uint32_t t0, c;
#define TIMED(stage, stmt)                              \
    t0 = board_cycles();                                \
    stmt;                                               \
    c = board_cycles() - t0;                            \
    if (c > worst[stage]) worst[stage] = c
    ControlInput ci;
    float sn, cs;
    TIMED(S_EST, estimator_update(pl.est, in.sensors, in.time_us, m, &sn, &cs));
    TIMED(S_HEAD, control_heading(ci, sn, cs));
    const float p[3] = {pl.est.x.hi, pl.est.y.hi, pl.est.theta};
    ci.p = p;
    ci.p_lo[0] = pl.est.x.lo;
    ci.p_lo[1] = pl.est.y.lo;
    ci.v = pl.est.vel;
    ci.pr = in.desired_pos;
    ci.vr = in.desired_vel;
    ci.ar = in.desired_acc;
    const float *lam = m.adaptive ? pl.adapt.value : m.lam0;
    ControlOutput &co = pl.co;
    TIMED(S_TAU, controller_tau_bar(ci, lam, m, co));
    uint8_t status;
    TIMED(S_GUARD, status = guard_apply(pl.ranges, in.time_us, m, co.tau_pq));
    TIMED(S_ALLOC, status |= allocation_wheel_torques(co.tau_pq, co.tau2, ci.vr, ci.cms, ci.spc, m, torque));
    uint8_t sat;
    TIMED(S_MOTOR, sat = motor_duties(torque, pl.est.enc_delta, pl.est.dt, pl.est.dt_nominal, in.battery_mv, m, pl.duty));
    if (sat) status |= HIL_STATUS_DUTY_SATURATED;
    /* pipeline_after_reply */
    TIMED(S_WALLS, estimator_walls(pl.est, pl.ranges, m, sn, cs));
    if (!sat && !pl.est.rebased) {
        TIMED(S_ADAPT, controller_adapt(pl.adapt, co.grad, m, pl.est.dt, pl.est.dt_nominal));
    }
    pl.adapt_due = 0;
#undef TIMED
    return (uint8_t)(status | HIL_STATUS_ACTIVE);
}

static void set_param(Params &params, const char *name, float v)
{
    const int16_t k = params_find(name);
    if (k < 0 || params_set(params, k, v) != PARAM_OK) board_uart_write((const uint8_t *)"bad param\n", 10);
}

static void run_profile(const char *profile, uint8_t robot)
{
    static Params params;
    static Model model;
    static Pipeline pl, staged;
    params_defaults(params);
    if (robot) {
        set_param(params, "ENC_CPR", 3960.0f);
        set_param(params, "LAM_PROJECT", 1.0f);
        /* the sensor fusion of params.toml [profiles.robot] (PIPELINE.md 1.7, 1.8) */
        set_param(params, "HEAD_TAU", 0.5f);
        set_param(params, "HEAD_LATENCY", 0.02f);
        set_param(params, "WALL_GAIN", 0.05f);
        set_param(params, "WALL_GATE", 0.2f);
        set_param(params, "WALL_INC", 0.1745f);
    }
    model_from_params(params, model);
    pipeline_init(pl, model);
    const float pose[3] = {1.0f, 5.0f, 0.2f};
    pipeline_reset(pl, model, pose);
    StepInput in;
    in.battery_mv = robot ? 16320 : 0; /* robot: a measured battery, so stage 6 computes duties */
    /* two rangers on the left (bearing +pi/2) inside GUARD_DIST, the others far */
    const uint16_t near_wall[MH_RANGER_COUNT] = {2000, 2500, 250, 300, 1800, 1900};
    uint32_t worst[S_COUNT], least = 0xFFFFFFFFUL;
    memset(worst, 0, sizeof worst);
    uint8_t mismatch = 0;
    float torque[4], torque2[4];
    for (uint8_t k = 0; k < STEPS; ++k) {
        frame_at(k, in, pose);
        if (robot) ranges_store(pl.ranges, in.time_us, near_wall, model);
        memcpy(&staged, &pl, sizeof pl);
        const uint32_t t0 = board_cycles();
        const uint8_t st = pipeline_step(pl, model, in, torque);
        const uint32_t c = board_cycles() - t0;
        const uint32_t t1 = board_cycles();
        pipeline_after_reply(pl, model);
        const uint32_t c_after = board_cycles() - t1;
        if (k == 0) continue; /* the first frame only takes the encoder baseline */
        if (c > worst[S_STEP]) worst[S_STEP] = c;
        if (c_after > worst[S_AFTER]) worst[S_AFTER] = c_after;
        if (c < least) least = c;
        const uint8_t st2 = staged_step(staged, model, in, torque2, worst);
        if (st != st2 || memcmp(torque, torque2, sizeof torque) != 0 || memcmp(pl.duty, staged.duty, sizeof pl.duty) != 0 ||
            memcmp(pl.adapt.value, staged.adapt.value, sizeof pl.adapt.value) != 0 ||
            memcmp(&pl.est, &staged.est, sizeof pl.est) != 0)
            mismatch = 1;
    }
    put_line(profile, "pipeline_step_min", least);
    for (uint8_t s = 0; s < S_COUNT; ++s) put_line(profile, STAGE_NAMES[s], worst[s]);
    if (mismatch) board_uart_write((const uint8_t *)"mismatch\n", 9);
    sink = torque[0];
}

int main(void)
{
    board_init();
    run_profile("paper", 0);
    run_profile("robot", 1);
    /* single operations on operands read from volatiles (minus "empty", the timer read) */
    uint32_t t0;
    float s, c;
    t0 = board_cycles();
    fault_sincos(0.7f, &s, &c);
    put_line("op", "sincos", board_cycles() - t0);
    volatile float a = 0.3f, b = 0.7f;
    t0 = board_cycles();
    sink = a * b;
    put_line("op", "fmul", board_cycles() - t0);
    t0 = board_cycles();
    sink = a + b;
    put_line("op", "fadd", board_cycles() - t0);
    volatile int32_t n = 12345;
    t0 = board_cycles();
    sink = (float)n;
    put_line("op", "i32_to_float", board_cycles() - t0);
    t0 = board_cycles();
    put_line("op", "empty", board_cycles() - t0);
    sink = s + c;
    board_uart_write((const uint8_t *)"done\n", 5);
    while (board_uart_tx_free() < 255) {
    }
    for (volatile uint16_t i = 0; i < 2000; ++i) {
    }
    cli();
    sleep_cpu();
    for (;;) {
    }
}
