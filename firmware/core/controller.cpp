/* Stage 2: Slotine-Li form of the paper's H2 / adaptive H2 law (see PIPELINE.md). */
#include "controller.h"

void adapt_reset(AdaptState &a, const Model &m)
{
    for (uint8_t i = 0; i < 3; ++i) lazy_set(a.lam[i], m.lam0[i]);
    a.since_fold = 0;
}

void adapt_values(const AdaptState &a, float out[3])
{
    for (uint8_t i = 0; i < 3; ++i) out[i] = lazy_value(a.lam[i]);
}

void controller_tau_bar(const ControlInput &in, const float lam[3], const Model &m, ControlOutput &out)
{
    float pe[3], ve[3], kpe[3], aref[3];
    /* x_hi - pr is exact (Sterbenz) when they are close; the low part then keeps the error
     * exact to float32 rounding even 100 m from the origin */
    pe[0] = (in.p[0] - in.pr[0]) + in.p_lo[0];
    pe[1] = (in.p[1] - in.pr[1]) + in.p_lo[1];
    pe[2] = wrap_pi(in.p[2] - in.pr[2]);
    for (uint8_t i = 0; i < 3; ++i) ve[i] = in.v[i] - in.vr[i];
    /* k pe, k ve, ks s: exponent additions when the gains are powers of two (PD_RATIO = 1
     * and BETA = 0.5 by default), bit-identical to the multiplies */
    const Gain &kg = m.k_pd_gain;
    for (uint8_t i = 0; i < 3; ++i) {
        kpe[i] = gain_mul(kg, pe[i]);
        out.s[i] = ve[i] + kpe[i];
        aref[i] = in.ar[i] - gain_mul(kg, ve[i]);
    }
    const float vref2 = in.vr[2] - kpe[2]; /* only v_ref[2] = vr[2] - k pe[2] enters Omega */
    const float sn = in.sin_theta, cs = in.cos_theta;
    const float spc = sn + cs, cms = cs - sn;
    const float w = in.v[2];
    const float wv = w * vref2;
    float (*om)[3] = out.omega;
    om[0][0] = aref[0];
    om[0][1] = -spc * aref[2] - cms * wv;
    om[0][2] = 0.0f;
    om[1][0] = aref[1];
    om[1][1] = cms * aref[2] - spc * wv;
    om[1][2] = 0.0f;
    om[2][0] = 0.0f;
    om[2][1] = -spc * aref[0] + cms * aref[1];
    om[2][2] = aref[2];

    /* Omega's first column / last entry repeat a_ref: (G0 + diag(lam0, lam0, lam2)) a_ref */
    const Gain &ks = m.k_s_gain;
    const float m_lin = m.m0 + lam[0];
    out.tau_bar[0] = (m_lin * aref[0] + om[0][1] * lam[1]) - gain_mul(ks, out.s[0]);
    out.tau_bar[1] = (m_lin * aref[1] + om[1][1] * lam[1]) - gain_mul(ks, out.s[1]);
    out.tau_bar[2] = ((m.j0 + lam[2]) * aref[2] + om[2][1] * lam[1]) - gain_mul(ks, out.s[2]);
}

void controller_adapt(AdaptState &a, const ControlOutput &out, const Model &m, float dt, uint8_t dt_nominal)
{
    if (!m.adaptive) return;
    const float (*om)[3] = out.omega;
    const float *s = out.s;
    const float g0 = om[0][0] * s[0] + om[1][0] * s[1];
    const float g1 = om[0][1] * s[0] + om[1][1] * s[1] + om[2][1] * s[2];
    const float g2 = om[2][2] * s[2];
    float k[3];
    for (uint8_t i = 0; i < 3; ++i) k[i] = dt_nominal ? m.dt_gamma_inv[i] : dt * m.gamma_inv[i];
    lazy_add(a.lam[0], -k[0] * g0);
    lazy_add(a.lam[1], -k[1] * g1);
    lazy_add(a.lam[2], -k[2] * g2);
    /* one component folded per step, on steps 0, 1, 2 of every ADAPT_FOLD_EVERY (so no step pays
     * for all three) */
    if (a.since_fold < 3) lazy_fold(a.lam[a.since_fold]);
    if (++a.since_fold >= ADAPT_FOLD_EVERY) a.since_fold = 0;
}
