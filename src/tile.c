/* Windowed tile extraction from the input ring. Outside the frame the image
 * is mirrored (without repeating the edge sample), which continues a flat
 * region flatly and keeps the border tiles' restoration well conditioned.
 * The tile's window-weighted mean μ is removed: (I − μ)·w is transformed, and
 * μ·w is added back after restoration. The spectrum then carries no DC or
 * window leakage (the cepstrum does not need them, and the Wiener filter
 * must not touch them: a flat region restores exactly to itself). */
#include "internal.h"

static int reflect(int i, int len)
{
    if (i < 0) i = -i;
    if (i >= len) i = 2 * len - 2 - i;
    return i;
}

void dhpsf_tile_extract_f32(dhpsf_ctx *ctx, int plane, int y0, int x0, float *out, float *mean)
{
    const int m = ctx->m, n = ctx->n, w = ctx->cfg.width, h = ctx->ay.len;
    const float *wn = ctx->win_n;
    double e = 0.0;
    float mu;
    int r, c;
    for (r = 0; r < m; r++) {
        int y = reflect(y0 + r, h);
        const float *row = ctx->ring + ((size_t)plane * m + (size_t)(y % m)) * w;
        const float wm = ctx->win_m[r];
        float *o = out + (size_t)r * n;
        float re = 0.0f;
        if (x0 >= 0 && x0 + n <= w) {
            const float *src = row + x0;
            for (c = 0; c < n; c++) { float v = src[c] * wm * wn[c]; o[c] = v; re += v; }
        } else {
            for (c = 0; c < n; c++) { float v = row[reflect(x0 + c, w)] * wm * wn[c]; o[c] = v; re += v; }
        }
        e += re;
    }
    mu = (float)(e * ctx->inv_wsum);
    for (r = 0; r < m; r++) {
        float *o = out + (size_t)r * n;
        const float mw = mu * ctx->win_m[r];
        for (c = 0; c < n; c++) o[c] -= mw * wn[c];
    }
    *mean = mu;
}
