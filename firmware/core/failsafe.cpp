/* Stage 5: no valid frame for LINK_LOSS_N periods -> zero torque, one report per period. */
#include "failsafe.h"

void failsafe_disarm(FailsafeState &fs)
{
    fs.armed = 0;
    fs.tripped = 0;
}

uint8_t failsafe_frame(FailsafeState &fs, uint32_t now_us)
{
    const uint8_t ended = fs.tripped;
    fs.last_frame_us = now_us;
    fs.armed = 1;
    fs.tripped = 0;
    return ended;
}

uint8_t failsafe_poll(FailsafeState &fs, uint32_t now_us, uint32_t period_us, uint32_t loss_span_us)
{
    if (!fs.armed) return 0;
    if (!fs.tripped) {
        if ((uint32_t)(now_us - fs.last_frame_us) <= loss_span_us) return 0;
        fs.tripped = 1;
        ++fs.losses;
        fs.last_tick_us = now_us;
        return 1;
    }
    if ((uint32_t)(now_us - fs.last_tick_us) < period_us) return 0;
    fs.last_tick_us += period_us;
    if ((uint32_t)(now_us - fs.last_tick_us) >= period_us) fs.last_tick_us = now_us; /* fell behind */
    return 1;
}
