/* The integer interface (dhpsf_frame_begin_int / dhpsf_process_frame_int):
 * the same frame through the float sink and the integer sink of one context
 * gives, pixel by pixel and tile by tile, the float values rounded to the
 * documented units (0.1 mm, Q8.8, Q16.16, input units) — computed here in
 * double as the reference — with 0 exactly where the float output is
 * invalid; and the conversion's edges (saturation, NaN, tiny depths). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "testutil.h"

#define W 384
#define H 256
#define SIGMA 1.3

typedef struct {
    uint16_t *depth, *conf;
    int32_t *restored;
    dhpsf_tile_int *tiles;
    int cols, rows_seen, depth_rows, restored_rows, errors;
} int_capture;

static void on_depth(void *user, int y, const uint16_t *d, const uint16_t *c, int width)
{
    int_capture *k = (int_capture *)user;
    if (width != W || y < 0 || y >= H) { k->errors++; return; }
    memcpy(k->depth + (size_t)y * W, d, sizeof *d * W);
    memcpy(k->conf + (size_t)y * W, c, sizeof *c * W);
    k->depth_rows++;
}

static void on_restored(void *user, int plane, int y, const int32_t *v, int width)
{
    int_capture *k = (int_capture *)user;
    if (width != W || plane != 0 || y < 0 || y >= H) { k->errors++; return; }
    memcpy(k->restored + (size_t)y * W, v, sizeof *v * W);
    k->restored_rows++;
}

static void on_tiles(void *user, int r, const dhpsf_tile_int *t, int cols)
{
    int_capture *k = (int_capture *)user;
    if (cols != k->cols) { k->errors++; return; }
    memcpy(k->tiles + (size_t)r * cols, t, sizeof *t * (size_t)cols);
    k->rows_seen++;
}

/* round half away from zero of v, saturated */
static double rnd(double v, double lo, double hi)
{
    double r = v < 0 ? -floor(-v + 0.5) : floor(v + 0.5);
    return r < lo ? lo : r > hi ? hi : r;
}

static uint16_t want_dmm(float z)
{
    double v;
    if (!(z > 0)) return 0;
    v = rnd((double)z * 10.0, 1, 65535);
    return (uint16_t)v;
}

