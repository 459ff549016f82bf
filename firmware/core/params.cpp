/* Parameter table access and the derived model constants. */
#include "params.h"
#include <math.h>
#include <string.h>
#include "fault_inject.h"

static void param_info(int16_t index, ParamInfo &out) { rom_copy(&out, &MH_PARAM_TABLE[index], sizeof out); }

void params_defaults(Params &p)
{
    for (int16_t i = 0; i < MH_PARAM_COUNT; ++i) {
        ParamInfo info;
        param_info(i, info);
        p.value[i] = info.def;
    }
}

int16_t params_find(const char *name)
{
    for (int16_t i = 0; i < MH_PARAM_COUNT; ++i) {
        ParamInfo info;
        param_info(i, info);
        uint8_t k = 0;
        while (k < MH_PARAM_NAME_LEN && info.name[k] != '\0' && info.name[k] == name[k]) ++k;
        const bool table_done = (k == MH_PARAM_NAME_LEN) || info.name[k] == '\0';
        const bool name_done = (k == MH_PARAM_NAME_LEN) || name[k] == '\0';
        if (table_done && name_done) return i;
    }
    return -1;
}

ParamResult params_set(Params &p, int16_t index, float v)
{
    if (index < 0 || index >= MH_PARAM_COUNT) return PARAM_UNKNOWN;
    ParamInfo info;
    param_info(index, info);
    if (!(v >= info.min && v <= info.max)) return PARAM_OUT_OF_RANGE; /* also rejects NaN */
    if (info.integer && floorf(v) != v) return PARAM_NOT_INTEGER;
    p.value[index] = v;
    return PARAM_OK;
}

uint8_t params_name(int16_t index, char out[MH_PARAM_NAME_LEN])
{
    if (index < 0 || index >= MH_PARAM_COUNT) return 0;
    ParamInfo info;
    param_info(index, info);
    memcpy(out, info.name, MH_PARAM_NAME_LEN);
    return 1;
}

/** a * b = p + e exactly (Dekker, Veltkamp split; needs plain IEEE float32 without FMA). */
static void two_prod(float a, float b, float *p, float *e)
{
    const float ca = 4097.0f * a, cb = 4097.0f * b;
    const float ah = ca - (ca - a), al = a - ah;
    const float bh = cb - (cb - b), bl = b - bh;
    *p = a * b;
    *e = (((ah * bh - *p) + ah * bl) + al * bh) + al * bl;
}

/** (pi/2) r / ENC_CPR (= r/4 * 2 pi / ENC_CPR, metres per summed tick) to float32 in *hi and the
 *  rest in *lo, hi + lo exact to ~1e-14 relative. */
static void model_dist_per_tick(float r, float cpr, float *hi, float *lo)
{
    const float PIO2_HI = 1.57079637f;     /* float32(pi/2) */
    const float PIO2_LO = -4.37113883e-8f; /* pi/2 - PIO2_HI */
    float n, ne;
    two_prod(PIO2_HI, r, &n, &ne);
    ne += PIO2_LO * r;
    const float q = n / cpr;
    float qp, qe;
    two_prod(q, cpr, &qp, &qe);
    const float rest = (((n - qp) - qe) + ne) / cpr;
    *hi = q + rest;
    *lo = rest - (*hi - q);
}

