/* Context set-up and band-by-band frame processing.
 *
 * One tile grid, step (M/q, N/q), tile (k, j) at origin (k·Sy, j·Sx):
 *  - inner tiles 0..kd, whose window lies inside the frame;
 *  - border tiles reaching past the frame edge until the outermost centre is
 *    within M/4 (N/4) of the edge, so that every pixel has at least half a
 *    window's weight.
 * Every tile gets θ, p, confidence and z; a border tile's window holds data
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
 * Rows are kept in a ring of M rows; an inner tile row is processed the
 * moment its last row arrives, border rows when the depth row they lean on
 * is known. Outputs leave through the sink as soon as they are final. */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "internal.h"

void dhpsf_axis_setup(dhpsf_axis *a, int len, int tile, int step)
{
    int e;
    a->len = len; a->tile = tile; a->step = step;
    a->kd = (len - tile) / step;
    e = (tile / 4 + step - 1) / step;          /* centres M/2 − e·S ≤ M/4 */
    a->kr0 = -e;
    a->kr1 = a->kd;
    while (tile / 2 + a->kr1 * step < len - 1 - tile / 4) a->kr1++;
}

/* The part of a border depth tile's window that holds data: the part inside
 * the frame, cut on the other axis to the same extent (and tapered at its
 * cut ends like the frame edge), so that the data region is as wide as it is
 * tall. A region
 * narrow along x alone smears the spectrum along u alone: of an object
 * lattice's two equal cepstral peaks (a checkerboard's (0, 2P) and (2P, 0))
 * one would lose height, the other pass for the lobe pair with a confident
 * margin (issue #9, tests/cli/test_periodic.sh). With one extent both ways
 * the two lose alike and stay as tied as in an inner tile (margin <= 0 on
 * the 8-px checkerboard, against 12–41 with the x-only cut). The extra cut of an axis that
 * reaches past no edge is split between its two ends, so the region stays
 * centred on the tile along it (on the development cases 0.2 points higher
 * within ±2 mm than cutting one end; docs/accuracy.md). */
void dhpsf_tile_data_region(const dhpsf_ctx *ctx, int y0, int x0, int R[8])
{
    const int m = ctx->m, n = ctx->n, w = ctx->cfg.width, h = ctx->ay.len;
    int ly, lx, l;
    R[0] = y0 < 0 ? 0 : y0;
    R[1] = y0 + m > h ? h : y0 + m;
    R[2] = x0 < 0 ? 0 : x0;
    R[3] = x0 + n > w ? w : x0 + n;
    ly = R[1] - R[0];
    lx = R[3] - R[2];
    l = ly < lx ? ly : lx;
    if (ly > l) {
        if (y0 < 0) R[0] += ly - l;                 /* extend the cut it has */
        else if (y0 + m > h) R[1] -= ly - l;
        else { R[0] += (ly - l) / 2; R[1] -= ly - l - (ly - l) / 2; }
    }
    if (lx > l) {
        if (x0 < 0) R[2] += lx - l;
        else if (x0 + n > w) R[3] -= lx - l;
        else { R[2] += (lx - l) / 2; R[3] -= lx - l - (lx - l) / 2; }
    }
    /* the taper's edges: the region's where it ends inside the window, the
     * frame's where it ends with the window (the Hann window tapers there) */
    R[4] = R[0] > y0 ? R[0] : 0;
    R[5] = R[1] < y0 + m ? R[1] : h;
    R[6] = R[2] > x0 ? R[2] : 0;
    R[7] = R[3] < x0 + n ? R[3] : w;
}

