/* dhpsf-sim evaluate: per depth tile of `dhpsf --grid` against a scene's truth. */
#include "sim.h"

/* Sum of m over [x0, x1) × [y0, y1) from an integral image (w+1)×(h+1),
 * the rectangle clipped to the image. */
static long box_sum(const long *ii, int w, int h, int x0, int y0, int x1, int y1)
{
    x0 = x0 < 0 ? 0 : x0;
    y0 = y0 < 0 ? 0 : y0;
    x1 = x1 > w ? w : x1;
    y1 = y1 > h ? h : y1;
    if (x1 <= x0 || y1 <= y0)
        return 0;
    size_t W = (size_t)w + 1;
    return ii[(size_t)y1 * W + x1] - ii[(size_t)y0 * W + x1] - ii[(size_t)y1 * W + x0] + ii[(size_t)y0 * W + x0];
}

static int file_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

/* The first of DIR/a, DIR/b that exists, into out; 0 if neither. */
static int pick(char *out, size_t cap, const char *dir, const char *a, const char *b)
{
    join(out, cap, dir, a);
    if (file_exists(out))
        return 1;
    if (!b)
        return 0;
    join(out, cap, dir, b);
    return file_exists(out);
}

/* Tiles of one axis of the core's grid (src/stream.c, dhpsf_axis_setup):
 * `*before` border tiles ahead of the inner ones, the outermost centres
 * within tile/4 of the edges. */
static int grid_axis(int len, int tile, int step, int *before)
{
    int k1 = (len - tile) / step;
    while (tile / 2 + k1 * step < len - 1 - tile / 4)
        k1++;
    *before = (tile / 4 + step - 1) / step;
    return k1 + *before + 1;
}

/*
 * Per depth tile of `dhpsf --grid`: grid tile (k, j) is the M×N window at
 * rows (k − ey)·M/q.., columns (j − ex)·N/q.. (dhpsf_grid: ey, ex border
 * tiles precede the inner ones). Its reference depth is the truth under the
 * window's part inside the frame, Hann-weighted as the estimator weights
 * it; a window "at one depth" spans at most --span-tol mm of truth. A flat tile's window,
 * grown by --flat-margin px (the PSF's reach), lies wholly in flat.pgm.
 */
