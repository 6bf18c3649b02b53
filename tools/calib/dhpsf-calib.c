/* dhpsf-calib: calibration table from a focus stack of point-source images.
 *
 *   dhpsf-calib --stack STACK.csv --out CAL.txt [--tile N] [--rgb] [-v]
 *   dhpsf-calib --stack R.csv,G.csv,B.csv --out CAL.txt ...
 *
 * STACK.csv starts with the line "file,z_mm"; each further row names one
 * PGM/PPM (path relative to the CSV) and the source's distance. θ and p come
 * from dhpsf_estimate_tile, the estimator the processing itself runs, so the
 * table and the depth maps cannot disagree about conventions or biases.
 *
 * Per-colour tables ("channels 3", docs/algorithm.md §4): three stacks, one per
 * colour, on the same z list (R,G,B order; or the index CSV "channel,...,stack"
 * that dhpsf-sim stack --rgb writes), or one stack of PPMs with --rgb, whose
 * three planes are measured separately. The depth table is green's. */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dhpsf/dhpsf.h"
#include "imgio.h"
#include "outfile.h"
#include "toolutil.h"

#define PROG "dhpsf-calib"
#define CSV_MAX_BYTES (4u << 20)
#define ERRLEN 1024
#define PATHLEN 4096
/* Same as the processing's default threshold: a calibration point must be
 * at least as clear as a tile the processing would accept. */
#define MIN_CONF 6.0
#define RAD_PER_DEG (3.14159265358979323846 / 180.0)

typedef struct {
    char file[PATHLEN]; /* as written in the CSV */
    int line;
    float z;
} sample;

/* What one image plane gives. */
typedef struct {
    float theta, p, conf, sigma; /* theta raw in [0, 180) */
} meas;

/* One CSV of images. */
typedef struct {
    const char *csv;
    char dir[PATHLEN];
    sample *s;
    int n;
} stack;

static const char *const colour_name[3] = {"red", "green", "blue"};
static const char *const colour_tag[3] = {"R", "G", "B"};

/* The bootstrap estimator: a context that knows nothing of the optics. */
typedef struct {
    int m;
    dhpsf_calib cal;
    float z[2], theta[2], p[2];
    void *ws;
    dhpsf_ctx *ctx;
    float *tile;
    float plane_sigma;   /* > 0: the stack is of a textured plane, lobes of this sd (px) */
} probe;

#define fail(...) tool_report(PROG, __VA_ARGS__)

static void usage(FILE *f)
{
    fputs("usage: dhpsf-calib --stack STACK.csv --out CAL.txt [--tile N] [--rgb] [--plane --sigma S] [-v]\n"
          "       dhpsf-calib --stack R.csv,G.csv,B.csv --out CAL.txt [--tile N] [-v]\n"
          "  STACK.csv: header 'file,z_mm', then one row per point-source image (PGM or\n"
          "             PPM, 8/16 bit), path relative to the CSV's directory, z in mm;\n"
          "             of a PPM the green plane is measured\n"
          "  R.csv,G.csv,B.csv  one stack per colour, the same z values in each: a table\n"
          "             per colour ('channels 3'; depth from green). A PPM in the R stack\n"
          "             is measured in its red plane, and so on. STACK.csv may instead be\n"
          "             an index with header 'channel,...,stack' and rows R, G, B (what\n"
          "             dhpsf-sim stack --rgb writes as channels.csv)\n"
          "  --rgb      the stack's PPMs hold all three colours: measure each plane\n"
          "  --tile N   the tile, power of two 32..1024; default: 128 to find p, then the\n"
          "             tile the table suggests, so that theta(z) is measured with the\n"
          "             window the processing uses; p must stay below about N/5\n"
          "  --plane    the images are of a textured plane (a printed random pattern\n"
          "             moved along z), not of a point source: every tile of each image\n"
          "             is measured and their median taken; needs --sigma\n"
          "  --sigma S  the lobe's sd in px, which a texture cannot show (from the lens\n"
          "             design, or one point-source image); 0.2..64\n"
          "  -v         per-image measurements on stderr\n"
          "Prints per table the rotation, p, sigma and the residual of z(theta) in mm:\n"
          "of a straight line (the paper's linear model), of a cubic (the measurement\n"
          "noise) and of the table itself, leave-one-out (its interpolation error).\n",
          f);
}

/* ------------------------------------------------------------------ CSV */

static char *trim(char *s)
{
    char *e;
    while (isspace((unsigned char)*s))
        s++;
    e = s + strlen(s);
    while (e > s && isspace((unsigned char)e[-1]))
        *--e = '\0';
    return s;
}

/* The CSV readers' line loop: the next line at *cur that is neither blank
 * nor a '#' comment, trimmed and NUL-terminated; *lineno counts every line;
 * NULL at the end. A UTF-8 byte order mark (spreadsheet exports) before the
 * first line is harmless and skipped. */
static char *csv_next(char **cur, int *lineno)
{
    while (*cur != NULL) {
        char *line = *cur, *next = strchr(line, '\n');
        if (next != NULL)
            *next++ = '\0';
        *cur = next;
        if (++*lineno == 1 && strncmp(line, "\xef\xbb\xbf", 3) == 0)
            line += 3;
        line = trim(line);
        if (*line != '\0' && *line != '#')
            return line;
    }
    return NULL;
}

static int cmp_z(const void *a, const void *b)
{
    const sample *x = a, *y = b;
    if (x->z != y->z)
        return x->z < y->z ? -1 : 1;
    return x->line - y->line;
}

