/* The depth map's post-processing, both builds: the median over the tile
 * grid, the stand-ins of invalid border tiles, and the depth of each pixel
 * row from the final grid rows around it.
 *
 * Where a border tile is invalid, the depth map holds the nearest inner tile
 * instead (its stand-in, as if the border tile did not exist). Final rows are
 * kept in a ring of DHPSF_FIN_ROWS (a border row's stand-ins come from the
 * nearest inner row, at most 3 rows away for q <= 8). */
#include "internal.h"

/* eval/sigma_fit.py --sweep builds with DHPSF_DEPTH_BILINEAR = 1 to measure
 * what the hypotheses gain: every valid tile then agrees with every other
 * (the bilinear map of before) */
#ifndef DHPSF_DEPTH_BILINEAR
#define DHPSF_DEPTH_BILINEAR 0
#endif
#ifndef DHPSF_AGREE_K2
#define DHPSF_AGREE_K2 4   /* tiles agree within K2/2 times the sum of their own σ (sig0) */
#endif
#ifndef DHPSF_GROUP_EVIDENCE
#define DHPSF_GROUP_EVIDENCE 0
#endif
#if DHPSF_GROUP_EVIDENCE
#define GROUP_SCORE(w, t) ((w) / ((t)->sigma * (t)->sigma))
#else
#define GROUP_SCORE(w, t) (w)
#endif
#define AGREE(a, b) (DHPSF_DEPTH_BILINEAR || \
                     2 * S_Z_TO_SIG(s_abs_diff((a)->z, (b)->z)) <= DHPSF_AGREE_K2 * ((dhpsf_w)(a)->sig0 + (b)->sig0))

/* Final row r of the grid (0 = tile row ay.kr0), columns from 0 (= ax.kr0). */
dhpsf_est *dhpsf_fin_row(dhpsf_ctx *ctx, int r)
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

void dhpsf_depth_median(dhpsf_ctx *ctx, int r)
{
    const int h = ctx->cfg.median / 2, cols = ctx->ax.kr1 - ctx->ax.kr0 + 1, last = ctx->depth_rows_est - 1;
    const dhpsf_est *src = ctx->raw + (size_t)(r % ctx->raw_rows) * ctx->cols_cap;
    dhpsf_est *dst = dhpsf_fin_row(ctx, r);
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
        dst[j].valid = dhpsf_sigma_final(ctx, r, j, &dst[j]);
        if (!dst[j].valid || h == 0) continue;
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
}

void dhpsf_depth_stand_ins(dhpsf_ctx *ctx, int r)
{
    const int cols = ctx->ax.kr1 - ctx->ax.kr0 + 1;
    const int j0 = -ctx->ax.kr0, j1 = ctx->ax.kd - ctx->ax.kr0, i0 = -ctx->ay.kr0, i1 = ctx->ay.kd - ctx->ay.kr0;
    dhpsf_est *dst = dhpsf_fin_row(ctx, r);
    int rr;
    /* the tiles left with their own estimates; the depth map takes stand-ins.
     * Top border rows wait for the first inner row (depth_row_needed). */
    if (r >= i0 && r <= i1) {
        stand_in(dst, dst, j0, j1, cols, 0);
        if (r == i0)
            for (rr = 0; rr < i0; rr++) stand_in(dhpsf_fin_row(ctx, rr), dst, j0, j1, cols, 1);
    } else if (r > i1) {
        stand_in(dst, dhpsf_fin_row(ctx, i1), j0, j1, cols, 1);
    }
}

/* Grid row (0 = tile row ay.kr0) whose final values pixel row y needs
 * last: at least the first inner row, which holds the top rows' stand-ins. */
int dhpsf_depth_row_needed(const dhpsf_ctx *ctx, int y)
{
    const dhpsf_axis *a = &ctx->ay;
    const int c0 = a->tile / 2 + a->kr0 * a->step, last = a->kr1 - a->kr0;
    int k = y <= c0 ? 0 : (y - c0 + a->step - 1) / a->step;
    if (k > last) k = last;
    return k < -a->kr0 ? -a->kr0 : k;
}

