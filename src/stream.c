/* Band-by-band frame processing: the scheduler. Every sink call is here.
 *
 * The tile grid is grid.c's. Every tile gets θ, p, confidence and z; a border tile's window holds data
 * in its part inside the frame, cut along the other axis to the same extent
 * (dhpsf_tile_data_region), and the mean of that region elsewhere (no lobe pair there),
 * so its depth is measured on what the frame holds and its confidence drops
 * with the samples it lacks. Where a border tile is invalid, the depth map
 * holds the nearest inner tile instead (its stand-in, as if the border tile
 * did not exist). For the restoration, border tiles mirror the frame and use
 * the lobe pair of the nearest inner tile.
 * Inner tiles compute their forward FFT once, for cepstrum and Wiener alike.
 * The tiles of a row are jobs of batches that a caller's runner may spread
 * over workers (see "batches" below); the bookkeeping stays serial.
 * Rows are kept in a ring of M rows (one restoration step more with
 * workers, see "batches"); an inner tile row is processed the
 * moment its last row arrives, border rows when the depth row they lean on
 * is known. Outputs leave through the sink as soon as they are final. */
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "internal.h"

/* ------------------------------------------------------------ batches */

/* Tiles are independent jobs of a batch, run by the caller's runner (or
 * serially): depth jobs estimate the depth tiles of a tile row; restoration
 * jobs filter and overlap-add. Overlapping tiles must not add into acc at
 * the same time, and float sums must not depend on who finished first, so a
 * restoration row runs in `passes` batches, pass p holding the tiles whose
 * column index is p modulo passes: they are at least one tile width apart.
 * Every pixel then receives its contributions in row order and, within a
 * row, in pass order, for any worker count and any batching.
 *
 * A pass has only 3-4 jobs (q = 4), which two workers split unevenly, and a
 * lone depth row of 15 tiles is odd too. With more than one worker
 * (pipe), a restoration row therefore waits and its passes run
 * beside the depth rows after its own up to the next restoring one (k + 1
 * at restore_q = q, k + 1 and k + 2 at q/restore_q = 2), which touch neither
 * acc nor the slots it has yet to read; their depth jobs are dealt out over those batches, a
 * whole number per worker where they allow, so a q = 4 frame needs 62
 * batches instead of 75, most of them of 6 or 8 jobs. The rows above the frame
 * wait with row 0, those below the frame join the last depth row. Restored
 * rows then leave up to one restoration step later. One worker keeps the
 * serial order without the spare slots (slot_of), the copy of the lobe pairs
 * and the longer input ring; both orders add the same numbers in the same
 * order, so the outputs are bit-identical (tests/unit/test_runner.c).
 * make sched counts what the schedule allows two workers. */
typedef struct {
    dhpsf_ctx *ctx;
    int k, d0, nd;          /* depth jobs: row k, columns ax.kr0 + d0 .. + nd − 1 */
    int rk, pass, passes;   /* restoration jobs: row rk, pass `pass` */
    int heavy, nr;          /* restoration jobs, and those that transform their own tile */
    const dhpsf_s *th, *p, *z; /* the lobe pairs row rk restores with (res_* or their copy) */
} dhpsf_batch;

static int batch_init(void *opaque, int workers)
{
    dhpsf_batch *bt = (dhpsf_batch *)opaque;
    dhpsf_ctx *ctx = bt->ctx;
    int w;
    if (workers < 1 || workers > ctx->cfg.workers) return DHPSF_ERR_RUNNER;
    for (w = 0; w < workers; w++) {
        ctx->views[w] = *ctx;
        ctx->views[w].s = ctx->wscratch[w];
        ctx->views[w].fft = ctx->wfft[w];
    }
    return 0;
}

/* Lobe pair to restore plane pl of depth column jd with: the depth plane's
 * own estimate, or, with per-colour tables, that colour's θ and p at the
 * tile's distance (docs/algorithm.md §4: removes the colour fringes one table leaves). */
static void params_for(const dhpsf_ctx *ctx, const dhpsf_batch *bt, int pl, int jd, dhpsf_s *theta, dhpsf_s *p)
{
    *theta = bt->th[jd];
    *p = bt->p[jd];
    if (ctx->cal->channels == 3 && ctx->cfg.planes == 3 && pl != ctx->depth_plane)
        dhpsf_lookup_channel(ctx, pl, bt->z[jd], theta, p);
}

/* Raw estimates of grid row k (k from ay.kr0), columns from ax.kr0. */
static dhpsf_est *raw_row(dhpsf_ctx *ctx, int k)
{
    return ctx->raw + (size_t)((k - ctx->ay.kr0) % ctx->raw_rows) * ctx->cols_cap - ctx->ax.kr0;
}

