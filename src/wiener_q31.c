/* The fixed build's Wiener gain (wiener.c; the separable transfer: wiener_f32.c).
 * θ Q16 degrees, p Q16 px. Phases are binary angles, so the per-index
 * increments of the lobe-pair transfer wrap for free; cos/sin by CORDIC,
 * Q30. The gain divides by a Newton reciprocal (fixmath.c), not by a 64-bit
 * division per sample. Ĥ0 factors Q30, 1/SNR Q30, the real gain Q22 (kept in s.logp,
 * free at this point), the filtered spectrum block-scaled so its peak is
 * just below 2^30: spec2 = gain · spec · 2^wiener_exp. */
#include "internal.h"

/* Σ log2 |z|² per ring, Q24, bin by bin (no scratch needed) */
void dhpsf_ring_log_sums(const dhpsf_cpx *spec, const unsigned char *ring, int total, int32_t *scratch, int64_t *sl)
{
    int i;
    (void)scratch;
    for (i = 0; i < total; i++) sl[ring[i]] += dhpsf_log2_q24(s_power(spec[i]));
}

/* N/P = 2^-d, Q30, for d = log2(P/N) in Q24 */
int64_t dhpsf_ratio_of(int64_t d)
{
    return dhpsf_exp2_neg_q30(d >= ((int64_t)1 << 32) ? 0xffffffffu : (uint32_t)(d >> 8));
}

/* 1/SNR = Ĥ0²·r/(2(1 − r)) plus the model's floor, Q20 */
int32_t dhpsf_ring_isnr(int32_t g2, int64_t r)
{
    const int64_t isr = (((((int64_t)g2 * r) >> 30) << 20) / (2 * (((int64_t)1 << 30) - r))) + DHPSF_MODEL_FLOOR_Q20;
    return (int32_t)(isr < (int64_t)DHPSF_ISNR_MAX_Q20 ? isr : (int64_t)DHPSF_ISNR_MAX_Q20);
}

void dhpsf_wiener_phases(dhpsf_ctx *ctx, int32_t theta_q16, int32_t p_q16)
{
    dhpsf_scratch *s = &ctx->s;
    const int m = ctx->m, nh = ctx->nh;
    int lm = 0, ln = 0, k, c;
    int32_t ct, st;
    uint32_t da, db, bam;
    while ((1 << lm) < m) lm++;
    while ((1 << ln) < ctx->n) ln++;
    if (theta_q16 < 0) theta_q16 += 180 << 16;
    bam = (uint32_t)((((uint64_t)(uint32_t)theta_q16) << 16) / 360u);
    dhpsf_sincos_q30(bam, &ct, &st);
    /* phase per index in turns·2^32: p·sinθ/m and p·cosθ/n */
    da = (uint32_t)(((int64_t)p_q16 * st) / ((int64_t)1 << (14 + lm)));
    db = (uint32_t)(((int64_t)p_q16 * ct) / ((int64_t)1 << (14 + ln)));
    for (k = 0; k < m; k++) {
        int ks = k < m / 2 ? k : k - m;
        dhpsf_sincos_q30((uint32_t)ks * da, &s->cos_a[k], &s->sin_a[k]);
    }
    for (c = 0; c < nh; c++) dhpsf_sincos_q30((uint32_t)c * db, &s->cos_b[c], &s->sin_b[c]);
    s->gain_peak = 0;
}

/* The gains of column c into s.logp (Q22), tracking the filtered spectrum's peak. */
void dhpsf_wiener_column(dhpsf_ctx *ctx, int c, int32_t cos_b, int32_t sin_b, int32_t g_n)
{
    dhpsf_scratch *s = &ctx->s;
    const int m = ctx->m;
    const int64_t cb = cos_b, sb = sin_b, gn = g_n;
    const dhpsf_cpx *in = s->spec + (size_t)c * m;
    int32_t *f = s->logp + (size_t)c * m;
    uint64_t peak = s->gain_peak;
    int k;
    for (k = 0; k < m; k++) {
        int64_t d = (s->cos_a[k] * cb - s->sin_a[k] * sb) >> 30;
        int64_t h = (((gn * ctx->g_m[k]) >> 30) * d) >> 30;
        int64_t den = ((h * h) >> 30) +
                      (ctx->inv_snr ? ctx->inv_snr : (int64_t)s->ring_isnr[ctx->ring_of[(size_t)c * m + k]] << 10);
        int64_t g, pr, pi;
        int dsh = 0;
        /* g = h·2^22 / den, by the reciprocal (den <= 2^31: h² <= 2^60,
         * 1/SNR <= 2^30); truncated towards zero like the division */
        int kr;
        uint64_t y, ah = (uint64_t)(h < 0 ? -h : h);
        /* a closed ring's 1/SNR (up to 2^40) exceeds the reciprocal's
         * range: scale den and h down together */
        while (den > 0x7fffffffLL) { den >>= 1; dsh++; }
        ah >>= dsh;
        y = dhpsf_recip_q30((uint32_t)den, &kr);
        g = (int64_t)((ah * y) >> (40 - kr));
        if (h < 0) g = -g;
        uint64_t a;
        f[k] = dhpsf_sat32(g);
        pr = (int64_t)in[k].r * f[k];
        pi = (int64_t)in[k].i * f[k];
        a = (uint64_t)(pr < 0 ? -pr : pr) | (uint64_t)(pi < 0 ? -pi : pi);
        if (a > peak) peak = a;
    }
    s->gain_peak = peak;
}

/* The filtered spectrum block-scaled so its peak is just below 2^30. */
void dhpsf_wiener_finish(dhpsf_ctx *ctx)
{
    dhpsf_scratch *s = &ctx->s;
    const int m = ctx->m, nh = ctx->nh;
    const uint64_t peak = s->gain_peak;
    int k, c, sh;
    sh = peak ? 64 - dhpsf_clz64(peak) - 30 : 0;
    if (sh < -8) sh = -8;
    s->wiener_exp = 22 - sh;
    for (c = 0; c < nh; c++) {
        const dhpsf_cpx *in = s->spec + (size_t)c * m;
        const int32_t *f = s->logp + (size_t)c * m;
        dhpsf_cpx *o = s->spec2 + (size_t)c * m;
        for (k = 0; k < m; k++) {
            o[k].r = dhpsf_sat32(dhpsf_shr_round((int64_t)in[k].r * f[k], sh));
            o[k].i = dhpsf_sat32(dhpsf_shr_round((int64_t)in[k].i * f[k], sh));
        }
    }
}
