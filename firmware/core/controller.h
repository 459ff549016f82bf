/* Stage 2 (PIPELINE.md): H2 / AH2 generalized force tau_bar and the adaptation law. */
#pragma once
#include "mathf.h"
#include "params.h"

/** Adaptation steps between folds of each compensated sum's low part (>= 3). */
static const uint8_t ADAPT_FOLD_EVERY = MH_ADAPT_FOLD_EVERY; /* params.toml [constants] */

/** The adaptive estimate Lambda_hat = [m_p, m_p l, I_p + 2 m_p l^2], compensated sums. */
struct AdaptState {
    LazySum lam[3];
    float value[3];     /* lam[i] rounded to float32 (lazy_value), solved when lam changes: the step reads it */
    uint8_t since_fold; /* step within the fold period: component i folds on step i */
};

/** Inputs of one controller evaluation (pose/velocity estimate and the reference). */
struct ControlInput {
    const float *p, *v, *pr, *vr, *ar;  /* each [3] */
    float p_lo[2];                      /* low parts of x, y: the position is p[0:2] + p_lo */
    float sin_theta, cos_theta;         /* of p[2] */
    float cms, spc;                     /* cos - sin, cos + sin: the (P, Q) coordinates' rotation */
};

/** The controller's results. tau_bar[0:2] is held as (P, Q) = (b0 + b1, b0 - b1) of its body-frame
 *  components b = R(theta)^T tau_bar[0:2]: the coordinates of the wheel pattern, where the regressor's
 *  rotating column is constant (PIPELINE.md stage 2, firmware note). */
struct ControlOutput {
    float tau_pq[2];
    float tau2;     /* tau_bar[2] */
    float s[3];     /* sliding variable, world frame */
    float grad[3];  /* Omega^T s, for the adaptation step (AH2 only) */
};

/** cos - sin and cos + sin of the heading into ci (what the (P, Q) coordinates need). */
void control_heading(ControlInput &ci, float sin_theta, float cos_theta);
/** Lambda_hat = LAM0 (HIL_RESET, change of CTRL_MODE or LAM0_*). */
void adapt_reset(AdaptState &a, const Model &m);
/** Current Lambda_hat values into out[3] (a copy of a.value). */
void adapt_values(const AdaptState &a, float out[3]);
/** tau_bar = G0 a_ref + Omega Lambda_hat - (1/beta^2) s, with Lambda_hat = lam[3]. */
void controller_tau_bar(const ControlInput &in, const float lam[3], const Model &m, ControlOutput &out);
/** AH2 step: Lambda_hat += dt * (-(Gamma^-1) Omega^T s) (no-op in H2 mode); dt is the frame
 *  interval, dt_nominal says it equals Model.dt (then the precomputed dt / GAMMA_i are used). */
void controller_adapt(AdaptState &a, const float grad[3], const Model &m, float dt, uint8_t dt_nominal);
/** tau_bar in the world frame from its (P, Q) form (for telemetry and the C API, not the step). */
void tau_world(const float pq[2], float tau2, float sin_theta, float cos_theta, float out[3]);