/* Reads the CSV into *out (malloc'd), sorted by z. 0 or -1 (reported). */
static int read_stack(const char *csv, sample **out, int *count)
{
    char err[ERRLEN];
    char *text, *line, *cur;
    size_t len;
    sample *s;
    int n = 0, lineno = 0, have_header = 0, i;

    if (tool_read_file(csv, CSV_MAX_BYTES, &text, &len, err, sizeof err) != 0) {
        fail("%s", err);
        return -1;
    }
    if (memchr(text, '\0', len) != NULL) {
        fail("%s: not a text file", csv);
        free(text);
        return -1;
    }
    s = calloc(DHPSF_CAL_MAX_SAMPLES, sizeof *s);
    if (s == NULL) {
        fail("out of memory");
        free(text);
        return -1;
    }
    cur = text;
    while ((line = csv_next(&cur, &lineno)) != NULL) {
        char *comma, *file, *zs;
        double z;
        comma = strrchr(line, ',');
        if (comma == NULL) {
            if (!have_header)
                fail("%s:%d: header must be 'file,z_mm'", csv, lineno);
            else
                fail("%s:%d: expected 'file,z_mm', got '%s'", csv, lineno, line);
            goto bad;
        }
        *comma = '\0';
        file = trim(line);
        zs = trim(comma + 1);
        if (!have_header) {
            if (strcmp(file, "file") != 0 || strcmp(zs, "z_mm") != 0) {
                fail("%s:%d: header must be 'file,z_mm'", csv, lineno);
                goto bad;
            }
            have_header = 1;
            continue;
        }
        if (*file == '\0') {
            fail("%s:%d: empty file name", csv, lineno);
            goto bad;
        }
        if (tool_parse_float(zs, 1e-6, 1e6, &z) != 0) {
            fail("%s:%d: z_mm '%s' is not a distance in (0, 1e6] mm", csv, lineno, zs);
            goto bad;
        }
        if (n == DHPSF_CAL_MAX_SAMPLES) {
            fail("%s:%d: more than %d images", csv, lineno, DHPSF_CAL_MAX_SAMPLES);
            goto bad;
        }
        if (strlen(file) >= PATHLEN) {
            fail("%s:%d: file name too long", csv, lineno);
            goto bad;
        }
        strcpy(s[n].file, file);
        s[n].line = lineno;
        s[n].z = (float)z;
        n++;
    }
    if (!have_header) {
        fail("%s: empty (expected the header 'file,z_mm')", csv);
        goto bad;
    }
    if (n < 2) {
        fail("%s: %d image%s; a calibration needs at least 2", csv, n, n == 1 ? "" : "s");
        goto bad;
    }
    qsort(s, (size_t)n, sizeof *s, cmp_z);
    for (i = 1; i < n; i++) {
        if (s[i].z == s[i - 1].z) {
            fail("%s:%d: z_mm %g already given on line %d", csv, s[i].line, s[i].z,
                 s[i - 1].line);
            goto bad;
        }
    }
    free(text);
    *out = s;
    *count = n;
    return 0;
bad:
    free(text);
    free(s);
    return -1;
}

/* -------------------------------------------------------- the estimator */

/* smooth <= 0: the bootstrap probe (smoothing 1 px, the widest annulus the
 * tile holds). Otherwise the probe the processing will run: its smoothing
 * and annulus (lo, hi), so the estimator's bias cancels between calibration
 * and measurement. */
static int probe_init(probe *pr, int m, float smooth, float lo, float hi)
{
    dhpsf_config cfg;
    size_t size;
    dhpsf_err e;
    void *ws = NULL;
    if (smooth <= 0.0f) {
        /* bootstrap; lo > 0: the stack's lower bound for p (stack_extent) */
        lo = lo > 2.0f ? lo : 2.0f;
        smooth = 1.0f;
        /* The annulus must cover any plausible p yet (radius 2p plus the
         * smoothing) stay inside the tile, as config validation demands. */
        hi = fminf((float)m / 5.0f, 0.49f * (0.5f * (float)m - 2.0f - 3.0f * smooth));
    }

    memset(pr, 0, sizeof *pr);
    pr->m = m;
    pr->z[0] = 1.0f;
    pr->z[1] = 2.0f;
    pr->theta[0] = 0.0f;
    pr->theta[1] = 1.0f;
    pr->p[0] = lo;
    pr->p[1] = hi;
    pr->cal.n = 2;
    pr->cal.z_mm = pr->z;
    pr->cal.theta_deg = pr->theta;
    pr->cal.p_px = pr->p;
    pr->cal.sigma_px = 1.5f;
    pr->cal.theta_min_deg = 0.0f;
    pr->cal.theta_max_deg = 1.0f;
    pr->cal.p_min_px = lo;
    pr->cal.p_max_px = hi;

    memset(&cfg, 0, sizeof cfg);
    cfg.width = m;
    cfg.planes = 1;
    cfg.depth_only = 1;
    cfg.tile_w = cfg.tile_h = m;
    cfg.q = 1;
    cfg.annulus_lo_px = lo;
    cfg.annulus_hi_px = hi;
    cfg.smooth_px = smooth;
    cfg.median = 1;
    cfg.conf_min = 1.0f;
    e = dhpsf_config_resolve(&cfg, &pr->cal);
    size = e == DHPSF_OK ? dhpsf_workspace_size(&cfg, &pr->cal) : 0;
    if (size == 0) {
        fail("tile %d: the estimator rejects this size: %s", m,
             dhpsf_strerror(e != DHPSF_OK ? e : DHPSF_ERR_ARG));
        return -1;
    }
    pr->tile = malloc((size_t)m * (size_t)m * sizeof *pr->tile);
    if (pr->tile == NULL || posix_memalign(&ws, DHPSF_WORKSPACE_ALIGN, size) != 0) {
        fail("out of memory");
        free(pr->tile);
        return -1;
    }
    pr->ws = ws;
    e = dhpsf_init(ws, size, &cfg, &pr->cal, &pr->ctx);
    if (e != DHPSF_OK) {
        fail("estimator init failed: %s", dhpsf_strerror(e));
        free(pr->tile);
        free(ws);
        return -1;
    }
    return 0;
}

static void probe_free(probe *pr)
{
    free(pr->ws);
    free(pr->tile);
}

/* ------------------------------------------------------- image analysis */

typedef struct {
    int w, h;
    float *v; /* background-subtracted samples */
    float noise;
} plane;

static unsigned sample_at(const img_t *img, size_t i)
{
    return img->bytes == 2 ? ((const uint16_t *)img->data)[i] : ((const unsigned char *)img->data)[i];
}

/* Median of a histogram with `total` counts. */
static unsigned hist_median(const unsigned *hist, unsigned bins, size_t total)
{
    size_t acc = 0;
    unsigned k;
    for (k = 0; k < bins; k++) {
        acc += hist[k];
        if (2 * acc >= total)
            return k;
    }
    return bins - 1;
}

/* Plane c of the image, background-subtracted. Background = median, noise
 * = 1.4826·MAD: both robust to the PSF itself, which covers few pixels.
 * Integer samples make histograms exact and O(n). */
static int make_plane(const img_t *img, int c, plane *pl)
{
    size_t n = (size_t)img->width * (size_t)img->height, i;
    int ch = img->channels;
    unsigned bins = (unsigned)img->maxval + 1, med, mad;
    unsigned *hist = calloc(bins, sizeof *hist);
    pl->v = malloc(n * sizeof *pl->v);
    if (hist == NULL || pl->v == NULL) {
        free(hist);
        free(pl->v);
        pl->v = NULL;
        return -1;
    }
    for (i = 0; i < n; i++)
        hist[sample_at(img, i * (size_t)ch + (size_t)c)]++;
    med = hist_median(hist, bins, n);
    memset(hist, 0, bins * sizeof *hist);
    for (i = 0; i < n; i++) {
        unsigned s = sample_at(img, i * (size_t)ch + (size_t)c);
        hist[s > med ? s - med : med - s]++;
        pl->v[i] = (float)s - (float)med;
    }
    mad = hist_median(hist, bins, n);
    free(hist);
    pl->w = img->width;
    pl->h = img->height;
    pl->noise = 1.4826f * (float)mad;
    return 0;
}

