/* AVR benchmark: board cycles of each pipeline stage on fixed inputs, printed as text on
 * UART0 ("stage cycles\n" lines, then "done\n"), then the MCU halts. Built by `make bench-avr`. */
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include <stdio.h>
#include "board.h"
#include "fault_inject.h"
#include "motor.h"
#include "pipeline.h"

static void put_line(const char *name, uint32_t cycles)
{
    char buf[48];
    const int n = snprintf(buf, sizeof buf, "%s %lu\n", name, (unsigned long)cycles);
    board_uart_write((const uint8_t *)buf, (uint16_t)n);
}

static volatile float sink;

int main(void)
{
    board_init();
    static Params params;
    static Model model;
    static Pipeline pl;
    params_defaults(params);
    model_from_params(params, model);
    pipeline_init(pl, model);
    const float pose[3] = {1.0f, 5.0f, 0.2f};
    pipeline_reset(pl, model, pose);
    StepInput in;
    in.time_us = 0;
    for (uint8_t i = 0; i < 3; ++i) {
        in.desired_pos[i] = pose[i] + 0.1f;
        in.desired_vel[i] = 0.2f;
        in.desired_acc[i] = 0.05f;
    }
    for (uint8_t i = 0; i < 4; ++i) in.sensors.enc[i] = 0;
    in.sensors.gyro_z = 300;
    in.sensors.heading = 2000;
    in.battery_mv = 16320; /* a measured battery: the step includes the motor stage (stage 6) */
    float torque[4];
    pipeline_step(pl, model, in, torque); /* first frame: baseline */

    uint32_t t0, worst = 0;
    for (uint8_t k = 1; k <= 8; ++k) {
        for (uint8_t i = 0; i < 4; ++i) in.sensors.enc[i] = 3 * k + i;
        in.sensors.heading = (int16_t)(2000 + 10 * k);
        in.time_us += 10000UL; /* one nominal period */
        t0 = board_cycles();
        pipeline_step(pl, model, in, torque);
        const uint32_t c = board_cycles() - t0;
        if (c > worst) worst = c;
    }
    put_line("pipeline_step", worst);

    float s, c;
    t0 = board_cycles();
    in.time_us += 10000UL;
    estimator_update(pl.est, in.sensors, in.time_us, model, &s, &c);
    put_line("estimator_update", board_cycles() - t0);

    const float p[3] = {pl.est.x.hi, pl.est.y.hi, pl.est.theta};
    ControlInput ci = {p, pl.est.vel, in.desired_pos, in.desired_vel, in.desired_acc, {pl.est.x.lo, pl.est.y.lo}, s, c, 0.0f, 0.0f};
    t0 = board_cycles();
    control_heading(ci, s, c);
    put_line("control_heading", board_cycles() - t0);
    ControlOutput co;
    float lam[3];
    adapt_values(pl.adapt, lam);
    t0 = board_cycles();
    controller_tau_bar(ci, lam, model, co);
    put_line("controller_tau_bar", board_cycles() - t0);
    t0 = board_cycles();
    controller_adapt(pl.adapt, co.grad, model, pl.est.dt, pl.est.dt_nominal);
    put_line("controller_adapt", board_cycles() - t0);
    t0 = board_cycles();
    const uint8_t gs = guard_apply(pl.ranges, 0, model, co.tau_pq);
    put_line("guard_apply_off", board_cycles() - t0);
    t0 = board_cycles();
    allocation_wheel_torques(co.tau_pq, co.tau2, in.desired_vel, ci.cms, ci.spc, model, torque);
    put_line("allocation", board_cycles() - t0);
    int16_t duty[4];
    t0 = board_cycles();
    motor_duties(torque, pl.est.enc_delta, pl.est.dt, pl.est.dt_nominal, in.battery_mv, model, duty);
    put_line("motor_duties", board_cycles() - t0);
    t0 = board_cycles();
    fault_sincos(p[2], &s, &c);
    put_line("sincos", board_cycles() - t0);
    t0 = board_cycles();
    mh_sincos_heading((int16_t)(in.sensors.heading + 20000), &s, &c);
    put_line("sincos_heading", board_cycles() - t0);
    /* sensor fusion as the robot profile sets it (params.toml [profiles.robot]): the heading filter in
     * estimator_update, and estimator_walls taking one ranger reading against a wall (PIPELINE.md 1.7, 1.8) */
    params_set(params, P_HEAD_TAU, 0.5f);
    params_set(params, P_HEAD_LATENCY, 0.02f);
    params_set(params, P_WALL_GAIN, 0.05f);
    params_set(params, P_WALL_INC, 0.3f); /* the heading here is 11 deg: a beam within 0.3 rad of a wall */
    model_from_params(params, model);
    in.time_us += 10000UL;
    in.sensors.heading += 3;
    estimator_update(pl.est, in.sensors, in.time_us, model, &s, &c);
    in.time_us += 10000UL;
    in.sensors.heading += 3;
    t0 = board_cycles();
    estimator_update(pl.est, in.sensors, in.time_us, model, &s, &c);
    put_line("estimator_update_fused", board_cycles() - t0);
    params_set(params, P_HEAD_TAU, 0.0f); /* the same step with the filter off, side by side */
    params_set(params, P_HEAD_LATENCY, 0.0f);
    model_from_params(params, model);
    EstimatorState again = pl.est;
    in.sensors.heading += 3;
    in.time_us += 10000UL;
    t0 = board_cycles();
    estimator_update(again, in.sensors, in.time_us, model, &s, &c);
    put_line("estimator_update_unfused", board_cycles() - t0);
    const uint16_t mm[MH_RANGER_COUNT] = {3600, 1000, 3810, 3790, 1190, 1210};
    ranges_store(pl.ranges, in.time_us, mm);
    t0 = board_cycles();
    estimator_walls(pl.est, pl.ranges, model, s, c);
    put_line("estimator_walls", board_cycles() - t0);
    const uint16_t none[MH_RANGER_COUNT] = {65535, 65535, 65535, 65535, 65535, 65535};
    ranges_store(pl.ranges, in.time_us + 1, none);
    t0 = board_cycles();
    estimator_walls(pl.est, pl.ranges, model, s, c);
    put_line("estimator_walls_no_echo", board_cycles() - t0);
    /* single float operations on operands read from volatiles (minus "empty", the timer read) */
    volatile float a = 0.3f, b = 0.7f, big = 3.1f, tiny = 1.3e-6f, near = 0.29999f;
    t0 = board_cycles();
    sink = a * b;
    put_line("fmul", board_cycles() - t0);
    t0 = board_cycles();
    sink = a + b;
    put_line("fadd", board_cycles() - t0);
    t0 = board_cycles();
    sink = big + tiny;
    put_line("fadd_big_tiny", board_cycles() - t0);
    t0 = board_cycles();
    sink = a - near;
    put_line("fsub_cancel", board_cycles() - t0);
    t0 = board_cycles();
    sink = big * tiny;
    put_line("fmul_big_tiny", board_cycles() - t0);
    volatile int32_t n = 12345;
    t0 = board_cycles();
    sink = (float)n;
    put_line("i32_to_float", board_cycles() - t0);
    t0 = board_cycles();
    put_line("empty", board_cycles() - t0);
    sink = torque[0] + (float)gs;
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
