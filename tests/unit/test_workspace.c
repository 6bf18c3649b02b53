/* Caller-owned memory (docs/api.md, "Rules the library keeps"): workspace size vs init,
 * alignment, argument and configuration errors, independence of the frame
 * height, nothing written outside the workspace, and the streaming state
 * machine's errors. */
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

static void test_size_and_init(void **state)
{
    tu_calib tc;
    dhpsf_config cfg;
    tu_ws w;
    dhpsf_ctx *ctx = (dhpsf_ctx *)&w; /* any non-NULL value: init must reset it */
    size_t size;
    (void)state;
    tu_calib_default(&tc);
    cfg = tu_config(320, 64, 4);
    size = dhpsf_workspace_size(&cfg, &tc.cal);
    assert_true(size > 0);
    tu_ws_alloc(&w, size);
    assert_int_equal(dhpsf_init(w.ws, size - 1, &cfg, &tc.cal, &ctx), DHPSF_ERR_SIZE);
    assert_null(ctx);
    assert_int_equal(dhpsf_init(w.ws, 0, &cfg, &tc.cal, &ctx), DHPSF_ERR_SIZE);
    assert_int_equal(dhpsf_init(w.ws + 1, size - 1, &cfg, &tc.cal, &ctx), DHPSF_ERR_ALIGN);
    assert_int_equal(dhpsf_init(w.ws + 8, size - 8, &cfg, &tc.cal, &ctx), DHPSF_ERR_ALIGN);
    assert_int_equal(dhpsf_init(NULL, size, &cfg, &tc.cal, &ctx), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_init(w.ws, size, NULL, &tc.cal, &ctx), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_init(w.ws, size, &cfg, NULL, &ctx), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_init(w.ws, size, &cfg, &tc.cal, NULL), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_workspace_size(NULL, &tc.cal), 0);
    assert_int_equal(dhpsf_workspace_size(&cfg, NULL), 0);
    /* exactly the advertised size works; the context lives inside ws */
    assert_int_equal(dhpsf_init(w.ws, size, &cfg, &tc.cal, &ctx), DHPSF_OK);
    assert_non_null(ctx);
    assert_true((unsigned char *)ctx >= w.ws && (unsigned char *)ctx < w.ws + size);
    assert_true(tu_ws_canary_ok(&w));
    /* the resolved configuration: defaults filled in, width/tile kept */
    {
        const dhpsf_config *rc = dhpsf_get_config(ctx);
        assert_non_null(rc);
        assert_int_equal(rc->width, 320);
        assert_int_equal(rc->tile_w, 64);
        assert_int_equal(rc->tile_h, 64);
        assert_int_equal(rc->q, 4);
        assert_int_equal(rc->planes, 1);
        assert_int_equal(rc->median, 3);   /* tile 64: the median's default below 256 */
        assert_int_equal(rc->peak, DHPSF_PEAK_FIT);
        assert_true(rc->conf_min == 1.0f && rc->tex_min == 1.0f && rc->wiener_snr == 0.0f);   /* SNR 0: measured per tile */
        assert_true(fabsf(rc->annulus_lo_px - 0.85f * 6.5f) < 1e-4f && fabsf(rc->annulus_hi_px - 1.15f * 7.5f) < 1e-4f);
        assert_true(fabsf(rc->smooth_px - 0.75f * 1.3f) < 1e-4f);
        assert_true(fabsf(rc->wiener_sigma - 64.0f / (6.2831853f * 1.3f)) < 1e-3f);   /* σ̂ = M/(2πσ) */
    }
    assert_null(dhpsf_get_config(NULL));
    /* conf_min < 0 resolves to −1 (kept by a second resolve): every tile with a peak is valid */
    {
        dhpsf_config r = cfg;
        r.conf_min = -1.0f;
        assert_int_equal(dhpsf_config_resolve(&r, &tc.cal), DHPSF_OK);
        assert_true(r.conf_min == -1.0f);
        assert_int_equal(dhpsf_config_resolve(&r, &tc.cal), DHPSF_OK);
        assert_true(r.conf_min == -1.0f);
    }
    tu_ws_free(&w);
    /* at a 16-byte (not 64-byte) aligned address too */
    tu_ws_alloc(&w, size + 16);
    assert_int_equal(dhpsf_init(w.ws + 16, size, &cfg, &tc.cal, &ctx), DHPSF_OK);
    tu_ws_free(&w);
}

