/* dhpsf-agree: how closely two runs of dhpsf agree — the fixed build against
 * the float build, tile by tile and pixel by pixel.
 *
 *   dhpsf-agree A.tiles.csv B.tiles.csv [A.restored.pfm B.restored.pfm]
 *
 * The CSVs are `dhpsf --tiles` outputs of the same frame; the PFMs are
 * `dhpsf --restored X.pfm` outputs. Prints `name value unit` lines and exits 1
 * if the files do not describe the same grid or image. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "imgio.h"

typedef struct { int row, col, valid; double theta, p, conf, z, sigma; } tile_rec;

static int read_tiles(const char *path, tile_rec **out, int *n)
{
    FILE *f = fopen(path, "r");
    char line[512];
    int cap = 256, k = 0;
    tile_rec *t;
    if (!f) { fprintf(stderr, "dhpsf-agree: %s: cannot open\n", path); return -1; }
    t = malloc(sizeof *t * (size_t)cap);
    if (!t || !fgets(line, sizeof line, f) || strncmp(line, "row,col,", 8) != 0) {
        fprintf(stderr, "dhpsf-agree: %s: not a dhpsf --tiles file\n", path);
        free(t); fclose(f); return -1;
    }
    while (fgets(line, sizeof line, f)) {
        tile_rec r;
        int got;
        r.sigma = NAN;
        /* the sigma_mm column (issue 18) is optional: older files end at valid */
        got = sscanf(line, "%d,%d,%lf,%lf,%lf,%lf,%d,%lf", &r.row, &r.col, &r.theta, &r.p, &r.conf, &r.z, &r.valid,
                     &r.sigma);
        if (got != 7 && got != 8) {
            fprintf(stderr, "dhpsf-agree: %s: bad line: %s", path, line);
            free(t); fclose(f); return -1;
        }
        if (k == cap) {
            tile_rec *nt = realloc(t, sizeof *t * (size_t)(cap *= 2));
            if (!nt) { free(t); fclose(f); return -1; }
            t = nt;
        }
        t[k++] = r;
    }
    fclose(f);
    *out = t; *n = k;
    return 0;
}

int main(int argc, char **argv)
{
    tile_rec *a, *b;
    int na, nb, i, same = 0, both = 0, th_ok = 0, p_ok = 0, sig_n = 0, sig_ok = 0;
    double max_th = 0, max_p = 0, max_z = 0;
    if (argc != 3 && argc != 5) {
        fprintf(stderr, "usage: dhpsf-agree A.tiles.csv B.tiles.csv [A.restored.pfm B.restored.pfm]\n");
        return 2;
    }
    if (read_tiles(argv[1], &a, &na) || read_tiles(argv[2], &b, &nb)) return 1;
    if (na != nb) { fprintf(stderr, "dhpsf-agree: %d tiles against %d\n", na, nb); return 1; }
    for (i = 0; i < na; i++) {
        if (a[i].row != b[i].row || a[i].col != b[i].col) { fprintf(stderr, "dhpsf-agree: grids differ\n"); return 1; }
        if (a[i].valid == b[i].valid) same++;
        if (a[i].valid && b[i].valid) {
            double dt = fabs(a[i].theta - b[i].theta), dp = fabs(a[i].p - b[i].p), dz = fabs(a[i].z - b[i].z);
            if (dt > 90.0) dt = 180.0 - dt;    /* θ lives on a half circle */
            both++;
            th_ok += dt < 0.5;
            p_ok += dp < 0.1;
            if (dt > max_th) max_th = dt;
            if (dp > max_p) max_p = dp;
            if (dz > max_z) max_z = dz;
            if (isfinite(a[i].sigma) && isfinite(b[i].sigma) && a[i].sigma > 0) {
                sig_n++;
                sig_ok += fabs(a[i].sigma - b[i].sigma) <= 0.05 * a[i].sigma;
            }
        }
    }
    printf("tiles %d count\n", na);
    printf("same_valid %.2f %%\n", 100.0 * same / (na ? na : 1));
    printf("both_valid %d count\n", both);
    printf("theta_within_0.5deg %.2f %%\n", 100.0 * th_ok / (both ? both : 1));
    printf("p_within_0.1px %.2f %%\n", 100.0 * p_ok / (both ? both : 1));
    printf("max_dtheta %.4f deg\n", max_th);
    printf("max_dp %.4f px\n", max_p);
    printf("max_dz %.4f mm\n", max_z);
    /* issue 18: the fixed build's error bar within 5 % of the float one's */
    printf("sigma_within_5pct %.2f %%\n", 100.0 * sig_ok / (sig_n ? sig_n : 1));
    free(a); free(b);
    if (argc == 5) {
        float *ra, *rb;
        int wa, ha, ca, wb, hb, cb;
        char err[256];
        double se = 0.0, lo = INFINITY, hi = -INFINITY;
        size_t k, npx;
        if (pfm_read(argv[3], &ra, &wa, &ha, &ca, err, sizeof err) || pfm_read(argv[4], &rb, &wb, &hb, &cb, err, sizeof err)) {
            fprintf(stderr, "dhpsf-agree: %s\n", err);
            return 1;
        }
        if (wa != wb || ha != hb || ca != cb) { fprintf(stderr, "dhpsf-agree: images differ in size\n"); return 1; }
        npx = (size_t)wa * (size_t)ha * (size_t)ca;
        for (k = 0; k < npx; k++) {
            double d = (double)ra[k] - rb[k];
            se += d * d;
            if (ra[k] < lo) lo = ra[k];
            if (ra[k] > hi) hi = ra[k];
        }
        /* peak = the reference image's range */
        printf("restored_psnr %.2f dB\n", se > 0 ? 10.0 * log10((hi - lo) * (hi - lo) / (se / (double)npx)) : 999.0);
        free(ra); free(rb);
    }
    return 0;
}
