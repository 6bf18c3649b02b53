/* Golden vectors (docs/golden.md): the library's outputs on the committed
 * inputs in tests/golden/NAME.bin must match the committed outputs.
 *  - float build: within bounds, as CMSIS-DSP does — θ, p, z, confidence
 *    per tile, valid flags identical, restored pixels with an SNR floor AND
 *    a maximum absolute error, the depth map with a maximum error and the
 *    same invalid pixels;
 *  - fixed build (dhpsf_arithmetic() == "fixed"): bit for bit against
 *    tests/golden/fixed/NAME.bin, which name the float vectors' input by digest.
 * A missing or unreadable vector is a failure, never a skip. Every output
 * buffer (and the workspace) sits between canaries that must survive, and a
 * frame pushed in bands must give the same bits as the whole frame.
 * DHPSF_GOLDEN_DIR overrides the vector directory (default tests/golden,
 * found from the working directory or from the executable's location). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "dhpsf/dhpsf.h"
#include "golden_fmt.h"

/* Float-build bounds. θ, p and z are the issue's; confidence is a ratio of
 * cepstral values, compared relatively. The restored-pixel bound is relative
 * to the input's full scale (255 for u8, 4095 for the 12-bit u16 vector). */
#define THETA_TOL_DEG 0.05
#define P_TOL_PX 0.01
#define Z_TOL_MM 0.05          /* 0.05° of θ is 0.03 mm with 170°/100 mm */
#define CONF_RTOL 1e-3
#define RESTORED_SNR_DB 60.0
#define RESTORED_MAX_REL 1e-3  /* of full scale */
#define BAND_ROWS 13           /* streaming run: bands of this many rows */

static const char *const vector_names[] = {"tile64", "tile128", "frame_grey", "frame_rgb"};

static char golden_dir[4096];
static int fixed_build;

/* ---------------------------------------------------------------- canaries */

#define GUARD 64
#define GUARD_BYTE 0xA5

typedef struct {
    unsigned char *raw, *pay;
    size_t bytes;
} guarded;

/* bytes of memory at a 16-byte aligned address (DHPSF_WORKSPACE_ALIGN)
 * between two GUARD-byte canaries; the payload is filled with 0xFF (a NaN
 * pattern) so unwritten outputs show. */
static void *g_alloc(guarded *g, size_t bytes)
{
    size_t total = bytes + 2 * GUARD + 16;
    uintptr_t a;
    g->bytes = bytes;
    g->raw = (unsigned char *)malloc(total);
    assert_non_null(g->raw);
    memset(g->raw, GUARD_BYTE, total);
    a = ((uintptr_t)(g->raw + GUARD) + 15u) & ~(uintptr_t)15u;
    g->pay = (unsigned char *)a;
    memset(g->pay, 0xFF, bytes);
    return g->pay;
}

static int g_intact(const guarded *g)
{
    size_t i;
    for (i = 1; i <= GUARD; i++)
        if (g->pay[-(ptrdiff_t)i] != GUARD_BYTE) return 0;
    for (i = 0; i < GUARD; i++)
        if (g->pay[g->bytes + i] != GUARD_BYTE) return 0;
    return 1;
}

static void g_free(guarded *g)
{
    free(g->raw);
    g->raw = NULL;
}

#define ASSERT_INTACT(g, what)                                                                       \
    do {                                                                                             \
        if (!g_intact(g)) fail_msg("%s: a byte next to the %s buffer was written", name, what);     \
    } while (0)

/* ----------------------------------------------------------------- vectors */

typedef struct {
    gf_file ref;               /* outputs to compare with (float or fixed vector) */
    gf_file in;                /* the float vector: input, config, calibration */
    dhpsf_calib_buf *cal;
    dhpsf_config cfg;
    int height, type, pixel_stride;
} vector;

