/* The float build's Wiener gain (wiener.c): the lobe-pair transfer
 * D̂ = cos(α·k + β·l) is separable through the angle-addition rule, so per
 * tile only m + n/2 + 1 sines and cosines are evaluated, not m·n. */
#include <math.h>
#include "internal.h"
#include "logf_f32.h"

/* Σ log(|z|² + 1e-30) per ring: the logs in float into s.logp (free once the
 * cepstrum is done; dhpsf_logf, within 2 ulp of log), a loop the compiler
 * vectorises, then summed per ring in double, a scalar scatter of one add
 * per bin (float sums would cost the same here and lose up to ~1e-4 of a
 * ring's mean over its ~2000 bins). */
DHPSF_BODY void ring_log_sums_body(const dhpsf_cpx *spec, const unsigned char *ring, int total, float *lp, double *sl)
{
    int i;
    for (i = 0; i < total; i++) lp[i] = dhpsf_logf(spec[i].r * spec[i].r + spec[i].i * spec[i].i + 1e-30f);
    for (i = 0; i < total; i++) sl[ring[i]] += lp[i];
}

DHPSF_AVX_ENTRY_VOID(dhpsf_ring_log_sums, ring_log_sums_body, (const dhpsf_cpx *spec, const unsigned char *ring, int total, float *lp, double *sl), (spec, ring, total, lp, sl))

double dhpsf_ratio_of(double d) { return exp(-d); }

/* 1/SNR = Ĥ0²·r/(2(1 − r)) plus the model's floor */
float dhpsf_ring_isnr(float g2, double r)
{
    const float isr = (float)(g2 * r / (2.0 * (1.0 - r))) + DHPSF_MODEL_FLOOR;
    return isr < DHPSF_ISNR_MAX ? isr : DHPSF_ISNR_MAX;
}

void dhpsf_wiener_phases(dhpsf_ctx *ctx, float theta_deg, float p_px)
{
    dhpsf_scratch *s = &ctx->s;
    const int m = ctx->m, nh = ctx->nh;
    const double th = (double)theta_deg * 0.017453292519943295;
    const double a = 6.283185307179586 * (double)p_px * sin(th) / (double)m;   /* per row-frequency index */
    const double b = 6.283185307179586 * (double)p_px * cos(th) / (double)ctx->n; /* per column index */
    int k, c;
    for (k = 0; k < m; k++) {
        int ks = k < m / 2 ? k : k - m;
        s->cos_a[k] = (float)cos(a * ks);
        s->sin_a[k] = (float)sin(a * ks);
    }
    for (c = 0; c < nh; c++) {
        s->cos_b[c] = (float)cos(b * c);
        s->sin_b[c] = (float)sin(b * c);
    }
}

/* The real filter applied to column c in one loop the compiler vectorises;
 * with the measured 1/SNR, the rings' values are gathered into s.wf first
 * (a gather does not vectorise, the gain does). Same operations in the same
 * order as the filter of one bin, so the results do not change. */
DHPSF_BODY void wiener_column_body(dhpsf_ctx *ctx, int c, float cb, float sb, float gn)
{
    dhpsf_scratch *s = &ctx->s;
    const int m = ctx->m;
    const float inv_snr = ctx->inv_snr, *isr = s->ring_isnr;
    const float *restrict ca = s->cos_a, *restrict sa = s->sin_a, *restrict gm = ctx->g_m;
    const unsigned char *ring = ctx->ring_of + (size_t)c * m;
    const dhpsf_cpx *restrict in = s->spec + (size_t)c * m;
    dhpsf_cpx *restrict o = s->spec2 + (size_t)c * m;
    float *restrict f = s->wf;
    int k;
    if (inv_snr > 0.0f)
        for (k = 0; k < m; k++) f[k] = inv_snr;
    else
        for (k = 0; k < m; k++) f[k] = isr[ring[k]];
    for (k = 0; k < m; k++) {
        const float h = gn * gm[k] * (ca[k] * cb - sa[k] * sb), g = h / (h * h + f[k]);
        o[k].r = in[k].r * g;
        o[k].i = in[k].i * g;
    }
}

DHPSF_AVX_ENTRY_VOID(dhpsf_wiener_column, wiener_column_body, (dhpsf_ctx *ctx, int c, float cb, float sb, float gn), (ctx, c, cb, sb, gn))

/* float: nothing to rescale */
void dhpsf_wiener_finish(dhpsf_ctx *ctx) { (void)ctx; }
