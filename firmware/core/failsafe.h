/* Stage 5 (PIPELINE.md): link-loss failsafe on board time. */
#pragma once
#include <stdint.h>

/** Link-loss monitor; armed by the first sensor frame after boot or HIL_RESET. */
struct FailsafeState {
    uint32_t last_frame_us;
    uint32_t last_tick_us;
    uint16_t losses;
    uint8_t armed;
    uint8_t tripped;
};

/** Boot / HIL_RESET: disarmed until the next sensor frame (the rig is about to start). */
void failsafe_disarm(FailsafeState &fs);
/** A valid sensor frame at board time now_us; returns 1 if it ends a loss episode. */
uint8_t failsafe_frame(FailsafeState &fs, uint32_t now_us);
/** Poll at board time now_us; returns 1 when a zero-torque HIL_ACTUATOR is due now. loss_span_us is
 *  LINK_LOSS_N periods (Model.loss_span_us, solved once: the poll runs on every loop iteration). */
uint8_t failsafe_poll(FailsafeState &fs, uint32_t now_us, uint32_t period_us, uint32_t loss_span_us);