/* Passes of a restoration row, and the pass of restoration column j. */
static int row_passes(const dhpsf_ctx *ctx) { return (ctx->n + ctx->rx.step - 1) / ctx->rx.step; }
static int pass_of(const dhpsf_ctx *ctx, int j) { return (j - ctx->rx.kr0) % row_passes(ctx); }

/* Batches per restoration row: its passes, at most one per column. */
static int row_batches(const dhpsf_ctx *ctx, int *passes)
{
    const int cols = ctx->rx.kr1 - ctx->rx.kr0 + 1;
    /* tiles `passes` columns apart do not overlap: passes·step >= N */
    *passes = row_passes(ctx);
    return *passes < cols ? *passes : cols;
}

/* The slot of inner restoration tile (rk, j) (restoration grid, rk >= 0):
 * its depth tile's spectrum. With pipe, the depth row of restoration row
 * rk + 1 runs beside row rk's passes and writes slot j only after row rk's
 * pass of column j (run_rows deals its jobs so), except for the last
 * pass's columns: those of odd rows are kept in spares. */
static dhpsf_slot *slot_of(dhpsf_ctx *ctx, int rk, int j)
{
    int passes;
    const int np = row_batches(ctx, &passes);
    if (ctx->pipe && (rk & 1) && pass_of(ctx, j) == np - 1)
        return &ctx->slots[(size_t)(ctx->rx.kd + 1) + (size_t)((j - ctx->rx.kr0) / passes)];
    return &ctx->slots[j];
}

/* The depth row k's columns in the order run_rows deals them out: those that
 * may be written beside any pass of the restoration row before (no slot, or
 * a last-pass column), then the columns of pass 0, 1, ...: rank(j) is the
 * first batch of that row's passes the job may join. */
static int depth_rank(const dhpsf_ctx *ctx, int k, int j)
{
    int passes;
    const int np = row_batches(ctx, &passes);
    int p;
    if (!ctx->pipe || k < 0 || k > ctx->ay.kd || k % ctx->rr || j < 0 || j > ctx->ax.kd || j % ctx->rr) return 0;
    p = pass_of(ctx, j / ctx->rr);
    return p == np - 1 ? 0 : p + 1;
}

/* Depth row k's column at position pos of that order (ranks are below np). */
static int depth_col(const dhpsf_ctx *ctx, int k, int pos)
{
    int passes, r, j;
    const int np = row_batches(ctx, &passes);
    for (r = 0; r < np; r++)
        for (j = ctx->ax.kr0; j <= ctx->ax.kr1; j++)
            if (depth_rank(ctx, k, j) == r && pos-- == 0) return j;
    return ctx->ax.kr0;   /* pos beyond the row: not reached */
}

/* Depth row k's jobs that may join batch b of the restoration row before. */
static int depth_allowed(const dhpsf_ctx *ctx, int k, int b)
{
    int j, n = 0;
    for (j = ctx->ax.kr0; j <= ctx->ax.kr1; j++) n += depth_rank(ctx, k, j) <= b;
    return n;
}

/* Depth tile j of row k: its estimate into the raw ring; an inner tile
 * under a restoration tile keeps its spectrum, mean and scaling in its slot. */
static void depth_job(dhpsf_ctx *ctx, dhpsf_ctx *v, int k, int j)
{
    const int inner = k >= 0 && k <= ctx->ay.kd && j >= 0 && j <= ctx->ax.kd;
    const int cy = k * ctx->ay.step + ctx->m / 2, cx = j * ctx->ax.step + ctx->n / 2;
    dhpsf_slot *sl = ctx->cfg.depth_only || !inner || k % ctx->rr || j % ctx->rr ? NULL
                     : slot_of(ctx, k / ctx->rr, j / ctx->rr);
    dhpsf_est *raw = raw_row(ctx, k);
    dhpsf_s mu;
    /* A border tile centred on or beyond the edge (q <= 2) would see half
     * its window or less: no depth, its stand-in holds (at q >= 3 every
     * border centre lies inside, at M/4 from the edge for q = 4 and 8). */
    if (!inner && (cy <= 0 || cy >= ctx->ay.len - 1 || cx <= 0 || cx >= ctx->ax.len - 1)) {
        memset(&raw[j], 0, sizeof raw[j]);
        return;
    }
    if (sl) v->s.spec = sl->spec;
    mu = dhpsf_tile_extract(v, ctx->depth_plane, k * ctx->ay.step, j * ctx->ax.step, 1);
    dhpsf_fft2_forward(&v->fft, v->s.tile, v->s.rowspec, v->s.spec);
    dhpsf_cepstrum_estimate(v, &raw[j], 1);
    if (sl) { sl->mu = mu; sl->in_shift = v->s.in_shift; sl->flat = v->s.flat; }
}