/* Bad configurations: dhpsf_workspace_size says 0, init and resolve give the
 * error. */
static void test_bad_configs(void **state)
{
    tu_calib tc;
    static const struct {
        const char *what;
        int tile_w, tile_h, q, median, planes, depth_only, width, peak;
        float snr, smooth;
        dhpsf_err code;
    } cases[] = {
        {"tile 48", 48, 48, 4, 0, 0, 0, 320, 0, 0, 0, DHPSF_ERR_ARG},
        {"tile 2048", 2048, 2048, 4, 0, 0, 0, 4096, 0, 0, 0, DHPSF_ERR_ARG},
        {"tile 16", 16, 16, 4, 0, 0, 0, 320, 0, 0, 0, DHPSF_ERR_ARG},
        {"tile_w 96", 96, 64, 4, 0, 0, 0, 320, 0, 0, 0, DHPSF_ERR_ARG},
        {"q 9", 64, 64, 9, 0, 0, 0, 320, 0, 0, 0, DHPSF_ERR_ARG},
        {"q -1", 64, 64, -1, 0, 0, 0, 320, 0, 0, 0, DHPSF_ERR_ARG},
        {"q 1 with restoration", 64, 64, 1, 0, 0, 0, 320, 0, 0, 0, DHPSF_ERR_ARG},
        {"median 4", 64, 64, 4, 4, 0, 0, 320, 0, 0, 0, DHPSF_ERR_ARG},
        {"median 7", 64, 64, 4, 7, 0, 0, 320, 0, 0, 0, DHPSF_ERR_ARG},
        {"planes 2", 64, 64, 4, 0, 2, 0, 320, 0, 0, 0, DHPSF_ERR_FORMAT},
        {"planes 4", 64, 64, 4, 0, 4, 0, 320, 0, 0, 0, DHPSF_ERR_FORMAT},
        {"depth_only 2", 64, 64, 4, 0, 0, 2, 320, 0, 0, 0, DHPSF_ERR_ARG},
        {"width < tile", 64, 64, 4, 0, 0, 0, 63, 0, 0, 0, DHPSF_ERR_FRAME_SIZE},
        {"width 0", 64, 64, 4, 0, 0, 0, 0, 0, 0, 0, DHPSF_ERR_ARG},
        {"width -5", 64, 64, 4, 0, 0, 0, -5, 0, 0, 0, DHPSF_ERR_ARG},
        {"peak 3", 64, 64, 4, 0, 0, 0, 320, 3, 0, 0, DHPSF_ERR_ARG},
        {"snr 2e6", 64, 64, 4, 0, 0, 0, 320, 0, 2e6f, 0, DHPSF_ERR_ARG},
        {"snr -1", 64, 64, 4, 0, 0, 0, 320, 0, -1.0f, 0, DHPSF_ERR_ARG},
        {"smooth 20", 64, 64, 4, 0, 0, 0, 320, 0, 0, 20.0f, DHPSF_ERR_ARG},
        {"annulus does not fit tile 32", 32, 32, 4, 0, 0, 0, 320, 0, 0, 0, DHPSF_ERR_ARG},
    };
    size_t i;
    (void)state;
    tu_calib_default(&tc);
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        dhpsf_config cfg = tu_config(cases[i].width, 0, cases[i].q), r;
        unsigned char *big = (unsigned char *)tu_xmalloc(1 << 20);
        unsigned char *ws = big + (16 - (uintptr_t)big % 16) % 16;
        dhpsf_ctx *ctx;
        cfg.tile_w = cases[i].tile_w;
        cfg.tile_h = cases[i].tile_h;
        cfg.median = cases[i].median;
        cfg.planes = cases[i].planes;
        cfg.depth_only = cases[i].depth_only;
        cfg.peak = cases[i].peak;
        cfg.wiener_snr = cases[i].snr;
        cfg.smooth_px = cases[i].smooth;
        r = cfg;
        if (dhpsf_config_resolve(&r, &tc.cal) != cases[i].code)
            fail_msg("%s: resolve gave %d, expected %d", cases[i].what, dhpsf_config_resolve(&r, &tc.cal), cases[i].code);
        assert_int_equal(dhpsf_workspace_size(&cfg, &tc.cal), 0);
        assert_int_equal(dhpsf_init(ws, (1 << 20) - 16, &cfg, &tc.cal, &ctx), cases[i].code);
        assert_null(ctx);
        free(big);
    }
    /* q 0 takes the default (4), q 1 is fine without restoration, q 8 is fine */
    {
        dhpsf_config cfg = tu_config(320, 64, 0);
        tu_ws w;
        dhpsf_ctx *ctx = tu_ctx_new(&w, &cfg, &tc.cal, NULL);
        assert_non_null(ctx);
        assert_int_equal(dhpsf_get_config(ctx)->q, 4);
        tu_ws_free(&w);
        cfg = tu_config(320, 64, 1);
        cfg.depth_only = 1;
        ctx = tu_ctx_new(&w, &cfg, &tc.cal, NULL);
        assert_non_null(ctx);
        tu_ws_free(&w);
        cfg = tu_config(320, 64, 8);
        ctx = tu_ctx_new(&w, &cfg, &tc.cal, NULL);
        assert_non_null(ctx);
        tu_ws_free(&w);
    }
    /* an invalid calibration is refused with its own error */
    {
        dhpsf_config cfg = tu_config(320, 64, 4);
        tc.theta[5] = tc.theta[4];
        assert_int_equal(dhpsf_workspace_size(&cfg, &tc.cal), 0);
        assert_int_equal(dhpsf_config_resolve(&cfg, &tc.cal), DHPSF_ERR_CAL_MONOTONE);
    }
}

