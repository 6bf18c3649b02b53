/* dhpsf_config.restore_q (issue #10 item 3): the restoration on every
 * (q/restore_q)-th depth tile. restore_q 2 at q 4 stays close to the q-grid
 * restoration of a simulated frame, leaves the depth outputs untouched, is
 * bit-identical for any worker count and band size, and a restore_q that is
 * not a divisor of q in [2, q] is refused with its name. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "dhpsf/threads.h"
#include "testutil.h"

#define W 256
#define H 192
#define TILE 64

typedef struct {
    float *depth, *restored;
    int restore_cols, restore_rows;
} outputs;

static float *scene(float *sharp)
{
    float *img = tu_image(W, H);
    int i;
    tu_texture_leaves(sharp, W, H, 20.0f, 220.0f, 31u);
    tu_render_pair(sharp, img, W, H, tu_model_theta(1000.0), tu_model_p(1000.0), 1.3);
    tu_add_noise(img, W, H, 0.5f, 5u);
    for (i = 0; i < W * H; i++) {
        float v = floorf(img[i] + 0.5f);
        img[i] = v < 0 ? 0 : (v > 255 ? 255 : v);
    }
    return img;
}

static void process(int restore_q, int workers, int band, const float *img, outputs *o)
{
    tu_calib cal;
    dhpsf_config cfg = tu_config(W, TILE, 4);
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_framebuf fb;
    dhpsf_sink sink;
    dhpsf_grid g;
    dhpsf_threads *t = workers > 1 ? dhpsf_threads_create(workers) : NULL;
    uint8_t *u8 = (uint8_t *)tu_xmalloc((size_t)W * H);
    dhpsf_tile *tiles;
    dhpsf_err e = DHPSF_OK;
    int i, y;
    tu_calib_default(&cal);
    cfg.restore_q = restore_q;
    cfg.workers = workers;
    ctx = tu_ctx_new(&ws, &cfg, &cal.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_get_config(ctx)->restore_q, restore_q ? restore_q : 4);
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    for (i = 0; i < W * H; i++) u8[i] = (uint8_t)img[i];
    o->depth = tu_image(W, H);
    o->restored = tu_image(W, H);
    o->restore_cols = g.restore_cols; o->restore_rows = g.restore_rows;
    tiles = (dhpsf_tile *)tu_xmalloc(sizeof(dhpsf_tile) * (size_t)g.cols * g.rows);
    memset(&fb, 0, sizeof fb);
    fb.width = W; fb.height = H;
    fb.depth_mm = o->depth; fb.depth_stride = W;
    fb.restored[0] = o->restored; fb.restored_stride = W;
    fb.tiles = tiles; fb.tiles_cols = g.cols; fb.tiles_rows = g.rows;
    dhpsf_framebuf_sink(&fb, &sink);
    if (t) assert_int_equal(dhpsf_set_runner(ctx, dhpsf_threads_run, t), DHPSF_OK);
    assert_int_equal(dhpsf_frame_begin(ctx, H, &sink), DHPSF_OK);
    for (y = 0; y < H && !e; y += band) {
        dhpsf_band b;
        memset(&b, 0, sizeof b);
        b.width = W; b.rows = y + band > H ? H - y : band; b.planes = 1; b.type = DHPSF_SAMPLE_U8;
        b.plane[0] = u8 + (size_t)y * W; b.pixel_stride = 1; b.row_stride = W;
        e = dhpsf_push_rows(ctx, &b);
    }
    assert_int_equal(e, DHPSF_OK);
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_OK);
    assert_int_equal(fb.overflow, 0);
    assert_true(tu_ws_canary_ok(&ws));
    tu_ws_free(&ws);
    dhpsf_threads_destroy(t);
    free(tiles);
    free(u8);
}

static void outputs_free(outputs *o) { free(o->depth); free(o->restored); }

static double psnr(const float *a, const float *b, int margin)
{
    const double rms = tu_rms_diff(a, b, W, H, margin);
    return 20.0 * log10(255.0 / (rms > 1e-12 ? rms : 1e-12));
}

static void test_close_to_depth_grid(void **state)
{
    float *sharp = tu_image(W, H), *img = scene(sharp);
    outputs a, b;
    double pa, pb, pab, pm;
    (void)state;
    process(0, 1, H, img, &a);
    process(2, 1, H, img, &b);
    /* the restoration grid has half the tiles each way, plus its border */
    assert_true(b.restore_cols < a.restore_cols && b.restore_rows < a.restore_rows);
    /* depth does not depend on the restoration grid */
    assert_memory_equal(a.depth, b.depth, sizeof(float) * W * H);
    pa = psnr(a.restored, sharp, 0); pb = psnr(b.restored, sharp, 0); pab = psnr(a.restored, b.restored, 0);
    pm = psnr(a.restored, b.restored, TILE / 2);
    print_message("restored PSNR vs sharp: restore_q 4 %.2f dB, 2 %.2f dB; 2 vs 4 %.2f dB (%.2f dB %d px inside)\n",
                  pa, pb, pab, pm, TILE / 2);
    /* bound: restore_q 2 within 0.5 dB of the q grid against the sharp
     * scene (0.2 dB lower here), and the two restorations above 22 dB PSNR
     * of each other (25.9: the Wiener noise differs, tile by tile) */
    assert_true(pb > pa - 0.5);
    assert_true(pab > 22.0);
    outputs_free(&a); outputs_free(&b);
    free(img); free(sharp);
}

