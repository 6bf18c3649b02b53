/* The float build's part of the tile cut (tile.c): removing the mean, the
 * caller's tile, and the inverse's normalisation. */
#include "internal.h"

DHPSF_BODY float tile_finish_body(dhpsf_ctx *ctx, double sum)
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

DHPSF_AVX_ENTRY(float, dhpsf_tile_finish, tile_finish_body, (dhpsf_ctx *ctx, double sum), (ctx, sum))

void dhpsf_tile_load(dhpsf_ctx *ctx, const float *tile, size_t stride)
{
    double e = 0.0;
    int r, c;
    for (r = 0; r < ctx->m; r++)
        for (c = 0; c < ctx->n; c++) {
            float v = tile[(size_t)r * stride + c] * ctx->win_m[r] * ctx->win_n[c];
            ctx->s.tile[(size_t)r * ctx->n + c] = v;
            e += (double)v;
        }
    (void)dhpsf_tile_finish(ctx, e);
}

/* KissFFT's inverse is unnormalised */
float dhpsf_oa_scale(const dhpsf_ctx *ctx)
{
    return 1.0f / ((float)ctx->m * (float)ctx->n);
}
