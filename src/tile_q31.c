/* Per-pixel work of the fixed build (see tile_f32.c for the method; Q
 * formats in docs/fixed-point.md):
 *  ring      input << ring_shift (16 for 8-bit, 8 for 16-bit): < 2^24, room
 *            for the Wiener overshoot summed over up to (q/2)² windows
 *  window    Q30
 *  tile      (I − μ)·w in ring units, then << in_shift so its peak is
 *            just below 2^30 (block floating point per tile)
 *  acc       ring units, restored·w + μ·w summed over overlapping tiles
 *  outputs   IEEE float bits built by integer operations */
#include <string.h>
#include "internal.h"
#include "fixmath.h"

static int reflect(int i, int len)
{
    if (i < 0) i = -i;
    if (i >= len) i = 2 * len - 2 - i;
    return i;
}

static int32_t wmul(int32_t v, int32_t wm, int32_t wn)
{
    return (int32_t)((((int64_t)v * wm) >> 30) * wn >> 30);
}

static float fbits(uint32_t b)
{
    float f;
    memcpy(&f, &b, sizeof f);
    return f;
}

/* Removes μ·w, then scales the tile up to use the int32 range. */
static int32_t finish_tile(dhpsf_ctx *ctx, int64_t sum)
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

/* The window-weighted mean of the tile's data region R (frame coordinates,
 * dhpsf_tile_data_region; ring units), the float build's inside_mean:
 * Σ I·w over Σ w in Q16. */
static int32_t inside_mean(const dhpsf_ctx *ctx, int plane, int y0, int x0, const int R[4])
{
    const int m = ctx->m, w = ctx->cfg.width;
    const int r0 = R[0] - y0, r1 = R[1] - y0, c0 = R[2] - x0, c1 = R[3] - x0;
    int64_t s = 0, wr = 0, wc = 0, wq16;
    int r, c;
    for (c = c0; c < c1; c++) wc += ctx->win_n[c];
    for (r = r0; r < r1; r++) {
        const int32_t *row = ctx->ring + ((size_t)plane * m + (size_t)((y0 + r) % m)) * w + x0;
        for (c = c0; c < c1; c++) s += wmul(row[c], ctx->win_m[r], ctx->win_n[c]);
        wr += ctx->win_m[r];
    }
    /* Σw_m, Σw_n < 2^41 (Q30); >> 14 each, product Q32, >> 16: Q16 */
    wq16 = ((wr >> 14) * (wc >> 14)) >> 16;
    return wq16 > 0 ? (int32_t)((s * 65536) / wq16) : 0;
}

int32_t dhpsf_tile_extract_q31(dhpsf_ctx *ctx, int plane, int y0, int x0, int fill)
{
    const int m = ctx->m, n = ctx->n, w = ctx->cfg.width, h = ctx->ay.len;
    const int32_t *wn = ctx->win_n;
    const int inside = y0 >= 0 && x0 >= 0 && y0 + m <= h && x0 + n <= w;
    int d[8] = { 0, 0, 0, 0, 0, 0, 0, 0 };
    int32_t f = 0;
    int64_t sum = 0;
    int r, c;
    fill = fill && !inside;
    if (fill) {
        dhpsf_tile_data_region(ctx, y0, x0, d);
        f = inside_mean(ctx, plane, y0, x0, d);
    }
    for (r = 0; r < m; r++) {
        int y = reflect(y0 + r, h);
        const int32_t *row = ctx->ring + ((size_t)plane * m + (size_t)(y % m)) * w;
        const int32_t wm = ctx->win_m[r];
        int32_t *o = ctx->s.tile + (size_t)r * n;
        if (fill && (y0 + r < d[0] || y0 + r >= d[1])) {
            for (c = 0; c < n; c++) { o[c] = wmul(f, wm, wn[c]); sum += o[c]; }
        } else if (fill) {
            const int yy = y0 + r, dy = yy - d[4] < d[5] - 1 - yy ? yy - d[4] : d[5] - 1 - yy;
            const int32_t ty = dy < m / 4 ? ctx->win_m[2 * dy] : (int32_t)1 << 30;
            for (c = 0; c < n; c++) {
                const int x = x0 + c, dx = x - d[6] < d[7] - 1 - x ? x - d[6] : d[7] - 1 - x;
                const int32_t tx = dx < n / 4 ? ctx->win_n[2 * dx] : (int32_t)1 << 30;
                const int32_t v = x < d[2] || x >= d[3] ? f : f + wmul(row[x] - f, ty, tx);
                o[c] = wmul(v, wm, wn[c]); sum += o[c];
            }
        } else if (x0 >= 0 && x0 + n <= w) {
            const int32_t *src = row + x0;
            for (c = 0; c < n; c++) { o[c] = wmul(src[c], wm, wn[c]); sum += o[c]; }
        } else {
            for (c = 0; c < n; c++) { o[c] = wmul(row[reflect(x0 + c, w)], wm, wn[c]); sum += o[c]; }
        }
    }
    return finish_tile(ctx, sum);
}

/* The float tile of dhpsf_estimate_tile: scaled by its largest exponent so
 * the peak lands below 2^24, converted through its bits. */
void dhpsf_tile_load_q31(dhpsf_ctx *ctx, const float *tile, size_t stride)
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
            v = wmul(v, ctx->win_m[r], ctx->win_n[c]);
            ctx->s.tile[(size_t)r * ctx->n + c] = v;
            sum += v;
        }
    (void)finish_tile(ctx, sum);
}

