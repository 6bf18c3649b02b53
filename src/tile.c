/* The tile cut and the overlap-add, both builds (arith.h).
 *
 * Outside the frame the image is mirrored (without repeating the edge
 * sample) for the restoration, which continues a flat region flatly and keeps
 * the border tiles' restoration well conditioned; for depth it is filled with
 * the mean of the tile's data region (its part inside, cut to the same extent
 * both ways; a mirror would hold the lobe pair at the opposite angle). The
 * tile's window-weighted mean μ is removed: (I − μ)·w is transformed, and
 * μ·w is added back after restoration. The spectrum then carries no DC or
 * window leakage (the cepstrum does not need them, and the Wiener filter must
 * not touch them: a flat region restores exactly to itself). */
#include "internal.h"

static int reflect(int i, int len)
{
    if (i < 0) i = -i;
    if (i >= len) i = 2 * len - 2 - i;
    return i;
}

/* The window-weighted mean of the tile's data region R (frame coordinates,
 * dhpsf_tile_data_region): a depth tile reaching past the edge is filled
 * with it. */
static dhpsf_s region_mean(const dhpsf_ctx *ctx, int plane, int y0, int x0, const int R[4])
{
    const int w = ctx->cfg.width;
    const int r0 = R[0] - y0, r1 = R[1] - y0, c0 = R[2] - x0, c1 = R[3] - x0;
    dhpsf_d s = 0, wr = 0, wc = 0;
    int r, c;
    for (c = c0; c < c1; c++) wc += ctx->win_n[c];
    for (r = r0; r < r1; r++) {
        const dhpsf_s *row = ctx->ring + ((size_t)plane * ctx->ring_rows + (size_t)((y0 + r) % ctx->ring_rows)) * w + x0;
        const dhpsf_s wm = ctx->win_m[r];
        dhpsf_d rs = 0;
        for (c = c0; c < c1; c++) rs += S_IM_TERM(row[c], wm, ctx->win_n[c]);
        s += S_IM_ROW(rs, wm);
        wr += wm;
    }
    return s_region_mean(s, wr, wc);
}