/* Restoration tile (row k, column j of the restoration grid, at depth tile
 * (k·rr, j·rr)) of plane pl: the depth plane's inner tiles reuse their slot,
 * every other tile is transformed here. */
static void restore_job(dhpsf_ctx *ctx, const dhpsf_batch *bt, dhpsf_ctx *v, int k, int j, int pl)
{
    const int inner = k >= 0 && k <= ctx->ry.kd && j >= 0 && j <= ctx->rx.kd && pl == ctx->depth_plane;
    const int dj = j * ctx->rr, jd = dj < 0 ? 0 : (dj > ctx->ax.kd ? ctx->ax.kd : dj);
    const int y0 = k * ctx->ry.step, x0 = j * ctx->rx.step;
    dhpsf_s mu, th, p;
    if (inner) {
        const dhpsf_slot *sl = slot_of(ctx, k, j);
        v->s.spec = sl->spec;
        v->s.in_shift = sl->in_shift;
        v->s.flat = sl->flat;
        mu = sl->mu;
    } else {
        mu = dhpsf_tile_extract(v, pl, y0, x0, 0);
        dhpsf_fft2_forward(&v->fft, v->s.tile, v->s.rowspec, v->s.spec);
    }
    params_for(ctx, bt, pl, jd, &th, &p);
    dhpsf_wiener_apply(v, th, p);
    dhpsf_tile_overlap_add(v, pl, y0, x0, mu);
}

/* Restoration tile of plane pl, column j (restoration grid) of row rk that
 * reuses its depth tile's spectrum: it skips the cut and the forward transform. */
static int restore_light(const dhpsf_ctx *ctx, int rk, int j, int pl)
{
    return rk >= 0 && rk <= ctx->ry.kd && j >= 0 && j <= ctx->rx.kd && pl == ctx->depth_plane;
}

/* The idx-th restoration job of the batch's pass among the light ones (or
 * the heavy ones), columns then planes in order. */
static void restore_pick(const dhpsf_ctx *ctx, const dhpsf_batch *bt, int idx, int light, int *j, int *pl)
{
    const int planes = ctx->cfg.planes;
    int t, p;
    for (t = 0; t < bt->nr / planes; t++)
        for (p = 0; p < planes; p++) {
            const int jj = ctx->rx.kr0 + bt->pass + t * bt->passes;
            if (restore_light(ctx, bt->rk, jj, p) == light && idx-- == 0) { *j = jj; *pl = p; return; }
        }
}

/* Jobs in falling cost (the runner hands them out in index order, each to
 * the next free worker, so the cheap ones fill in at the end): restoration
 * tiles that transform their own tile, depth tiles, restoration tiles that
 * reuse a depth spectrum. */
static void batch_job(void *opaque, int i, int worker)
{
    const dhpsf_batch *bt = (const dhpsf_batch *)opaque;
    dhpsf_ctx *ctx = bt->ctx, *v = &ctx->views[worker];
    int j = 0, pl = 0;
    v->s.spec = ctx->wscratch[worker].spec;
    if (i >= bt->heavy && i < bt->heavy + bt->nd) {
        depth_job(ctx, v, bt->k, depth_col(ctx, bt->k, bt->d0 + i - bt->heavy));
        return;
    }
    if (i < bt->heavy) restore_pick(ctx, bt, i, 0, &j, &pl);
    else restore_pick(ctx, bt, i - bt->heavy - bt->nd, 1, &j, &pl);
    restore_job(ctx, bt, v, bt->rk, j, pl);
}

/* One batch of jobs [0, count), through the runner or serially on worker 0. */
static dhpsf_err run_batch(dhpsf_ctx *ctx, dhpsf_batch *bt, int count)
{
    int i;
    if (count <= 0) return DHPSF_OK;
    if (ctx->runner)
        return ctx->runner(ctx->runner_opaque, bt, batch_init, batch_job, 0, count) ? DHPSF_ERR_RUNNER : DHPSF_OK;
    batch_init(bt, 1);
    for (i = 0; i < count; i++) batch_job(bt, i, 0);
    return DHPSF_OK;
}

/* Batches b0..b1−1 of restoration rows rows[0..n) in order (row b/np, pass
 * b%np), every tile of every plane; rows from index `live` on restore with
 * the lobe pairs of the latest depth row, those before with ctx->snap_*
 * when they wait (pipe). Depth row dk's tiles (dk > INT_MIN) are
 * dealt out over the same batches so that each holds about the same number
 * of jobs, or run alone in one batch when b0 = b1. */
