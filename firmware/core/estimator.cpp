/* Stage 1: dead reckoning from wheel encoders with IMU heading and yaw rate. */
#include "estimator.h"
#include "fault_inject.h"

static const float HEADING_SCALE = MH_HEADING_RAD_PER_LSB;
static const float GYRO_SCALE = (3.14159265358979f / 180.0f) / MH_GYRO_LSB_PER_DPS;
static_assert(MH_HEADING_RAD_PER_LSB == 1.0e-4f, "mh_sincos_heading's quadrant limits assume 1e-4 rad per LSB");

/** sin and cos of the heading sample (= of theta modulo 2 pi); crude under MH_FAULT_CHEAP_TRIG. */
static inline void heading_sincos(int16_t lsb, float hf, float *s, float *c)
{
#ifdef MH_FAULT_CHEAP_TRIG
    (void)lsb;
    fault_sincos(hf, s, c);
#else
    (void)hf;
    mh_sincos_heading(lsb, s, c);
#endif
}

/** d (a difference of two headings, in (-2 pi, 2 pi)) wrapped to (-pi, pi]; a wrap counts one
 *  turn up (the heading crossed pi upwards) or down. */
static inline float wrap_turn(float d, int16_t *turns)
{
    const uint32_t u = f_bits(d);
    if ((u & F_ABS) < MH_PI_BITS || u == MH_PI_BITS) return d;
    if (u & F_SIGN) {
        ++*turns;
        return (d + MH_TWO_PI) + MH_TWO_PI_LO;
    }
    --*turns;
    return (d - MH_TWO_PI) - MH_TWO_PI_LO;
}

/** theta - turns 2 pi (2 pi in two parts, as wrap_pi); nothing to subtract at turns 0. */
static inline float minus_turns(float theta, int16_t turns)
{
    if (turns == 0) return theta;
    const float t = (float)turns;
    return (theta - t * MH_TWO_PI) - t * MH_TWO_PI_LO;
}

void estimator_reset(EstimatorState &st, const float pose[3])
{
    comp_set(st.x, pose[0]);
    comp_set(st.y, pose[1]);
    st.theta = pose[2];
    st.turns = 0;
    st.vel[0] = st.vel[1] = st.vel[2] = 0.0f;
    for (uint8_t i = 0; i < 4; ++i) st.enc_prev[i] = 0;
    st.prev_time_us = 0;
    st.first = 1;
    st.resync = 0;
    st.rebased = 0;
}

void estimator_rebaseline(EstimatorState &st) { st.resync = 1; }

/** The frame interval (PIPELINE.md stage 1.3): sets st.dt / st.dt_nominal, and st.rebased when a
 *  link loss just ended or the gap is longer than LINK_LOSS_N periods. The displacement over any
 *  gap is integrated in full: the encoders kept counting. */
static inline void frame_interval(EstimatorState &st, uint32_t time_us, const Model &m)
{
    const uint32_t diff = time_us - st.prev_time_us; /* wrap-safe */
    st.prev_time_us = time_us;
    st.dt = m.dt;
    st.dt_nominal = 1;
    st.rebased = st.resync;
    st.resync = 0;
    if (st.first || diff == 0) return;
    if (diff != m.period_us || !m.period_exact) {
        st.dt = (float)diff * 1.0e-6f;
        st.dt_nominal = 0;
    }
    if (diff > m.loss_span_us) st.rebased = 1;
}

void estimator_update(EstimatorState &st, const SensorSample &in, uint32_t time_us, const Model &m,
                      float *sin_theta, float *cos_theta)
{
    frame_interval(st, time_us, m);
    /* theta += wrap_pi(heading - wrap_pi(theta)) (PIPELINE.md 1.1): re-anchored on the heading
     * every step (theta's own float32 roundings never accumulate). wrap_pi(theta) is theta -
     * turns 2 pi with the whole turns counted as the heading wraps, so a many-turn theta needs
     * no general wrap (ceilf and a division) in the step */
    const float heading = (float)in.heading * HEADING_SCALE;
    float increment;
    if (st.first) { /* from the reset pose, or the kept theta on a re-baseline */
        increment = wrap_pi(heading - wrap_pi(st.theta));
        st.theta += increment;
        st.turns = (int16_t)lrintf((st.theta - heading) * MH_INV_TWO_PI);
    } else {
        increment = wrap_turn(heading - minus_turns(st.theta, st.turns), &st.turns);
        st.theta += increment;
    }
    /* sin/cos of theta from the heading sample (theta = heading modulo 2 pi) */
    heading_sincos(in.heading, heading, sin_theta, cos_theta);
    if (st.first) { /* only the encoder baseline (and theta by the rule above); at rest */
        for (uint8_t i = 0; i < 4; ++i) st.enc_prev[i] = in.enc[i];
        st.vel[0] = st.vel[1] = st.vel[2] = 0.0f;
        st.first = 0;
        return;
    }
    /* integer tick sums first (exact), then one conversion each: the pseudo-inverse of J
     * (rows [1,-1,-L] [1,1,L] [1,1,-L] [1,-1,L]) on w_i = ticks_i * enc_to_rate */
    uint32_t d[4];
    for (uint8_t i = 0; i < 4; ++i) {
        d[i] = (uint32_t)in.enc[i] - (uint32_t)st.enc_prev[i];
        st.enc_prev[i] = in.enc[i];
    }
    const int32_t sum0 = (int32_t)(d[0] + d[1] + d[2] + d[3]);
    const int32_t sum1 = (int32_t)((d[1] + d[2]) - (d[0] + d[3]));
    /* body displacement in ticks (sum0, sum1 exact), rotated to the world with theta_mid below */
    const float t0 = (float)sum0;
    const float t1 = (float)sum1;
    /* the body yaw rate sum(J_i2 w_i)/(4 L^2) is not needed: theta' comes from the gyro */

    /* theta_mid = theta - h with h = half the increment: a small-angle rotation of (s, c),
     * nothing at all when the heading did not change (compares on the float bits) */
    const float h = f_half(increment);
    const uint32_t h_abs = f_bits(h) & F_ABS;
    float s = *sin_theta, c = *cos_theta;
    if (h_abs == 0) {
    } else if (h_abs <= f_bits(MH_SMALL_ANGLE)) {
        mh_rotate_back(*sin_theta, *cos_theta, h, &s, &c);
    } else {
        fault_sincos(heading - h, &s, &c);
    }
    const float ux = c * t0 - s * t1; /* world displacement, ticks */
    const float uy = s * t0 + c * t1;
    const float per_tick = st.dt_nominal ? m.vel_per_tick : m.dist_per_tick / st.dt;
    st.vel[0] = per_tick * ux;
    st.vel[1] = per_tick * uy;
    st.vel[2] = (float)in.gyro_z * GYRO_SCALE;
    /* x += v dt as a displacement: ticks times the metres per tick in two parts, a 12-bit hi
     * (exact product for whole ticks) and the rest into the low part, so neither the rounding
     * of one float32 constant nor of a repeated product biases the position over a long run */
    comp_add(st.x, ux * m.dist_per_tick_hi12, ux * m.dist_per_tick_lo);
    comp_add(st.y, uy * m.dist_per_tick_hi12, uy * m.dist_per_tick_lo);
}
