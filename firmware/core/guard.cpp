/* Stage 3: remove force toward a near wall and push back in proportion to the intrusion.
 * Worked in the body frame (one rotation there and back when a ranger acts), where the
 * rangers' bearings (0, pi, +-pi/2) are axes: the projection and push-back are single adds. */
#include "guard.h"
#include <math.h>
#include "params_gen.h"

void ranges_clear(RangesState &r)
{
    for (uint8_t i = 0; i < MH_RANGER_COUNT; ++i) r.range_mm[i] = MH_RANGE_NO_ECHO;
    r.time_us = 0;
    r.seen = 0;
}

void ranges_store(RangesState &r, uint32_t time_us, const uint16_t range_mm[MH_RANGER_COUNT])
{
    for (uint8_t i = 0; i < MH_RANGER_COUNT; ++i) r.range_mm[i] = range_mm[i];
    r.time_us = time_us;
    r.seen = 1;
}

/** A ranger's bearing in the body frame: along +-x or +-y (no multiplies), or general. */
struct Bearing {
    float bc, bs;   /* cos, sin of the bearing */
    int8_t axis;    /* 0: +-x, 1: +-y, -1: general */
    int8_t sign;    /* +1 or -1 along the axis */
};

static Bearing bearing_of(uint8_t i)
{
    Bearing b;
    b.bc = MH_RANGER_COS_B[i];
    b.bs = MH_RANGER_SIN_B[i];
    b.axis = -1;
    b.sign = 1;
    if (fabsf(b.bs) < 1.0e-6f) { /* cos(pi/2) = 6e-17 in the table: the axis is exact to 1e-16 */
        b.axis = 0;
        b.sign = b.bc > 0.0f ? 1 : -1;
    } else if (fabsf(b.bc) < 1.0e-6f) {
        b.axis = 1;
        b.sign = b.bs > 0.0f ? 1 : -1;
    }
    return b;
}

uint8_t guard_apply(const RangesState &r, uint32_t now_us, float sin_theta, float cos_theta,
                    const Model &m, float tau_bar[3])
{
    if (!r.seen) return 0;
    if ((uint32_t)(now_us - r.time_us) > m.range_timeout_us) return GUARD_RANGES_STALE;
    /* valid echo and closer than GUARD_DIST, by integer compares (m.guard_mm_limit is the first
     * mm whose float distance mm * 0.001 is not below GUARD_DIST) */
    const uint16_t hi = m.guard_mm_limit < MH_RANGE_NO_ECHO ? m.guard_mm_limit : (uint16_t)MH_RANGE_NO_ECHO;
    uint8_t status = 0;
    float tb[2]; /* tau_bar[0:2] in the body frame, where a ranger's direction is constant */
    for (uint8_t i = 0; i < MH_RANGER_COUNT; ++i) {
        const uint16_t mm = r.range_mm[i];
        if (mm < MH_RANGE_MIN_MM || mm >= hi) continue;
        if (!status) {
            tb[0] = cos_theta * tau_bar[0] + sin_theta * tau_bar[1];
            tb[1] = cos_theta * tau_bar[1] - sin_theta * tau_bar[0];
            status = GUARD_BOUNDARY;
        }
        const float dist = (float)mm * 0.001f;
        const float back = m.guard_gain * (m.guard_dist - dist);
        const Bearing b = bearing_of(i);
        if (b.axis >= 0) {
            float &t = tb[(uint8_t)b.axis];
            const float push = b.sign > 0 ? t : -t;
            if (push > 0.0f) t = 0.0f; /* t - push u = 0 along the axis */
            t = b.sign > 0 ? t - back : t + back;
        } else {
            const float push = tb[0] * b.bc + tb[1] * b.bs;
            if (push > 0.0f) {
                tb[0] -= push * b.bc;
                tb[1] -= push * b.bs;
            }
            tb[0] -= back * b.bc;
            tb[1] -= back * b.bs;
        }
    }
    if (status) { /* back to the world frame */
        tau_bar[0] = cos_theta * tb[0] - sin_theta * tb[1];
        tau_bar[1] = sin_theta * tb[0] + cos_theta * tb[1];
    }
    return status;
}
