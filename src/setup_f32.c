/* The float build's part of a fresh context (setup.c): the configuration in
 * float units, windows and kernels, the lag geometry, and estimates in the
 * public form. */
#include <math.h>
#include "internal.h"

void dhpsf_setup_arith(dhpsf_ctx *ctx)
{
    const dhpsf_config *c = &ctx->cfg;
    int i;
    {
        float lo = 2.0f * c->annulus_lo_px, hi = 2.0f * c->annulus_hi_px, sd = c->smooth_px, sum = 0.0f;
        ctx->ann_lo2 = lo * lo;
        ctx->ann_hi2 = hi * hi;
        for (i = -ctx->ks; i <= ctx->ks; i++) ctx->gauss[i + ctx->ks] = expf(-(float)(i * i) / (2.0f * sd * sd));
        for (i = 0; i < 2 * ctx->ks + 1; i++) sum += ctx->gauss[i];
        for (i = 0; i < 2 * ctx->ks + 1; i++) ctx->gauss[i] /= sum;
    }
    ctx->conf_min = c->conf_min > 0.0f ? c->conf_min : 0.0f;   /* negative: every tile with a peak */
    ctx->tex_on = c->tex_min > 0.0f;
    ctx->sigma_on = c->max_sigma_mm > 0.0f;
    ctx->max_sigma = c->max_sigma_mm;
    ctx->tex_min = c->tex_min;   /* nats, as s.logp */
    ctx->conf_min_annulus = (float)DHPSF_CONF_MIN_ANNULUS;
    {
        const float rc = c->smooth_px > 1.5f ? c->smooth_px : 1.5f;
        ctx->cog_r2 = rc * rc;
        ctx->cog_irad = (int)ceilf(rc);
    }
    ctx->inv_snr = c->wiener_snr > 0.0f ? 1.0f / c->wiener_snr : 0.0f;   /* 0: measured per tile */
    if (!c->depth_only) {
        const int big = ctx->m > ctx->n ? ctx->m : ctx->n;
        dhpsf_gauss_freq_f32(ctx->g_m, ctx->m, ctx->m, big, c->wiener_sigma, 1);
        dhpsf_gauss_freq_f32(ctx->g_n, ctx->n, ctx->nh, big, c->wiener_sigma, 0);
        for (i = 0; i < DHPSF_RINGS; i++) {
            double f = (i + 0.5) / 90.0 * big;   /* the ring centre in frequency indices */
            ctx->ring_g2[i] = (float)exp(-(f * f) / ((double)c->wiener_sigma * c->wiener_sigma));
        }
    }
}

/* The caller's table as it is. */
void dhpsf_setup_tab(dhpsf_ctx *ctx)
{
    const dhpsf_calib *cal = ctx->cal;
    dhpsf_tab *q = &ctx->tab;
    int ch;
    q->theta = cal->theta_deg; q->z = cal->z_mm; q->p = cal->p_px;
    for (ch = 0; ch < 3; ch++) {
        q->theta_ch[ch] = cal->channels == 3 ? cal->theta_ch[ch] : cal->theta_deg;
        q->p_ch[ch] = cal->channels == 3 ? cal->p_ch[ch] : cal->p_px;
    }
    q->theta_min = cal->theta_min_deg;
    q->theta_max = cal->theta_max_deg;
    q->dir = cal->theta_deg[cal->n - 1] > cal->theta_deg[0] ? 1 : -1;
}

/* 3·π/√6 (three sd of the log of an exponential variable) times the
 * standard error of a difference of means over a and b bins, natural log */
float dhpsf_se3(int64_t a, int64_t b, int factor2)
{
    return (float)((factor2 ? 0.6931471805599453 : 0.0) + DHPSF_LOGSD3 * sqrt(1.0 / (double)a + 1.0 / (double)b));
}

float dhpsf_lag_angle(int u, int v)
{
    float th = atan2f((float)v, (float)u) * 57.29577951f;
    if (th >= 180.0f) th -= 180.0f;
    return th;
}

float dhpsf_lag_radius(int rr) { return sqrtf((float)rr); }

void dhpsf_est_public(const dhpsf_est *e, dhpsf_tile *t)
{
    t->theta_deg = e->has_peak ? e->theta : NAN;
    t->p_px = e->has_peak ? e->p : NAN;
    t->conf = e->conf;
    t->z_mm = e->valid ? e->z : NAN;
    t->valid = e->valid;
    t->sigma_mm = e->valid ? e->sigma : NAN;
}