static void load_vector(const char *name, vector *v)
{
    char path[4200], *text;
    int rc, line = 0;
    int32_t ci[11];
    float cf[6];
    snprintf(path, sizeof path, "%s/%s.bin", golden_dir, name);
    rc = gf_load(path, &v->in);
    if (rc != 0)
        fail_msg("%s: golden vector %s %s (regenerate with `make golden`)", name, path,
                 rc == -1 ? "missing" : "malformed");
    if (fixed_build) {
        const gf_section *s = NULL;
        char *digest, want[32];
        int i;
        snprintf(path, sizeof path, "%s/fixed/%s.bin", golden_dir, name);
        rc = gf_load(path, &v->ref);
        if (rc != 0)
            fail_msg("%s: fixed golden vector %s %s: the fixed build must match committed vectors "
                     "(make golden FIXED=1, then commit tests/golden/fixed)",
                     name, path, rc == -1 ? "missing" : "malformed");
        for (i = 0; i < v->in.n; i++)
            if (strcmp(v->in.sec[i].name, "input") == 0) s = &v->in.sec[i];
        assert_non_null(s);
        snprintf(want, sizeof want, "%016llx", (unsigned long long)gf_section_digest(s));
        digest = gf_text(&v->ref, "input_digest");
        if (!digest || strcmp(digest, want) != 0)
            fail_msg("%s: fixed vector is for input %s, the float vector's input is %s (regenerate both)", name,
                     digest ? digest : "(none)", want);
        free(digest);
    } else {
        assert_int_equal(gf_load(path, &v->ref), 0);
    }
    text = gf_text(&v->in, "calib");
    assert_non_null(text);
    v->cal = (dhpsf_calib_buf *)malloc(sizeof *v->cal);
    assert_non_null(v->cal);
    if (dhpsf_calib_parse(text, strlen(text), v->cal, &line) != DHPSF_OK)
        fail_msg("%s: calibration does not parse (line %d)", name, line);
    free(text);
    assert_int_equal(gf_get(&v->in, "config", GF_I32, ci, 11), 0);
    assert_int_equal(gf_get(&v->in, "config_f", GF_F32, cf, 6), 0);
    memset(&v->cfg, 0, sizeof v->cfg);
    v->cfg.width = ci[0]; v->height = ci[1]; v->cfg.planes = ci[2]; v->cfg.depth_only = ci[3];
    v->cfg.tile_w = ci[4]; v->cfg.tile_h = ci[5]; v->cfg.q = ci[6]; v->cfg.median = ci[7]; v->cfg.peak = ci[8];
    v->type = ci[9]; v->pixel_stride = ci[10];
    v->cfg.annulus_lo_px = cf[0]; v->cfg.annulus_hi_px = cf[1]; v->cfg.smooth_px = cf[2];
    v->cfg.wiener_sigma = cf[3]; v->cfg.wiener_snr = cf[4]; v->cfg.conf_min = cf[5];
}

static void free_vector(vector *v)
{
    gf_free(&v->ref);
    gf_free(&v->in);
    free(v->cal);
}

static float *sec_f32(const gf_file *g, const char *sec, size_t count)
{
    float *out = (float *)malloc(sizeof(float) * (count ? count : 1));
    assert_non_null(out);
    if (gf_get(g, sec, GF_F32, out, count) != 0) fail_msg("golden section %s missing or of wrong length", sec);
    return out;
}

static dhpsf_ctx *new_ctx(const char *name, const vector *v, guarded *ws)
{
    size_t need = dhpsf_workspace_size(&v->cfg, &v->cal->cal);
    dhpsf_ctx *ctx = NULL;
    void *mem;
    dhpsf_err e;
    if (need == 0) fail_msg("%s: configuration rejected", name);
    mem = g_alloc(ws, need);
    e = dhpsf_init(mem, need, &v->cfg, &v->cal->cal, &ctx);
    if (e != DHPSF_OK) fail_msg("%s: dhpsf_init: %s", name, dhpsf_strerror(e));
    return ctx;
}

/* -------------------------------------------------------------- comparing */

static uint32_t bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    return u;
}

static double angle_diff(double a, double b)
{
    double d = fmod(fabs(a - b), 180.0);
    return d > 90.0 ? 180.0 - d : d;
}

typedef struct {
    double th, p, z, conf;      /* worst errors over valid tiles */
    int valid_mismatch, bit_mismatch, n, nvalid, made_up_depth;
} tile_stats;