/* Start: the brightest 5×5 block (one lobe); then centroids of the
 * thresholded excess in a window that holds both lobes, which walk to the
 * midpoint of the pair: the PSF centre. */
static int find_centre(const plane *pl, int m, float *cx, float *cy)
{
    size_t n = (size_t)pl->w * (size_t)pl->h, k;
    float *h5 = malloc(n * sizeof *h5);
    double best = -1e300, x, y;
    float peak = 0, thr;
    int bx = 0, by = 0, i, j, it;
    if (h5 == NULL)
        return -1;
    for (k = 0; k < n; k++)
        peak = fmaxf(peak, pl->v[k]);
    /* 5×5 block sums, separably: horizontal 5-sums, then vertical. */
    for (i = 0; i < pl->h; i++)
        for (j = 0; j < pl->w; j++) {
            float sum = 0;
            int b;
            for (b = j - 2; b <= j + 2; b++)
                if (b >= 0 && b < pl->w)
                    sum += pl->v[(size_t)i * (size_t)pl->w + (size_t)b];
            h5[(size_t)i * (size_t)pl->w + (size_t)j] = sum;
        }
    for (i = 0; i < pl->h; i++)
        for (j = 0; j < pl->w; j++) {
            double sum = 0;
            int a;
            for (a = i - 2; a <= i + 2; a++)
                if (a >= 0 && a < pl->h)
                    sum += h5[(size_t)a * (size_t)pl->w + (size_t)j];
            if (sum > best) {
                best = sum;
                bx = j;
                by = i;
            }
        }
    free(h5);
    if (!(peak > 0.0f))
        return -1;
    thr = fmaxf(5.0f * pl->noise, 0.02f * peak);
    x = bx;
    y = by;
    for (it = 0; it < 8; it++) {
        double sw = 0, sx = 0, sy = 0, r = 0.5 * m;
        int i0 = (int)floor(y - r), i1 = (int)ceil(y + r), j0 = (int)floor(x - r), j1 = (int)ceil(x + r);
        for (i = i0 < 0 ? 0 : i0; i <= i1 && i < pl->h; i++) {
            for (j = j0 < 0 ? 0 : j0; j <= j1 && j < pl->w; j++) {
                float v = pl->v[(size_t)i * (size_t)pl->w + (size_t)j] - thr;
                if (v > 0.0f && (i - y) * (i - y) + (j - x) * (j - x) <= r * r) {
                    sw += v;
                    sx += v * j;
                    sy += v * i;
                }
            }
        }
        if (!(sw > 0))
            return -1;
        x = sx / sw;
        y = sy / sw;
    }
    *cx = (float)x;
    *cy = (float)y;
    return 0;
}

/* E[ρ²] of a 2-D Gaussian of sd s restricted to ρ < r. */
static double trunc_m2(double s, double r)
{
    double a = r * r / (2 * s * s);
    if (a > 700)
        return 2 * s * s;
    return 2 * s * s * (1 - a * exp(-a) / -expm1(-a));
}

/* Lobe sd from the second moment inside radius r around (x, y), after
 * re-centring there; corrected for the cut at r. NaN when unmeasurable. */
static float lobe_sigma(const plane *pl, double x, double y, double r)
{
    double sw = 0, s2 = 0, lo = 0.05, hi = 64;
    int it, i, j;
    for (it = 0; it < 3; it++) {
        double sx = 0, sy = 0;
        sw = s2 = 0;
        for (i = (int)floor(y - r); i <= (int)ceil(y + r); i++) {
            for (j = (int)floor(x - r); j <= (int)ceil(x + r); j++) {
                double d2 = (i - y) * (i - y) + (j - x) * (j - x), v;
                if (i < 0 || j < 0 || i >= pl->h || j >= pl->w || d2 > r * r)
                    continue;
                v = pl->v[(size_t)i * (size_t)pl->w + (size_t)j];
                sw += v;
                sx += v * j;
                sy += v * i;
                s2 += v * d2;
            }
        }
        if (!(sw > 0))
            return NAN;
        if (it < 2) {
            x = sx / sw;
            y = sy / sw;
        }
    }
    s2 /= sw;
    if (!(s2 > 0) || s2 >= trunc_m2(hi, r))
        return NAN;
    for (it = 0; it < 60; it++) {
        double mid = 0.5 * (lo + hi);
        if (trunc_m2(mid, r) < s2)
            lo = mid;
        else
            hi = mid;
    }
    return (float)(0.5 * (lo + hi));
}

/* θ, p, confidence and σ of one plane of an image. 0 or -1 (reported).
 * `what` names the image (and plane) in messages. */
static int measure_plane(probe *pr, const img_t *img, int c, const char *what, const sample *s, meas *out,
                         int verbose)
{
    plane pl;
    dhpsf_tile t;
    dhpsf_err e;
    float cx, cy, s1, s2;
    int m = pr->m, i, j, x0, y0, rc = -1;
    double co, sn, r;

    memset(&pl, 0, sizeof pl);
    if (make_plane(img, c, &pl) != 0) {
        fail("%s: out of memory", what);
        goto out;
    }
    if (find_centre(&pl, m, &cx, &cy) != 0) {
        fail("%s: no point source found (image is flat)", what);
        goto out;
    }
    /* Outside the image the tile is background, i.e. 0 after subtraction. */
    x0 = (int)lrintf(cx) - m / 2;
    y0 = (int)lrintf(cy) - m / 2;
    for (i = 0; i < m; i++) {
        for (j = 0; j < m; j++) {
            int y = y0 + i, x = x0 + j;
            pr->tile[(size_t)i * (size_t)m + (size_t)j] =
                (y >= 0 && y < pl.h && x >= 0 && x < pl.w) ? pl.v[(size_t)y * (size_t)pl.w + (size_t)x] : 0.0f;
        }
    }
    e = dhpsf_estimate_tile(pr->ctx, pr->tile, (size_t)m, &t);
    if (e != DHPSF_OK) {
        fail("%s: estimator failed: %s", what, dhpsf_strerror(e));
        goto out;
    }
    /* A weak peak is noise or a lobe pair the tile cannot hold (p beyond
     * the annulus): either would poison the table, so refuse it. */
    if (!isfinite(t.theta_deg) || !isfinite(t.p_px) || !(t.conf >= MIN_CONF)) {
        fail("%s: no clear lobe pair in the %dx%d tile at (%.0f, %.0f) (confidence %.1f < %g);"
             " if the lobes are far apart use a larger --tile",
             what, m, m, cx, cy, t.conf, MIN_CONF);
        goto out;
    }
    out->theta = t.theta_deg;
    out->p = t.p_px;
    out->conf = t.conf;
    co = cos(t.theta_deg * RAD_PER_DEG);
    sn = sin(t.theta_deg * RAD_PER_DEG);
    r = fmax(0.5 * t.p_px, 2.0);
    s1 = lobe_sigma(&pl, cx + t.p_px * co, cy + t.p_px * sn, r);
    s2 = lobe_sigma(&pl, cx - t.p_px * co, cy - t.p_px * sn, r);
    out->sigma = isfinite(s1) && isfinite(s2) ? sqrtf(0.5f * (s1 * s1 + s2 * s2)) : (isfinite(s1) ? s1 : s2);
    if (t.p_px > 0.95f * pr->p[1] || t.p_px < 1.05f * pr->p[0])
        fprintf(stderr, PROG ": warning: %s: p = %.2f px is at the edge of what a %d tile measures%s\n", what,
                t.p_px, m, t.p_px > 0.95f * pr->p[1] ? "; use a larger --tile" : "");
    if (verbose)
        fprintf(stderr, PROG ": %s: z %g mm, centre (%.1f, %.1f), theta %.2f deg, p %.2f px, "
                "sigma %.2f px, confidence %.1f\n", what, s->z, cx, cy, out->theta, out->p, out->sigma, out->conf);
    rc = 0;
out:
    free(pl.v);
    return rc;
}