/* Depth-only needs less; restoration scales with planes; tile size matters;
 * nothing depends on the height (not even part of the config). */
static void test_size_relations(void **state)
{
    tu_calib tc;
    dhpsf_config a = tu_config(640, 64, 4), b;
    size_t s1, s_do, s3, s_w, s128;
    (void)state;
    tu_calib_default(&tc);
    s1 = dhpsf_workspace_size(&a, &tc.cal);
    b = a; b.depth_only = 1;
    s_do = dhpsf_workspace_size(&b, &tc.cal);
    b = a; b.planes = 3;
    s3 = dhpsf_workspace_size(&b, &tc.cal);
    b = a; b.width = 1280;
    s_w = dhpsf_workspace_size(&b, &tc.cal);
    b = a; b.tile_w = b.tile_h = 128;
    s128 = dhpsf_workspace_size(&b, &tc.cal);
    print_message("workspace bytes: 640 wide tile 64: %zu, depth only %zu, RGB %zu, 1280 wide %zu, tile 128 %zu\n", s1,
                  s_do, s3, s_w, s128);
    assert_true(s_do > 0 && s_do < s1);
    assert_true(s3 > s1);
    assert_true(s_w > s1 && s_w < 2 * s1 + 4096);
    assert_true(s128 > s1);
    /* one context reused for every frame height */
    assert_true(s1 < (size_t)64 * 640 * 4 * 8); /* a few tile rows of the frame, not a frame */
}

/* Processes one textured frame of the given height with ctx, checks the
 * sink got everything and no canary byte changed. */