/* A failure, or in the informational fixed-vs-float comparison only a line. */
#define FAIL_UNLESS_INFO(...)                                                                        \
    do {                                                                                             \
        if (info) {                                                                                  \
            print_message("(fixed vs float vector, outside the float build's bound) ");              \
            print_message(__VA_ARGS__);                                                              \
            print_message("\n");                                                                     \
        } else {                                                                                     \
            print_message("(if the change of the outputs is intended: %s, and commit the vectors)\n", \
                          exact ? "make golden FIXED=1" : "make golden");                          \
            fail_msg(__VA_ARGS__);                                                                   \
        }                                                                                            \
    } while (0)

/* One tile against its golden values. */
static void compare_tile(tile_stats *st, const dhpsf_tile *t, float th, float p, float conf, float z, int32_t valid,
                         int exact)
{
    st->n++;
    if (exact) {
        if (bits(t->theta_deg) != bits(th) || bits(t->p_px) != bits(p) || bits(t->conf) != bits(conf) ||
            bits(t->z_mm) != bits(z) || t->valid != valid)
            st->bit_mismatch++;
        return;
    }
    if ((t->valid != 0) != (valid != 0)) { st->valid_mismatch++; return; }
    if (!t->valid) {
        if (t->z_mm == t->z_mm) st->made_up_depth++;
        return;
    }
    st->nvalid++;
    {
        double dth = angle_diff(t->theta_deg, th), dp = fabs(t->p_px - p);
        double dc = fabs(t->conf - conf) / (fabs(conf) > 1.0 ? fabs(conf) : 1.0);
        double dz = (z == z && t->z_mm == t->z_mm) ? fabs(t->z_mm - z) : ((z == z) == (t->z_mm == t->z_mm) ? 0.0 : INFINITY);
        if (!(dth <= st->th)) st->th = dth;
        if (!(dp <= st->p)) st->p = dp;
        if (!(dc <= st->conf)) st->conf = dc;
        if (!(dz <= st->z)) st->z = dz;
    }
}

static void check_tiles(const char *name, const tile_stats *st, int exact, int info)
{
    if (exact) {
        print_message("%s: %d tiles, %d not bit-identical\n", name, st->n, st->bit_mismatch);
        if (st->bit_mismatch) FAIL_UNLESS_INFO("%s: %d tile(s) differ from the fixed golden values", name, st->bit_mismatch);
        return;
    }
    print_message("%s%s: %d tiles (%d valid), valid flags %s; worst dθ %.2e°, dp %.2e px, dz %.2e mm, "
                  "conf rel %.2e\n",
                  info ? "(fixed vs float vector) " : "", name, st->n, st->nvalid,
                  st->valid_mismatch ? "DIFFER" : "identical", st->th, st->p, st->z,
                  st->conf);
    if (st->valid_mismatch) FAIL_UNLESS_INFO("%s: %d tile(s) changed their valid flag", name, st->valid_mismatch);
    if (st->made_up_depth) FAIL_UNLESS_INFO("%s: %d invalid tile(s) carry a depth", name, st->made_up_depth);
    if (!(st->th <= THETA_TOL_DEG)) FAIL_UNLESS_INFO("%s: θ off by %.4f° (bound %.2f°)", name, st->th, THETA_TOL_DEG);
    if (!(st->p <= P_TOL_PX)) FAIL_UNLESS_INFO("%s: p off by %.4f px (bound %.2f)", name, st->p, P_TOL_PX);
    if (!(st->z <= Z_TOL_MM)) FAIL_UNLESS_INFO("%s: z off by %.4f mm (bound %.2f)", name, st->z, Z_TOL_MM);
    if (!(st->conf <= CONF_RTOL)) FAIL_UNLESS_INFO("%s: confidence off by %.2e relative (bound %.0e)", name, st->conf, CONF_RTOL);
}