/* Orientation difference a − b folded into [-90, 90) degrees. */
static float fold90(float d)
{
    while (d >= 90.0f) d -= 180.0f;
    while (d < -90.0f) d += 180.0f;
    return d;
}

/* A textured plane at one z: every tile of the image (step M/2, windows
 * inside the image) through the same estimator as the point sources; the
 * tiles whose peak is clear vote, θ as the median of orientations around
 * their circular mean (θ is an orientation: mod 180°), p as the median. At
 * least an eighth of the tiles, and 3, must have a clear peak. */
static int measure_textured(probe *pr, const img_t *img, int c, const char *what, const sample *s, meas *out,
                            int verbose)
{
    plane pl;
    dhpsf_tile t;
    const int m = pr->m, step = m / 2;
    float *th = NULL, *pv = NULL, *cv = NULL;
    int nx, ny, n = 0, total = 0, i, j, x0, y0, rc = -1;
    double cs = 0.0, sn = 0.0;
    float ref;

    memset(&pl, 0, sizeof pl);
    if (make_plane(img, c, &pl) != 0) {
        fail("%s: out of memory", what);
        goto out;
    }
    if (pl.w < m || pl.h < m) {
        fail("%s: a %dx%d image holds no %dx%d tile", what, pl.w, pl.h, m, m);
        goto out;
    }
    nx = (pl.w - m) / step + 1;
    ny = (pl.h - m) / step + 1;
    th = malloc((size_t)nx * (size_t)ny * sizeof *th);
    pv = malloc((size_t)nx * (size_t)ny * sizeof *pv);
    cv = malloc((size_t)nx * (size_t)ny * sizeof *cv);
    if (!th || !pv || !cv) {
        fail("%s: out of memory", what);
        goto out;
    }
    for (y0 = 0; y0 + m <= pl.h; y0 += step)
        for (x0 = 0; x0 + m <= pl.w; x0 += step) {
            for (i = 0; i < m; i++)
                for (j = 0; j < m; j++)
                    pr->tile[(size_t)i * (size_t)m + (size_t)j] = pl.v[(size_t)(y0 + i) * (size_t)pl.w + (size_t)(x0 + j)];
            total++;
            if (dhpsf_estimate_tile(pr->ctx, pr->tile, (size_t)m, &t) != DHPSF_OK) continue;
            if (!isfinite(t.theta_deg) || !isfinite(t.p_px) || !(t.conf >= MIN_CONF)) continue;
            th[n] = t.theta_deg;
            pv[n] = t.p_px;
            cv[n] = t.conf;
            cs += t.conf * cos(2.0 * t.theta_deg * RAD_PER_DEG);
            sn += t.conf * sin(2.0 * t.theta_deg * RAD_PER_DEG);
            n++;
        }
    if (n < 3 || 8 * n < total) {
        fail("%s: no clear lobe pair in the texture: %d of %d %dx%d tiles have a peak of confidence >= %g"
             " (too little texture, or p beyond what the tile measures: use a larger --tile)",
             what, n, total, m, m, MIN_CONF);
        goto out;
    }
    ref = (float)(0.5 * atan2(sn, cs) / RAD_PER_DEG);
    for (i = 0; i < n; i++) th[i] = fold90(th[i] - ref);
    qsort(th, (size_t)n, sizeof *th, tool_cmp_float);
    qsort(pv, (size_t)n, sizeof *pv, tool_cmp_float);
    qsort(cv, (size_t)n, sizeof *cv, tool_cmp_float);
    out->theta = ref + th[n / 2];
    while (out->theta < 0.0f) out->theta += 180.0f;
    while (out->theta >= 180.0f) out->theta -= 180.0f;
    out->p = pv[n / 2];
    out->conf = cv[n / 2];
    out->sigma = pr->plane_sigma;
    if (verbose)
        fprintf(stderr, PROG ": %s: z %g mm, %d of %d tiles, theta %.2f deg (spread %.2f), p %.2f px, "
                "confidence %.1f\n", what, s->z, n, total, out->theta, th[(3 * n) / 4] - th[n / 4], out->p, out->conf);
    rc = 0;
out:
    free(th);
    free(pv);
    free(cv);
    free(pl.v);
    return rc;
}

enum { PLANE_DEFAULT = -1, PLANE_ALL = 3 };

/* Measures the image of s: which = PLANE_DEFAULT (grey, or green of a PPM)
 * into out[0]; PLANE_ALL (the three planes of a PPM) into out[0..2]; or
 * colour 0..2 (that plane of a PPM, the only one of a PGM) into out[0]. */
static int measure(probe *pr, const stack *st, const sample *s, int which, meas *out, int verbose)
{
    char path[PATHLEN], err[ERRLEN], what[PATHLEN + 64];
    img_t img;
    int first, count, k, rc = 0;

    if (tool_path_join(path, sizeof path, st->dir, s->file) != 0) {
        fail("%s:%d: path too long", st->csv, s->line);
        return -1;
    }
    if (img_read_pnm(path, &img, err, sizeof err) != 0) {
        fail("%s:%d: %s", st->csv, s->line, err);
        return -1;
    }
    if (which == PLANE_ALL && img.channels != 3) {
        fail("%s:%d: %s: --rgb needs colour (PPM) images, this one has 1 plane", st->csv, s->line, path);
        img_free(&img);
        return -1;
    }
    if (which == PLANE_ALL) {
        first = 0;
        count = 3;
    } else {
        first = img.channels != 3 ? 0 : which == PLANE_DEFAULT ? 1 : which;  /* colour: green, as the processing */
        count = 1;
    }
    for (k = 0; k < count && rc == 0; k++) {
        if (img.channels == 3)
            snprintf(what, sizeof what, "%s:%d: %s (%s plane)", st->csv, s->line, path, colour_name[first + k]);
        else
            snprintf(what, sizeof what, "%s:%d: %s", st->csv, s->line, path);
        rc = pr->plane_sigma > 0.0f ? measure_textured(pr, &img, first + k, what, s, &out[k], verbose)
                                    : measure_plane(pr, &img, first + k, what, s, &out[k], verbose);
    }
    img_free(&img);
    return rc;
}

