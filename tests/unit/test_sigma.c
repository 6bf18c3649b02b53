/* The error bar (src/sigma.c, docs/accuracy.md "the σ model"): a clean tile
 * has a small σ, a noisy one a larger; σ rows are NaN exactly where depth
 * rows are; max_sigma_mm decides validity; the integer sink's σ is the
 * float σ rounded; the configuration checks max_sigma_mm. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "dhpsf/dhpsf.h"
#include "testutil.h"

#define W 384
#define H 320
#define TILE 128
#define Z_TRUE 1000.0

typedef struct {
    double med_sigma;      /* median σ of the valid tiles, mm */
    double med_err;        /* median |z − truth| of the valid tiles, mm */
    int valid_tiles, tiles;
    int valid_px;
    int mismatch;          /* pixels where depth NaN and σ NaN disagree, or σ not > 0 */
} run_stats;

static float *scene(float noise_sd, uint64_t seed)
{
    float *src = tu_image(W, H), *img = tu_image(W, H);
    tu_texture_leaves(src, W, H, 20.0f, 235.0f, seed);
    tu_render_pair(src, img, W, H, tu_model_theta(Z_TRUE), tu_model_p(Z_TRUE), 1.3);
    tu_add_noise(img, W, H, noise_sd, seed + 1);
    free(src);
    return img;
}