/* The end (exclusive) of the span of pixels from x on that share x's
 * column pair j0, j1 (col_j0, col_f as setup.c makes them: j0 = d / step
 * and f > 0 between two centres, f = 0 on a centre, left of the first and
 * from the last one on), without reading the tables pixel by pixel. */
static int span_end(const dhpsf_axis *a, int x, int width)
{
    const int c0 = a->tile / 2 + a->kr0 * a->step, last = a->kr1 - a->kr0, d = x - c0;
    int e;
    if (d <= 0) e = last <= 0 ? width : c0 + 1;           /* j0 = 0, f = 0 */
    else if (d / a->step >= last) e = width;              /* j0 = last, f = 0 */
    else if (d % a->step == 0) e = x + 1;                 /* on a centre */
    else e = c0 + (d / a->step + 1) * a->step;            /* up to the next centre */
    return e < width ? e : width;
}

/* The four grid tiles around the pixel, weighted bilinearly, over the
 * valid ones only: invalid stays invalid, a pixel needs most of its weight
 * from valid tiles. Where they disagree beyond their error bars (a depth
 * edge) a mean would be a depth no surface has: the pixel takes the group
 * of agreeing tiles with the most weight, the surface on its side, and
 * interpolates within it; its σ is the group's, weighted alike. Rows t0,
 * t1 (t1 = t0 on or outside a centre row, which must not read a row that
 * may not be final yet).
 *
 * Separable, because this runs serially once per pixel row: the vertical
 * step (gy, fy) once per grid column into ctx->vcol, then per pixel only
 * the horizontal one (gx, fx) between columns j0 and j1. That is the whole
 * bilinear map wherever the used tiles all agree (one agrees with all the
 * others: then its group is all of them), which the agree[] masks tell once
 * per span of pixels between the same two columns; only a pixel whose tiles
 * disagree (rare: depth edges) takes the four weights and the group choice.
 * Per 1024×1024 frame (callgrind, M = 256, q = 4, one worker): 94.2 M
 * instructions before (~90 per pixel: the four S_FMUL weights and the
 * four-term sums even where every tile is invalid), 12.7 M after (~12);
 * fixed build 106.9 M -> 29.5 M. The sums' order changed: float results may
 * move in the last bits, fixed ones by rounding (one shift per horizontal
 * term instead of one per weight; the golden vectors did not move). */
