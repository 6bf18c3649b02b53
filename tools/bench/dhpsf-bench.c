/* make bench: timing of the pipeline on a 1024×1024 frame, M = 256, q = 4.
 * Prints one "name value unit" per line; best of RUNS runs, so a busy
 * machine inflates less; ratios are taken between figures of this one run.
 *  - fft_only_ms replays exactly the transforms the one-plane depth +
 *    restore pass performs (same counts, sizes, buffers), which is why this
 *    tool looks at the internals; *_scalar_fft_* switch the float build's
 *    vector transforms off (KissFFT, the reference);
 *  - fftw_forward_ms: FFTW 3 (single precision, one thread, FFTW_MEASURE
 *    plan) doing only the depth grid's forward 2-D real transforms, the floor
 *    any implementation of the method pays. FFTW is linked by this program
 *    only, never by the library;
 *  - fftw_method_ms: FFTW doing exactly this frame's transforms, the method's
 *    own floor: the r2c forward of every depth tile (inner + border) and of
 *    every restoration tile that does not reuse a depth spectrum, the pruned
 *    cepstrum inverse of every depth tile (the nh columns two per complex
 *    inverse, as the library pairs them, then only the 2r+1 wanted rows as
 *    c2r rows: the work dhpsf_fft2_inverse_sym_partial does) and the c2r
 *    inverse of every restoration tile;
 *  - fftw_two_process_speedup: two independent processes doing the
 *    fftw_method frame concurrently against one alone (work done per
 *    second): what this machine gives two workers at best;
 *  - depth_restore_mt_ms: the same frame through the pthread runner with
 *    `threads` workers (--threads N, default the online cores);
 *    depth_restore_mt_rq2_ms and mt_rq2_fps: the same at restore_q 2, the
 *    configuration of issue 19's 30 fps figure (an absolute number: it
 *    needs an idle machine, so scripts/bench.sh prints the load first).
 * The "(target ...)" notes are issue 19's targets for this frame.
 * --frames N [--threads T]: only process N frames (for callgrind).
 * --sched W: one frame through a serial runner that tells the core it has W
 *   workers (ids in turn) and, under callgrind, dumps the counts after every
 *   job and before every batch (scripts/sched.sh turns them into the
 *   structural speed-up bound: work over the critical path of W workers);
 *   --planes 3: an RGB frame instead of one plane.
 * --restore-q R: the restoration grid's sampling factor (dhpsf_config.restore_q). */
#include <fftw3.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <sys/wait.h>
#include <unistd.h>
#include "dhpsf/dhpsf.h"
#include "dhpsf/threads.h"
#include "internal.h"
#if defined(__has_include)
#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#define HAVE_CALLGRIND 1
#endif
#endif
#ifndef HAVE_CALLGRIND
#define CALLGRIND_DUMP_STATS_AT(s) ((void)(s))
#endif

#include "workload.h"

#define RUNS 5

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}


static int restore_q;   /* 0: the depth grid */

static dhpsf_ctx *make_ctx_rq(int planes, int depth_only, int workers, int rq, const dhpsf_calib *cal, size_t *bytes)
{
    dhpsf_config cfg;
    dhpsf_ctx *ctx = NULL;
    void *ws;
    memset(&cfg, 0, sizeof cfg);
    cfg.width = W; cfg.planes = planes; cfg.depth_only = depth_only;
    cfg.tile_w = cfg.tile_h = TILE; cfg.q = 4; cfg.workers = workers;
    cfg.restore_q = rq;
    *bytes = dhpsf_workspace_size(&cfg, cal);
    if (posix_memalign(&ws, DHPSF_WORKSPACE_ALIGN, *bytes) != 0) ws = NULL;
    if (!ws || dhpsf_init(ws, *bytes, &cfg, cal, &ctx) != DHPSF_OK) {
        fprintf(stderr, "dhpsf-bench: init failed\n");
        exit(1);
    }
    return ctx;
}

static dhpsf_ctx *make_ctx(int planes, int depth_only, int workers, const dhpsf_calib *cal, size_t *bytes)
{
    return make_ctx_rq(planes, depth_only, workers, restore_q, cal, bytes);
}