dhpsf_err dhpsf_init(void *ws, size_t size, const dhpsf_config *cfg, const dhpsf_calib *cal, dhpsf_ctx **out)
{
    dhpsf_config c;
    dhpsf_ctx *ctx;
    dhpsf_err e;
    size_t need;
    if (out) *out = NULL;
    if (!ws || !cfg || !cal || !out) return DHPSF_ERR_ARG;
    if (((uintptr_t)ws) % DHPSF_WORKSPACE_ALIGN) return DHPSF_ERR_ALIGN;
    c = *cfg;
    e = dhpsf_config_resolve(&c, cal);
    if (e) return e;
    need = dhpsf_layout(NULL, NULL, &c, cal);
    if (size < need) return DHPSF_ERR_SIZE;
    dhpsf_layout((dhpsf_ctx *)ws, (char *)ws, &c, cal);
    ctx = (dhpsf_ctx *)ws;
    dhpsf_axis_setup(&ctx->ax, c.width, ctx->n, ctx->n / c.q);
    ctx->rr = c.q / c.restore_q;
    dhpsf_axis_setup(&ctx->rx, c.width, ctx->n, ctx->rr * (ctx->n / c.q));
    dhpsf_setup(ctx);
    *out = ctx;
    return DHPSF_OK;
}

const dhpsf_config *dhpsf_get_config(const dhpsf_ctx *ctx) { return ctx ? &ctx->cfg : NULL; }

dhpsf_err dhpsf_grid_for(const dhpsf_ctx *ctx, int height, dhpsf_grid *g)
{
    dhpsf_axis ay, ry;
    if (!ctx || !g) return DHPSF_ERR_ARG;
    if (height < ctx->m || height > (1 << 20)) return DHPSF_ERR_FRAME_SIZE;
    dhpsf_axis_setup(&ay, height, ctx->m, ctx->m / ctx->cfg.q);
    dhpsf_axis_setup(&ry, height, ctx->m, ctx->rr * (ctx->m / ctx->cfg.q));
    g->cols = ctx->ax.kr1 - ctx->ax.kr0 + 1; g->rows = ay.kr1 - ay.kr0 + 1;
    g->step_x = ctx->ax.step; g->step_y = ay.step;
    g->x0 = ctx->n / 2 + ctx->ax.kr0 * ctx->ax.step; g->y0 = ctx->m / 2 + ay.kr0 * ay.step;
    g->restore_cols = ctx->cfg.depth_only ? 0 : ctx->rx.kr1 - ctx->rx.kr0 + 1;
    g->restore_rows = ctx->cfg.depth_only ? 0 : ry.kr1 - ry.kr0 + 1;
    return DHPSF_OK;
}

/* ------------------------------------------------------------ batches */

/* Tiles are independent jobs of a batch, run by the caller's runner (or
 * serially): a depth batch estimates every depth tile of a tile row; then
 * restoration batches filter and overlap-add. Overlapping tiles must not add
 * into acc at the same time, and float sums must not depend on who finished
 * first, so restoration runs in `passes` batches, pass p holding the tiles
 * whose column index is p modulo passes: they are at least one tile width
 * apart. Every pixel then receives its contributions in pass order, for any
 * worker count. */
enum { BATCH_DEPTH, BATCH_RESTORE };