static dhpsf_err run_rows(dhpsf_ctx *ctx, const int *rows, int live, int b0, int b1, int dk)
{
    const int cols = ctx->rx.kr1 - ctx->rx.kr0 + 1, planes = ctx->cfg.planes;
    const int dcols = dk > INT_MIN ? ctx->ax.kr1 - ctx->ax.kr0 + 1 : 0;
    dhpsf_batch bt;
    dhpsf_err e;
    int np, b, i, total, done = 0;
    bt.ctx = ctx; bt.k = dk; bt.d0 = 0;
    np = row_batches(ctx, &bt.passes);
    if (b1 <= b0) {
        bt.rk = 0; bt.pass = 0; bt.nr = bt.heavy = 0; bt.nd = dcols;
        return run_batch(ctx, &bt, dcols);
    }
    for (b = b0, total = dcols; b < b1; b++) total += planes * ((cols - b % np + bt.passes - 1) / bt.passes);
    for (b = b0; b < b1; b++) {
        /* jobs so far after this batch: (b + 1 − b0)/(b1 − b0) of the total */
        const int want = b + 1 == b1 ? total : (int)(((long)total * (b + 1 - b0) + (b1 - b0) / 2) / (b1 - b0));
        const int snap = ctx->pipe && b / np < live;
        bt.rk = rows[b / np];
        bt.pass = b % np;
        bt.th = snap ? ctx->snap_theta : ctx->res_theta;
        bt.p = snap ? ctx->snap_p : ctx->res_p;
        bt.z = snap ? ctx->snap_z : ctx->res_z;
        bt.nr = planes * ((cols - bt.pass + bt.passes - 1) / bt.passes);
        for (i = bt.heavy = 0; i < bt.nr / planes; i++) {
            int pl;
            for (pl = 0; pl < planes; pl++)
                bt.heavy += !restore_light(ctx, bt.rk, ctx->rx.kr0 + bt.pass + i * bt.passes, pl);
        }
        bt.nd = want - done - bt.nr;
        /* a whole number of jobs per worker where the depth row allows; the
         * last batch takes every depth job left */
        if (b + 1 < b1 && bt.nd + bt.nr > 0 && (bt.nd + bt.nr) % ctx->cfg.workers) {
            const int over = (bt.nd + bt.nr) % ctx->cfg.workers;
            bt.nd += 2 * over >= ctx->cfg.workers ? ctx->cfg.workers - over : -over;
        }
        if (bt.nd < 0 || b + 1 == b1) bt.nd = b + 1 == b1 ? dcols - bt.d0 : 0;
        if (bt.nd > dcols - bt.d0) bt.nd = dcols - bt.d0;
        /* no depth spectrum into a slot the restoration row has yet to read */
        if (dcols && bt.d0 + bt.nd > depth_allowed(ctx, dk, b)) bt.nd = depth_allowed(ctx, dk, b) - bt.d0;
        e = run_batch(ctx, &bt, bt.nd + bt.nr);
        if (e) return e;
        done += bt.nd + bt.nr;
        bt.d0 += bt.nd;
    }
    return DHPSF_OK;
}

static void rows_done(dhpsf_ctx *ctx, const int *rows, int n);

/* Restoration row rk has its inputs after depth row k (its depth row's
 * slots and lobe pairs, its input rows): run it now, or with two slot sets
 * let it wait and spread its passes over the depth rows up to the next
 * restoring one, k + rr, restoring with a copy of the lobe pairs (the depth
 * rows between move them on). */
static dhpsf_err row_due(dhpsf_ctx *ctx, int rk, int k)
{
    dhpsf_err e;
    int np, passes;
    if (ctx->pipe) {
        if (ctx->npend == 0) {
            const size_t bytes = sizeof(dhpsf_s) * (size_t)ctx->cols_cap;
            memcpy(ctx->snap_theta, ctx->res_theta, bytes);
            memcpy(ctx->snap_p, ctx->res_p, bytes);
            memcpy(ctx->snap_z, ctx->res_z, bytes);
            ctx->pend_b = 0;
            ctx->pend_last = k + ctx->rr;
        }
        ctx->pend[ctx->npend++] = rk;   /* at most the rows above the frame and one more */
        return DHPSF_OK;
    }
    np = row_batches(ctx, &passes);
    e = run_rows(ctx, &rk, 1, 0, np, INT_MIN);
    if (!e) rows_done(ctx, &rk, 1);
    return e;
}

/* Restoration rows rows[0..n) are added: restored rows above the next
 * row's tiles are final once the rows above the frame are in too. The next
 * row must not start before they leave: its tiles reach the acc ring's rows
 * of those. */
