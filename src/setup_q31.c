/* The fixed build's part of a fresh context (setup.c): every float of the
 * configuration and the calibration becomes a Q value here, once, by integer
 * operations on its bits; windows and kernels in Q30/Q15; the lag geometry;
 * estimates in the public (float-bit) form. */
#include "internal.h"

#define LOG2E_Q30 1549082005        /* log2(e)·2^30 */
#define DEG180_Q16 (180 << 16)

#define qf s_q

/* 2^-(a/b) in Q30 for a in Q30 and b in Q16 (b > 0). */
static int32_t exp2_neg_ratio(int64_t a_q30, int64_t b_q16)
{
    int64_t t = b_q16 > 0 ? (a_q30 * 4) / b_q16 : 0;    /* a/b in Q16 */
    if (t > 0x7fffffff) t = 0x7fffffff;
    return dhpsf_exp2_neg_q30((uint32_t)t);
}

void dhpsf_hann_q30(int32_t *w, int len)
{
    int i;
    for (i = 0; i < len; i++) {
        int32_t c, s;
        uint32_t ang = (uint32_t)((((uint64_t)i) << 32) / (uint64_t)(len - 1));
        dhpsf_sincos_q30(ang, &c, &s);
        w[i] = (int32_t)((((int64_t)1 << 30) - c) >> 1);
    }
}

/* Ĥ0 factor exp(−f²/(2σ̂²)) with f = k·scale/len (an integer: scale ≥ len,
 * both powers of two), σ̂ in Q16. */
static void gauss_q30(int32_t *g, int len, int count, int scale, int32_t sig_q16, int signed_index)
{
    const int64_t two_s2 = 2 * (((int64_t)sig_q16 * sig_q16) >> 16);   /* 2σ̂², Q16 */
    int i;
    for (i = 0; i < count; i++) {
        int64_t k = (signed_index && i >= len / 2) ? i - len : i, f = k * (scale / len);
        g[i] = exp2_neg_ratio(f * f * (int64_t)LOG2E_Q30, two_s2);   /* 2^-(f²·log2 e / 2σ̂²) */
    }
}

void dhpsf_setup_arith(dhpsf_ctx *ctx)
{
    const dhpsf_config *c = &ctx->cfg;
    int i;
    /* annulus: integer lag² bounds, inclusive */
    {
        int64_t lo = 2 * (int64_t)qf(c->annulus_lo_px, 16), hi = 2 * (int64_t)qf(c->annulus_hi_px, 16);
        ctx->ann_lo2 = (int32_t)((lo * lo + (((int64_t)1 << 32) - 1)) >> 32);
        ctx->ann_hi2 = (int32_t)((hi * hi) >> 32);
    }
    /* smoothing kernel, Q15, summing to exactly 2^15 */
    {
        int64_t s = qf(c->smooth_px, 16), two_s2 = (s * s) >> 15;   /* 2s², Q16 */
        int32_t sum = 0;
        for (i = -ctx->ks; i <= ctx->ks; i++) {
            int32_t g = exp2_neg_ratio((int64_t)i * i * LOG2E_Q30, two_s2);
            ctx->gauss[i + ctx->ks] = g >> 15;
            sum += g >> 15;
        }
        for (i = 0; i < 2 * ctx->ks + 1; i++)
            ctx->gauss[i] = (int32_t)(((int64_t)ctx->gauss[i] << 15) / (sum > 0 ? sum : 1));
        sum = 0;
        for (i = 0; i < 2 * ctx->ks + 1; i++) sum += ctx->gauss[i];
        ctx->gauss[ctx->ks] += 32768 - sum;
    }
    ctx->conf_min = qf(c->conf_min, 16) > 0 ? qf(c->conf_min, 16) : 0;   /* negative: every tile with a peak */
    ctx->tex_on = qf(c->tex_min, 16) > 0;
    ctx->sigma_on = qf(c->max_sigma_mm, 16) > 0;
    ctx->max_sigma = qf(c->max_sigma_mm, 16);
    ctx->tex_min = ((int64_t)qf(c->tex_min, 16) * 24204406) >> 16;   /* nats → log2 Q24 (2^24/ln 2), as s.logp */
    ctx->conf_min_annulus = DHPSF_CONF_MIN_ANNULUS << 16;
    {
        const int32_t rc = qf(c->smooth_px, 16) > 98304 ? qf(c->smooth_px, 16) : 98304;   /* max(1.5, s), Q16 */
        ctx->cog_r2 = (int32_t)(((int64_t)rc * rc) >> 16);
        ctx->cog_irad = (rc + 65535) >> 16;
    }
    /* 0: measured per tile (wiener_q31.c) */
    ctx->inv_snr = qf(c->wiener_snr, 8) > 0 ? (int32_t)(((int64_t)1 << 38) / qf(c->wiener_snr, 8)) : 0;
    if (!c->depth_only) {
        const int big = ctx->m > ctx->n ? ctx->m : ctx->n;
        const int32_t sig = qf(c->wiener_sigma, 16);
        /* Ĥ0² = 2^-(f²·log2 e/σ̂²) at ring centres f = (i + ½)·big/90 */
        const int64_t sig2 = ((int64_t)sig * sig) >> 16;   /* σ̂², Q16 */
        gauss_q30(ctx->g_m, ctx->m, ctx->m, big, sig, 1);
        gauss_q30(ctx->g_n, ctx->n, ctx->nh, big, sig, 0);
        for (i = 0; i < DHPSF_RINGS; i++) {
            int64_t f2 = ((int64_t)(2 * i + 1) * big) * ((int64_t)(2 * i + 1) * big);  /* (180 f)² */
            int64_t f2q = (f2 << 16) / 32400, t = sig2 > 0 ? ((f2q / 64) * 94548) / (sig2 / 64 > 0 ? sig2 / 64 : 1) : 0;
            ctx->ring_g2[i] = dhpsf_exp2_neg_q30(t > 0xffffffffLL ? 0xffffffffu : (uint32_t)t);
        }
    }
}