/* The median over the stack of the RMS radius of each PSF's bright part
 * (>= 0.1 of its peak) around its centre, px; NaN if none. Two lobes at ±p
 * of width σ give sqrt(p² + σ²) ≥ p, so half of it is a lower bound for p
 * that lies above a single lobe's own structure (rings, a zero order),
 * which otherwise can outrank the pair at the smallest lags. */
static float stack_extent(const stack *st, int m)
{
    float *r = malloc((size_t)st->n * sizeof *r), med = NAN;
    int i, nr = 0;
    if (!r)
        return NAN;
    for (i = 0; i < st->n; i++) {
        char path[PATHLEN], err[ERRLEN];
        img_t img;
        plane pl;
        float cx, cy, peak = 0.0f;
        double sw = 0.0, sr = 0.0;
        size_t k;
        int x, y;
        if (tool_path_join(path, sizeof path, st->dir, st->s[i].file) != 0 ||
            img_read_pnm(path, &img, err, sizeof err) != 0)
            continue;
        memset(&pl, 0, sizeof pl);
        if (make_plane(&img, img.channels == 3 ? 1 : 0, &pl) == 0 && find_centre(&pl, m, &cx, &cy) == 0) {
            for (k = 0; k < (size_t)pl.w * (size_t)pl.h; k++)
                peak = fmaxf(peak, pl.v[k]);
            for (y = 0; y < pl.h; y++)
                for (x = 0; x < pl.w; x++) {
                    float v = pl.v[(size_t)y * (size_t)pl.w + (size_t)x];
                    if (v >= 0.1f * peak) {
                        sw += v;
                        sr += v * ((x - cx) * (x - cx) + (y - cy) * (y - cy));
                    }
                }
            if (sw > 0.0)
                r[nr++] = (float)sqrt(sr / sw);
        }
        free(pl.v);
        img_free(&img);
    }
    if (nr > 0) {
        qsort(r, (size_t)nr, sizeof *r, tool_cmp_float);
        med = r[nr / 2];
    }
    free(r);
    return med;
}

/* ---------------------------------------------------------- the table */

/* Unwraps θ over z so that each step is the short way round, then
 * requires one direction of rotation throughout. `tag` names the table in
 * messages ("" for a single table). */
/* Every image of the stack(s) through the probe. 0 ok, 1 on the first failure (reported). */
static int measure_all(probe *pr, const stack *st, int nch, int rgb, meas *const *m, int verbose)
{
    int i, c, rc = 0;
    for (i = 0; i < st[0].n && rc == 0; i++) {
        if (nch == 1) {
            rc = measure(pr, &st[0], &st[0].s[i], PLANE_DEFAULT, &m[0][i], verbose);
        } else if (rgb) {
            meas three[3];
            rc = measure(pr, &st[0], &st[0].s[i], PLANE_ALL, three, verbose);
            for (c = 0; c < 3; c++)
                m[c][i] = three[c];
        } else {
            for (c = 0; c < 3 && rc == 0; c++)
                rc = measure(pr, &st[c], &st[c].s[i], c, &m[c][i], verbose);
        }
        rc = rc != 0;
    }
    return rc;
}

static int unwrap(const stack *st, const meas *m, int n, const char *tag, float *theta)
{
    const sample *s = st->s;
    int i, dir = 0;
    theta[0] = m[0].theta;
    for (i = 1; i < n; i++) {
        float d = m[i].theta - m[i - 1].theta;
        while (d > 90.0f)
            d -= 180.0f;
        while (d <= -90.0f)
            d += 180.0f;
        if (d == 0.0f || (dir != 0 && (d > 0) != (dir > 0))) {
            fail("%s:%d: %s (z %g mm)%s: theta %.2f deg after %.2f deg at z %g mm breaks the "
                 "monotone rotation",
                 st->csv, s[i].line, s[i].file, s[i].z, tag, m[i].theta, m[i - 1].theta, s[i - 1].z);
            return -1;
        }
        dir = d > 0 ? 1 : -1;
        theta[i] = theta[i - 1] + d;
    }
    if (!(fabsf(theta[n - 1] - theta[0]) < 180.0f)) {
        fail("%s%s: theta turns %.1f deg over %g..%g mm; 180 deg or more is ambiguous, narrow the "
             "z range",
             st->csv, tag, fabsf(theta[n - 1] - theta[0]), s[0].z, s[n - 1].z);
        return -1;
    }
    return 0;
}

static int suggested_tile(float p_max)
{
    int t = 64;
    while (t < 512 && (float)t < 16.0f * p_max)
        t *= 2;
    return t;
}

/* Least-squares polynomial z = Σ c_k u^k (degree deg, u = θ normalised to
 * [-1, 1]) through the samples; RMS and max |residual|. 0, or -1 when the
 * normal equations are singular. */
static int poly_residual(const float *theta, const float *z, int n, int deg, double *rms, double *mx)
{
    double a[4][5], t0 = theta[0], t1 = theta[n - 1], mid = 0.5 * (t0 + t1), half = 0.5 * fabs(t1 - t0);
    double ss = 0, worst = 0;
    int i, j, k, r, m = deg + 1;
    if (!(half > 0))
        return -1;
    memset(a, 0, sizeof a);
    for (i = 0; i < n; i++) {
        double u = (theta[i] - mid) / half, pw[8];
        pw[0] = 1;
        for (k = 1; k < 2 * m; k++)
            pw[k] = pw[k - 1] * u;
        for (j = 0; j < m; j++) {
            for (k = 0; k < m; k++)
                a[j][k] += pw[j + k];
            a[j][m] += pw[j] * z[i];
        }
    }
    /* Gauss-Jordan with partial pivoting on the (m × m+1) system */
    for (j = 0; j < m; j++) {
        int piv = j;
        for (r = j + 1; r < m; r++)
            if (fabs(a[r][j]) > fabs(a[piv][j]))
                piv = r;
        if (!(fabs(a[piv][j]) > 1e-12 * n))
            return -1;
        for (k = 0; k <= m; k++) {
            double t = a[j][k];
            a[j][k] = a[piv][k];
            a[piv][k] = t;
        }
        for (r = 0; r < m; r++) {
            double f;
            if (r == j)
                continue;
            f = a[r][j] / a[j][j];
            for (k = j; k <= m; k++)
                a[r][k] -= f * a[j][k];
        }
    }
    for (i = 0; i < n; i++) {
        double u = (theta[i] - mid) / half, v = 0, pw = 1, res;
        for (k = 0; k < m; k++) {
            v += a[k][m] / a[k][k] * pw;
            pw *= u;
        }
        res = z[i] - v;
        ss += res * res;
        worst = fmax(worst, fabs(res));
    }
    *rms = sqrt(ss / n);
    *mx = worst;
    return 0;
}