static void rows_done(dhpsf_ctx *ctx, const int *rows, int n)
{
    int i;
    for (i = 0; i < n; i++) {
        if (rows[i] < 0) ctx->top_left--;
        else if (rows[i] <= ctx->ry.kd) ctx->rdone = rows[i];
    }
    ctx->restored_y = ctx->top_left == 0 && ctx->rdone >= 0 ? (ctx->rdone + 1) * ctx->ry.step : 0;
}

/* What is left of the waiting restoration rows, alone. */
static dhpsf_err flush_pending(dhpsf_ctx *ctx)
{
    int rows[DHPSF_PEND_MAX], n = ctx->npend, i, passes;
    dhpsf_err e;
    if (n == 0) return DHPSF_OK;
    for (i = 0; i < n; i++) rows[i] = ctx->pend[i];
    ctx->npend = 0;
    e = run_rows(ctx, rows, n, ctx->pend_b, n * row_batches(ctx, &passes), INT_MIN);
    if (!e) rows_done(ctx, rows, n);
    return e;
}

/* The rows below the frame (they lean on the last inner depth row). */
static int bottom_rows(const dhpsf_ctx *ctx, int *rows)
{
    int n = 0, k;
    for (k = ctx->ry.kd + 1; k <= ctx->ry.kr1; k++) rows[n++] = k;
    return n;
}

/* Tile row k: estimate every depth tile (beside the waiting restoration
 * rows' next passes, if any); an inner row then picks the lobe pairs it
 * restores with (its own, or a neighbour's when unusable) and restores, or
 * leaves its restoration waiting for the next depth rows. */
static dhpsf_err process_depth_row(dhpsf_ctx *ctx, int k)
{
    dhpsf_est *raw = raw_row(ctx, k);
    const int inner_row = k >= 0 && k <= ctx->ay.kd;
    int rows[2 * DHPSF_PEND_MAX], n = ctx->npend, all = n, j, passes;
    const int np = row_batches(ctx, &passes), nb = n * np;
    int b1 = nb;
    dhpsf_err e;
    for (j = 0; j < n; j++) rows[j] = ctx->pend[j];
    /* the last depth row, below the frame, once every row is in: the rows
     * below the frame need nothing more and join its batches (after the
     * waiting ones, the order of one worker) if the waiting ones and they
     * reach no row of the acc ring twice (the last inner row's tiles end at
     * the frame's end) */
    if (n > 0 && k == ctx->ay.kr1 && k > ctx->ay.kd && ctx->rows_in == ctx->ay.len && ctx->top_left == 0 &&
        ctx->ay.len <= ctx->ry.kd * ctx->ry.step + ctx->m) {
        all += bottom_rows(ctx, rows + n);
        b1 = all * np;
        ctx->bottom_done = 1;
    } else if (n > 0 && k < ctx->pend_last) {
        /* an equal share of what is left for each depth row up to pend_last */
        const int left = ctx->pend_last - k + 1;
        b1 = ctx->pend_b + (nb - ctx->pend_b + left - 1) / left;
    }
    e = run_rows(ctx, rows, n, n > 0 ? ctx->pend_b : 0, n > 0 ? b1 : 0, k);
    if (e) return e;
    if (n > 0) {
        ctx->pend_b = b1;
        if (b1 >= nb) ctx->npend = 0;
    }
    for (j = ctx->ax.kr0; j <= ctx->ax.kr1; j++) {
        dhpsf_est *t = &raw[j];
        dhpsf_s pc = 0;
        /* A tile below the confidence threshold gets no depth, but its own
         * lobe pair (θ inside the calibrated range) still restores it better
         * than a neighbour's, and a restoration that never switches at a
         * threshold keeps the fixed and float builds in step. */
        int usable = t->has_peak && dhpsf_lookup_z(ctx, t->theta, &t->z, &pc);
        if (!usable) t->valid = 0;
        else dhpsf_sigma_tile(ctx, t);
        if (!inner_row || j < 0 || j > ctx->ax.kd) continue;
        if (usable) {
            /* the table's p at this θ is steadier than the tile's own p */
            ctx->res_theta[j] = t->theta;
            ctx->res_p[j] = pc;
            ctx->res_z[j] = t->z;
        } else if (k == 0) {
            ctx->res_theta[j] = j > 0 ? ctx->res_theta[j - 1] : ctx->theta_fallback;
            ctx->res_p[j] = j > 0 ? ctx->res_p[j - 1] : ctx->p_fallback;
            ctx->res_z[j] = j > 0 ? ctx->res_z[j - 1] : ctx->z_fallback;
        } /* else: keep the previous row's parameters for this column */
    }
    if (n > 0 && b1 >= nb) rows_done(ctx, rows, all);
    /* the restoration row on this depth row, if any, while the slots hold
     * its spectra; after row 0 the rows above the frame, which lean on it */
    if (ctx->cfg.depth_only || !inner_row || k % ctx->rr) return DHPSF_OK;
    e = row_due(ctx, k / ctx->rr, k);
    for (j = ctx->ry.kr0; k == 0 && j < 0 && !e; j++) e = row_due(ctx, j, k);
    return e;
}

