/* The core's defects of the reliability audit (issue #20), each a case that
 * failed before its fix:
 *  - an uninitialised (zeroed) workspace passed as a context: every call
 *    refuses it with DHPSF_ERR_ARG (dhpsf_frame_begin divided by zero);
 *  - dhpsf_depth_to_u16 with NULL or a bad scale: DHPSF_ERR_ARG (it
 *    dereferenced NULL);
 *  - a huge finite float sample (3e38): DHPSF_ERR_SAMPLE (it gave inf/NaN
 *    restored pixels with DHPSF_OK); DHPSF_SAMPLE_MAX itself is taken;
 *  - a band reaching past the frame is refused for its row count before its
 *    samples are read (it was scanned for NaN first);
 *  - calibration: a p_range that leaves out the table's own p, and a key
 *    given twice, are refused with the line (both were accepted).
 * The 32-bit workspace size is tested under qemu-arm (tests/platform). */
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

static void test_uninitialised_context(void **state)
{
    static unsigned char zeroed[1 << 16] __attribute__((aligned(16)));
    dhpsf_ctx *ctx = (dhpsf_ctx *)(void *)zeroed;
    dhpsf_band band;
    dhpsf_grid g;
    dhpsf_tile t;
    float tile[64 * 64];
    (void)state;
    memset(zeroed, 0, sizeof zeroed);
    memset(&band, 0, sizeof band);
    memset(tile, 0, sizeof tile);
    assert_int_equal(dhpsf_frame_begin(ctx, 128, NULL), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_process_frame(ctx, &band, NULL), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_frame_begin_int(ctx, 128, NULL), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_process_frame_int(ctx, &band, NULL), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_grid_for(ctx, 128, &g), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_estimate_tile(ctx, tile, 64, &t), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_set_runner(ctx, NULL, NULL), DHPSF_ERR_ARG);
    assert_null(dhpsf_get_config(ctx));
    memset(zeroed, 0x5a, sizeof zeroed);   /* garbage is no context either */
    assert_int_equal(dhpsf_frame_begin(ctx, 128, NULL), DHPSF_ERR_ARG);
}

static void test_depth_codes_arguments(void **state)
{
    const float z[3] = { 1000.0f, NAN, 0.04f };
    uint16_t out[3] = { 7, 7, 7 };
    (void)state;
    assert_int_equal(dhpsf_depth_to_u16(NULL, 3, 10.0f, out), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_depth_to_u16(z, 3, 10.0f, NULL), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_depth_to_u16(z, 3, 0.0f, out), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_depth_to_u16(z, 3, NAN, out), DHPSF_ERR_ARG);
    assert_int_equal(out[0], 7);
    assert_int_equal(dhpsf_depth_to_u16(NULL, 0, 10.0f, NULL), DHPSF_OK);
    assert_int_equal(dhpsf_depth_to_u16(z, 3, 10.0f, out), DHPSF_OK);
    assert_int_equal(out[0], 10000);
    assert_int_equal(out[1], 0);
    assert_int_equal(out[2], 1);
}

static void test_huge_float_sample(void **state)
{
    const int w = 128, h = 128;
    tu_calib tc;
    dhpsf_config cfg = tu_config(w, 64, 4);
    tu_ws ws;
    dhpsf_ctx *ctx;
    float *img = tu_image(w, h);
    tu_capture cap;
    dhpsf_grid g;
    dhpsf_sink sink;
    int i;
    (void)state;
    if (tu_fixed()) { free(img); skip(); }   /* the fixed build takes no F32 band at all */
    tu_calib_default(&tc);
    ctx = tu_ctx_new(&ws, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, h, &g), DHPSF_OK);
    tu_texture_noise(img, w, h, 10.0f, 200.0f, 5);
    img[40 * w + 50] = 3e38f;
    assert_int_equal(tu_process_float(ctx, img, w, h, (size_t)w, NULL), DHPSF_ERR_SAMPLE);
    img[40 * w + 50] = -3e38f;
    assert_int_equal(tu_process_float(ctx, img, w, h, (size_t)w, NULL), DHPSF_ERR_SAMPLE);
    img[40 * w + 50] = nextafterf(DHPSF_SAMPLE_MAX, INFINITY);
    assert_int_equal(tu_process_float(ctx, img, w, h, (size_t)w, NULL), DHPSF_ERR_SAMPLE);
    /* the largest sample taken: every output finite */
    img[40 * w + 50] = DHPSF_SAMPLE_MAX;
    tu_capture_init(&cap, w, h, 1, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    assert_int_equal(tu_process_float(ctx, img, w, h, (size_t)w, &sink), DHPSF_OK);
    for (i = 0; i < w * h; i++) assert_true(isfinite(cap.restored[0][i]));
    tu_capture_free(&cap);
    free(img);
    tu_ws_free(&ws);
}

