/* Power cepstrum estimator, fixed build (method: cepstrum_f32.c).
 *  power     |F|² in uint64 (F int32)
 *  log       log2(|F|² + ε), Q24; ε = peak·2^-20
 *  cepstrum  Q24 (KissFFT's scaled inverse makes it the normalised one)
 *  kernel    Q15; θ, p, conf Q16 */
#include "internal.h"
#include "fixmath.h"

static void smooth(const dhpsf_ctx *ctx, int32_t *a, int32_t *tmp, int w)
{
    const int ks = ctx->ks;
    const int32_t *g = ctx->gauss + ks;
    int v, u, t;
    for (v = 0; v < w; v++)
        for (u = 0; u < w; u++) {
            int64_t s = 0;
            int t0 = u - ks < 0 ? -u : -ks, t1 = u + ks >= w ? w - 1 - u : ks;
            for (t = t0; t <= t1; t++) s += (int64_t)g[t] * a[v * w + u + t];
            tmp[v * w + u] = (int32_t)((s + 16384) >> 15);
        }
    for (v = 0; v < w; v++) {
        int t0 = v - ks < 0 ? -v : -ks, t1 = v + ks >= w ? w - 1 - v : ks;
        for (u = 0; u < w; u++) {
            int64_t s = 0;
            for (t = t0; t <= t1; t++) s += (int64_t)g[t] * tmp[(v + t) * w + u];
            a[v * w + u] = (int32_t)((s + 16384) >> 15);
        }
    }
}

/* Sub-pixel offset of a log-parabola through three positive samples, Q16. */
static int32_t gauss_offset(int32_t fl, int32_t f0, int32_t fr)
{
    int32_t a, b, c;
    int64_t den;
    /* only through a true local maximum, which bounds the offset by ±½ */
    if (fl <= 0 || f0 <= 0 || fr <= 0 || f0 < fl || f0 < fr) return 0;
    a = dhpsf_log2_q24((uint64_t)fl);
    b = dhpsf_log2_q24((uint64_t)f0);
    c = dhpsf_log2_q24((uint64_t)fr);
    den = (int64_t)a - 2 * (int64_t)b + c;
    if (den >= 0) return 0;
    return (int32_t)((((int64_t)a - c) * 32768) / den);
}

