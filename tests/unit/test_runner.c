/* The caller-owned runner (dhpsf.h "parallelism", dhpsf/threads.h):
 * outputs are bit-identical for every worker count and job order, with the
 * pthread runner, a hostile serial runner (reverse order, rotating worker
 * ids) and no runner; band-by-band streaming agrees too; a runner that wants
 * more workers than the workspace holds, or fails, is an error, not a crash.
 * The allocation and thread checks of the core are in test_noalloc. */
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

/* small enough for qemu-user (make check-cross), several tiles each way */
#define W 160
#define H 128
#define TILE 64

typedef struct {
    float *depth, *conf, *restored[3];
    dhpsf_tile *tiles;
    int cols, rows;
} outputs;

/* A serial runner that runs the range backwards on `workers` ids in turn:
 * any dependence on order or worker identity changes the result. */
typedef struct { int workers, fail, batches; } hostile;

static int hostile_run(void *opaque, void *jobs, dhpsf_job_init_fn init, dhpsf_job_fn run, int begin, int end)
{
    hostile *h = (hostile *)opaque;
    int i, rc;
    h->batches++;
    if (h->fail) return 1;
    rc = init(jobs, h->workers);
    if (rc) return rc;
    for (i = end - 1; i >= begin; i--) run(jobs, i, (end - 1 - i) % h->workers);
    return 0;
}

static float *scene(int planes)
{
    float *src = tu_image(W, H), *img = tu_image(W * planes, H), *one = tu_image(W, H);
    int pl, i;
    for (pl = 0; pl < planes; pl++) {
        tu_texture_leaves(src, W, H, 20.0f, 220.0f, 77u + (unsigned)pl);
        tu_render_pair(src, one, W, H, tu_model_theta(980.0 + 20.0 * pl), tu_model_p(980.0 + 20.0 * pl), 1.3);
        tu_add_noise(one, W, H, 0.5f, 9u + (unsigned)pl);
        for (i = 0; i < W * H; i++) {
            float v = floorf(one[i] + 0.5f);
            img[(size_t)i * planes + pl] = v < 0 ? 0 : (v > 255 ? 255 : v);
        }
    }
    free(src);
    free(one);
    return img;
}

