/* Stage 1: dead reckoning from wheel encoders with IMU heading and yaw rate. */
#include "estimator.h"
#include "fault_inject.h"

/* 2 pi / 65536 in two parts (float32(2 pi) / 65536 and the rest): count * HI + count * LO is the
 * exact angle to one float32 rounding. float32(2 pi) alone biases theta by 2.8e-8 of itself (7e-7
 * rad after four turns), which the adaptation integrates through s[2] */
static_assert(MH_HEADING_LSB_PER_TURN == 65536UL, "HEADING_RAD_LO is the remainder of 2 pi / 65536");
static const float HEADING_RAD = 6.28318530717959f / (float)MH_HEADING_LSB_PER_TURN;
static const float HEADING_RAD_LO = -2.6679314139854693e-12f;

/** theta of an unwrapped heading count. */
static inline float heading_angle(int32_t count)
{
    const float n = (float)count;
    return n * HEADING_RAD + n * HEADING_RAD_LO;
}
static const float GYRO_SCALE = (3.14159265358979f / 180.0f) / MH_GYRO_LSB_PER_DPS;
static const float MAX_RESET_TURNS = 16383.0f; /* whole turns a reset pose may carry into the count */
static const uint8_t POS_FOLD_EVERY = 16; /* steps between two folds of one coordinate */

static inline void pos_set(PosSum &p, float v)
{
    p.hi = v;
    p.lo = 0.0f;
    p.ticks = 0.0f;
}

/** hi += ticks * metres per tick (its float32 part), the add's rounding error into lo (Fast2Sum:
 *  exact while |hi| >= the displacement, or hi == 0); the constant's rest waits in p.ticks. */
static inline void pos_add(PosSum &p, float ticks, const Model &m)
{
    const float d = ticks * m.dist_half_per_tick;
    const float t = p.hi + d;
    p.lo += d - (t - p.hi);
    p.hi = t;
    p.ticks += ticks;
}

/** The constant's second part on the ticks since the last fold (alone, the float32 rounding of the
 *  metres per tick, up to 3e-8, would scale every distance travelled: 3 um per 100 m, which the
 *  adaptation integrates), then lo (the adds' rounding errors and that rest) into hi by Fast2Sum. */
static inline void pos_fold(PosSum &p, const Model &m)
{
    p.lo += p.ticks * m.dist_half_per_tick_lo;
    p.ticks = 0.0f;
    const float t = p.hi + p.lo;
    p.lo = p.lo - (t - p.hi);
    p.hi = t;
}

/** sin and cos of the heading sample (= of theta modulo 2 pi); crude under MH_FAULT_CHEAP_TRIG. */
static inline void heading_sincos(int16_t lsb, float *s, float *c)
{
#ifdef MH_FAULT_CHEAP_TRIG
    fault_sincos((float)lsb * HEADING_RAD, s, c);
#else
    mh_sincos_heading(lsb, s, c);
#endif
}

void estimator_reset(EstimatorState &st, const float pose[3])
{
    pos_set(st.x, pose[0]);
    pos_set(st.y, pose[1]);
    st.theta = pose[2];
    st.heading_count = 0;
    st.heading_prev = 0;
    st.sin_prev = 0.0f;
    st.cos_prev = 1.0f;
    st.fold = 0;
    st.vel[0] = st.vel[1] = st.vel[2] = 0.0f;
    for (uint8_t i = 0; i < 4; ++i) st.enc_prev[i] = st.enc_delta[i] = 0;
    st.prev_time_us = 0;
    st.first = 1;
    st.resync = 0;
    st.rebased = 0;
    st.head_delta = 0.0f;
    st.head_lsb = 0;
    st.wall_next = MH_RANGER_COUNT;
    st.wall_armed = 0;
    st.wall_time = 0;
}

void estimator_position(const EstimatorState &st, float out[2])
{
    out[0] = st.x.hi + st.x.lo;
    out[1] = st.y.hi + st.y.lo;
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
    if (diff != m.period_us) { /* off schedule: the real interval (a division below) */
        st.dt = (float)diff * 1.0e-6f;
        st.dt_nominal = 0;
    }
    if (diff > m.loss_span_us) st.rebased = 1;
}

