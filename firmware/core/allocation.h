/* Stage 4 (PIPELINE.md): tau_bar -> four wheel torques (closed-form minimum norm). */
#pragma once
#include <stdint.h>
#include "params.h"

enum { ALLOC_SATURATED = 8 };

/** Wheel torques T_i (N.m, clipped at TAU_MAX) from tau_bar (tb = its [0:2] in the body frame,
 *  R(theta)^T tau_bar[0:2], and tau_bar2) and the world reference velocity vr; returns
 *  ALLOC_SATURATED if any wheel was clipped (NaN is forced to 0 and counts as a clip). */
uint8_t allocation_wheel_torques(const float tb[2], float tau_bar2, const float vr[3], float sin_theta,
                                 float cos_theta, const Model &m, float torque[4]);
