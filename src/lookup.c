/* The calibration looked up per tile, both builds (arith.h), on the table
 * in the build's units (ctx->tab): θ -> z, p for a depth; z -> θ, p of a
 * colour channel for its restoration. The float build's answers are
 * dhpsf_calib_z's and dhpsf_calib_at_z's (calib.c); the fixed build's are
 * the same interpolation in Q16 degrees, Q8 mm and Q16 px. */
#include "internal.h"

/* Index lo with t[lo] <= v <= t[lo+1] along direction dir. */
static int bracket(const dhpsf_s *t, int n, dhpsf_w v, int dir)
{
    int lo = 0, hi = n - 1;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if ((t[mid] <= v) == (dir > 0)) lo = mid; else hi = mid;
    }
    return lo;
}

/* The table segment lo..lo+1 holding θ, unwrapped into *t; 0 outside the
 * calibrated range. */
static int segment(const dhpsf_ctx *ctx, dhpsf_s theta, dhpsf_w *t, int *lo)
{
    const dhpsf_tab *q = &ctx->tab;
    *t = theta;
#if !DHPSF_FIXED
    if (theta != theta) return 0;   /* NaN */
#endif
    /* the one unwrapped θ + k·180° inside the calibrated range (span < 180°) */
    while (*t < q->theta_min) *t += S_DEG180;
    while (*t - S_DEG180 >= q->theta_min) *t -= S_DEG180;
    if (*t > q->theta_max) return 0;
    *lo = bracket(q->theta, ctx->cal->n, *t, q->dir);
    return 1;
}

int dhpsf_lookup_z(const dhpsf_ctx *ctx, dhpsf_s theta, dhpsf_s *z, dhpsf_s *p)
{
    const dhpsf_tab *q = &ctx->tab;
    dhpsf_w t, span;
    dhpsf_s f;
    int lo;
    if (!segment(ctx, theta, &t, &lo)) return 0;
    span = (dhpsf_w)q->theta[lo + 1] - q->theta[lo];
    f = span != 0 ? S_FRAC(t - q->theta[lo], span) : 0;
    if (f < 0) f = 0;
    if (f > S_FONE) f = S_FONE;
    *z = S_LERP(q->z[lo], q->z[lo + 1], f);
    *p = S_LERP(q->p[lo], q->p[lo + 1], f);
    return 1;
}

/* σ_θ·|dz/dθ| at sample i, the slope of the chord over its two neighbours:
 * a segment's own slope would jump at every sample, and a θ on either side
 * of one (the two builds' last digits) would get a different error bar */
static dhpsf_s sample_sigma(const dhpsf_ctx *ctx, int i, dhpsf_s sig_theta)
{
    const dhpsf_tab *q = &ctx->tab;
    const int a = i > 0 ? i - 1 : 0, b = i < ctx->cal->n - 1 ? i + 1 : ctx->cal->n - 1;
    return s_sig_slope(sig_theta, q->z[b] - q->z[a], q->theta[b] - q->theta[a]);
}

dhpsf_s dhpsf_lookup_sigma(const dhpsf_ctx *ctx, dhpsf_s theta, dhpsf_s sig_theta)
{
    const dhpsf_tab *q = &ctx->tab;
    dhpsf_w t, span;
    dhpsf_s f, s0, s1;
    int lo;
    if (!segment(ctx, theta, &t, &lo) || sig_theta == S_SIG_INF) return S_SIG_INF;
    s0 = sample_sigma(ctx, lo, sig_theta);
    s1 = sample_sigma(ctx, lo + 1, sig_theta);
    if (s0 == S_SIG_INF || s1 == S_SIG_INF) return S_SIG_INF;
    span = (dhpsf_w)q->theta[lo + 1] - q->theta[lo];
    f = span != 0 ? S_FRAC(t - q->theta[lo], span) : 0;
    if (f < 0) f = 0;
    if (f > S_FONE) f = S_FONE;
    return S_LERP(s0, s1, f);
}

void dhpsf_lookup_channel(const dhpsf_ctx *ctx, int c, dhpsf_s z, dhpsf_s *theta, dhpsf_s *p)
{
    const dhpsf_tab *q = &ctx->tab;
    const int n = ctx->cal->n;
    const dhpsf_s *th = ctx->cal->channels == 3 ? q->theta_ch[c] : q->theta;
    const dhpsf_s *pp = ctx->cal->channels == 3 ? q->p_ch[c] : q->p;
    dhpsf_s f, t;
    int lo;
    if (z < q->z[0]) z = q->z[0];
    if (z > q->z[n - 1]) z = q->z[n - 1];
    lo = bracket(q->z, n, z, 1);
    /* fixed: samples closer than one Q8 step share a value, no division by zero */
    f = q->z[lo + 1] > q->z[lo] ? S_FRAC(z - q->z[lo], (dhpsf_w)q->z[lo + 1] - q->z[lo]) : 0;
    t = S_LERP(th[lo], th[lo + 1], f);
    *p = S_LERP(pp[lo], pp[lo + 1], f);
    /* back into [0, 180) like a measured orientation */
    while (t >= S_DEG180) t -= S_DEG180;
    while (t < 0) t += S_DEG180;
    *theta = t;
}
