/* Small float32 helpers shared by the stages: angle wrap, finiteness, compensated sum. */
#pragma once
#include <math.h>
#include <stdint.h>
#include <string.h>

static const float MH_PI = 3.14159265358979f;
static const float MH_TWO_PI = 6.28318530717959f;
static const float MH_INV_TWO_PI = 0.159154943091895f;

static const float MH_TWO_PI_LO = -1.7484555e-7f; /* 2 pi - MH_TWO_PI: 2 pi = MH_TWO_PI + MH_TWO_PI_LO */

/** IEEE-754 bits of a float (comparisons on bits cost ~10 AVR cycles, float compares ~60-100). */
static inline uint32_t f_bits(float x)
{
    uint32_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

/** The float whose IEEE-754 bits are u. */
static inline float f_from_bits(uint32_t u)
{
    float x;
    memcpy(&x, &u, sizeof x);
    return x;
}
static const uint32_t F_SIGN = 0x80000000UL;
static const uint32_t F_ABS = 0x7FFFFFFFUL;
static const uint32_t F_INF = 0x7F800000UL;

/** x > 0 on the bits (+inf included, NaN not), as the float compare. */
static inline bool f_positive(float x) { return f_bits(x) - 1UL < F_INF; }

static const uint32_t MH_PI_BITS = 0x40490FDBUL; /* f_bits(MH_PI) */

/** Wrap an angle to (-pi, pi], with 2 pi as a two-part constant: for one turn a - MH_TWO_PI is
 *  exact (Sterbenz), so a wrap adds no 1.7e-7 rad bias (the float32 error of 2 pi) to an
 *  unwrapped heading that keeps it from then on. */
static inline float wrap_pi(float a)
{
    /* fast path on the bits: |a| < pi, or a == pi (NaN and the rest take the general path) */
    const uint32_t u = f_bits(a);
    if ((u & F_ABS) < MH_PI_BITS || u == MH_PI_BITS) return a;
    const float n = ceilf((a - MH_PI) * MH_INV_TWO_PI);
    return (a - n * MH_TWO_PI) - n * MH_TWO_PI_LO;
}

/** True when x is neither NaN nor infinite (valid without -ffast-math). */
static inline bool is_finite(float x) { return (f_bits(x) & F_INF) != F_INF; }

/** a < b for finite a, b by their bits (~20 cycles against ~60 for the float compare); -0 < +0 here. */
static inline bool f_less(float a, float b)
{
    const uint32_t ua = f_bits(a), ub = f_bits(b);
    const int32_t ka = (int32_t)(ua & 0x80000000UL ? ~ua : ua | 0x80000000UL);
    const int32_t kb = (int32_t)(ub & 0x80000000UL ? ~ub : ub | 0x80000000UL);
    return (uint32_t)ka < (uint32_t)kb;
}

/** Compensated sum with a lazy fold: addends go into lo with one plain add (lo stays small: a
 *  few addends), and every few adds lo is folded into hi by an exact Fast2Sum. The value hi + lo
 *  is one rounding of a near-exact total: as exact as a Kahan sum, for 1 add a step instead of 4
 *  (and 1 to read it). */
struct LazySum {
    float hi;
    float lo;
};

static inline void lazy_set(LazySum &k, float v)
{
    k.hi = v;
    k.lo = 0.0f;
}

static inline void lazy_add(LazySum &k, float v) { k.lo += v; }

/** hi + lo rounded to float32. */
static inline float lazy_value(const LazySum &k) { return k.hi + k.lo; }

/** hi + lo = (hi + lo) exactly, with hi the rounded sum and lo its error (Fast2Sum: exact while
 *  |hi| >= |lo| or hi == 0; lo holds a few small addends, hi the estimate). */
static inline void lazy_fold(LazySum &k)
{
    const float t = k.hi + k.lo;
    k.lo = k.lo - (t - k.hi);
    k.hi = t;
}

/** The top two bytes of a float's bits without the sign: the exponent field times 128 plus the top
 *  7 mantissa bits (a range of exponents is a range of this value). */
static inline uint16_t f_top_abs(uint32_t u) { return (uint16_t)(u >> 16) & 0x7FFFU; }

/** x * 2^e, exact, by adding e to the exponent field (~15 AVR cycles against ~110 for a float
 *  multiply); zero, subnormal, inf/NaN and an exponent leaving the normal range go through
 *  x * factor (factor == 2^e), so the result always equals x * factor. */
static inline float f_mul_pow2(float x, int8_t e, float factor)
{
    const uint32_t u = f_bits(x);
    /* exponent field ex in [1, 254] with ex + e in [1, 254] */
    const uint16_t lo = (uint16_t)((e < 0 ? 1 - e : 1) * 128), hi = (uint16_t)((e > 0 ? 254 - e : 254) * 128 + 127);
    if ((uint16_t)(f_top_abs(u) - lo) > (uint16_t)(hi - lo)) return x * factor;
    return f_from_bits(u + ((uint32_t)(uint16_t)((int16_t)e * 128) << 16)); /* e << 23, two's complement */
}

/** A run-time gain: multiplying by it takes the exponent path when it is a power of two, with the
 *  range test and the exponent change solved when the gain is set (the step does a subtract, a
 *  compare and an add on the bits). */
struct Gain {
    float factor;
    uint32_t add;     /* exp << 23 (two's complement): added to x's bits */
    uint16_t top_lo;  /* f_top_abs(x) of the x that may take the exponent path: top_lo .. top_lo + top_span */
    uint16_t top_span;
    uint8_t pow2;     /* factor == 2^exp */
};

/** Gain of value g (checks whether g is an exact power of two). */
static inline Gain gain_of(float g)
{
    Gain out;
    out.factor = g;
    int e = 0;
    const float mant = frexpf(g, &e); /* g = mant 2^e, mant in [0.5, 1) */
    out.pow2 = (mant == 0.5f && e - 1 >= -100 && e - 1 <= 100) ? 1 : 0;
    const int exp = out.pow2 ? e - 1 : 0;
    /* normal x whose exponent stays normal: ex in [1, 254] and ex + exp in [1, 254] */
    const int lo = exp < 0 ? 1 - exp : 1, hi = exp > 0 ? 254 - exp : 254;
    out.add = (uint32_t)(uint16_t)(exp * 128) << 16;
    out.top_lo = (uint16_t)(lo * 128);
    out.top_span = (uint16_t)((hi - lo) * 128 + 127);
    return out;
}

/** g * x, bit-identical to the float multiply. */
static inline float gain_mul(const Gain &g, float x)
{
    if (g.pow2) {
        const uint32_t u = f_bits(x);
        if ((uint16_t)(f_top_abs(u) - g.top_lo) <= g.top_span) return f_from_bits(u + g.add);
    }
    return g.factor * x;
}

/** 0.5 x, exact. */
static inline float f_half(float x) { return f_mul_pow2(x, -1, 0.5f); }