dhpsf_err dhpsf_set_runner(dhpsf_ctx *ctx, dhpsf_runner_fn runner, void *runner_opaque)
{
    if (!DHPSF_CTX_OK(ctx)) return DHPSF_ERR_ARG;
    if (ctx->in_frame) return DHPSF_ERR_STATE;
    ctx->runner = runner;
    ctx->runner_opaque = runner ? runner_opaque : NULL;
    return DHPSF_OK;
}

/* Grid row r's final values: its tiles to the tile sink (with their own
 * estimates), then the stand-ins for the depth map. */
static void finalize_depth_row(dhpsf_ctx *ctx, int r)
{
    const int cols = ctx->ax.kr1 - ctx->ax.kr0 + 1;
    dhpsf_depth_median(ctx, r);
    if (ctx->sink.tiles) {
        const dhpsf_est *fin = dhpsf_fin_row(ctx, r);
        int j;
        for (j = 0; j < cols; j++) dhpsf_est_public(&fin[j], &ctx->tiles_out[j]);
        ctx->sink.tiles(ctx->sink.user, r, ctx->tiles_out, cols);
    }
    dhpsf_depth_stand_ins(ctx, r);
}

static void emit_depth_row(dhpsf_ctx *ctx, int y)
{
    dhpsf_depth_row(ctx, y);
    if (ctx->sink.row) {
        ctx->sink.row(ctx->sink.user, DHPSF_ROW_DEPTH, 0, y, ctx->row_depth, ctx->cfg.width);
        ctx->sink.row(ctx->sink.user, DHPSF_ROW_CONF, 0, y, ctx->row_conf, ctx->cfg.width);
        ctx->sink.row(ctx->sink.user, DHPSF_ROW_SIGMA, 0, y, ctx->row_sigma, ctx->cfg.width);
    }
}

static void advance_depth(dhpsf_ctx *ctx, int all)
{
    /* σ's neighbour term needs the next row even without a median */
    const int h = ctx->cfg.median / 2 > 0 ? ctx->cfg.median / 2 : 1;
    while (ctx->depth_rows_fin < ctx->depth_rows_est &&
           (all || ctx->depth_rows_fin + h < ctx->depth_rows_est)) {
        int r = ctx->depth_rows_fin;
        finalize_depth_row(ctx, r);
        ctx->depth_rows_fin++;
        while (ctx->emitted_depth < ctx->ay.len &&
               (dhpsf_depth_row_needed(ctx, ctx->emitted_depth) <= r || (all && ctx->depth_rows_fin == ctx->depth_rows_est)))
            emit_depth_row(ctx, ctx->emitted_depth++);
    }
}

/* ----------------------------------------------------- restored output */

static void emit_restored_until(dhpsf_ctx *ctx, int y_end)
{
    if (ctx->cfg.depth_only) return;
    for (; ctx->emitted_restored < y_end; ctx->emitted_restored++) {
        const int y = ctx->emitted_restored;
        const dhpsf_s inv_wy = dhpsf_inv_weight(ctx, y);
        int pl;
        for (pl = 0; pl < ctx->cfg.planes; pl++) {
            dhpsf_row_restored(ctx, pl, y, inv_wy);
            if (ctx->sink.row) ctx->sink.row(ctx->sink.user, DHPSF_ROW_RESTORED, pl, y, ctx->row_out, ctx->cfg.width);
        }
    }
}

/* --------------------------------------------------------- frame calls */

dhpsf_err dhpsf_frame_begin(dhpsf_ctx *ctx, int height, const dhpsf_sink *sink)
{
    if (!DHPSF_CTX_OK(ctx)) return DHPSF_ERR_ARG;
    if (height < ctx->m || height > (1 << 20)) return DHPSF_ERR_FRAME_SIZE;
    dhpsf_axis_setup(&ctx->ay, height, ctx->m, ctx->m / ctx->cfg.q);
    dhpsf_axis_setup(&ctx->ry, height, ctx->m, ctx->rr * (ctx->m / ctx->cfg.q));
    if (sink) ctx->sink = *sink; else memset(&ctx->sink, 0, sizeof ctx->sink);
    ctx->rows_in = 0;
    ctx->next_rrow = ctx->ay.kr0;
    ctx->npend = ctx->pend_b = 0;
    ctx->rdone = -1;
    ctx->top_left = ctx->ry.kr0 < 0 ? -ctx->ry.kr0 : 0;
    ctx->restored_y = 0;
    ctx->bottom_done = 0;
    ctx->depth_rows_est = ctx->depth_rows_fin = 0;
    ctx->emitted_restored = ctx->emitted_depth = 0;
    if (!ctx->cfg.depth_only)
        memset(ctx->acc, 0, sizeof(dhpsf_s) * (size_t)ctx->cfg.planes * ctx->m * ctx->cfg.width);
    ctx->frame_type = (dhpsf_sample)0;
    ctx->in_frame = 1;
    return DHPSF_OK;
}

