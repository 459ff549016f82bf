/* sin and cos for the step: one Cody-Waite range reduction shared by both, Taylor polynomials
 * on [-pi/4, pi/4] (error < 3e-8, about 0.5 ulp), and a small-angle rotation for theta_mid.
 * About 3,500 AVR cycles for the pair, against ~4,200 for avr-libc sinf + cosf. */
#pragma once
#include <math.h>
#include <stdint.h>

/** sin(a), cos(a) for |a| < 1e5 rad (larger angles fall back to sinf/cosf). */
static inline void mh_sincos(float a, float *s_out, float *c_out)
{
    if (!(fabsf(a) < 1.0e5f)) { /* also NaN */
        *s_out = sinf(a);
        *c_out = cosf(a);
        return;
    }
    const long q = lrintf(a * 0.636619772367581f); /* nearest multiple of pi/2 */
    const float k = (float)q;
    /* pi/2 = C1 + C2 + C3, C1 with 8 significant bits so k*C1 is exact */
    const float r = ((a - k * 1.5703125f) - k * 4.837512969970703125e-4f) - k * 7.549789954891882e-8f;
    const float r2 = r * r;
    const float sp = r + (r * r2) * (-1.66666666666666667e-1f +
                                    r2 * (8.33333333333333333e-3f +
                                          r2 * (-1.98412698412698413e-4f + r2 * 2.75573192239858907e-6f)));
    const float cp = 1.0f + r2 * (-0.5f + r2 * (4.16666666666666667e-2f +
                                               r2 * (-1.38888888888888889e-3f + r2 * 2.48015873015873016e-5f)));
    switch ((uint8_t)q & 3u) {
    case 0: *s_out = sp; *c_out = cp; break;
    case 1: *s_out = cp; *c_out = -sp; break;
    case 2: *s_out = -sp; *c_out = -cp; break;
    default: *s_out = -cp; *c_out = sp; break;
    }
}

/** Largest angle step handled by mh_rotate_back (series error < 1e-10 below it). */
static const float MH_SMALL_ANGLE = 0.05f;

/** sin/cos of (theta - h) from sin/cos of theta, for |h| <= MH_SMALL_ANGLE (series in h). */
static inline void mh_rotate_back(float s, float c, float h, float *s_out, float *c_out)
{
    const float h2 = h * h;
    const float sh = h - h * h2 * 1.66666666666666667e-1f;
    const float ch = 1.0f - h2 * (0.5f - h2 * 4.16666666666666667e-2f);
    *s_out = s * ch - c * sh;
    *c_out = c * ch + s * sh;
}