void dhpsf_cepstrum_estimate_q31(dhpsf_ctx *ctx, dhpsf_est *out, int locus)
{
    dhpsf_scratch *s = &ctx->s;
    const int r = ctx->r, w = 2 * r + 1, total = ctx->nh * ctx->m;
    const int32_t lo2 = ctx->ann_lo2, hi2 = ctx->ann_hi2;
    int32_t *cep = s->cep, best = INT32_MIN, med, mad, rival;
    uint64_t peak = 0, eps;
    int64_t sw = 0, su = 0, sv = 0, spread;
    int32_t su_q16, sv_q16;
    int i, u, v, nsel = 0, bu = 0, bv = 0, irc;

    for (i = 0; i < total; i++) {
        const dhpsf_cpx z = s->spec[i];
        uint64_t pw = (uint64_t)((int64_t)z.r * z.r) + (uint64_t)((int64_t)z.i * z.i);
        if (pw > peak) peak = pw;
    }
    eps = (peak >> 20) + 1;
    for (i = 0; i < total; i++) {
        const dhpsf_cpx z = s->spec[i];
        uint64_t pw = (uint64_t)((int64_t)z.r * z.r) + (uint64_t)((int64_t)z.i * z.i);
        s->logp[i] = dhpsf_log2_q24(pw + eps);
    }
    dhpsf_fft2_inverse_sym_partial(&ctx->fft, s->logp, r, s->colbuf, s->cep_rows, s->rowout, cep);

    for (v = -r; v <= r; v++)
        for (u = -r; u <= r; u++) {
            int32_t rr = u * u + v * v;
            if (rr < lo2 || rr > hi2) cep[(v + r) * w + (u + r)] = 0;
        }
    smooth(ctx, cep, s->cep_tmp, w);

    for (v = 0; v <= r; v++)
        for (u = -r; u <= r; u++) {
            int32_t rr = u * u + v * v, val;
            int mk;
            if (rr < lo2 || rr > hi2 || (v == 0 && u <= 0)) continue;
            val = cep[(v + r) * w + (u + r)];
            s->sel[nsel++] = val;
            mk = locus ? ctx->locus[(v + r) * w + (u + r)] : LOCUS_BAND;
            if (mk == LOCUS_BAND && val > best) { best = val; bu = u; bv = v; }
        }
    out->theta = 0; out->p = 0; out->conf = 0; out->z = 0; out->valid = 0; out->has_peak = 0;
    if (nsel < 8 || s->flat || best == INT32_MIN) return;
    med = dhpsf_median(s->sel, nsel);
    for (i = 0; i < nsel; i++) {
        int64_t d = (int64_t)s->sel[i] - med;
        s->sel[i] = dhpsf_sat32(d < 0 ? -d : d);
    }
    mad = dhpsf_median(s->sel, nsel);
    spread = ((int64_t)mad * 14826) / 10000;       /* 1.4826·MAD */
    if (best <= med || spread <= 0) return;
    /* margin over the strongest rival (cepstrum_f32.c) */
    rival = med;
    if (locus) {
        const int g2 = ctx->locus_guard2;
        for (v = 0; v <= r; v++)
            for (u = -r; u <= r; u++) {
                int mk = ctx->locus[(v + r) * w + (u + r)], d1, d2;
                int32_t val;
                if (mk == LOCUS_NONE || mk == LOCUS_GUARD) continue;
                val = cep[(v + r) * w + (u + r)];
                if (val <= rival) continue;
                if (mk == LOCUS_BAND) {
                    d1 = (u - bu) * (u - bu) + (v - bv) * (v - bv);
                    d2 = (u + bu) * (u + bu) + (v + bv) * (v + bv);
                    if (d1 <= g2 || d2 <= g2) continue;
                }
                rival = val;
            }
    }
    out->conf = dhpsf_sat32((((int64_t)best - rival) * 65536) / spread);

    if (ctx->cfg.peak == DHPSF_PEAK_FIT) {
        const int32_t *pk = cep + (bv + r) * w + (bu + r);
        su_q16 = bu * 65536 + gauss_offset(pk[-1] - med, pk[0] - med, pk[1] - med);
        sv_q16 = bv * 65536 + gauss_offset(pk[-w] - med, pk[0] - med, pk[w] - med);
    } else {
        /* centre of gravity of the s-neighbourhood above the annulus median */
        int32_t s_q16 = ctx->cog_radius, rc2;     /* max(1.5, s), Q16 */
        rc2 = (int32_t)(((int64_t)s_q16 * s_q16) >> 16);
        irc = (s_q16 + 65535) >> 16;
        for (v = bv - irc; v <= bv + irc; v++)
            for (u = bu - irc; u <= bu + irc; u++) {
                int32_t d2 = ((u - bu) * (u - bu) + (v - bv) * (v - bv)) * 65536;
                int64_t wgt;
                if (d2 > rc2 || u < -r || u > r || v < -r || v > r) continue;
                wgt = (int64_t)cep[(v + r) * w + (u + r)] - med;
                if (wgt <= 0) continue;
                sw += wgt; su += wgt * u; sv += wgt * v;
            }
        if (sw > 0) {
            su_q16 = (int32_t)((su * 65536) / sw);
            sv_q16 = (int32_t)((sv * 65536) / sw);
        } else {
            su_q16 = bu * 65536;
            sv_q16 = bv * 65536;
        }
    }
    {
        uint32_t bam = dhpsf_atan2_bam(sv_q16, su_q16);
        int64_t th = (int64_t)(((uint64_t)bam * 360u) >> 16);     /* Q16 degrees, [0, 360) */
        while (th >= (180 << 16)) th -= 180 << 16;
        out->theta = (int32_t)th;
        out->p = (int32_t)(dhpsf_isqrt64((uint64_t)((int64_t)su_q16 * su_q16 + (int64_t)sv_q16 * sv_q16)) / 2);
        out->has_peak = 1;
    }
    out->valid = out->conf >= (locus ? ctx->conf_min : ctx->conf_min_annulus);
}
