/* sin and cos for the step: one range reduction shared by both, minimax polynomials on
 * [-pi/4, pi/4] (error < 1 ulp in float32), a reduction by integer compares for the IMU
 * heading, and a small-angle rotation for theta_mid. The pair costs 3,234 AVR cycles at
 * |a| <= pi/4 (bench/stage_cycles.py "sincos"), against 4,226 for the former Taylor/lrintf pair. */
#pragma once
#include <math.h>
#include <stdint.h>

/** sin(r), cos(r) for |r| <= pi/4 (+2 %): degree-7/8 minimax polynomials, < 1 ulp. */
static inline void mh_sincos_reduced(float r, float *s_out, float *c_out)
{
    const float z = r * r;
    *s_out = r + ((-1.950218287e-4f * z + 8.332064254e-3f) * z - 1.666665309e-1f) * z * r;
    *c_out = (1.0f - 0.5f * z) + ((2.441814902e-5f * z - 1.388718490e-3f) * z + 4.166664299e-2f) * (z * z);
}

/** Rotate (sin r, cos r) by q quarter turns: sin/cos of r + q pi/2. */
static inline void mh_quadrant(uint8_t q, float sp, float cp, float *s_out, float *c_out)
{
    switch (q & 3u) {
    case 0: *s_out = sp; *c_out = cp; break;
    case 1: *s_out = cp; *c_out = -sp; break;
    case 2: *s_out = -sp; *c_out = -cp; break;
    default: *s_out = -cp; *c_out = sp; break;
    }
}

/** sin(a), cos(a) for |a| < 1e5 rad (larger angles fall back to sinf/cosf). */
static inline void mh_sincos(float a, float *s_out, float *c_out)
{
    if (!(fabsf(a) < 1.0e5f)) { /* also NaN */
        *s_out = sinf(a);
        *c_out = cosf(a);
        return;
    }
    float r = a;
    long q = 0;
    if (!(fabsf(a) <= 0.785398163f)) {
        q = lrintf(a * 0.636619772367581f); /* nearest multiple of pi/2 */
        const float k = (float)q;
        /* pi/2 = C1 + C2 + C3, C1 with 8 significant bits so k*C1 is exact */
        r = ((a - k * 1.5703125f) - k * 4.837512969970703125e-4f) - k * 7.549789954891882e-8f;
    }
    float sp, cp;
    mh_sincos_reduced(r, &sp, &cp);
    mh_quadrant((uint8_t)q, sp, cp, s_out, c_out);
}

/** Heading of an int16 sample (lsb) and its value hf = lsb * 1e-4 rad: sin and cos of hf with
 *  the quadrant found by integer compares (|hf| <= 3.2768 rad, so q in -2..2) and a
 *  reduction hf - q float(pi/2) that is exact (Sterbenz), then one rounding for the rest of pi/2.
 *  Only valid for HEADING_RAD_PER_LSB = 1e-4 (static_assert at the caller). */
static inline void mh_sincos_heading(int16_t lsb, float hf, float *s_out, float *c_out)
{
    static const float HALF_PI_HI = 1.57079637f;          /* float(pi/2) */
    static const float HALF_PI_LO = -4.37113900e-8f;       /* pi/2 - float(pi/2) */
    /* pi/4 = 7853.98 LSB, 3 pi/4 = 23561.9 LSB */
    int8_t q;
    float r;
    if (lsb >= -7853 && lsb <= 7853) {
        q = 0;
        r = hf;
    } else if (lsb > 0) {
        q = lsb <= 23561 ? 1 : 2;
        r = q == 1 ? (hf - HALF_PI_HI) - HALF_PI_LO : (hf - 2.0f * HALF_PI_HI) - 2.0f * HALF_PI_LO;
    } else {
        q = lsb >= -23561 ? -1 : -2;
        r = q == -1 ? (hf + HALF_PI_HI) + HALF_PI_LO : (hf + 2.0f * HALF_PI_HI) + 2.0f * HALF_PI_LO;
    }
    float sp, cp;
    mh_sincos_reduced(r, &sp, &cp);
    mh_quadrant((uint8_t)q, sp, cp, s_out, c_out);
}

/** Largest angle step handled by mh_rotate_back (series error < 1e-10 below it). */
static const float MH_SMALL_ANGLE = 0.05f;

/** sin/cos of (theta - h) from s = sin(theta), c = cos(theta), for |h| <= MH_SMALL_ANGLE. */
static inline void mh_rotate_back(float s, float c, float h, float *s_out, float *c_out)
{
    const float h2 = h * h;
    const float sh = h - h * h2 * 1.66666666666666667e-1f;
    const float ch = 1.0f - h2 * (0.5f - h2 * 4.16666666666666667e-2f);
    *s_out = s * ch - c * sh;
    *c_out = c * ch + s * sh;
}