/* How well z(θ) is described: a straight line (the paper's linear model),
 * a cubic (what is left is measurement noise), and the table itself, each
 * inner sample predicted from its neighbours by the linear interpolation
 * dhpsf_calib_z does (leave-one-out: the table's error between samples is
 * about a quarter of this, at half the spacing). Residuals in mm. */
static void report_fit(const char *tag, const float *theta, const float *z, int n)
{
    double mt = 0, mz = 0, stt = 0, stz = 0, szz = 0, ss = 0, mx = 0, a, b, rms3, max3, lss = 0, lmx = 0;
    int i, nl = 0;
    for (i = 0; i < n; i++) {
        mt += theta[i];
        mz += z[i];
    }
    mt /= n;
    mz /= n;
    for (i = 0; i < n; i++) {
        stt += (theta[i] - mt) * (theta[i] - mt);
        stz += (theta[i] - mt) * (z[i] - mz);
        szz += (z[i] - mz) * (z[i] - mz);
    }
    b = stz / stt;
    a = mz - b * mt;
    for (i = 0; i < n; i++) {
        double res = z[i] - (a + b * theta[i]);
        ss += res * res;
        mx = fmax(mx, fabs(res));
    }
    printf("%sz(theta) as a straight line (%.4f mm/deg): RMS %.3f mm, max %.3f mm, R^2 %.6f\n", tag, b,
           sqrt(ss / n), mx, szz > 0 ? 1.0 - ss / szz : 1.0);
    for (i = 1; i + 1 < n; i++) {
        double f = (theta[i] - theta[i - 1]) / (theta[i + 1] - theta[i - 1]);
        double res = z[i] - (z[i - 1] + f * (z[i + 1] - z[i - 1]));
        lss += res * res;
        lmx = fmax(lmx, fabs(res));
        nl++;
    }
    printf("%sz(theta) fit residual: ", tag);
    if (n >= 6 && poly_residual(theta, z, n, 3, &rms3, &max3) == 0)
        printf("cubic RMS %.3f mm, max %.3f mm; ", rms3, max3);
    else
        printf("cubic n/a (fewer than 6 samples); ");
    if (nl > 0)
        printf("table leave-one-out RMS %.3f mm, max %.3f mm\n", sqrt(lss / nl), lmx);
    else
        printf("table leave-one-out n/a (2 samples)\n");
}

static int write_text(const char *path, const char *text, size_t len)
{
    char err[4200];
    if (outfile_write_all(path, text, len, 0, err, sizeof err) != 0) {
        fail("%s", err);
        return -1;
    }
    return 0;
}

/* Median of the finite σ of one table; NaN when none. */
static float median_sigma(const meas *m, int n, float *scratch, int *count)
{
    int i, ns = 0;
    for (i = 0; i < n; i++)
        if (isfinite(m[i].sigma))
            scratch[ns++] = m[i].sigma;
    *count = ns;
    if (ns == 0)
        return NAN;
    return (float)tool_median(scratch, (size_t)ns);
}

/* nch = 1: m[0] is the table. nch = 3: m[c] is colour c's, measured in the
 * images of st[c] (all the same stack with --rgb). */
static int build_and_write(const stack *st, int nch, meas *const *m, const char *out, int tile)
{
    const int n = st[0].n, g = nch == 3 ? 1 : 0;
    float *z = malloc((size_t)n * sizeof *z), *sig = malloc((size_t)n * sizeof *sig);
    float *th[3] = {NULL, NULL, NULL}, *p[3] = {NULL, NULL, NULL}, sigma[3];
    int nsig[3];
    char *text = NULL, tag[3][8];
    dhpsf_calib cal;
    dhpsf_config cfg;
    dhpsf_err e;
    size_t cap = 4096 + 200 * (size_t)n;
    int i, c, rc = -1, len;
    float pmax_all = 0;

    if (!z || !sig || !(text = malloc(cap)))
        goto oom;
    for (c = 0; c < nch; c++)
        if (!(th[c] = malloc((size_t)n * sizeof(float))) || !(p[c] = malloc((size_t)n * sizeof(float))))
            goto oom;
    for (c = 0; c < nch; c++) {
        if (nch == 3)
            snprintf(tag[c], sizeof tag[c], " [%s]", colour_tag[c]);
        else
            tag[c][0] = '\0';
        if (unwrap(&st[c], m[c], n, tag[c], th[c]) != 0)
            goto out;
        for (i = 0; i < n; i++) {
            p[c][i] = m[c][i].p;
            pmax_all = fmaxf(pmax_all, p[c][i]);
        }
        sigma[c] = median_sigma(m[c], n, sig, &nsig[c]);
    }
    if (nch == 3) {
        for (c = 0; c < 3; c += 2) {
            /* every colour turns the same way as green ... */
            if ((th[c][n - 1] > th[c][0]) != (th[g][n - 1] > th[g][0])) {
                fail("%s: the %s lobe pair turns the other way from the green one (%+.1f vs %+.1f deg)",
                     st[c].csv, colour_name[c], th[c][n - 1] - th[c][0], th[g][n - 1] - th[g][0]);
                goto out;
            }
            /* ... and its unwrapped θ starts on green's branch (±90°), so the
             * table reads as the small offset between colours it is */
            {
                float k = roundf((th[g][0] - th[c][0]) / 180.0f);
                for (i = 0; i < n; i++)
                    th[c][i] += 180.0f * k;
            }
        }
    }
    if (!isfinite(sigma[g])) {
        fail("%s: the lobe width could not be measured in any image", st[g].csv);
        goto out;
    }
    memset(&cal, 0, sizeof cal);
    for (i = 0; i < n; i++)
        z[i] = st[0].s[i].z;
    cal.p_min_px = cal.p_max_px = p[g][0];
    for (i = 0; i < n; i++) {
        cal.p_min_px = fminf(cal.p_min_px, p[g][i]);
        cal.p_max_px = fmaxf(cal.p_max_px, p[g][i]);
    }
    cal.n = n;
    cal.z_mm = z;
    cal.theta_deg = th[g];
    cal.p_px = p[g];
    cal.sigma_px = sigma[g];
    cal.theta_min_deg = fminf(th[g][0], th[g][n - 1]);
    cal.theta_max_deg = fmaxf(th[g][0], th[g][n - 1]);
    /* the tile the table was measured with (main: the one suggested_tile
     * gives for every colour's p, unless --tile said another), so that the
     * processing's window is the calibration's: θ(z) measured with another
     * window size moves by 1.7–3°, over a millimetre */
    cal.tile = tile;
    (void)pmax_all;
    cal.q = 4;
    cal.annulus_lo_px = 0.85f * cal.p_min_px;
    cal.annulus_hi_px = 1.15f * cal.p_max_px;
    cal.smooth_px = fmaxf(0.5f, 0.75f * cal.sigma_px);
    cal.wiener_snr = 0.0f;    /* none: the processing measures the noise per tile */
    cal.conf_min = 0.0f;      /* none: the library's default (docs/accuracy.md) */
    cal.channels = nch == 3 ? 3 : 1;
    if (nch == 3)
        for (c = 0; c < 3; c++) {
            cal.theta_ch[c] = th[c];
            cal.p_ch[c] = p[c];
        }
    len = dhpsf_calib_format(&cal, text, cap);
    if (len < 0) {
        fail("%s: the measured table is not a valid calibration: %s", st[0].csv, dhpsf_strerror(len));
        goto out;
    }
    if (write_text(out, text, (size_t)len) != 0)
        goto out;

    printf("%d images%s, z %g .. %g mm\n", n, nch == 3 ? " per colour" : "", z[0], z[n - 1]);
    for (c = 0; c < nch; c++) {
        float plo = p[c][0], phi = p[c][0];
        for (i = 0; i < n; i++) {
            plo = fminf(plo, p[c][i]);
            phi = fmaxf(phi, p[c][i]);
        }
        if (nch == 3)
            snprintf(tag[c], sizeof tag[c], "%s: ", colour_tag[c]);
        printf("%srotation %.1f deg over %g mm (theta %.1f .. %.1f deg unwrapped)\n", tag[c],
               th[c][n - 1] - th[c][0], z[n - 1] - z[0], th[c][0], th[c][n - 1]);
        printf("%sp %.2f .. %.2f px, sigma %.2f px (median of %d)\n", tag[c], plo, phi, sigma[c], nsig[c]);
        report_fit(tag[c], th[c], z, n);
    }
    printf("wrote %s (%s; suggests tile %d, annulus %.2f .. %.2f px, smooth %.2f px)\n", out,
           nch == 3 ? "channels 3, depth table = green" : "one table", cal.tile, cal.annulus_lo_px,
           cal.annulus_hi_px, cal.smooth_px);
    /* The suggestions must work as they stand, or the user should know now. */
    memset(&cfg, 0, sizeof cfg);
    cfg.width = cal.tile;
    e = dhpsf_config_resolve(&cfg, &cal);
    if (e != DHPSF_OK)
        fprintf(stderr, PROG ": warning: the suggested parameters do not resolve (%s); "
                "pass --tile/--annulus to dhpsf\n", dhpsf_strerror(e));
    rc = 0;
    goto out;
oom:
    fail("out of memory");
out:
    free(z);
    free(sig);
    for (c = 0; c < 3; c++) {
        free(th[c]);
        free(p[c]);
    }
    free(text);
    return rc;
}

