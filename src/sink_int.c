/* The integer interface (dhpsf_frame_begin_int): a float sink of our own
 * whose callbacks convert each row and forward it to the caller's integer
 * sink. The conversion reads the IEEE-754 bits with integer arithmetic
 * only, so the fixed build stays free of floating point and both builds
 * produce the same integers from the same float outputs. */
#include <string.h>
#include "internal.h"

/* round(f · mul · 2^shift) of the float with these bits, halves away from
 * zero, saturated to ±lim; NaN gives nan_value. mul <= 2^20. */
static int64_t scaled(uint32_t bits, int64_t mul, int shift, int64_t lim, int64_t nan_value)
{
    const int e = (int)((bits >> 23) & 0xffu);
    const int neg = (bits >> 31) != 0;
    int64_t m = (int64_t)(bits & 0x7fffffu), v;
    int sh;
    if (e == 0xff) return (bits & 0x7fffffu) ? nan_value : (neg ? -lim : lim);
    if (e) m |= 0x800000;
    /* f = m · 2^(e − 150) (subnormals: e = 1) */
    sh = (e ? e : 1) - 150 + shift;
    m *= mul;                                   /* < 2^44 */
    if (m == 0) return 0;
    if (sh >= 0) {
        if (sh > 62 || m > (lim >> sh)) return neg ? -lim : lim;
        v = m << sh;
    } else if (sh < -62) {
        v = 0;
    } else {
        v = (m + ((int64_t)1 << (-sh - 1))) >> -sh;
    }
    if (v > lim) v = lim;
    return neg ? -v : v;
}

static uint32_t bits_of(const float *p)
{
    uint32_t b;
    memcpy(&b, p, sizeof b);
    return b;
}

/* NaN (invalid) -> 0; a depth is > 0, so one below 0.05 mm still reads as
 * valid (1), never as DHPSF_DEPTH_INVALID. */
static uint16_t depth_dmm(const float *z)
{
    const uint32_t b = bits_of(z);
    const int is_nan = ((b >> 23) & 0xffu) == 0xffu && (b & 0x7fffffu) != 0;
    int64_t v;
    if (is_nan || (b >> 31) != 0 || b == 0) return (uint16_t)DHPSF_DEPTH_INVALID;
    v = scaled(b, 10, 0, DHPSF_DEPTH_DMM_MAX, 0);
    return (uint16_t)(v < 1 ? 1 : v);
}

/* σ in 0.01 mm; NaN (invalid) -> 0, a valid σ below 0.005 mm -> 1 */
static uint16_t sigma_cmm(const float *s)
{
    const uint32_t b = bits_of(s);
    const int is_nan = ((b >> 23) & 0xffu) == 0xffu && (b & 0x7fffffu) != 0;
    int64_t v;
    if (is_nan || (b >> 31) != 0) return (uint16_t)DHPSF_SIGMA_INVALID;
    v = scaled(b, 100, 0, 65535, 0);
    return (uint16_t)(v < 1 ? 1 : v);
}

static void on_row(void *user, dhpsf_row_kind kind, int plane, int y, const float *data, int width)
{
    dhpsf_ctx *ctx = (dhpsf_ctx *)user;
    int x;
    switch (kind) {
    case DHPSF_ROW_DEPTH:
        /* the conf row of the same y follows at once: forwarded together */
        if (!ctx->isink.depth) break;
        for (x = 0; x < width; x++) ctx->irow_depth[x] = depth_dmm(data + x);
        break;
    case DHPSF_ROW_CONF:
        if (!ctx->isink.depth) break;
        for (x = 0; x < width; x++) {
            int64_t v = scaled(bits_of(data + x), 1, DHPSF_CONF_ROW_FRAC, 65535, 0);
            ctx->irow_conf[x] = (uint16_t)(v < 0 ? 0 : v);
        }
        ctx->isink.depth(ctx->isink.user, y, ctx->irow_depth, ctx->irow_conf, width);
        break;
    case DHPSF_ROW_SIGMA:
        if (!ctx->isink.sigma) break;
        for (x = 0; x < width; x++) ctx->irow_sigma[x] = sigma_cmm(data + x);
        ctx->isink.sigma(ctx->isink.user, y, ctx->irow_sigma, width);
        break;
    case DHPSF_ROW_RESTORED:
        if (!ctx->isink.restored) break;
        for (x = 0; x < width; x++) ctx->irow_out[x] = (int32_t)scaled(bits_of(data + x), 1, 0, INT32_MAX, 0);
        ctx->isink.restored(ctx->isink.user, plane, y, ctx->irow_out, width);
        break;
    }
}

static void on_tiles(void *user, int grid_row, const dhpsf_tile *t, int cols)
{
    dhpsf_ctx *ctx = (dhpsf_ctx *)user;
    int j;
    for (j = 0; j < cols; j++) {
        dhpsf_tile_int *o = &ctx->itiles[j];
        o->theta_q16 = (int32_t)scaled(bits_of(&t[j].theta_deg), 1, DHPSF_TILE_FRAC, INT32_MAX, -1);
        o->p_q16 = (int32_t)scaled(bits_of(&t[j].p_px), 1, DHPSF_TILE_FRAC, INT32_MAX, -1);
        o->conf_q16 = (int32_t)scaled(bits_of(&t[j].conf), 1, DHPSF_TILE_FRAC, INT32_MAX, 0);
        if (o->conf_q16 < 0) o->conf_q16 = 0;
        o->valid = t[j].valid ? 1u : 0u;
        o->z_dmm = o->valid ? depth_dmm(&t[j].z_mm) : (uint16_t)DHPSF_DEPTH_INVALID;
        if (o->valid && o->z_dmm == 0) o->valid = 0;
        o->sigma_q16 = o->valid ? (int32_t)scaled(bits_of(&t[j].sigma_mm), 1, DHPSF_TILE_FRAC, INT32_MAX, -1) : -1;
        if (o->valid && o->sigma_q16 < 0) o->sigma_q16 = -1;
    }
    ctx->isink.tiles(ctx->isink.user, grid_row, ctx->itiles, cols);
}

void dhpsf_sink_int_bind(dhpsf_ctx *ctx, dhpsf_sink *sink)
{
    sink->user = ctx;
    sink->row = (ctx->isink.depth || ctx->isink.sigma || (ctx->isink.restored && !ctx->cfg.depth_only)) ? on_row : NULL;
    sink->tiles = ctx->isink.tiles ? on_tiles : NULL;
}

dhpsf_err dhpsf_frame_begin_int(dhpsf_ctx *ctx, int height, const dhpsf_sink_int *isink)
{
    dhpsf_sink sink;
    if (!DHPSF_CTX_OK(ctx)) return DHPSF_ERR_ARG;
    if (isink) ctx->isink = *isink; else memset(&ctx->isink, 0, sizeof ctx->isink);
    dhpsf_sink_int_bind(ctx, &sink);
    return dhpsf_frame_begin(ctx, height, &sink);
}

dhpsf_err dhpsf_process_frame_int(dhpsf_ctx *ctx, const dhpsf_band *frame, const dhpsf_sink_int *isink)
{
    dhpsf_err e;
    if (!DHPSF_CTX_OK(ctx) || !frame) return DHPSF_ERR_ARG;
    e = dhpsf_frame_begin_int(ctx, frame->rows, isink);
    if (e) return e;
    e = dhpsf_push_rows(ctx, frame);
    if (e) { ctx->in_frame = 0; return e; }
    return dhpsf_frame_end(ctx);
}