void estimator_update(EstimatorState &st, const SensorSample &in, uint32_t time_us, const Model &m,
                      float *sin_theta, float *cos_theta)
{
    frame_interval(st, time_us, m);
    if (st.first) {
        /* theta = theta + wrap_pi(heading - theta) (PIPELINE.md 1.1) from the reset pose, as a whole
         * count: the heading sample plus the turns that bring it nearest theta. Then only the
         * encoder baseline; at rest */
        heading_sincos(in.heading, sin_theta, cos_theta);
        float turns = (st.theta - (float)in.heading * HEADING_RAD) * MH_INV_TWO_PI;
        /* the count must fit an int32 for any reset pose: beyond 16,383 turns (1e5 rad, where
         * float32 theta has lost its resolution anyway) theta is held at that many turns */
        if (!(fabsf(turns) <= MAX_RESET_TURNS)) turns = turns > 0.0f ? MAX_RESET_TURNS : -MAX_RESET_TURNS;
        st.heading_count = (int32_t)in.heading + lrintf(turns) * (int32_t)MH_HEADING_LSB_PER_TURN;
        st.theta = heading_angle(st.heading_count);
        st.heading_prev = in.heading;
        st.head_delta = 0.0f;
        st.head_lsb = in.heading;
        st.sin_prev = *sin_theta;
        st.cos_prev = *cos_theta;
        for (uint8_t i = 0; i < 4; ++i) {
            st.enc_prev[i] = in.enc[i];
            st.enc_delta[i] = 0;
        }
        st.vel[0] = st.vel[1] = st.vel[2] = 0.0f;
        st.first = 0;
        return;
    }
    /* theta += wrap_pi(heading - theta): the binary angle wraps as an int16, so the increment is
     * an integer difference and theta one rounding of the unwrapped count (nothing accumulates) */
    const int16_t dcount = (int16_t)(uint16_t)((uint16_t)in.heading - (uint16_t)st.heading_prev);
    st.heading_count += dcount;
    st.heading_prev = in.heading;
    const float gyro = (float)in.gyro_z;
    int32_t count = st.heading_count;
    int16_t lsb = in.heading;
    if (m.head_fused) {
        /* the complementary filter (PIPELINE.md 1.7) on its offset from the AHRS heading, in LSB:
         * delta = keep (delta - dcount) + (keep dt + (1 - keep) HEAD_LATENCY) gyro; a long gap or a
         * link loss (the gyro sample says nothing about the gap) restarts it on the AHRS heading */
        if (st.rebased) st.head_delta = 0.0f;
        else {
            const float a = st.dt_nominal ? m.head_a : m.head_keep_c * st.dt + m.head_klat;
            st.head_delta = m.head_keep * (st.head_delta - (float)dcount) + a * gyro;
        }
        const int16_t n = (int16_t)lrintf(st.head_delta);
        count += n;
        lsb = (int16_t)(uint16_t)((uint16_t)lsb + (uint16_t)n);
    }
    st.head_lsb = lsb;
    st.theta = heading_angle(count);
    heading_sincos(lsb, sin_theta, cos_theta);

    /* integer tick sums first (exact), then one conversion each: the pseudo-inverse of J
     * (rows [1,-1,-L] [1,1,L] [1,1,-L] [1,-1,L]) on the wheel ticks */
    uint32_t d[4];
    for (uint8_t i = 0; i < 4; ++i) {
        d[i] = (uint32_t)in.enc[i] - (uint32_t)st.enc_prev[i];
        st.enc_prev[i] = in.enc[i];
        st.enc_delta[i] = (int32_t)d[i];
    }
    const float t0 = (float)(int32_t)(d[0] + d[1] + d[2] + d[3]);
    const float t1 = (float)(int32_t)((d[1] + d[2]) - (d[0] + d[3]));
    /* the body yaw rate sum(J_i2 w_i)/(4 L^2) is not needed: theta' comes from the gyro */

    /* body to world by the chord: the mean of the rotations at the last and this heading (PIPELINE.md
     * 1.5); the sums here, the 1/2 in the per-tick constants */
    const float c2 = st.cos_prev + *cos_theta;
    const float s2 = st.sin_prev + *sin_theta;
    st.sin_prev = *sin_theta;
    st.cos_prev = *cos_theta;
    const float ux = c2 * t0 - s2 * t1; /* twice the world displacement, ticks */
    const float uy = s2 * t0 + c2 * t1;
    const float per_tick = st.dt_nominal ? m.vel_half_per_tick : m.dist_half_per_tick / st.dt;
    st.vel[0] = per_tick * ux;
    st.vel[1] = per_tick * uy;
    st.vel[2] = gyro * GYRO_SCALE;
    /* x += v dt as a displacement, compensated; one of x, y folds on two steps of every
     * POS_FOLD_EVERY, so no step pays for both */
    pos_add(st.x, ux, m);
    pos_add(st.y, uy, m);
    if (st.fold == 0) pos_fold(st.x, m);
    else if (st.fold == 1) pos_fold(st.y, m);
    if (++st.fold >= POS_FOLD_EVERY) st.fold = 0;
}