/* Restored pixels: SNR floor and maximum error (float), or bits (fixed). */
static void compare_image(const char *name, const char *what, const float *out, const float *ref, size_t n,
                          double full_scale, int nan_ok, int exact, int info)
{
    double sig = 0.0, err = 0.0, maxerr = 0.0, snr;
    size_t i, bad = 0, nan_diff = 0;
    for (i = 0; i < n; i++) {
        if (exact) {
            if (bits(out[i]) != bits(ref[i])) bad++;
            continue;
        }
        if (ref[i] != ref[i] || out[i] != out[i]) {
            if (!nan_ok || (ref[i] == ref[i]) != (out[i] == out[i])) nan_diff++;
            continue;
        }
        sig += (double)ref[i] * ref[i];
        err += ((double)out[i] - ref[i]) * ((double)out[i] - ref[i]);
        if (fabs((double)out[i] - ref[i]) > maxerr) maxerr = fabs((double)out[i] - ref[i]);
    }
    if (exact) {
        print_message("%s %s: %zu values, %zu not bit-identical\n", name, what, n, bad);
        if (bad) FAIL_UNLESS_INFO("%s %s: %zu value(s) differ from the fixed golden values", name, what, bad);
        return;
    }
    snr = err > 0.0 ? 10.0 * log10(sig / err) : INFINITY;
    print_message("%s%s %s: %zu values, SNR %.1f dB, max error %.3g (%.2e of full scale)%s\n",
                  info ? "(fixed vs float vector) " : "", name, what, n, snr,
                  maxerr, maxerr / full_scale, nan_diff ? ", NaN pattern DIFFERS" : "");
    if (nan_diff) FAIL_UNLESS_INFO("%s %s: %zu value(s) NaN in one and not the other", name, what, nan_diff);
    if (nan_ok) {
        /* depth: millimetres, compared like a tile's z */
        if (!(maxerr <= Z_TOL_MM)) FAIL_UNLESS_INFO("%s %s: max error %.4f mm (bound %.2f)", name, what, maxerr, Z_TOL_MM);
        return;
    }
    if (!(snr >= RESTORED_SNR_DB)) FAIL_UNLESS_INFO("%s %s: SNR %.1f dB (floor %.0f dB)", name, what, snr, RESTORED_SNR_DB);
    if (!(maxerr <= RESTORED_MAX_REL * full_scale))
        FAIL_UNLESS_INFO("%s %s: max error %.4g (bound %.4g)", name, what, maxerr, RESTORED_MAX_REL * full_scale);
}

/* The tiles (raw θ, p, conf; z; valid) against vector g: exactly (the fixed
 * vector), with bounds (the float vector), or for information only (the
 * fixed build's outputs against the float vector). */
static void compare_tiles_with(const char *name, const gf_file *g, const dhpsf_tile *t, int n, int exact, int info)
{
    float *th = sec_f32(g, "tile_theta", (size_t)n), *p = sec_f32(g, "tile_p", (size_t)n);
    float *conf = sec_f32(g, "tile_conf", (size_t)n), *z = sec_f32(g, "tile_z", (size_t)n);
    int32_t *valid = (int32_t *)malloc(sizeof(int32_t) * (size_t)n);
    tile_stats st;
    int i;
    memset(&st, 0, sizeof st);
    assert_non_null(valid);
    assert_int_equal(gf_get(g, "tile_valid", GF_I32, valid, (size_t)n), 0);
    for (i = 0; i < n; i++) compare_tile(&st, &t[i], th[i], p[i], conf[i], z[i], valid[i], exact);
    free(th); free(p); free(conf); free(z); free(valid);
    check_tiles(name, &st, exact, info);
}

/* Depth map and restored planes against vector g (modes as above). */
static void compare_frame_with(const char *name, const gf_file *g, const dhpsf_framebuf *fb, int planes,
                               double full_scale, int exact, int info)
{
    const size_t npx = (size_t)fb->width * fb->height;
    float *depth = sec_f32(g, "depth", npx), *restored = sec_f32(g, "restored", npx * planes);
    int c;
    compare_image(name, "depth map", fb->depth_mm, depth, npx, 1.0, 1, exact, info);
    /* the error bar map (issue 18): NaN exactly where the depth is, in mm like it */
    if (gf_count(g, "sigma", GF_F32) == (long)npx) {
        float *sigma = sec_f32(g, "sigma", npx);
        compare_image(name, "sigma map", fb->sigma_mm, sigma, npx, 1.0, 1, exact, info);
        free(sigma);
    } else if (!info) {
        fail_msg("%s: no sigma section (regenerate: make golden, docs/golden.md)", name);
    }
    for (c = 0; c < planes; c++) {
        char what[32];
        snprintf(what, sizeof what, "restored plane %d", c);
        compare_image(name, what, fb->restored[c], restored + (size_t)c * npx, npx, full_scale, 0, exact, info);
    }
    free(depth);
    free(restored);
}

