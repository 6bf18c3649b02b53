/* The per-tile estimator (docs/algorithm.md §2): random texture convolved with a
 * lobe pair of known θ, p (pixel-integrated Gaussian lobes, σ = 1.3 px, mild
 * noise) must come back as that θ, p; textureless and pure-noise tiles must
 * not produce a confident peak. */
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

static const double thetas[] = {0.3, 1.0, 15.0, 30.0, 45.0, 60.0, 89.5, 90.0, 90.5, 120.0, 135.0, 150.0, 179.0, 179.7};
static const double ps[] = {5.0, 6.0, 7.0, 8.0, 9.0};
#define NTH (sizeof thetas / sizeof thetas[0])
#define NP (sizeof ps / sizeof ps[0])

/* A calibration whose table spans p 5..9, so the default annulus covers
 * every case. */
static void calib_p5_9(tu_calib *c) { tu_calib_linear(c, 21, 950.0f, 1050.0f, 5.0f, 175.0f, 5.0f, 9.0f, 1.3f); }

typedef struct {
    double worst_th, worst_p, rms_th, rms_p, bias_p, min_conf;
    int invalid;
} acc_stats;

/* Renders every (θ, p) case on a fresh texture (leaves or white noise) and
 * estimates it with one context per peak method. */
static void run_cases(int tile, int texture, double noise_sd, acc_stats *fit, acc_stats *cog)
{
    const int S = tile + 64;
    tu_calib tc;
    dhpsf_config cfg;
    tu_ws ws_fit, ws_cog;
    dhpsf_ctx *cf, *cc;
    float *src = tu_image(S, S), *img = tu_image(S, S), *t = tu_image(tile, tile);
    acc_stats *st[2];
    dhpsf_ctx *ctx[2];
    size_t i, j;
    int k, n = 0, x, y;
    calib_p5_9(&tc);
    cfg = tu_config(tile, tile, 4);
    cfg.peak = DHPSF_PEAK_FIT;
    cf = tu_ctx_new(&ws_fit, &cfg, &tc.cal, NULL);
    cfg.peak = DHPSF_PEAK_COG;
    cc = tu_ctx_new(&ws_cog, &cfg, &tc.cal, NULL);
    assert_non_null(cf);
    assert_non_null(cc);
    ctx[0] = cf; ctx[1] = cc;
    st[0] = fit; st[1] = cog;
    memset(fit, 0, sizeof *fit);
    memset(cog, 0, sizeof *cog);
    fit->min_conf = cog->min_conf = 1e30;
    for (i = 0; i < NTH; i++)
        for (j = 0; j < NP; j++) {
            uint64_t seed = 1000u + 10u * i + j + 7919u * (unsigned)texture;
            if (texture) tu_texture_noise(src, S, S, 0.0f, 200.0f, seed);
            else tu_texture_leaves(src, S, S, 0.0f, 200.0f, seed);
            tu_render_pair(src, img, S, S, thetas[i], ps[j], 1.3);
            tu_add_noise(img, S, S, (float)noise_sd, seed);
            for (y = 0; y < tile; y++)
                for (x = 0; x < tile; x++) t[y * tile + x] = img[(y + 32) * S + x + 32];
            for (k = 0; k < 2; k++) {
                dhpsf_tile o;
                double dth, dp;
                assert_int_equal(dhpsf_estimate_tile(ctx[k], t, (size_t)tile, &o), DHPSF_OK);
                if (!o.valid) st[k]->invalid++;
                assert_true(o.theta_deg >= 0.0f && o.theta_deg < 180.0f);
                dth = tu_angle_diff(o.theta_deg, thetas[i]);
                dp = o.p_px - ps[j];
                if (!(dth <= st[k]->worst_th)) st[k]->worst_th = dth;
                if (!(fabs(dp) <= st[k]->worst_p)) st[k]->worst_p = fabs(dp);
                st[k]->rms_th += dth * dth;
                st[k]->rms_p += dp * dp;
                st[k]->bias_p += dp;
                if (o.conf < st[k]->min_conf) st[k]->min_conf = o.conf;
            }
            n++;
        }
    for (k = 0; k < 2; k++) {
        st[k]->rms_th = sqrt(st[k]->rms_th / n);
        st[k]->rms_p = sqrt(st[k]->rms_p / n);
        st[k]->bias_p /= n;
    }
    free(src);
    free(img);
    free(t);
    tu_ws_free(&ws_fit);
    tu_ws_free(&ws_cog);
}

static void report(const char *what, const acc_stats *s)
{
    print_message("%s: worst |dθ| %.3f° |dp| %.3f px, rms %.3f° %.3f px, bias p %+.4f, min conf %.1f, invalid %d/%d\n",
                  what, s->worst_th, s->worst_p, s->rms_th, s->rms_p, s->bias_p, s->min_conf, s->invalid,
                  (int)(NTH * NP));
}

