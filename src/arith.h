/* The build's arithmetic, in the manner of CELT's arch.h and KissFFT's
 * kiss_fft_scalar: the generic kernels (tile.c, cepstrum.c, wiener.c,
 * setup.c, lookup.c, rows.c, depthmap.c) are written once on these types and
 * macros; they expand to plain float operations in the float build and to
 * the fixed build's integer operations (Q formats in docs/fixed-point.md)
 * with DHPSF_FIXED. What truly differs between the two (block scaling, log
 * and power, trigonometry, the Wiener gain, Q conversion) lives in the
 * *_f32.c / *_q31.c files.
 *
 *  dhpsf_s   a sample (float; int32)                        [fft.h]
 *  dhpsf_w   a sum kept at the sample's precision in float (float; int64)
 *  dhpsf_d   a long sum (double; int64)
 *
 * The float expansions keep the operation order the float kernels always
 * had, so a macro never changes a float result; the fixed ones are the
 * integer expressions of the fixed kernels, bit for bit. */
#ifndef DHPSF_ARITH_H
#define DHPSF_ARITH_H
#include <stdint.h>
#include <string.h>
#include "fft.h"
#include "fixmath.h"

#if DHPSF_FIXED
typedef int64_t dhpsf_w;
typedef int64_t dhpsf_d;

#define S_UNDEF 0                    /* θ, p of an estimate without a peak */
#define S_MIN INT32_MIN
#define S_ONE_W ((int32_t)1 << 30)   /* a window (taper) of 1, Q30 */
#define S_FONE 65536                 /* an interpolation weight of 1, Q16 */
#define S_FHALF 32768
#define S_DEG180 (180 << 16)         /* θ Q16 degrees */
#define S_PX(i) ((int32_t)(i) * 65536)   /* i px (or lags), Q16 */
#define S_ISNR_MAX DHPSF_ISNR_MAX_Q20
#define S_ISNR_PRIOR DHPSF_ISNR_PRIOR_Q20
/* v·w (w Q30) and v·wm·wn, each product rounded down to the sample's units.
 * Windows are at most 1 (2^30), so v·wm >> 30 fits an int32: the cast keeps
 * the values and makes the second product 32×32 bits too (NEON's SMULL,
 * vectorised; a 64×32 product is not) */
#define S_WMUL(v, w) ((int32_t)(((int64_t)(v) * (w)) >> 30))
#define S_WIN(v, wm, wn) ((int32_t)(((int64_t)S_WMUL((v), (wm)) * (wn)) >> 30))
/* interpolation weights, Q16 · Q16 -> Q16 */
#define S_FMUL(a, b) (((a) * (b)) >> 16)
/* a / b for |a| <= |b|, b != 0, Q16 */
#define S_FRAC(a, b) ((int32_t)(((int64_t)(a) * 65536) / (b)))
/* a + f·(b − a), f Q16 */
#define S_LERP(a, b, f) ((int32_t)((a) + (((int64_t)((b) - (a)) * (f) + 32768) >> 16)))
/* the smoothing kernel is Q15 */
#define S_KMUL(g, a) ((int64_t)(g) * (a))
#define S_KROUND(s) ((int32_t)(((s) + 16384) >> 15))
/* 1.4826·MAD */
#define S_SPREAD(mad) (((int64_t)(mad) * 14826) / 10000)
#define S_CONF(best, rival, spread) dhpsf_sat32((((int64_t)(best) - (rival)) * 65536) / (spread))
/* a lag sum over a weight sum, in Q16 lags; an integer lag in Q16 */
#define S_DIV_PX(a, w) ((int32_t)(((a) * 65536) / (w)))
#define S_LAG2(i) ((int32_t)(i) * 65536)
/* 1 / Σ window (Q30 sums) in Q29 */
#define S_RECIP_W(sum) ((int32_t)(((int64_t)1 << 59) / ((sum) > 0 ? (sum) : 1)))
/* input samples into the ring (ring_shift: 16 for 8-bit, 8 for 16-bit) */
#define S_IN_U8(v) ((int32_t)(v) << 16)
#define S_IN_U16(v) ((int32_t)(v) << 8)
#define S_ROW_ADD(a, v) dhpsf_sat32((int64_t)(a) + (v))
#define S_LOG_INF INT32_MAX           /* a log-power threshold never passed */
#define S_MID(a, b) ((int32_t)(((int64_t)(a) + (b)) / 2))