/* ----------------------------------------------------------------- tiles */

static void run_tiles(const char *name)
{
    vector v;
    guarded ws, gt, go;
    dhpsf_ctx *ctx;
    long ntiles;
    int i, m, n, x, y;
    unsigned char *input;
    float *tile;
    dhpsf_tile *out, *all;
    load_vector(name, &v);
    m = v.cfg.tile_h; n = v.cfg.tile_w;
    ntiles = gf_count(&v.ref, "tile_theta", GF_F32);
    assert_true(ntiles > 0);
    assert_int_equal(gf_count(&v.in, "input", GF_U8), ntiles * m * n);
    input = (unsigned char *)malloc((size_t)ntiles * m * n);
    all = (dhpsf_tile *)malloc(sizeof(dhpsf_tile) * (size_t)ntiles);
    assert_non_null(input);
    assert_non_null(all);
    assert_int_equal(gf_get(&v.in, "input", GF_U8, input, (size_t)ntiles * m * n), 0);

    ctx = new_ctx(name, &v, &ws);
    tile = (float *)g_alloc(&gt, sizeof(float) * (size_t)m * n);
    out = (dhpsf_tile *)g_alloc(&go, sizeof(dhpsf_tile));
    for (i = 0; i < ntiles; i++) {
        for (y = 0; y < m; y++)
            for (x = 0; x < n; x++) tile[y * n + x] = (float)input[((size_t)i * m + y) * n + x];
        assert_int_equal(dhpsf_estimate_tile(ctx, tile, (size_t)n, out), DHPSF_OK);
        ASSERT_INTACT(&go, "tile result");
        /* z per tile as the generator computes it: the table's z(θ) of a valid tile */
        out->z_mm = out->valid ? dhpsf_calib_z(&v.cal->cal, out->theta_deg, NULL) : NAN;
        all[i] = *out;
    }
    ASSERT_INTACT(&ws, "workspace");
    ASSERT_INTACT(&gt, "tile input");
    if (fixed_build) compare_tiles_with(name, &v.in, all, (int)ntiles, 0, 1);
    compare_tiles_with(name, &v.ref, all, (int)ntiles, fixed_build, 0);
    g_free(&ws); g_free(&gt); g_free(&go);
    free(input); free(all);
    free_vector(&v);
}

/* ---------------------------------------------------------------- frames */

typedef struct {
    guarded gd, gc, gs, gr[3], gtiles;
    dhpsf_framebuf fb;
} frame_out;

static void frame_out_init(frame_out *o, int w, int h, int planes, int cols, int rows)
{
    int c;
    memset(o, 0, sizeof *o);
    o->fb.width = w; o->fb.height = h;
    o->fb.depth_mm = (float *)g_alloc(&o->gd, sizeof(float) * (size_t)w * h);
    o->fb.depth_stride = (size_t)w;
    o->fb.conf = (float *)g_alloc(&o->gc, sizeof(float) * (size_t)w * h);
    o->fb.conf_stride = (size_t)w;
    o->fb.sigma_mm = (float *)g_alloc(&o->gs, sizeof(float) * (size_t)w * h);
    o->fb.sigma_stride = (size_t)w;
    for (c = 0; c < planes; c++) o->fb.restored[c] = (float *)g_alloc(&o->gr[c], sizeof(float) * (size_t)w * h);
    o->fb.restored_stride = (size_t)w;
    o->fb.tiles = (dhpsf_tile *)g_alloc(&o->gtiles, sizeof(dhpsf_tile) * (size_t)cols * rows);
    o->fb.tiles_cols = cols; o->fb.tiles_rows = rows;
}