/* The paper's tile (256): the default FIT peak within 0.5° and 0.1 px on
 * every case (measured worst 0.39°, 0.072 px); the paper's centre of gravity
 * looser (it is pulled towards the integer peak; measured worst 2.04°,
 * 0.245 px), and worse than FIT in the rms. */
static void test_accuracy_tile256(void **state)
{
    int texture;
    (void)state;
    for (texture = 0; texture < 2; texture++) {
        acc_stats fit, cog;
        run_cases(256, texture, 1.0, &fit, &cog);
        report(texture ? "tile 256 white noise, FIT" : "tile 256 dead leaves, FIT", &fit);
        report(texture ? "tile 256 white noise, COG" : "tile 256 dead leaves, COG", &cog);
        assert_int_equal(fit.invalid, 0);
        assert_int_equal(cog.invalid, 0);
        assert_true(fit.worst_th < 0.5);
        assert_true(fit.worst_p < 0.1);
        assert_true(fit.rms_th < 0.2);
        assert_true(fit.rms_p < 0.04);
        assert_true(fabs(fit.bias_p) < 0.02);
        assert_true(fit.min_conf > 15.0);
        assert_true(cog.worst_th < 2.5);
        assert_true(cog.worst_p < 0.3);
        assert_true(cog.rms_th < 0.6);
        assert_true(cog.rms_p < 0.1);
        assert_true(fit.rms_th < cog.rms_th);
        assert_true(fit.rms_p < cog.rms_p);
    }
}

/* The demo's tile (128): fewer samples, looser bounds (measured worst FIT
 * 0.97°, 0.110 px; COG 2.20°, 0.191 px). */
static void test_accuracy_tile128(void **state)
{
    acc_stats fit, cog;
    (void)state;
    run_cases(128, 0, 1.0, &fit, &cog);
    report("tile 128 dead leaves, FIT", &fit);
    report("tile 128 dead leaves, COG", &cog);
    assert_int_equal(fit.invalid, 0);
    assert_true(fit.worst_th < 1.2); /* measured 0.97 */
    assert_true(fit.worst_p < 0.15);
    assert_true(fit.rms_th < 0.35);
    assert_true(fit.rms_p < 0.06);
    assert_true(cog.worst_th < 3.0);
    assert_true(cog.worst_p < 0.35);
}

/* A constant tile has no texture: whatever the window's own spectrum leaves
 * in the cepstrum must not pass as a lobe pair. */
static void test_flat_tile_invalid(void **state)
{
    static const int tiles[] = {64, 128, 256};
    static const float values[] = {0.37f, 1.0f, 100.0f, 255.0f, 65535.0f};
    tu_calib tc;
    size_t i, j;
    int bad = 0;
    (void)state;
    tu_calib_default(&tc);
    for (i = 0; i < sizeof tiles / sizeof tiles[0]; i++) {
        const int T = tiles[i];
        dhpsf_config cfg = tu_config(T, T, 4);
        tu_ws ws;
        dhpsf_ctx *ctx = tu_ctx_new(&ws, &cfg, &tc.cal, NULL);
        float *t = tu_image(T, T);
        assert_non_null(ctx);
        for (j = 0; j < sizeof values / sizeof values[0]; j++) {
            dhpsf_tile o;
            tu_fill(t, T, T, values[j]);
            assert_int_equal(dhpsf_estimate_tile(ctx, t, (size_t)T, &o), DHPSF_OK);
            if (o.valid || o.conf >= 6.0f) {
                print_message("flat tile %d value %g: conf %.2f valid %d (theta %.2f p %.2f), expected invalid\n",
                              T, (double)values[j], (double)o.conf, o.valid, (double)o.theta_deg, (double)o.p_px);
                bad++;
            }
        }
        {
            dhpsf_tile o;
            memset(t, 0, sizeof(float) * (size_t)T * T); /* all zero: no energy at all */
            assert_int_equal(dhpsf_estimate_tile(ctx, t, (size_t)T, &o), DHPSF_OK);
            assert_int_equal(o.valid, 0);
            assert_true(o.conf >= 0.0f && o.conf < 6.0f);
        }
        free(t);
        tu_ws_free(&ws);
    }
    assert_int_equal(bad, 0);
}