static void process_height(dhpsf_ctx *ctx, tu_ws *w, int width, int height, uint64_t seed)
{
    dhpsf_grid g;
    tu_capture cap;
    dhpsf_sink sink;
    float *src = tu_image(width, height), *img = tu_image(width, height);
    int i, valid = 0, inner = 0, inner_valid = 0;
    tu_texture_leaves(src, width, height, 0.0f, 250.0f, seed);
    tu_render_pair(src, img, width, height, 100.0, 7.1, 1.3);
    assert_int_equal(dhpsf_grid_for(ctx, height, &g), DHPSF_OK);
    tu_capture_init(&cap, width, height, 1, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    assert_int_equal(tu_process_float(ctx, img, width, height, (size_t)width, &sink), DHPSF_OK);
    assert_true(tu_capture_complete(&cap, dhpsf_get_config(ctx)->depth_only));
    assert_true(tu_ws_canary_ok(w));
    for (i = 0; i < g.cols * g.rows; i++) {
        /* centre of tile i; its window (tile_w × tile_h) inside the frame or not */
        const int cx = g.x0 + (i % g.cols) * g.step_x, cy = g.y0 + (i / g.cols) * g.step_y;
        const int tw = dhpsf_get_config(ctx)->tile_w, th = dhpsf_get_config(ctx)->tile_h;
        const int in = cx - tw / 2 >= 0 && cx + tw / 2 <= width && cy - th / 2 >= 0 && cy + th / 2 <= height;
        valid += cap.tiles[i].valid;
        inner += in;
        inner_valid += in && cap.tiles[i].valid;
    }
    print_message("height %d: grid %dx%d, %d valid (inner tiles %d of %d)\n", height, g.cols, g.rows, valid,
                  inner_valid, inner);
    /* most tiles get a depth; a frame one tile tall is two thirds border
     * tiles (three quarters of a window, cut to the same extent both ways),
     * and its inner tiles must be mostly valid */
    assert_true(inner_valid > inner / 2);
    assert_true(height < 2 * dhpsf_get_config(ctx)->tile_h ? 3 * valid > g.cols * g.rows : valid > g.cols * g.rows / 2);
    tu_capture_free(&cap);
    free(src);
    free(img);
}

static void test_height_independent(void **state)
{
    const int width = 192;
    tu_calib tc;
    dhpsf_config cfg = tu_config(width, 64, 4);
    tu_ws w;
    dhpsf_ctx *ctx;
    (void)state;
    tu_calib_default(&tc);
    ctx = tu_ctx_new(&w, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    process_height(ctx, &w, width, 256, 1);
    process_height(ctx, &w, width, 2000, 2);
    process_height(ctx, &w, width, 64, 3);   /* exactly one tile row */
    process_height(ctx, &w, width, 301, 4);  /* not a multiple of the step */
    process_height(ctx, &w, width, 256, 5);
    tu_ws_free(&w);
    /* RGB and depth-only too */
    cfg.planes = 3;
    ctx = tu_ctx_new(&w, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    {
        const int h = 700;
        unsigned char *rgb = (unsigned char *)tu_xmalloc((size_t)width * h * 3);
        tu_rng r;
        dhpsf_band band;
        int c, i;
        tu_rng_seed(&r, 11);
        for (i = 0; i < width * h * 3; i++) rgb[i] = (unsigned char)(tu_rng_u64(&r) & 0xff);
        memset(&band, 0, sizeof band);
        band.width = width; band.rows = h; band.planes = 3; band.type = DHPSF_SAMPLE_U8;
        for (c = 0; c < 3; c++) band.plane[c] = rgb + c;
        band.pixel_stride = 3;
        band.row_stride = (size_t)width * 3;
        assert_int_equal(dhpsf_process_frame(ctx, &band, NULL), DHPSF_OK);
        assert_true(tu_ws_canary_ok(&w));
        free(rgb);
    }
    tu_ws_free(&w);
    cfg.planes = 1;
    cfg.depth_only = 1;
    ctx = tu_ctx_new(&w, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    process_height(ctx, &w, width, 999, 6);
    tu_ws_free(&w);
}

/* Frames go in as float in the float build, as u16 in the fixed build:
 * rows y0 .. y0 + rows - 1 of the g_rows-row test image, never past it. */
static const float *g_img;
static const uint16_t *g_u16;
static int g_rows;
static dhpsf_band band_at(int width, int y0, int rows)
{
    dhpsf_band b;
    assert_true(y0 >= 0 && rows >= 0 && y0 + rows <= g_rows);
    b = tu_band_f32(g_img + (size_t)y0 * width, width, rows, (size_t)width);
    if (tu_fixed()) {
        b.type = DHPSF_SAMPLE_U16;
        b.plane[0] = g_u16 + (size_t)y0 * width;
        b.row_stride = sizeof(uint16_t) * (size_t)width;
    }
    return b;
}

/* The streaming state machine. */
static void test_stream_states(void **state)
{
    const int width = 160, height = 100;
    tu_calib tc;
    dhpsf_config cfg = tu_config(width, 64, 4);
    tu_ws w;
    dhpsf_ctx *ctx;
    float *img = tu_image(width, height), tile[64 * 64];
    uint16_t *u16 = (uint16_t *)tu_xmalloc(sizeof(uint16_t) * (size_t)width * height);
    unsigned char *u8 = (unsigned char *)tu_xmalloc((size_t)width * height);
    dhpsf_band band;
    dhpsf_tile t;
    dhpsf_grid g;
    int i;
    (void)state;
    tu_calib_default(&tc);
    tu_texture_noise(img, width, height, 0.0f, 100.0f, 3);
    for (i = 0; i < width * height; i++) img[i] = floorf(img[i]); /* integers: the same in every type */
    tu_to_u16(img, width, height, (size_t)width, u16);
    for (i = 0; i < width * height; i++) u8[i] = (unsigned char)img[i];
    g_img = img;
    g_u16 = u16;
    g_rows = height;
    memset(tile, 0, sizeof tile);
    ctx = tu_ctx_new(&w, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);

    /* frames smaller than a tile */
    assert_int_equal(dhpsf_frame_begin(ctx, 63, NULL), DHPSF_ERR_FRAME_SIZE);
    assert_int_equal(dhpsf_frame_begin(ctx, 0, NULL), DHPSF_ERR_FRAME_SIZE);
    assert_int_equal(dhpsf_frame_begin(ctx, -1, NULL), DHPSF_ERR_FRAME_SIZE);
    assert_int_equal(dhpsf_grid_for(ctx, 63, &g), DHPSF_ERR_FRAME_SIZE);
    band = band_at(width, 0, 63);
    assert_int_equal(dhpsf_process_frame(ctx, &band, NULL), DHPSF_ERR_FRAME_SIZE);
    assert_int_equal(dhpsf_frame_begin(NULL, 64, NULL), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_grid_for(NULL, 64, &g), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_grid_for(ctx, 64, NULL), DHPSF_ERR_ARG);

    /* rows before frame_begin, frame_end without a frame */
    band = band_at(width, 0, 10);
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_ERR_STATE);
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_ERR_STATE);

    /* rows past the frame end; frame_end before all rows */
    assert_int_equal(dhpsf_frame_begin(ctx, height, NULL), DHPSF_OK);
    band = band_at(width, 0, 60);
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_OK);
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_ERR_STATE);                   /* 60 of 100 */
    assert_int_equal(dhpsf_estimate_tile(ctx, tile, 64, &t), DHPSF_ERR_STATE); /* busy streaming */
    /* 41 rows when 40 are left: a band of 41 real rows (59..99 of the image;
     * which rows they are does not matter to the state check) */
    band = band_at(width, 59, 41);
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_ERR_STATE);            /* 60 + 41 > 100 */
    band = band_at(width, 60, 40);
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_OK);
    band = band_at(width, 0, 1);
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_ERR_STATE);            /* frame is full */
    band = band_at(width, 0, 0);
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_OK);                   /* an empty band is harmless */
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_OK);
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_ERR_STATE);                   /* twice */
    assert_int_equal(dhpsf_estimate_tile(ctx, tile, 64, &t), DHPSF_OK);       /* idle again */

    /* bad bands: wrong width, planes, type, NULL plane, strides */
    assert_int_equal(dhpsf_frame_begin(ctx, height, NULL), DHPSF_OK);
    band = band_at(width, 0, 10);
    band.width = width - 1;
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_ERR_FRAME_SIZE);
    band = band_at(width, 0, 10);
    band.planes = 3;
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_ERR_FORMAT);
    band = band_at(width, 0, 10);
    band.type = (dhpsf_sample)7;
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_ERR_FORMAT);
    band = band_at(width, 0, 10);
    band.plane[0] = NULL;
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_ERR_ARG);
    band = band_at(width, 0, 10);
    band.pixel_stride = 0;
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_ERR_ARG);
    band = band_at(width, 0, 10);
    band.row_stride -= band.type == DHPSF_SAMPLE_U16 ? 2 : 4; /* rows overlap */
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_ERR_ARG);
    band = band_at(width, 0, 10);
    band.rows = -1;
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_ERR_ARG);
    band = band_at(width, 0, 10);
    band.plane[0] = (const char *)band.plane[0] + 1;
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_ERR_ALIGN);
    assert_int_equal(dhpsf_push_rows(ctx, NULL), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_push_rows(NULL, &band), DHPSF_ERR_ARG);
    /* none of the refused bands counted: the whole frame still fits */
    band = band_at(width, 0, height);
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_OK);
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_OK);

    /* one sample type per frame (the fixed build scales its ring by it) */
    assert_int_equal(dhpsf_frame_begin(ctx, height, NULL), DHPSF_OK);
    band = tu_band_f32(NULL, width, 30, (size_t)width);
    band.type = DHPSF_SAMPLE_U8;
    band.plane[0] = u8;
    band.row_stride = (size_t)width;
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_OK);
    band.type = DHPSF_SAMPLE_U16;
    band.plane[0] = u16 + 30 * width;
    band.row_stride = 2 * (size_t)width;
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_ERR_FORMAT);
    band.type = DHPSF_SAMPLE_U8;
    band.plane[0] = u8 + 30 * width;
    band.row_stride = (size_t)width;
    band.rows = height - 30;
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_OK);
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_OK);
    /* float samples: taken by the float build only */
    band = tu_band_f32(img, width, height, (size_t)width);
    assert_int_equal(dhpsf_process_frame(ctx, &band, NULL), tu_fixed() ? DHPSF_ERR_FORMAT : DHPSF_OK);

    /* frame_begin again mid-frame starts over */
    assert_int_equal(dhpsf_frame_begin(ctx, height, NULL), DHPSF_OK);
    band = band_at(width, 0, 30);
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_OK);
    assert_int_equal(dhpsf_frame_begin(ctx, height, NULL), DHPSF_OK);
    band = band_at(width, 0, height);
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_OK);
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_OK);
    /* a failed process_frame leaves the context usable */
    band = band_at(width, 0, height);
    band.width = width - 1;
    assert_int_equal(dhpsf_process_frame(ctx, &band, NULL), DHPSF_ERR_FRAME_SIZE);
    band = band_at(width, 0, height);
    assert_int_equal(dhpsf_process_frame(ctx, &band, NULL), DHPSF_OK);
    assert_int_equal(dhpsf_process_frame(ctx, NULL, NULL), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_process_frame(NULL, &band, NULL), DHPSF_ERR_ARG);
    assert_true(tu_ws_canary_ok(&w));
    tu_ws_free(&w);
    free(img);
    free(u16);
    free(u8);
}