DHPSF_BODY dhpsf_s tile_extract_body(dhpsf_ctx *ctx, int plane, int y0, int x0, int fill)
{
    const int m = ctx->m, n = ctx->n, w = ctx->cfg.width, h = ctx->ay.len;
    const dhpsf_s *wn = ctx->win_n;
    const int inside = y0 >= 0 && x0 >= 0 && y0 + m <= h && x0 + n <= w;
    int d[8] = { 0, 0, 0, 0, 0, 0, 0, 0 };
    dhpsf_s f = 0, *txr = ctx->s.rowout;
    dhpsf_d e = 0;
    int r, c, c2 = 0, c3 = 0;
    fill = fill && !inside;
    if (fill) {
        dhpsf_tile_data_region(ctx, y0, x0, d);
        f = region_mean(ctx, plane, y0, x0, d);
        /* the data region's columns c2..c3-1 and their taper (it depends on
         * the column only), in s.rowout (n samples of scratch, free here) */
        c2 = d[2] - x0 < 0 ? 0 : (d[2] - x0 > n ? n : d[2] - x0);
        c3 = d[3] - x0 < c2 ? c2 : (d[3] - x0 > n ? n : d[3] - x0);
        for (c = c2; c < c3; c++) {
            const int x = x0 + c, dx = x - d[6] < d[7] - 1 - x ? x - d[6] : d[7] - 1 - x;
            txr[c] = dx < n / 4 ? wn[2 * dx] : S_ONE_W;
        }
    }
    for (r = 0; r < m; r++) {
        const int y = reflect(y0 + r, h);
        const dhpsf_s *row = ctx->ring + ((size_t)plane * ctx->ring_rows + (size_t)(y % ctx->ring_rows)) * w;
        const dhpsf_s wm = ctx->win_m[r];
        dhpsf_s *o = ctx->s.tile + (size_t)r * n;
        dhpsf_w re = 0;
        if (fill && (y0 + r < d[0] || y0 + r >= d[1])) {
            for (c = 0; c < n; c++) { dhpsf_s v = S_WIN(f, wm, wn[c]); o[c] = v; re += v; }
        } else if (fill) {
            /* inside the data region (the frame's part, cut to one shape
             * both ways), within M/4 (N/4) of its edge, the sample is
             * blended into the fill by a half Hann: the edge is then no step
             * (a ramp cut off by the edge would be a straight edge, a
             * cepstral line), and the taper reaches the border tile's centre
             * (M/4 from the edge at q = 4). M/4 rather than M/8 on the
             * development cases (docs/accuracy.md) and the textureless ramp
             * of tests/unit/test_cepstrum.c (3 false tiles at M/8). */
            const int yy = y0 + r, dy = yy - d[4] < d[5] - 1 - yy ? yy - d[4] : d[5] - 1 - yy;
            const dhpsf_s ty = dy < m / 4 ? ctx->win_m[2 * dy] : S_ONE_W;
            /* outside columns c2..c3-1 the fill, inside the blend; three
             * loops the compiler vectorises, the row's sum in order after */
            for (c = 0; c < c2; c++) o[c] = S_WIN(f, wm, wn[c]);
            for (c = c2; c < c3; c++) o[c] = S_WIN(f + S_WIN(row[x0 + c] - f, ty, txr[c]), wm, wn[c]);
            for (c = c3; c < n; c++) o[c] = S_WIN(f, wm, wn[c]);
            for (c = 0; c < n; c++) re += o[c];
        } else if (x0 >= 0 && x0 + n <= w) {
            /* the product in a loop the compiler vectorises, then the row's
             * sum in the same order as ever (a float sum does not vectorise
             * without reassociating, which would change it) */
            const dhpsf_s *src = row + x0;
            for (c = 0; c < n; c++) o[c] = S_WIN(src[c], wm, wn[c]);
            for (c = 0; c < n; c++) re += o[c];
        } else {
            for (c = 0; c < n; c++) { dhpsf_s v = S_WIN(row[reflect(x0 + c, w)], wm, wn[c]); o[c] = v; re += v; }
        }
        e += re;
    }
    return dhpsf_tile_finish(ctx, e);
}

DHPSF_AVX_ENTRY(dhpsf_s, dhpsf_tile_extract, tile_extract_body, (dhpsf_ctx *ctx, int plane, int y0, int x0, int fill),
                (ctx, plane, y0, x0, fill))

DHPSF_BODY void tile_overlap_add_body(dhpsf_ctx *ctx, int plane, int y0, int x0, dhpsf_s mu)
{
    const int m = ctx->m, n = ctx->n, w = ctx->cfg.width, h = ctx->ay.len;
    const dhpsf_oa k = dhpsf_oa_scale(ctx);
    int r, c;
    dhpsf_fft2_inverse(&ctx->fft, ctx->s.spec2, ctx->s.rowspec, ctx->s.tile);
    for (r = 0; r < m; r++) {
        const int y = y0 + r, c0 = x0 < 0 ? -x0 : 0, c1 = x0 + n > w ? w - x0 : n;
        const dhpsf_s *t = ctx->s.tile + (size_t)r * n;
        const dhpsf_s mw = S_WMUL(mu, ctx->win_m[r]);
        dhpsf_s *acc;
        if (y < 0 || y >= h) continue;
        acc = ctx->acc + ((size_t)plane * m + (size_t)(y % m)) * w;
        for (c = c0; c < c1; c++) acc[x0 + c] = S_ROW_ADD(acc[x0 + c], S_OA(t[c], k) + S_WMUL(mw, ctx->win_n[c]));
    }
}

DHPSF_AVX_ENTRY_VOID(dhpsf_tile_overlap_add, tile_overlap_add_body, (dhpsf_ctx *ctx, int plane, int y0, int x0, dhpsf_s mu), (ctx, plane, y0, x0, mu))
