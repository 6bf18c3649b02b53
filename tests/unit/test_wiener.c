/* Restoration (docs/algorithm.md §3): a textured scene imaged through the lobe
 * pair at one depth comes back closer to the all-in-focus image (texture *
 * one lobe) than the coded input, by a stated margin; the Wiener gain keeps
 * noise bounded. */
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

/* These scenes are rendered with the two-Gaussian model, whose truth carries
 * the lobe's own blur: undoing more than the twin (the library's default
 * σ̂, tuned on the physical simulator's sharper all-in-focus target) would
 * sharpen past it. So the filter here models exactly one lobe: σ̂ = M/(2πσ)
 * with a 20% margin, the ringing-safe width of docs/algorithm.md §3. */
static dhpsf_config lobe_config(int width, int tile)
{
    dhpsf_config c = tu_config(width, tile, 4);
    c.wiener_sigma = 1.2f * (float)tile / (6.2831853f * 1.3f);
    return c;
}

#define W 384
#define H 320
#define MARGIN 32

typedef struct {
    double coded, restored, coded_all, restored_all;
    int valid, tiles;
} wiener_result;

/* texture -> coded (pair at z, + noise) and truth (one lobe); restores coded
 * with a tile x tile context; RMS errors against the truth. */
static void run_scene(int tile, double z, int texture, uint64_t seed, wiener_result *res)
{
    tu_calib tc;
    dhpsf_config cfg = lobe_config(W, tile);
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_grid g;
    tu_capture cap;
    dhpsf_sink sink;
    float *src = tu_image(W, H), *coded = tu_image(W, H), *truth = tu_image(W, H);
    int i;
    tu_calib_default(&tc);
    ctx = tu_ctx_new(&ws, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    if (texture) tu_texture_noise(src, W, H, 0.0f, 255.0f, seed);
    else tu_texture_leaves(src, W, H, 20.0f, 230.0f, seed);
    tu_render_pair(src, coded, W, H, tu_model_theta(z), tu_model_p(z), 1.3);
    tu_add_noise(coded, W, H, 1.0f, seed + 1);
    tu_render_focus(src, truth, W, H, 1.3);
    tu_capture_init(&cap, W, H, 1, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    assert_int_equal(tu_process_float(ctx, coded, W, H, W, &sink), DHPSF_OK);
    assert_true(tu_capture_complete(&cap, 0));
    res->coded = tu_rms_diff(coded, truth, W, H, MARGIN);
    res->restored = tu_rms_diff(cap.restored[0], truth, W, H, MARGIN);
    res->coded_all = tu_rms_diff(coded, truth, W, H, 0);
    res->restored_all = tu_rms_diff(cap.restored[0], truth, W, H, 0);
    res->tiles = g.cols * g.rows;
    res->valid = 0;
    for (i = 0; i < res->tiles; i++) res->valid += cap.tiles[i].valid;
    tu_capture_free(&cap);
    free(src);
    free(coded);
    free(truth);
    tu_ws_free(&ws);
}

/* Bounds: restored RMS error at most 55% of the coded one away from the
 * borders (measured 0.33..0.51 with the noise-adaptive filter, whose model
 * floor 1/SNR 0.02 is set for real optics, not this exact two-lobe model),
 * at most 60% over the whole frame including the mirrored borders
 * (measured 0.40..0.57). */
static void test_restoration_gain(void **state)
{
    static const struct {
        int tile;
        double z;
        int texture;
    } cases[] = {
        {128, 960.0, 0}, {128, 990.0, 0}, {128, 1030.0, 0}, {64, 960.0, 0}, {64, 1030.0, 0}, {128, 1012.0, 1},
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        wiener_result r;
        run_scene(cases[i].tile, cases[i].z, cases[i].texture, 77u + i, &r);
        print_message("tile %d z %.0f %s: rms vs all-in-focus coded %.2f restored %.2f (ratio %.3f, bound 0.55); "
                      "whole frame %.3f (bound 0.6); valid tiles %d/%d\n",
                      cases[i].tile, cases[i].z, cases[i].texture ? "noise" : "leaves", r.coded, r.restored,
                      r.restored / r.coded, r.restored_all / r.coded_all, r.valid, r.tiles);
        assert_true(r.restored < 0.55 * r.coded);
        assert_true(r.restored_all < 0.6 * r.coded_all);
    }
}

/* RGB interleaved u8: every plane improves, each restored with the depth
 * plane's (green) estimate. Planes differ in contrast and offset. */
static void test_restoration_rgb(void **state)
{
    tu_calib tc;
    dhpsf_config cfg = lobe_config(W, 128);
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_grid g;
    tu_capture cap;
    dhpsf_sink sink;
    dhpsf_band band;
    float *src = tu_image(W, H), *coded = tu_image(W, H), *truth[3], *cplane[3];
    unsigned char *rgb = (unsigned char *)tu_xmalloc((size_t)W * H * 3);
    const float gain[3] = {0.6f, 1.0f, 0.4f}, off[3] = {40.0f, 10.0f, 120.0f};
    int c, i;
    (void)state;
    tu_calib_default(&tc);
    cfg.planes = 3;
    ctx = tu_ctx_new(&ws, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    tu_texture_leaves(src, W, H, 10.0f, 240.0f, 4242);
    tu_render_pair(src, coded, W, H, tu_model_theta(1005.0), tu_model_p(1005.0), 1.3);
    for (c = 0; c < 3; c++) {
        truth[c] = tu_image(W, H);
        cplane[c] = tu_image(W, H);
        tu_render_focus(src, truth[c], W, H, 1.3);
        for (i = 0; i < W * H; i++) {
            float v = off[c] + gain[c] * coded[i];
            long q = lroundf(v);
            q = q < 0 ? 0 : q > 255 ? 255 : q;
            rgb[(size_t)i * 3 + c] = (unsigned char)q;
            cplane[c][i] = (float)q;
            truth[c][i] = off[c] + gain[c] * truth[c][i];
        }
    }
    tu_capture_init(&cap, W, H, 3, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    memset(&band, 0, sizeof band);
    band.width = W;
    band.rows = H;
    band.planes = 3;
    band.type = DHPSF_SAMPLE_U8;
    for (c = 0; c < 3; c++) band.plane[c] = rgb + c;
    band.pixel_stride = 3;
    band.row_stride = (size_t)W * 3;
    assert_int_equal(dhpsf_process_frame(ctx, &band, &sink), DHPSF_OK);
    assert_true(tu_capture_complete(&cap, 0));
    for (c = 0; c < 3; c++) {
        double rc = tu_rms_diff(cplane[c], truth[c], W, H, MARGIN), rr = tu_rms_diff(cap.restored[c], truth[c], W, H, MARGIN);
        print_message("rgb plane %d: coded %.2f restored %.2f (ratio %.3f, bound 0.5)\n", c, rc, rr, rr / rc);
        assert_true(rr < 0.5 * rc);
        free(truth[c]);
        free(cplane[c]);
    }
    tu_capture_free(&cap);
    free(src);
    free(coded);
    free(rgb);
    tu_ws_free(&ws);
}

/* Per-colour calibration (channels 3): each plane imaged through its own
 * lobe pair (R rotated −6° and 8% wider than G, B +5° and 7% narrower) is
 * restored with its own pair; a single (green) table restores R and B
 * worse. Measured: ratio 0.34 on every plane with its own table; with the
 * green table R and B are 1.44x and 1.37x worse (bound 1.25x). */
static void rgb_channel_run(int per_channel, double rms_out[3], double coded_out[3])
{
    static float th[3][21], pp[3][21], z[21];
    static const double dth[3] = {-6.0, 0.0, 5.0}, sp[3] = {1.08, 1.0, 0.93};
    dhpsf_calib cal;
    dhpsf_config cfg = lobe_config(W, 128);
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_grid g;
    tu_capture cap;
    dhpsf_sink sink;
    dhpsf_band band;
    float *src = tu_image(W, H), *coded = tu_image(W, H), *truth = tu_image(W, H), *plane[3];
    unsigned char *rgb = (unsigned char *)tu_xmalloc((size_t)W * H * 3);
    const double zs = 1010.0;
    int c, i;
    for (i = 0; i < 21; i++) {
        z[i] = 950.0f + 5.0f * (float)i;
        for (c = 0; c < 3; c++) {
            th[c][i] = (float)(tu_model_theta(z[i]) + dth[c]);
            pp[c][i] = (float)(tu_model_p(z[i]) * sp[c]);
        }
    }
    memset(&cal, 0, sizeof cal);
    cal.n = 21;
    cal.z_mm = z;
    cal.theta_deg = th[1];
    cal.p_px = pp[1];
    cal.sigma_px = 1.3f;
    cal.theta_min_deg = th[1][0];
    cal.theta_max_deg = th[1][20];
    cal.p_min_px = pp[1][0];
    cal.p_max_px = pp[1][20];
    if (per_channel) {
        cal.channels = 3;
        for (c = 0; c < 3; c++) {
            cal.theta_ch[c] = th[c];
            cal.p_ch[c] = pp[c];
        }
    }
    assert_int_equal(dhpsf_calib_validate(&cal), DHPSF_OK);
    cfg.planes = 3;
    ctx = tu_ctx_new(&ws, &cfg, &cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    tu_texture_leaves(src, W, H, 20.0f, 230.0f, 1234);
    tu_render_focus(src, truth, W, H, 1.3);
    for (c = 0; c < 3; c++) {
        tu_render_pair(src, coded, W, H, tu_model_theta(zs) + dth[c], tu_model_p(zs) * sp[c], 1.3);
        plane[c] = tu_image(W, H);
        for (i = 0; i < W * H; i++) {
            long q = lroundf(coded[i]);
            q = q < 0 ? 0 : q > 255 ? 255 : q;
            rgb[(size_t)i * 3 + c] = (unsigned char)q;
            plane[c][i] = (float)q;
        }
    }
    tu_capture_init(&cap, W, H, 3, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    memset(&band, 0, sizeof band);
    band.width = W; band.rows = H; band.planes = 3; band.type = DHPSF_SAMPLE_U8;
    for (c = 0; c < 3; c++) band.plane[c] = rgb + c;
    band.pixel_stride = 3;
    band.row_stride = (size_t)W * 3;
    assert_int_equal(dhpsf_process_frame(ctx, &band, &sink), DHPSF_OK);
    for (c = 0; c < 3; c++) {
        rms_out[c] = tu_rms_diff(cap.restored[c], truth, W, H, MARGIN);
        coded_out[c] = tu_rms_diff(plane[c], truth, W, H, MARGIN);
        free(plane[c]);
    }
    tu_capture_free(&cap);
    free(src); free(coded); free(truth); free(rgb);
    tu_ws_free(&ws);
}

static void test_restoration_per_colour(void **state)
{
    double own[3], single[3], coded[3];
    int c;
    (void)state;
    rgb_channel_run(1, own, coded);
    rgb_channel_run(0, single, coded);
    for (c = 0; c < 3; c++) {
        print_message("plane %d: coded %.2f, restored with its own table %.2f (ratio %.3f, bound 0.5), "
                      "with the green table %.2f\n",
                      c, coded[c], own[c], own[c] / coded[c], single[c]);
        assert_true(own[c] < 0.5 * coded[c]);
    }
    assert_true(fabs(own[1] - single[1]) < 1e-3 * own[1]); /* green: the same table either way */
    assert_true(single[0] > 1.25 * own[0]);
    assert_true(single[2] > 1.25 * own[2]);
}

/* Flat grey plus white noise: no texture, so the filter runs with fallback
 * parameters; its gain |Ĥ0 D̂|/(|Ĥ0 D̂|² + 1/SNR) never exceeds ½·√SNR
 * (2.87 at SNR 33), so the restored noise is bounded by that, and the mean
 * is kept. Measured: 1.33× the input noise. */
static void test_noise_gain_bounded(void **state)
{
    tu_calib tc;
    dhpsf_config cfg = lobe_config(W, 64);
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_grid g;
    tu_capture cap;
    dhpsf_sink sink;
    float *f = tu_image(W, H), *flat = tu_image(W, H);
    double in_rms, out_rms, mean = 0.0;
    const double bound = 0.5 * sqrt(33.0);
    int i;
    (void)state;
    tu_calib_default(&tc);
    ctx = tu_ctx_new(&ws, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    tu_fill(f, W, H, 100.0f);
    tu_fill(flat, W, H, 100.0f);
    tu_add_noise(f, W, H, 2.0f, 99);
    tu_capture_init(&cap, W, H, 1, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    assert_int_equal(tu_process_float(ctx, f, W, H, W, &sink), DHPSF_OK);
    in_rms = tu_rms_diff(f, flat, W, H, MARGIN);
    out_rms = tu_rms_diff(cap.restored[0], flat, W, H, MARGIN);
    for (i = 0; i < W * H; i++) mean += cap.restored[0][i];
    mean /= (double)W * H;
    print_message("noise: in %.3f out %.3f (ratio %.2f, bound %.2f), mean %.3f\n", in_rms, out_rms, out_rms / in_rms,
                  bound, mean);
    assert_true(out_rms < bound * in_rms);
    assert_true(fabs(mean - 100.0) < 0.05);
    tu_capture_free(&cap);
    free(f);
    free(flat);
    tu_ws_free(&ws);
}

/* Flat grey plus the noise of a demosaiced Bayer plane: white noise kept at
 * one pixel in four (R of RGGB) and bilinearly interpolated, as the --bayer
 * converter does. The interpolation takes the noise above 0.456 cycles/px
 * down by 30 dB and more, so that band no longer stands for the noise at mid
 * frequencies; the filter must see the band's shape (wiener_f32.c) and be at
 * least as cautious as the paper's SNR 33: its restored noise no larger than
 * that filter's (2% for the different closing of rings), and below ½·√33
 * times the input. Float build without the rule: 1.23× the input, 16% above
 * SNR 33's. The fixed build takes this frame rounded to integers: the
 * rounding's white floor fills the band, the rule does not fire, and the
 * band's level (noise plus floor) keeps the filter within 1% of SNR 33's
 * anyway (measured 12.73 against 12.63). A white floor that hides the shape
 * while the band still underestimates the mid-frequency noise is the case
 * this test cannot catch (docs/accuracy.md). */
static double demosaic_noise_rms(float wiener_snr, double *in_rms)
{
    tu_calib tc;
    dhpsf_config cfg = lobe_config(W, 64);
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_grid g;
    tu_capture cap;
    dhpsf_sink sink;
    float *n = tu_image(W, H), *f = tu_image(W, H), *flat = tu_image(W, H);
    double out_rms;
    int x, y;
    cfg.wiener_snr = wiener_snr;
    tu_calib_default(&tc);
    ctx = tu_ctx_new(&ws, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    tu_fill(n, W, H, 0.0f);
    tu_add_noise(n, W, H, 16.0f, 101);
    tu_fill(flat, W, H, 1000.0f);
    for (y = 0; y < H; y++)
        for (x = 0; x < W; x++) {
            /* the R samples sit at even (x, y); W and H are even */
            const int x0 = x & ~1, y0 = y & ~1, x1 = x0 + 2 < W ? x0 + 2 : x0, y1 = y0 + 2 < H ? y0 + 2 : y0;
            const float a = n[y0 * W + x0], b = n[y0 * W + x1], c = n[y1 * W + x0], d = n[y1 * W + x1];
            float v;
            if (!(x & 1) && !(y & 1)) v = a;
            else if (!(y & 1)) v = 0.5f * (a + b);
            else if (!(x & 1)) v = 0.5f * (a + c);
            else v = 0.25f * (a + b + c + d);
            f[y * W + x] = 1000.0f + v;
        }
    tu_capture_init(&cap, W, H, 1, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    assert_int_equal(tu_process_float(ctx, f, W, H, W, &sink), DHPSF_OK);
    *in_rms = tu_rms_diff(f, flat, W, H, MARGIN);
    out_rms = tu_rms_diff(cap.restored[0], flat, W, H, MARGIN);
    tu_capture_free(&cap);
    free(n);
    free(f);
    free(flat);
    tu_ws_free(&ws);
    return out_rms;
}

static void test_noise_gain_bounded_demosaic(void **state)
{
    double in_rms, adaptive, snr33;
    const double bound = 0.5 * sqrt(33.0);
    (void)state;
    adaptive = demosaic_noise_rms(0.0f, &in_rms);
    snr33 = demosaic_noise_rms(33.0f, &in_rms);
    print_message("demosaiced noise: in %.3f, out adaptive %.3f (ratio %.2f, bound %.2f), SNR 33 %.3f\n", in_rms,
                  adaptive, adaptive / in_rms, bound, snr33);
    assert_true(adaptive < bound * in_rms);
    assert_true(adaptive <= 1.02 * snr33);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_restoration_gain),
        cmocka_unit_test(test_restoration_rgb),
        cmocka_unit_test(test_restoration_per_colour),
        cmocka_unit_test(test_noise_gain_bounded),
        cmocka_unit_test(test_noise_gain_bounded_demosaic),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
