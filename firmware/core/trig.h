/* sin and cos for the step: one range reduction shared by both, minimax polynomials on
 * [-pi/4, pi/4] (error < 1 ulp in float32), a reduction by integer compares for the IMU
 * heading, and a small-angle rotation for theta_mid. The pair costs 3,234 AVR cycles at
 * |a| <= pi/4 (bench/stage_cycles.py "sincos"), against 4,226 for the former Taylor/lrintf pair. */
#pragma once
#include <math.h>
#include <stdint.h>
#include "mathf.h"
#include "trig_table.h"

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

/** sin and cos of a heading sample, lsb * 1e-4 rad taken exactly (not its float32 rounding):
 *  lsb = q * 15708 + m (q quarter turns, |m| <= 7854, integer steps), |m| = 256 k + d with the
 *  nearest knot of MH_HEADING_SINCOS (|d| <= 128 LSB), then the angle sum with a short series
 *  on b = d * 1e-4 +- q (1.5708 - pi/2) (|b| < 0.0129: the dropped terms are below 1e-9; k = 0
 *  is sin = b exactly, so small angles keep their relative precision).
 *  About 14 float operations against ~19 for a polynomial pair with its reduction.
 *  Only valid for HEADING_RAD_PER_LSB = 1e-4 (static_assert at the caller). */
static inline void mh_sincos_heading(int16_t lsb, float *s_out, float *c_out)
{
    static const float QUARTER_EXCESS = 3.67320510341e-6f; /* 15708e-4 - pi/2 */
    static const int16_t EIGHTH = MH_HEADING_QUARTER_LSB / 2;
    int16_t m = lsb;
    int8_t q = 0;
    while (m < -EIGHTH) {
        m = (int16_t)(m + MH_HEADING_QUARTER_LSB);
        --q;
    }
    while (m >= EIGHTH) {
        m = (int16_t)(m - MH_HEADING_QUARTER_LSB);
        ++q;
    }
    const uint8_t negative = m < 0;
    const int16_t m_abs = negative ? (int16_t)-m : m;
    const uint8_t k = (uint8_t)((uint16_t)(m_abs + MH_HEADING_KNOT_LSB / 2) >> 8);
    SinCosKnot knot;
    rom_copy(&knot, &MH_HEADING_SINCOS[k], sizeof knot);
    float b = (float)(int16_t)(m_abs - (int16_t)(k * MH_HEADING_KNOT_LSB)) * 1.0e-4f;
    if (q != 0) { /* the angle is m * 1e-4 + q QUARTER_EXCESS; b is the part beyond |m|'s knot */
        const float e = (float)q * QUARTER_EXCESS;
        b = negative ? b - e : b + e;
    }
    const float b2 = b * b;
    const float sb = b - b * (b2 * 1.66666666666666667e-1f);
    const float cb = 1.0f - f_half(b2);
    float sp = knot.s * cb + knot.c * sb;
    const float cp = knot.c * cb - knot.s * sb;
    if (negative) sp = -sp;
    mh_quadrant((uint8_t)q, sp, cp, s_out, c_out);
}

/** Largest angle step handled by mh_rotate_back (series error < 1e-10 below it). */
static const float MH_SMALL_ANGLE = 0.05f;

/** sin/cos of (theta - h) from s = sin(theta), c = cos(theta), for |h| <= MH_SMALL_ANGLE; below
 *  2^-6 rad the h^4/24 term of cos h (< 2.5e-9, under 1/40 ulp of 1) is dropped. */
static inline void mh_rotate_back(float s, float c, float h, float *s_out, float *c_out)
{
    const float h2 = h * h;
    const float sh = h - h * h2 * 1.66666666666666667e-1f;
    const float ch = (f_bits(h) & F_ABS) < 0x3C800000UL /* 2^-6 */
                         ? 1.0f - f_half(h2)
                         : 1.0f - h2 * (0.5f - h2 * 4.16666666666666667e-2f);
    *s_out = s * ch - c * sh;
    *c_out = c * ch + s * sh;
}