void model_from_params(const Params &p, Model &m)
{
    const float *v = p.value;
    const float rate = v[P_CTRL_RATE];
    m.period_us = (uint32_t)(1.0e6f / rate);
    m.period_exact = ((float)m.period_us * rate == 1.0e6f) ? 1 : 0;
    /* the nominal interval is the period in whole board microseconds (PIPELINE.md 1.3): 1/CTRL_RATE
     * when that is exact; else the very value a frame on schedule measures, diff * 1e-6 */
    m.dt = m.period_exact ? 1.0f / rate : (float)m.period_us * 1.0e-6f;
    m.r = v[P_R_WHEEL];
    const float d = v[P_D_CENTER];
    const float sin_arm = sinf(0.785398163397448f - v[P_PHI]);
    m.lever = 2.0f * d * sin_arm;
    m.inv_4l2 = 1.0f / (4.0f * m.lever * m.lever);
    const float wheel = v[P_M_WHEEL] + v[P_I_WHEEL] / (m.r * m.r);
    m.m0 = 4.0f * wheel;
    m.j0 = 8.0f * wheel * d * d * sin_arm * sin_arm;
    m.k_pd = v[P_PD_RATIO];
    m.k_s = (1.0f / (v[P_BETA] * v[P_BETA])) * (MH_FAULT_GAIN_SCALE);
    m.k_pd_gain = gain_of(m.k_pd);
    m.k_s_gain = gain_of(m.k_s);
    m.dt_gamma_inv[0] = m.dt / v[P_GAMMA_1];
    m.dt_gamma_inv[1] = m.dt / v[P_GAMMA_2];
    m.dt_gamma_inv[2] = m.dt / v[P_GAMMA_3];
    m.gamma_inv[0] = 1.0f / v[P_GAMMA_1];
    m.gamma_inv[1] = 1.0f / v[P_GAMMA_2];
    m.gamma_inv[2] = 1.0f / v[P_GAMMA_3];
    m.lam0[0] = v[P_LAM0_1];
    m.lam0[1] = v[P_LAM0_2];
    m.lam0[2] = v[P_LAM0_3];
    m.lam_lo[0] = 0.0f;
    m.lam_hi[0] = v[P_LAM_MAX_1];
    m.lam_lo[1] = -v[P_LAM_MAX_2];
    m.lam_hi[1] = v[P_LAM_MAX_2];
    m.lam_lo[2] = 0.0f;
    m.lam_hi[2] = v[P_LAM_MAX_3];
    m.lam_project = v[P_LAM_PROJECT] >= 0.5f ? 1 : 0;
    m.fold_every = m.lam_project ? 3 : (uint8_t)MH_ADAPT_FOLD_EVERY;
    m.fric = v[P_FRIC];
    m.fric_band_r = v[P_FRIC_DEADBAND] * m.r;
    m.tau_max = v[P_TAU_MAX];
    /* the estimator sums the rotations at two headings (the chord): the 1/2 of their mean is here */
    float dpt, dpt_lo;
    model_dist_per_tick(v[P_R_WHEEL], v[P_ENC_CPR], &dpt, &dpt_lo);
    m.dist_half_per_tick = 0.5f * dpt;
    m.dist_half_per_tick_lo = 0.5f * dpt_lo;
    /* one rounding from near-exact (no scale bias); otherwise what the divide path computes */
    m.vel_half_per_tick = m.period_exact ? m.dist_half_per_tick * rate : m.dist_half_per_tick / m.dt;
    m.r_quarter = 0.25f * m.r;
    m.r_over_4l = m.r / (4.0f * m.lever);
    m.fric_r = m.r * m.fric;
    m.guard_dist = v[P_GUARD_DIST];
    m.guard_gain = v[P_GUARD_GAIN];
    m.guard_back0 = m.guard_gain * m.guard_dist;
    m.guard_gain_mm = m.guard_gain * 0.001f;
    /* the guard's distance test as an integer compare: the same float test, solved once */
    uint32_t lim = (uint32_t)(m.guard_dist * 1000.0f);
    lim = lim > 3 ? lim - 3 : 0;
    while (lim < 65535UL && (float)lim * 0.001f < m.guard_dist) ++lim;
    m.guard_mm_limit = (uint16_t)lim;
    m.range_timeout_us = (uint32_t)(v[P_RANGE_TIMEOUT] * 1.0e6f);
    m.telem_div = (uint16_t)v[P_TELEM_DIV];
    m.link_loss_n = (uint16_t)v[P_LINK_LOSS_N];
    m.loss_span_us = (uint32_t)m.link_loss_n * m.period_us;
    m.adaptive = v[P_CTRL_MODE] >= 0.5f ? 1 : 0;
    const float r_u = v[P_MOTOR_R] * MOTOR_U_PER_V;
    m.mot_k_ir_drive = r_u / (v[P_GEAR_EFF] * v[P_MOTOR_KT]);
    m.mot_k_ir_back = r_u * v[P_GEAR_EFF] / v[P_MOTOR_KT];
    const float ir_lim = r_u * v[P_DRV_ILIM];
    m.mot_ir_lim = ir_lim < (float)MOTOR_IR_MAX ? (int32_t)ir_lim : MOTOR_IR_MAX;
    m.mot_ir_lim_f = (float)m.mot_ir_lim;
    m.mot_vdrop_u = (int32_t)(v[P_DRV_VDROP] * MOTOR_U_PER_V + 0.5f);
    const float rr = v[P_DRV_RDROP] / v[P_MOTOR_R] * 65536.0f + 0.5f;
    m.mot_rr_q16 = rr < (float)MOTOR_RR_Q16_MAX ? (uint32_t)rr : MOTOR_RR_Q16_MAX;
    m.mot_ke_q4_s = v[P_MOTOR_KE] * 6.283185307179586f / v[P_ENC_CPR] * MOTOR_U_PER_V * 16.0f;
    const float ke = m.mot_ke_q4_s / m.dt + 0.5f;
    m.mot_ke_q4 = ke < (float)MOTOR_KE_Q4_MAX ? (int32_t)ke : MOTOR_KE_Q4_MAX;
    /* heading filter in heading LSB: a gyro LSB is (pi/180)/GYRO_LSB_PER_DPS rad/s, a heading LSB
     * 2 pi / HEADING_LSB_PER_TURN rad */
    const float tau = v[P_HEAD_TAU];
    const float lsb_per_gyro = (float)MH_HEADING_LSB_PER_TURN / (360.0f * MH_GYRO_LSB_PER_DPS);
    m.head_fused = (tau > 0.0f || v[P_HEAD_LATENCY] > 0.0f) ? 1 : 0;
    m.head_keep = tau / (tau + m.dt);
    m.head_keep_c = m.head_keep * lsb_per_gyro;
    m.head_klat = (m.dt / (tau + m.dt)) * v[P_HEAD_LATENCY] * lsb_per_gyro;
    m.head_a = m.head_keep_c * m.dt + m.head_klat;
    m.wall_gain = v[P_WALL_GAIN];
    m.wall_on = m.wall_gain > 0.0f ? 1 : 0;
    m.wall_gate = v[P_WALL_GATE];
    m.wall_m_per_mm = v[P_RANGE_SCALE] * 0.001f;
    m.wall_inc_lsb = (int16_t)(v[P_WALL_INC] * ((float)MH_HEADING_LSB_PER_TURN / 6.28318530717959f));
    m.wall[0] = v[P_ARENA_XMAX];
    m.wall[1] = v[P_ARENA_YMAX];
    m.wall[2] = v[P_ARENA_XMIN];
    m.wall[3] = v[P_ARENA_YMIN];
}
