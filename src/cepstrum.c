/* Power cepstrum estimator of the lobe pair (docs/algorithm.md §2.2–2.5),
 * both builds (arith.h). The pair d = p·(cos θ, sin θ) puts a
 * point-symmetric pair of positive cepstral peaks at lag ±2d; we search one
 * half-plane of the annulus. The log power and the polar form of the peak
 * are the arithmetic's own (cepstrum_{f32,q31}.c). */
#include "internal.h"

/* In-place separable Gaussian over the w×w region (zero outside). */
static void smooth(const dhpsf_ctx *ctx, dhpsf_s *a, dhpsf_s *tmp, int w)
{
    const int ks = ctx->ks;
    const dhpsf_s *g = ctx->gauss + ks;
    int v, u, t;
    for (v = 0; v < w; v++)
        for (u = 0; u < w; u++) {
            dhpsf_w s = 0;
            const int t0 = u - ks < 0 ? -u : -ks, t1 = u + ks >= w ? w - 1 - u : ks;
            for (t = t0; t <= t1; t++) s += S_KMUL(g[t], a[v * w + u + t]);
            tmp[v * w + u] = S_KROUND(s);
        }
    for (v = 0; v < w; v++) {
        const int t0 = v - ks < 0 ? -v : -ks, t1 = v + ks >= w ? w - 1 - v : ks;
        for (u = 0; u < w; u++) {
            dhpsf_w s = 0;
            for (t = t0; t <= t1; t++) s += S_KMUL(g[t], tmp[(v + t) * w + u]);
            a[v * w + u] = S_KROUND(s);
        }
    }
}

/* Sub-pixel offset of a log-parabola (a Gaussian) through three samples
 * above the median: unbiased for a Gaussian-shaped peak, where the centre of
 * gravity of a window is pulled towards the integer peak. Only through a
 * true local maximum (its neighbours may lie outside the searched
 * half-annulus), which bounds the offset by ±½. */
static dhpsf_s fit_offset(dhpsf_s fl, dhpsf_s f0, dhpsf_s fr)
{
    dhpsf_s a, b, c;
    dhpsf_w den;
    if (!(fl > 0 && f0 > 0 && fr > 0 && f0 >= fl && f0 >= fr)) return 0;
    a = dhpsf_log_peak(fl);
    b = dhpsf_log_peak(f0);
    c = dhpsf_log_peak(fr);
    den = (dhpsf_w)a - 2 * (dhpsf_w)b + c;
    if (!(den < 0)) return 0;
#if DHPSF_FIXED
    return (int32_t)((((int64_t)a - c) * 32768) / den);        /* Q16 */
#else
    return 0.5f * (a - c) / den;
#endif
}

/* First k in [0, m/2] whose ring (ring_of's column rc) is at least r,
 * m/2 + 1 if none: along a column the ring grows with |k| up to k = m/2 and
 * is the same at k and m − k. */
static int ring_from(const unsigned char *rc, int m, int r)
{
    int a = 0, b = m / 2 + 1;
    while (a < b) {
        const int h = (a + b) / 2;
        if (rc[h] >= r) b = h; else a = h + 1;
    }
    return a;
}

/* Σ of n log powers at the samples' precision (a run of one column, n <= M) */
static dhpsf_d run_sum(const dhpsf_s *lp, int n)
{
    dhpsf_w s = 0;
    int i;
    for (i = 0; i < n; i++) s += lp[i];
    return (dhpsf_d)s;
}

/* Is there signal? The tile's mean log power over the rings that carry the
 * lobe pair (tex_lo..tex_hi, setup.c) against what noise alone would give
 * there, the noise measured on the noise band (the rings above the optical
 * cut-off that the Wiener filter measures the noise on: ring_noise,
 * rings.c). With noise only the difference is ≈ 0 up to a few hundredths
 * of a nat; with texture it is the band's mean log(1 + S/N). Nothing else
 * decides "flat".
 * Which log power: the cepstrum's own (s.logp) has a floor ε 60 dB below
 * the tile's peak (dhpsf_log_power). Where ε is above the noise N (a bright
 * frame: up to 14 N on the development cases; a noise-free one) the
 * cepstrum sees nothing below ε, so the floored band is compared with the
 * floored noise band, as it always was; a noise-free gradient's window
 * leakage then stays flat (tests/unit/test_cepstrum.c, the ramp). Where ε
 * is below N (a dim frame: 0.01 to 0.6 N) the floor lifts the noise's logs
 * far more than the band's bright bins' (log(N·X + ε) for X exponential):
 * the floored difference read up to 0.4 nat less than the band carries, and
 * a dim 8-bit frame lost half its right tiles to "flat" (c28, issue 18);
 * there the band's logs are of the power itself and the noise's mean log
 * is that of white noise of the band's mean power, log N̄ − γ. Both are
 * unbiased for noise alone, so the switch moves no flat tile. The bins of
 * one spectrum column (ring_of's layout) fall into runs of one class. */
