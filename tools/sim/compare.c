/* dhpsf-sim compare: depth error statistics and PSNR of a restored image. */
#include "sim.h"

typedef struct {
    double lo, hi; /* truth depth range of the band, mm */
    long n, nvalid, w1, w2;
    double sumsq, sum, worst;
} band_stat;

#define median_of tool_median

double pct(long a, long b)
{
    return b > 0 ? 100.0 * a / b : NAN;
}

static void compare_depth(const char *tpath, const char *dpath, long margin, double band_mm)
{
    float *T, *D;
    int tw, th, dw, dh;
    read_pfm1(tpath, &T, &tw, &th);
    read_pfm1(dpath, &D, &dw, &dh);
    if (tw != dw || th != dh)
        die("compare: %s is %dx%d but %s is %dx%d", dpath, dw, dh, tpath, tw, th);
    if (2 * margin >= tw || 2 * margin >= th)
        die("--margin %ld leaves nothing of a %dx%d image", margin, tw, th);

    /* Bands: the distinct truth depths when there are few (steps), else
     * fixed-width bins. */
    enum { MAXDISTINCT = 16 };
    float distinct[MAXDISTINCT];
    int nd = 0, few = 1;
    float tmin = INFINITY, tmax = -INFINITY;
    for (int y = (int)margin; y < th - margin; y++)
        for (int x = (int)margin; x < tw - margin; x++) {
            float t = T[(size_t)y * tw + x];
            if (!isfinite(t))
                continue;
            tmin = t < tmin ? t : tmin;
            tmax = t > tmax ? t : tmax;
            if (!few)
                continue;
            int k = 0;
            while (k < nd && distinct[k] != t)
                k++;
            if (k == nd) {
                if (nd == MAXDISTINCT)
                    few = 0;
                else
                    distinct[nd++] = t;
            }
        }
    if (!isfinite(tmin))
        die("compare: %s has no finite depth inside the margin", tpath);
    int nb;
    double b0 = 0.0;
    if (few) {
        qsort(distinct, (size_t)nd, sizeof(float), tool_cmp_float);
        nb = nd;
    } else {
        b0 = floor(tmin / band_mm) * band_mm;
        nb = (int)ceil((tmax - b0) / band_mm); /* the top depth joins the last bin */
        nb = nb < 1 ? 1 : nb;
        if (nb > 10000)
            die("compare: --band-mm %g gives too many bands", band_mm);
    }
    band_stat *bs = xcalloc((size_t)nb, sizeof(band_stat));
    for (int b = 0; b < nb; b++) {
        bs[b].lo = few ? distinct[b] : b0 + b * band_mm;
        bs[b].hi = few ? distinct[b] : b0 + (b + 1) * band_mm;
    }
    size_t cap = (size_t)tw * th;
    float *err = xmalloc(sizeof(float) * cap);
    int32_t *eb = xmalloc(sizeof(int32_t) * cap);
    size_t ne = 0;
    band_stat all;
    memset(&all, 0, sizeof all);
    for (int y = (int)margin; y < th - margin; y++)
        for (int x = (int)margin; x < tw - margin; x++) {
            size_t i = (size_t)y * tw + x;
            float t = T[i];
            if (!isfinite(t))
                continue;
            int b = 0;
            if (few)
                while (distinct[b] != t)
                    b++;
            else {
                b = (int)floor((t - b0) / band_mm);
                b = b < 0 ? 0 : b >= nb ? nb - 1 : b;
            }
            band_stat *s[2] = {&all, &bs[b]};
            float d = D[i];
            for (int k = 0; k < 2; k++) {
                s[k]->n++;
                if (!isfinite(d))
                    continue;
                double e = (double)d - t, a = fabs(e);
                s[k]->nvalid++;
                s[k]->w1 += a <= 1.0;
                s[k]->w2 += a <= 2.0;
                s[k]->sumsq += e * e;
                s[k]->sum += e;
                s[k]->worst = a > s[k]->worst ? a : s[k]->worst;
            }
            if (isfinite(d)) {
                err[ne] = (float)fabs((double)d - t);
                eb[ne++] = b;
            }
        }
    float *tmp = xmalloc(sizeof(float) * (ne ? ne : 1));
    memcpy(tmp, err, sizeof(float) * ne);
    double med = median_of(tmp, ne);

    printf("# depth: %s against truth %s, margin %ld px\n", dpath, tpath, margin);
    printf("# within_* are shares of the valid pixels; errors over valid pixels\n");
    printf("pixels %ld px\n", all.n);
    printf("valid %.2f %%\n", pct(all.nvalid, all.n));
    printf("within_1mm %.2f %%\n", pct(all.w1, all.nvalid));
    printf("within_2mm %.2f %%\n", pct(all.w2, all.nvalid));
    printf("rmse %.3f mm\n", all.nvalid ? sqrt(all.sumsq / all.nvalid) : NAN);
    printf("median_abs_error %.3f mm\n", med);
    printf("worst_abs_error %.3f mm\n", all.nvalid ? all.worst : NAN);
    printf("bias %.3f mm\n", all.nvalid ? all.sum / all.nvalid : NAN);
    printf("# by truth depth band (%s)\n", few ? "distinct depths" : "bins");
    printf("# band z_lo_mm z_hi_mm pixels valid_%% within_1mm_%% within_2mm_%% rmse_mm median_abs_mm bias_mm "
           "worst_mm\n");
    for (int b = 0; b < nb; b++) {
        size_t k = 0;
        for (size_t i = 0; i < ne; i++)
            if (eb[i] == b)
                tmp[k++] = err[i];
        const band_stat *s = &bs[b];
        if (s->n == 0)
            continue;
        printf("band %.1f %.1f %ld %.2f %.2f %.2f %.3f %.3f %.3f %.3f\n", s->lo, s->hi, s->n, pct(s->nvalid, s->n),
               pct(s->w1, s->nvalid), pct(s->w2, s->nvalid), s->nvalid ? sqrt(s->sumsq / s->nvalid) : NAN,
               median_of(tmp, k), s->nvalid ? s->sum / s->nvalid : NAN, s->nvalid ? s->worst : NAN);
    }
    free(tmp);
    free(err);
    free(eb);
    free(bs);
    free(T);
    free(D);
}