/* ----------------------------------------------------------------- main */

/* If csv is an index of per-colour stacks (header "channel,...,stack", rows
 * R, G, B in any order, stack paths relative to the index), its three paths
 * go to paths[0..2] in R, G, B order: 1. Not an index: 0. Error: -1. */
static int read_index(const char *csv, char paths[3][PATHLEN])
{
    char err[ERRLEN], dir[PATHLEN], *text, *line, *cur;
    size_t len;
    int lineno = 0, have_header = 0, col_ch = -1, col_st = -1, got[3] = {0, 0, 0}, c;
    if (tool_read_file(csv, CSV_MAX_BYTES, &text, &len, err, sizeof err) != 0) {
        fail("%s", err);
        return -1;
    }
    tool_dirname(dir, sizeof dir, csv);
    cur = text;
    while ((line = csv_next(&cur, &lineno)) != NULL) {
        char *f[8], *q;
        int nf = 0;
        for (q = line; nf < 8;) {
            char *comma = strchr(q, ',');
            if (comma)
                *comma = '\0';
            f[nf++] = trim(q);
            if (!comma)
                break;
            q = comma + 1;
        }
        if (!have_header) {
            int k;
            if (strcmp(f[0], "channel") != 0) {
                free(text);
                return 0; /* an ordinary stack */
            }
            for (k = 0; k < nf; k++) {
                if (strcmp(f[k], "channel") == 0)
                    col_ch = k;
                else if (strcmp(f[k], "stack") == 0)
                    col_st = k;
            }
            if (col_st < 0) {
                fail("%s:%d: a colour index needs a 'stack' column", csv, lineno);
                goto bad;
            }
            have_header = 1;
            continue;
        }
        if (col_ch >= nf || col_st >= nf) {
            fail("%s:%d: expected the columns of the header", csv, lineno);
            goto bad;
        }
        for (c = 0; c < 3; c++)
            if (strcmp(f[col_ch], colour_tag[c]) == 0)
                break;
        if (c == 3 || got[c]) {
            fail("%s:%d: channel '%s': expected each of R, G, B once", csv, lineno, f[col_ch]);
            goto bad;
        }
        if (tool_path_join(paths[c], PATHLEN, dir, f[col_st]) != 0) {
            fail("%s:%d: path too long", csv, lineno);
            goto bad;
        }
        got[c] = 1;
    }
    if (!have_header) {
        free(text);
        return 0; /* no line at all: the stack reader says the file is empty */
    }
    if (!got[0] || !got[1] || !got[2]) {
        fail("%s: a colour index needs the rows R, G and B", csv);
        goto bad;
    }
    free(text);
    return 1;
bad:
    free(text);
    return -1;
}

/* "A,B,C" -> three paths; 0, or -1 (reported) for another count. */
static int split_stacks(const char *arg, char paths[3][PATHLEN])
{
    const char *p = arg;
    int k;
    for (k = 0; k < 3; k++) {
        const char *e = strchr(p, ',');
        size_t l = e ? (size_t)(e - p) : strlen(p);
        if ((k < 2) != (e != NULL) || l == 0 || l >= PATHLEN) {
            fail("--stack '%s': expected one CSV or three, R,G,B, separated by commas", arg);
            return -1;
        }
        memcpy(paths[k], p, l);
        paths[k][l] = '\0';
        p = e ? e + 1 : p + l;
    }
    return 0;
}

