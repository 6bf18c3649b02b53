/* Fixed build: the arithmetic-dependent part of dhpsf_init (every float of
 * the configuration and the calibration becomes a Q value here, once, by
 * integer operations on its bits), the calibration look-ups in Q formats and
 * the conversion of estimates to the public (float-bit) form. */
#include <string.h>
#include "internal.h"
#include "fixmath.h"

#define LOG2E_Q30 1549082005        /* log2(e)·2^30 */
#define DEG180_Q16 (180 << 16)

static int32_t qf(float v, int frac)
{
    uint32_t b;
    memcpy(&b, &v, sizeof b);
    return dhpsf_f32bits_to_q(b, frac, NULL);
}

static float fbits(uint32_t b)
{
    float f;
    memcpy(&f, &b, sizeof f);
    return f;
}

/* 2^-(a/b) in Q30 for a in Q30 and b in Q16 (b > 0). */
static int32_t exp2_neg_ratio(int64_t a_q30, int64_t b_q16)
{
    int64_t t = b_q16 > 0 ? (a_q30 * 4) / b_q16 : 0;    /* a/b in Q16 */
    if (t > 0x7fffffff) t = 0x7fffffff;
    return dhpsf_exp2_neg_q30((uint32_t)t);
}

static void hann_q30(int32_t *w, int len)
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

