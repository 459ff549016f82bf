/* Stage 4: X^T X = diag(4, 4, 4 L^2), so the minimum-norm allocation needs no inverse.
 * tau_bar[0:2] arrives as (P, Q) = (b0 + b1, b0 - b1) of its body components, which are J's
 * wheel sums themselves; the factor r is folded into the constants (T_i = r tau_i directly);
 * sign and limit tests run on the float bits. */
#include "allocation.h"
#include "mathf.h"

/** One wheel: friction compensation by the sign of its desired rate (r times it, wd_r, against the
 *  deadband) and the clip at TAU_MAX, on the float bits; returns HIL_STATUS_SATURATED when clipped. */
static inline uint8_t wheel_finish(float &torque, float wd_r, uint32_t band, uint32_t lim, const Model &m)
{
    const uint32_t w = f_bits(wd_r);
    const uint32_t w_abs = w & F_ABS;
    if (w_abs != 0 && w_abs >= band && w_abs <= F_INF) torque += (w & F_SIGN) ? -m.fric_r : m.fric_r;
    const uint32_t t = f_bits(torque);
    const uint32_t t_abs = t & F_ABS;
    if (t_abs > F_INF) { /* NaN: no torque */
        torque = 0.0f;
        return HIL_STATUS_SATURATED;
    }
    if (t_abs > lim) {
        torque = (t & F_SIGN) ? -m.tau_max : m.tau_max;
        return HIL_STATUS_SATURATED;
    }
    return 0;
}

uint8_t allocation_wheel_torques(const float tau_pq[2], float tau2, const float vr[3], float cms, float spc,
                                 const Model &m, float torque[4])
{
    /* wheel values in J's +-1 pattern from (P, Q) = (b0 + b1, b0 - b1) of body components and the
     * yaw part l: FL q-l, FR p+l, RL p-l, RR q+l (straight-line scalars: nothing kept in arrays) */
    const float p = m.r_quarter * tau_pq[0], q = m.r_quarter * tau_pq[1], l = m.r_over_4l * tau2;
    float t0 = q - l, t1 = p + l, t2 = p - l, t3 = q + l;
    /* r times the desired wheel rates, J R^T vr, against deadband * r */
    const float vr0 = vr[0], vr1 = vr[1];
    const float wp = cms * vr0 + spc * vr1, wq = spc * vr0 - cms * vr1, wl = m.lever * vr[2];
    const uint32_t band = f_bits(m.fric_band_r);
    const uint32_t lim = f_bits(m.tau_max);
    uint8_t status = wheel_finish(t0, wq - wl, band, lim, m);
    status |= wheel_finish(t1, wp + wl, band, lim, m);
    status |= wheel_finish(t2, wp - wl, band, lim, m);
    status |= wheel_finish(t3, wq + wl, band, lim, m);
    torque[0] = t0;
    torque[1] = t1;
    torque[2] = t2;
    torque[3] = t3;
    return status;
}