static void test_int_matches_float(void **state)
{
    tu_calib c;
    dhpsf_config cfg = tu_config(W, 128, 4);
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_grid g;
    tu_capture cap;
    dhpsf_sink sink;
    dhpsf_sink_int is;
    int_capture k;
    float *src = tu_image(W, H), *img = tu_image(W, H);
    unsigned char *label = (unsigned char *)tu_xmalloc((size_t)W * H);
    double th[2], pp[2];
    uint16_t *u16 = (uint16_t *)tu_xmalloc(sizeof(uint16_t) * W * H);
    dhpsf_band band;
    int i, x, y, valid = 0, invalid = 0;
    (void)state;

    tu_calib_default(&c);
    th[0] = tu_model_theta(975.0); pp[0] = tu_model_p(975.0);
    th[1] = tu_model_theta(1030.0); pp[1] = tu_model_p(1030.0);
    for (i = 0; i < W * H; i++) label[i] = (unsigned char)((i % W) < W / 2 ? 0 : 1);
    tu_texture_leaves(src, W, H, 20.0f, 235.0f, 11);
    tu_render_layers(src, label, 2, th, pp, SIGMA, img, W, H);
    /* a flat strip at the bottom: tiles there have no texture, invalid */
    for (y = H - 40; y < H; y++)
        for (x = 0; x < W; x++) img[(size_t)y * W + x] = 100.0f;
    tu_to_u16(img, W, H, W, u16);
    band.width = W; band.rows = H; band.planes = 1; band.type = DHPSF_SAMPLE_U16;
    band.plane[0] = u16; band.plane[1] = band.plane[2] = NULL;
    band.pixel_stride = 1; band.row_stride = W * sizeof(uint16_t);

    ctx = tu_ctx_new(&ws, &cfg, &c.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    tu_capture_init(&cap, W, H, 1, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    assert_int_equal(dhpsf_process_frame(ctx, &band, &sink), DHPSF_OK);
    assert_true(tu_capture_complete(&cap, 0));

    memset(&k, 0, sizeof k);
    k.depth = (uint16_t *)tu_xmalloc(sizeof(uint16_t) * W * H);
    k.conf = (uint16_t *)tu_xmalloc(sizeof(uint16_t) * W * H);
    k.restored = (int32_t *)tu_xmalloc(sizeof(int32_t) * W * H);
    k.tiles = (dhpsf_tile_int *)tu_xmalloc(sizeof(dhpsf_tile_int) * (size_t)g.cols * g.rows);
    k.cols = g.cols;
    memset(&is, 0, sizeof is);
    is.user = &k; is.depth = on_depth; is.restored = on_restored; is.tiles = on_tiles;
    assert_int_equal(dhpsf_process_frame_int(ctx, &band, &is), DHPSF_OK);
    assert_int_equal(k.errors, 0);
    assert_int_equal(k.depth_rows, H);
    assert_int_equal(k.restored_rows, H);
    assert_int_equal(k.rows_seen, g.rows);

    for (i = 0; i < W * H; i++) {
        float z = cap.depth[i];
        assert_int_equal(k.depth[i], want_dmm(z));
        if (z == z) valid++; else invalid++;
        assert_int_equal(k.conf[i], (uint16_t)rnd((double)cap.conf[i] * 256.0, 0, 65535));
        assert_int_equal(k.restored[i], (int32_t)rnd((double)cap.restored[0][i], -2147483647.0, 2147483647.0));
    }
    /* both kinds of pixel occur, or the comparison proves little */
    assert_true(valid > W * H / 4);
    assert_true(invalid > 0);
    for (i = 0; i < g.cols * g.rows; i++) {
        const dhpsf_tile *f = &cap.tiles[i];
        const dhpsf_tile_int *t = &k.tiles[i];
        assert_int_equal(t->valid, f->valid ? 1 : 0);
        assert_int_equal(t->z_dmm, f->valid ? want_dmm(f->z_mm) : 0);
        if (f->theta_deg == f->theta_deg) {
            assert_int_equal(t->theta_q16, (int32_t)rnd((double)f->theta_deg * 65536.0, 0, 2147483647.0));
            assert_int_equal(t->p_q16, (int32_t)rnd((double)f->p_px * 65536.0, 0, 2147483647.0));
        } else {
            assert_int_equal(t->theta_q16, -1);
            assert_int_equal(t->p_q16, -1);
        }
        assert_int_equal(t->conf_q16, (int32_t)rnd((double)f->conf * 65536.0, 0, 2147483647.0));
    }
    /* depth values are the two layers' (975 and 1030 mm) within a few mm */
    {
        int near = 0, far = 0;
        for (i = 0; i < g.cols * g.rows; i++) {
            if (!k.tiles[i].valid) continue;
            if (abs((int)k.tiles[i].z_dmm - 9750) <= 50) near++;
            if (abs((int)k.tiles[i].z_dmm - 10300) <= 50) far++;
        }
        assert_true(near > 0 && far > 0);
    }
    tu_capture_free(&cap);
    free(k.depth); free(k.conf); free(k.restored); free(k.tiles);
    free(src); free(img); free(label); free(u16);
    tu_ws_free(&ws);
}

/* NULL callbacks and a NULL sink are allowed; a depth-only context emits no
 * restored rows to the integer sink either. */
static void test_int_null_and_depth_only(void **state)
{
    tu_calib c;
    dhpsf_config cfg = tu_config(W, 128, 4);
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_sink_int is;
    int_capture k;
    uint16_t *u16 = (uint16_t *)tu_xmalloc(sizeof(uint16_t) * W * H);
    dhpsf_band band;
    dhpsf_grid g;
    int i;
    (void)state;
    for (i = 0; i < W * H; i++) u16[i] = (uint16_t)((i * 2654435761u) >> 24);
    band.width = W; band.rows = H; band.planes = 1; band.type = DHPSF_SAMPLE_U16;
    band.plane[0] = u16; band.plane[1] = band.plane[2] = NULL;
    band.pixel_stride = 1; band.row_stride = W * sizeof(uint16_t);
    tu_calib_default(&c);
    cfg.depth_only = 1;
    ctx = tu_ctx_new(&ws, &cfg, &c.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_process_frame_int(ctx, &band, NULL), DHPSF_OK);
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    memset(&k, 0, sizeof k);
    k.depth = (uint16_t *)tu_xmalloc(sizeof(uint16_t) * W * H);
    k.conf = (uint16_t *)tu_xmalloc(sizeof(uint16_t) * W * H);
    k.restored = (int32_t *)tu_xmalloc(sizeof(int32_t) * W * H);
    k.tiles = (dhpsf_tile_int *)tu_xmalloc(sizeof(dhpsf_tile_int) * (size_t)g.cols * g.rows);
    k.cols = g.cols;
    memset(&is, 0, sizeof is);
    is.user = &k; is.depth = on_depth; is.restored = on_restored; is.tiles = NULL;
    assert_int_equal(dhpsf_process_frame_int(ctx, &band, &is), DHPSF_OK);
    assert_int_equal(k.depth_rows, H);
    assert_int_equal(k.restored_rows, 0);
    assert_int_equal(k.rows_seen, 0);
    assert_int_equal(dhpsf_frame_begin_int(NULL, H, &is), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_process_frame_int(ctx, NULL, &is), DHPSF_ERR_ARG);
    free(k.depth); free(k.conf); free(k.restored); free(k.tiles); free(u16);
    tu_ws_free(&ws);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_int_matches_float),
        cmocka_unit_test(test_int_null_and_depth_only),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