void dhpsf_setup_q31(dhpsf_ctx *ctx)
{
    const dhpsf_config *c = &ctx->cfg;
    const dhpsf_calib *cal = ctx->cal;
    const dhpsf_axis *a = &ctx->ax;
    dhpsf_qcal *q = &ctx->qcal;
    int i, x, ch;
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
    ctx->conf_min = qf(c->conf_min, 16);
    ctx->conf_min_annulus = DHPSF_CONF_MIN_ANNULUS << 16;
    ctx->cog_radius = qf(c->smooth_px, 16) > 98304 ? qf(c->smooth_px, 16) : 98304;
    /* 0: measured per tile (wiener_q31.c) */
    ctx->inv_snr = qf(c->wiener_snr, 8) > 0 ? (int32_t)(((int64_t)1 << 38) / qf(c->wiener_snr, 8)) : 0;
    hann_q30(ctx->win_m, ctx->m);
    hann_q30(ctx->win_n, ctx->n);
    {
        int64_t sm = 0, sn = 0;
        for (i = 0; i < ctx->m; i++) sm += ctx->win_m[i];
        for (i = 0; i < ctx->n; i++) sn += ctx->win_n[i];
        ctx->wsum_q16 = ((sm >> 14) * (sn >> 14)) >> 16;
    }
    /* the calibration in Q formats */
    for (i = 0; i < cal->n; i++) {
        q->theta[i] = qf(cal->theta_deg[i], 16);
        q->z[i] = qf(cal->z_mm[i], 8);
        q->p[i] = qf(cal->p_px[i], 16);
        if (cal->channels == 3)
            for (ch = 0; ch < 3; ch++) {
                q->theta_ch[ch][i] = qf(cal->theta_ch[ch][i], 16);
                q->p_ch[ch][i] = qf(cal->p_ch[ch][i], 16);
            }
    }
    q->theta_min = qf(cal->theta_min_deg, 16);
    q->theta_max = qf(cal->theta_max_deg, 16);
    q->dir = q->theta[cal->n - 1] > q->theta[0] ? 1 : -1;
    {
        int32_t mid = (int32_t)(((int64_t)q->theta_min + q->theta_max) / 2), z, p;
        mid %= DEG180_Q16;
        if (mid < 0) mid += DEG180_Q16;
        ctx->theta_fallback = mid;
        if (!dhpsf_lookup_z_q31(ctx, mid, &z, &p)) { z = q->z[cal->n / 2]; p = q->p[cal->n / 2]; }
        ctx->z_fallback = z;
        ctx->p_fallback = p;
    }
    if (!c->depth_only) {
        int big = ctx->m > ctx->n ? ctx->m : ctx->n, j;
        int32_t sig = qf(c->wiener_sigma, 16);
        gauss_q30(ctx->g_m, ctx->m, ctx->m, big, sig, 1);
        gauss_q30(ctx->g_n, ctx->n, ctx->nh, big, sig, 0);
        dhpsf_rings_setup(ctx);
        {
            /* Ĥ0² = 2^-(f²·log2 e/σ̂²) at ring centres f = (i + ½)·big/90 */
            const int64_t sig2 = ((int64_t)sig * sig) >> 16;   /* σ̂², Q16 */
            int nn = 0;
            for (i = 0; i < DHPSF_RINGS; i++) {
                int64_t f2 = ((int64_t)(2 * i + 1) * big) * ((int64_t)(2 * i + 1) * big);  /* (180 f)² */
                int64_t f2q = (f2 << 16) / 32400, t = sig2 > 0 ? ((f2q / 64) * 94548) / (sig2 / 64 > 0 ? sig2 / 64 : 1) : 0;
                ctx->ring_g2[i] = dhpsf_exp2_neg_q30(t > 0xffffffffLL ? 0xffffffffu : (uint32_t)t);
            }
            for (i = ctx->ring_noise; i < DHPSF_RINGS; i++) nn += ctx->ring_count[i];
            /* 3·π/√6 / ln 2 = 5.5509 (Q16 363783) times √(1/cnt + 1/nn), Q24 */
            for (i = 0; i < DHPSF_RINGS; i++) {
                int64_t cnt = ctx->ring_count[i];
                uint64_t x = cnt > 0 && nn > 0 ? (uint64_t)(((cnt + nn) << 40) / (cnt * nn)) : 0;
                ctx->ring_thr[i] = (int32_t)((((int64_t)dhpsf_isqrt64(x) << 4) * 363783) >> 16);
            }
            {
                /* the band's halves: a factor 2 (1.0 in log2, Q24) plus three
                 * standard errors, as in float (setup_f32.c) */
                int64_t nlo = 0, nhi = 0;
                for (i = ctx->ring_noise; i < DHPSF_RINGS; i++) *(i < DHPSF_BAND_MID ? &nlo : &nhi) += ctx->ring_count[i];
                if (nlo > 0 && nhi > 0) {
                    uint64_t x = (uint64_t)(((nlo + nhi) << 40) / (nlo * nhi));
                    ctx->band_thr = (int32_t)(((int64_t)1 << 24) + ((((int64_t)dhpsf_isqrt64(x) << 4) * 363783) >> 16));
                } else {
                    ctx->band_thr = INT32_MAX;
                }
            }
        }
        for (x = 0; x < c->width; x++) {
            int64_t sum = 0;
            for (j = ctx->rx.kr0; j <= ctx->rx.kr1; j++) {
                int off = x - j * ctx->rx.step;
                if (off >= 0 && off < ctx->n) sum += ctx->win_n[off];
            }
            ctx->wx[x] = (int32_t)(((int64_t)1 << 59) / (sum > 0 ? sum : 1));
        }
    }
    dhpsf_locus_setup_q31(ctx);
    for (x = 0; x < c->width; x++) {
        int d = x - a->tile / 2 - a->kr0 * a->step, j0;
        int32_t f;
        if (d <= 0) { j0 = 0; f = 0; }
        else { j0 = d / a->step; f = (int32_t)((((int64_t)(d - j0 * a->step)) << 16) / a->step); }
        if (j0 >= a->kr1 - a->kr0) { j0 = a->kr1 - a->kr0; f = 0; }
        ctx->col_j0[x] = j0;
        ctx->col_f[x] = f;
    }
}