static void test_bit_identical_workers(void **state)
{
    float *sharp = tu_image(W, H), *img = scene(sharp);
    outputs ref, o;
    int workers;
    (void)state;
    process(2, 1, H, img, &ref);
    for (workers = 1; workers <= 3; workers++) {
        process(2, workers, workers == 1 ? 7 : H, img, &o);
        assert_memory_equal(ref.depth, o.depth, sizeof(float) * W * H);
        assert_memory_equal(ref.restored, o.restored, sizeof(float) * W * H);
        outputs_free(&o);
    }
    process(2, 2, 13, img, &o);
    assert_memory_equal(ref.restored, o.restored, sizeof(float) * W * H);
    outputs_free(&o);
    outputs_free(&ref);
    free(img); free(sharp);
}

static void test_invalid_refused(void **state)
{
    static const int bad[] = { 1, 3, 8, -1 };
    tu_calib cal;
    dhpsf_config cfg = tu_config(W, TILE, 4);
    dhpsf_problem why;
    size_t i;
    (void)state;
    tu_calib_default(&cal);
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        cfg.restore_q = bad[i];
        assert_int_equal(dhpsf_config_check(&cfg, &cal.cal, &why), DHPSF_ERR_ARG);
        assert_non_null(why.field);
        assert_string_equal(why.field, "restore_q");
        assert_int_equal(dhpsf_workspace_size(&cfg, &cal.cal), 0);
    }
    cfg.restore_q = 2;
    assert_int_equal(dhpsf_config_check(&cfg, &cal.cal, &why), DHPSF_OK);
    cfg.q = 8; cfg.restore_q = 4;
    assert_int_equal(dhpsf_config_check(&cfg, &cal.cal, &why), DHPSF_OK);
    cfg.q = 6; cfg.restore_q = 4;
    assert_int_equal(dhpsf_config_check(&cfg, &cal.cal, &why), DHPSF_ERR_ARG);
    /* depth only: no restoration grid, restore_q resolves to q */
    cfg.q = 4; cfg.restore_q = 3; cfg.depth_only = 1;
    assert_int_equal(dhpsf_config_resolve(&cfg, &cal.cal), DHPSF_OK);
    assert_int_equal(cfg.restore_q, 4);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_close_to_depth_grid),
        cmocka_unit_test(test_bit_identical_workers),
        cmocka_unit_test(test_invalid_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