/* Processes img (interleaved when planes = 3) as u8 in bands of `band` rows. */
static dhpsf_err process(int planes, int workers, dhpsf_runner_fn runner, void *opaque, int band,
                         const float *img, outputs *o)
{
    tu_calib cal;
    dhpsf_config cfg = tu_config(W, TILE, 4);
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_framebuf fb;
    dhpsf_sink sink;
    dhpsf_grid g;
    dhpsf_err e;
    uint8_t *u8 = (uint8_t *)tu_xmalloc((size_t)W * H * planes);
    int i, y;
    tu_calib_default(&cal);
    cfg.planes = planes;
    cfg.workers = workers;
    ctx = tu_ctx_new(&ws, &cfg, &cal.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    for (i = 0; i < W * H * planes; i++) u8[i] = (uint8_t)img[i];
    memset(o, 0, sizeof *o);
    o->depth = tu_image(W, H); o->conf = tu_image(W, H);
    for (i = 0; i < planes; i++) o->restored[i] = tu_image(W, H);
    o->cols = g.cols; o->rows = g.rows;
    o->tiles = (dhpsf_tile *)tu_xmalloc(sizeof(dhpsf_tile) * (size_t)g.cols * g.rows);
    memset(&fb, 0, sizeof fb);
    fb.width = W; fb.height = H;
    fb.depth_mm = o->depth; fb.depth_stride = W;
    fb.conf = o->conf; fb.conf_stride = W;
    for (i = 0; i < planes; i++) fb.restored[i] = o->restored[i];
    fb.restored_stride = W;
    fb.tiles = o->tiles; fb.tiles_cols = g.cols; fb.tiles_rows = g.rows;
    dhpsf_framebuf_sink(&fb, &sink);
    assert_int_equal(dhpsf_set_runner(ctx, runner, opaque), DHPSF_OK);
    e = dhpsf_frame_begin(ctx, H, &sink);
    assert_int_equal(e, DHPSF_OK);
    /* a runner cannot change inside a frame */
    assert_int_equal(dhpsf_set_runner(ctx, NULL, NULL), DHPSF_ERR_STATE);
    for (y = 0; y < H && !e; y += band) {
        dhpsf_band b;
        memset(&b, 0, sizeof b);
        b.width = W; b.rows = y + band > H ? H - y : band; b.planes = planes; b.type = DHPSF_SAMPLE_U8;
        for (i = 0; i < planes; i++) b.plane[i] = u8 + (size_t)y * W * planes + i;
        b.pixel_stride = (size_t)planes; b.row_stride = (size_t)W * planes;
        e = dhpsf_push_rows(ctx, &b);
    }
    if (!e) e = dhpsf_frame_end(ctx);
    if (!e) assert_int_equal(fb.overflow, 0);
    assert_true(tu_ws_canary_ok(&ws));
    tu_ws_free(&ws);
    free(u8);
    return e;
}

static void outputs_free(outputs *o)
{
    int i;
    free(o->depth); free(o->conf); free(o->tiles);
    for (i = 0; i < 3; i++) free(o->restored[i]);
}

static void assert_same(const outputs *a, const outputs *b, int planes)
{
    int i;
    assert_memory_equal(a->depth, b->depth, sizeof(float) * W * H);
    assert_memory_equal(a->conf, b->conf, sizeof(float) * W * H);
    for (i = 0; i < planes; i++) assert_memory_equal(a->restored[i], b->restored[i], sizeof(float) * W * H);
    assert_memory_equal(a->tiles, b->tiles, sizeof(dhpsf_tile) * (size_t)a->cols * a->rows);
}

static void check_planes(int planes)
{
    float *img = scene(planes);
    outputs ref, o;
    hostile h;
    int workers, valid = 0, i;
    assert_int_equal(process(planes, 1, NULL, NULL, H, img, &ref), DHPSF_OK);
    /* the reference is a real result, not an empty one */
    for (i = 0; i < ref.cols * ref.rows; i++) valid += ref.tiles[i].valid;
    assert_true(valid > ref.cols * ref.rows / 2);
    /* more scratch sets than used, no runner: the layout does not matter */
    assert_int_equal(process(planes, 3, NULL, NULL, H, img, &o), DHPSF_OK);
    assert_same(&ref, &o, planes);
    outputs_free(&o);
    assert_int_equal(process(planes, 1, NULL, NULL, 7, img, &o), DHPSF_OK);
    assert_same(&ref, &o, planes);
    outputs_free(&o);
    /* grey: 1..4 workers; RGB (three times the work, slow under qemu): 2 */
    for (workers = planes == 1 ? 1 : 2; workers <= (planes == 1 ? 4 : 2); workers++) {
        dhpsf_threads *t = dhpsf_threads_create(workers);
        assert_non_null(t);
        assert_int_equal(dhpsf_threads_workers(t), workers);
        /* a workspace with more worker slots than the runner uses is fine */
        assert_int_equal(process(planes, 4, dhpsf_threads_run, t, H, img, &o), DHPSF_OK);
        assert_same(&ref, &o, planes);
        outputs_free(&o);
        /* band by band, 7 rows at a time */
        if (workers == 2) {
            assert_int_equal(process(planes, workers, dhpsf_threads_run, t, 7, img, &o), DHPSF_OK);
            assert_same(&ref, &o, planes);
            outputs_free(&o);
        }
        dhpsf_threads_destroy(t);
    }
    h.workers = 3; h.fail = 0; h.batches = 0;
    assert_int_equal(process(planes, 3, hostile_run, &h, 13, img, &o), DHPSF_OK);
    assert_true(h.batches > 0);
    assert_same(&ref, &o, planes);
    outputs_free(&o);
    outputs_free(&ref);
    free(img);
}

static void test_grey_bit_identical(void **state) { (void)state; check_planes(1); }
static void test_rgb_bit_identical(void **state) { (void)state; check_planes(3); }

/* The restored plane and depth map of one frame of height h (rows of img,
 * W wide), tile grid q, restoration grid rq, in bands of `band` rows. */
static void geometry_frame(int h, const int tile[2], int q, int rq, int workers, dhpsf_runner_fn runner,
                           void *opaque, int band, const float *img, float *depth, float *restored)
{
    tu_calib cal;
    dhpsf_config cfg = tu_config(W, TILE, q);
    cfg.tile_h = tile[0];
    cfg.tile_w = tile[1];
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_framebuf fb;
    dhpsf_sink sink;
    uint8_t *u8 = (uint8_t *)tu_xmalloc((size_t)W * h);
    dhpsf_err e = DHPSF_OK;
    int i, y;
    tu_calib_default(&cal);
    cfg.restore_q = rq;
    cfg.workers = workers;
    ctx = tu_ctx_new(&ws, &cfg, &cal.cal, NULL);
    assert_non_null(ctx);
    for (i = 0; i < W * h; i++) u8[i] = (uint8_t)img[i];
    memset(&fb, 0, sizeof fb);
    fb.width = W; fb.height = h;
    fb.depth_mm = depth; fb.depth_stride = W;
    fb.restored[0] = restored; fb.restored_stride = W;
    dhpsf_framebuf_sink(&fb, &sink);
    assert_int_equal(dhpsf_set_runner(ctx, runner, opaque), DHPSF_OK);
    assert_int_equal(dhpsf_frame_begin(ctx, h, &sink), DHPSF_OK);
    for (y = 0; y < h && !e; y += band) {
        dhpsf_band b;
        memset(&b, 0, sizeof b);
        b.width = W; b.rows = y + band > h ? h - y : band; b.planes = 1; b.type = DHPSF_SAMPLE_U8;
        b.plane[0] = u8 + (size_t)y * W; b.pixel_stride = 1; b.row_stride = W;
        e = dhpsf_push_rows(ctx, &b);
    }
    assert_int_equal(e, DHPSF_OK);
    assert_int_equal(dhpsf_frame_end(ctx), DHPSF_OK);
    assert_int_equal(fb.overflow, 0);
    assert_true(tu_ws_canary_ok(&ws));
    tu_ws_free(&ws);
    free(u8);
}

/* With two workers or more, restoration rows wait for the next depth row
 * and the rows below the frame may join the last one (stream.c): heights
 * whose last inner tile ends at the frame's end and heights where it does
 * not, a frame of one tile row, tiles taller than wide, every q and
 * restore_q, band by band and whole, give the bytes of one worker. */
static void test_pipeline_geometries(void **state)
{
    /* height, tile height and width (the last three: tiles twice as tall as
     * wide, one tile row; twice as wide as tall) */
    static const int heights[][3] = { { TILE, TILE, TILE }, { TILE + 5, TILE, TILE }, { 100, TILE, TILE },
                                      { H - 8, TILE, TILE }, { H, TILE, TILE }, { H, 2 * TILE, TILE },
                                      { 100, TILE, 2 * TILE }, { H, TILE, 2 * TILE } };
    static const int qs[][2] = { { 2, 2 }, { 4, 4 }, { 4, 2 }, { 8, 8 }, { 8, 4 }, { 8, 2 } };
    float *img = scene(1), *d1 = tu_image(W, H), *r1 = tu_image(W, H), *d2 = tu_image(W, H), *r2 = tu_image(W, H);
    size_t hi, qi;
    hostile h;
    (void)state;
    for (hi = 0; hi < sizeof heights / sizeof heights[0]; hi++)
        for (qi = 0; qi < sizeof qs / sizeof qs[0]; qi++) {
            const int ht = heights[hi][0], *th = heights[hi] + 1;
            double sum = 0;
            int i;
            memset(r1, 0, sizeof(float) * W * H); memset(r2, 0, sizeof(float) * W * H);
            geometry_frame(ht, th, qs[qi][0], qs[qi][1], 1, NULL, NULL, ht, img, d1, r1);
            /* the depth jobs are dealt out by the workspace's worker count;
             * jobs backwards and (no runner) forwards: a job reading what
             * another of its batch writes differs one way or the other */
            for (h.workers = 2; h.workers <= 3; h.workers++) {
                h.fail = 0; h.batches = 0;
                geometry_frame(ht, th, qs[qi][0], qs[qi][1], h.workers, hostile_run, &h, 7, img, d2, r2);
                assert_true(h.batches > 0);
                assert_memory_equal(d1, d2, sizeof(float) * W * (size_t)ht);
                assert_memory_equal(r1, r2, sizeof(float) * W * (size_t)ht);
                geometry_frame(ht, th, qs[qi][0], qs[qi][1], h.workers, NULL, NULL, ht, img, d2, r2);
                assert_memory_equal(d1, d2, sizeof(float) * W * (size_t)ht);
                assert_memory_equal(r1, r2, sizeof(float) * W * (size_t)ht);
            }
            /* a restored frame, not an empty one: near the input's mean */
            for (i = 0; i < W * ht; i++) sum += r1[i];
            assert_true(sum / (W * ht) > 20.0 && sum / (W * ht) < 235.0);
        }
    free(img); free(d1); free(r1); free(d2); free(r2);
}

static void test_runner_errors(void **state)
{
    float *img = scene(1);
    outputs o;
    hostile h;
    (void)state;
    /* more workers than the workspace holds */
    h.workers = 3; h.fail = 0; h.batches = 0;
    assert_int_equal(process(1, 2, hostile_run, &h, H, img, &o), DHPSF_ERR_RUNNER);
    outputs_free(&o);
    /* a runner that cannot run */
    h.workers = 1; h.fail = 1; h.batches = 0;
    assert_int_equal(process(1, 1, hostile_run, &h, H, img, &o), DHPSF_ERR_RUNNER);
    assert_int_equal(h.batches, 1);
    outputs_free(&o);
    free(img);
}

static void test_workspace_grows_with_workers(void **state)
{
    tu_calib cal;
    dhpsf_config cfg = tu_config(W, TILE, 4);
    size_t one, two, three, four, pipe, d1, d2, d3;
    /* from two workers on, restoration rows run beside the next depth rows
     * (stream.c): spare spectra for the columns of a row's last pass,
     * ⌈restoration columns / passes⌉ of them with passes = ⌈T/S⌉, S =
     * q/restore_q · T/q, (T/2 + 1)·T complex values each, and S input rows
     * more */
    const size_t cpx = 2 * sizeof(float);
    size_t slots;
    int rq;
    (void)state;
    tu_calib_default(&cal);
    for (rq = 4; rq >= 2; rq /= 2) {
        const int step = (4 / rq) * (TILE / 4), passes = (TILE + step - 1) / step;
        tu_ws ws;
        dhpsf_grid g;
        dhpsf_ctx *ctx;
        cfg.restore_q = rq;
        cfg.workers = 1;
        ctx = tu_ctx_new(&ws, &cfg, &cal.cal, NULL);
        assert_non_null(ctx);
        assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
        tu_ws_free(&ws);
        slots = (size_t)((g.restore_cols + passes - 1) / passes);
        /* at q = 4 a quarter of the columns (restore_q 4) or a half (2) */
        assert_true(slots * (size_t)passes >= (size_t)g.restore_cols && slots < (size_t)g.restore_cols);
        pipe = slots * (TILE / 2 + 1) * TILE * cpx + (size_t)step * W * sizeof(float);
        cfg.workers = 1; one = dhpsf_workspace_size(&cfg, &cal.cal);
        cfg.workers = 2; two = dhpsf_workspace_size(&cfg, &cal.cal);
        cfg.workers = 3; three = dhpsf_workspace_size(&cfg, &cal.cal);
        cfg.workers = 4; four = dhpsf_workspace_size(&cfg, &cal.cal);
        assert_true(one > 0 && two > one);
        /* one more worker costs the same scratch each time (up to the alignment of the arrays) */
        assert_true(three > two && four - three <= three - two + 64 && three - two <= four - three + 64);
        /* the second worker that plus the pipeline's buffers (and their slot
         * records, the copy of the lobe pairs, alignment) */
        assert_true(two - one >= three - two + pipe && two - one <= three - two + pipe + 64 * (slots + 8));
    }
    cfg.restore_q = 0;
    cfg.workers = 1; one = dhpsf_workspace_size(&cfg, &cal.cal);
    /* without restoration no pipeline: every worker costs the same */
    cfg.depth_only = 1;
    cfg.workers = 1; d1 = dhpsf_workspace_size(&cfg, &cal.cal);
    cfg.workers = 2; d2 = dhpsf_workspace_size(&cfg, &cal.cal);
    cfg.workers = 3; d3 = dhpsf_workspace_size(&cfg, &cal.cal);
    assert_true(d1 > 0 && d2 > d1 && d3 - d2 <= d2 - d1 + 64 && d2 - d1 <= d3 - d2 + 64);
    cfg.depth_only = 0;
    cfg.workers = 0;
    assert_int_equal(dhpsf_workspace_size(&cfg, &cal.cal), one);
    cfg.workers = DHPSF_MAX_WORKERS + 1;
    assert_int_equal(dhpsf_workspace_size(&cfg, &cal.cal), 0);
    cfg.workers = -1;
    assert_int_equal(dhpsf_workspace_size(&cfg, &cal.cal), 0);
    assert_null(dhpsf_threads_create(DHPSF_MAX_WORKERS + 1));
    assert_true(dhpsf_threads_online_cores() >= 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_grey_bit_identical),
        cmocka_unit_test(test_rgb_bit_identical),
        cmocka_unit_test(test_pipeline_geometries),
        cmocka_unit_test(test_runner_errors),
        cmocka_unit_test(test_workspace_grows_with_workers),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