static void frame_out_check(const char *name, const frame_out *o, int planes)
{
    int c;
    if (o->fb.overflow) fail_msg("%s: the frame buffer sink overflowed", name);
    ASSERT_INTACT(&o->gd, "depth");
    ASSERT_INTACT(&o->gc, "confidence");
    ASSERT_INTACT(&o->gs, "sigma");
    for (c = 0; c < planes; c++) ASSERT_INTACT(&o->gr[c], "restored");
    ASSERT_INTACT(&o->gtiles, "tile grid");
}

static void frame_out_free(frame_out *o)
{
    int c;
    g_free(&o->gd); g_free(&o->gc); g_free(&o->gs); g_free(&o->gtiles);
    for (c = 0; c < 3; c++)
        if (o->gr[c].raw) g_free(&o->gr[c]);
}

static void run_frame(const char *name)
{
    vector v;
    guarded ws, gin;
    dhpsf_ctx *ctx;
    dhpsf_grid grid;
    dhpsf_sink sink;
    dhpsf_band band;
    frame_out whole, banded;
    int32_t gridv[2] = {0, 0};
    int w, h, planes, c, y, ntiles, i;
    size_t npx, bps, nsamples;
    void *input;
    double full_scale;
    load_vector(name, &v);
    w = v.cfg.width; h = v.height; planes = v.cfg.planes;
    npx = (size_t)w * h;
    nsamples = npx * planes;
    bps = v.type == DHPSF_SAMPLE_U16 ? 2 : 1;
    full_scale = v.type == DHPSF_SAMPLE_U16 ? 4095.0 : 255.0;
    assert_int_equal(v.pixel_stride, planes);
    input = g_alloc(&gin, nsamples * bps);
    assert_int_equal(gf_get(&v.in, "input", v.type == DHPSF_SAMPLE_U16 ? GF_U16 : GF_U8, input, nsamples), 0);

    ctx = new_ctx(name, &v, &ws);
    assert_int_equal(dhpsf_grid_for(ctx, h, &grid), DHPSF_OK);
    assert_int_equal(gf_get(&v.ref, "grid", GF_I32, gridv, 2), 0);
    assert_int_equal(grid.cols, gridv[0]);
    assert_int_equal(grid.rows, gridv[1]);
    ntiles = grid.cols * grid.rows;

    memset(&band, 0, sizeof band);
    band.width = w; band.planes = planes; band.type = (dhpsf_sample)v.type;
    band.pixel_stride = (size_t)planes;
    band.row_stride = (size_t)w * planes * bps;

    /* the whole frame in one call */
    frame_out_init(&whole, w, h, planes, grid.cols, grid.rows);
    dhpsf_framebuf_sink(&whole.fb, &sink);
    band.rows = h;
    for (c = 0; c < planes; c++) band.plane[c] = (const char *)input + (size_t)c * bps;
    assert_int_equal(dhpsf_process_frame(ctx, &band, &sink), DHPSF_OK);
    frame_out_check(name, &whole, planes);

    /* the same frame streamed in bands: the same bits */
    frame_out_init(&banded, w, h, planes, grid.cols, grid.rows);
    dhpsf_framebuf_sink(&banded.fb, &sink);
    assert_int_equal(dhpsf_frame_begin(ctx, h, &sink), DHPSF_OK);
    for (y = 0; y < h; y += BAND_ROWS) {
        band.rows = h - y < BAND_ROWS ? h - y : BAND_ROWS;
        for (c = 0; c < planes; c++)
            band.plane[c] = (const char *)input + (size_t)y * band.row_stride + (size_t)c * bps;
        assert_int_equal(dhpsf_push_rows(ctx, &band), DHPSF_OK);
    }
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_OK);
    frame_out_check(name, &banded, planes);
    ASSERT_INTACT(&ws, "workspace");
    ASSERT_INTACT(&gin, "input");
    if (memcmp(whole.fb.depth_mm, banded.fb.depth_mm, sizeof(float) * npx) != 0 ||
        memcmp(whole.fb.tiles, banded.fb.tiles, sizeof(dhpsf_tile) * (size_t)ntiles) != 0)
        fail_msg("%s: streaming in bands of %d rows changed the depth outputs", name, BAND_ROWS);
    for (c = 0; c < planes; c++)
        if (memcmp(whole.fb.restored[c], banded.fb.restored[c], sizeof(float) * npx) != 0)
            fail_msg("%s: streaming in bands of %d rows changed restored plane %d", name, BAND_ROWS, c);
    for (c = 0; c < planes; c++)
        for (i = 0; i < (int)npx; i++)
            if (!(whole.fb.restored[c][i] == whole.fb.restored[c][i]) || isinf(whole.fb.restored[c][i]))
                fail_msg("%s: restored plane %d pixel %d not written or not finite", name, c, i);

    if (fixed_build) {
        compare_tiles_with(name, &v.in, whole.fb.tiles, ntiles, 0, 1);
        compare_frame_with(name, &v.in, &whole.fb, planes, full_scale, 0, 1);
    }
    compare_tiles_with(name, &v.ref, whole.fb.tiles, ntiles, fixed_build, 0);
    compare_frame_with(name, &v.ref, &whole.fb, planes, full_scale, fixed_build, 0);
    frame_out_free(&whole);
    frame_out_free(&banded);
    g_free(&ws); g_free(&gin);
    free_vector(&v);
}

