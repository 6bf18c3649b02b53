/* The error bar of a tile's depth, both builds (arith.h): docs/accuracy.md,
 * "the σ model". Three measured parts, added in quadrature:
 *  - the locus peak's angular spread: the annulus's robust noise over the
 *    peak's curvature across the lag direction (cepstrum.c), at the lobe
 *    pair's radius, times K_PEAK;
 *  - the margin: K_CONF degrees over the confidence (a small margin over a
 *    second depth is a risk of the wrong peak), plus a floor of FLOOR_DEG
 *    (the calibration's own error, what the window does to θ(z));
 *  - the disagreement with the neighbouring tiles: how far the tile lies
 *    off the plane through an opposite pair of its valid neighbours (the
 *    pair that fits best: along a depth edge one pair still lies on the
 *    tile's surface), times K_NB.
 * The angular parts become millimetres with |dz/dθ| of the calibration at
 * the tile's θ. The constants are fitted on the development cases only by
 * eval/sigma_fit.py (which builds with DHPSF_SIGMA_RAW = 1: the tiles then
 * carry the raw peak spread in degrees and no σ limit applies). */
#include "internal.h"

/* eval/sigma_fit.py on the 24 development cases: the tile fit (935 valid
 * tiles) gave K_PEAK 0.411, FLOOR_DEG 3e-51 and K_NB 1.57; the margin's
 * term came out 2e-6 (the confidence says nothing the peak's spread does
 * not) and the floor 0, both kept at 0 in the model's form; then the pixel
 * stage's common factor LAMBDA */
#define K_PEAK (0.411 * LAMBDA)
#define K_CONF 0.0
#define CONF_FLOOR 0.25
#define FLOOR_DEG 0.0
#define K_NB (1.57 * LAMBDA)
#define LAMBDA 1.18

#ifndef DHPSF_SIGMA_RAW
#define DHPSF_SIGMA_RAW 0
#endif

void dhpsf_sigma_tile(const dhpsf_ctx *ctx, dhpsf_est *t)
{
    dhpsf_s peak, margin, conf;
    if (DHPSF_SIGMA_RAW) return;
    peak = t->sigma == S_SIG_INF ? S_SIG_INF : S_KM(t->sigma, S_K(K_PEAK));
    conf = t->conf > S_K(CONF_FLOOR) ? t->conf : S_K(CONF_FLOOR);
    margin = S_KDIV(S_K(K_CONF), conf);
    t->sigma = peak == S_SIG_INF ? S_SIG_INF
                                 : dhpsf_lookup_sigma(ctx, t->theta, s_hypot3(peak, margin, S_K(FLOOR_DEG)));
}

/* |z − (a + b)/2| of an opposite pair a, b of valid neighbours, the
 * smallest over the pairs; without a pair, the nearest single neighbour's
 * difference; 0 without any valid neighbour. z units. (The smallest over
 * pairs and single neighbours together, or with the singles only where fewer
 * than two pairs exist, made the outliers' term too small: the development
 * fit then leaned on the margin and a floor, median σ 3.2 and 3.0 mm
 * against 2.3 mm at the same coverage.) */
static dhpsf_s off_plane(const dhpsf_est *nb[8], dhpsf_s z)
{
    dhpsf_s best = 0;
    int i, found = 0;
    for (i = 0; i < 4; i++) {
        const dhpsf_est *a = nb[i], *b = nb[i + 4];
        dhpsf_s d;
        if (!a || !b) continue;
        d = s_abs_diff(z, S_MID(a->z, b->z));
        if (!found || d < best) best = d;
        found = 1;
    }
    if (found) return best;
    for (i = 0; i < 8; i++) {
        dhpsf_s d;
        if (!nb[i]) continue;
        d = s_abs_diff(z, nb[i]->z);
        if (!found || d < best) best = d;
        found = 1;
    }
    return best;
}

int dhpsf_sigma_final(const dhpsf_ctx *ctx, int r, int j, dhpsf_est *t)
{
    static const int dr[8] = { 0, -1, -1, -1, 0, 1, 1, 1 }, dc[8] = { -1, -1, 0, 1, 1, 1, 0, -1 };
    const int cols = ctx->ax.kr1 - ctx->ax.kr0 + 1, last = ctx->depth_rows_est - 1;
    const dhpsf_est *nb[8];
    int i;
    if (!t->valid) return 0;
    t->sig0 = t->sigma;
    if (DHPSF_SIGMA_RAW) return 1;
    for (i = 0; i < 8; i++) {
        const int rr = r + dr[i], jj = j + dc[i];
        const dhpsf_est *e;
        nb[i] = NULL;
        if (rr < 0 || rr > last || jj < 0 || jj >= cols) continue;
        e = ctx->raw + (size_t)(rr % ctx->raw_rows) * ctx->cols_cap + jj;
        if (e->valid) nb[i] = e;
    }
    if (t->sigma != S_SIG_INF) t->sigma = s_hypot3(t->sigma, S_KM(S_Z_TO_SIG(off_plane(nb, t->z)), S_K(K_NB)), 0);
    return !ctx->sigma_on || t->sigma <= ctx->max_sigma;
}
