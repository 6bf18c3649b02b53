/* End to end, like `make demo`: a calibration measured from simulated
 * point-source images with dhpsf_estimate_tile (as a calibration tool does),
 * then a textured scene of depth steps rendered with the layered two-lobe
 * model (θ(z) linear over the calibrated range), processed to a depth map.
 * Bounds sit a little below the measured figures (stated at each test). */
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

#define SIGMA 1.3

/* Measures θ, p of a point source at each z (21 samples, 950..1050 mm) on a
 * tile-sized image with background and noise, unwraps θ and fills *out. */
static void measure_calibration(int tile, tu_calib *out, double *worst_th, double *worst_p)
{
    tu_calib seed_cal;
    dhpsf_config cfg = tu_config(tile, tile, 4);
    tu_ws ws;
    dhpsf_ctx *ctx;
    float *img = tu_image(tile, tile);
    const int n = 21;
    int i;
    float pmin = 1e30f, pmax = 0.0f, prev = 0.0f;
    /* the estimator needs an annulus: take it from the design values */
    tu_calib_default(&seed_cal);
    ctx = tu_ctx_new(&ws, &cfg, &seed_cal.cal, NULL);
    assert_non_null(ctx);
    memset(out, 0, sizeof *out);
    *worst_th = *worst_p = 0.0;
    for (i = 0; i < n; i++) {
        double z = 950.0 + 5.0 * i, th = tu_model_theta(z), p = tu_model_p(z);
        dhpsf_tile t;
        float u;
        tu_fill(img, tile, tile, 10.0f);
        tu_render_point_pair(img, tile, tile, tile / 2 + 0.3, tile / 2 - 0.2, th, p, SIGMA, 5000.0);
        tu_add_noise(img, tile, tile, 0.5f, 300u + (unsigned)i);
        assert_int_equal(dhpsf_estimate_tile(ctx, img, (size_t)tile, &t), DHPSF_OK);
        assert_int_equal(t.valid, 1);
        /* unwrap: the raw orientation lives in [0, 180) */
        u = t.theta_deg;
        if (i > 0)
            while (u - prev > 90.0f) u -= 180.0f;
        if (i > 0)
            while (prev - u > 90.0f) u += 180.0f;
        prev = u;
        out->z[i] = (float)z;
        out->theta[i] = u;
        out->p[i] = t.p_px;
        if (t.p_px < pmin) pmin = t.p_px;
        if (t.p_px > pmax) pmax = t.p_px;
        if (fabs(u - th) > *worst_th) *worst_th = fabs(u - th);
        if (fabs(t.p_px - p) > *worst_p) *worst_p = fabs(t.p_px - p);
    }
    out->cal.n = n;
    out->cal.z_mm = out->z;
    out->cal.theta_deg = out->theta;
    out->cal.p_px = out->p;
    out->cal.sigma_px = (float)SIGMA;
    out->cal.theta_min_deg = out->theta[0] < out->theta[n - 1] ? out->theta[0] : out->theta[n - 1];
    out->cal.theta_max_deg = out->theta[0] < out->theta[n - 1] ? out->theta[n - 1] : out->theta[0];
    out->cal.p_min_px = pmin;
    out->cal.p_max_px = pmax;
    out->cal.tile = tile;
    out->cal.q = 4;
    assert_int_equal(dhpsf_calib_validate(&out->cal), DHPSF_OK);
    free(img);
    tu_ws_free(&ws);
}

static void test_calibration_from_points(void **state)
{
    tu_calib c;
    double wt, wp;
    (void)state;
    measure_calibration(128, &c, &wt, &wp);
    print_message("calibration from 21 point sources: worst |θ − model| %.3f° (bound 0.3), |p − model| %.3f px "
                  "(bound 0.08)\n",
                  wt, wp);
    assert_true(wt < 0.3);
    assert_true(wp < 0.08);
    /* written and read back, it is the same table */
    {
        char text[8192];
        dhpsf_calib_buf *b = (dhpsf_calib_buf *)tu_xmalloc(sizeof *b);
        int len = dhpsf_calib_format(&c.cal, text, sizeof text);
        assert_true(len > 0);
        assert_int_equal(dhpsf_calib_parse(text, (size_t)len, b, NULL), DHPSF_OK);
        assert_memory_equal(b->theta_deg, c.theta, sizeof(float) * 21);
        free(b);
    }
}

