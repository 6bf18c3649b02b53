/* Streaming (dhpsf.h "Streaming"): any cut of the frame into bands gives
 * bit-identical outputs to the whole frame; rows arrive once each, in order,
 * as soon as they are final; u8, u16 and float samples of the same values
 * agree bit for bit; RGB interleaved and planar agree. */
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

#define W 320
#define H 300
#define T 64
#define Q 4

typedef struct {
    unsigned char *u8;   /* planes interleaved (planes samples per pixel) */
    uint16_t *u16;       /* same values, row stride padded */
    float *f32;          /* same values, pixel stride 2 (junk between) */
    int planes;
    size_t u16_stride;   /* in samples */
} frame_set;

/* A coded scene quantised to 0..255 and stored three ways. */
static void make_frame(frame_set *f, int planes, uint64_t seed)
{
    float *src = tu_image(W, H), *img = tu_image(W, H);
    size_t i, n = (size_t)W * H;
    int c;
    f->planes = planes;
    f->u16_stride = (size_t)W * planes + 5;
    f->u8 = (unsigned char *)tu_xmalloc(n * planes);
    f->u16 = (uint16_t *)tu_xmalloc(sizeof(uint16_t) * f->u16_stride * H);
    f->f32 = (float *)tu_xmalloc(sizeof(float) * n * planes * 2);
    for (c = 0; c < planes; c++) {
        tu_texture_leaves(src, W, H, 10.0f, 245.0f, seed + (uint64_t)c);
        tu_render_pair(src, img, W, H, 35.0 + 40.0 * c, 6.9, 1.3);
        tu_add_noise(img, W, H, 1.0f, seed + 10u + (uint64_t)c);
        for (i = 0; i < n; i++) {
            long v = lroundf(img[i]);
            v = v < 0 ? 0 : v > 255 ? 255 : v;
            f->u8[i * planes + c] = (unsigned char)v;
            f->u16[(i / W) * f->u16_stride + (i % W) * planes + c] = (uint16_t)v;
            f->f32[(i * planes + c) * 2] = (float)v;
            f->f32[(i * planes + c) * 2 + 1] = -1e30f; /* junk the stride must skip */
        }
    }
    free(src);
    free(img);
}

static void free_frame(frame_set *f)
{
    free(f->u8);
    free(f->u16);
    free(f->f32);
}

/* Band of rows y0..y0+rows-1 in one of the three layouts. */
static dhpsf_band band_of(const frame_set *f, dhpsf_sample type, int y0, int rows)
{
    dhpsf_band b;
    int c;
    memset(&b, 0, sizeof b);
    b.width = W;
    b.rows = rows;
    b.planes = f->planes;
    b.type = type;
    for (c = 0; c < f->planes; c++) {
        if (type == DHPSF_SAMPLE_U8) {
            b.plane[c] = f->u8 + (size_t)y0 * W * f->planes + c;
            b.pixel_stride = (size_t)f->planes;
            b.row_stride = (size_t)W * f->planes;
        } else if (type == DHPSF_SAMPLE_U16) {
            b.plane[c] = f->u16 + (size_t)y0 * f->u16_stride + c;
            b.pixel_stride = (size_t)f->planes;
            b.row_stride = f->u16_stride * sizeof(uint16_t);
        } else {
            b.plane[c] = f->f32 + ((size_t)y0 * W * f->planes + c) * 2;
            b.pixel_stride = (size_t)f->planes * 2;
            b.row_stride = (size_t)W * f->planes * 2 * sizeof(float);
        }
    }
    return b;
}