static void store_row(dhpsf_ctx *ctx, const dhpsf_band *b, int i, int y)
{
    int pl;
    for (pl = 0; pl < ctx->cfg.planes; pl++)
        dhpsf_row_store(ctx, ctx->ring + ((size_t)pl * ctx->ring_rows + (size_t)(y % ctx->ring_rows)) * ctx->cfg.width,
                        (const char *)b->plane[pl] + (size_t)i * b->row_stride, b->type, b->pixel_stride);
}

/* Tile rows whose rows (those inside the frame) have all arrived: border
 * rows above the frame before inner row 0, those below at the frame's end. */
static dhpsf_err process_ready(dhpsf_ctx *ctx)
{
    const dhpsf_axis *a = &ctx->ay;
    dhpsf_err e;
    while (ctx->next_rrow <= a->kr1 &&
           (ctx->next_rrow * a->step + ctx->m < a->len ? ctx->next_rrow * a->step + ctx->m : a->len) <= ctx->rows_in) {
        int k = ctx->next_rrow;
        e = process_depth_row(ctx, k);
        if (e) return e;
        ctx->depth_rows_est = k - a->kr0 + 1;
        ctx->next_rrow++;
        /* restored rows above the next inner tile row are final once the
         * restoration rows over them are added */
        if (k >= 0 && k <= a->kd) {
            int y = (k + 1) * a->step < a->len ? (k + 1) * a->step : a->len;
            emit_restored_until(ctx, y < ctx->restored_y ? y : ctx->restored_y);
        }
        advance_depth(ctx, 0);
    }
    return DHPSF_OK;
}

#if !DHPSF_FIXED
/* Float samples must be finite and at most DHPSF_SAMPLE_MAX in magnitude:
 * one NaN would spread over a whole tile neighbourhood of the outputs, and
 * a huge finite one overflows a tile's power spectrum (|F|² of a 1024² tile
 * of 1e9 is 1e30, of 3e38 infinite). The band is refused before any of it
 * is taken, so the caller can repair it and push it again. */
static dhpsf_err check_finite(const dhpsf_band *b)
{
    int pl, y, x;
    for (pl = 0; pl < b->planes; pl++)
        for (y = 0; y < b->rows; y++) {
            const float *row = (const float *)((const unsigned char *)b->plane[pl] + (size_t)y * b->row_stride);
            for (x = 0; x < b->width; x++) {
                const float v = row[(size_t)x * b->pixel_stride];
                if (!(v >= -DHPSF_SAMPLE_MAX && v <= DHPSF_SAMPLE_MAX)) return DHPSF_ERR_SAMPLE;
            }
        }
    return DHPSF_OK;
}
#endif

static dhpsf_err check_band(const dhpsf_ctx *ctx, const dhpsf_band *b)
{
    int pl;
    if (!b) return DHPSF_ERR_ARG;
    if (b->width != ctx->cfg.width) return DHPSF_ERR_FRAME_SIZE;
    if (b->planes != ctx->cfg.planes) return DHPSF_ERR_FORMAT;
    if (b->type != DHPSF_SAMPLE_U8 && b->type != DHPSF_SAMPLE_U16 && b->type != DHPSF_SAMPLE_F32)
        return DHPSF_ERR_FORMAT;
    if (b->rows < 0 || b->pixel_stride < 1) return DHPSF_ERR_ARG;
    if (b->rows > 0) {
        size_t bps = b->type == DHPSF_SAMPLE_U8 ? 1 : (b->type == DHPSF_SAMPLE_U16 ? 2 : 4);
        size_t last = (size_t)(b->width - 1), span;
        /* the bytes one row spans and the offset of the last row, each a
         * pointer offset that must not wrap (the band is inside one object) */
        if (last > 0 && b->pixel_stride > ((size_t)PTRDIFF_MAX / bps - 1) / last) return DHPSF_ERR_ARG;
        span = bps * (last * b->pixel_stride + 1);
        if (b->rows > 1 &&
            (b->row_stride < span || b->row_stride > ((size_t)PTRDIFF_MAX - span) / (size_t)(b->rows - 1)))
            return DHPSF_ERR_ARG;
        for (pl = 0; pl < b->planes; pl++) {
            if (!b->plane[pl]) return DHPSF_ERR_ARG;
            if (((uintptr_t)b->plane[pl]) % bps || b->row_stride % bps) return DHPSF_ERR_ALIGN;
        }
    }
    return DHPSF_OK;
}

