/* The float build's natural log of a power, written so that GCC and Clang
 * vectorise the loops that call it (no libm call, no branch, no table): the
 * cepstrum's log power (cepstrum_f32.c) and the Wiener filter's per-bin log
 * powers (wiener_f32.c). Portable C99: where the compiler does not
 * vectorise, it is a short scalar sequence.
 *
 * Method: x = 2^e · m with m in [√½, √2) (the exponent and mantissa taken
 * from the bits, the mantissa's offset chosen so that the split lands
 * there), s = (m − 1)/(m + 1), |s| <= 3 − 2√2 = 0.1716, and
 *   log m = 2·atanh s = 2s + 2s·z·(1/3 + z/5 + z²/7 + z³/9),   z = s²;
 * the series cut after z³/9 leaves 2·Σ_{k>=5} s^(2k+1)/(2k+1)
 * <= 2·s^11/11/(1 − s²) < 7e-10 (relative to log m: < 2e-9). e·log 2 is added as
 * e·LN2_HI (exact: LN2_HI has 16 significant bits, |e| <= 128) plus
 * e·LN2_LO folded into the small part.
 *
 * Domain: x >= 0 and finite. Inputs below FLT_MIN (zero, denormals; also
 * −0 and negative x) are taken as FLT_MIN (log = −87.34); callers add an ε >= 1e-30 anyway, so
 * every argument they pass is normal.
 *
 * Error bound, measured exhaustively over every normal float against
 * double-precision log (once, 2.1e9 inputs; tests/unit/test_logf.c repeats
 * it on every mantissa of the binades around 1 and a stride of 61 over all
 * others, with zero, denormal and ε-floored inputs):
 *   |dhpsf_logf(x) − log x| <= 1 ulp(log x) + 2e-8   (worst seen: 1 ulp + 1.83e-8)
 *   |dhpsf_logf(x) − log x| <= 2 ulp(log x)          (worst seen: 1.97 ulp, at x = 1.0039)
 * i.e. at most 3.9e-6 absolute over the whole range (|log x| <= 88.7),
 * about twice libm logf's 0.5 ulp. A ring mean and a cepstrum sample
 * (the normalised inverse transform over M·N bins) are weighted averages of
 * such logs, so their error from the log stays within the same figure. */
#ifndef DHPSF_LOGF_F32_H
#define DHPSF_LOGF_F32_H
#include <stdint.h>
#include <string.h>
#include "fft.h"

/* The loops calling it are built for AVX besides (DHPSF_AVX_SPLIT, fft.h):
 * always inlined, so that it is vectorised in either. */
#if defined(__GNUC__) || defined(__clang__)
#define DHPSF_LOGF_INLINE static inline __attribute__((always_inline))
#else
#define DHPSF_LOGF_INLINE static inline
#endif

DHPSF_LOGF_INLINE float dhpsf_logf(float x)
{
    const float LN2_HI = 0.693145751953125f;          /* 16 significant bits */
    const float LN2_LO = 1.42860682030941723212e-6f;  /* log 2 − LN2_HI */
    uint32_t b;
    int32_t e;
    float m, s, z, r, xe;
    memcpy(&b, &x, sizeof b);
    /* FLT_MIN for zero, denormals and (outside the domain) negative x */
    b = (int32_t)b > 0x00800000 ? b : 0x00800000u;
    /* offset the bits by 1 − √½ in the mantissa's units, so that the
     * exponent's field steps up where m reaches √2 */
    b += 0x3f800000u - 0x3f3504f3u;
    e = (int32_t)(b >> 23) - 127;
    b = (b & 0x007fffffu) + 0x3f3504f3u;
    memcpy(&m, &b, sizeof m);
    s = (m - 1.0f) / (m + 1.0f);
    z = s * s;
    r = z * (0.333333333f + z * (0.2f + z * (0.142857143f + z * 0.111111111f)));
    xe = (float)e;
    return xe * LN2_HI + (2.0f * s + (2.0f * s * r + xe * LN2_LO));
}
#endif
