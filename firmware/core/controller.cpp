/* Stage 2: Slotine-Li form of the paper's H2 / adaptive H2 law (see PIPELINE.md). */
#include "controller.h"

void adapt_reset(AdaptState &a, const Model &m)
{
    for (uint8_t i = 0; i < 3; ++i) {
        lazy_set(a.lam[i], m.lam0[i]);
        a.value[i] = lazy_value(a.lam[i]);
    }
    a.since_fold = 0;
}

void adapt_values(const AdaptState &a, float out[3])
{
    out[0] = a.value[0];
    out[1] = a.value[1];
    out[2] = a.value[2];
}

void control_heading(ControlInput &ci, float sin_theta, float cos_theta)
{
    ci.sin_theta = sin_theta;
    ci.cos_theta = cos_theta;
    ci.cms = cos_theta - sin_theta;
    ci.spc = cos_theta + sin_theta;
}

void tau_world(const float pq[2], float tau2, float sin_theta, float cos_theta, float out[3])
{
    const float b0 = f_half(pq[0] + pq[1]), b1 = f_half(pq[0] - pq[1]);
    out[0] = cos_theta * b0 - sin_theta * b1;
    out[1] = sin_theta * b0 + cos_theta * b1;
    out[2] = tau2;
}

/* In (P, Q) = (b0 + b1, b0 - b1) of body-frame components b = R^T u, a world vector u is
 * P = (c - s) u0 + (c + s) u1, Q = (c + s) u0 - (c - s) u1. Omega's rotating column
 * [-(s+c) a2 - (c-s) w v_ref2, (c-s) a2 - (s+c) w v_ref2] is there the constant-free
 * (-2 w v_ref2, -2 a2), and Omega[2][1] = -(s+c) a0 + (c-s) a1 is -Q(a_ref): so
 *   P(tau_bar) = (M0 + lam0) P(a_ref) - 2 lam1 w v_ref2 - k_s P(s)
 *   Q(tau_bar) = (M0 + lam0) Q(a_ref) - 2 lam1 a2        - k_s Q(s)
 *   tau_bar2   = (J0 + lam2) a2 - lam1 Q(a_ref) - k_s s2
 *   Omega^T s  = [a_ref[0:2] . s[0:2], -w v_ref2 P(s) - a2 Q(s) - Q(a_ref) s2, a2 s2]
 * (the body-frame dot product is (P P' + Q Q') / 2). */
void controller_tau_bar(const ControlInput &in, const float lam[3], const Model &m, ControlOutput &out)
{
    /* straight-line scalars (no arrays, inputs read once): fewer values live in memory across the
     * float calls; every float operation and its operands as in PIPELINE.md's order */
    const float *p = in.p, *v = in.v, *pr = in.pr, *vr = in.vr, *ar = in.ar;
    /* x_hi - pr is exact (Sterbenz) when they are close; the low part then keeps the error
     * exact to float32 rounding even 100 m from the origin */
    const float pe0 = (p[0] - pr[0]) + in.p_lo[0];
    const float pe1 = (p[1] - pr[1]) + in.p_lo[1];
    const float pe2 = wrap_pi(p[2] - pr[2]);
    const float ve0 = v[0] - vr[0], ve1 = v[1] - vr[1];
    const float w = v[2], ve2 = w - vr[2];
    /* k pe, k ve, ks s: exponent additions when the gains are powers of two (PD_RATIO = 1
     * and BETA = 0.5 by default), bit-identical to the multiplies */
    const Gain kg = m.k_pd_gain;
    const float kpe2 = gain_mul(kg, pe2);
    const float s0 = ve0 + gain_mul(kg, pe0);
    const float s1 = ve1 + gain_mul(kg, pe1);
    const float s2 = ve2 + kpe2;
    const float a0 = ar[0] - gain_mul(kg, ve0);
    const float a1 = ar[1] - gain_mul(kg, ve1);
    const float a2 = ar[2] - gain_mul(kg, ve2);
    out.s[0] = s0;
    out.s[1] = s1;
    out.s[2] = s2;
    const float wv = w * (vr[2] - kpe2); /* w v_ref2: only v_ref[2] enters Omega */
    const float cms = in.cms, spc = in.spc;
    const float pa = cms * a0 + spc * a1;
    const float qa = spc * a0 - cms * a1;
    const float ps = cms * s0 + spc * s1;
    const float qs = spc * s0 - cms * s1;
    const Gain ks = m.k_s_gain;
    const float m_lin = m.m0 + lam[0];
    const float lam1 = lam[1];
    out.tau_pq[0] = (m_lin * pa - f_mul_pow2(lam1 * wv, 1, 2.0f)) - gain_mul(ks, ps);
    out.tau_pq[1] = (m_lin * qa - f_mul_pow2(lam1 * a2, 1, 2.0f)) - gain_mul(ks, qs);
    out.tau2 = ((m.j0 + lam[2]) * a2 - qa * lam1) - gain_mul(ks, s2);
    if (!m.adaptive) return;
    out.grad[0] = a0 * s0 + a1 * s1;
    out.grad[1] = -(wv * ps + a2 * qs) - qa * s2;
    out.grad[2] = a2 * s2;
}

void controller_adapt(AdaptState &a, const float grad[3], const Model &m, float dt, uint8_t dt_nominal)
{
    if (!m.adaptive) return;
    if (dt_nominal) {
        lazy_add(a.lam[0], -m.dt_gamma_inv[0] * grad[0]);
        lazy_add(a.lam[1], -m.dt_gamma_inv[1] * grad[1]);
        lazy_add(a.lam[2], -m.dt_gamma_inv[2] * grad[2]);
    } else {
        for (uint8_t i = 0; i < 3; ++i) lazy_add(a.lam[i], -(dt * m.gamma_inv[i]) * grad[i]);
    }
    /* one component folded per step, on steps 0, 1, 2 of every ADAPT_FOLD_EVERY (so no step pays
     * for all three) */
    const uint8_t f = a.since_fold;
    if (f < 3) {
        /* anti-windup (LAM_PROJECT): the folded component is projected onto its physical bounds */
        LazySum &l = a.lam[f];
        lazy_fold(l);
        if (m.lam_project) {
            if (f_less(l.hi, m.lam_lo[f])) lazy_set(l, m.lam_lo[f]);
            else if (f_less(m.lam_hi[f], l.hi)) lazy_set(l, m.lam_hi[f]);
        }
    }
    a.since_fold = (uint8_t)(f + 1) >= m.fold_every ? 0 : (uint8_t)(f + 1);
    /* the values the next step reads (here, after the reply, not in the next step) */
    a.value[0] = lazy_value(a.lam[0]);
    a.value[1] = lazy_value(a.lam[1]);
    a.value[2] = lazy_value(a.lam[2]);
}