/* --sched: the serial instrumented runner. Each dump holds the instructions
 * since the previous one: "serial B" what ran between batch B-1 and B, "job
 * B I" job I of batch B, in the order the pthread runner hands them out. */
typedef struct { int workers, batch; } sched_state;

static int sched_run(void *opaque, void *jobs, dhpsf_job_init_fn init, dhpsf_job_fn run, int begin, int end)
{
    sched_state *st = (sched_state *)opaque;
    char name[64];
    int i, rc;
    snprintf(name, sizeof name, "serial %d", st->batch);
    CALLGRIND_DUMP_STATS_AT(name);
    rc = init(jobs, st->workers);
    if (rc) return rc;
    for (i = begin; i < end; i++) {
        run(jobs, i, (i - begin) % st->workers);
        snprintf(name, sizeof name, "job %d %d", st->batch, i - begin);
        CALLGRIND_DUMP_STATS_AT(name);
    }
    st->batch++;
    return 0;
}

/* The KissFFT path instead of the vector transforms (no-op without them). */
static void scalar_fft(dhpsf_ctx *ctx)
{
    int w;
    ctx->fft.vec = NULL;
    for (w = 0; w < ctx->cfg.workers; w++) ctx->wfft[w].vec = NULL;
}

static double run(dhpsf_ctx *ctx, const dhpsf_band *b)
{
    double best = 1e30;
    int i;
    for (i = 0; i < RUNS; i++) {
        double t0 = now();
        if (dhpsf_process_frame(ctx, b, NULL) != DHPSF_OK) { fprintf(stderr, "dhpsf-bench: process failed\n"); exit(1); }
        t0 = now() - t0;
        if (t0 < best) best = t0;
    }
    return best * 1e3;
}

/* The pipeline's own transforms for one frame: per inner tile forward +
 * partial cepstrum inverse + restoration inverse; per border tile the same
 * plus a second forward (its depth window is filled, its restoration window
 * mirrored). */
static double fft_only(dhpsf_ctx *c1, int inner, int border)
{
    dhpsf_scratch *s = &c1->s;
    double best = 1e30;
    int i, run_i;
    for (i = 0; i < c1->m * c1->n; i++) s->tile[i] = (dhpsf_s)(urand() * 1e8f);
    dhpsf_fft2_forward(&c1->fft, s->tile, s->rowspec, s->spec);
    for (i = 0; i < c1->nh * c1->m; i++) s->logp[i] = s->spec[i].r;
    for (run_i = 0; run_i < RUNS; run_i++) {
        double t0 = now();
        for (i = 0; i < inner + border; i++) {
            dhpsf_fft2_forward(&c1->fft, s->tile, s->rowspec, s->spec2);
            if (i >= inner) dhpsf_fft2_forward(&c1->fft, s->tile, s->rowspec, s->spec2);
            dhpsf_fft2_inverse_sym_partial(&c1->fft, s->logp, c1->r, s->colbuf, s->cep_rows, s->rowout, s->cep);
            dhpsf_fft2_inverse(&c1->fft, s->spec, s->rowspec, s->tile);
        }
        t0 = (now() - t0) * 1e3;
        if (t0 < best) best = t0;
    }
    return best;
}

/* FFTW: the depth grid's forward transforms, nothing else. */
static double fftw_forward(int count)
{
    float *in = fftwf_alloc_real((size_t)TILE * TILE);
    fftwf_complex *out = fftwf_alloc_complex((size_t)TILE * (TILE / 2 + 1));
    fftwf_plan p;
    double best = 1e30;
    int i, run_i;
    p = fftwf_plan_dft_r2c_2d(TILE, TILE, in, out, FFTW_MEASURE);
    for (i = 0; i < TILE * TILE; i++) in[i] = urand();
    for (run_i = 0; run_i < RUNS; run_i++) {
        double t0 = now();
        for (i = 0; i < count; i++) {
            in[i] += 1.0f;   /* not the same input every time */
            fftwf_execute(p);
        }
        t0 = (now() - t0) * 1e3;
        if (t0 < best) best = t0;
    }
    fftwf_destroy_plan(p);
    fftwf_free(in);
    fftwf_free(out);
    return best;
}

