/* Cheap, accurate-enough elementary functions for the hot loops. */
#ifndef DHPSF_FASTMATH_H
#define DHPSF_FASTMATH_H
#include <stdint.h>
#include <string.h>

/* Natural log for x > 0 (finite, normal), |error| < 3e-7 absolute: the
 * cepstrum takes one log per frequency sample, and libm's logf costs about
 * as much as the FFT itself. Exponent split, mantissa folded into
 * [sqrt(1/2), sqrt(2)), then 2·atanh(t) series to t^7. */
static inline float dhpsf_fast_logf(float x)
{
    uint32_t b;
    float mnt, t, t2;
    int e;
    memcpy(&b, &x, sizeof b);
    e = (int)((b >> 23) & 0xffu) - 127;
    b = (b & 0x7fffffu) | 0x3f800000u;
    memcpy(&mnt, &b, sizeof mnt);
    if (mnt > 1.41421356f) { mnt *= 0.5f; e++; }
    t = (mnt - 1.0f) / (mnt + 1.0f);
    t2 = t * t;
    return (float)e * 0.69314718f +
           2.0f * t * (1.0f + t2 * (0.33333333f + t2 * (0.2f + t2 * 0.14285714f)));
}
#endif
