/* Geometry of the tile grid: one axis's tiles, the data region of a border
 * depth tile, and the grid a frame of a given height gets (dhpsf_grid_for).
 *
 * One tile grid, step (M/q, N/q), tile (k, j) at origin (k·Sy, j·Sx):
 *  - inner tiles 0..kd, whose window lies inside the frame;
 *  - border tiles reaching past the frame edge until the outermost centre is
 *    within M/4 (N/4) of the edge, so that every pixel has at least half a
 *    window's weight.
 * The restoration grid is every (q/restore_q)-th tile of it. */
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

dhpsf_err dhpsf_grid_for(const dhpsf_ctx *ctx, int height, dhpsf_grid *g)
{
    dhpsf_axis ay, ry;
    if (!DHPSF_CTX_OK(ctx) || !g) return DHPSF_ERR_ARG;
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