/* FFTW doing the method's transforms for one frame (see the top). */
typedef struct {
    int depth, restore, restore_fwd, r, w;   /* tile counts; cepstrum half-size, 2r+1 */
    float *in, *L, *cr, *ci, *out;
    fftwf_complex *spec, *rows;
    fftwf_plan fwd, cols, crows, inv;
} fftw_method;

static void fftw_method_init(fftw_method *fm, int depth, int restore, int restore_fwd, int r)
{
    const int nh = TILE / 2 + 1, pairs = (nh + 1) / 2;
    fftw_iodim dim = { TILE, 1, 1 }, many = { pairs, 2 * TILE, TILE };
    int i;
    fm->depth = depth; fm->restore = restore; fm->restore_fwd = restore_fwd;
    fm->r = r; fm->w = 2 * r + 1;
    fm->in = fftwf_alloc_real((size_t)TILE * TILE);
    fm->out = fftwf_alloc_real((size_t)TILE * TILE);
    fm->L = fftwf_alloc_real((size_t)2 * pairs * TILE);        /* nh columns, one zero column past */
    fm->cr = fftwf_alloc_real((size_t)pairs * TILE);
    fm->ci = fftwf_alloc_real((size_t)pairs * TILE);
    fm->spec = fftwf_alloc_complex((size_t)TILE * nh);
    fm->rows = fftwf_alloc_complex((size_t)fm->w * nh);
    fm->fwd = fftwf_plan_dft_r2c_2d(TILE, TILE, fm->in, fm->spec, FFTW_MEASURE);
    fm->inv = fftwf_plan_dft_c2r_2d(TILE, TILE, fm->spec, fm->out, FFTW_MEASURE);
    /* column pairs (c, c+1): c in the real, c+1 in the imaginary part, read
     * in place from L; FFTW's split DFT is the forward one, and swapping the
     * real and imaginary arrays of input and output makes it the inverse */
    fm->cols = fftwf_plan_guru_split_dft(1, &dim, 1, &many, fm->L + TILE, fm->L, fm->ci, fm->cr, FFTW_MEASURE);
    fm->crows = fftwf_plan_many_dft_c2r(1, (int[]){ TILE }, fm->w, fm->rows, NULL, 1, nh, fm->out, NULL, 1, TILE,
                                        FFTW_MEASURE);
    for (i = 0; i < TILE * TILE; i++) fm->in[i] = urand();
    for (i = 0; i < 2 * pairs * TILE; i++) fm->L[i] = i < nh * TILE ? urand() : 0.0f;
}

static void fftw_method_free(fftw_method *fm)
{
    fftwf_destroy_plan(fm->fwd); fftwf_destroy_plan(fm->inv);
    fftwf_destroy_plan(fm->cols); fftwf_destroy_plan(fm->crows);
    fftwf_free(fm->in); fftwf_free(fm->out); fftwf_free(fm->L); fftwf_free(fm->cr); fftwf_free(fm->ci);
    fftwf_free(fm->spec); fftwf_free(fm->rows);
}

/* The pruned cepstrum inverse: column inverses in pairs, the 2r+1 wanted
 * rows split into the two columns' half spectra (as the library does), then
 * 2r+1 c2r rows. */
static void fftw_cepstrum(fftw_method *fm)
{
    const int nh = TILE / 2 + 1, r = fm->r;
    int v, c;
    fftwf_execute(fm->cols);
    for (v = -r; v <= r; v++) {
        const int i0 = (v + TILE) % TILE, i1 = (TILE - i0) % TILE;
        fftwf_complex *dst = fm->rows + (size_t)(v + r) * nh;
        for (c = 0; c < nh; c += 2) {
            const float *zr = fm->cr + (size_t)(c / 2) * TILE, *zi = fm->ci + (size_t)(c / 2) * TILE;
            dst[c][0] = 0.5f * (zr[i0] + zr[i1]);
            dst[c][1] = 0.5f * (zi[i0] - zi[i1]);
            if (c + 1 < nh) {
                dst[c + 1][0] = 0.5f * (zi[i0] + zi[i1]);
                dst[c + 1][1] = 0.5f * (zr[i1] - zr[i0]);
            }
        }
    }
    fftwf_execute(fm->crows);
}

