/* Integer elementary functions (see fixmath.h). Constants were computed
 * once with Python's math module: polynomial coefficients by least squares
 * on 2001 points, CORDIC angles atan(2^-i)/(2π)·2^32, gain Π 1/√(1+2^-2i). */
#include "fixmath.h"

int dhpsf_clz64(uint64_t x)
{
    int n = 0;
    if (!(x >> 32)) { n += 32; x <<= 32; }
    if (!(x >> 48)) { n += 16; x <<= 16; }
    if (!(x >> 56)) { n += 8; x <<= 8; }
    if (!(x >> 60)) { n += 4; x <<= 4; }
    if (!(x >> 62)) { n += 2; x <<= 2; }
    if (!(x >> 63)) { n += 1; }
    return n;
}

/* log2(1 + t), t in [0, 1) Q30: c1·t + ... + c8·t^8, coefficients Q30. */
static const int32_t LOG2_POLY[8] = {
    1549074351, -774304160, 513688165, -371899225, 257815123, -145724891, 54867643, -9775295
};

int32_t dhpsf_log2_q24(uint64_t x)
{
    int e, k;
    int64_t t, acc;
    if (x == 0) return 0;
    e = 63 - dhpsf_clz64(x);                       /* integer part */
    /* mantissa bits below the leading one, as t in Q30 */
    t = (int64_t)(e >= 30 ? (x >> (e - 30)) : (x << (30 - e))) - ((int64_t)1 << 30);
    acc = LOG2_POLY[7];
    for (k = 6; k >= 0; k--) acc = ((acc * t) >> 30) + LOG2_POLY[k];
    acc = (acc * t) >> 30;                         /* log2(1+t), Q30 */
    return (int32_t)(((int64_t)e << 24) + ((acc + 32) >> 6));
}

/* 2^-t − 1, t in [0, 1) Q30: c1·t + ... + c6·t^6. */
static const int32_t EXP2_POLY[6] = { -744261006, 257939207, -59584173, 10288817, -1372013, 118259 };

int32_t dhpsf_exp2_neg_q30(uint32_t t_q16)
{
    uint32_t ip = t_q16 >> 16;
    int64_t t = (int64_t)(t_q16 & 0xffffu) << 14, acc;
    int k;
    if (ip >= 31) return 0;
    acc = EXP2_POLY[5];
    for (k = 4; k >= 0; k--) acc = ((acc * t) >> 30) + EXP2_POLY[k];
    acc = ((acc * t) >> 30) + ((int64_t)1 << 30);  /* 2^-frac, Q30 */
    return (int32_t)(acc >> ip);
}

/* atan(2^-i) as binary angles. */
static const uint32_t CORDIC_ANGLE[30] = {
    536870912u, 316933406u, 167458907u, 85004756u, 42667331u, 21354465u, 10679838u, 5340245u,
    2670163u, 1335087u, 667544u, 333772u, 166886u, 83443u, 41722u, 20861u, 10430u, 5215u,
    2608u, 1304u, 652u, 326u, 163u, 81u, 41u, 20u, 10u, 5u, 3u, 1u
};
#define CORDIC_GAIN_Q30 652032874   /* Π 1/√(1+2^-2i) */

uint32_t dhpsf_atan2_bam(int32_t y, int32_t x)
{
    int64_t xx = x, yy = y, t;
    uint32_t a = 0;
    int i;
    if (x == 0 && y == 0) return 0;
    /* rotate into the right half-plane first */
    if (xx < 0) { xx = -xx; yy = -yy; a = 0x80000000u; }
    /* scale up small vectors so the iterations keep their precision */
    while ((xx < ((int64_t)1 << 40)) && (yy < ((int64_t)1 << 40)) && (yy > -((int64_t)1 << 40))) { xx *= 2; yy *= 2; }
    for (i = 0; i < 30; i++) {
        if (yy > 0) {
            t = xx + (yy >> i); yy = yy - (xx >> i); xx = t; a += CORDIC_ANGLE[i];
        } else {
            t = xx - (yy >> i); yy = yy + (xx >> i); xx = t; a -= CORDIC_ANGLE[i];
        }
    }
    return a;
}

void dhpsf_sincos_q30(uint32_t angle, int32_t *c, int32_t *s)
{
    int64_t x = CORDIC_GAIN_Q30, y = 0, t;
    int32_t z;
    int i, flip = 0;
    /* fold into [-90°, 90°] */
    if (angle > 0x40000000u && angle < 0xc0000000u) { angle += 0x80000000u; flip = 1; }
    z = (int32_t)angle;
    for (i = 0; i < 30; i++) {
        if (z >= 0) {
            t = x - (y >> i); y = y + (x >> i); x = t; z -= (int32_t)CORDIC_ANGLE[i];
        } else {
            t = x + (y >> i); y = y - (x >> i); x = t; z += (int32_t)CORDIC_ANGLE[i];
        }
    }
    if (flip) { x = -x; y = -y; }
    *c = dhpsf_sat32(x);
    *s = dhpsf_sat32(y);
}

uint32_t dhpsf_isqrt64(uint64_t x)
{
    uint64_t r = 0, bit = (uint64_t)1 << 62;
    while (bit > x) bit >>= 2;
    while (bit) {
        if (x >= r + bit) { x -= r + bit; r = (r >> 1) + bit; } else r >>= 1;
        bit >>= 2;
    }
    return (uint32_t)r;
}

uint32_t dhpsf_q_to_f32bits(int64_t v, int frac)
{
    uint32_t sign = 0, mant;
    uint64_t u;
    int e, sh;
    if (v == 0) return 0;
    if (v < 0) { sign = 0x80000000u; u = (uint64_t)(-v); } else u = (uint64_t)v;
    e = 63 - dhpsf_clz64(u);               /* value = u·2^-frac, leading bit 2^(e-frac) */
    sh = e - 23;                           /* keep 24 significant bits */
    if (sh > 0) {
        uint64_t rem = u & (((uint64_t)1 << sh) - 1), half = (uint64_t)1 << (sh - 1);
        u >>= sh;
        if (rem > half || (rem == half && (u & 1))) u++;
        if (u >> 24) { u >>= 1; e++; }
    } else {
        u <<= -sh;
    }
    e = e - frac + 127;
    if (e >= 255) return sign | 0x7f800000u;
    if (e <= 0) return sign;               /* too small for a normal: flush to zero */
    mant = (uint32_t)u & 0x7fffffu;
    return sign | ((uint32_t)e << 23) | mant;
}

int32_t dhpsf_f32bits_to_q(uint32_t bits, int frac, int *ok)
{
    int e = (int)((bits >> 23) & 0xffu), sh;
    uint64_t m;
    int64_t v;
    if (ok) *ok = 1;
    if (e == 255) { if (ok) *ok = 0; return 0; }
    if (e == 0) return 0;                  /* zero and subnormals */
    m = (uint64_t)((bits & 0x7fffffu) | 0x800000u);
    sh = e - 127 - 23 + frac;              /* value·2^frac = m·2^sh */
    if (sh >= 40) { if (ok) *ok = 0; v = INT64_MAX / 2; }
    else if (sh >= 0) v = (int64_t)(m << sh);
    else if (sh > -64) v = (int64_t)((m + ((uint64_t)1 << (-sh - 1))) >> (-sh));
    else v = 0;
    if (v > INT32_MAX) { if (ok) *ok = 0; v = INT32_MAX; }
    return (int32_t)((bits >> 31) ? -v : v);
}

