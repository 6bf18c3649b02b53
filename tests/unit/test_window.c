/* Hann window values (docs/algorithm.md §2.1) and overlap-add exactness (§3):
 * a flat frame restores to itself everywhere, borders included, for any q
 * and frame sizes that are no multiple of the step. */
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

/* The float build's window (src/window_f32.c), not public API; weak so this
 * test also links against the fixed build, which has none (then skipped). */
extern void dhpsf_hann_f32(float *w, int len) __attribute__((weak));

static void test_hann_formula(void **state)
{
    static const int lens[] = {2, 3, 4, 5, 31, 32, 33, 64, 65, 128, 256, 1024};
    size_t li;
    (void)state;
    if (!dhpsf_hann_f32) {
        print_message("no dhpsf_hann_f32 in this build (%s arithmetic): window formula not checked\n",
                      dhpsf_arithmetic());
        skip();
    }
    for (li = 0; li < sizeof lens / sizeof lens[0]; li++) {
        const int len = lens[li];
        float *w = (float *)tu_xmalloc(sizeof(float) * (size_t)len);
        int i;
        dhpsf_hann_f32(w, len);
        /* endpoints 0, symmetric, in [0, 1], the formula itself */
        assert_true(fabsf(w[0]) <= 1e-7f);
        assert_true(fabsf(w[len - 1]) <= 1e-7f);
        for (i = 0; i < len; i++) {
            double ref = 0.5 * (1.0 - cos(2.0 * 3.14159265358979323846 * i / (len - 1)));
            assert_true(fabs(w[i] - ref) <= 1e-6);
            assert_true(w[i] >= 0.0f && w[i] <= 1.0f);
            assert_true(fabsf(w[i] - w[len - 1 - i]) <= 1e-6f);
        }
        if (len & 1) assert_true(fabsf(w[len / 2] - 1.0f) <= 1e-7f); /* centre 1 for odd length */
        free(w);
    }
}

/* Full-frame processing of a constant frame with the given geometry; returns
 * the worst |restored − v| / max(|v|, 1) over every pixel. */
static double flat_error(int w, int h, int tile_w, int tile_h, int q, float v, dhpsf_sample type)
{
    tu_calib tc;
    dhpsf_config cfg;
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_err e;
    tu_capture cap;
    dhpsf_sink sink;
    dhpsf_band band;
    dhpsf_grid g;
    void *frame;
    double worst = 0.0;
    size_t i, n = (size_t)w * h;
    if (type == DHPSF_SAMPLE_F32 && tu_fixed()) {
        /* the fixed build takes integers: the same value as u16, if it is one */
        if (v != floorf(v) || v < 0.0f || v > 65535.0f) return -1.0;
        type = DHPSF_SAMPLE_U16;
    }
    tu_calib_default(&tc);
    cfg = tu_config(w, 0, q);
    cfg.tile_w = tile_w;
    cfg.tile_h = tile_h;
    ctx = tu_ctx_new(&ws, &cfg, &tc.cal, &e);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, h, &g), DHPSF_OK);
    tu_capture_init(&cap, w, h, 1, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    band = tu_band_f32(NULL, w, h, (size_t)w);
    band.type = type;
    if (type == DHPSF_SAMPLE_U8) {
        unsigned char *f = (unsigned char *)tu_xmalloc(n);
        memset(f, (int)v, n);
        frame = f;
        band.row_stride = (size_t)w;
    } else if (type == DHPSF_SAMPLE_U16) {
        uint16_t *f = (uint16_t *)tu_xmalloc(2 * n);
        for (i = 0; i < n; i++) f[i] = (uint16_t)v;
        frame = f;
        band.row_stride = 2 * (size_t)w;
    } else {
        float *f = tu_image(w, h);
        tu_fill(f, w, h, v);
        frame = f;
    }
    band.plane[0] = frame;
    assert_int_equal(dhpsf_process_frame(ctx, &band, &sink), DHPSF_OK);
    assert_true(tu_capture_complete(&cap, 0));
    for (i = 0; i < n; i++) {
        double d = fabs((double)cap.restored[0][i] - v) / (fabs(v) > 1.0 ? fabs(v) : 1.0);
        if (!(d <= worst)) worst = d; /* NaN counts as worst */
    }
    assert_true(tu_ws_canary_ok(&ws));
    tu_capture_free(&cap);
    free(frame);
    tu_ws_free(&ws);
    return worst;
}