/* band sizes: > 0 fixed; 0 = whole frame in one process_frame call; < 0 = random with seed -size. */
static void run(dhpsf_ctx *ctx, const frame_set *f, dhpsf_sample type, int band_rows, tu_capture *cap)
{
    dhpsf_grid g;
    dhpsf_sink sink;
    dhpsf_band b;
    tu_rng r;
    int y = 0;
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    tu_capture_init(cap, W, H, f->planes, g.cols, g.rows);
    tu_capture_sink(cap, &sink);
    if (band_rows == 0) {
        b = band_of(f, type, 0, H);
        assert_int_equal(dhpsf_process_frame(ctx, &b, &sink), DHPSF_OK);
    } else {
        tu_rng_seed(&r, (uint64_t)(-band_rows));
        assert_int_equal(dhpsf_frame_begin(ctx, H, &sink), DHPSF_OK);
        while (y < H) {
            int n = band_rows > 0 ? band_rows : tu_rng_range(&r, 0, 90);
            if (n > H - y) n = H - y;
            b = band_of(f, type, y, n);
            assert_int_equal(dhpsf_push_rows(ctx, &b), DHPSF_OK);
            y += n;
        }
        assert_int_equal(dhpsf_frame_end(ctx), DHPSF_OK);
    }
    assert_int_equal(cap->errors, 0);
    assert_true(tu_capture_complete(cap, 0));
}

static void assert_same(const tu_capture *a, const tu_capture *b, const char *what)
{
    size_t n = sizeof(float) * (size_t)W * H;
    int c;
    if (memcmp(a->depth, b->depth, n) || memcmp(a->conf, b->conf, n))
        fail_msg("%s: depth or confidence rows differ", what);
    for (c = 0; c < a->planes; c++)
        if (memcmp(a->restored[c], b->restored[c], n)) fail_msg("%s: restored plane %d differs", what, c);
    if (a->grid_cols != b->grid_cols || a->grid_rows != b->grid_rows ||
        memcmp(a->tiles, b->tiles, sizeof(dhpsf_tile) * (size_t)a->grid_cols * a->grid_rows))
        fail_msg("%s: tile grid differs", what);
}