/* Lag classes: the float build's rule (setup_f32.c) in Q16 lags. */
void dhpsf_locus_setup_q31(dhpsf_ctx *ctx)
{
    const int r = ctx->r, w = 2 * r + 1;
    const int64_t s = qf(ctx->cfg.smooth_px, 16), tol = 65536 + s, guard = tol + 2 * s, g = 2 * s + 131072;
    int u, v;
    ctx->locus_guard2 = (int)((g * g) >> 32);
    for (v = -r; v <= r; v++)
        for (u = -r; u <= r; u++) {
            const int32_t rr = u * u + v * v;
            unsigned char *mk = &ctx->locus[(v + r) * w + (u + r)];
            int64_t th, d;
            int32_t z, pc;
            if (rr < ctx->ann_lo2 || rr > ctx->ann_hi2 || v < 0 || (v == 0 && u <= 0)) { *mk = LOCUS_NONE; continue; }
            th = (int64_t)(((uint64_t)dhpsf_atan2_bam(v << 16, u << 16) * 360u) >> 16);
            while (th >= DEG180_Q16) th -= DEG180_Q16;
            *mk = LOCUS_OFF;
            if (!dhpsf_lookup_z_q31(ctx, (int32_t)th, &z, &pc)) continue;
            d = (int64_t)dhpsf_isqrt64((uint64_t)rr << 32) - 2 * (int64_t)pc;
            if (d < 0) d = -d;
            *mk = d <= tol ? LOCUS_BAND : (d <= guard ? LOCUS_GUARD : LOCUS_OFF);
        }
}

/* Index lo with table[lo] <= v <= table[lo+1] along direction dir. */
static int bracket(const int32_t *t, int n, int32_t v, int dir)
{
    int lo = 0, hi = n - 1;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if ((t[mid] <= v) == (dir > 0)) lo = mid; else hi = mid;
    }
    return lo;
}

static int32_t lerp(int32_t a, int32_t b, int32_t f_q16)
{
    return (int32_t)(a + (((int64_t)(b - a) * f_q16 + 32768) >> 16));
}

int dhpsf_lookup_z_q31(const dhpsf_ctx *ctx, int32_t theta, int32_t *z, int32_t *p)
{
    const dhpsf_qcal *q = &ctx->qcal;
    const int n = ctx->cal->n;
    int64_t t = theta, span;
    int lo;
    int32_t f;
    /* the one unwrapped θ + k·180° inside the calibrated range */
    while (t < q->theta_min) t += DEG180_Q16;
    while (t - DEG180_Q16 >= q->theta_min) t -= DEG180_Q16;
    if (t > q->theta_max) return 0;
    lo = bracket(q->theta, n, (int32_t)t, q->dir);
    span = (int64_t)q->theta[lo + 1] - q->theta[lo];
    f = span ? (int32_t)(((t - q->theta[lo]) * 65536) / span) : 0;
    if (f < 0) f = 0;
    if (f > 65536) f = 65536;
    *z = lerp(q->z[lo], q->z[lo + 1], f);
    *p = lerp(q->p[lo], q->p[lo + 1], f);
    return 1;
}

void dhpsf_lookup_channel_q31(const dhpsf_ctx *ctx, int c, int32_t z, int32_t *theta, int32_t *p)
{
    const dhpsf_qcal *q = &ctx->qcal;
    const int n = ctx->cal->n;
    const int32_t *th = ctx->cal->channels == 3 ? q->theta_ch[c] : q->theta;
    const int32_t *pp = ctx->cal->channels == 3 ? q->p_ch[c] : q->p;
    int lo;
    int32_t f;
    if (z < q->z[0]) z = q->z[0];
    if (z > q->z[n - 1]) z = q->z[n - 1];
    lo = bracket(q->z, n, z, 1);
    /* samples closer than one Q8 step share a value: no division by zero */
    f = q->z[lo + 1] > q->z[lo] ? (int32_t)((((int64_t)z - q->z[lo]) * 65536) / ((int64_t)q->z[lo + 1] - q->z[lo])) : 0;
    *theta = lerp(th[lo], th[lo + 1], f);
    *p = lerp(pp[lo], pp[lo + 1], f);
    /* back into [0, 180) like a measured orientation */
    *theta %= DEG180_Q16;
    if (*theta < 0) *theta += DEG180_Q16;
}

void dhpsf_est_public_q31(const dhpsf_est *e, dhpsf_tile *t)
{
    const uint32_t nan = 0x7fc00000u;
    t->theta_deg = fbits(e->has_peak ? dhpsf_q_to_f32bits(e->theta, 16) : nan);
    t->p_px = fbits(e->has_peak ? dhpsf_q_to_f32bits(e->p, 16) : nan);
    t->conf = fbits(dhpsf_q_to_f32bits(e->conf, 16));
    t->z_mm = fbits(e->valid ? dhpsf_q_to_f32bits(e->z, 8) : nan);
    t->valid = e->valid;
}
