/* sin and cos: of the IMU heading sample by table (the step's only trig), and of a general angle
 * (mh_sincos: one range reduction shared by both, minimax polynomials on [-pi/4, pi/4], error
 * < 1 ulp in float32; for the C API's controller-only entry and parameter set-up). */
#pragma once
#include <math.h>
#include <stdint.h>
#include "mathf.h"
#include "params_gen.h"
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

/** sin and cos of a heading sample (a binary angle: HEADING_LSB_PER_TURN LSB per turn): two
 *  entries of the quarter-wave table, exact to float32 rounding, and no float operation. */
static inline void mh_sincos_heading(int16_t lsb, float *s_out, float *c_out)
{
    static_assert(MH_HEADING_LSB_PER_TURN == 65536UL, "the quadrant is the top two bits of the int16 sample");
    const uint16_t u = (uint16_t)lsb;
    const uint16_t k = u & 0x3FFFu;
    const float a = mh_quarter_sin(k);                     /* sin of the angle within the quadrant */
    const float b = mh_quarter_sin((uint16_t)(0x4000u - k)); /* its cos */
    switch (u >> 14) {
    case 0: *s_out = a; *c_out = b; break;
    case 1: *s_out = b; *c_out = -a; break;
    case 2: *s_out = -a; *c_out = -b; break;
    default: *s_out = -b; *c_out = a; break;
    }
}
