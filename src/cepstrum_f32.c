/* Power cepstrum estimator of the lobe pair (docs/algorithm.md §2.2–2.5).
 * The pair d = p·(cos θ, sin θ) puts a point-symmetric pair of positive
 * cepstral peaks at lag ±2d; we search one half-plane of the annulus. */
#include <math.h>
#include "internal.h"

/* In-place separable Gaussian over the w×w region (zero outside). */
static void smooth(const dhpsf_ctx *ctx, float *a, float *tmp, int w)
{
    const int ks = ctx->ks;
    const float *g = ctx->gauss + ks;
    int v, u, t;
    for (v = 0; v < w; v++)
        for (u = 0; u < w; u++) {
            float s = 0.0f;
            int t0 = u - ks < 0 ? -u : -ks, t1 = u + ks >= w ? w - 1 - u : ks;
            for (t = t0; t <= t1; t++) s += g[t] * a[v * w + u + t];
            tmp[v * w + u] = s;
        }
    for (v = 0; v < w; v++) {
        int t0 = v - ks < 0 ? -v : -ks, t1 = v + ks >= w ? w - 1 - v : ks;
        for (u = 0; u < w; u++) {
            float s = 0.0f;
            for (t = t0; t <= t1; t++) s += g[t] * tmp[(v + t) * w + u];
            a[v * w + u] = s;
        }
    }
}

