/* The fixed build's part of the cepstrum estimator (cepstrum.c):
 *  power     |F|² in uint64 (F int32)
 *  log       log2(|F|² + ε), Q24; ε = peak·2^-20
 *  cepstrum  Q24 (KissFFT's scaled inverse makes it the normalised one)
 *  kernel    Q15; θ, p, conf Q16 */
#include "internal.h"

static uint64_t power(dhpsf_cpx z)
{
    return (uint64_t)((int64_t)z.r * z.r) + (uint64_t)((int64_t)z.i * z.i);
}

void dhpsf_log_power(dhpsf_ctx *ctx)
{
    dhpsf_scratch *s = &ctx->s;
    const int total = ctx->nh * ctx->m;
    uint64_t peak = 0, eps;
    int i;
    for (i = 0; i < total; i++) {
        const uint64_t pw = power(s->spec[i]);
        if (pw > peak) peak = pw;
    }
    eps = (peak >> 20) + 1;
    for (i = 0; i < total; i++) s->logp[i] = dhpsf_log2_q24(power(s->spec[i]) + eps);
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