#if DHPSF_FIXED
#define TEX_GAMMA 13971162              /* γ/ln 2 in log2 Q24 */
#else
#define TEX_GAMMA 0.5772156649015329    /* γ, nats */
#endif

static int textured(const dhpsf_ctx *ctx, dhpsf_pow peak)
{
    const int m = ctx->m, nh = ctx->nh, h = m / 2;
    const dhpsf_cpx *spec = ctx->s.spec;
    const dhpsf_s *lp = ctx->s.logp;
    dhpsf_d fb = 0, fn = 0, sb = 0, pn = 0, lmean;
    int c, r, nb = 0, nn = 0;
    if (!ctx->tex_on) return 1;
    for (c = 0; c < nh; c++) {
        const size_t o = (size_t)c * m;
        const unsigned char *rc = ctx->ring_of + o;
        const int ka = ring_from(rc, m, ctx->tex_lo), kb = ring_from(rc, m, ctx->tex_hi + 1);
        const int kn = ring_from(rc, m, ctx->ring_noise);
        /* the band: k in [ka, kb) and its mirror m − k (k = 0 and m/2 have none) */
        int run[2][2];
        run[0][0] = ka; run[0][1] = kb;
        run[1][0] = m - (kb > h ? h : kb) + 1; run[1][1] = m - (ka < 1 ? 1 : ka) + 1;
        for (r = 0; r < 2; r++) {
            const int k0 = r ? (run[1][0] > h ? run[1][0] : h + 1) : run[0][0], k1 = run[r][1];
            if (k1 <= k0) continue;
            fb += run_sum(lp + o + k0, k1 - k0);
            sb += dhpsf_log_power_sum(spec + o + k0, k1 - k0);
            nb += k1 - k0;
        }
        /* the noise band: k in [kn, m − kn] */
        if (kn <= h) {
            const int k0 = kn, k1 = kn == 0 ? m : m - kn + 1;
            fn += run_sum(lp + o + k0, k1 - k0);
            pn += dhpsf_power_sum(spec + o + k0, k1 - k0);
            nn += k1 - k0;
        }
    }
    if (nb == 0 || nn == 0) return 1;
    lmean = dhpsf_log_mean_power(pn, nn);
    return dhpsf_floor_mix(lmean - dhpsf_log_floor(peak), fb / nb - fn / nn, sb / nb - (lmean - TEX_GAMMA)) >=
           ctx->tex_min;
}

/* How sharply the smoothed cepstrum falls off the peak at lag (bu, bv) across
 * the lag direction, the direction a rotation moves it in: minus the second
 * difference along the tangent, in cepstrum units per lag². Not positive
 * (no usable curvature) when the peak touches the region's edge. */
static dhpsf_w tangential_curvature(const dhpsf_s *cep, int r, int bu, int bv)
{
    const int w = 2 * r + 1;
    const dhpsf_s *pk = cep + (bv + r) * w + (bu + r);
    const int l2 = bu * bu + bv * bv;
    dhpsf_w cu, cv, cross;
    if (bu <= -r || bu >= r || bv <= -r || bv >= r || l2 == 0) return 0;
    cu = 2 * (dhpsf_w)pk[0] - pk[-1] - pk[1];
    cv = 2 * (dhpsf_w)pk[0] - pk[-w] - pk[w];
    /* 4·∂²f/∂u∂v */
    cross = (dhpsf_w)pk[w + 1] + pk[-w - 1] - pk[-w + 1] - pk[w - 1];
    /* tangent t = (−bv, bu)/|lag|: −f_tt = (bv²·cu + bu²·cv + bu·bv·cross/2)/|lag|² */
    return ((dhpsf_w)bv * bv * cu + (dhpsf_w)bu * bu * cv + (dhpsf_w)bu * bv * cross / 2) / l2;
}

