/* Stage 1 (PIPELINE.md): encoders, gyro and heading -> pose and world velocity; the heading filter
 * (1.7) and the wall correction from the rangers (1.8). */
#pragma once
#include <stdint.h>
#include "guard.h"
#include "mathf.h"
#include "params.h"

/** One position coordinate as hi + lo: every displacement is added to hi by Fast2Sum, its exact
 *  rounding error into lo (so nothing biases the sum, even a constant addend whose roundings repeat);
 *  ticks sums the displacements in ticks since the last fold, for the second part of the
 *  metres-per-tick constant, added at the fold. */
struct PosSum {
    float hi, lo, ticks;
};

/** Estimator memory between frames. */
struct EstimatorState {
    PosSum x, y;
    float theta;           /* unwrapped: heading_count * 2 pi / HEADING_LSB_PER_TURN */
    int32_t heading_count; /* the heading unwrapped, in LSB (whole turns of HEADING_LSB_PER_TURN) */
    int16_t heading_prev;  /* the last frame's heading sample */
    float sin_prev, cos_prev; /* of the last frame's heading: where this interval's rotation starts */
    uint8_t fold;          /* position fold schedule: x on step 0, y on step 1 of POS_FOLD_EVERY */
    float vel[3];      /* world frame x', y', theta' */
    int32_t enc_prev[4];
    int32_t enc_delta[4];  /* ticks of the last interval per wheel (0 after the first frame): wheel speeds */
    uint32_t prev_time_us; /* time_us of the last frame */
    float dt;          /* interval the last update used (s): the frames' time_us difference */
    uint8_t dt_nominal; /* dt == Model.dt exactly (the precomputed per-period constants apply) */
    uint8_t first;     /* next frame only takes the encoder baseline (after a reset) */
    uint8_t resync;    /* a link-loss episode ended: the next update must not feed the adaptation */
    uint8_t rebased;   /* the last update spans a link loss or a long gap: its velocity is an average
                          over the gap, so the adaptation skips that step */
    float head_delta;  /* heading filter (1.7): fused heading - AHRS heading, in heading LSB */
    int16_t head_lsb;  /* the fused heading as a binary angle (the AHRS sample + round(head_delta)) */
    uint8_t wall_next; /* wall correction (1.8): next ranger of the last HIL_RANGES to consider (6: done) */
    uint8_t wall_armed; /* a HIL_RANGES has been taken since the reset (wall_time is valid) */
    uint32_t wall_time; /* time_us of the HIL_RANGES being worked through */
};

/** The sensor part of one HIL_SENSOR_FRAME. */
struct SensorSample {
    int32_t enc[4];
    int16_t gyro_z;
    int16_t heading;
};

/** Set the pose, clear velocity and mark the next frame as the first (HIL_RESET). */
void estimator_reset(EstimatorState &st, const float pose[3]);
/** After a link loss: the next update still integrates the whole displacement since the last
 *  frame (the encoders count through the loss), but does not feed the adaptation. */
void estimator_rebaseline(EstimatorState &st);
/** Position as hi + lo rounded to float32 (for reporting). */
void estimator_position(const EstimatorState &st, float out[2]);
/** Advance the estimate by the frame stamped time_us; dt = its interval from the last frame
 *  (1/CTRL_RATE when 0; above LINK_LOSS_N periods: the real interval, and no adaptation on that
 *  step). Writes sin/cos of the new theta. */
void estimator_update(EstimatorState &st, const SensorSample &in, uint32_t time_us, const Model &m,
                      float *sin_theta, float *cos_theta);
/** Wall correction (PIPELINE.md 1.8), after estimator_update: at most one ranger reading of the last
 *  HIL_RANGES per step, against the known wall its beam meets at small incidence (WALL_GAIN > 0 only);
 *  sin_theta, cos_theta those estimator_update wrote. */
void estimator_walls(EstimatorState &st, const RangesState &r, const Model &m, float sin_theta, float cos_theta);