/* The calibration in Q formats, converted once into the workspace. */
void dhpsf_setup_tab(dhpsf_ctx *ctx)
{
    const dhpsf_calib *cal = ctx->cal;
    const int n = cal->n;
    int32_t *theta = ctx->qtab, *z = theta + n, *p = z + n;
    dhpsf_tab *q = &ctx->tab;
    int i, ch;
    for (i = 0; i < n; i++) {
        theta[i] = qf(cal->theta_deg[i], 16);
        z[i] = qf(cal->z_mm[i], 8);
        p[i] = qf(cal->p_px[i], 16);
    }
    q->theta = theta; q->z = z; q->p = p;
    for (ch = 0; ch < 3; ch++) {
        int32_t *tc = p + n + 2 * ch * n, *pc = tc + n;
        q->theta_ch[ch] = theta;
        q->p_ch[ch] = p;
        if (cal->channels != 3) continue;
        for (i = 0; i < n; i++) {
            tc[i] = qf(cal->theta_ch[ch][i], 16);
            pc[i] = qf(cal->p_ch[ch][i], 16);
        }
        q->theta_ch[ch] = tc;
        q->p_ch[ch] = pc;
    }
    q->theta_min = qf(cal->theta_min_deg, 16);
    q->theta_max = qf(cal->theta_max_deg, 16);
    q->dir = theta[n - 1] > theta[0] ? 1 : -1;
}

/* 3·π/√6 / ln 2 = 5.5509 (Q16 363783) times √(1/a + 1/b), log2 Q24; plus
 * log2(2) = 1 when factor2 */
int32_t dhpsf_se3(int64_t a, int64_t b, int factor2)
{
    const uint64_t x = (uint64_t)(((a + b) << 40) / (a * b));
    return (int32_t)((factor2 ? ((int64_t)1 << 24) : 0) + ((((int64_t)dhpsf_isqrt64(x) << 4) * 363783) >> 16));
}

/* atan2 by CORDIC; u * 65536, not u << 16: u may be negative */
int32_t dhpsf_lag_angle(int u, int v)
{
    int64_t th = (int64_t)(((uint64_t)dhpsf_atan2_bam(v * 65536, u * 65536) * 360u) >> 16);
    while (th >= DEG180_Q16) th -= DEG180_Q16;
    return (int32_t)th;
}

int32_t dhpsf_lag_radius(int rr) { return (int32_t)dhpsf_isqrt64((uint64_t)rr << 32); }

void dhpsf_est_public(const dhpsf_est *e, dhpsf_tile *t)
{
    const uint32_t nan = 0x7fc00000u;
    t->theta_deg = s_fbits(e->has_peak ? dhpsf_q_to_f32bits(e->theta, 16) : nan);
    t->p_px = s_fbits(e->has_peak ? dhpsf_q_to_f32bits(e->p, 16) : nan);
    t->conf = s_fbits(dhpsf_q_to_f32bits(e->conf, 16));
    t->z_mm = s_fbits(e->valid ? dhpsf_q_to_f32bits(e->z, 8) : nan);
    t->valid = e->valid;
    t->sigma_mm = s_fbits(e->valid ? dhpsf_q_to_f32bits(e->sigma, 16) : nan);
}
