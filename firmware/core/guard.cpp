/* Stage 3: remove force toward a near wall and push back in proportion to the intrusion. */
#include "guard.h"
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

uint8_t guard_apply(const RangesState &r, uint32_t now_us, float sin_theta, float cos_theta,
                    const Model &m, float tau_bar[3])
{
    if (!r.seen) return 0;
    if ((uint32_t)(now_us - r.time_us) > m.range_timeout_us) return GUARD_RANGES_STALE;
    uint8_t status = 0;
    for (uint8_t i = 0; i < MH_RANGER_COUNT; ++i) {
        const uint16_t mm = r.range_mm[i];
        if (mm < MH_RANGE_MIN_MM || mm >= MH_RANGE_NO_ECHO) continue;
        const float dist = (float)mm * 0.001f;
        if (!(dist < m.guard_dist)) continue;
        const float bc = MH_RANGER_COS_B[i], bs = MH_RANGER_SIN_B[i];
        const float ux = cos_theta * bc - sin_theta * bs;
        const float uy = sin_theta * bc + cos_theta * bs;
        const float push = tau_bar[0] * ux + tau_bar[1] * uy;
        if (push > 0.0f) {
            tau_bar[0] -= push * ux;
            tau_bar[1] -= push * uy;
        }
        const float back = m.guard_gain * (m.guard_dist - dist);
        tau_bar[0] -= back * ux;
        tau_bar[1] -= back * uy;
        status = GUARD_BOUNDARY;
    }
    return status;
}
