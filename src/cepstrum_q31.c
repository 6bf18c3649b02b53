/* The fixed build's part of the cepstrum estimator (cepstrum.c):
 *  power     |F|² in uint64 (F int32)
 *  log       log2(|F|² + ε), Q24; ε = peak·2^-20
 *  cepstrum  Q24 (KissFFT's scaled inverse makes it the normalised one)
 *  kernel    Q15; θ, p, conf Q16 */
#include "internal.h"

#define LOG_FLOOR(peak) (((peak) >> 20) + 1)

/* log2(|F|² + ε), Q24, ε = peak·2^-20 */
void dhpsf_log_power(dhpsf_ctx *ctx, uint64_t peak)
{
    const uint64_t eps = LOG_FLOOR(peak);
    const int total = ctx->nh * ctx->m;
    int i;
    for (i = 0; i < total; i++) ctx->s.logp[i] = dhpsf_log2_q24(s_power(ctx->s.spec[i]) + eps);
}

/* Σ log2(|F|² + 1), Q24: the +1 only keeps a zero bin finite */
int64_t dhpsf_log_power_sum(const dhpsf_cpx *spec, int n)
{
    int64_t s = 0;
    int i;
    for (i = 0; i < n; i++) s += dhpsf_log2_q24(s_power(spec[i]) + 1);
    return s;
}

/* Σ |F|² / 2^16: at most 2^47 a bin, so 2^14 bins (a 256² tile's noise
 * band has 11 k) cannot overflow */
int64_t dhpsf_power_sum(const dhpsf_cpx *spec, int n)
{
    int64_t s = 0;
    int i;
    for (i = 0; i < n; i++) s += (int64_t)(s_power(spec[i]) >> 16);
    return s;
}

/* log2 of the mean power, Q24 (psum from dhpsf_power_sum: / 2^16) */
int64_t dhpsf_log_mean_power(int64_t psum, int n)
{
    return (int64_t)dhpsf_log2_q24((uint64_t)psum) + ((int64_t)16 << 24) - dhpsf_log2_q24((uint64_t)n);
}

/* the float build's ε = 10^-6·peak (log2 10^6 = 19.931569 in Q24), not this
 * build's 2^-20·peak (4.9% apart): the texture test's mix then weighs the
 * two statistics alike in both builds */
int64_t dhpsf_log_floor(uint64_t peak) { return (int64_t)dhpsf_log2_q24(peak) - 334396231; }

/* w = 1/(1 + 2^d) from r = 2^-|d| (Q30): r/(1 + r) for d >= 0, 1/(1 + r)
 * below; |floored − free| < 2^30 (64 nats in log2 Q24), so the products fit */
int64_t dhpsf_floor_mix(int64_t d, int64_t floored, int64_t free_)
{
    const int64_t a = d < 0 ? -d : d, t = a >> 8;    /* |d|, Q16 */
    const int64_t r = t > 0xffffffffLL ? 0 : dhpsf_exp2_neg_q30((uint32_t)t);
    const int64_t one = (int64_t)1 << 30, num = d >= 0 ? r : one;
    return free_ + ((floored - free_) * num) / (one + r);
}

int32_t dhpsf_log_peak(int32_t x) { return dhpsf_log2_q24((uint64_t)x); }

void dhpsf_peak_polar(int32_t su, int32_t sv, int32_t *theta, int32_t *p)
{
    const uint32_t bam = dhpsf_atan2_bam(sv, su);
    int64_t th = (int64_t)(((uint64_t)bam * 360u) >> 16);     /* Q16 degrees, [0, 360) */
    while (th >= (180 << 16)) th -= 180 << 16;
    *theta = (int32_t)th;
    *p = (int32_t)(dhpsf_isqrt64((uint64_t)((int64_t)su * su + (int64_t)sv * sv)) / 2);
}