void dhpsf_cepstrum_estimate(dhpsf_ctx *ctx, dhpsf_est *out, int locus)
{
    dhpsf_scratch *s = &ctx->s;
    const int r = ctx->r, w = 2 * r + 1;
    const dhpsf_s lo2 = ctx->ann_lo2, hi2 = ctx->ann_hi2;
    dhpsf_s *cep = s->cep, best = S_MIN, med, mad, rival, su_px, sv_px;
    dhpsf_w spread;
    int i, u, v, nsel = 0, bu = 0, bv = 0, tex = 1, off_top = 0;

    {
        dhpsf_pow peak = 0;
        for (i = 0; i < ctx->nh * ctx->m; i++) {
            const dhpsf_pow pw = s_power(s->spec[i]);
            if (pw > peak) peak = pw;
        }
        dhpsf_log_power(ctx, peak);
        if (locus) tex = textured(ctx, peak);
    }
    dhpsf_fft2_inverse_sym_partial(&ctx->fft, s->logp, r, s->colbuf, s->cep_rows, s->rowout, cep);

    for (v = -r; v <= r; v++)
        for (u = -r; u <= r; u++) {
            const dhpsf_s rr = (dhpsf_s)(u * u + v * v);
            if (rr < lo2 || rr > hi2) cep[(v + r) * w + (u + r)] = 0;
        }
    smooth(ctx, cep, s->cep_tmp, w);

    /* The pair's peak is searched on the calibrated locus (lags within the
     * band around 2·p(θ), LOCUS_BAND) when `locus` is set; the median and
     * spread are the whole half-annulus's. */
    for (v = 0; v <= r; v++)
        for (u = -r; u <= r; u++) {
            const dhpsf_s rr = (dhpsf_s)(u * u + v * v);
            dhpsf_s val;
            int mk;
            if (rr < lo2 || rr > hi2 || (v == 0 && u <= 0)) continue;
            val = cep[(v + r) * w + (u + r)];
            s->sel[nsel++] = val;
            mk = locus ? ctx->locus[(v + r) * w + (u + r)] : LOCUS_BAND;
            if (mk == LOCUS_BAND && val > best) { best = val; bu = u; bv = v; }
        }
    out->theta = S_UNDEF; out->p = S_UNDEF; out->conf = 0; out->z = S_UNDEF; out->sigma = 0; out->sig0 = 0; out->valid = 0; out->has_peak = 0;
    /* s->flat: the fixed build found no texture above the rounding of the mean */
    if (nsel < 8 || s->flat || best == S_MIN) return;
    med = dhpsf_median(s->sel, nsel);
    for (i = 0; i < nsel; i++) s->sel[i] = s_abs_diff(s->sel[i], med);
    mad = dhpsf_median(s->sel, nsel);
    spread = S_SPREAD(mad);
    if (!(best > med) || !(spread > 0)) return;
    /* Which depth? The locus peak. Its confidence is its margin over the
     * strongest other place on the locus (farther than the guard: another
     * angle, so another depth), in units of the annulus's robust spread:
     * only a second depth of equal standing makes a tile ambiguous (a
     * periodic texture whose period falls on the locus). Lags off the locus
     * (an object's periodicity, a straight edge, a second surface's
     * texture) are no depth and no rival, unless one stands above the locus
     * peak: then the pair cannot be told from the object's period (off_top). */
    rival = med;
    if (locus) {
        const int g2 = ctx->locus_guard2;
        for (v = 0; v <= r; v++)
            for (u = -r; u <= r; u++) {
                const int mk = ctx->locus[(v + r) * w + (u + r)];
                dhpsf_s val;
                if (mk == LOCUS_OFF && cep[(v + r) * w + (u + r)] > best) off_top = 1;
                if (mk != LOCUS_BAND) continue;
                val = cep[(v + r) * w + (u + r)];
                if (!(val > rival)) continue;
                {
                    const int d1 = (u - bu) * (u - bu) + (v - bv) * (v - bv);
                    const int d2 = (u + bu) * (u + bu) + (v + bv) * (v + bv); /* point symmetry across v = 0 */
                    if (d1 <= g2 || d2 <= g2) continue;
                }
                rival = val;
            }
    }
    out->conf = S_CONF(best, rival, spread);

    if (ctx->cfg.peak == DHPSF_PEAK_FIT) {
        const dhpsf_s *pk = cep + (bv + r) * w + (bu + r);
        su_px = S_PX(bu) + fit_offset(pk[-1] - med, pk[0] - med, pk[1] - med);
        sv_px = S_PX(bv) + fit_offset(pk[-w] - med, pk[0] - med, pk[w] - med);
    } else {
        /* Centre of gravity of the s-neighbourhood above the annulus median;
         * it may cross v = 0, which the full stored region allows. */
        const int irc = ctx->cog_irad;
        dhpsf_w sw = 0, su = 0, sv = 0;
        for (v = bv - irc; v <= bv + irc; v++)
            for (u = bu - irc; u <= bu + irc; u++) {
                const int d2 = (u - bu) * (u - bu) + (v - bv) * (v - bv);
                dhpsf_w wgt;
                if (S_LAG2(d2) > ctx->cog_r2 || u < -r || u > r || v < -r || v > r) continue;
                wgt = (dhpsf_w)cep[(v + r) * w + (u + r)] - med;
                if (!(wgt > 0)) continue;
                sw += wgt; su += wgt * u; sv += wgt * v;
            }
        if (sw > 0) {
            su_px = S_DIV_PX(su, sw);
            sv_px = S_DIV_PX(sv, sw);
        } else {
            su_px = S_PX(bu);
            sv_px = S_PX(bv);
        }
    }
    dhpsf_peak_polar(su_px, sv_px, &out->theta, &out->p);
    /* the peak's own angular uncertainty (degrees): noise over sharpness at
     * the lobe pair's radius; sigma.c turns it into millimetres */
    out->sigma = s_sig_peak(spread, tangential_curvature(cep, r, bu, bv), out->p);
    out->has_peak = 1;
    out->valid = tex && (!off_top || ctx->conf_min == 0) && out->conf >= (locus ? ctx->conf_min : ctx->conf_min_annulus);
}
