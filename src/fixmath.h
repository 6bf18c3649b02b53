/* Integer-only elementary functions for the fixed-point build (and usable
 * from any build: nothing here touches floating point, not even to convert).
 * Q notation: Qn = value · 2^n in a signed integer. Binary angles: uint32,
 * 2^32 = one full turn. */
#ifndef DHPSF_FIXMATH_H
#define DHPSF_FIXMATH_H
#include <stdint.h>

/* Leading zeros of a non-zero value. */
int dhpsf_clz64(uint64_t x);

/* log2(x) in Q24 for x >= 1 (0 for x = 0); |error| < 1e-7 (one Q24 step is
 * 6e-8; 8.6e-8 measured, tests/unit/test_fixmath.c): exponent by CLZ,
 * mantissa by a 64-segment quadratic table. */
int32_t dhpsf_log2_q24(uint64_t x);

/* 2^(-t) in Q30 for t in Q16, t >= 0; error < 4e-9 relative. */
int32_t dhpsf_exp2_neg_q30(uint32_t t_q16);

/* CORDIC, 30 iterations. atan2(y, x) as a binary angle (0 for 0,0);
 * |error| < 2 binary-angle units ·2^2 (~2e-8 turn). Inputs any int32. */
uint32_t dhpsf_atan2_bam(int32_t y, int32_t x);

/* cos and sin of a binary angle in Q30, |error| < 4e-9. */
void dhpsf_sincos_q30(uint32_t angle, int32_t *c, int32_t *s);

/* 1/den for den in [1, 2^31]: returns y in Q30 and *k with
 * 1/den = y · 2^k / 2^62 (y in (2^30, 2^31]), relative error < 2^-28.
 * A linear seed (48/17 − 32/17·x) and three Newton steps (4, 8, 16, 30
 * bits): multiplies only, where a 64-bit division would cost a library call
 * on 32-bit ARM (__aeabi_ldivmod) and tens of cycles elsewhere. Inline: it
 * runs once per spectrum sample in the Wiener gain. */
static inline uint32_t dhpsf_recip_q30(uint32_t den, int *k)
{
    int sh = 0, i;
    uint64_t x, y;
#if defined(__GNUC__) || defined(__clang__)
    sh = __builtin_clz(den);
#else
    while (!(den << sh & 0x80000000u)) sh++;
#endif
    x = (uint64_t)den << sh;                          /* x·2^-32 in [1/2, 1) */
    y = 3031741621u - ((2021161080u * x) >> 32);      /* ≈ 1/x, Q30 */
    for (i = 0; i < 3; i++) {
        const uint64_t xy = (x * y) >> 32;            /* Q30, about 1 */
        y = (y * (((uint64_t)2 << 30) - xy)) >> 30;
    }
    *k = sh;
    return (uint32_t)y;
}

/* floor(sqrt(x)). */
uint32_t dhpsf_isqrt64(uint64_t x);

/* Float bits <-> fixed point, integer operations only.
 * q_to_f32bits: v · 2^-frac as IEEE-754 single bits, rounded to nearest.
 * f32bits_to_q: the IEEE single with these bits · 2^frac, rounded, saturated
 * to int32 (NaN -> 0; *ok = 0 for NaN/inf/out of range, else 1). */
uint32_t dhpsf_q_to_f32bits(int64_t v, int frac);
int32_t dhpsf_f32bits_to_q(uint32_t bits, int frac, int *ok);

/* Saturating conversions and arithmetic. */
static inline int32_t dhpsf_sat32(int64_t v)
{
    return v > INT32_MAX ? INT32_MAX : (v < INT32_MIN ? INT32_MIN : (int32_t)v);
}
/* Arithmetic right shift with rounding to nearest (sh may be <= 0: left shift). */
static inline int64_t dhpsf_shr_round(int64_t v, int sh)
{
    if (sh <= 0) return v * ((int64_t)1 << (-sh));
    return (v + ((int64_t)1 << (sh - 1))) >> sh;
}
#endif