static void test_flat_restores_exactly(void **state)
{
    static const struct {
        int w, h, tw, th, q;
        float v;
        dhpsf_sample type;
    } cases[] = {
        {300, 200, 64, 64, 2, 100.0f, DHPSF_SAMPLE_F32},
        {300, 200, 64, 64, 4, 100.0f, DHPSF_SAMPLE_F32},
        {300, 200, 64, 64, 3, 100.0f, DHPSF_SAMPLE_F32},
        {300, 200, 64, 64, 8, 100.0f, DHPSF_SAMPLE_F32},
        {300, 200, 64, 64, 4, 0.37f, DHPSF_SAMPLE_F32},
        {300, 200, 64, 64, 2, 4000.0f, DHPSF_SAMPLE_F32},
        {300, 200, 64, 64, 4, -12.5f, DHPSF_SAMPLE_F32},
        {300, 200, 64, 64, 4, 0.0f, DHPSF_SAMPLE_F32},
        {300, 200, 64, 64, 4, 255.0f, DHPSF_SAMPLE_U8},
        {300, 200, 64, 64, 2, 1.0f, DHPSF_SAMPLE_U8},
        {300, 200, 64, 64, 4, 65535.0f, DHPSF_SAMPLE_U16},
        {64, 64, 64, 64, 2, 10.0f, DHPSF_SAMPLE_F32},   /* exactly one tile */
        {65, 97, 64, 64, 4, 10.0f, DHPSF_SAMPLE_F32},   /* one tile plus a sliver */
        {301, 203, 128, 64, 4, 50.0f, DHPSF_SAMPLE_F32}, /* rectangular tiles */
        {257, 131, 64, 128, 2, 50.0f, DHPSF_SAMPLE_F32},
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        double err = flat_error(cases[i].w, cases[i].h, cases[i].tw, cases[i].th, cases[i].q, cases[i].v,
                                cases[i].type);
        if (err < 0.0) {
            print_message("flat v %g: not an integer, skipped in the fixed build\n", (double)cases[i].v);
            continue;
        }
        {
            /* the fixed build's rounding is absolute: allow it 0.1 of an
             * input step, which matters (relatively) only for tiny values */
            double bound = 1e-3;
            if (dhpsf_arith() == DHPSF_ARITH_FIXED && cases[i].v != 0.0f)
                bound = fmax(1e-3, 0.1 / fabs((double)cases[i].v));
            print_message("flat %dx%d tile %dx%d q %d v %g: max rel error %.3g (bound %.3g)\n", cases[i].w,
                          cases[i].h, cases[i].tw, cases[i].th, cases[i].q, (double)cases[i].v, err, bound);
            assert_true(err < bound);
        }
    }
}

/* A linear ramp is not restored exactly (the filter acts on its slope, and
 * the mirrored border turns it into a tent), but the window normalisation
 * must not leave a seam or step at tile joints: away from the borders (3/4
 * of a tile) the restored ramp's second difference stays small. Measured
 * 3.0 on a ramp of 20 and 10 per px (tile 64, q 4) with a fixed SNR, 4.1
 * with the noise-adaptive filter (a noiseless ramp opens every ring). */
static void test_ramp_no_seams(void **state)
{
    const int w = 300, h = 200;
    tu_calib tc;
    dhpsf_config cfg = tu_config(w, 64, 4);
    tu_ws ws;
    dhpsf_ctx *ctx;
    tu_capture cap;
    dhpsf_sink sink;
    dhpsf_grid g;
    float *f = tu_image(w, h);
    double worst = 0.0;
    int x, y;
    (void)state;
    tu_calib_default(&tc);
    ctx = tu_ctx_new(&ws, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, h, &g), DHPSF_OK);
    for (y = 0; y < h; y++)
        for (x = 0; x < w; x++) f[y * w + x] = 10000.0f + 20.0f * x + 10.0f * y; /* integers: exact in u16 too */
    tu_capture_init(&cap, w, h, 1, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    assert_int_equal(tu_process_float(ctx, f, w, h, (size_t)w, &sink), DHPSF_OK);
    for (y = 56; y < h - 56; y++)
        for (x = 56; x < w - 56; x++) {
            const float *r = cap.restored[0];
            double d = fabs(r[y * w + x - 1] - 2.0 * r[y * w + x] + r[y * w + x + 1]) +
                       fabs(r[(y - 1) * w + x] - 2.0 * r[y * w + x] + r[(y + 1) * w + x]);
            if (!(d <= worst)) worst = d;
        }
    print_message("ramp (slope 20, 10 per px): max |second difference| %.3g (bound 5)\n", worst);
    assert_true(worst < 5.0);
    tu_capture_free(&cap);
    free(f);
    tu_ws_free(&ws);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hann_formula),
        cmocka_unit_test(test_flat_restores_exactly),
        cmocka_unit_test(test_ramp_no_seams),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
