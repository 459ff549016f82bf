/* Stage 3: remove force toward a near wall and push back in proportion to the intrusion.
 * Worked in the body frame, where the rangers' bearings (0, pi, +-pi/2) are axes: the projection
 * and push-back are single adds. tau_bar[0:2] comes as (P, Q) (sum and difference of the body
 * components) and goes back so; the conversion costs four adds, only when a ranger acts. */
#include "guard.h"
#include "mathf.h"
#include "params_gen.h"
#include "fault_inject.h"

void ranges_clear(RangesState &r)
{
    for (uint8_t i = 0; i < MH_RANGER_COUNT; ++i) {
        r.range_mm[i] = MH_RANGE_NO_ECHO;
        r.back[i] = 0.0f;
    }
    r.back_for[0] = r.back_for[1] = 0;
    r.back_below = 0;
    r.time_us = 0;
    r.seen = 0;
}

/** The upper end (exclusive) of the ranges that act: valid echo and closer than GUARD_DIST (m.guard_mm_limit
 *  is the first mm whose float distance mm * 0.001 is not below GUARD_DIST). */
static inline uint16_t acting_below(const Model &m)
{
    return m.guard_mm_limit < MH_RANGE_NO_ECHO ? m.guard_mm_limit : (uint16_t)MH_RANGE_NO_ECHO;
}

/** GUARD_GAIN (GUARD_DIST - mm / 1000) with both products solved once (PIPELINE.md stage 3). */
static inline float push_back(const Model &m, uint16_t mm) { return m.guard_back0 - m.guard_gain_mm * (float)mm; }

void ranges_store(RangesState &r, uint32_t time_us, const uint16_t range_mm[MH_RANGER_COUNT], const Model &m)
{
    const uint16_t hi = acting_below(m);
    for (uint8_t i = 0; i < MH_RANGER_COUNT; ++i) {
        const uint16_t mm = range_mm[i];
        r.range_mm[i] = mm;
        /* only where the guard will use it: a far or missing echo costs nothing here */
        r.back[i] = (mm >= MH_RANGE_MIN_MM && mm < hi) ? push_back(m, mm) : 0.0f;
    }
    r.back_for[0] = f_bits(m.guard_back0);
    r.back_for[1] = f_bits(m.guard_gain_mm);
    r.back_below = hi;
    r.time_us = time_us;
    r.seen = 1;
}

/* A ranger's bearing in the body frame: along +-x (axis 0) or +-y (axis 1), where the guard
 * needs no multiplies, or general (-1); solved at compile time from the generated table. */
static constexpr float abs_c(float x) { return x < 0.0f ? -x : x; }
/* cos(pi/2) = 6e-17 in the table: an axis is exact to 1e-16 */
static constexpr int8_t axis_of(uint8_t i)
{
    return abs_c(MH_RANGER_SIN_B[i]) < 1.0e-6f ? 0 : abs_c(MH_RANGER_COS_B[i]) < 1.0e-6f ? 1 : -1;
}
static constexpr int8_t sign_of(uint8_t i)
{
    return axis_of(i) == 0 ? (MH_RANGER_COS_B[i] > 0.0f ? 1 : -1)
                           : axis_of(i) == 1 ? (MH_RANGER_SIN_B[i] > 0.0f ? 1 : -1) : 1;
}
static_assert(MH_RANGER_COUNT == 6, "RANGER_AXIS / RANGER_SIGN list six rangers");
static constexpr int8_t RANGER_AXIS[MH_RANGER_COUNT] = {axis_of(0), axis_of(1), axis_of(2), axis_of(3), axis_of(4), axis_of(5)};
static constexpr int8_t RANGER_SIGN[MH_RANGER_COUNT] = {sign_of(0), sign_of(1), sign_of(2), sign_of(3), sign_of(4), sign_of(5)};

/** The guard from ranger `first` (the first that acts) on: tau_bar[0:2] to the body frame, each acting
 *  ranger's projection and push-back, back to (P, Q). Out of line: only steps near a wall pay for
 *  its registers. */
static __attribute__((noinline)) uint8_t guard_push(const RangesState &r, const Model &m, uint16_t hi, uint8_t first,
                                                   float pq[2])
{
    float tb[2] = {f_half(pq[0] + pq[1]), f_half(pq[0] - pq[1])}; /* body-frame components */
    /* the push-backs solved at ranges_store, unless the guard parameters changed since */
    const uint8_t solved = r.back_below == hi && r.back_for[0] == f_bits(m.guard_back0) &&
                           r.back_for[1] == f_bits(m.guard_gain_mm);
    for (uint8_t i = first; i < MH_RANGER_COUNT; ++i) {
        const uint16_t mm = r.range_mm[i];
        if (mm < MH_RANGE_MIN_MM || mm >= hi) continue;
        const float back = solved ? r.back[i] : push_back(m, mm);
        const int8_t axis = RANGER_AXIS[i];
        if (axis >= 0) {
            float &t = tb[(uint8_t)axis];
            const uint8_t plus = RANGER_SIGN[i] > 0;
            if (f_positive(plus ? t : -t)) t = 0.0f; /* push > 0: t - push u = 0 along the axis */
            t = plus ? t - back : t + back;
        } else {
            const float bc = MH_RANGER_COS_B[i], bs = MH_RANGER_SIN_B[i];
            const float push = tb[0] * bc + tb[1] * bs;
            if (f_positive(push)) {
                tb[0] -= push * bc;
                tb[1] -= push * bs;
            }
            tb[0] -= back * bc;
            tb[1] -= back * bs;
        }
    }
    pq[0] = tb[0] + tb[1];
    pq[1] = tb[0] - tb[1];
    return fault_guard_status(HIL_STATUS_BOUNDARY);
}

uint8_t guard_apply(const RangesState &r, uint32_t now_us, const Model &m, float pq[2])
{
    if (!r.seen) return 0;
    if ((uint32_t)(now_us - r.time_us) > m.range_timeout_us) return HIL_STATUS_RANGES_STALE;
    /* valid echo and closer than GUARD_DIST, by integer compares */
    const uint16_t hi = acting_below(m);
    for (uint8_t i = 0; i < MH_RANGER_COUNT; ++i) {
        const uint16_t mm = r.range_mm[i];
        if (mm >= MH_RANGE_MIN_MM && mm < hi) return guard_push(r, m, hi, i, pq);
    }
    return 0;
}