/* An image as doubles on the target's scale (channels interleaved): PGM/PPM
 * scaled by the maxval ratio, PFM as is. */
static double *load_on_scale(const char *path, int *w, int *h, int *ch, double target_max)
{
    size_t n;
    double *v;
    if (ends_with(path, ".pfm")) {
        float *f;
        char err[512];
        if (pfm_read(path, &f, w, h, ch, err, sizeof err) != 0)
            die("%s", err);
        n = (size_t)*w * *h * *ch;
        v = xmalloc(sizeof(double) * n);
        for (size_t i = 0; i < n; i++)
            v[i] = f[i];
        free(f);
        return v;
    }
    img_t img;
    read_pnm(path, &img);
    *w = img.width;
    *h = img.height;
    *ch = img.channels;
    n = (size_t)*w * *h * *ch;
    double s = target_max > 0 ? target_max / img.maxval : 1.0;
    v = xmalloc(sizeof(double) * n);
    for (size_t i = 0; i < n; i++)
        v[i] = (img.bytes == 1 ? ((const uint8_t *)img.data)[i] : ((const uint16_t *)img.data)[i]) * s;
    img_free(&img);
    return v;
}

static double psnr(const double *a, const double *ref, int w, int h, int ch, long margin, double peak)
{
    double se = 0.0;
    long n = 0;
    for (int y = (int)margin; y < h - margin; y++)
        for (int x = (int)margin; x < w - margin; x++)
            for (int c = 0; c < ch; c++) {
                size_t i = ((size_t)y * w + x) * ch + c;
                if (!isfinite(a[i]))
                    return NAN;
                double d = a[i] - ref[i];
                se += d * d;
                n++;
            }
    if (n == 0)
        return NAN;
    return se > 0.0 ? 10.0 * log10(peak * peak / (se / n)) : INFINITY;
}

/* PSNR of img against the target (same size and channels), over the image
 * less `margin` px on each side, peak = the target's full scale. */
double psnr_files(const char *img, const char *target, long margin)
{
    img_t tgt;
    read_pnm(target, &tgt);
    int w = tgt.width, h = tgt.height, ch = tgt.channels;
    double peak = tgt.maxval;
    img_free(&tgt);
    int aw, ah, ac, iw, ih, ic;
    double *A = load_on_scale(target, &aw, &ah, &ac, peak);
    double *I = load_on_scale(img, &iw, &ih, &ic, peak);
    if (iw != w || ih != h || ic != ch)
        die("%s is %dx%d x%d but %s is %dx%d x%d", img, iw, ih, ic, target, w, h, ch);
    if (2 * margin >= w || 2 * margin >= h)
        die("--margin %ld leaves nothing of a %dx%d image", margin, w, h);
    double v = psnr(I, A, w, h, ch, margin, peak);
    free(I);
    free(A);
    return v;
}

static void compare_psnr(const char *rpath, const char *apath, const char *cpath, long margin)
{
    img_t tgt;
    read_pnm(apath, &tgt);
    double peak = tgt.maxval;
    img_free(&tgt);
    printf("# PSNR against %s (peak %.0f), margin %ld px\n", apath, peak, margin);
    double pr = NAN, pc = NAN;
    if (rpath) {
        pr = psnr_files(rpath, apath, margin);
        printf("psnr_restored %.2f dB\n", pr);
    }
    if (cpath) {
        pc = psnr_files(cpath, apath, margin);
        printf("psnr_coded %.2f dB\n", pc);
    }
    if (rpath && cpath)
        printf("psnr_gain %.2f dB\n", pr - pc);
}

int cmd_compare(int argc, char **argv)
{
    const char *truth = NULL, *depth = NULL, *restored = NULL, *target = NULL, *coded = NULL;
    long margin = 0;
    double band_mm = 10.0;
    opt_table t = {.n = 0, .cmd = "compare"};
    opt_add(&t, "truth", OPT_STR, &truth, 0, 0);
    opt_add(&t, "depth", OPT_STR, &depth, 0, 0);
    opt_add(&t, "restored", OPT_STR, &restored, 0, 0);
    opt_add(&t, "target", OPT_STR, &target, 0, 0);
    opt_add(&t, "coded", OPT_STR, &coded, 0, 0);
    opt_add(&t, "margin", OPT_INT, &margin, 0, 100000);
    opt_add(&t, "band-mm", OPT_DBL, &band_mm, 1e-3, 1e6);
    opt_parse(&t, argc, argv, 2, NULL, 0);
    int did = 0;
    if (truth || depth) {
        if (!truth || !depth)
            die("compare: --truth and --depth go together");
        compare_depth(truth, depth, margin, band_mm);
        did = 1;
    }
    if (restored || target || coded) {
        if (!target || (!restored && !coded))
            die("compare: --target needs --restored and/or --coded");
        /* Restoration is least reliable within a tile of the border; crop 16 px unless told. */
        compare_psnr(restored, target, coded, opt_was_set(&t, "margin") ? margin : 16);
        did = 1;
    }
    if (!did)
        die("compare: give --truth T.pfm --depth D.pfm and/or --restored R.pgm --target A.pgm [--coded C.pgm]");
    return 0;
}