/* Frames without texture (a smooth ramp, flat grey) must give no depth. */
static void test_textureless_frames_no_depth(void **state)
{
    static const int tiles[] = {64, 128};
    static const float flat[] = {0.0f, 100.0f, 4000.0f};
    const int w = 320, h = 256;
    tu_calib tc;
    size_t i, v;
    int bad = 0;
    (void)state;
    tu_calib_default(&tc);
    for (i = 0; i < sizeof tiles / sizeof tiles[0]; i++)
        for (v = 0; v <= sizeof flat / sizeof flat[0]; v++) {
            dhpsf_config cfg = tu_config(w, tiles[i], 4);
            tu_ws ws;
            dhpsf_ctx *ctx = tu_ctx_new(&ws, &cfg, &tc.cal, NULL);
            dhpsf_grid g;
            tu_capture cap;
            dhpsf_sink sink;
            float *f = tu_image(w, h);
            int x, y, valid = 0, k;
            assert_non_null(ctx);
            for (y = 0; y < h; y++)
                for (x = 0; x < w; x++)
                    f[y * w + x] = v == 0 ? 5000.0f + 30.0f * x + 20.0f * y : flat[v - 1];
            assert_int_equal(dhpsf_grid_for(ctx, h, &g), DHPSF_OK);
            tu_capture_init(&cap, w, h, 1, g.cols, g.rows);
            tu_capture_sink(&cap, &sink);
            assert_int_equal(tu_process_float(ctx, f, w, h, (size_t)w, &sink), DHPSF_OK);
            for (k = 0; k < g.cols * g.rows; k++) valid += cap.tiles[k].valid;
            for (k = 0; k < w * h; k++)
                if (cap.depth[k] == cap.depth[k]) { valid++; break; }
            if (valid) {
                print_message("%s frame, tile %d: %d of %d tiles valid (expected 0)\n", v == 0 ? "ramp" : "flat",
                              tiles[i], valid, g.cols * g.rows);
                bad += valid;
            }
            tu_capture_free(&cap);
            free(f);
            tu_ws_free(&ws);
        }
    assert_int_equal(bad, 0);
}

/* Pure white noise (no lobe pair) has no cepstral peak: low confidence. */
static void test_noise_tile_invalid(void **state)
{
    static const int tiles[] = {64, 128, 256};
    tu_calib tc;
    size_t i;
    double worst = 0.0;
    (void)state;
    tu_calib_default(&tc);
    for (i = 0; i < sizeof tiles / sizeof tiles[0]; i++) {
        const int T = tiles[i];
        dhpsf_config cfg = tu_config(T, T, 4);
        tu_ws ws;
        dhpsf_ctx *ctx = tu_ctx_new(&ws, &cfg, &tc.cal, NULL);
        float *t = tu_image(T, T);
        int s;
        assert_non_null(ctx);
        for (s = 0; s < 20; s++) {
            dhpsf_tile o;
            tu_texture_noise(t, T, T, 0.0f, 255.0f, 500u + (unsigned)s + 100u * (unsigned)i);
            if (s & 1) {
                tu_fill(t, T, T, 0.0f);
                tu_add_noise(t, T, T, 3.0f, 900u + (unsigned)s);
            }
            assert_int_equal(dhpsf_estimate_tile(ctx, t, (size_t)T, &o), DHPSF_OK);
            if (o.conf > worst) worst = o.conf;
            assert_int_equal(o.valid, 0);
        }
        free(t);
        tu_ws_free(&ws);
    }
    print_message("white noise tiles: highest confidence %.2f (conf_min 6)\n", worst);
    assert_true(worst < 6.0);
}

/* estimate_tile honours the row stride and rejects bad arguments. */
static void test_estimate_tile_args(void **state)
{
    const int T = 64, S = 100;
    tu_calib tc;
    dhpsf_config cfg = tu_config(T, T, 4);
    tu_ws ws;
    dhpsf_ctx *ctx;
    float *src = tu_image(S, S), *img = tu_image(S, S), *t = tu_image(T, T);
    dhpsf_tile a, b;
    int x, y;
    (void)state;
    tu_calib_default(&tc);
    ctx = tu_ctx_new(&ws, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    tu_texture_leaves(src, S, S, 0.0f, 200.0f, 42);
    tu_render_pair(src, img, S, S, 70.0, 7.0, 1.3);
    for (y = 0; y < T; y++)
        for (x = 0; x < T; x++) t[y * T + x] = img[(y + 10) * S + x + 10];
    assert_int_equal(dhpsf_estimate_tile(ctx, t, (size_t)T, &a), DHPSF_OK);
    assert_int_equal(dhpsf_estimate_tile(ctx, img + 10 * S + 10, (size_t)S, &b), DHPSF_OK);
    assert_memory_equal(&a, &b, sizeof a);
    assert_true(isnan(a.z_mm));
    assert_int_equal(dhpsf_estimate_tile(NULL, t, (size_t)T, &a), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_estimate_tile(ctx, NULL, (size_t)T, &a), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_estimate_tile(ctx, t, (size_t)T, NULL), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_estimate_tile(ctx, t, (size_t)T - 1, &a), DHPSF_ERR_ARG);
    free(src);
    free(img);
    free(t);
    tu_ws_free(&ws);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_accuracy_tile256),
        cmocka_unit_test(test_accuracy_tile128),
        cmocka_unit_test(test_flat_tile_invalid),
        cmocka_unit_test(test_textureless_frames_no_depth),
        cmocka_unit_test(test_noise_tile_invalid),
        cmocka_unit_test(test_estimate_tile_args),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
