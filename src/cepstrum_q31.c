/* The fixed build's part of the cepstrum estimator (cepstrum.c):
 *  power     |F|² in uint64 (F int32)
 *  log       log2(|F|² + ε), Q24; ε = peak·2^-20
 *  cepstrum  Q24 (KissFFT's scaled inverse makes it the normalised one)
 *  kernel    Q15; θ, p, conf Q16 */
#include "internal.h"

/* log2(|F|² + ε), Q24, ε = peak·2^-20 */
void dhpsf_log_power(dhpsf_ctx *ctx, uint64_t peak)
{
    const uint64_t eps = (peak >> 20) + 1;
    const int total = ctx->nh * ctx->m;
    int i;
    for (i = 0; i < total; i++) ctx->s.logp[i] = dhpsf_log2_q24(s_power(ctx->s.spec[i]) + eps);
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