/* One frame: every depth tile a forward and a cepstrum; the restoration
 * tiles that reuse a depth spectrum invert it right after (FFTW's c2r
 * destroys its input, so the spectrum is always fresh from the forward
 * before it, as the library restores a row while its slots hold the
 * spectra); the others a forward and an inverse each. */
static void fftw_method_frame(fftw_method *fm)
{
    const int reuse = fm->restore - fm->restore_fwd;
    int i;
    for (i = 0; i < fm->depth; i++) {
        fm->in[i] += 1.0f;   /* not the same input every time */
        fftwf_execute(fm->fwd);
        fftw_cepstrum(fm);
        if (i < reuse) fftwf_execute(fm->inv);
    }
    for (i = 0; i < fm->restore_fwd; i++) {
        fftwf_execute(fm->fwd);
        fftwf_execute(fm->inv);
    }
}

static double fftw_method_ms(fftw_method *fm)
{
    double best = 1e30;
    int run_i;
    for (run_i = 0; run_i < RUNS; run_i++) {
        double t0 = now();
        fftw_method_frame(fm);
        t0 = (now() - t0) * 1e3;
        if (t0 < best) best = t0;
    }
    return best;
}

/* procs processes (fork) doing `frames` method frames each, started
 * together; the wall-clock until the last finishes, best of 3. */
static double fftw_procs_ms(fftw_method *fm, int procs, int frames)
{
    double best = 1e30;
    int rep;
    for (rep = 0; rep < 3; rep++) {
        int go[2], ready[2], p, k;
        pid_t pid[2];
        char ch = 0;
        double t0;
        if (pipe(go) || pipe(ready)) return -1;
        for (p = 0; p < procs; p++) {
            pid[p] = fork();
            if (pid[p] < 0) return -1;
            if (pid[p] == 0) {
                char c = 0;
                fftw_method_frame(fm);   /* warm */
                if (write(ready[1], &c, 1) != 1) _exit(1);
                if (read(go[0], &c, 1) != 1) _exit(1);
                for (k = 0; k < frames; k++) fftw_method_frame(fm);
                _exit(0);
            }
        }
        for (p = 0; p < procs; p++) if (read(ready[0], &ch, 1) != 1) return -1;
        t0 = now();
        for (p = 0; p < procs; p++) if (write(go[1], &ch, 1) != 1) return -1;
        for (p = 0; p < procs; p++) waitpid(pid[p], NULL, 0);
        t0 = (now() - t0) * 1e3;
        close(go[0]); close(go[1]); close(ready[0]); close(ready[1]);
        if (t0 < best) best = t0;
    }
    return best;
}