int cmd_evaluate(int argc, char **argv)
{
    const char *scene = NULL, *grid = NULL, *restored = NULL, *coded = NULL, *target = NULL, *dump = NULL;
    long tile[2] = {128, 128}, q = 4, margin = 16, flat_margin = 16;
    double span_tol = 0.5;
    opt_table t = {.n = 0, .cmd = "evaluate"};
    opt_add(&t, "scene", OPT_STR, &scene, 0, 0);
    opt_add(&t, "grid", OPT_STR, &grid, 0, 0);
    opt_add(&t, "tile", OPT_WXH, tile, 8, 4096);
    opt_add(&t, "q", OPT_INT, &q, 1, 8);
    opt_add(&t, "restored", OPT_STR, &restored, 0, 0);
    opt_add(&t, "coded", OPT_STR, &coded, 0, 0);
    opt_add(&t, "target", OPT_STR, &target, 0, 0);
    opt_add(&t, "margin", OPT_INT, &margin, 0, 100000);
    opt_add(&t, "flat-margin", OPT_INT, &flat_margin, 0, 100000);
    opt_add(&t, "span-tol", OPT_DBL, &span_tol, 0.0, 1e6);
    opt_add(&t, "tiles-out", OPT_STR, &dump, 0, 0);
    opt_parse(&t, argc, argv, 2, NULL, 0);
    if (!scene || !grid)
        die("evaluate: --scene DIR (from 'dhpsf-sim scene') and --grid G.pfm (from 'dhpsf --grid') are required");

    char path[4096], tpath[4096], cpath[4096], err[512];
    float *T, *G;
    int w, h, gw, gh, gc;
    join(path, sizeof path, scene, "truth_depth.pfm");
    read_pfm1(path, &T, &w, &h);
    if (pfm_read(grid, &G, &gw, &gh, &gc, err, sizeof err) != 0)
        die("%s", err);
    if (gc != 3)
        die("%s: expected the 3-channel grid of 'dhpsf --grid' (z_mm, theta_deg, conf), got %d channels", grid, gc);
    int N = (int)tile[0], M = (int)tile[1], sx = N / (int)q, sy = M / (int)q;
    if (sx < 1 || sy < 1 || N > w || M > h)
        die("evaluate: tile %dx%d, q %ld does not fit a %dx%d scene", N, M, q, w, h);
    int ex, ey, cols = grid_axis(w, N, sx, &ex), rows = grid_axis(h, M, sy, &ey);
    if (cols != gw || rows != gh)
        die("evaluate: %s is %dx%d tiles, but a %dx%d scene with %dx%d tiles and q %ld has %dx%d (pass the tile "
            "and q dhpsf used)",
            grid, gw, gh, w, h, N, M, q, cols, rows);

    /* flat mask, its complement's integral image */
    long *ii = NULL;
    join(path, sizeof path, scene, "flat.pgm");
    int have_flat = file_exists(path);
    if (have_flat) {
        img_t fm;
        read_pnm(path, &fm);
        if (fm.width != w || fm.height != h || fm.channels != 1)
            die("%s: expected a %dx%d grey mask", path, w, h);
        ii = xcalloc((size_t)(w + 1) * (h + 1), sizeof(long));
        for (int y = 0; y < h; y++) {
            long row = 0;
            for (int x = 0; x < w; x++) {
                size_t i = (size_t)y * w + x;
                int v = fm.bytes == 1 ? ((uint8_t *)fm.data)[i] : ((uint16_t *)fm.data)[i];
                row += v == 0; /* textured */
                ii[(size_t)(y + 1) * (w + 1) + x + 1] = ii[(size_t)y * (w + 1) + x + 1] + row;
            }
        }
        img_free(&fm);
    }

    double *hx = xmalloc(sizeof(double) * (size_t)N), *hy = xmalloc(sizeof(double) * (size_t)M);
    for (int i = 0; i < N; i++)
        hx[i] = 0.5 * (1.0 - cos(2.0 * PI * i / (N - 1)));
    for (int i = 0; i < M; i++)
        hy[i] = 0.5 * (1.0 - cos(2.0 * PI * i / (M - 1)));

    FILE *df = NULL;
    if (dump) {
        df = xfopen(dump);
        fprintf(df, "row,col,truth_mm,truth_span_mm,flat,z_mm,theta_deg,conf,error_mm\n");
    }
    long ntiles = 0, nvalid = 0, nsingle = 0, nsvalid = 0, w1 = 0, w2 = 0, nflat = 0, nfvalid = 0;
    double se = 0.0, sum = 0.0, worst = 0.0, zmin = INFINITY, zmax = -INFINITY;
    for (int k = 0; k < rows; k++)
        for (int j = 0; j < cols; j++) {
            int x0 = (j - ex) * sx, y0 = (k - ey) * sy;
            double lo = INFINITY, hi = -INFINITY, sw = 0.0, sz = 0.0;
            for (int y = y0 < 0 ? -y0 : 0; y < M && y0 + y < h; y++)
                for (int x = x0 < 0 ? -x0 : 0; x < N && x0 + x < w; x++) {
                    double v = T[(size_t)(y0 + y) * w + x0 + x], wt = hy[y] * hx[x];
                    lo = v < lo ? v : lo;
                    hi = v > hi ? v : hi;
                    sw += wt;
                    sz += wt * v;
                }
            double ref = sz / sw, z = G[((size_t)k * cols + j) * 3];
            int valid = isfinite(z);
            int fm = (int)flat_margin;
            int is_flat = have_flat && box_sum(ii, w, h, x0 - fm, y0 - fm, x0 + N + fm, y0 + M + fm) == 0;
            if (is_flat) {
                /* and at one depth: a depth edge across a flat surface is
                 * structure in the coded image (its twin images differ) */
                double flo = INFINITY, fhi = -INFINITY;
                for (int y = y0 - fm < 0 ? 0 : y0 - fm; y < y0 + M + fm && y < h; y++)
                    for (int x = x0 - fm < 0 ? 0 : x0 - fm; x < x0 + N + fm && x < w; x++) {
                        double v = T[(size_t)y * w + x];
                        flo = v < flo ? v : flo;
                        fhi = v > fhi ? v : fhi;
                    }
                is_flat = fhi - flo <= span_tol;
            }
            ntiles++;
            nvalid += valid;
            if (df)
                fprintf(df, "%d,%d,%.3f,%.3f,%d,%.3f,%.3f,%.3f,%.3f\n", k, j, ref, hi - lo, is_flat, z,
                        G[((size_t)k * cols + j) * 3 + 1], G[((size_t)k * cols + j) * 3 + 2], z - ref);
            if (is_flat) {
                nflat++;
                nfvalid += valid;
                continue;
            }
            if (hi - lo > span_tol)
                continue;
            nsingle++;
            zmin = ref < zmin ? ref : zmin;
            zmax = ref > zmax ? ref : zmax;
            if (!valid)
                continue;
            nsvalid++;
            double e = z - ref, a = fabs(e);
            w1 += a <= 1.0;
            w2 += a <= 2.0;
            se += e * e;
            sum += e;
            worst = a > worst ? a : worst;
        }
    if (df)
        xfclose(df, dump);
    printf("# per depth tile: %s against %s/truth_depth.pfm, tiles %dx%d every %dx%d px\n", grid, scene, N, M, sx, sy);
    printf("tiles %ld\n", ntiles);
    printf("valid %.2f %%\n", pct(nvalid, ntiles));
    printf("single_depth_tiles %ld (window spans <= %g mm of truth, not flat)\n", nsingle, span_tol);
    if (nsingle)
        printf("single_depth_range %.1f .. %.1f mm\n", zmin, zmax);
    printf("single_depth_valid %.2f %%\n", pct(nsvalid, nsingle));
    printf("within_1mm %.2f %%\n", pct(w1, nsvalid));
    printf("within_2mm %.2f %%\n", pct(w2, nsvalid));
    printf("rmse %.3f mm\n", nsvalid ? sqrt(se / nsvalid) : NAN);
    printf("bias %.3f mm\n", nsvalid ? sum / nsvalid : NAN);
    printf("worst %.3f mm\n", nsvalid ? worst : NAN);
    if (have_flat) {
        printf("flat_tiles %ld (window + %ld px inside flat.pgm, at one depth)\n", nflat, flat_margin);
        printf("flat_valid %.2f %%\n", pct(nfvalid, nflat));
    }

    /* PSNR against the all-in-focus target */
    if (!target) {
        if (!pick(tpath, sizeof tpath, scene, "allfocus.pgm", "allfocus.ppm"))
            die("evaluate: no allfocus.pgm/.ppm in %s", scene);
        target = tpath;
    }
    char rgbpath[4096];
    if (!coded && pick(cpath, sizeof cpath, scene, "coded_demosaic.ppm", NULL)) {
        /* a mosaic scene: the coded frame as a plain bilinear demosaic sees
         * it (and as three sensors would have recorded it) */
        coded = cpath;
        if (pick(rgbpath, sizeof rgbpath, scene, "coded_rgb.ppm", NULL))
            printf("psnr_coded_3sensor %.2f dB\n", psnr_files(rgbpath, target, margin));
    }
    if (!coded && pick(cpath, sizeof cpath, scene, ends_with(target, ".ppm") ? "coded.ppm" : "coded.pgm", NULL))
        coded = cpath;
    if (coded)
        printf("psnr_coded %.2f dB\n", psnr_files(coded, target, margin));
    if (restored)
        printf("psnr_restored %.2f dB\n", psnr_files(restored, target, margin));
    free(ii);
    free(hx);
    free(hy);
    free(T);
    free(G);
    return 0;
}
