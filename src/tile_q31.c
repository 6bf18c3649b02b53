/* The fixed build's part of the tile cut (tile.c; Q formats in
 * docs/fixed-point.md):
 *  ring      input << ring_shift (16 for 8-bit, 8 for 16-bit): < 2^24, room
 *            for the Wiener overshoot summed over up to (q/2)² windows
 *  window    Q30
 *  tile      (I − μ)·w in ring units, then << in_shift so its peak is
 *            just below 2^30 (block floating point per tile)
 *  acc       ring units, restored·w + μ·w summed over overlapping tiles */
#include <string.h>
#include "internal.h"

/* Removes μ·w, then scales the tile up to use the int32 range. (Built for
 * AVX2 besides on x86-64, DHPSF_AVX_SPLIT: its 32×32→64 products
 * vectorise there.) */
DHPSF_BODY int32_t tile_finish_body(dhpsf_ctx *ctx, int64_t sum)
{
    const int m = ctx->m, n = ctx->n;
    const int32_t mu = (int32_t)((sum * 65536) / (ctx->wsum_q16 > 0 ? ctx->wsum_q16 : 1));
    int32_t *t = ctx->s.tile;
    uint32_t peak = 0, raw_peak = 0;
    int r, c, sh = 0;
    for (r = 0; r < m * n; r++) {
        uint32_t a = t[r] < 0 ? (uint32_t)(-(int64_t)t[r]) : (uint32_t)t[r];
        if (a > raw_peak) raw_peak = a;
    }
    for (r = 0; r < m; r++) {
        const int32_t mw = (int32_t)(((int64_t)mu * ctx->win_m[r]) >> 30);
        int32_t *o = t + (size_t)r * n;
        for (c = 0; c < n; c++) {
            int32_t v = o[c] - (int32_t)(((int64_t)mw * ctx->win_n[c]) >> 30);
            uint32_t a = v < 0 ? (uint32_t)(-(int64_t)v) : (uint32_t)v;
            o[c] = v;
            if (a > peak) peak = a;
        }
    }
    /* Scale by what the tile's own level allows, not by what is left after
     * the mean: a flat tile leaves only rounding residue, which must not be
     * blown up into structure. Texture below 2^-14 of the level is flat. */
    ctx->s.flat = (uint64_t)peak * 16384u < (uint64_t)raw_peak;
    while (raw_peak && raw_peak < (1u << 29) && sh < 24) { raw_peak <<= 1; sh++; }
    if (sh)
        for (r = 0; r < m * n; r++) t[r] = (int32_t)((int64_t)t[r] * ((int64_t)1 << sh));
    ctx->s.in_shift = sh;
    return mu;
}

DHPSF_AVX_ENTRY(int32_t, dhpsf_tile_finish, tile_finish_body, (dhpsf_ctx *ctx, int64_t sum), (ctx, sum))

/* The float tile of dhpsf_estimate_tile: scaled by its largest exponent so
 * the peak lands below 2^24, converted through its bits. */
void dhpsf_tile_load(dhpsf_ctx *ctx, const float *tile, size_t stride)
{
    int emax = 0, r, c, frac;
    int64_t sum = 0;
    for (r = 0; r < ctx->m; r++)
        for (c = 0; c < ctx->n; c++) {
            uint32_t b;
            int e;
            memcpy(&b, &tile[(size_t)r * stride + c], sizeof b);
            e = (int)((b >> 23) & 0xffu);
            if (e != 255 && e > emax) emax = e;
        }
    frac = 23 - (emax - 127);            /* 2^(emax−127+1) · 2^frac <= 2^24 */
    if (frac > 40) frac = 40;
    for (r = 0; r < ctx->m; r++)
        for (c = 0; c < ctx->n; c++) {
            uint32_t b;
            int32_t v;
            memcpy(&b, &tile[(size_t)r * stride + c], sizeof b);
            v = dhpsf_f32bits_to_q(b, frac, NULL);
            v = S_WIN(v, ctx->win_m[r], ctx->win_n[c]);
            ctx->s.tile[(size_t)r * ctx->n + c] = v;
            sum += v;
        }
    (void)dhpsf_tile_finish(ctx, sum);
}

/* tile = restored·2^(in_shift + wiener_exp − log2(mn)) after the scaled inverse */
int dhpsf_oa_scale(const dhpsf_ctx *ctx)
{
    return ctx->s.in_shift + ctx->s.wiener_exp - ctx->log2_mn;
}
