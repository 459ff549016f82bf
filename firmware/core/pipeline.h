/* The whole control step of PIPELINE.md: estimator -> controller -> guard -> allocation.
 * Shared by the firmware app and the host C API, so both run exactly the same code. */
#pragma once
#include <stdint.h>
#include "allocation.h"
#include "controller.h"
#include "estimator.h"
#include "guard.h"
#include "params.h"

/** Everything the pipeline remembers between steps. */
struct Pipeline {
    EstimatorState est;
    AdaptState adapt;
    RangesState ranges;
    ControlOutput co;  /* last step's controller results: tau_bar after the guard ((P, Q) and tau_bar[2]),
                          the sliding variable, and the gradient the adaptation takes after the reply */
    int16_t duty[4];   /* last step's PWM duties (motor.h), -PWM_MAX..PWM_MAX */
    uint8_t adapt_due; /* pipeline_after_reply has the adaptation step of the last pipeline_step to do */
};

/** One HIL_SENSOR_FRAME as the pipeline sees it. */
struct StepInput {
    uint32_t time_us;
    float desired_pos[3], desired_vel[3], desired_acc[3];
    SensorSample sensors;
    uint16_t battery_mv; /* motor battery as measured; 0: not measured (no duties) */
};

/** Boot state: pose 0, Lambda_hat = LAM0, no ranges. */
void pipeline_init(Pipeline &pl, const Model &m);
/** HIL_RESET: set the pose, Lambda_hat = LAM0, next frame is the first. */
void pipeline_reset(Pipeline &pl, const Model &m, const float pose[3]);
/** One control step up to the reply: writes four wheel torques (and pl.duty) and returns HIL_STATUS
 *  bits (ACTIVE included). pipeline_after_reply must follow before the next step. */
uint8_t pipeline_step(Pipeline &pl, const Model &m, const StepInput &in, float torque[4]);
/** The rest of the step, whose results only the next step uses (PIPELINE.md, "After the reply"):
 *  the wall correction of the position (1.8) and the adaptation update of Lambda_hat. Called once
 *  after each pipeline_step, once its torques and duties are sent, so the frame-to-reply latency
 *  does not carry it. */
void pipeline_after_reply(Pipeline &pl, const Model &m);
/** The last step's tau_bar after the guard, world frame (rotated from (P, Q) here, not in the step). */
void pipeline_tau_bar(const Pipeline &pl, float out[3]);
/** Controller + guard + allocation for a given estimator state (no estimator, no adaptation). */
uint8_t pipeline_control(const Pipeline &pl, const Model &m, uint32_t time_us, const float p[3],
                         const float v[3], const float pr[3], const float vr[3], const float ar[3],
                         float torque[4], float tau_bar[3]);
