/* Orchestration of the four stages for one control step. */
#include "pipeline.h"
#include "fault_inject.h"

static const uint8_t STATUS_ACTIVE = 1;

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
    for (uint8_t i = 0; i < 3; ++i) pl.tau_ctrl[i] = pl.s[i] = 0.0f;
    pl.tau_body[0] = pl.tau_body[1] = 0.0f;
    pl.guarded = 0;
    pl.sin_theta = 0.0f;
    pl.cos_theta = 1.0f;
}

/** Controller, guard and allocation; tau_body gets the guarded tau_bar[0:2] in the body frame
 *  (co.tau_bar stays the controller's world-frame value). */
static uint8_t control_stages(const RangesState &ranges, const Model &m, uint32_t time_us,
                              const ControlInput &ci, const float lam[3], ControlOutput &co,
                              float tau_body[2], float torque[4])
{
    controller_tau_bar(ci, lam, m, co);
    to_body(ci.sin_theta, ci.cos_theta, co.tau_bar, tau_body);
    uint8_t status = guard_apply(ranges, time_us, m, tau_body);
    status |= allocation_wheel_torques(tau_body, co.tau_bar[2], ci.vr, ci.sin_theta, ci.cos_theta, m, torque);
    return status;
}

/** The guarded tau_bar in the world frame: the controller's when the guard did not act, else the
 *  guard's body-frame result rotated back (only when someone reads it, not in the step). */
static void world_tau_bar(const float tau_ctrl[3], const float tau_body[2], uint8_t guarded,
                          float sin_theta, float cos_theta, float out[3])
{
    if (guarded) {
        out[0] = cos_theta * tau_body[0] - sin_theta * tau_body[1];
        out[1] = sin_theta * tau_body[0] + cos_theta * tau_body[1];
    } else {
        out[0] = tau_ctrl[0];
        out[1] = tau_ctrl[1];
    }
    out[2] = tau_ctrl[2];
}

void pipeline_tau_bar(const Pipeline &pl, float out[3])
{
    world_tau_bar(pl.tau_ctrl, pl.tau_body, pl.guarded, pl.sin_theta, pl.cos_theta, out);
}

uint8_t pipeline_step(Pipeline &pl, const Model &m, const StepInput &in, float torque[4])
{
    fault_slow_step();
    ControlInput ci;
    estimator_update(pl.est, in.sensors, in.time_us, m, &ci.sin_theta, &ci.cos_theta);
    const float p[3] = {pl.est.x.hi, pl.est.y.hi, pl.est.theta};
    ci.p = p;
    ci.p_lo[0] = pl.est.x.lo;
    ci.p_lo[1] = pl.est.y.lo;
    ci.v = pl.est.vel;
    ci.pr = in.ref_pos;
    ci.vr = in.ref_vel;
    ci.ar = in.ref_acc;
    float lam[3];
    if (m.adaptive) adapt_values(pl.adapt, lam);
    else for (uint8_t i = 0; i < 3; ++i) lam[i] = m.lam0[i];
    ControlOutput co;
    const uint8_t status = control_stages(pl.ranges, m, in.time_us, ci, lam, co, pl.tau_body, torque);
    if (!pl.est.rebased) controller_adapt(pl.adapt, co, m, pl.est.dt, pl.est.dt_nominal);
    for (uint8_t i = 0; i < 3; ++i) {
        pl.tau_ctrl[i] = co.tau_bar[i];
        pl.s[i] = co.s[i];
    }
    pl.guarded = (status & GUARD_BOUNDARY) ? 1 : 0;
    pl.sin_theta = ci.sin_theta;
    pl.cos_theta = ci.cos_theta;
    return (uint8_t)(status | STATUS_ACTIVE);
}

uint8_t pipeline_control(const Pipeline &pl, const Model &m, uint32_t time_us, const float p[3],
                         const float v[3], const float pr[3], const float vr[3], const float ar[3],
                         float torque[4], float tau_bar[3])
{
    ControlInput ci;
    fault_sincos(p[2], &ci.sin_theta, &ci.cos_theta);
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
    float tau_body[2];
    const uint8_t status = control_stages(pl.ranges, m, time_us, ci, lam, co, tau_body, torque);
    world_tau_bar(co.tau_bar, tau_body, (status & GUARD_BOUNDARY) ? 1 : 0, ci.sin_theta, ci.cos_theta, tau_bar);
    return (uint8_t)(status | STATUS_ACTIVE);
}
