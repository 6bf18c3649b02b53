/* Scalars of the configuration and the calibration, handled without
 * floating point in the fixed build: read from a float's bits into Q16
 * (int64), written back the same way. The float build uses plain floats.
 * Only init-time code (config.c, calib validation) uses this. */
#ifndef DHPSF_INIT_SCALAR_H
#define DHPSF_INIT_SCALAR_H
#include <stdint.h>
#include <string.h>
#include "fixmath.h"

#if DHPSF_FIXED
typedef int64_t dhpsf_real;                      /* Q16 */
#define REAL(x) ((dhpsf_real)((x) * 65536.0))   /* constants only: folded at compile time */
#define RMUL(a, b) (((a) * (b)) / 65536)
#define RDIV(a, b) (((a) * 65536) / (b))
#define RINT(i) ((dhpsf_real)(i) * 65536)
#define RCEIL(a) ((int)(((a) + 65535) / 65536))       /* a >= 0 */
/* Non-finite values read as a large negative number, so every range check fails. */
#define REAL_BAD (-((dhpsf_real)1 << 60))
static inline dhpsf_real real_get(float f)
{
    uint32_t b;
    int e, sh;
    int64_t m;
    memcpy(&b, &f, sizeof b);
    e = (int)((b >> 23) & 0xffu);
    if (e == 255) return REAL_BAD;
    if (e == 0 && (b & 0x7fffffu) == 0) return 0;
    if (e == 0) e = 1;                                   /* subnormal: tiny, not zero */
    m = (int64_t)((b & 0x7fffffu) | (e > 1 || (b >> 23 & 0xffu) ? 0x800000u : 0u));
    sh = e - 127 - 23 + 16;
    if (sh > 30) return (b >> 31) ? REAL_BAD : ((dhpsf_real)1 << 60);
    m = sh >= 0 ? m * ((int64_t)1 << sh) : (sh > -40 ? (m + ((int64_t)1 << (-sh - 1))) >> (-sh) : 0);
    if (m == 0) m = 1;    /* below one Q16 step but not zero: keep its sign for "> 0" checks */
    return (b >> 31) ? -m : m;
}
/* An integer that orders like the float itself (exact: for strict
 * monotonicity, where Q16 would merge neighbours). */
typedef int64_t dhpsf_order;
static inline dhpsf_order real_order(float f)
{
    uint32_t b;
    memcpy(&b, &f, sizeof b);
    return (b >> 31) ? -(int64_t)(b & 0x7fffffffu) : (int64_t)b;
}
static inline float real_put(dhpsf_real r)
{
    uint32_t b = dhpsf_q_to_f32bits(r, 16);
    float f;
    memcpy(&f, &b, sizeof f);
    return f;
}
static inline int real_finite(float f)
{
    uint32_t b;
    memcpy(&b, &f, sizeof b);
    return ((b >> 23) & 0xffu) != 255u;
}
static inline int real_is_zero(float f)
{
    uint32_t b;
    memcpy(&b, &f, sizeof b);
    return (b & 0x7fffffffu) == 0;
}
#else
#include <math.h>
typedef float dhpsf_real;
#define REAL(x) ((float)(x))
#define RMUL(a, b) ((a) * (b))
#define RDIV(a, b) ((a) / (b))
#define RINT(i) ((float)(i))
#define RCEIL(a) ((int)ceilf(a))
static inline float real_get(float f) { return f; }
typedef float dhpsf_order;
static inline float real_order(float f) { return f; }
static inline float real_put(float r) { return r; }
static inline int real_finite(float f) { return f == f && f - f == 0.0f; }
static inline int real_is_zero(float f) { return f == 0.0f; }
#endif
#endif