void dhpsf_depth_row(dhpsf_ctx *ctx, int y)
{
    const dhpsf_axis *a = &ctx->ay;
    const int c0 = a->tile / 2 + a->kr0 * a->step, last = a->kr1 - a->kr0;
    const int d = y - c0, on_centre = d <= 0 || d % a->step == 0;
    const int cols = ctx->ax.kr1 - ctx->ax.kr0 + 1;
    int r0 = d <= 0 ? 0 : d / a->step, r1, x, j;
    dhpsf_s fy = d <= 0 ? 0 : S_FRAC(d - r0 * a->step, a->step);
    const dhpsf_est *t0, *t1;
    dhpsf_vcol *vc = ctx->vcol;
    dhpsf_w gy, wy;
    if (r0 >= last) { r0 = last; fy = 0; }
    r1 = (r0 < last && !on_centre) ? r0 + 1 : r0;
    t0 = dhpsf_fin_row(ctx, r0);
    t1 = dhpsf_fin_row(ctx, r1);
    gy = S_FONE - (dhpsf_w)fy;
    wy = (dhpsf_w)fy;
    for (j = 0; j < cols; j++) {
        vc[j].c = gy * t0[j].conf + wy * t1[j].conf;
        vc[j].w = 0; vc[j].z = 0; vc[j].s = 0;
        if (t0[j].valid) { vc[j].w = gy; vc[j].z = gy * t0[j].z; vc[j].s = gy * t0[j].sigma; }
        if (t1[j].valid && fy > 0) { vc[j].w += wy; vc[j].z += wy * t1[j].z; vc[j].s += wy * t1[j].sigma; }
    }
    /* pixels by spans of one column pair (col_j0 only grows with x): the
     * four tiles, which of them carry weight and which agree with which
     * change only from one span to the next */
    for (x = 0; x < ctx->cfg.width; ) {
        const int j0 = ctx->col_j0[x], j1 = j0 + (ctx->col_f[x] > 0 ? 1 : 0);
        const int wt[4] = { 1, j1 != j0, fy > 0, j1 != j0 && fy > 0 };
        const dhpsf_vcol v0 = vc[j0], v1 = vc[j1];
        const dhpsf_est *q[4];
        unsigned agree[4], used = 0;
        const int xe = span_end(&ctx->ax, x, ctx->cfg.width);
        int i, k, all_agree;
        q[0] = &t0[j0]; q[1] = &t0[j1]; q[2] = &t1[j0]; q[3] = &t1[j1];
        for (i = 0; i < 4; i++)
            if (q[i]->valid && wt[i]) used |= 1u << i;
        all_agree = used == 0;
        for (i = 0; i < 4; i++) {
            agree[i] = 0;
            for (k = 0; k < 4; k++)
                if (q[i]->valid && q[k]->valid && AGREE(q[k], q[i])) agree[i] |= 1u << k;
            if ((used >> i & 1u) && (agree[i] & used) == used) all_agree = 1;
        }
        if (!used) {
            /* no valid tile (most of a scene without texture) */
            for (; x < xe; x++) {
                const dhpsf_w fx = ctx->col_f[x], gx = S_FONE - fx;
                ctx->row_conf[x] = s_conf_out(S_FMUL(gx, v0.c) + S_FMUL(fx, v1.c));
                ctx->row_depth[x] = S_NAN_OUT;
                ctx->row_sigma[x] = S_NAN_OUT;
            }
            continue;
        }
        for (; x < xe; x++) {
            const dhpsf_w fx = ctx->col_f[x], gx = S_FONE - fx;
            const dhpsf_w ws = S_FMUL(gx, v0.w) + S_FMUL(fx, v1.w);
            ctx->row_conf[x] = s_conf_out(S_FMUL(gx, v0.c) + S_FMUL(fx, v1.c));
            if (!(ws >= S_FHALF)) {
                ctx->row_depth[x] = S_NAN_OUT;
                ctx->row_sigma[x] = S_NAN_OUT;
            } else if (all_agree) {
                /* the bilinear map over the valid tiles */
                ctx->row_depth[x] = s_depth_out(S_FMUL(gx, v0.z) + S_FMUL(fx, v1.z), ws);
                ctx->row_sigma[x] = S_SIG_OUT((S_FMUL(gx, v0.s) + S_FMUL(fx, v1.s)) / ws);
            } else {
                /* the heaviest group of tiles agreeing within twice their
                 * σ (ties: the heavier own weight) */
                const dhpsf_w wgt[4] = { S_FMUL(gx, gy), S_FMUL(fx, gy), S_FMUL(gx, wy), S_FMUL(fx, wy) };
                dhpsf_w best_w = -1, zs = 0, ss = 0, gs = 0;
                unsigned group;
                int best = -1;
                for (i = 0; i < 4; i++) {
                    dhpsf_w g = 0;
                    if (!(used >> i & 1u)) continue;
                    for (k = 0; k < 4; k++)
                        if ((agree[i] & used) >> k & 1u) g += GROUP_SCORE(wgt[k], q[k]);
                    if (g > best_w || (g == best_w && wgt[i] > wgt[best])) { best = i; best_w = g; }
                }
                group = agree[best] & used;
                for (k = 0; k < 4; k++)
                    if (group >> k & 1u) {
                        zs += wgt[k] * q[k]->z;
                        ss += wgt[k] * q[k]->sigma;
                        gs += wgt[k];
                    }
                ctx->row_depth[x] = s_depth_out(zs, gs);
                ctx->row_sigma[x] = S_SIG_OUT(ss / gs);
            }
        }
    }
}
