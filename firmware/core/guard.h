/* Stage 3 (PIPELINE.md): boundary guard on tau_bar from the six ultrasonic rangers. */
#pragma once
#include <stdint.h>
#include "mavlink_cfg.h"
#include "params.h"

#define MH_RANGER_COUNT 6

/** The last HIL_RANGES and whether any has arrived since boot; with the push-back of each ranger
 *  closer than GUARD_DIST solved when they arrived (back_for: the guard parameters it was solved
 *  with), so the step does no int-to-float conversion or multiply for it. */
struct RangesState {
    uint16_t range_mm[MH_RANGER_COUNT];
    float back[MH_RANGER_COUNT]; /* GUARD_GAIN (GUARD_DIST - range_mm / 1000), where range_mm acts */
    uint32_t back_for[2];        /* bits of Model.guard_back0 and guard_gain_mm of those values */
    uint16_t back_below;         /* and the acting limit (range_mm below it) they were solved for */
    uint32_t time_us;
    uint8_t seen;
};

/** Forget all ranges (boot): the guard is off and not stale. */
void ranges_clear(RangesState &r);
/** Store one HIL_RANGES (and the push-back of each ranger that acts, with m's guard parameters). */
void ranges_store(RangesState &r, uint32_t time_us, const uint16_t range_mm[MH_RANGER_COUNT], const Model &m);
/** Apply the guard at frame time now_us to tau_bar[0:2], given (and returned) as pq = (b0 + b1,
 *  b0 - b1) of its body-frame components b = R(theta)^T tau_bar[0:2]; returns status bits
 *  (HIL_STATUS_BOUNDARY, HIL_STATUS_RANGES_STALE or 0). The
 *  body frame is where the rangers' directions are constant, and (P, Q) where allocation works,
 *  so a guarded tau_bar never needs a rotation back to the world inside the step. */
uint8_t guard_apply(const RangesState &r, uint32_t now_us, const Model &m, float pq[2]);