typedef struct {
    dhpsf_ctx *ctx;
    int kind, k, pass, passes;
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
static void params_for(const dhpsf_ctx *ctx, int pl, int jd, dhpsf_s *theta, dhpsf_s *p)
{
    *theta = ctx->res_theta[jd];
    *p = ctx->res_p[jd];
    if (ctx->cal->channels == 3 && ctx->cfg.planes == 3 && pl != ctx->depth_plane)
        dhpsf_lookup_channel(ctx, pl, ctx->res_z[jd], theta, p);
}

/* Raw estimates of grid row k (k from ay.kr0), columns from ax.kr0. */
static dhpsf_est *raw_row(dhpsf_ctx *ctx, int k)
{
    return ctx->raw + (size_t)((k - ctx->ay.kr0) % ctx->raw_rows) * ctx->cols_cap - ctx->ax.kr0;
}

/* Depth tile j of row k: its estimate into the raw ring; an inner tile's
 * spectrum, mean and scaling kept in slot j for the restoration. */
static void depth_job(dhpsf_ctx *ctx, dhpsf_ctx *v, int k, int j)
{
    const int inner = k >= 0 && k <= ctx->ay.kd && j >= 0 && j <= ctx->ax.kd;
    const int cy = k * ctx->ay.step + ctx->m / 2, cx = j * ctx->ax.step + ctx->n / 2;
    dhpsf_slot *sl = ctx->cfg.depth_only || !inner ? NULL : &ctx->slots[j];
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
static void restore_job(dhpsf_ctx *ctx, dhpsf_ctx *v, int k, int j, int pl)
{
    const int inner = k >= 0 && k <= ctx->ry.kd && j >= 0 && j <= ctx->rx.kd && pl == ctx->depth_plane;
    const int dj = j * ctx->rr, jd = dj < 0 ? 0 : (dj > ctx->ax.kd ? ctx->ax.kd : dj);
    const int y0 = k * ctx->ry.step, x0 = j * ctx->rx.step;
    dhpsf_s mu, th, p;
    if (inner) {
        const dhpsf_slot *sl = &ctx->slots[dj];
        v->s.spec = sl->spec;
        v->s.in_shift = sl->in_shift;
        v->s.flat = sl->flat;
        mu = sl->mu;
    } else {
        mu = dhpsf_tile_extract(v, pl, y0, x0, 0);
        dhpsf_fft2_forward(&v->fft, v->s.tile, v->s.rowspec, v->s.spec);
    }
    params_for(ctx, pl, jd, &th, &p);
    dhpsf_wiener_apply(v, th, p);
    dhpsf_tile_overlap_add(v, pl, y0, x0, mu);
}

static void batch_job(void *opaque, int i, int worker)
{
    const dhpsf_batch *bt = (const dhpsf_batch *)opaque;
    dhpsf_ctx *ctx = bt->ctx, *v = &ctx->views[worker];
    v->s.spec = ctx->wscratch[worker].spec;
    if (bt->kind == BATCH_DEPTH) {
        depth_job(ctx, v, bt->k, ctx->ax.kr0 + i);
    } else {
        const int planes = ctx->cfg.planes;
        restore_job(ctx, v, bt->k, ctx->rx.kr0 + bt->pass + (i / planes) * bt->passes, i % planes);
    }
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

/* Every restoration tile of restoration row k, all planes, in passes. */
static dhpsf_err restore_row(dhpsf_ctx *ctx, int k)
{
    const int cols = ctx->rx.kr1 - ctx->rx.kr0 + 1;
    dhpsf_batch bt;
    dhpsf_err e;
    bt.ctx = ctx; bt.kind = BATCH_RESTORE; bt.k = k;
    /* tiles `passes` columns apart do not overlap: passes·step >= N */
    bt.passes = (ctx->n + ctx->rx.step - 1) / ctx->rx.step;
    for (bt.pass = 0; bt.pass < bt.passes && bt.pass < cols; bt.pass++) {
        e = run_batch(ctx, &bt, ctx->cfg.planes * ((cols - bt.pass + bt.passes - 1) / bt.passes));
        if (e) return e;
    }
    return DHPSF_OK;
}

/* Tile row k: estimate every depth tile; an inner row then picks the lobe
 * pairs it restores with (its own, or a neighbour's when unusable) and
 * restores. */
static dhpsf_err process_depth_row(dhpsf_ctx *ctx, int k)
{
    dhpsf_est *raw = raw_row(ctx, k);
    const int inner_row = k >= 0 && k <= ctx->ay.kd;
    dhpsf_batch bt;
    dhpsf_err e;
    int j;
    bt.ctx = ctx; bt.kind = BATCH_DEPTH; bt.k = k; bt.pass = 0; bt.passes = 1;
    e = run_batch(ctx, &bt, ctx->ax.kr1 - ctx->ax.kr0 + 1);
    if (e) return e;
    for (j = ctx->ax.kr0; j <= ctx->ax.kr1; j++) {
        dhpsf_est *t = &raw[j];
        dhpsf_s pc = 0;
        /* A tile below the confidence threshold gets no depth, but its own
         * lobe pair (θ inside the calibrated range) still restores it better
         * than a neighbour's, and a restoration that never switches at a
         * threshold keeps the fixed and float builds in step. */
        int usable = t->has_peak && dhpsf_lookup_z(ctx, t->theta, &t->z, &pc);
        if (!usable) t->valid = 0;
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
    /* the restoration row on this depth row, if any, while the slots hold its spectra */
    return ctx->cfg.depth_only || !inner_row || k % ctx->rr ? DHPSF_OK : restore_row(ctx, k / ctx->rr);
}

dhpsf_err dhpsf_set_runner(dhpsf_ctx *ctx, dhpsf_runner_fn runner, void *runner_opaque)
{
    if (!ctx) return DHPSF_ERR_ARG;
    if (ctx->in_frame) return DHPSF_ERR_STATE;
    ctx->runner = runner;
    ctx->runner_opaque = runner ? runner_opaque : NULL;
    return DHPSF_OK;
}

/* -------------------------------------------------------- depth output */

/* Final row r of the grid (0 = tile row ay.kr0), columns from 0 (= ax.kr0). */
static dhpsf_est *fin_row(dhpsf_ctx *ctx, int r)
{
    return ctx->fin + (size_t)(r % DHPSF_FIN_ROWS) * ctx->cols_cap;
}

/* An invalid border tile's stand-in in the depth map: the nearest inner
 * tile, the one the map held there before border tiles were estimated.
 * Columns j0..j1 of row src are inner; all = 0 patches only the columns
 * outside them (dst an inner row), 1 every column (dst a border row). */
static void stand_in(dhpsf_est *dst, const dhpsf_est *src, int j0, int j1, int cols, int all)
{
    int j;
    for (j = 0; j < cols; j++) {
        if (!all && j >= j0 && j <= j1) continue;
        if (!dst[j].valid) dst[j] = src[j < j0 ? j0 : (j > j1 ? j1 : j)];
    }
}

static void finalize_depth_row(dhpsf_ctx *ctx, int r)
{
    const int h = ctx->cfg.median / 2, cols = ctx->ax.kr1 - ctx->ax.kr0 + 1, last = ctx->depth_rows_est - 1;
    const dhpsf_est *src = ctx->raw + (size_t)(r % ctx->raw_rows) * ctx->cols_cap;
    dhpsf_est *dst = fin_row(ctx, r);
    /* inner rows and columns of the grid */
    const int j0 = -ctx->ax.kr0, j1 = ctx->ax.kd - ctx->ax.kr0, i0 = -ctx->ay.kr0, i1 = ctx->ay.kd - ctx->ay.kr0;
    int j, rr, jj;
    for (j = 0; j < cols; j++) {
        /* an inner tile's median is over inner tiles only: a border tile
         * measures less of the frame and must not move a tile that sees
         * all of its window */
        const int inner = r >= i0 && r <= i1 && j >= j0 && j <= j1;
        dst[j] = src[j];
        if (!src[j].valid) continue;
        {
            int cnt = 0;
            for (rr = r - h; rr <= r + h; rr++) {
                const dhpsf_est *row;
                if (rr < 0 || rr > last || (inner && (rr < i0 || rr > i1))) continue;
                row = ctx->raw + (size_t)(rr % ctx->raw_rows) * ctx->cols_cap;
                for (jj = j - h; jj <= j + h; jj++)
                    if (jj >= 0 && jj < cols && row[jj].valid && (!inner || (jj >= j0 && jj <= j1)))
                        ctx->zsel[cnt++] = row[jj].z;
            }
            /* With an even count the two middle values may belong to two
             * surfaces; their mean would be a depth no surface has, so keep
             * the one nearer the tile's own estimate. */
            {
                dhpsf_s lo, hi;
                dhpsf_median_pair(ctx->zsel, cnt, &lo, &hi);
                dst[j].z = (src[j].z - lo <= hi - src[j].z) ? lo : hi;
            }
        }
    }
    if (ctx->sink.tiles) {
        for (j = 0; j < cols; j++) dhpsf_est_public(&dst[j], &ctx->tiles_out[j]);
        ctx->sink.tiles(ctx->sink.user, r, ctx->tiles_out, cols);
    }
    /* the tiles left with their own estimates; the depth map takes stand-ins.
     * Top border rows wait for the first inner row (depth_row_needed). */
    if (r >= i0 && r <= i1) {
        stand_in(dst, dst, j0, j1, cols, 0);
        if (r == i0)
            for (rr = 0; rr < i0; rr++) stand_in(fin_row(ctx, rr), dst, j0, j1, cols, 1);
    } else if (r > i1) {
        stand_in(dst, fin_row(ctx, i1), j0, j1, cols, 1);
    }
}

/* Grid row (0 = tile row ay.kr0) whose final values pixel row y needs
 * last: at least the first inner row, which holds the top rows' stand-ins. */
static int depth_row_needed(const dhpsf_ctx *ctx, int y)
{
    const dhpsf_axis *a = &ctx->ay;
    const int c0 = a->tile / 2 + a->kr0 * a->step, last = a->kr1 - a->kr0;
    int k = y <= c0 ? 0 : (y - c0 + a->step - 1) / a->step;
    if (k > last) k = last;
    return k < -a->kr0 ? -a->kr0 : k;
}

static void emit_depth_row(dhpsf_ctx *ctx, int y)
{
    const dhpsf_axis *a = &ctx->ay;
    const int c0 = a->tile / 2 + a->kr0 * a->step, last = a->kr1 - a->kr0;
    int r0, r1, on_centre;
    r0 = y <= c0 ? 0 : (y - c0) / a->step;
    if (r0 > last) r0 = last;
    /* a row on (or outside) a centre row needs only that row: the next one
     * may not be final yet, and even a zero weight must not read it */
    on_centre = y <= c0 || (y - c0) % a->step == 0;
    r1 = (r0 < last && !on_centre) ? r0 + 1 : r0;
    dhpsf_row_depth(ctx, fin_row(ctx, r0), fin_row(ctx, r1), y);
    if (ctx->sink.row) {
        ctx->sink.row(ctx->sink.user, DHPSF_ROW_DEPTH, 0, y, ctx->row_depth, ctx->cfg.width);
        ctx->sink.row(ctx->sink.user, DHPSF_ROW_CONF, 0, y, ctx->row_conf, ctx->cfg.width);
    }
}

static void advance_depth(dhpsf_ctx *ctx, int all)
{
    const int h = ctx->cfg.median / 2;
    while (ctx->depth_rows_fin < ctx->depth_rows_est &&
           (all || ctx->depth_rows_fin + h < ctx->depth_rows_est)) {
        int r = ctx->depth_rows_fin;
        finalize_depth_row(ctx, r);
        ctx->depth_rows_fin++;
        while (ctx->emitted_depth < ctx->ay.len &&
               (depth_row_needed(ctx, ctx->emitted_depth) <= r || (all && ctx->depth_rows_fin == ctx->depth_rows_est)))
            emit_depth_row(ctx, ctx->emitted_depth++);
    }
}

/* ----------------------------------------------------- restored output */

static void emit_restored_until(dhpsf_ctx *ctx, int y_end)
{
    if (ctx->cfg.depth_only) return;
    for (; ctx->emitted_restored < y_end; ctx->emitted_restored++)
        dhpsf_row_restored(ctx, ctx->emitted_restored, dhpsf_inv_weight(ctx, ctx->emitted_restored));
}

/* --------------------------------------------------------- frame calls */

dhpsf_err dhpsf_frame_begin(dhpsf_ctx *ctx, int height, const dhpsf_sink *sink)
{
    if (!ctx) return DHPSF_ERR_ARG;
    if (height < ctx->m || height > (1 << 20)) return DHPSF_ERR_FRAME_SIZE;
    dhpsf_axis_setup(&ctx->ay, height, ctx->m, ctx->m / ctx->cfg.q);
    dhpsf_axis_setup(&ctx->ry, height, ctx->m, ctx->rr * (ctx->m / ctx->cfg.q));
    if (sink) ctx->sink = *sink; else memset(&ctx->sink, 0, sizeof ctx->sink);
    ctx->rows_in = 0;
    ctx->next_rrow = ctx->ay.kr0;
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
        dhpsf_row_store(ctx, ctx->ring + ((size_t)pl * ctx->m + (size_t)(y % ctx->m)) * ctx->cfg.width,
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
        if (k == 0 && !ctx->cfg.depth_only) {
            int kk;
            for (kk = ctx->ry.kr0; kk < 0; kk++)
                if ((e = restore_row(ctx, kk)) != DHPSF_OK) return e;
        }
        ctx->next_rrow++;
        /* restored rows above the next inner tile row are final */
        if (k >= 0 && k <= a->kd)
            emit_restored_until(ctx, (k + 1) * a->step < a->len ? (k + 1) * a->step : a->len);
        advance_depth(ctx, 0);
    }
    return DHPSF_OK;
}

#if !DHPSF_FIXED
/* Float samples must be finite: one NaN would spread over a whole tile
 * neighbourhood of the outputs. The band is refused before any of it is
 * taken, so the caller can repair it and push it again. */
static dhpsf_err check_finite(const dhpsf_band *b)
{
    int pl, y, x;
    for (pl = 0; pl < b->planes; pl++)
        for (y = 0; y < b->rows; y++) {
            const float *row = (const float *)((const unsigned char *)b->plane[pl] + (size_t)y * b->row_stride);
            for (x = 0; x < b->width; x++)
                if (!isfinite(row[(size_t)x * b->pixel_stride])) return DHPSF_ERR_SAMPLE;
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
#if !DHPSF_FIXED
        if (b->type == DHPSF_SAMPLE_F32) return check_finite(b);
#endif
    }
    return DHPSF_OK;
}

dhpsf_err dhpsf_push_rows(dhpsf_ctx *ctx, const dhpsf_band *b)
{
    dhpsf_err e;
    int i;
    if (!ctx) return DHPSF_ERR_ARG;
    if (!ctx->in_frame) return DHPSF_ERR_STATE;
    e = check_band(ctx, b);
    if (e) return e;
    if (b->rows > ctx->ay.len - ctx->rows_in) return DHPSF_ERR_STATE;
    if (b->rows == 0) return DHPSF_OK;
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
    int k;
    if (!ctx) return DHPSF_ERR_ARG;
    if (!ctx->in_frame || ctx->rows_in != ctx->ay.len) return DHPSF_ERR_STATE;
    a = &ctx->ay;
    e = process_ready(ctx);
    if (!ctx->cfg.depth_only)
        for (k = ctx->ry.kd + 1; k <= ctx->ry.kr1 && !e; k++) e = restore_row(ctx, k);
    if (e) { ctx->in_frame = 0; return e; }
    emit_restored_until(ctx, a->len);
    advance_depth(ctx, 1);
    ctx->in_frame = 0;
    return DHPSF_OK;
}

dhpsf_err dhpsf_process_frame(dhpsf_ctx *ctx, const dhpsf_band *frame, const dhpsf_sink *sink)
{
    dhpsf_err e;
    if (!ctx || !frame) return DHPSF_ERR_ARG;
    e = dhpsf_frame_begin(ctx, frame->rows, sink);
    if (e) return e;
    e = dhpsf_push_rows(ctx, frame);
    if (e) { ctx->in_frame = 0; return e; }
    return dhpsf_frame_end(ctx);
}

dhpsf_err dhpsf_estimate_tile(dhpsf_ctx *ctx, const float *tile, size_t stride, dhpsf_tile *out)
{
    dhpsf_est e;
    if (!ctx || !tile || !out || stride < (size_t)ctx->n) return DHPSF_ERR_ARG;
    if (ctx->in_frame) return DHPSF_ERR_STATE;
    dhpsf_tile_load(ctx, tile, stride);
    dhpsf_fft2_forward(&ctx->fft, ctx->s.tile, ctx->s.rowspec, ctx->s.spec);
    dhpsf_cepstrum_estimate(ctx, &e, 0);
    e.z = 0;
    e.valid = e.valid ? 1 : 0;
    dhpsf_est_public(&e, out);
    out->z_mm = NAN;
    return DHPSF_OK;
}