static void run(const float *img, float max_sigma, run_stats *st)
{
    tu_calib c;
    dhpsf_config cfg = tu_config(W, TILE, 4);
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_grid g;
    tu_capture cap;
    dhpsf_sink sink;
    double *s, *e;
    int i, n = 0;
    size_t k;
    tu_calib_default(&c);
    cfg.depth_only = 1;
    cfg.max_sigma_mm = max_sigma;
    ctx = tu_ctx_new(&ws, &cfg, &c.cal, NULL);
    assert_non_null(ctx);
    max_sigma = dhpsf_get_config(ctx)->max_sigma_mm;   /* 0: the default, resolved */
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    tu_capture_init(&cap, W, H, 1, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    assert_int_equal(tu_process_float(ctx, img, W, H, (size_t)W, &sink), DHPSF_OK);
    assert_true(tu_capture_complete(&cap, 1));
    memset(st, 0, sizeof *st);
    st->tiles = g.cols * g.rows;
    s = (double *)tu_xmalloc(sizeof(double) * (size_t)st->tiles);
    e = (double *)tu_xmalloc(sizeof(double) * (size_t)st->tiles);
    for (i = 0; i < st->tiles; i++) {
        const dhpsf_tile *t = &cap.tiles[i];
        if (!t->valid) {
            if (!isnan(t->sigma_mm)) st->mismatch++;
            continue;
        }
        if (!(t->sigma_mm > 0.0f) || !(t->sigma_mm <= max_sigma || max_sigma < 0)) st->mismatch++;
        s[n] = t->sigma_mm;
        e[n] = fabs(t->z_mm - Z_TRUE);
        n++;
    }
    st->valid_tiles = n;
    st->med_sigma = n ? tu_median(s, n) : NAN;
    st->med_err = n ? tu_median(e, n) : NAN;
    for (k = 0; k < (size_t)W * H; k++) {
        const int dn = isnan(cap.depth[k]), sn = isnan(cap.sigma[k]);
        if (dn != sn || (!sn && !(cap.sigma[k] > 0.0f))) st->mismatch++;
        st->valid_px += !dn;
        if (!sn && max_sigma > 0 && cap.sigma[k] > max_sigma + 1e-4f) st->mismatch++;
    }
    free(s);
    free(e);
    tu_capture_free(&cap);
    tu_ws_free(&ws);
}

/* Noise over the texture raises the error bar; both stay plausible for
 * what the depth error is. */
static void test_clean_below_noisy(void **state)
{
    float *clean = scene(0.5f, 11), *noisy = scene(12.0f, 11);
    run_stats a, b;
    (void)state;
    run(clean, -1.0f, &a);
    run(noisy, -1.0f, &b);
    print_message("clean: %d/%d tiles valid, median sigma %.3f mm, median error %.3f mm\n", a.valid_tiles, a.tiles,
                  a.med_sigma, a.med_err);
    print_message("noisy: %d/%d tiles valid, median sigma %.3f mm, median error %.3f mm\n", b.valid_tiles, b.tiles,
                  b.med_sigma, b.med_err);
    assert_int_equal(a.mismatch, 0);
    assert_int_equal(b.mismatch, 0);
    assert_true(a.valid_tiles >= a.tiles * 3 / 4);
    assert_true(b.valid_tiles >= 4);
    assert_true(a.med_sigma > 0.01 && a.med_sigma < 1.0);
    assert_true(b.med_sigma > 1.5 * a.med_sigma);
    /* the bar covers the clean tiles' typical error */
    assert_true(a.med_err <= 2.0 * a.med_sigma);
    free(clean);
    free(noisy);
}

/* max_sigma_mm is the validity threshold: at the median error bar of an
 * unlimited run about half the tiles stay (every σ shown within the limit),
 * a tiny one leaves nothing, the default no more than no limit. */
static void test_max_sigma_gates(void **state)
{
    float *img = scene(8.0f, 12);
    run_stats none, def, half, tiny;
    (void)state;
    run(img, -1.0f, &none);
    run(img, 0.0f, &def);
    run(img, (float)none.med_sigma, &half);
    run(img, 1e-3f, &tiny);
    print_message("valid tiles: no limit %d, default %d, %.3f mm (the median) %d, 0.001 mm %d of %d\n", none.valid_tiles,
                  def.valid_tiles, none.med_sigma, half.valid_tiles, tiny.valid_tiles, none.tiles);
    assert_int_equal(none.mismatch + def.mismatch + half.mismatch + tiny.mismatch, 0);
    assert_true(none.valid_tiles >= none.tiles * 3 / 4);
    assert_true(half.valid_tiles >= none.valid_tiles / 4 && half.valid_tiles <= none.valid_tiles * 3 / 4);
    assert_true(half.valid_px < none.valid_px && half.valid_px > 0);
    assert_int_equal(tiny.valid_px, 0);
    assert_int_equal(tiny.valid_tiles, 0);
    assert_true(def.valid_px <= none.valid_px);
    free(img);
}

/* ------------------------------------------------------- integer sink */

typedef struct {
    uint16_t *sigma;
    uint16_t *depth;
    dhpsf_tile_int *tiles;
    int rows, cols, sigma_rows, after_depth_errors, last_depth_y;
} int_cap;

static void on_depth(void *user, int y, const uint16_t *d, const uint16_t *c, int width)
{
    int_cap *k = (int_cap *)user;
    (void)c;
    memcpy(k->depth + (size_t)y * W, d, sizeof(uint16_t) * (size_t)width);
    k->last_depth_y = y;
}

static void on_sigma(void *user, int y, const uint16_t *s, int width)
{
    int_cap *k = (int_cap *)user;
    if (k->last_depth_y != y) k->after_depth_errors++;
    memcpy(k->sigma + (size_t)y * W, s, sizeof(uint16_t) * (size_t)width);
    k->sigma_rows++;
}

static void on_tiles(void *user, int r, const dhpsf_tile_int *t, int cols)
{
    int_cap *k = (int_cap *)user;
    memcpy(k->tiles + (size_t)r * k->cols, t, sizeof(dhpsf_tile_int) * (size_t)cols);
}

static uint16_t want_cmm(float s)
{
    double v;
    if (isnan(s)) return DHPSF_SIGMA_INVALID;
    v = floor((double)s * 100.0 + 0.5);
    if (v < 1) v = 1;
    if (v > 65535) v = 65535;
    return (uint16_t)v;
}

static void test_int_sink_rounds_float(void **state)
{
    float *img = scene(10.0f, 13);
    tu_calib c;
    dhpsf_config cfg = tu_config(W, TILE, 4);
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_grid g;
    tu_capture cap;
    dhpsf_sink sink;
    dhpsf_sink_int is;
    int_cap k;
    size_t i;
    int bad = 0, nval = 0;
    (void)state;
    tu_calib_default(&c);
    cfg.depth_only = 1;
    ctx = tu_ctx_new(&ws, &cfg, &c.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    tu_capture_init(&cap, W, H, 1, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    assert_int_equal(tu_process_float(ctx, img, W, H, (size_t)W, &sink), DHPSF_OK);
    memset(&k, 0, sizeof k);
    k.sigma = (uint16_t *)tu_xmalloc(sizeof(uint16_t) * W * H);
    k.depth = (uint16_t *)tu_xmalloc(sizeof(uint16_t) * W * H);
    k.tiles = (dhpsf_tile_int *)tu_xmalloc(sizeof(dhpsf_tile_int) * (size_t)g.cols * g.rows);
    k.cols = g.cols;
    k.last_depth_y = -1;
    memset(&is, 0, sizeof is);
    is.user = &k; is.depth = on_depth; is.sigma = on_sigma; is.tiles = on_tiles;
    /* tu_push_float: the fixed build takes the same frame as U16 */
    assert_int_equal(dhpsf_frame_begin_int(ctx, H, &is), DHPSF_OK);
    assert_int_equal(tu_push_float(ctx, img, W, H, (size_t)W), DHPSF_OK);
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_OK);
    assert_int_equal(k.sigma_rows, H);
    assert_int_equal(k.after_depth_errors, 0);
    for (i = 0; i < (size_t)W * H; i++) {
        if (k.sigma[i] != want_cmm(cap.sigma[i])) bad++;
        if ((k.sigma[i] == DHPSF_SIGMA_INVALID) != (k.depth[i] == DHPSF_DEPTH_INVALID)) bad++;
        nval += k.sigma[i] != 0;
    }
    for (i = 0; i < (size_t)g.cols * g.rows; i++) {
        const dhpsf_tile *t = &cap.tiles[i];
        const int32_t want = t->valid ? (int32_t)floor((double)t->sigma_mm * 65536.0 + 0.5) : -1;
        if (k.tiles[i].sigma_q16 != want) bad++;
    }
    print_message("int sink: %d valid sigma pixels, %d mismatches\n", nval, bad);
    assert_int_equal(bad, 0);
    assert_true(nval > 0);
    free(k.sigma); free(k.depth); free(k.tiles);
    tu_capture_free(&cap);
    tu_ws_free(&ws);
    free(img);
}

/* ---------------------------------------------------------------- config */

static void test_config_max_sigma(void **state)
{
    tu_calib c;
    dhpsf_config cfg = tu_config(W, TILE, 4), r;
    dhpsf_problem why;
    (void)state;
    tu_calib_default(&c);
    r = cfg;
    assert_int_equal(dhpsf_config_resolve(&r, &c.cal), DHPSF_OK);
    assert_true(r.max_sigma_mm == 12.0f);   /* the documented default (docs/accuracy.md) */
    r = cfg; r.max_sigma_mm = -3.0f;
    assert_int_equal(dhpsf_config_resolve(&r, &c.cal), DHPSF_OK);
    assert_true(r.max_sigma_mm == -1.0f);
    r = cfg; r.max_sigma_mm = 0.5f;
    assert_int_equal(dhpsf_config_resolve(&r, &c.cal), DHPSF_OK);
    assert_true(r.max_sigma_mm == 0.5f);
    r = cfg; r.max_sigma_mm = NAN;
    assert_int_equal(dhpsf_config_check(&r, &c.cal, &why), DHPSF_ERR_ARG);
    assert_string_equal(why.field, "max_sigma_mm");
    assert_int_equal(why.calib, 0);
    r = cfg; r.max_sigma_mm = 2e6f;
    assert_int_equal(dhpsf_config_check(&r, &c.cal, &why), DHPSF_ERR_ARG);
    assert_string_equal(why.field, "max_sigma_mm");
    r = cfg; r.max_sigma_mm = INFINITY;
    assert_int_equal(dhpsf_config_check(&r, &c.cal, &why), DHPSF_ERR_ARG);
    assert_string_equal(why.field, "max_sigma_mm");
    assert_int_equal(dhpsf_workspace_size(&r, &c.cal), 0);
}

/* The estimator alone has no depth, so no error bar either. */
static void test_estimate_tile_no_sigma(void **state)
{
    float *img = scene(0.5f, 14);
    tu_calib c;
    dhpsf_config cfg = tu_config(W, TILE, 4);
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_tile t;
    (void)state;
    tu_calib_default(&c);
    cfg.depth_only = 1;
    ctx = tu_ctx_new(&ws, &cfg, &c.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_estimate_tile(ctx, img + 64 * W + 64, (size_t)W, &t), DHPSF_OK);
    assert_true(t.theta_deg == t.theta_deg);
    assert_true(isnan(t.z_mm) && isnan(t.sigma_mm));
    tu_ws_free(&ws);
    free(img);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_clean_below_noisy),
        cmocka_unit_test(test_max_sigma_gates),
        cmocka_unit_test(test_int_sink_rounds_float),
        cmocka_unit_test(test_config_max_sigma),
        cmocka_unit_test(test_estimate_tile_no_sigma),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