typedef struct {
    int valid_tiles, valid_explained; /* every valid tile; those within 2 mm of a depth in their window */
    int pure_tiles, pure_valid, pure_within2, pixels, pixels_valid, pixels_within2;
    double pure_median_err, pixel_median_err, worst_pure;
} e2e_stats;

/* A W×H scene of rectangular depth regions; label[y][x] = region. */
static void run_scene(int W, int H, int tile, const unsigned char *label, int nlab, const double *z,
                      uint64_t seed, e2e_stats *st)
{
    tu_calib c;
    double wt, wp, *th = (double *)tu_xmalloc(sizeof(double) * nlab), *pp = (double *)tu_xmalloc(sizeof(double) * nlab);
    double *errs = (double *)tu_xmalloc(sizeof(double) * (size_t)W * H);
    float *src = tu_image(W, H), *img = tu_image(W, H);
    dhpsf_config cfg = tu_config(W, tile, 4);
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_grid g;
    tu_capture cap;
    dhpsf_sink sink;
    int l, k, j, x, y, ne = 0;
    measure_calibration(tile, &c, &wt, &wp);
    for (l = 0; l < nlab; l++) {
        th[l] = tu_model_theta(z[l]);
        pp[l] = tu_model_p(z[l]);
    }
    tu_texture_leaves(src, W, H, 20.0f, 235.0f, seed);
    tu_render_layers(src, label, nlab, th, pp, SIGMA, img, W, H);
    tu_add_noise(img, W, H, 1.0f, seed + 1);
    ctx = tu_ctx_new(&ws, &cfg, &c.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    tu_capture_init(&cap, W, H, 1, g.cols, g.rows);
    tu_capture_sink(&cap, &sink);
    assert_int_equal(tu_process_float(ctx, img, W, H, (size_t)W, &sink), DHPSF_OK);
    assert_true(tu_capture_complete(&cap, 0));
    memset(st, 0, sizeof *st);
    /* every valid tile, and those whose whole window lies in one region. Tile
     * (k, j)'s window is tile×tile centred on (g.x0 + j·step_x, g.y0 + k·step_y)
     * (dhpsf_grid): the border tiles' windows reach past the frame, where the
     * library mirrors the frame's own pixels, so the part inside the frame,
     * [x0, x1) × [y0, y1), is what the tile sees. */
    for (k = 0; k < g.rows; k++)
        for (j = 0; j < g.cols; j++) {
            const dhpsf_tile *t = &cap.tiles[k * g.cols + j];
            const int cx = g.x0 + j * g.step_x, cy = g.y0 + k * g.step_y;
            const int x0 = cx - tile / 2 < 0 ? 0 : cx - tile / 2, x1 = cx + tile / 2 > W ? W : cx + tile / 2;
            const int y0 = cy - tile / 2 < 0 ? 0 : cy - tile / 2, y1 = cy + tile / 2 > H ? H : cy + tile / 2;
            int lab, pure = 1;
            assert_true(x0 < x1 && y0 < y1);
            lab = label[y0 * W + x0];
            for (y = y0; y < y1 && pure; y += 4)
                for (x = x0; x < x1; x += 4)
                    if (label[y * W + x] != lab) { pure = 0; break; }
            if (t->valid) {
                int seen[256] = {0}, ok = 0;
                for (y = y0; y < y1; y += 4)
                    for (x = x0; x < x1; x += 4) seen[label[y * W + x]] = 1;
                for (l = 0; l < nlab; l++)
                    if (seen[l] && fabs(t->z_mm - z[l]) <= 2.0) ok = 1;
                st->valid_tiles++;
                st->valid_explained += ok;
                if (!ok)
                    print_message("tile (%d,%d) z %.2f raw theta %.2f conf %.1f: no depth of its window within 2 mm\n", k, j,
                                  (double)t->z_mm, (double)t->theta_deg, (double)t->conf);
                assert_true(t->z_mm == t->z_mm);
                assert_true(t->z_mm >= 950.0f && t->z_mm <= 1050.0f);
                assert_true(t->conf >= dhpsf_get_config(ctx)->conf_min);
            } else {
                assert_true(isnan(t->z_mm));
            }
            if (!pure) continue;
            st->pure_tiles++;
            if (!t->valid) continue;
            st->pure_valid++;
            errs[ne] = fabs(t->z_mm - z[lab]);
            if (errs[ne] <= 2.0) st->pure_within2++;
            if (errs[ne] > st->worst_pure) st->worst_pure = errs[ne];
            ne++;
        }
    st->pure_median_err = tu_median(errs, ne);
    /* pixels at least half a tile from any depth edge and from the border */
    ne = 0;
    for (y = tile / 2; y < H - tile / 2; y++)
        for (x = tile / 2; x < W - tile / 2; x++) {
            int lab = label[y * W + x], pure = 1, d;
            float v = cap.depth[y * W + x];
            for (d = -tile / 2; d <= tile / 2 && pure; d += 8)
                if (label[(y + d) * W + x] != lab || label[y * W + x + d] != lab) pure = 0;
            if (!pure) continue;
            st->pixels++;
            if (v != v) continue;
            st->pixels_valid++;
            errs[ne] = fabs(v - z[lab]);
            if (errs[ne] <= 2.0) st->pixels_within2++;
            ne++;
        }
    st->pixel_median_err = tu_median(errs, ne);
    tu_capture_free(&cap);
    free(th);
    free(pp);
    free(errs);
    free(src);
    free(img);
    tu_ws_free(&ws);
}

static void report(const char *what, const e2e_stats *s)
{
    print_message("%s: valid tiles within ±2 mm of a depth in their window %.1f%% of %d; pure tiles %d, valid %.1f%%, within ±2 mm %.1f%% of valid, median |err| %.3f mm, worst %.2f mm; "
                  "pixels away from edges %d, valid %.1f%%, within ±2 mm %.1f%%, median |err| %.3f mm\n",
                  what, 100.0 * s->valid_explained / (s->valid_tiles ? s->valid_tiles : 1), s->valid_tiles,
                  s->pure_tiles, 100.0 * s->pure_valid / s->pure_tiles,
                  100.0 * s->pure_within2 / (s->pure_valid ? s->pure_valid : 1), s->pure_median_err, s->worst_pure,
                  s->pixels, 100.0 * s->pixels_valid / s->pixels,
                  100.0 * s->pixels_within2 / (s->pixels_valid ? s->pixels_valid : 1), s->pixel_median_err);
}

/* Four depth quadrants on dead leaves, tile 128, q 4 (the demo's setup).
 * Measured (float build, windows where dhpsf_grid puts them): 100% of the
 * 96 pure tiles valid, all within ±2 mm, median error 0.13 mm, worst
 * 0.43 mm; pixels median 0.11 mm; 100% of the 141 valid tiles within 2 mm
 * of a depth present in their window. */
static void test_quadrants_tile128(void **state)
{
    enum { W = 512, H = 384 };
    static const double z[4] = {960.0, 1040.0, 985.0, 1015.0};
    unsigned char *label = (unsigned char *)tu_xmalloc(W * H);
    e2e_stats s;
    int x, y;
    (void)state;
    for (y = 0; y < H; y++)
        for (x = 0; x < W; x++) label[y * W + x] = (unsigned char)((y >= H / 2) * 2 + (x >= W / 2));
    run_scene(W, H, 128, label, 4, z, 5150, &s);
    report("quadrants, tile 128", &s);
    assert_true(s.pure_tiles >= 40);
    assert_true(s.pure_valid >= 0.95 * s.pure_tiles);
    assert_true(s.pure_within2 >= 0.98 * s.pure_valid);
    assert_true(s.pure_median_err < 0.25);
    assert_true(s.worst_pure < 1.0);
    assert_true(s.pixels_valid >= 0.95 * s.pixels);
    assert_true(s.pixels_within2 >= 0.98 * s.pixels_valid);
    assert_true(s.pixel_median_err < 0.25);
    assert_true(s.valid_explained >= 0.95 * s.valid_tiles);
    free(label);
}

/* Eight horizontal depth stripes across the whole range, tile 64: more
 * depths, smaller tiles (flat leaves give fewer valid tiles), looser bounds.
 * Measured (float build): 73% of 598 pure tiles valid, all of them within
 * ±2 mm, median error 0.18 mm, worst 1.13 mm; pixels 81.8% valid. */
static void test_stripes_tile64(void **state)
{
    enum { W = 384, H = 768 };
    double z[8];
    unsigned char *label = (unsigned char *)tu_xmalloc(W * H);
    e2e_stats s;
    int x, y, l;
    (void)state;
    for (l = 0; l < 8; l++) z[l] = 955.0 + 90.0 * l / 7.0;
    for (y = 0; y < H; y++)
        for (x = 0; x < W; x++) label[y * W + x] = (unsigned char)(y / (H / 8));
    run_scene(W, H, 64, label, 8, z, 77, &s);
    report("stripes, tile 64", &s);
    assert_true(s.pure_tiles >= 100);
    assert_true(s.pure_valid >= 0.65 * s.pure_tiles);
    assert_true(s.pure_within2 >= 0.97 * s.pure_valid);
    /* the default map has no 3x3 median since issue 18 (docs/accuracy.md, the σ model): an
     * isolated tile keeps its own error (bounds 0.3 / 2.5 mm before). Measured: median
     * 0.295 mm, worst 2.31 mm (float), 0.311 / 2.68 mm (fixed) */
    assert_true(s.pure_median_err < 0.35);
    assert_true(s.worst_pure < 3.0);
    assert_true(s.pixels_valid >= 0.65 * s.pixels);
    assert_true(s.pixels_within2 >= 0.97 * s.pixels_valid);
    assert_true(s.pixel_median_err < 0.3);
    assert_true(s.valid_explained >= 0.9 * s.valid_tiles);
    free(label);
}

/* Depth edges (the quadrant scene again): a tile straddling an edge may
 * take any depth present in its window, never one in between that no
 * surface has. Fails while the 3x3 median averages the middle two of an
 * even number of valid neighbours (two surfaces -> their mean). */
static void test_edges_no_intermediate_depth(void **state)
{
    enum { W = 512, H = 384 };
    static const double z[4] = {960.0, 1040.0, 985.0, 1015.0};
    unsigned char *label = (unsigned char *)tu_xmalloc(W * H);
    e2e_stats s;
    int x, y;
    (void)state;
    for (y = 0; y < H; y++)
        for (x = 0; x < W; x++) label[y * W + x] = (unsigned char)((y >= H / 2) * 2 + (x >= W / 2));
    run_scene(W, H, 128, label, 4, z, 5150, &s);
    free(label);
    if (s.valid_explained != s.valid_tiles)
        fail_msg("%d of %d valid tiles carry a depth no surface in their window has (listed above)",
                 s.valid_tiles - s.valid_explained, s.valid_tiles);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_calibration_from_points),
        cmocka_unit_test(test_quadrants_tile128),
        cmocka_unit_test(test_stripes_tile64),
        cmocka_unit_test(test_edges_no_intermediate_depth),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
