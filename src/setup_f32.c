/* Float build: the arithmetic-dependent part of dhpsf_init, the calibration
 * look-ups and the conversion of estimates to the public form. */
#include <math.h>
#include "internal.h"

void dhpsf_setup_f32(dhpsf_ctx *ctx)
{
    const dhpsf_config *c = &ctx->cfg;
    const dhpsf_calib *cal = ctx->cal;
    const dhpsf_axis *a = &ctx->ax;
    int i, x;
    {
        float lo = 2.0f * c->annulus_lo_px, hi = 2.0f * c->annulus_hi_px, sd = c->smooth_px, sum = 0.0f;
        ctx->ann_lo2 = lo * lo;
        ctx->ann_hi2 = hi * hi;
        for (i = -ctx->ks; i <= ctx->ks; i++) ctx->gauss[i + ctx->ks] = expf(-(float)(i * i) / (2.0f * sd * sd));
        for (i = 0; i < 2 * ctx->ks + 1; i++) sum += ctx->gauss[i];
        for (i = 0; i < 2 * ctx->ks + 1; i++) ctx->gauss[i] /= sum;
    }
    ctx->conf_min = c->conf_min;
    ctx->conf_min_annulus = (float)DHPSF_CONF_MIN_ANNULUS;
    ctx->cog_radius = c->smooth_px > 1.5f ? c->smooth_px : 1.5f;
    ctx->inv_snr = c->wiener_snr > 0.0f ? 1.0f / c->wiener_snr : 0.0f;   /* 0: measured per tile */
    dhpsf_hann_f32(ctx->win_m, ctx->m);
    dhpsf_hann_f32(ctx->win_n, ctx->n);
    {
        double sm = 0.0, sn = 0.0;
        for (i = 0; i < ctx->m; i++) sm += ctx->win_m[i];
        for (i = 0; i < ctx->n; i++) sn += ctx->win_n[i];
        ctx->inv_wsum = 1.0 / (sm * sn);
    }
    {
        float mid = 0.5f * (cal->theta_min_deg + cal->theta_max_deg), p;
        float th = fmodf(mid + 3600.0f, 180.0f), z = dhpsf_calib_z(cal, th, &p);
        ctx->theta_fallback = th;
        ctx->p_fallback = p == p ? p : 0.5f * (cal->p_min_px + cal->p_max_px);
        ctx->z_fallback = z == z ? z : 0.5f * (cal->z_mm[0] + cal->z_mm[cal->n - 1]);
    }
    if (!c->depth_only) {
        int big = ctx->m > ctx->n ? ctx->m : ctx->n, j;
        dhpsf_gauss_freq_f32(ctx->g_m, ctx->m, ctx->m, big, c->wiener_sigma, 1);
        dhpsf_gauss_freq_f32(ctx->g_n, ctx->n, ctx->nh, big, c->wiener_sigma, 0);
        dhpsf_rings_setup(ctx);
        for (i = 0; i < DHPSF_RINGS; i++) {
            double f = (i + 0.5) / 90.0 * big;   /* the ring centre in frequency indices */
            ctx->ring_g2[i] = (float)exp(-(f * f) / ((double)c->wiener_sigma * c->wiener_sigma));
        }
        {
            int nn = 0;
            for (i = ctx->ring_noise; i < DHPSF_RINGS; i++) nn += ctx->ring_count[i];
            for (i = 0; i < DHPSF_RINGS; i++)
                ctx->ring_thr[i] = ctx->ring_count[i] > 0 && nn > 0
                    ? (float)(DHPSF_LOGSD3 * sqrt(1.0 / ctx->ring_count[i] + 1.0 / nn)) : 0.0f;
            {
                int nlo = 0, nhi = 0;
                for (i = ctx->ring_noise; i < DHPSF_RINGS; i++) *(i < DHPSF_BAND_MID ? &nlo : &nhi) += ctx->ring_count[i];
                ctx->band_thr = nlo > 0 && nhi > 0
                    ? (float)(0.6931471805599453 + DHPSF_LOGSD3 * sqrt(1.0 / nlo + 1.0 / nhi)) : 1e30f;
            }
        }
        for (x = 0; x < c->width; x++) ctx->wx[x] = 0.0f;
        for (j = ctx->rx.kr0; j <= ctx->rx.kr1; j++) {
            int x0 = j * ctx->rx.step;
            for (x = x0 < 0 ? 0 : x0; x < x0 + ctx->n && x < c->width; x++) ctx->wx[x] += ctx->win_n[x - x0];
        }
        for (x = 0; x < c->width; x++) ctx->wx[x] = 1.0f / ctx->wx[x];
    }
    dhpsf_locus_setup_f32(ctx);
    for (x = 0; x < c->width; x++) {
        float pos = (float)(x - a->tile / 2 - a->kr0 * a->step) / (float)a->step;
        int j0 = (int)floorf(pos);
        float f = pos - (float)j0;
        if (pos <= 0.0f) { j0 = 0; f = 0.0f; }
        if (j0 >= a->kr1 - a->kr0) { j0 = a->kr1 - a->kr0; f = 0.0f; }
        ctx->col_j0[x] = j0;
        ctx->col_f[x] = f;
    }
}

