/* C API of the portable core for host tests (libmecanum_core.so, loaded with ctypes):
 * the PIPELINE.md functions on one file-local pipeline instance. */
#include <stdint.h>
#include "params.h"
#include "motor.h"
#include "pipeline.h"

namespace {
struct Core {
    Params params;
    Model model;
    Pipeline pipeline;
    uint16_t battery_mv = 0; /* HIL_SENSOR_FRAME.battery_mv of the next mh_step (mh_set_battery) */
    bool ready = false;
};
Core g_core;

Core &core()
{
    if (!g_core.ready) {
        params_defaults(g_core.params);
        model_from_params(g_core.params, g_core.model);
        pipeline_init(g_core.pipeline, g_core.model);
        g_core.battery_mv = 0;
        g_core.ready = true;
    }
    return g_core;
}
} // namespace

extern "C" {

/** Restore every parameter to its default and the pipeline to boot state. */
void mh_init(void)
{
    g_core.ready = false;
    core();
}

void mh_reset(const float pose[3])
{
    Core &c = core();
    pipeline_reset(c.pipeline, c.model, pose);
}

/** 0 ok, 1 unknown name, 2 out of range, 3 not an integer (as on the wire). */
int mh_set_param(const char *name, float value)
{
    Core &c = core();
    char padded[MH_PARAM_NAME_LEN] = {0};
    for (int i = 0; i < MH_PARAM_NAME_LEN && name[i] != '\0'; ++i) padded[i] = name[i];
    const int16_t index = params_find(padded);
    if (index < 0) return PARAM_UNKNOWN;
    const ParamResult r = params_set(c.params, index, value);
    if (r != PARAM_OK) return r;
    const Model old = c.model;
    model_from_params(c.params, c.model);
    if (old.adaptive != c.model.adaptive || old.lam0[0] != c.model.lam0[0] ||
        old.lam0[1] != c.model.lam0[1] || old.lam0[2] != c.model.lam0[2])
        adapt_reset(c.pipeline.adapt, c.model);
    return 0;
}

void mh_set_ranges(uint32_t time_us, const uint16_t range_mm[6])
{
    ranges_store(core().pipeline.ranges, time_us, range_mm, core().model);
}

void mh_step(uint32_t time_us, const float desired_pos[3], const float desired_vel[3], const float desired_acc[3],
             const int32_t enc[4], const int16_t acc[3], int16_t gyro_z, int16_t heading,
             float torque_out[4], uint8_t *status_out)
{
    (void)acc; /* the accelerometer is recorded but not used by the pipeline */
    Core &c = core();
    StepInput in;
    in.time_us = time_us;
    for (int i = 0; i < 3; ++i) {
        in.desired_pos[i] = desired_pos[i];
        in.desired_vel[i] = desired_vel[i];
        in.desired_acc[i] = desired_acc[i];
    }
    for (int i = 0; i < 4; ++i) in.sensors.enc[i] = enc[i];
    in.sensors.gyro_z = gyro_z;
    in.sensors.heading = heading;
    in.battery_mv = c.battery_mv;
    *status_out = pipeline_step(c.pipeline, c.model, in, torque_out);
    pipeline_after_reply(c.pipeline, c.model); /* as the firmware does once the reply is out */
}

void mh_state(float est_pos[3], float est_vel[3], float lambda_hat[3], float tau_bar[3], float s[3])
{
    Core &c = core();
    const EstimatorState &e = c.pipeline.est;
    estimator_position(e, est_pos);
    est_pos[2] = e.theta;
    float lam[3];
    adapt_values(c.pipeline.adapt, lam);
    pipeline_tau_bar(c.pipeline, tau_bar);
    for (int i = 0; i < 3; ++i) {
        est_vel[i] = e.vel[i];
        lambda_hat[i] = c.model.adaptive ? lam[i] : c.model.lam0[i];
        s[i] = c.pipeline.co.s[i];
    }
}

void mh_control(const float p[3], const float v[3], const float pr[3], const float vr[3], const float ar[3],
                float torque_out[4], float tau_bar_out[3])
{
    Core &c = core();
    pipeline_control(c.pipeline, c.model, 0, p, v, pr, vr, ar, torque_out, tau_bar_out);
}

/** The battery voltage (mV) the following mh_step calls carry (0: not measured, no duties). */
void mh_set_battery(uint16_t battery_mv) { core().battery_mv = battery_mv; }

/** The last step's PWM duties (HIL_ACTUATOR.duty). */
void mh_duty(int16_t duty_out[4])
{
    for (int i = 0; i < 4; ++i) duty_out[i] = core().pipeline.duty[i];
}

/** The inverse motor model alone (motor.h) for one wheel at the nominal interval, with the parameters in force. */
int16_t mh_motor_duty(float torque, int32_t ticks, uint16_t battery_mv)
{
    const Model &m = core().model;
    return motor_duty(torque, ticks, motor_ke_q4(m.dt, 1, m), (int32_t)battery_mv * MOTOR_U_PER_MV, m);
}

} // extern "C"
