/* Wiener restoration filter for one tile (docs/algorithm.md §3). The lobe-pair
 * transfer D̂ = cos(α·k + β·l) is separable through the angle-addition rule,
 * so per tile only m + n/2 + 1 sines and cosines are evaluated, not m·n.
 * The tile's weighted mean times the window (μ·w, spectrum μ·Ŵ) passes
 * unfiltered: Ô = W·(Î − μŴ) + μŴ. A flat region then restores exactly to
 * itself, which the bare filter (W(0) = 1/(1+1/SNR), W ≠ 1 next to DC)
 * does not.
 *
 * Noise-adaptive (config wiener_snr 0, the default): no SNR constant. Per
 * tile, the noise power N is the geometric mean of |Î|² over the rings
 * above 0.456 cycles/px (rings.c), beyond the optical cut-off 1/(λ·F#) of any
 * lens this camera class uses (the paper's: 0.30; it would have to pass
 * 0.45 cycles/px, i.e. F# < 1.6 µm-pixel/λ, for signal to reach the band, and
 * then N is overestimated: the filter only gets more cautious). The
 * object's spectrum in ring ρ follows from the measured power there:
 * S_o = (P − N)/⟨|H|²⟩ with ⟨|H|²⟩ = Ĥ0(ρ)²/2 (D̂² averages ½ around a
 * ring), so 1/SNR(ρ) = N/S_o = Ĥ0²·r/(2(1 − r)), r = N/P. A ring
 * whose excess over N is not significant is noise: it and every ring above
 * it (the lens's transfer has fallen to zero) are closed. Geometric means on both sides share
 * their bias (e^−γ for exponentially distributed powers), which cancels in
 * r. The lobe-pair model itself is not exact (the PSF's rings and halo, a
 * depth that varies inside the tile): that error grows with the signal, so
 * a floor DHPSF_MODEL_FLOOR is added to 1/SNR; its value was chosen on the
 * development cases of make eval (docs/accuracy.md), never the held-out.
 * The band stands for the noise elsewhere only if the noise is white: a
 * band whose halves differ (DHPSF_BAND_MID, internal.h) marks coloured noise
 * — a demosaiced Bayer plane, whose interpolation takes the noise in the
 * band down by 10–30 dB against mid frequencies — and the tile's 1/SNR is
 * then never below the paper's prior 1/33. */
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
    const unsigned char *ring = ctx->ring_of;
    float *isr = s->ring_isnr;
    int k, c;
    if (inv_snr == 0.0f) {
        /* per-ring mean log power, then 1/SNR per ring */
        double sl[DHPSF_RINGS], nl = 0.0;
        int i, nn = 0, closed = 0, coloured;
        for (i = 0; i < DHPSF_RINGS; i++) sl[i] = 0.0;
        for (i = 0; i < nh * m; i++) {
            const dhpsf_cpx z = s->spec[i];
            sl[ring[i]] += log((double)z.r * z.r + (double)z.i * z.i + 1e-30);
        }
        for (i = ctx->ring_noise; i < DHPSF_RINGS; i++) { nl += sl[i]; nn += ctx->ring_count[i]; }
        nl = nn > 0 ? nl / nn : 0.0;
        {
            double lo = 0.0, hi = 0.0;
            int nlo = 0, nhi = 0;
            for (i = ctx->ring_noise; i < DHPSF_RINGS; i++) {
                if (i < DHPSF_BAND_MID) { lo += sl[i]; nlo += ctx->ring_count[i]; }
                else { hi += sl[i]; nhi += ctx->ring_count[i]; }
            }
            coloured = nlo > 0 && nhi > 0 && fabs(lo / nlo - hi / nhi) > ctx->band_thr;
        }
        for (i = 0; i < DHPSF_RINGS; i++) {
            const int cnt = ctx->ring_count[i];
            /* r = N/P, raised by three standard errors of the two log means
             * (sd of a log exponential: π/√6); the first ring where the
             * signal is not significant is the cut-off, all above it closed */
            double r = cnt > 0 && !closed ? exp(nl - sl[i] / cnt + ctx->ring_thr[i]) : 1.0;
            if (!(r < 1.0)) { isr[i] = DHPSF_ISNR_MAX; closed = closed || (i > 0 && cnt > 0); continue; }
            isr[i] = (float)(ctx->ring_g2[i] * r / (2.0 * (1.0 - r))) + DHPSF_MODEL_FLOOR;
            if (!(isr[i] < DHPSF_ISNR_MAX)) isr[i] = DHPSF_ISNR_MAX;
        }
        /* coloured noise (a demosaiced plane): the band's level is not the
         * noise at the signal's frequencies, so no ring trusts it further
         * than the prior; rings closed above the cut-off stay closed */
        if (coloured)
            for (i = 0; i < DHPSF_RINGS; i++)
                if (isr[i] < 1.0f / DHPSF_SNR_PRIOR) isr[i] = 1.0f / DHPSF_SNR_PRIOR;
    }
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
        if (inv_snr > 0.0f)
            for (k = 0; k < m; k++) {
                float h = gn * ctx->g_m[k] * (s->cos_a[k] * cb - s->sin_a[k] * sb);
                f[k] = h / (h * h + inv_snr);
            }
        else
            for (k = 0; k < m; k++) {
                float h = gn * ctx->g_m[k] * (s->cos_a[k] * cb - s->sin_a[k] * sb);
                f[k] = h / (h * h + isr[ring[(size_t)c * m + k]]);
            }
        for (k = 0; k < m; k++) {
            o[k].r = in[k].r * f[k];
            o[k].i = in[k].i * f[k];
        }
    }
}
