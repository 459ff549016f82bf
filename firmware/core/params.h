/* Run-time parameters: values in RAM, names/defaults/ranges from the generated ROM table,
 * and the derived model constants every stage needs (recomputed on each change). */
#pragma once
#include <stdint.h>
#include "mathf.h"
#include "params_gen.h"

/* the inverse motor model's fixed point (motor.cpp): voltages in 1/16 mV, bounded so no product overflows */
static const int32_t MOTOR_U_PER_MV = 16;
static const float MOTOR_U_PER_V = 16000.0f;
static const int32_t MOTOR_IR_MAX = 2097151;      /* 2^21 - 1 MOTOR_U = 131 V: any more is full duty anyway */
static const uint32_t MOTOR_RR_Q16_MAX = 262143;  /* DRV_RDROP <= 4 MOTOR_R */
static const int32_t MOTOR_KE_Q4_MAX = 500000;    /* back-EMF up to 1.95 V per encoder tick per interval */

/** Current value of every parameter, indexed by ParamIndex. */
struct Params {
    float value[MH_PARAM_COUNT];
};

/** Constants derived from Params (so the step does no divisions or trig for them). */
struct Model {
    float dt;          /* nominal interval: period_us * 1e-6 (= 1 / CTRL_RATE when period_exact) */
    float r;           /* wheel radius */
    float lever;       /* L = 2 d sin(pi/4 - phi) */
    float inv_4l2;     /* 1 / (4 L^2) */
    float m0, j0;      /* G0 = diag(M0, M0, J0) */
    float k_pd;        /* PD_RATIO */
    float k_s;         /* 1/beta^2 (times the gain fault scale) */
    Gain k_pd_gain, k_s_gain; /* the same two, as gains (exponent path when a power of two) */
    float dt_gamma_inv[3]; /* dt / GAMMA_i */
    float gamma_inv[3];    /* 1 / GAMMA_i (for a frame interval other than dt) */
    float lam0[3];
    float lam_lo[3], lam_hi[3]; /* Lambda_hat's physical bounds (LAM_MAX_*) */
    uint8_t lam_project;        /* LAM_PROJECT: project onto them */
    uint8_t fold_every;         /* Lambda_hat's fold period: ADAPT_FOLD_EVERY, or 3 with LAM_PROJECT (each step
                                   folds and projects one component, so each is projected every third step) */
    float fric;
    float fric_band_r; /* FRIC_DEADBAND * r: compare against J R^T vr without dividing */
    float tau_max;
    float vel_half_per_tick;  /* dist_half_per_tick * CTRL_RATE: summed ticks, chord-rotated -> world velocity */
    float dist_half_per_tick; /* r/8 * 2 pi / ENC_CPR: the same -> world displacement */
    float dist_half_per_tick_lo; /* the rest: dist_half_per_tick + it is exact to ~1e-14 */
    float r_quarter;   /* r / 4: tau_bar[0:2] -> wheel torque share */
    float r_over_4l;   /* r / (4 L): tau_bar[2] -> wheel torque share */
    float fric_r;      /* r * FRIC: friction compensation as wheel torque */
    float guard_dist, guard_gain;
    float guard_back0;   /* GUARD_GAIN * GUARD_DIST: push-back at range 0 */
    float guard_gain_mm; /* GUARD_GAIN * 0.001: push-back per mm of range */
    uint16_t guard_mm_limit; /* smallest range_mm with range_mm * 0.001f >= GUARD_DIST */
    uint32_t range_timeout_us;
    uint16_t telem_div;
    uint16_t link_loss_n;
    uint32_t period_us; /* control period in board microseconds */
    uint32_t loss_span_us; /* LINK_LOSS_N * period_us: a longer frame gap re-baselines */
    uint8_t period_exact; /* period_us * 1e-6 is exactly dt's value (1e6 / CTRL_RATE an integer) */
    uint8_t adaptive;  /* CTRL_MODE == 1 */
    /* inverse motor model (motor.h), voltages in MOTOR_U (1/16 mV) */
    float mot_k_ir_drive;  /* R / (GEAR_EFF MOTOR_KT) in MOTOR_U per N m: R I when driving */
    float mot_k_ir_back;   /* R GEAR_EFF / MOTOR_KT: R I when back-driven */
    float mot_ir_lim_f;    /* R DRV_ILIM (at most MOTOR_IR_MAX), MOTOR_U */
    int32_t mot_ir_lim;
    int32_t mot_vdrop_u;   /* DRV_VDROP, MOTOR_U */
    uint32_t mot_rr_q16;   /* DRV_RDROP / MOTOR_R, Q16 (at most MOTOR_RR_Q16_MAX) */
    int32_t mot_ke_q4;     /* MOTOR_KE 2 pi / ENC_CPR / dt: back-EMF per tick per interval, MOTOR_U, Q4 */
    float mot_ke_q4_s;     /* the same times dt (for an off-schedule interval) */
    /* sensor fusion (estimator.h, PIPELINE.md 1.7-1.8) */
    uint8_t head_fused;    /* HEAD_TAU > 0 or HEAD_LATENCY > 0: the complementary heading filter runs */
    float head_keep;       /* HEAD_TAU / (HEAD_TAU + dt): the share of the filter's offset kept per frame */
    float head_keep_c;     /* head_keep * gyro LSB -> heading LSB per second (an off-schedule frame) */
    float head_klat;       /* (1 - head_keep) HEAD_LATENCY * the same: the latency compensation */
    float head_a;          /* head_keep_c * dt + head_klat: heading LSB per gyro LSB on a frame on schedule */
    uint8_t wall_on;       /* WALL_GAIN > 0 */
    float wall_gain, wall_gate;
    float wall_m_per_mm;   /* RANGE_SCALE * 0.001: a range_mm as metres */
    int16_t wall_inc_lsb;  /* WALL_INC as heading LSB (2 pi / 65536 rad) */
    float wall[4];         /* the known walls by the quadrant of their normal: XMAX, YMAX, XMIN, YMIN */
};

enum ParamResult { PARAM_OK = 0, PARAM_UNKNOWN = 1, PARAM_OUT_OF_RANGE = 2, PARAM_NOT_INTEGER = 3 };

/** Fill every parameter with its default. */
void params_defaults(Params &p);
/** Index of the parameter whose name matches the first 16 chars of name (NUL ends it), or -1. */
int16_t params_find(const char *name);
/** Set parameter index to v after a range (and integer) check; nothing changes when rejected. */
ParamResult params_set(Params &p, int16_t index, float v);
/** Copy the parameter's 16-byte name (NUL-padded) into out; returns 0 for a bad index. */
uint8_t params_name(int16_t index, char out[MH_PARAM_NAME_LEN]);
/** Derive the model constants from the parameter values. */
void model_from_params(const Params &p, Model &m);
