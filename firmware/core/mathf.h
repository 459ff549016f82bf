/* Small float32 helpers shared by the stages: angle wrap, finiteness, compensated sum. */
#pragma once
#include <math.h>
#include <stdint.h>
#include <string.h>

static const float MH_PI = 3.14159265358979f;
static const float MH_TWO_PI = 6.28318530717959f;
static const float MH_INV_TWO_PI = 0.159154943091895f;

/** Wrap an angle to (-pi, pi]. */
static inline float wrap_pi(float a)
{
    if (a > -MH_PI && a <= MH_PI) return a;
    return a - MH_TWO_PI * ceilf((a - MH_PI) * MH_INV_TWO_PI);
}

/** True when x is neither NaN nor infinite (valid without -ffast-math). */
static inline bool is_finite(float x) { return (x - x) == 0.0f; }

/** Kahan compensated sum: keeps a float32 accumulator exact to ~1 ulp over many small adds. */
struct KahanSum {
    float sum;
    float comp;
};

static inline void kahan_set(KahanSum &k, float v)
{
    k.sum = v;
    k.comp = 0.0f;
}

static inline void kahan_add(KahanSum &k, float v)
{
    const float y = v - k.comp;
    const float t = k.sum + y;
    k.comp = (t - k.sum) - y;
    k.sum = t;
}

/** IEEE-754 bits of a float (comparisons on bits cost ~10 AVR cycles, float compares ~60-100). */
static inline uint32_t f_bits(float x)
{
    uint32_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

static const uint32_t F_SIGN = 0x80000000UL;
static const uint32_t F_ABS = 0x7FFFFFFFUL;
static const uint32_t F_INF = 0x7F800000UL;
