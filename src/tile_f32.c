/* Per-pixel work of the float build: tiles in and out of the rings, rows in
 * and out of the library.
 *
 * Outside the frame the image is mirrored (without repeating the edge
 * sample) for the restoration, which continues a flat region flatly and keeps
 * the border tiles' restoration well conditioned; for depth it is filled with
 * the mean of the tile's data region (its part inside, cut to the same extent
 * both ways; a mirror would hold the lobe pair at the opposite angle). The tile's window-weighted mean μ is
 * removed: (I − μ)·w is transformed, and μ·w is added back after
 * restoration. The spectrum then carries no DC or window leakage (the
 * cepstrum does not need them, and the Wiener filter must not touch them: a
 * flat region restores exactly to itself). */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "internal.h"

static int reflect(int i, int len)
{
    if (i < 0) i = -i;
    if (i >= len) i = 2 * len - 2 - i;
    return i;
}

static float remove_mean(dhpsf_ctx *ctx, double sum)
{
    const int m = ctx->m, n = ctx->n;
    const float mu = (float)(sum * ctx->inv_wsum);
    int r, c;
    for (r = 0; r < m; r++) {
        float *o = ctx->s.tile + (size_t)r * n;
        const float mw = mu * ctx->win_m[r];
        for (c = 0; c < n; c++) o[c] -= mw * ctx->win_n[c];
    }
    return mu;
}

/* The window-weighted mean of the tile's data region R (frame coordinates,
 * dhpsf_tile_data_region): a depth tile reaching past the edge is filled
 * with it. */
static float inside_mean(const dhpsf_ctx *ctx, int plane, int y0, int x0, const int R[4])
{
    const int m = ctx->m, w = ctx->cfg.width;
    const int r0 = R[0] - y0, r1 = R[1] - y0, c0 = R[2] - x0, c1 = R[3] - x0;
    double s = 0.0, wr = 0.0, wc = 0.0;
    int r, c;
    for (c = c0; c < c1; c++) wc += ctx->win_n[c];
    for (r = r0; r < r1; r++) {
        const float *row = ctx->ring + ((size_t)plane * m + (size_t)((y0 + r) % m)) * w + x0;
        double rs = 0.0;
        for (c = c0; c < c1; c++) rs += (double)row[c] * ctx->win_n[c];
        s += rs * ctx->win_m[r];
        wr += ctx->win_m[r];
    }
    return wr * wc > 0.0 ? (float)(s / (wr * wc)) : 0.0f;
}

float dhpsf_tile_extract_f32(dhpsf_ctx *ctx, int plane, int y0, int x0, int fill)
{
    const int m = ctx->m, n = ctx->n, w = ctx->cfg.width, h = ctx->ay.len;
    const float *wn = ctx->win_n;
    const int inside = y0 >= 0 && x0 >= 0 && y0 + m <= h && x0 + n <= w;
    int d[8] = { 0, 0, 0, 0, 0, 0, 0, 0 };
    float f = 0.0f;
    double e = 0.0;
    int r, c;
    fill = fill && !inside;
    if (fill) {
        dhpsf_tile_data_region(ctx, y0, x0, d);
        f = inside_mean(ctx, plane, y0, x0, d);
    }
    for (r = 0; r < m; r++) {
        int y = reflect(y0 + r, h);
        const float *row = ctx->ring + ((size_t)plane * m + (size_t)(y % m)) * w;
        const float wm = ctx->win_m[r];
        float *o = ctx->s.tile + (size_t)r * n;
        float re = 0.0f;
        if (fill && (y0 + r < d[0] || y0 + r >= d[1])) {
            for (c = 0; c < n; c++) { float v = f * wm * wn[c]; o[c] = v; re += v; }
        } else if (fill) {
            /* inside the data region (the frame's part, cut to one shape
             * both ways), within M/4 (N/4) of its edge, the
             * sample is blended into the fill by a half Hann: the edge is
             * then no step (a ramp cut off by the edge would be a straight
             * edge, a cepstral line), and the taper reaches the border
             * tile's centre (M/4 from the edge at q = 4). M/4 rather than
             * M/8 on the development cases (docs/accuracy.md) and the
             * textureless ramp of tests/unit/test_cepstrum.c (3 false tiles
             * at M/8). */
            const int yy = y0 + r, dy = yy - d[4] < d[5] - 1 - yy ? yy - d[4] : d[5] - 1 - yy;
            const float ty = dy < m / 4 ? ctx->win_m[2 * dy] : 1.0f;
            for (c = 0; c < n; c++) {
                const int x = x0 + c, dx = x - d[6] < d[7] - 1 - x ? x - d[6] : d[7] - 1 - x;
                const float tx = dx < n / 4 ? ctx->win_n[2 * dx] : 1.0f;
                float v = (x < d[2] || x >= d[3] ? f : f + (row[x] - f) * ty * tx) * wm * wn[c];
                o[c] = v; re += v;
            }
        } else if (x0 >= 0 && x0 + n <= w) {
            const float *src = row + x0;
            for (c = 0; c < n; c++) { float v = src[c] * wm * wn[c]; o[c] = v; re += v; }
        } else {
            for (c = 0; c < n; c++) { float v = row[reflect(x0 + c, w)] * wm * wn[c]; o[c] = v; re += v; }
        }
        e += re;
    }
    return remove_mean(ctx, e);
}