/* ------------------------------------------------------------------ tests */

static void test_tile64(void **state) { (void)state; run_tiles("tile64"); }
static void test_tile128(void **state) { (void)state; run_tiles("tile128"); }
static void test_frame_grey(void **state) { (void)state; run_frame("frame_grey"); }
static void test_frame_rgb(void **state) { (void)state; run_frame("frame_rgb"); }

/* Every vector the float build needs is there and readable; in a fixed build
 * its fixed counterpart too (the per-vector tests say which is missing). */
static void test_vectors_present(void **state)
{
    size_t i;
    int missing = 0;
    (void)state;
    for (i = 0; i < sizeof vector_names / sizeof vector_names[0]; i++) {
        char path[4200];
        gf_file g;
        int k;
        for (k = 0; k < 1 + fixed_build; k++) {
            snprintf(path, sizeof path, "%s/%s%s.bin", golden_dir, k ? "fixed/" : "", vector_names[i]);
            if (gf_load(path, &g) != 0) {
                print_message("missing or malformed golden vector: %s\n", path);
                missing++;
            }
            gf_free(&g);
        }
    }
    if (missing) fail_msg("%d golden vector(s) missing", missing);
}

static int file_exists(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f) fclose(f);
    return f != NULL;
}

static void find_golden_dir(const char *argv0)
{
    const char *env = getenv("DHPSF_GOLDEN_DIR");
    char probe[4300];
    const char *slash;
    if (env && *env) {
        snprintf(golden_dir, sizeof golden_dir, "%s", env);
        return;
    }
    snprintf(golden_dir, sizeof golden_dir, "tests/golden");
    snprintf(probe, sizeof probe, "%s/tile64.bin", golden_dir);
    if (file_exists(probe)) return;
    /* build/tests/test_golden -> ../../tests/golden; one level deeper for the cross builds */
    slash = argv0 ? strrchr(argv0, '/') : NULL;
    if (slash) {
        const char *ups[] = {"/../../tests/golden", "/../../../tests/golden"};
        size_t k;
        for (k = 0; k < 2; k++) {
            snprintf(golden_dir, sizeof golden_dir, "%.*s%s", (int)(slash - argv0), argv0, ups[k]);
            snprintf(probe, sizeof probe, "%s/tile64.bin", golden_dir);
            if (file_exists(probe)) return;
        }
    }
    snprintf(golden_dir, sizeof golden_dir, "tests/golden");
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vectors_present), cmocka_unit_test(test_tile64),
        cmocka_unit_test(test_tile128),         cmocka_unit_test(test_frame_grey),
        cmocka_unit_test(test_frame_rgb),
    };
    (void)argc;
    find_golden_dir(argv[0]);
    fixed_build = dhpsf_arith() == DHPSF_ARITH_FIXED;
    print_message("golden vectors: %s; arithmetic %s: %s\n", golden_dir, dhpsf_arithmetic(),
                  fixed_build ? "bit-exact against fixed/*.bin" : "bounded comparison");
    return cmocka_run_group_tests(tests, NULL, NULL);
}