/* Lag classes (internal.h). The band: lags within 1 + s of the calibrated
 * radius 2·p(θ) at their own angle — one lag for the integer grid plus the
 * smoothing width s, within which the smoothed peak's maximum can be pulled.
 * The guard: within a further 2s (the smoothed peak's flanks, below e^-2
 * beyond it). Outside the calibrated θ range no lag is on the locus. */
void dhpsf_locus_setup_f32(dhpsf_ctx *ctx)
{
    const int r = ctx->r, w = 2 * r + 1;
    const float s = ctx->cfg.smooth_px, tol = 1.0f + s, guard = tol + 2.0f * s;
    const float g = 2.0f * s + 2.0f;
    int u, v;
    ctx->locus_guard2 = (int)(g * g);
    for (v = -r; v <= r; v++)
        for (u = -r; u <= r; u++) {
            const float rr = (float)(u * u + v * v);
            unsigned char *mk = &ctx->locus[(v + r) * w + (u + r)];
            float th, z, pc, d;
            if (rr < ctx->ann_lo2 || rr > ctx->ann_hi2 || v < 0 || (v == 0 && u <= 0)) { *mk = LOCUS_NONE; continue; }
            th = atan2f((float)v, (float)u) * 57.29577951f;
            if (th >= 180.0f) th -= 180.0f;
            *mk = LOCUS_OFF;
            if (!dhpsf_lookup_z_f32(ctx, th, &z, &pc)) continue;
            d = fabsf(sqrtf(rr) - 2.0f * pc);
            *mk = d <= tol ? LOCUS_BAND : (d <= guard ? LOCUS_GUARD : LOCUS_OFF);
        }
}

int dhpsf_lookup_z_f32(const dhpsf_ctx *ctx, float theta, float *z, float *p)
{
    *z = dhpsf_calib_z(ctx->cal, theta, p);
    return *z == *z;
}

void dhpsf_lookup_channel_f32(const dhpsf_ctx *ctx, int c, float z, float *theta, float *p)
{
    const dhpsf_calib *cal = ctx->cal;
    if (z < cal->z_mm[0]) z = cal->z_mm[0];
    if (z > cal->z_mm[cal->n - 1]) z = cal->z_mm[cal->n - 1];
    (void)dhpsf_calib_at_z(cal, c, z, theta, p);
}

void dhpsf_est_public_f32(const dhpsf_est *e, dhpsf_tile *t)
{
    t->theta_deg = e->has_peak ? e->theta : NAN;
    t->p_px = e->has_peak ? e->p : NAN;
    t->conf = e->conf;
    t->z_mm = e->valid ? e->z : NAN;
    t->valid = e->valid;
}