void dhpsf_tile_load_f32(dhpsf_ctx *ctx, const float *tile, size_t stride)
{
    double e = 0.0;
    int r, c;
    for (r = 0; r < ctx->m; r++)
        for (c = 0; c < ctx->n; c++) {
            float v = tile[(size_t)r * stride + c] * ctx->win_m[r] * ctx->win_n[c];
            ctx->s.tile[(size_t)r * ctx->n + c] = v;
            e += (double)v;
        }
    (void)remove_mean(ctx, e);
}

void dhpsf_tile_overlap_add_f32(dhpsf_ctx *ctx, int plane, int y0, int x0, float mu)
{
    const int m = ctx->m, n = ctx->n, w = ctx->cfg.width, h = ctx->ay.len;
    const float norm = 1.0f / ((float)m * (float)n);
    int r, c;
    dhpsf_fft2_inverse(&ctx->fft, ctx->s.spec2, ctx->s.rowspec, ctx->s.tile);
    for (r = 0; r < m; r++) {
        int y = y0 + r, c0, c1;
        float *acc;
        const float *t = ctx->s.tile + (size_t)r * n;
        const float mw = mu * ctx->win_m[r];
        if (y < 0 || y >= h) continue;
        acc = ctx->acc + ((size_t)plane * m + (size_t)(y % m)) * w;
        c0 = x0 < 0 ? -x0 : 0;
        c1 = x0 + n > w ? w - x0 : n;
        for (c = c0; c < c1; c++) acc[x0 + c] += t[c] * norm + mw * ctx->win_n[c];
    }
}

void dhpsf_row_store_f32(dhpsf_ctx *ctx, float *dst, const void *row, dhpsf_sample type, size_t ps)
{
    const int w = ctx->cfg.width;
    int x;
    switch (type) {
    case DHPSF_SAMPLE_U8: {
        const uint8_t *s = (const uint8_t *)row;
        for (x = 0; x < w; x++) dst[x] = (float)s[(size_t)x * ps];
    } break;
    case DHPSF_SAMPLE_U16: {
        const uint16_t *s = (const uint16_t *)row;
        for (x = 0; x < w; x++) dst[x] = (float)s[(size_t)x * ps];
    } break;
    default: {
        const float *s = (const float *)row;
        for (x = 0; x < w; x++) dst[x] = s[(size_t)x * ps];
    } break;
    }
}

float dhpsf_inv_weight_f32(const dhpsf_ctx *ctx, int y)
{
    const dhpsf_axis *a = &ctx->ry;
    float wy = 0.0f;
    int k;
    for (k = a->kr0; k <= a->kr1; k++) {
        int off = y - k * a->step;
        if (off >= 0 && off < ctx->m) wy += ctx->win_m[off];
    }
    return 1.0f / wy;
}

void dhpsf_row_restored_f32(dhpsf_ctx *ctx, int y, float inv_wy)
{
    const int m = ctx->m, w = ctx->cfg.width;
    int pl, x;
    for (pl = 0; pl < ctx->cfg.planes; pl++) {
        float *acc = ctx->acc + ((size_t)pl * m + (size_t)(y % m)) * w;
        for (x = 0; x < w; x++) ctx->row_out[x] = acc[x] * inv_wy * ctx->wx[x];
        if (ctx->sink.row) ctx->sink.row(ctx->sink.user, DHPSF_ROW_RESTORED, pl, y, ctx->row_out, w);
        memset(acc, 0, sizeof(float) * (size_t)w);
    }
}

void dhpsf_row_depth_f32(dhpsf_ctx *ctx, const dhpsf_est *t0, const dhpsf_est *t1, int y)
{
    const dhpsf_axis *a = &ctx->ay;
    const int last = a->kr1 - a->kr0;
    float pos = (float)(y - a->tile / 2 - a->kr0 * a->step) / (float)a->step, fy;
    int r0 = (int)floorf(pos), x;
    if (pos <= 0.0f) { r0 = 0; pos = 0.0f; }
    if (r0 >= last) { r0 = last; pos = (float)r0; }
    fy = pos - (float)r0;
    for (x = 0; x < ctx->cfg.width; x++) {
        const int j0 = ctx->col_j0[x], j1 = j0 + (ctx->col_f[x] > 0.0f ? 1 : 0);
        const float fx = ctx->col_f[x];
        const float wgt[4] = { (1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy };
        const dhpsf_est *q[4];
        float zs = 0.0f, ws = 0.0f, cs = 0.0f;
        int i;
        q[0] = &t0[j0]; q[1] = &t0[j1]; q[2] = &t1[j0]; q[3] = &t1[j1];
        for (i = 0; i < 4; i++) {
            cs += wgt[i] * q[i]->conf;
            if (q[i]->valid && wgt[i] > 0.0f) { zs += wgt[i] * q[i]->z; ws += wgt[i]; }
        }
        /* invalid stays invalid: a pixel needs most of its weight from valid tiles */
        ctx->row_depth[x] = ws >= 0.5f ? zs / ws : NAN;
        ctx->row_conf[x] = cs;
    }
}