static int parse_args(int argc, char **argv, const char **stack, const char **out, int *tile,
                      int *verbose, int *rgb, int *textured, float *sigma)
{
    int i;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            usage(stdout);
            return 1;
        }
        if (strcmp(a, "-v") == 0 || strcmp(a, "--verbose") == 0) {
            *verbose = 1;
            continue;
        }
        if (strcmp(a, "--rgb") == 0) {
            *rgb = 1;
            continue;
        }
        if (strcmp(a, "--plane") == 0) {
            *textured = 1;
            continue;
        }
        if (strcmp(a, "--stack") != 0 && strcmp(a, "--out") != 0 && strcmp(a, "--tile") != 0 &&
            strcmp(a, "--sigma") != 0) {
            fail("unknown option '%s' (see --help)", a);
            return 2;
        }
        if (i + 1 >= argc) {
            fail("%s needs a value", a);
            return 2;
        }
        if (strcmp(a, "--stack") == 0)
            *stack = argv[++i];
        else if (strcmp(a, "--out") == 0)
            *out = argv[++i];
        else if (strcmp(a, "--sigma") == 0) {
            double v;
            if (tool_parse_float(argv[++i], 0.2, 64.0, &v) != 0) {
                fail("--sigma: invalid value '%s' (expected a lobe sd in px, 0.2..64)", argv[i]);
                return 2;
            }
            *sigma = (float)v;
        } else {
            long v;
            if (tool_parse_int(argv[++i], 32, 1024, &v) != 0 || (v & (v - 1)) != 0) {
                fail("--tile: invalid value '%s' (expected a power of two in 32..1024)", argv[i]);
                return 2;
            }
            *tile = (int)v;
        }
    }
    if (*stack == NULL || *out == NULL) {
        fail("--stack STACK.csv and --out CAL.txt are required (see --help)");
        return 2;
    }
    if (*textured && !(*sigma > 0.0f)) {
        fail("--plane needs --sigma S: a texture does not show the lobe's width (take the lens design's, "
             "or measure one point-source image)");
        return 2;
    }
    if (!*textured && *sigma > 0.0f) {
        fail("--sigma is for --plane: a point-source stack measures the lobe's width itself");
        return 2;
    }
    return 0;
}

/* The three colour stacks must sample the same distances. */
static int same_z(const stack *st)
{
    int c, i;
    for (c = 0; c < 3; c += 2) {
        if (st[c].n != st[1].n) {
            fail("%s has %d images, %s has %d: the colour stacks need the same z list", st[c].csv, st[c].n,
                 st[1].csv, st[1].n);
            return -1;
        }
        for (i = 0; i < st[1].n; i++)
            if (st[c].s[i].z != st[1].s[i].z) {
                fail("%s:%d: z %g mm, but %s:%d has z %g mm: the colour stacks need the same z list",
                     st[c].csv, st[c].s[i].line, st[c].s[i].z, st[1].csv, st[1].s[i].line, st[1].s[i].z);
                return -1;
            }
    }
    return 0;
}

int main(int argc, char **argv)
{
    static char paths[3][PATHLEN];
    const char *arg = NULL, *out = NULL;
    int tile = 0, i, c, rc, verbose = 0, rgb = 0, textured = 0, nst = 1, nch = 1, idx = 0, tile_given;
    float plane_sigma = 0.0f;
    stack st[3];
    meas *m[3] = {NULL, NULL, NULL};
    probe pr;

    rc = parse_args(argc, argv, &arg, &out, &tile, &verbose, &rgb, &textured, &plane_sigma);
    if (rc != 0)
        return rc == 1 ? 0 : 2;
    tile_given = tile != 0;
    if (!tile_given) tile = 128;   /* to find p; the table's own tile measures it again */
    memset(st, 0, sizeof st);
    if (strchr(arg, ',') != NULL) {
        if (split_stacks(arg, paths) != 0)
            return 2;
        nst = 3;
    } else {
        idx = read_index(arg, paths);
        if (idx < 0)
            return 1;
        nst = idx ? 3 : 1;
        if (!idx)
            snprintf(paths[0], PATHLEN, "%s", arg);
    }
    if (nst == 3 && rgb) {
        fail("--rgb measures one stack of colour images; with three stacks leave it out");
        return 2;
    }
    nch = nst == 3 || rgb ? 3 : 1;
    for (c = 0; c < nst; c++) {
        st[c].csv = paths[c];
        if (read_stack(st[c].csv, &st[c].s, &st[c].n) != 0)
            goto fail_read;
        tool_dirname(st[c].dir, sizeof st[c].dir, st[c].csv);
    }
    if (nst == 3 && same_z(st) != 0)
        goto fail_read;
    if (rgb)
        st[1] = st[2] = st[0]; /* the same images, another plane each */
    {
        /* A point source's extent bounds p from below. A texture has none:
         * there the lobe width does, since a pair closer than 2.5σ is not
         * resolved and a single lobe's own structure (rings, halo) fills
         * the smallest lags, where it can outrank the pair. */
        float ext = textured ? 5.0f * plane_sigma : stack_extent(&st[rgb ? 0 : (nst == 3 ? 1 : 0)], tile);
        if (probe_init(&pr, tile, 0.0f, isfinite(ext) ? 0.5f * ext : 0.0f, 0.0f) != 0)
            goto fail_read;
        pr.plane_sigma = plane_sigma;
    }
    for (c = 0; c < nch; c++)
        if (!(m[c] = calloc((size_t)st[0].n, sizeof *m[c]))) {
            fail("out of memory");
            rc = 1;
            goto done;
        }
    rc = measure_all(&pr, st, nch, rgb, m, verbose);
    /* Second pass with the smoothing and annulus the processing will use
     * (the table's suggestions), once σ and the range of p are known. */
    if (rc == 0) {
        float plo = 1e30f, phi = 0.0f, smooth, lo, hi, *scr;
        int cnt;
        for (c = 0; c < nch; c++)
            for (i = 0; i < st[0].n; i++) {
                plo = fminf(plo, m[c][i].p);
                phi = fmaxf(phi, m[c][i].p);
            }
        scr = malloc((size_t)st[0].n * sizeof *scr);
        smooth = scr ? median_sigma(m[nch == 3 ? 1 : 0], st[0].n, scr, &cnt) : NAN;
        free(scr);
        smooth = isfinite(smooth) ? fmaxf(0.5f, 0.75f * smooth) : 0.0f;
        lo = 0.85f * plo;
        hi = 1.15f * phi;
        /* the processing's tile (the table will suggest it) unless --tile */
        if (!tile_given) tile = suggested_tile(phi);
        if (smooth > 0.0f && 2.0f * hi + 3.0f * smooth + 2.0f < 0.5f * (float)tile) {
            probe_free(&pr);
            if (probe_init(&pr, tile, smooth, lo, hi) != 0) {
                rc = 1;
                goto done;
            }
            pr.plane_sigma = plane_sigma;
            rc = measure_all(&pr, st, nch, rgb, m, verbose);
        } else {
            tile = pr.m;
        }
        if (verbose && rc == 0)
            fprintf(stderr, PROG ": measured with the %dx%d tile the table suggests\n", tile, tile);
    }
    if (rc == 0 && build_and_write(st, nch, m, out, tile) != 0)
        rc = 1;
done:
    probe_free(&pr);
    for (c = 0; c < 3; c++)
        free(m[c]);
    for (c = 0; c < nst; c++)
        free(st[c].s);
    return rc;
fail_read:
    for (c = 0; c < nst; c++)
        free(st[c].s);
    return 1;
}