static void check_bands(int planes)
{
    static const int sizes[] = {1, 7, 64, 16, 300, -1, -2, -3};
    tu_calib tc;
    dhpsf_config cfg = tu_config(W, T, Q);
    tu_ws w;
    dhpsf_ctx *ctx;
    frame_set f;
    tu_capture ref, cap;
    size_t i;
    int valid = 0, k;
    tu_calib_default(&tc);
    cfg.planes = planes;
    ctx = tu_ctx_new(&w, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    make_frame(&f, planes, 100u + (uint64_t)planes);
    run(ctx, &f, DHPSF_SAMPLE_U8, 0, &ref);
    for (k = 0; k < ref.grid_cols * ref.grid_rows; k++) valid += ref.tiles[k].valid;
    assert_true(valid > ref.grid_cols * ref.grid_rows / 2); /* a meaningful comparison */
    for (i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        char what[64];
        snprintf(what, sizeof what, "%d planes, bands of %d rows", planes, sizes[i]);
        run(ctx, &f, DHPSF_SAMPLE_U8, sizes[i], &cap);
        assert_same(&ref, &cap, what);
        tu_capture_free(&cap);
    }
    if (!tu_fixed()) {
        run(ctx, &f, DHPSF_SAMPLE_U16, 0, &cap);
        assert_same(&ref, &cap, "u16");
        tu_capture_free(&cap);
        run(ctx, &f, DHPSF_SAMPLE_F32, -4, &cap);
        assert_same(&ref, &cap, "float, random bands");
        tu_capture_free(&cap);
        run(ctx, &f, DHPSF_SAMPLE_U16, 5, &cap);
        assert_same(&ref, &cap, "u16, bands of 5");
        tu_capture_free(&cap);
    } else {
        /* the fixed build scales its input ring by the sample type, so u8
         * and u16 of the same values agree closely, not bit for bit; each
         * type is still exact under any cut into bands */
        tu_capture r16;
        double worst = 0.0;
        int same_valid = 0, both = 0;
        run(ctx, &f, DHPSF_SAMPLE_U16, 0, &r16);
        run(ctx, &f, DHPSF_SAMPLE_U16, 5, &cap);
        assert_same(&r16, &cap, "u16, bands of 5");
        tu_capture_free(&cap);
        run(ctx, &f, DHPSF_SAMPLE_U16, -4, &cap);
        assert_same(&r16, &cap, "u16, random bands");
        tu_capture_free(&cap);
        for (k = 0; k < ref.grid_cols * ref.grid_rows; k++) {
            same_valid += ref.tiles[k].valid == r16.tiles[k].valid;
            if (ref.tiles[k].valid && r16.tiles[k].valid) {
                double d = fabs(ref.tiles[k].z_mm - r16.tiles[k].z_mm);
                both++;
                if (d > worst) worst = d;
            }
        }
        print_message("fixed build, u8 vs u16: validity agrees on %d of %d tiles, worst z difference %.3f mm\n",
                      same_valid, ref.grid_cols * ref.grid_rows, worst);
        assert_true(same_valid >= 0.95 * ref.grid_cols * ref.grid_rows);
        assert_true(worst < 0.5);
        {
            dhpsf_band b = band_of(&f, DHPSF_SAMPLE_F32, 0, H);
            assert_int_equal(dhpsf_process_frame(ctx, &b, NULL), DHPSF_ERR_FORMAT);
        }
        tu_capture_free(&r16);
    }
    print_message("%d plane(s): %d of %d tiles valid; 8 band cuts%s bit-identical\n", planes, valid,
                  ref.grid_cols * ref.grid_rows, tu_fixed() ? "" : ", u16 and float all");
    tu_capture_free(&ref);
    free_frame(&f);
    tu_ws_free(&w);
}

static void test_bands_grey(void **state)
{
    (void)state;
    check_bands(1);
}

static void test_bands_rgb(void **state)
{
    (void)state;
    check_bands(3);
}

/* Planar RGB (three separate buffers) equals interleaved RGB. */
static void test_rgb_planar(void **state)
{
    tu_calib tc;
    dhpsf_config cfg = tu_config(W, T, Q);
    tu_ws w;
    dhpsf_ctx *ctx;
    frame_set f;
    tu_capture ref, cap;
    dhpsf_sink sink;
    dhpsf_band b;
    dhpsf_grid g;
    unsigned char *pl[3];
    int c, i;
    (void)state;
    tu_calib_default(&tc);
    cfg.planes = 3;
    ctx = tu_ctx_new(&w, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    make_frame(&f, 3, 555);
    run(ctx, &f, DHPSF_SAMPLE_U8, 0, &ref);
    memset(&b, 0, sizeof b);
    b.width = W; b.rows = H; b.planes = 3; b.type = DHPSF_SAMPLE_U8; b.pixel_stride = 1; b.row_stride = W;
    for (c = 0; c < 3; c++) {
        pl[c] = (unsigned char *)tu_xmalloc((size_t)W * H);
        for (i = 0; i < W * H; i++) pl[c][i] = f.u8[(size_t)i * 3 + c];
        b.plane[c] = pl[c];
    }
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    tu_capture_init(&cap, W, H, 3, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    assert_int_equal(dhpsf_process_frame(ctx, &b, &sink), DHPSF_OK);
    assert_same(&ref, &cap, "planar RGB");
    /* depth comes from plane 1 (green): the grey run of plane 1 alone has the same grid */
    {
        dhpsf_config c1 = tu_config(W, T, Q);
        tu_ws w1;
        dhpsf_ctx *x1 = tu_ctx_new(&w1, &c1, &tc.cal, NULL);
        tu_capture g1;
        dhpsf_sink s1;
        dhpsf_band b1 = b;
        assert_non_null(x1);
        b1.planes = 1;
        b1.plane[0] = pl[1];
        tu_capture_init(&g1, W, H, 1, g.cols, g.rows);
        tu_capture_sink(&g1, &s1);
        assert_int_equal(dhpsf_process_frame(x1, &b1, &s1), DHPSF_OK);
        assert_memory_equal(g1.tiles, ref.tiles, sizeof(dhpsf_tile) * (size_t)g.cols * g.rows);
        assert_memory_equal(g1.depth, ref.depth, sizeof(float) * W * H);
        tu_capture_free(&g1);
        tu_ws_free(&w1);
    }
    for (c = 0; c < 3; c++) free(pl[c]);
    tu_capture_free(&cap);
    tu_capture_free(&ref);
    free_frame(&f);
    tu_ws_free(&w);
}

/* Rows leave as soon as final: pushing one row at a time through a tall
 * frame, restored rows trail the input by at most M rows (row y is final
 * when the last tile over it, starting at or above y, is complete: M − 1 at
 * worst) and depth rows by at most M/2 + 2S (the grid row under y, at M/2,
 * plus the next one the 3×3 median needs); nothing leaves before the first
 * tile row is complete. Measured: 63 and 62 rows for M = 64, S = 16. */
static void test_latency(void **state)
{
    const int tall = 1000, S = T / Q;
    tu_calib tc;
    dhpsf_config cfg = tu_config(W, T, Q);
    tu_ws w;
    dhpsf_ctx *ctx;
    float *src = tu_image(W, tall), *img = tu_image(W, tall);
    tu_capture cap;
    dhpsf_sink sink;
    dhpsf_grid g;
    int r, worst_rest = 0, worst_depth = 0, before_end_rest, before_end_depth;
    (void)state;
    tu_calib_default(&tc);
    ctx = tu_ctx_new(&w, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    tu_texture_leaves(src, W, tall, 0.0f, 250.0f, 8);
    tu_render_pair(src, img, W, tall, 120.0, 7.2, 1.3);
    assert_int_equal(dhpsf_grid_for(ctx, tall, &g), DHPSF_OK);
    tu_capture_init(&cap, W, tall, 1, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    assert_int_equal(dhpsf_frame_begin(ctx, tall, &sink), DHPSF_OK);
    for (r = 1; r <= tall; r++) {
        int rest, depth;
        assert_int_equal(tu_push_float(ctx, img + (size_t)(r - 1) * W, W, 1, W), DHPSF_OK);
        rest = cap.rows_seen[DHPSF_ROW_RESTORED][0];
        depth = cap.rows_seen[DHPSF_ROW_DEPTH][0];
        assert_true(rest <= r && depth <= r);
        if (r < T) {
            assert_int_equal(rest, 0);
            assert_int_equal(depth, 0);
        }
        if (r - rest > worst_rest) worst_rest = r - rest;
        if (r >= T + 3 * S && r - depth > worst_depth) worst_depth = r - depth;
    }
    before_end_rest = cap.rows_seen[DHPSF_ROW_RESTORED][0];
    before_end_depth = cap.rows_seen[DHPSF_ROW_DEPTH][0];
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_OK);
    assert_true(tu_capture_complete(&cap, 0));
    print_message("latency (rows in - rows out): restored %d (bound %d), depth %d (bound %d); "
                  "before frame_end %d restored and %d depth rows of %d were out\n",
                  worst_rest, T, worst_depth, T / 2 + 2 * S, before_end_rest, before_end_depth, tall);
    assert_true(worst_rest <= T);
    assert_true(worst_depth <= T / 2 + 2 * S);
    assert_true(before_end_rest >= tall - T);
    assert_true(before_end_depth >= tall - T - 2 * S);
    tu_capture_free(&cap);
    free(src);
    free(img);
    tu_ws_free(&w);
}

/* Depth-only contexts stream the same depth as full ones. */
static void test_depth_only_same_depth(void **state)
{
    tu_calib tc;
    dhpsf_config cfg = tu_config(W, T, Q);
    tu_ws w1, w2;
    dhpsf_ctx *full, *donly;
    frame_set f;
    tu_capture a, b;
    dhpsf_grid g;
    dhpsf_sink sink;
    dhpsf_band band;
    (void)state;
    tu_calib_default(&tc);
    full = tu_ctx_new(&w1, &cfg, &tc.cal, NULL);
    cfg.depth_only = 1;
    donly = tu_ctx_new(&w2, &cfg, &tc.cal, NULL);
    assert_non_null(full);
    assert_non_null(donly);
    make_frame(&f, 1, 31);
    run(full, &f, DHPSF_SAMPLE_U8, 0, &a);
    assert_int_equal(dhpsf_grid_for(donly, H, &g), DHPSF_OK);
    assert_int_equal(g.restore_cols, 0);
    tu_capture_init(&b, W, H, 1, g.cols, g.rows);
    tu_capture_sink(&b, &sink);
    band = band_of(&f, DHPSF_SAMPLE_U8, 0, H);
    assert_int_equal(dhpsf_process_frame(donly, &band, &sink), DHPSF_OK);
    assert_true(tu_capture_complete(&b, 1));
    assert_int_equal(b.rows_seen[DHPSF_ROW_RESTORED][0], 0);
    assert_memory_equal(a.tiles, b.tiles, sizeof(dhpsf_tile) * (size_t)g.cols * g.rows);
    assert_memory_equal(a.depth, b.depth, sizeof(float) * W * H);
    tu_capture_free(&a);
    tu_capture_free(&b);
    free_frame(&f);
    tu_ws_free(&w1);
    tu_ws_free(&w2);
}

/* A NaN or an infinity in a float band is refused with DHPSF_ERR_SAMPLE
 * before any of the band is taken (it once spread over a tile
 * neighbourhood of the restored image): the same band, repaired, then
 * completes the frame with the outputs of a clean one. */
static void test_f32_nonfinite_refused(void **state)
{
    tu_calib tc;
    dhpsf_config cfg = tu_config(W, T, Q);
    tu_ws w;
    dhpsf_ctx *ctx;
    frame_set f;
    tu_capture ref, cap;
    dhpsf_grid g;
    dhpsf_sink sink;
    dhpsf_band b;
    const float bad[] = {NAN, INFINITY, -INFINITY};
    size_t at = ((size_t)200 * W * 3 + (size_t)77 * 3 + 2) * 2; /* row 200, column 77, plane 2 */
    float keep;
    int k;
    (void)state;
    if (tu_fixed()) skip(); /* the fixed build takes no float samples (DHPSF_ERR_FORMAT) */
    tu_calib_default(&tc);
    cfg.planes = 3;
    ctx = tu_ctx_new(&w, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    make_frame(&f, 3, 77);
    run(ctx, &f, DHPSF_SAMPLE_F32, 0, &ref);
    keep = f.f32[at];
    for (k = 0; k < 3; k++) {
        f.f32[at] = bad[k];
        b = band_of(&f, DHPSF_SAMPLE_F32, 0, H);
        assert_int_equal(dhpsf_process_frame(ctx, &b, NULL), DHPSF_ERR_SAMPLE);
    }
    /* streaming: the bad band is refused whole, the frame goes on */
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    tu_capture_init(&cap, W, H, 3, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    assert_int_equal(dhpsf_frame_begin(ctx, H, &sink), DHPSF_OK);
    b = band_of(&f, DHPSF_SAMPLE_F32, 0, 150);
    assert_int_equal(dhpsf_push_rows(ctx, &b), DHPSF_OK);
    b = band_of(&f, DHPSF_SAMPLE_F32, 150, H - 150);
    assert_int_equal(dhpsf_push_rows(ctx, &b), DHPSF_ERR_SAMPLE);
    f.f32[at] = keep;
    assert_int_equal(dhpsf_push_rows(ctx, &b), DHPSF_OK);
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_OK);
    assert_true(tu_capture_complete(&cap, 0));
    assert_same(&ref, &cap, "float, a refused band pushed again");
    /* the junk between samples (pixel stride 2) is never looked at */
    f.f32[at + 1] = NAN;
    b = band_of(&f, DHPSF_SAMPLE_F32, 0, H);
    assert_int_equal(dhpsf_process_frame(ctx, &b, NULL), DHPSF_OK);
    tu_capture_free(&ref);
    tu_capture_free(&cap);
    free_frame(&f);
    tu_ws_free(&w);
}

/* Strides whose size arithmetic wraps around are refused, not followed
 * out of the buffer. */
static void test_stride_overflow_refused(void **state)
{
    tu_calib tc;
    dhpsf_config cfg = tu_config(W, T, Q);
    tu_ws w;
    dhpsf_ctx *ctx;
    frame_set f;
    dhpsf_band b;
    (void)state;
    tu_calib_default(&tc);
    ctx = tu_ctx_new(&w, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    make_frame(&f, 1, 5);
    assert_int_equal(dhpsf_frame_begin(ctx, H, NULL), DHPSF_OK);
    /* (width − 1) · pixel_stride wraps to a few hundred */
    b = band_of(&f, DHPSF_SAMPLE_U8, 0, 1);
    b.pixel_stride = SIZE_MAX / (W - 1) + 2;
    assert_int_equal(dhpsf_push_rows(ctx, &b), DHPSF_ERR_ARG);
    b.rows = 4;
    b.row_stride = SIZE_MAX;
    assert_int_equal(dhpsf_push_rows(ctx, &b), DHPSF_ERR_ARG);
    /* a row stride the rows cannot all be reached with */
    b = band_of(&f, DHPSF_SAMPLE_U8, 0, 3);
    b.row_stride = SIZE_MAX / 2 + 1;
    assert_int_equal(dhpsf_push_rows(ctx, &b), DHPSF_ERR_ARG);
    /* and nothing was taken: the whole frame still goes in */
    b = band_of(&f, DHPSF_SAMPLE_U8, 0, H);
    assert_int_equal(dhpsf_push_rows(ctx, &b), DHPSF_OK);
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_OK);
    free_frame(&f);
    tu_ws_free(&w);
}

/* The grid geometry the header promises. */
static void test_grid_geometry(void **state)
{
    tu_calib tc;
    dhpsf_config cfg = tu_config(W, T, Q);
    tu_ws w;
    dhpsf_ctx *ctx;
    dhpsf_grid g;
    (void)state;
    tu_calib_default(&tc);
    ctx = tu_ctx_new(&w, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    assert_int_equal(g.step_x, T / Q);
    assert_int_equal(g.step_y, T / Q);
    /* border tiles: the first centre within M/4 of the edge, one step
     * further in would not be; the last within M/4 of the far edge */
    assert_true(g.x0 <= T / 4 && g.x0 + g.step_x > T / 4 && g.x0 < T / 2);
    assert_true(g.y0 <= T / 4 && g.y0 + g.step_y > T / 4 && g.y0 < T / 2);
    assert_true(g.x0 + (g.cols - 1) * g.step_x >= W - 1 - T / 4 && g.x0 + (g.cols - 2) * g.step_x < W - 1 - T / 4);
    assert_true(g.y0 + (g.rows - 1) * g.step_y >= H - 1 - T / 4 && g.y0 + (g.rows - 2) * g.step_y < H - 1 - T / 4);
    /* the inner tiles among them: windows inside the frame */
    assert_true(g.cols > (W - T) / (T / Q) + 1 && g.rows > (H - T) / (T / Q) + 1);
    assert_true(g.restore_cols == g.cols && g.restore_rows == g.rows);
    tu_ws_free(&w);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bands_grey), cmocka_unit_test(test_bands_rgb),
        cmocka_unit_test(test_rgb_planar), cmocka_unit_test(test_latency),
        cmocka_unit_test(test_depth_only_same_depth), cmocka_unit_test(test_grid_geometry),
        cmocka_unit_test(test_f32_nonfinite_refused), cmocka_unit_test(test_stride_overflow_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