/* The workspace's initial bytes must not matter: a context placed in memory
 * full of 0x00, of 0xff (NaN patterns) or of random bytes gives bit-identical
 * outputs, every confidence finite. (Reads of not-yet-written workspace show
 * here, and under valgrind as uninitialised values.) */
static void test_workspace_contents_irrelevant(void **state)
{
    const int width = 320, height = 300;
    tu_calib tc;
    dhpsf_config cfg = tu_config(width, 64, 4);
    float *src = tu_image(width, height), *img = tu_image(width, height);
    tu_capture cap[3];
    int fill, i, nonfinite = 0, differ = 0;
    (void)state;
    tu_calib_default(&tc);
    tu_texture_leaves(src, width, height, 0.0f, 250.0f, 77);
    tu_render_pair(src, img, width, height, 60.0, 6.8, 1.3);
    for (fill = 0; fill < 3; fill++) {
        size_t size = dhpsf_workspace_size(&cfg, &tc.cal), k;
        tu_ws w;
        dhpsf_ctx *ctx;
        dhpsf_grid g;
        dhpsf_sink sink;
        tu_rng r;
        tu_ws_alloc(&w, size);
        tu_rng_seed(&r, 5);
        for (k = 0; k < size; k++) w.ws[k] = fill == 0 ? 0x00 : fill == 1 ? 0xff : (unsigned char)tu_rng_u64(&r);
        assert_int_equal(dhpsf_init(w.ws, size, &cfg, &tc.cal, &ctx), DHPSF_OK);
        assert_int_equal(dhpsf_grid_for(ctx, height, &g), DHPSF_OK);
        tu_capture_init(&cap[fill], width, height, 1, g.cols, g.rows);
        tu_capture_sink(&cap[fill], &sink);
        assert_int_equal(tu_process_float(ctx, img, width, height, (size_t)width, &sink), DHPSF_OK);
        assert_true(tu_capture_complete(&cap[fill], 0));
        assert_true(tu_ws_canary_ok(&w));
        tu_ws_free(&w);
    }
    for (i = 0; i < width * height; i++)
        if (!isfinite(cap[1].conf[i])) nonfinite++;
    if (nonfinite)
        print_message("workspace filled with 0xff: %d confidence values not finite (first rows: %g %g)\n", nonfinite,
                      (double)cap[1].conf[0], (double)cap[1].conf[width]);
    for (fill = 1; fill < 3; fill++) {
        size_t n = sizeof(float) * (size_t)width * height;
        if (memcmp(cap[0].conf, cap[fill].conf, n) || memcmp(cap[0].depth, cap[fill].depth, n) ||
            memcmp(cap[0].restored[0], cap[fill].restored[0], n) ||
            memcmp(cap[0].tiles, cap[fill].tiles, sizeof(dhpsf_tile) * (size_t)cap[0].grid_cols * cap[0].grid_rows)) {
            print_message("outputs with workspace fill %d differ from fill 0x00\n", fill);
            differ++;
        }
    }
    for (fill = 0; fill < 3; fill++) tu_capture_free(&cap[fill]);
    free(src);
    free(img);
    assert_int_equal(nonfinite, 0);
    assert_int_equal(differ, 0);
}

