/* Stage 4: X^T X = diag(4, 4, 4 L^2), so the minimum-norm allocation needs no inverse. */
#include "allocation.h"

/* rows of J: wheel i -> (J_i0, J_i1, J_i2/L) */
static const int8_t J_COL1[4] = {-1, 1, 1, -1};
static const int8_t J_COL2[4] = {-1, 1, -1, 1};

static inline float signed_term(int8_t sign, float v) { return sign > 0 ? v : -v; }

uint8_t allocation_wheel_torques(const float tau_bar[3], const float vr[3], float sin_theta,
                                 float cos_theta, const Model &m, float torque[4])
{
    const float tb0 = 0.25f * tau_bar[0];
    const float tb1 = 0.25f * tau_bar[1];
    const float tb2 = tau_bar[2] * m.inv_4l2;
    const float bb0 = cos_theta * tb0 + sin_theta * tb1;
    const float bb1 = -sin_theta * tb0 + cos_theta * tb1;
    const float ltb2 = m.lever * tb2;

    /* desired wheel rates times r: J R^T vr (compare with deadband * r, no division) */
    const float vb0 = cos_theta * vr[0] + sin_theta * vr[1];
    const float vb1 = -sin_theta * vr[0] + cos_theta * vr[1];
    const float lvr2 = m.lever * vr[2];

    uint8_t status = 0;
    for (uint8_t i = 0; i < 4; ++i) {
        float tau = bb0 + signed_term(J_COL1[i], bb1) + signed_term(J_COL2[i], ltb2);
        const float wd_r = vb0 + signed_term(J_COL1[i], vb1) + signed_term(J_COL2[i], lvr2);
        if (wd_r >= m.fric_band_r && wd_r != 0.0f) tau += m.fric;
        else if (-wd_r >= m.fric_band_r && wd_r != 0.0f) tau -= m.fric;
        float t = m.r * tau;
        if (t > m.tau_max) {
            t = m.tau_max;
            status = ALLOC_SATURATED;
        } else if (t < -m.tau_max) {
            t = -m.tau_max;
            status = ALLOC_SATURATED;
        } else if (!(t == t)) {
            t = 0.0f;
            status = ALLOC_SATURATED;
        }
        torque[i] = t;
    }
    return status;
}
