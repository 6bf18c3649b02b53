/* The tables and defaults of a fresh context, both builds (arith.h): the
 * fallback lobe pair, the Wiener filter's ring thresholds and column
 * weights, the calibrated locus of the cepstrum search, and the depth map's
 * column interpolation. Windows, kernels and the conversion of the
 * configuration into the build's units are setup_{f32,q31}.c's. */
#include "internal.h"

/* The lobe pair a tile without a usable one of its own (and no neighbour)
 * restores with: the middle of the calibrated θ range. */
static void fallback(dhpsf_ctx *ctx)
{
    const dhpsf_tab *q = &ctx->tab;
    const int n = ctx->cal->n;
    dhpsf_s th = S_MID(q->theta_min, q->theta_max), z, p;
    while (th >= S_DEG180) th -= S_DEG180;
    while (th < 0) th += S_DEG180;
    if (!dhpsf_lookup_z(ctx, th, &z, &p)) { z = q->z[n / 2]; p = q->p[n / 2]; }
    ctx->theta_fallback = th;
    ctx->z_fallback = z;
    ctx->p_fallback = p;
}

/* The noise-adaptive Wiener filter's significance thresholds (wiener.c)
 * and 1 / Σ w of the restoration tiles over each column. */
static void restoration(dhpsf_ctx *ctx)
{
    const dhpsf_config *c = &ctx->cfg;
    int i, x, j, nn = 0, nlo = 0, nhi = 0;
    for (i = ctx->ring_noise; i < DHPSF_RINGS; i++) nn += ctx->ring_count[i];
    for (i = 0; i < DHPSF_RINGS; i++)
        ctx->ring_thr[i] = ctx->ring_count[i] > 0 && nn > 0 ? dhpsf_se3(ctx->ring_count[i], nn, 0) : 0;
    /* the band's halves may differ by a factor 2 plus three standard errors */
    for (i = ctx->ring_noise; i < DHPSF_RINGS; i++) *(i < DHPSF_BAND_MID ? &nlo : &nhi) += ctx->ring_count[i];
    ctx->band_thr = nlo > 0 && nhi > 0 ? dhpsf_se3(nlo, nhi, 1) : S_LOG_INF;
    for (x = 0; x < c->width; x++) {
        dhpsf_w sum = 0;
        for (j = ctx->rx.kr0; j <= ctx->rx.kr1; j++) {
            const int off = x - j * ctx->rx.step;
            if (off >= 0 && off < ctx->n) sum += ctx->win_n[off];
        }
        ctx->wx[x] = S_RECIP_W(sum);
    }
}

/* The texture test's lobe band (cepstrum.c): the rings where the lobe's
 * spectrum Ĥ0 = exp(−f²/(2σ̂²)) is above e^-2, f ≤ 2σ̂ frequency indices of
 * max(M, N), i.e. 90ρ ≤ 180·σ̂/max(M, N); from frequency index 5 (ring 2 at
 * M = 256: a shading gradient's window leakage lies below), below the noise
 * band. In integers from σ̂ in
 * Q16 (S_CFG_Q16), so both builds use the same rings. */
static void texture_band(dhpsf_ctx *ctx)
{
    const int big = ctx->m > ctx->n ? ctx->m : ctx->n;
    int hi = (int)((180 * (int64_t)S_CFG_Q16(ctx->cfg.wiener_sigma)) / ((int64_t)big << 16));
    if (hi > ctx->ring_noise - 1) hi = ctx->ring_noise - 1;
    if (hi < 3) hi = 3;
    ctx->tex_lo = (450 + big - 1) / big > 2 ? (450 + big - 1) / big : 2;
    ctx->tex_hi = hi;
}

/* Lag classes (internal.h). The band: lags within 1 + s of the calibrated
 * radius 2·p(θ) at their own angle — one lag for the integer grid plus the
 * smoothing width s, within which the smoothed peak's maximum can be pulled.
 * The guard: within a further 2s (the smoothed peak's flanks, below e^-2
 * beyond it). Outside the calibrated θ range no lag is on the locus. */
static void locus(dhpsf_ctx *ctx)
{
    const int r = ctx->r, w = 2 * r + 1;
    const dhpsf_w s = S_CFG_PX(ctx->cfg.smooth_px), tol = S_PX(1) + s, guard = tol + 2 * s;
    const dhpsf_w g = 2 * s + S_PX(2);
    int u, v;
    ctx->locus_guard2 = S_PX2_INT(g);
    for (v = -r; v <= r; v++)
        for (u = -r; u <= r; u++) {
            const int rr = u * u + v * v;
            unsigned char *mk = &ctx->locus[(v + r) * w + (u + r)];
            dhpsf_s z, pc;
            dhpsf_w d;
            if ((dhpsf_s)rr < ctx->ann_lo2 || (dhpsf_s)rr > ctx->ann_hi2 || v < 0 || (v == 0 && u <= 0)) {
                *mk = LOCUS_NONE;
                continue;
            }
            *mk = LOCUS_OFF;
            if (!dhpsf_lookup_z(ctx, dhpsf_lag_angle(u, v), &z, &pc)) continue;
            d = (dhpsf_w)dhpsf_lag_radius(rr) - 2 * (dhpsf_w)pc;
            if (d < 0) d = -d;
            *mk = d <= tol ? LOCUS_BAND : (d <= guard ? LOCUS_GUARD : LOCUS_OFF);
        }
}

/* The depth map's bilinear interpolation along x: the grid column left of
 * each pixel and the pixel's weight towards the next one. */
static void columns(dhpsf_ctx *ctx)
{
    const dhpsf_axis *a = &ctx->ax;
    const int c0 = a->tile / 2 + a->kr0 * a->step, last = a->kr1 - a->kr0;
    int x;
    for (x = 0; x < ctx->cfg.width; x++) {
        const int d = x - c0;
        int j0 = 0;
        dhpsf_s f = 0;
        if (d > 0) { j0 = d / a->step; f = S_FRAC(d - j0 * a->step, a->step); }
        if (j0 >= last) { j0 = last; f = 0; }
        ctx->col_j0[x] = j0;
        ctx->col_f[x] = f;
    }
}

/* The 2-D Hann window, an outer product of two 1-D ones, and its sum. */
static void windows(dhpsf_ctx *ctx)
{
    dhpsf_d sm = 0, sn = 0;
    int i;
#if DHPSF_FIXED
    dhpsf_hann_q30(ctx->win_m, ctx->m);
    dhpsf_hann_q30(ctx->win_n, ctx->n);
#else
    dhpsf_hann_f32(ctx->win_m, ctx->m);
    dhpsf_hann_f32(ctx->win_n, ctx->n);
#endif
    for (i = 0; i < ctx->m; i++) sm += ctx->win_m[i];
    for (i = 0; i < ctx->n; i++) sn += ctx->win_n[i];
#if DHPSF_FIXED
    ctx->wsum_q16 = ((sm >> 14) * (sn >> 14)) >> 16;   /* Q16 */
#else
    ctx->inv_wsum = 1.0 / (sm * sn);
#endif
}

void dhpsf_setup(dhpsf_ctx *ctx)
{
    windows(ctx);
    dhpsf_setup_tab(ctx);
    dhpsf_setup_arith(ctx);
    fallback(ctx);
    dhpsf_rings_setup(ctx);
    if (!ctx->cfg.depth_only) restoration(ctx);
    locus(ctx);
    texture_band(ctx);
    columns(ctx);
}
