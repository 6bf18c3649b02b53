/* Rows in and out of the rings, both builds (arith.h): an input row into the
 * ring of M rows, and a finished row of the overlap-add accumulator out as
 * the restored image, divided by the windows' summed weight. */
#include "internal.h"

void dhpsf_row_store(const dhpsf_ctx *ctx, dhpsf_s *dst, const void *row, dhpsf_sample type, size_t ps)
{
    const int w = ctx->cfg.width;
    int x;
    switch (type) {
    case DHPSF_SAMPLE_U8: {
        const uint8_t *s = (const uint8_t *)row;
        for (x = 0; x < w; x++) dst[x] = S_IN_U8(s[(size_t)x * ps]);
    } break;
#if !DHPSF_FIXED
    case DHPSF_SAMPLE_F32: {
        const float *s = (const float *)row;
        for (x = 0; x < w; x++) dst[x] = s[(size_t)x * ps];
    } break;
#endif
    default: {   /* U16: the fixed build refuses F32 frames at the frame's first band */
        const uint16_t *s = (const uint16_t *)row;
        for (x = 0; x < w; x++) dst[x] = S_IN_U16(s[(size_t)x * ps]);
    } break;
    }
}

dhpsf_s dhpsf_inv_weight(const dhpsf_ctx *ctx, int y)
{
    const dhpsf_axis *a = &ctx->ry;
    dhpsf_w wy = 0;
    int k;
    for (k = a->kr0; k <= a->kr1; k++) {
        const int off = y - k * a->step;
        if (off >= 0 && off < ctx->m) wy += ctx->win_m[off];
    }
    return S_RECIP_W(wy);
}

void dhpsf_row_restored(dhpsf_ctx *ctx, int pl, int y, dhpsf_s inv_wy)
{
    const int m = ctx->m, w = ctx->cfg.width;
    dhpsf_s *acc = ctx->acc + ((size_t)pl * m + (size_t)(y % m)) * w;
    int x;
    for (x = 0; x < w; x++) ctx->row_out[x] = S_RESTORED(ctx, acc[x], inv_wy, ctx->wx[x]);
    memset(acc, 0, sizeof(dhpsf_s) * (size_t)w);
}