dhpsf_err dhpsf_push_rows(dhpsf_ctx *ctx, const dhpsf_band *b)
{
    dhpsf_err e;
    int i;
    if (!DHPSF_CTX_OK(ctx)) return DHPSF_ERR_ARG;
    if (!ctx->in_frame) return DHPSF_ERR_STATE;
    e = check_band(ctx, b);
    if (e) return e;
    /* the row count before the samples: rows past the frame are not read */
    if (b->rows > ctx->ay.len - ctx->rows_in) return DHPSF_ERR_STATE;
    if (b->rows == 0) return DHPSF_OK;
#if !DHPSF_FIXED
    if (b->type == DHPSF_SAMPLE_F32 && (e = check_finite(b)) != DHPSF_OK) return e;
#endif
    /* one sample type per frame: the fixed build scales the ring by it */
    if (ctx->rows_in == 0) {
        ctx->frame_type = b->type;
#if DHPSF_FIXED
        if (b->type == DHPSF_SAMPLE_F32) return DHPSF_ERR_FORMAT;
        ctx->ring_shift = b->type == DHPSF_SAMPLE_U8 ? 16 : 8;
#endif
    } else if (b->type != ctx->frame_type) {
        return DHPSF_ERR_FORMAT;
    }
    for (i = 0; i < b->rows; i++) {
        store_row(ctx, b, i, ctx->rows_in);
        ctx->rows_in++;
        e = process_ready(ctx);
        if (e) { ctx->in_frame = 0; return e; }
    }
    return DHPSF_OK;
}

dhpsf_err dhpsf_frame_end(dhpsf_ctx *ctx)
{
    const dhpsf_axis *a;
    dhpsf_err e;
    if (!DHPSF_CTX_OK(ctx)) return DHPSF_ERR_ARG;
    if (!ctx->in_frame || ctx->rows_in != ctx->ay.len) return DHPSF_ERR_STATE;
    a = &ctx->ay;
    e = process_ready(ctx);
    if (!e) e = flush_pending(ctx);
    /* before the rows below the frame reach their acc ring rows */
    if (!e) emit_restored_until(ctx, ctx->restored_y < a->len ? ctx->restored_y : a->len);
    if (!e && !ctx->cfg.depth_only && !ctx->bottom_done) {
        int rows[DHPSF_PEND_MAX], passes;
        const int n = bottom_rows(ctx, rows);
        e = run_rows(ctx, rows, 0, 0, n * row_batches(ctx, &passes), INT_MIN);
    }
    if (e) { ctx->in_frame = 0; return e; }
    emit_restored_until(ctx, a->len);
    advance_depth(ctx, 1);
    ctx->in_frame = 0;
    return DHPSF_OK;
}

dhpsf_err dhpsf_process_frame(dhpsf_ctx *ctx, const dhpsf_band *frame, const dhpsf_sink *sink)
{
    dhpsf_err e;
    if (!DHPSF_CTX_OK(ctx) || !frame) return DHPSF_ERR_ARG;
    e = dhpsf_frame_begin(ctx, frame->rows, sink);
    if (e) return e;
    e = dhpsf_push_rows(ctx, frame);
    if (e) { ctx->in_frame = 0; return e; }
    return dhpsf_frame_end(ctx);
}

dhpsf_err dhpsf_estimate_tile(dhpsf_ctx *ctx, const float *tile, size_t stride, dhpsf_tile *out)
{
    dhpsf_est e;
    if (!DHPSF_CTX_OK(ctx) || !tile || !out || stride < (size_t)ctx->n) return DHPSF_ERR_ARG;
    if (ctx->in_frame) return DHPSF_ERR_STATE;
    dhpsf_tile_load(ctx, tile, stride);
    dhpsf_fft2_forward(&ctx->fft, ctx->s.tile, ctx->s.rowspec, ctx->s.spec);
    dhpsf_cepstrum_estimate(ctx, &e, 0);
    e.z = 0;
    e.valid = e.valid ? 1 : 0;
    dhpsf_est_public(&e, out);
    out->z_mm = NAN;
    out->sigma_mm = NAN;   /* no depth, so no error bar of one */
    return DHPSF_OK;
}