static inline int32_t s_abs_diff(int32_t a, int32_t b)
{
    int64_t d = (int64_t)a - b;
    return dhpsf_sat32(d < 0 ? -d : d);
}
static inline int64_t s_dabs(int64_t v) { return v < 0 ? -v : v; }
/* A float of the configuration or the calibration in Q16, from its bits. */
static inline int32_t s_q(float v, int frac)
{
    uint32_t b;
    memcpy(&b, &v, sizeof b);
    return dhpsf_f32bits_to_q(b, frac, NULL);
}
#define S_CFG_PX(v) s_q((v), 16)
#define S_CFG_Q16(v) s_q((v), 16)
/* ⌊g²⌋ of a Q16 length, in squared lags */
#define S_PX2_INT(g) ((int)(((int64_t)(g) * (g)) >> 32))
static inline float s_fbits(uint32_t b)
{
    float f;
    memcpy(&f, &b, sizeof f);
    return f;
}
/* |z|², exact */
typedef uint64_t dhpsf_pow;
static inline uint64_t s_power(dhpsf_cpx z)
{
    return (uint64_t)((int64_t)z.r * z.r) + (uint64_t)((int64_t)z.i * z.i);
}
/* The tile's inverse scale for the overlap-add (tile_q31.c) and one sample. */
typedef int dhpsf_oa;
#define S_OA(t, k) dhpsf_shr_round((t), (k))
/* The data region's mean: Σ I·w over Σ w (Q30 sums) in Q16. */
#define S_IM_TERM(v, wm, wn) S_WIN((v), (wm), (wn))
#define S_IM_ROW(rs, wm) (rs)
static inline int32_t s_region_mean(int64_t s, int64_t wr, int64_t wc)
{
    /* Σw_m, Σw_n < 2^41 (Q30); >> 14 each, product Q32, >> 16: Q16 */
    const int64_t wq16 = ((wr >> 14) * (wc >> 14)) >> 16;
    return wq16 > 0 ? (int32_t)((s * 65536) / wq16) : 0;
}
/* outputs: IEEE float bits built by integer operations */
static inline float s_depth_out(int64_t zs, int64_t ws) { return s_fbits(dhpsf_q_to_f32bits(zs / ws, 8)); }
static inline float s_conf_out(int64_t cs) { return s_fbits(dhpsf_q_to_f32bits(cs >> 16, 16)); }
#define S_NAN_OUT s_fbits(0x7fc00000u)
/* The error bar (sigma.c): a constant in Q16; v·k; √(a² + b² + c²) of Q16
 * values, saturating; the locus peak's angular spread, Q16 degrees, from
 * the annulus spread over the peak's curvature (both cepstrum units) at
 * half-separation p (Q16 px): 57.3°·spread/(curv·2p); σ_z (Q16 mm) of
 * σ_θ (Q16 degrees) on a table segment of dz (Q8 mm) over dθ (Q16°). */
#define S_K(x) ((int32_t)((x) * 65536.0 + 0.5))
#define S_KM(v, k) dhpsf_sat32(((int64_t)(v) * (k)) >> 16)
/* k / v, both Q16, v > 0 */
#define S_KDIV(k, v) dhpsf_sat32(((int64_t)(k) * 65536) / (v))
static inline int32_t s_hypot3(int32_t a, int32_t b, int32_t c)
{
    const uint64_t s = (uint64_t)((int64_t)a * a) + (uint64_t)((int64_t)b * b) + (uint64_t)((int64_t)c * c);
    const uint32_t r = dhpsf_isqrt64(s);
    return r > INT32_MAX ? INT32_MAX : (int32_t)r;
}
static inline int32_t s_sig_peak(int64_t spread, int64_t curv, int32_t p)
{
    int64_t ratio;
    if (curv <= 0 || p <= 0) return INT32_MAX;
    ratio = spread * 65536 / curv;
    if (ratio > INT32_MAX) return INT32_MAX;
    return dhpsf_sat32(ratio * 3754936 / (2 * (int64_t)p));
}
static inline int32_t s_sig_slope(int32_t sig, int32_t dz, int32_t dth)
{
    const int64_t a = dz < 0 ? -(int64_t)dz : dz, b = dth < 0 ? -(int64_t)dth : dth;
    if (b == 0 || sig == INT32_MAX) return INT32_MAX;
    return dhpsf_sat32((int64_t)sig * a * 256 / b);
}
/* a z (Q8 mm) difference as a σ (Q16 mm) */
#define S_Z_TO_SIG(d) dhpsf_sat32((int64_t)(d) * 256)
#define S_SIG_INF INT32_MAX
#define S_SIG_OUT(s) s_fbits(dhpsf_q_to_f32bits((s), 16))
/* the restored sample: acc · (1/Σw_y) · (1/Σw_x), both Q29, in ring units << ring_shift */
#define S_RESTORED(ctx, a, iwy, iwx) \
    s_fbits(dhpsf_q_to_f32bits(((((int64_t)(a) * (iwy)) >> 29) * (iwx)) >> 29, (ctx)->ring_shift))