void dhpsf_cepstrum_estimate_f32(dhpsf_ctx *ctx, dhpsf_est *out, int locus)
{
    dhpsf_scratch *s = &ctx->s;
    const int r = ctx->r, w = 2 * r + 1, total = ctx->nh * ctx->m;
    const float lo2 = ctx->ann_lo2, hi2 = ctx->ann_hi2;
    float *cep = s->cep, best = -INFINITY, med, mad, spread, rival, rc, sw = 0.0f, su = 0.0f, sv = 0.0f;
    int i, u, v, nsel = 0, bu = 0, bv = 0, irc;

    float peak = 0.0f, eps;
    for (i = 0; i < total; i++) {
        const dhpsf_cpx z = s->spec[i];
        float pw = z.r * z.r + z.i * z.i;
        s->logp[i] = pw;
        if (pw > peak) peak = pw;
    }
    /* ε relative to the spectrum's peak (docs/algorithm.md §2.2): a floor 60 dB
     * down that only keeps log() finite where the spectrum vanishes */
    eps = 1e-6f * peak + 1e-30f;
    for (i = 0; i < total; i++) s->logp[i] = logf(s->logp[i] + eps);
    dhpsf_fft2_inverse_sym_partial(&ctx->fft, s->logp, r, s->colbuf, s->cep_rows, s->rowout, cep);

    for (v = -r; v <= r; v++)
        for (u = -r; u <= r; u++) {
            float rr = (float)(u * u + v * v);
            if (rr < lo2 || rr > hi2) cep[(v + r) * w + (u + r)] = 0.0f;
        }
    smooth(ctx, cep, s->cep_tmp, w);

    /* The pair's peak is searched on the calibrated locus (lags within the
     * band around 2·p(θ), LOCUS_BAND) when `locus` is set; the median and
     * spread are the whole half-annulus's. */
    for (v = 0; v <= r; v++)
        for (u = -r; u <= r; u++) {
            float rr = (float)(u * u + v * v), val;
            int mk;
            if (rr < lo2 || rr > hi2 || (v == 0 && u <= 0)) continue;
            val = cep[(v + r) * w + (u + r)];
            s->sel[nsel++] = val;
            mk = locus ? ctx->locus[(v + r) * w + (u + r)] : LOCUS_BAND;
            if (mk == LOCUS_BAND && val > best) { best = val; bu = u; bv = v; }
        }
    out->theta = NAN; out->p = NAN; out->conf = 0.0f; out->z = NAN; out->valid = 0; out->has_peak = 0;
    if (nsel < 8 || best == -INFINITY) return;
    med = dhpsf_median(s->sel, nsel);
    for (i = 0; i < nsel; i++) s->sel[i] = fabsf(s->sel[i] - med);
    mad = dhpsf_median(s->sel, nsel);
    spread = 1.4826f * mad;
    if (!(best > med) || !(spread > 0.0f)) return;
    /* Confidence: the peak's margin over its strongest rival — any lag off
     * the locus (an object periodicity, a straight edge) or another place
     * on it farther than the guard — in units of the annulus's robust
     * spread. An ambiguous tile scores near zero whatever its peak height. */
    rival = med;
    if (locus) {
        const int g2 = ctx->locus_guard2;
        for (v = 0; v <= r; v++)
            for (u = -r; u <= r; u++) {
                int mk = ctx->locus[(v + r) * w + (u + r)], d1, d2;
                float val;
                if (mk == LOCUS_NONE || mk == LOCUS_GUARD) continue;
                val = cep[(v + r) * w + (u + r)];
                if (!(val > rival)) continue;
                if (mk == LOCUS_BAND) {
                    d1 = (u - bu) * (u - bu) + (v - bv) * (v - bv);
                    d2 = (u + bu) * (u + bu) + (v + bv) * (v + bv); /* point symmetry across v = 0 */
                    if (d1 <= g2 || d2 <= g2) continue;
                }
                rival = val;
            }
    }
    out->conf = (best - rival) / spread;

    /* Centre of gravity of the s-neighbourhood above the annulus median;
     * it may cross v = 0, which the full stored region allows. */
    rc = ctx->cog_radius;
    irc = (int)ceilf(rc);
    for (v = bv - irc; v <= bv + irc; v++)
        for (u = bu - irc; u <= bu + irc; u++) {
            float d2 = (float)((u - bu) * (u - bu) + (v - bv) * (v - bv)), wgt;
            if (d2 > rc * rc || u < -r || u > r || v < -r || v > r) continue;
            wgt = cep[(v + r) * w + (u + r)] - med;
            if (wgt <= 0.0f) continue;
            sw += wgt; su += wgt * (float)u; sv += wgt * (float)v;
        }
    if (!(sw > 0.0f)) { su = (float)bu; sv = (float)bv; sw = 1.0f; }
    su /= sw; sv /= sw;
    if (ctx->cfg.peak == DHPSF_PEAK_FIT) {
        /* Gaussian (log-parabola) fit through the peak and its 4-neighbours,
         * one axis at a time: unbiased for a Gaussian-shaped peak, where the
         * centre of gravity of a window is pulled towards the integer peak. */
        const float *pk = cep + (bv + r) * w + (bu + r);
        float f0 = pk[0] - med, fl = pk[-1] - med, fr = pk[1] - med, fu = pk[-w] - med, fd = pk[w] - med;
        su = (float)bu; sv = (float)bv;
        /* only through a true local maximum (its neighbours may lie outside
         * the searched half-annulus), which bounds the offset by ±½ */
        if (f0 > 0.0f && fl > 0.0f && fr > 0.0f && f0 >= fl && f0 >= fr) {
            float a = logf(fl), b = logf(f0), cc = logf(fr), den = a - 2.0f * b + cc;
            if (den < 0.0f) su += 0.5f * (a - cc) / den;
        }
        if (f0 > 0.0f && fu > 0.0f && fd > 0.0f && f0 >= fu && f0 >= fd) {
            float a = logf(fu), b = logf(f0), cc = logf(fd), den = a - 2.0f * b + cc;
            if (den < 0.0f) sv += 0.5f * (a - cc) / den;
        }
    }
    {
        float th = atan2f(sv, su) * 57.29577951f;
        if (th < 0.0f) th += 180.0f;
        if (th >= 180.0f) th -= 180.0f;
        out->theta = th;
        out->p = 0.5f * sqrtf(su * su + sv * sv);
        out->has_peak = 1;
    }
    out->valid = out->conf >= (locus ? ctx->conf_min : ctx->conf_min_annulus);
}