/* Two contexts side by side share nothing: interleaved streaming on both
 * gives what each gives alone. */
static void test_two_contexts(void **state)
{
    const int width = 192, height = 192;
    tu_calib tc;
    dhpsf_config cfg = tu_config(width, 64, 4);
    tu_ws w1, w2;
    dhpsf_ctx *c1, *c2;
    float *a = tu_image(width, height), *b = tu_image(width, height), *src = tu_image(width, height);
    tu_capture ca, cb, ref;
    dhpsf_sink sa, sb, sr;
    dhpsf_grid g;
    int y;
    (void)state;
    tu_calib_default(&tc);
    tu_texture_leaves(src, width, height, 0.0f, 200.0f, 21);
    tu_render_pair(src, a, width, height, 40.0, 6.8, 1.3);
    tu_render_pair(src, b, width, height, 150.0, 7.3, 1.3);
    c1 = tu_ctx_new(&w1, &cfg, &tc.cal, NULL);
    c2 = tu_ctx_new(&w2, &cfg, &tc.cal, NULL);
    assert_non_null(c1);
    assert_non_null(c2);
    assert_int_equal(dhpsf_grid_for(c1, height, &g), DHPSF_OK);
    tu_capture_init(&ca, width, height, 1, g.cols, g.rows);
    tu_capture_init(&cb, width, height, 1, g.cols, g.rows);
    tu_capture_init(&ref, width, height, 1, g.cols, g.rows);
    tu_capture_sink(&ca, &sa);
    tu_capture_sink(&cb, &sb);
    tu_capture_sink(&ref, &sr);
    assert_int_equal(dhpsf_frame_begin(c1, height, &sa), DHPSF_OK);
    assert_int_equal(dhpsf_frame_begin(c2, height, &sb), DHPSF_OK);
    for (y = 0; y < height; y += 16) {
        assert_int_equal(tu_push_float(c1, a + y * width, width, 16, (size_t)width), DHPSF_OK);
        assert_int_equal(tu_push_float(c2, b + y * width, width, 16, (size_t)width), DHPSF_OK);
    }
    assert_int_equal(dhpsf_frame_end(c2), DHPSF_OK);
    assert_int_equal(dhpsf_frame_end(c1), DHPSF_OK);
    assert_int_equal(tu_process_float(c2, a, width, height, (size_t)width, &sr), DHPSF_OK); /* a through the other context */
    assert_memory_equal(ca.restored[0], ref.restored[0], sizeof(float) * (size_t)width * height);
    assert_memory_equal(ca.tiles, ref.tiles, sizeof(dhpsf_tile) * (size_t)g.cols * g.rows);
    assert_true(tu_ws_canary_ok(&w1) && tu_ws_canary_ok(&w2));
    tu_capture_free(&ca);
    tu_capture_free(&cb);
    tu_capture_free(&ref);
    free(a);
    free(b);
    free(src);
    tu_ws_free(&w1);
    tu_ws_free(&w2);
}