void dhpsf_tile_overlap_add_q31(dhpsf_ctx *ctx, int plane, int y0, int x0, int32_t mu)
{
    const int m = ctx->m, n = ctx->n, w = ctx->cfg.width, h = ctx->ay.len;
    /* tile = restored·2^(in_shift + wiener_exp − log2(mn)) after the scaled inverse */
    const int sh = ctx->s.in_shift + ctx->s.wiener_exp - ctx->log2_mn;
    int r, c;
    dhpsf_fft2_inverse(&ctx->fft, ctx->s.spec2, ctx->s.rowspec, ctx->s.tile);
    for (r = 0; r < m; r++) {
        int y = y0 + r, c0, c1;
        int32_t *acc;
        const int32_t *t = ctx->s.tile + (size_t)r * n;
        const int32_t mw = (int32_t)(((int64_t)mu * ctx->win_m[r]) >> 30);
        if (y < 0 || y >= h) continue;
        acc = ctx->acc + ((size_t)plane * m + (size_t)(y % m)) * w;
        c0 = x0 < 0 ? -x0 : 0;
        c1 = x0 + n > w ? w - x0 : n;
        for (c = c0; c < c1; c++) {
            int64_t v = dhpsf_shr_round(t[c], sh) + (((int64_t)mw * ctx->win_n[c]) >> 30);
            acc[x0 + c] = dhpsf_sat32((int64_t)acc[x0 + c] + v);
        }
    }
}

void dhpsf_row_store_q31(dhpsf_ctx *ctx, int32_t *dst, const void *row, dhpsf_sample type, size_t ps)
{
    const int w = ctx->cfg.width;
    int x;
    if (type == DHPSF_SAMPLE_U8) {
        const uint8_t *s = (const uint8_t *)row;
        for (x = 0; x < w; x++) dst[x] = (int32_t)s[(size_t)x * ps] << 16;
    } else {
        const uint16_t *s = (const uint16_t *)row;
        for (x = 0; x < w; x++) dst[x] = (int32_t)s[(size_t)x * ps] << 8;
    }
}

/* Q29 */
int32_t dhpsf_inv_weight_q31(const dhpsf_ctx *ctx, int y)
{
    const dhpsf_axis *a = &ctx->ry;
    int64_t wy = 0;
    int k;
    for (k = a->kr0; k <= a->kr1; k++) {
        int off = y - k * a->step;
        if (off >= 0 && off < ctx->m) wy += ctx->win_m[off];
    }
    return (int32_t)(((int64_t)1 << 59) / (wy > 0 ? wy : 1));
}

void dhpsf_row_restored_q31(dhpsf_ctx *ctx, int y, int32_t inv_wy)
{
    const int m = ctx->m, w = ctx->cfg.width;
    int pl, x;
    for (pl = 0; pl < ctx->cfg.planes; pl++) {
        int32_t *acc = ctx->acc + ((size_t)pl * m + (size_t)(y % m)) * w;
        for (x = 0; x < w; x++) {
            int64_t v = ((int64_t)acc[x] * inv_wy) >> 29;
            v = (v * ctx->wx[x]) >> 29;
            ctx->row_out[x] = fbits(dhpsf_q_to_f32bits(v, ctx->ring_shift));
        }
        if (ctx->sink.row) ctx->sink.row(ctx->sink.user, DHPSF_ROW_RESTORED, pl, y, ctx->row_out, w);
        memset(acc, 0, sizeof(int32_t) * (size_t)w);
    }
}

void dhpsf_row_depth_q31(dhpsf_ctx *ctx, const dhpsf_est *t0, const dhpsf_est *t1, int y)
{
    const dhpsf_axis *a = &ctx->ay;
    const uint32_t nan = 0x7fc00000u;
    int d = y - a->tile / 2 - a->kr0 * a->step, r0, x;
    int32_t fy;
    if (d <= 0) { r0 = 0; fy = 0; }
    else { r0 = d / a->step; fy = (int32_t)((((int64_t)(d - r0 * a->step)) << 16) / a->step); }
    if (r0 >= a->kr1 - a->kr0) fy = 0;
    for (x = 0; x < ctx->cfg.width; x++) {
        const int j0 = ctx->col_j0[x], j1 = j0 + (ctx->col_f[x] > 0 ? 1 : 0);
        const int64_t fx = ctx->col_f[x], gx = 65536 - fx, gy = 65536 - fy;
        const int64_t wgt[4] = { (gx * gy) >> 16, (fx * gy) >> 16, (gx * fy) >> 16, (fx * fy) >> 16 };
        const dhpsf_est *q[4];
        int64_t zs = 0, ws = 0, cs = 0;
        int i;
        q[0] = &t0[j0]; q[1] = &t0[j1]; q[2] = &t1[j0]; q[3] = &t1[j1];
        for (i = 0; i < 4; i++) {
            cs += wgt[i] * q[i]->conf;
            if (q[i]->valid && wgt[i] > 0) { zs += wgt[i] * q[i]->z; ws += wgt[i]; }
        }
        ctx->row_depth[x] = fbits(ws >= 32768 ? dhpsf_q_to_f32bits(zs / ws, 8) : nan);
        ctx->row_conf[x] = fbits(dhpsf_q_to_f32bits(cs >> 16, 16));
    }
}
