/* Wiener restoration filter for one tile (docs/algorithm.md §3). The lobe-pair
 * transfer D̂ = cos(α·k + β·l) is separable through the angle-addition rule,
 * so per tile only m + n/2 + 1 sines and cosines are evaluated, not m·n.
 * The tile's weighted mean times the window (μ·w, spectrum μ·Ŵ) passes
 * unfiltered: Ô = W·(Î − μŴ) + μŴ. A flat region then restores exactly to
 * itself, which the bare filter (W(0) = 1/(1+1/SNR), W ≠ 1 next to DC)
 * does not. */
#include <math.h>
#include "internal.h"

void dhpsf_wiener_apply_f32(dhpsf_ctx *ctx, float theta_deg, float p_px)
{
    dhpsf_scratch *s = &ctx->s;
    const int m = ctx->m, nh = ctx->nh;
    const double th = (double)theta_deg * 0.017453292519943295;
    const double a = 6.283185307179586 * (double)p_px * sin(th) / (double)m;   /* per row-frequency index */
    const double b = 6.283185307179586 * (double)p_px * cos(th) / (double)ctx->n; /* per column index */
    const float inv_snr = ctx->inv_snr;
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
    for (c = 0; c < nh; c++) {
        const float cb = s->cos_b[c], sb = s->sin_b[c], gn = ctx->g_n[c];
        const dhpsf_cpx *in = s->spec + (size_t)c * m;
        dhpsf_cpx *o = s->spec2 + (size_t)c * m;
        float *f = s->wf;
        /* real filter first, in a loop simple enough to vectorise */
        for (k = 0; k < m; k++) {
            float h = gn * ctx->g_m[k] * (s->cos_a[k] * cb - s->sin_a[k] * sb);
            f[k] = h / (h * h + inv_snr);
        }
        for (k = 0; k < m; k++) {
            o[k].r = in[k].r * f[k];
            o[k].i = in[k].i * f[k];
        }
    }
}