#else
#include <math.h>
typedef float dhpsf_w;
typedef double dhpsf_d;

#define S_UNDEF NAN
#define S_MIN (-INFINITY)
#define S_ONE_W 1.0f
#define S_FONE 1.0f
#define S_FHALF 0.5f
#define S_DEG180 180.0f
#define S_PX(i) ((float)(i))
#define S_ISNR_MAX DHPSF_ISNR_MAX
#define S_ISNR_PRIOR (1.0f / DHPSF_SNR_PRIOR)
#define S_WMUL(v, w) ((v) * (w))
#define S_WIN(v, wm, wn) ((v) * (wm) * (wn))
#define S_FMUL(a, b) ((a) * (b))
#define S_FRAC(a, b) ((float)(a) / (float)(b))
#define S_LERP(a, b, f) ((a) + (f) * ((b) - (a)))
#define S_KMUL(g, a) ((g) * (a))
#define S_KROUND(s) (s)
#define S_SPREAD(mad) (1.4826f * (mad))
#define S_CONF(best, rival, spread) (((best) - (rival)) / (spread))
#define S_DIV_PX(a, w) ((a) / (w))
#define S_LAG2(i) ((float)(i))
#define S_RECIP_W(sum) (1.0f / (sum))
#define S_IN_U8(v) ((float)(v))
#define S_IN_U16(v) ((float)(v))
#define S_ROW_ADD(a, v) ((a) + (v))
#define S_LOG_INF 1e30f
#define S_MID(a, b) (0.5f * ((a) + (b)))
#define S_CFG_PX(v) (v)
#define S_CFG_Q16(v) ((int32_t)((v) * 65536.0f))
#define S_PX2_INT(g) ((int)((g) * (g)))

static inline float s_abs_diff(float a, float b) { return fabsf(a - b); }
static inline double s_dabs(double v) { return fabs(v); }
typedef float dhpsf_pow;
static inline float s_power(dhpsf_cpx z) { return z.r * z.r + z.i * z.i; }
typedef float dhpsf_oa;
#define S_OA(t, k) ((t) * (k))
#define S_IM_TERM(v, wm, wn) ((double)(v) * (wn))
#define S_IM_ROW(rs, wm) ((rs) * (wm))
static inline float s_region_mean(double s, double wr, double wc)
{
    return wr * wc > 0.0 ? (float)(s / (wr * wc)) : 0.0f;
}
static inline float s_depth_out(float zs, float ws) { return zs / ws; }
static inline float s_conf_out(float cs) { return cs; }
#define S_NAN_OUT NAN
#define S_K(x) ((float)(x))
#define S_KM(v, k) ((v) * (k))
#define S_KDIV(k, v) ((k) / (v))
static inline float s_hypot3(float a, float b, float c) { return sqrtf(a * a + b * b + c * c); }
static inline float s_sig_peak(float spread, float curv, float p)
{
    if (!(curv > 0.0f) || !(p > 0.0f)) return INFINITY;
    return 57.29578f * spread / (curv * 2.0f * p);
}
static inline float s_sig_slope(float sig, float dz, float dth) { return dth != 0.0f ? sig * fabsf(dz / dth) : INFINITY; }
#define S_Z_TO_SIG(d) (d)
#define S_SIG_INF INFINITY
#define S_SIG_OUT(s) (s)
#define S_RESTORED(ctx, a, iwy, iwx) ((a) * (iwy) * (iwx))
#endif
#endif