/* The rangers' bearings as heading LSB (binary angles), solved at compile time */
static constexpr uint16_t bearing_lsb(float b)
{
    return (uint16_t)(int32_t)(b * ((float)MH_HEADING_LSB_PER_TURN / 6.28318530717959f) + (b >= 0.0f ? 0.5f : -0.5f));
}
static_assert(MH_RANGER_COUNT == 6, "RANGER_LSB lists six rangers");
static constexpr uint16_t RANGER_LSB[MH_RANGER_COUNT] = {
    bearing_lsb(MH_RANGER_BEARING[0]), bearing_lsb(MH_RANGER_BEARING[1]), bearing_lsb(MH_RANGER_BEARING[2]),
    bearing_lsb(MH_RANGER_BEARING[3]), bearing_lsb(MH_RANGER_BEARING[4]), bearing_lsb(MH_RANGER_BEARING[5])};

void estimator_walls(EstimatorState &st, const RangesState &r, const Model &m, float sin_theta, float cos_theta)
{
    if (!m.wall_on || !r.seen) return;
    if (!st.wall_armed || r.time_us != st.wall_time) { /* a new HIL_RANGES: work through its six readings */
        st.wall_armed = 1;
        st.wall_time = r.time_us;
        st.wall_next = 0;
    }
    uint8_t i = st.wall_next;
    for (; i < MH_RANGER_COUNT; ++i) {
        const uint16_t mm = r.range_mm[i];
        if (mm < MH_RANGE_MIN_MM || mm >= MH_RANGE_NO_ECHO) continue;
        /* the beam's world direction as a binary angle; the wall whose normal is nearest (quadrant q:
         * +x, +y, -x, -y) and the incidence, by integer arithmetic */
        const uint16_t a = (uint16_t)((uint16_t)st.head_lsb + RANGER_LSB[i]);
        const uint8_t q = (uint8_t)((uint16_t)(a + 0x2000u) >> 14);
        const int16_t off = (int16_t)(uint16_t)(a - (uint16_t)((uint16_t)q << 14));
        if (off > m.wall_inc_lsb || off < -m.wall_inc_lsb) continue;
        /* the mount's coordinate along the wall's normal that the range implies, against the estimate's */
        PosSum &p = (q & 1) ? st.y : st.x;
        const float mount = (q & 1) ? sin_theta * MH_RANGER_X[i] + cos_theta * MH_RANGER_Y[i]
                                    : cos_theta * MH_RANGER_X[i] - sin_theta * MH_RANGER_Y[i];
        const float dist = (float)mm * m.wall_m_per_mm;
        const float implied = q < 2 ? m.wall[q] - dist : m.wall[q] + dist;
        const float innov = implied - ((p.hi + p.lo) + mount);
        if (fabsf(innov) <= m.wall_gate) p.lo += m.wall_gain * innov; /* folded into hi with the rest */
        ++i;
        break; /* one reading per step: the step's cost stays bounded */
    }
    st.wall_next = i;
}
