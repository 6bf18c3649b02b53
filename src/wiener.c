/* Wiener restoration filter for one tile (docs/algorithm.md §3), both builds
 * (arith.h): the tile's 1/SNR per frequency ring here, the gain itself in
 * wiener_{f32,q31}.c. The lobe-pair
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
#include "internal.h"

/* The tile's 1/SNR per ring into ctx->s.ring_isnr, from the mean log power
 * of each ring against the noise band's. */
static void ring_isnr(dhpsf_ctx *ctx)
{
    dhpsf_scratch *s = &ctx->s;
    dhpsf_s *isr = s->ring_isnr;
    dhpsf_d sl[DHPSF_RINGS], nl = 0, lo = 0, hi = 0, dl;
    int i, nn = 0, nlo = 0, nhi = 0, closed = 0, coloured;
    for (i = 0; i < DHPSF_RINGS; i++) sl[i] = 0;
    dhpsf_ring_log_sums(s->spec, ctx->ring_of, ctx->nh * ctx->m, s->logp, sl);
    for (i = ctx->ring_noise; i < DHPSF_RINGS; i++) { nl += sl[i]; nn += ctx->ring_count[i]; }
    nl = nn > 0 ? nl / nn : 0;
    for (i = ctx->ring_noise; i < DHPSF_RINGS; i++) {
        if (i < DHPSF_BAND_MID) { lo += sl[i]; nlo += ctx->ring_count[i]; }
        else { hi += sl[i]; nhi += ctx->ring_count[i]; }
    }
    dl = nlo > 0 && nhi > 0 ? lo / nlo - hi / nhi : 0;
    coloured = s_dabs(dl) > ctx->band_thr;
    for (i = 0; i < DHPSF_RINGS; i++) {
        const int cnt = ctx->ring_count[i];
        /* log(P/N) lowered by three standard errors of the two log means
         * (sd of a log exponential: π/√6); the first ring where the signal
         * is not significant is the cut-off, all above it closed */
        const dhpsf_d d = cnt > 0 ? sl[i] / cnt - nl - ctx->ring_thr[i] : 0;
        dhpsf_d r;
        if (closed || cnt == 0 || !(d > 0)) {
            isr[i] = S_ISNR_MAX;
            closed = closed || (i > 0 && cnt > 0);
            continue;
        }
        /* r = N/P; an excess too small for the build to tell r from 1 (fixed:
         * below one Q16 step of d) caps the ring without closing those above */
        r = dhpsf_ratio_of(d);
        if (!(r < DHPSF_RATIO_ONE)) { isr[i] = S_ISNR_MAX; continue; }
        isr[i] = dhpsf_ring_isnr(ctx->ring_g2[i], r);
    }
    /* coloured noise (a demosaiced plane): the band's level is not the
     * noise at the signal's frequencies, so no ring trusts it further
     * than the prior; rings closed above the cut-off stay closed */
    if (coloured)
        for (i = 0; i < DHPSF_RINGS; i++)
            if (isr[i] < S_ISNR_PRIOR) isr[i] = S_ISNR_PRIOR;
}

void dhpsf_wiener_apply(dhpsf_ctx *ctx, dhpsf_s theta, dhpsf_s p)
{
    dhpsf_scratch *s = &ctx->s;
    int c;
    if (ctx->inv_snr == 0) ring_isnr(ctx);
    dhpsf_wiener_phases(ctx, theta, p);
    for (c = 0; c < ctx->nh; c++) dhpsf_wiener_column(ctx, c, s->cos_b[c], s->sin_b[c], ctx->g_n[c]);
    dhpsf_wiener_finish(ctx);
}