static void test_strerror(void **state)
{
    int e;
    (void)state;
    for (e = 0; e >= DHPSF_ERR_RUNNER; e--) {
        const char *s = dhpsf_strerror(e);
        assert_non_null(s);
        assert_true(strlen(s) > 3);
        if (e < 0) assert_string_not_equal(s, dhpsf_strerror(e + 1));
    }
    assert_non_null(dhpsf_strerror(-999));
    assert_non_null(dhpsf_strerror(5));
    /* the arithmetic: the enum and the text agree */
    assert_string_equal(dhpsf_arithmetic(), dhpsf_arith() == DHPSF_ARITH_FIXED ? "fixed" : "float");
    /* frozen values */
    assert_int_equal(DHPSF_ERR_CAL_VERSION, -5);
    assert_int_equal(DHPSF_ERR_CAL_MONOTONE, -10);
    assert_int_equal(DHPSF_ERR_FRAME_SIZE, -14);
    assert_int_equal(DHPSF_ERR_SAMPLE, -16);
    assert_int_equal(DHPSF_ERR_RUNNER, -17);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_size_and_init),  cmocka_unit_test(test_bad_configs),
        cmocka_unit_test(test_size_relations), cmocka_unit_test(test_height_independent),
        cmocka_unit_test(test_stream_states),  cmocka_unit_test(test_two_contexts),
        cmocka_unit_test(test_workspace_contents_irrelevant),
        cmocka_unit_test(test_strerror),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