int main(int argc, char **argv)
{
    dhpsf_calib cal;
    dhpsf_band b;
    dhpsf_grid g;
    size_t bytes1, bytes3, bytesd, bytesmt, bytesrq2, bytesmtrq2;
    uint8_t *img = malloc((size_t)W * H * 3);
    dhpsf_ctx *c1, *c3, *cd, *cmt, *cs, *crq2, *cmtrq2;
    fftw_method fm;
    double t_method, t_rq2, t_mt_rq2, t_proc1, t_proc2;
    dhpsf_threads *pool;
    double t_depth, t_dr, t_rgb, t_fft, t_fft_s, t_fftw, t_mt, t_dr_s;
    int i, inner, border, threads = 0, frames = -1, sched = 0, sched_planes = 1;

    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--threads") == 0 && i + 1 < argc) threads = atoi(argv[++i]);
        else if (strcmp(argv[i], "--frames") == 0 && i + 1 < argc) frames = atoi(argv[++i]);
        else if (strcmp(argv[i], "--sched") == 0 && i + 1 < argc) sched = atoi(argv[++i]);
        else if (strcmp(argv[i], "--planes") == 0 && i + 1 < argc) sched_planes = atoi(argv[++i]) == 3 ? 3 : 1;
        else if (strcmp(argv[i], "--restore-q") == 0 && i + 1 < argc) restore_q = atoi(argv[++i]);
        else { fprintf(stderr, "usage: dhpsf-bench [--threads N] [--frames N] [--sched W [--planes 3]] [--restore-q R]\n"); return 2; }
    }
    if (threads <= 0) threads = dhpsf_threads_online_cores();
    bench_workload(&cal, img);

    memset(&b, 0, sizeof b);
    b.width = W; b.rows = H; b.planes = 1; b.type = DHPSF_SAMPLE_U8;
    b.plane[0] = img; b.pixel_stride = 1; b.row_stride = W;
    /* --frames N: just process N frames (one plane, depth + restore), for
     * instruction counting under callgrind: the difference of two counts
     * is the cost of one frame without the set-up. */
    if (sched > 0) {
        sched_state st;
        st.workers = sched; st.batch = 0;
        c1 = make_ctx(sched_planes, 0, sched, &cal, &bytes1);
        dhpsf_set_runner(c1, sched_run, &st);
        if (sched_planes == 3) {
            b.planes = 3; b.pixel_stride = 3; b.row_stride = 3 * W;
            b.plane[0] = img; b.plane[1] = img + 1; b.plane[2] = img + 2;
        }
        CALLGRIND_DUMP_STATS_AT("setup");
        if (dhpsf_process_frame(c1, &b, NULL) != DHPSF_OK) return 1;
        CALLGRIND_DUMP_STATS_AT("serial end");
        printf("batches %d workers %d workspace_bytes %zu\n", st.batch, sched, bytes1);
        return 0;
    }
    if (frames >= 0) {
        int k;
        c1 = make_ctx(1, 0, threads, &cal, &bytes1);
        pool = threads > 1 ? dhpsf_threads_create(threads) : NULL;
        if (pool) dhpsf_set_runner(c1, dhpsf_threads_run, pool);
        dhpsf_grid_for(c1, H, &g);
        for (k = 0; k < frames; k++)
            if (dhpsf_process_frame(c1, &b, NULL) != DHPSF_OK) return 1;
        printf("tiles %d restore_tiles %d\n", g.cols * g.rows, g.restore_cols * g.restore_rows);
        dhpsf_threads_destroy(pool);
        return 0;
    }
    cd = make_ctx(1, 1, 1, &cal, &bytesd);
    c1 = make_ctx(1, 0, 1, &cal, &bytes1);
    cs = make_ctx(1, 0, 1, &cal, &bytes1);
    crq2 = make_ctx_rq(1, 0, 1, 2, &cal, &bytesrq2);
    scalar_fft(cs);
    c3 = make_ctx(3, 0, 1, &cal, &bytes3);
    cmt = make_ctx(1, 0, threads, &cal, &bytesmt);
    cmtrq2 = make_ctx_rq(1, 0, threads, 2, &cal, &bytesmtrq2);
    pool = dhpsf_threads_create(threads);
    if (!pool || dhpsf_set_runner(cmt, dhpsf_threads_run, pool) != DHPSF_OK ||
        dhpsf_set_runner(cmtrq2, dhpsf_threads_run, pool) != DHPSF_OK) {
        fprintf(stderr, "dhpsf-bench: no thread runner\n");
        return 1;
    }
    dhpsf_grid_for(c1, H, &g);
    /* inner tiles (window inside the frame) share one forward transform */
    inner = ((W - c1->n) / g.step_x + 1) * ((H - c1->m) / g.step_y + 1);
    border = g.cols * g.rows - inner;

    t_fftw = fftw_forward(inner);
    /* the restoration grid is the depth grid here (restore_q = q): the
     * inner tiles reuse their depth spectrum */
    fftw_method_init(&fm, inner + border, g.restore_cols * g.restore_rows,
                     g.restore_cols * g.restore_rows - inner, c1->r);
    t_method = fftw_method_ms(&fm);
    t_proc1 = fftw_procs_ms(&fm, 1, 4);
    t_proc2 = fftw_procs_ms(&fm, 2, 4);
    t_rq2 = run(crq2, &b);
    t_depth = run(cd, &b);
    t_dr = run(c1, &b);
    t_mt = run(cmt, &b);
    t_mt_rq2 = run(cmtrq2, &b);
    t_dr_s = run(cs, &b);
    t_fft = fft_only(c1, inner, border);
    t_fft_s = fft_only(cs, inner, border);
    b.planes = 3; b.pixel_stride = 3; b.row_stride = 3 * W;
    b.plane[0] = img; b.plane[1] = img + 1; b.plane[2] = img + 2;
    t_rgb = run(c3, &b);

    printf("arithmetic %s\n", dhpsf_arithmetic());
    printf("vector_fft %s\n", c1->fft.vec ? "yes" : "no");
    printf("threads %d count\n", threads);
    printf("tiles %d count\n", inner + border);
    printf("restore_tiles %d count\n", g.restore_cols * g.restore_rows);
    printf("fftw_forward_ms %.2f ms\n", t_fftw);
    printf("fftw_method_ms %.2f ms (%d r2c, %d pruned cepstrum inverses of %d rows, %d c2r)\n", t_method,
           fm.depth + fm.restore_fwd, fm.depth, fm.w, fm.restore);
    printf("fft_only_ms %.2f ms\n", t_fft);
    printf("fft_only_scalar_fft_ms %.2f ms\n", t_fft_s);
    printf("depth_ms %.2f ms\n", t_depth);
    printf("depth_ms_per_tile %.3f ms\n", t_depth / (inner + border));
    printf("depth_restore_ms %.2f ms\n", t_dr);
    printf("depth_restore_rq2_ms %.2f ms\n", t_rq2);
    printf("depth_restore_scalar_fft_ms %.2f ms\n", t_dr_s);
    printf("depth_restore_mt_ms %.2f ms\n", t_mt);
    printf("depth_restore_mt_rq2_ms %.2f ms\n", t_mt_rq2);
    printf("mt_rq2_fps %.1f fps (%d workers, restore_q 2, 1 MP; target >= 30 on an idle machine)\n",
           1000.0 / t_mt_rq2, threads);
    printf("depth_restore_rgb_ms %.2f ms\n", t_rgb);
    printf("depth_restore_over_fft %.3f ratio\n", t_dr / t_fft);
    printf("depth_restore_over_fftw %.2f ratio (target <= 4.5)\n", t_dr / t_fftw);
    printf("depth_restore_rq2_over_fftw %.2f ratio (target <= 3.2)\n", t_rq2 / t_fftw);
    printf("depth_restore_over_fftw_method %.2f ratio (target <= 1.4)\n", t_dr / t_method);
    printf("depth_restore_mt_over_fftw %.2f ratio\n", t_mt / t_fftw);
    printf("mt_speedup %.2f ratio (%d workers against one)\n", t_dr / t_mt, threads);
    printf("fftw_two_process_speedup %.2f ratio (two processes of 4 method frames each at once vs one: 2·%.1f/%.1f ms)\n",
           2.0 * t_proc1 / t_proc2, t_proc1, t_proc2);
    printf("two_worker_over_machine %.2f ratio (mt_speedup / fftw_two_process_speedup; target >= 0.9)\n",
           (t_dr / t_mt) / (2.0 * t_proc1 / t_proc2));
    printf("rgb_over_one_plane %.2f ratio (target <= 2.9)\n", t_rgb / t_dr);
    printf("workspace_bytes %zu bytes\n", bytes1);
    printf("workspace_depth_only_bytes %zu bytes\n", bytesd);
    printf("workspace_rgb_bytes %zu bytes\n", bytes3);
    printf("workspace_mt_bytes %zu bytes\n", bytesmt);
    printf("workspace_mt_rq2_bytes %zu bytes\n", bytesmtrq2);
    dhpsf_threads_destroy(pool);
    fftw_method_free(&fm);
    free(img);
    return 0;
}