/* rows past the frame's end are refused by count, never read */
static void test_row_count_before_samples(void **state)
{
    const int w = 128, h = 100;
    tu_calib tc;
    dhpsf_config cfg = tu_config(w, 64, 4);
    tu_ws ws;
    dhpsf_ctx *ctx;
    float *img = tu_image(w, h + 10);
    dhpsf_band b;
    (void)state;
    if (tu_fixed()) { free(img); skip(); }
    tu_calib_default(&tc);
    ctx = tu_ctx_new(&ws, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    tu_texture_noise(img, w, h + 10, 10.0f, 200.0f, 6);
    img[(size_t)(h + 5) * w] = NAN;                       /* in a row past the frame */
    assert_int_equal(dhpsf_frame_begin(ctx, h, NULL), DHPSF_OK);
    b = tu_band_f32(img, w, 60, (size_t)w);
    assert_int_equal(dhpsf_push_rows(ctx, &b), DHPSF_OK);
    b = tu_band_f32(img + (size_t)60 * w, w, 50, (size_t)w);   /* 50 rows where 40 remain */
    assert_int_equal(dhpsf_push_rows(ctx, &b), DHPSF_ERR_STATE);
    b = tu_band_f32(img + (size_t)60 * w, w, 40, (size_t)w);
    assert_int_equal(dhpsf_push_rows(ctx, &b), DHPSF_OK);
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_OK);
    free(img);
    tu_ws_free(&ws);
}

static dhpsf_err parse(const char *text, int *line)
{
    static dhpsf_calib_buf buf;
    return dhpsf_calib_parse(text, strlen(text), &buf, line);
}

static void test_calibration_rules(void **state)
{
    static const char head[] = "dhpsf-calibration 1\nunits z_mm theta_deg p_px\nsigma_px 1.3\n";
    static const char rows[] = "samples 3\n950 10 7.7\n1000 90 8\n1050 170 8.4\nend\n";
    char text[1024];
    int line = -1;
    (void)state;
    snprintf(text, sizeof text, "%stheta_range 10 170\np_range 7.7 8.4\n%s", head, rows);
    assert_int_equal(parse(text, &line), DHPSF_OK);
    /* the table's p outside p_range */
    snprintf(text, sizeof text, "%stheta_range 10 170\np_range 3 4\n%s", head, rows);
    assert_int_equal(parse(text, &line), DHPSF_ERR_CAL_RANGE);
    snprintf(text, sizeof text, "%stheta_range 10 170\np_range 7.8 8.4\n%s", head, rows);
    assert_int_equal(parse(text, &line), DHPSF_ERR_CAL_RANGE);
    snprintf(text, sizeof text, "%stheta_range 10 170\np_range 7.7 8.3\n%s", head, rows);
    assert_int_equal(parse(text, &line), DHPSF_ERR_CAL_RANGE);
    /* a key twice: refused on the second one's line */
    snprintf(text, sizeof text, "%stheta_range 10 170\np_range 7.7 8.4\nsigma_px 1.4\n%s", head, rows);
    assert_int_equal(parse(text, &line), DHPSF_ERR_CAL_SYNTAX);
    assert_int_equal(line, 6);
    snprintf(text, sizeof text, "%stheta_range 10 170\np_range 7.7 8.4\nsuggest q 4\nsuggest q 2\n%s", head, rows);
    assert_int_equal(parse(text, &line), DHPSF_ERR_CAL_SYNTAX);
    assert_int_equal(line, 7);
    snprintf(text, sizeof text, "%stheta_range 10 170\ntheta_range 10 170\np_range 7.7 8.4\n%s", head, rows);
    assert_int_equal(parse(text, &line), DHPSF_ERR_CAL_SYNTAX);
    assert_int_equal(line, 5);
    /* different suggestions are different keys */
    snprintf(text, sizeof text, "%stheta_range 10 170\np_range 7.7 8.4\nsuggest q 4\nsuggest tile 128\n%s", head, rows);
    assert_int_equal(parse(text, &line), DHPSF_OK);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_uninitialised_context), cmocka_unit_test(test_depth_codes_arguments),
        cmocka_unit_test(test_huge_float_sample),     cmocka_unit_test(test_row_count_before_samples),
        cmocka_unit_test(test_calibration_rules),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
