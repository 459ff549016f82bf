/* Orchestration of the four stages for one control step. */
#include "pipeline.h"
#include "fault_inject.h"
#include "motor.h"

void pipeline_init(Pipeline &pl, const Model &m)
{
    const float zero[3] = {0.0f, 0.0f, 0.0f};
    pipeline_reset(pl, m, zero);
    ranges_clear(pl.ranges);
}

void pipeline_reset(Pipeline &pl, const Model &m, const float pose[3])
{
    estimator_reset(pl.est, pose);
    adapt_reset(pl.adapt, m);
    for (uint8_t i = 0; i < 3; ++i) pl.co.s[i] = pl.co.grad[i] = 0.0f;
    pl.co.tau_pq[0] = pl.co.tau_pq[1] = pl.co.tau2 = 0.0f;
    for (uint8_t i = 0; i < 4; ++i) pl.duty[i] = 0;
    pl.adapt_due = 0;
}

/** Controller, guard and allocation; co.tau_pq ends as the guarded tau_bar[0:2]. */
static uint8_t control_stages(const RangesState &ranges, const Model &m, uint32_t time_us,
                              const ControlInput &ci, const float lam[3], ControlOutput &co, float torque[4])
{
    controller_tau_bar(ci, lam, m, co);
    uint8_t status = guard_apply(ranges, time_us, m, co.tau_pq);
    status |= allocation_wheel_torques(co.tau_pq, co.tau2, ci.vr, ci.cms, ci.spc, m, torque);
    return status;
}

void pipeline_tau_bar(const Pipeline &pl, float out[3])
{
    /* the estimator keeps sin and cos of the last step's heading (the next interval's start) */
    tau_world(pl.co.tau_pq, pl.co.tau2, pl.est.sin_prev, pl.est.cos_prev, out);
}

uint8_t pipeline_step(Pipeline &pl, const Model &m, const StepInput &in, float torque[4])
{
    fault_slow_step();
    fault_stack_probe();
    ControlInput ci;
    float sn, cs;
    estimator_update(pl.est, in.sensors, in.time_us, m, &sn, &cs);
    control_heading(ci, sn, cs);
    const float p[3] = {pl.est.x.hi, pl.est.y.hi, pl.est.theta};
    ci.p = p;
    ci.p_lo[0] = pl.est.x.lo;
    ci.p_lo[1] = pl.est.y.lo;
    ci.v = pl.est.vel;
    ci.pr = in.desired_pos;
    ci.vr = in.desired_vel;
    ci.ar = in.desired_acc;
    /* Lambda_hat as the last adaptation step left it (AdaptState.value), no copy */
    const float *lam = m.adaptive ? pl.adapt.value : m.lam0;
    ControlOutput &co = pl.co;
    uint8_t status = control_stages(pl.ranges, m, in.time_us, ci, lam, co, torque);
    /* anti-windup: no adaptation while a wheel's duty is saturated (the torque asked was not given) */
    pl.adapt_due = 0;
    if (motor_duties(torque, pl.est.enc_delta, pl.est.dt, pl.est.dt_nominal, in.battery_mv, m, pl.duty))
        status |= HIL_STATUS_DUTY_SATURATED;
    else if (!pl.est.rebased) pl.adapt_due = 1;
    return (uint8_t)(status | HIL_STATUS_ACTIVE);
}

void pipeline_after_reply(Pipeline &pl, const Model &m)
{
    /* the wall correction of this step's pose (PIPELINE.md 1.8), with the heading's sin/cos the
     * estimator kept: the controller sees it from the next step on */
    estimator_walls(pl.est, pl.ranges, m, pl.est.sin_prev, pl.est.cos_prev);
    if (!pl.adapt_due) return;
    pl.adapt_due = 0;
    controller_adapt(pl.adapt, pl.co.grad, m, pl.est.dt, pl.est.dt_nominal);
}

uint8_t pipeline_control(const Pipeline &pl, const Model &m, uint32_t time_us, const float p[3],
                         const float v[3], const float pr[3], const float vr[3], const float ar[3],
                         float torque[4], float tau_bar[3])
{
    ControlInput ci;
    float sn, cs;
    fault_sincos(p[2], &sn, &cs);
    control_heading(ci, sn, cs);
    ci.p = p;
    ci.p_lo[0] = ci.p_lo[1] = 0.0f;
    ci.v = v;
    ci.pr = pr;
    ci.vr = vr;
    ci.ar = ar;
    float lam[3];
    if (m.adaptive) adapt_values(pl.adapt, lam);
    else for (uint8_t i = 0; i < 3; ++i) lam[i] = m.lam0[i];
    ControlOutput co;
    const uint8_t status = control_stages(pl.ranges, m, time_us, ci, lam, co, torque);
    tau_world(co.tau_pq, co.tau2, sn, cs, tau_bar);
    return (uint8_t)(status | HIL_STATUS_ACTIVE);
}
