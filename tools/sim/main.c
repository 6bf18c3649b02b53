/*
 * dhpsf-sim — synthetic data for the double-helix PSF pipeline.
 *
 *   dhpsf-sim design   the phase-only CGH (Gauss-Laguerre start, multi-plane
 *                      Gerchberg-Saxton) and what a designer asks of it
 *   dhpsf-sim stack    point-source calibration stack (PGMs + stack.csv),
 *                      optionally one per colour channel
 *   dhpsf-sim scene    textured scene at known depth: coded image (grey, RGB
 *                      or Bayer), truth depth, all-in-focus target
 *   dhpsf-sim compare  depth error statistics, PSNR of a restored image
 *   dhpsf-sim evaluate per depth tile of `dhpsf --grid` against a scene's truth
 *   dhpsf-sim png      PGM/PPM/PFM -> PNG preview
 *
 * The PSF model lives behind psf_geometry / psf_support / psf_render /
 * psf_render_focus (section "PSF model"): everything else only sees rendered
 * kernels. The default model is Fourier optics of the designed element
 * (tools/optics.c); --psf twolobe keeps two Gaussian lobes for quick tests.
 *
 * Coordinates: x = column (right), y = row (down), θ from +x towards +y,
 * pixel (i, j) has its centre at (x, y) = (i, j).
 */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>

#include "cfft.h"
#include "imgio.h"
#include "optics.h"
#include "preview.h"
#include "toolutil.h"

#define PROG "dhpsf-sim"
#define PI 3.14159265358979323846

#define die(...) tool_die(PROG, __VA_ARGS__)

static void *xmalloc(size_t n)
{
    void *p = malloc(n ? n : 1);
    if (!p)
        die("out of memory (%zu bytes)", n);
    return p;
}

static void *xcalloc(size_t n, size_t size)
{
    void *p = calloc(n ? n : 1, size ? size : 1);
    if (!p)
        die("out of memory (%zu x %zu bytes)", n, size);
    return p;
}

/* ------------------------------------------------------------------ PRNG */

/* splitmix64 as a stream: its output mixer is strong enough that a counter
 * through it is a good generator, and hashing (seed, purpose, index) gives
 * independent streams so one option change does not reshuffle everything. */
typedef struct {
    uint64_t s;
    int have_gauss;
    double gauss;
} rng_t;

static uint64_t mix64(uint64_t z)
{
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

static void rng_seed(rng_t *r, uint64_t seed, uint64_t stream)
{
    r->s = mix64(seed * 0x9e3779b97f4a7c15ULL + mix64(stream + 0x632be59bd9b4e019ULL));
    r->have_gauss = 0;
    r->gauss = 0.0;
}

static uint64_t rng_next(rng_t *r)
{
    r->s += 0x9e3779b97f4a7c15ULL;
    return mix64(r->s);
}

/* Uniform in [0, 1) with 53 random bits. */
static double rng_uniform(rng_t *r)
{
    return (double)(rng_next(r) >> 11) * (1.0 / 9007199254740992.0);
}

/* Standard normal, Box-Muller (both values used). */
static double rng_gauss(rng_t *r)
{
    if (r->have_gauss) {
        r->have_gauss = 0;
        return r->gauss;
    }
    double u1 = 1.0 - rng_uniform(r); /* (0, 1]: log is finite */
    double u2 = rng_uniform(r);
    double rad = sqrt(-2.0 * log(u1));
    r->gauss = rad * sin(2.0 * PI * u2);
    r->have_gauss = 1;
    return rad * cos(2.0 * PI * u2);
}

/* Poisson: inversion by sequential search for small means (exact), normal
 * approximation above, where its error is far below the shot noise itself. */
static double rng_poisson(rng_t *r, double mean)
{
    if (!(mean > 0.0))
        return 0.0;
    if (mean < 30.0) {
        double u = rng_uniform(r);
        double p = exp(-mean), cdf = p;
        int k = 0;
        while (u > cdf && k < 1000) {
            k++;
            p *= mean / k;
            cdf += p;
        }
        return (double)k;
    }
    double v = floor(mean + sqrt(mean) * rng_gauss(r) + 0.5);
    return v < 0.0 ? 0.0 : v;
}

/* ------------------------------------------------------------ utilities */

static void mkdir_p(const char *path)
{
    char buf[4096];
    size_t n = strlen(path);
    if (n == 0 || n >= sizeof buf)
        die("bad output directory '%s'", path);
    memcpy(buf, path, n + 1);
    for (size_t i = 1; i <= n; i++) {
        if (buf[i] != '/' && buf[i] != 0)
            continue;
        char c = buf[i];
        buf[i] = 0;
        if (mkdir(buf, 0777) != 0 && errno != EEXIST)
            die("cannot create directory '%s': %s", buf, strerror(errno));
        buf[i] = c;
    }
    struct stat st;
    if (stat(path, &st) != 0 || !S_ISDIR(st.st_mode))
        die("'%s' is not a directory", path);
}

static void join(char *out, size_t cap, const char *dir, const char *name)
{
    if (tool_path_join(out, cap, dir, name) != 0)
        die("path too long: %s/%s", dir, name);
}

static FILE *xfopen(const char *path, const char *mode)
{
    FILE *f = fopen(path, mode);
    if (!f)
        die("cannot open '%s': %s", path, strerror(errno));
    return f;
}

static void xfclose(FILE *f, const char *path)
{
    if (ferror(f) | fclose(f))
        die("error writing '%s'", path);
}

/* Progress on stderr, only for a terminal and only once a step has run for
 * half a second (short steps stay quiet). done == total ends the step. */
static void progress(const char *what, long done, long total)
{
    static int tty = -1, shown = 0;
    static const char *step = NULL;
    static double t0 = 0.0;
    if (tty < 0)
        tty = tool_stderr_is_tty();
    if (!tty || total <= 0)
        return;
    if (what != step) {
        step = what;
        t0 = tool_now();
        shown = 0;
    }
    if (done >= total) {
        if (shown)
            fprintf(stderr, "\r%*s\r", (int)strlen(what) + 6, "");
        step = NULL;
        shown = 0;
    } else if (tool_now() - t0 >= 0.5) {
        fprintf(stderr, "\r%s: %3ld%%", what, done * 100 / total);
        shown = 1;
    }
    fflush(stderr);
}

/* Half-sample mirror: ... 1 0 | 0 1 2 ... n-1 | n-1 n-2 ... */
static int mirror(int i, int n)
{
    int period = 2 * n;
    i %= period;
    if (i < 0)
        i += period;
    return i < n ? i : period - 1 - i;
}

/* Planar float channels (1 or 3) to a PGM/PPM, rounded and clamped to
 * [0, maxval]. */
static void write_pnm(const char *path, float *const *planes, int nch, int w, int h, int maxval)
{
    img_t img;
    char err[512];
    if (img_alloc(&img, w, h, nch, maxval, err, sizeof err) != 0)
        die("%s", err);
    size_t n = (size_t)w * (size_t)h;
    for (int c = 0; c < nch; c++)
        for (size_t i = 0; i < n; i++) {
            double v = floor(planes[c][i] + 0.5);
            if (!(v > 0.0))
                v = 0.0;
            if (v > maxval)
                v = maxval;
            size_t k = i * (size_t)nch + (size_t)c;
            if (img.bytes == 1)
                ((uint8_t *)img.data)[k] = (uint8_t)v;
            else
                ((uint16_t *)img.data)[k] = (uint16_t)v;
        }
    if (img_write_pnm(path, &img, err, sizeof err) != 0)
        die("%s", err);
    img_free(&img);
}

static void write_pgm(const char *path, const float *dn, int w, int h, int maxval)
{
    float *p[1] = {(float *)dn};
    write_pnm(path, p, 1, w, h, maxval);
}

static void read_pnm(const char *path, img_t *img)
{
    char err[512];
    if (img_read_pnm(path, img, err, sizeof err) != 0)
        die("%s", err);
}

static void read_pfm1(const char *path, float **data, int *w, int *h)
{
    char err[512];
    int c;
    if (pfm_read(path, data, w, h, &c, err, sizeof err) != 0)
        die("%s", err);
    if (c != 1)
        die("%s: expected a 1-channel PFM, got %d channels", path, c);
}

static int ends_with(const char *s, const char *suffix)
{
    size_t a = strlen(s), b = strlen(suffix);
    return a >= b && strcmp(s + a - b, suffix) == 0;
}

/* ------------------------------------------------------------- PSF model */

typedef enum {
    PSF_OPTICS = 0,  /* Fourier optics of the designed CGH (tools/optics.c), the default */
    PSF_TWO_LOBE = 1 /* two isotropic Gaussian lobes at ±p(cos θ, sin θ): quick tests */
} psf_kind;

typedef struct {
    psf_kind kind;
    /* two-lobe model */
    double za, zb;   /* mm: θ is linear through (za, tha) and (zb, thb) */
    double tha, thb; /* degrees */
    double zref;     /* mm */
    double p0;       /* px: p at zref */
    double dpdz;     /* px/mm */
    double sigma;    /* px: lobe sd */
    /* Fourier optics */
    const char *kind_name;
    const char *cgh_path; /* a designed element (dhpsf-sim design), or NULL: design now */
    optics_params op;     /* the camera; from the element's file when cgh_path is given */
    double lambda_nm;     /* wavelength rendered now; 0 = the design wavelength */
    cgh_t cgh;
    int have_cgh;
    pupil_t pupil, clear; /* for pupil_lambda */
    double pupil_lambda;
    double *buf; /* nfft² */
} psf_model;

static void psf_model_default(psf_model *m)
{
    memset(m, 0, sizeof *m);
    m->kind = PSF_OPTICS;
    m->kind_name = "optics";
    m->za = 950.0;
    m->zb = 1050.0;
    m->tha = 5.0;
    m->thb = 175.0;
    m->zref = 1000.0;
    m->p0 = 7.0;
    m->dpdz = 0.5 / 50.0;
    m->sigma = 1.3;
    optics_defaults(&m->op);
}

static void design_progress(long done, long total)
{
    progress("CGH design", done, total);
}

/* The element (loaded or designed) and the pupils at wavelength lambda_nm. */
static void psf_prepare(psf_model *m, double lambda_nm)
{
    char err[1024];
    if (m->kind != PSF_OPTICS)
        return;
    if (!m->have_cgh) {
        if (m->cgh_path) {
            if (cgh_load(&m->cgh, m->cgh_path, err, sizeof err) != 0)
                die("%s", err);
            m->op = m->cgh.op;
        } else {
            cgh_report rep;
            if (cgh_design(&m->cgh, &m->op, design_progress, &rep, err, sizeof err) != 0)
                die("%s", err);
            m->op = m->cgh.op;
        }
        m->have_cgh = 1;
        m->buf = xmalloc(sizeof(double) * (size_t)m->cgh.n * m->cgh.n);
    }
    if (!(lambda_nm > 0))
        lambda_nm = m->op.lambda_nm;
    m->lambda_nm = lambda_nm;
    if (m->pupil_lambda == lambda_nm)
        return;
    if (m->pupil_lambda > 0) {
        pupil_free(&m->pupil);
        pupil_free(&m->clear);
    }
    if (pupil_init(&m->pupil, &m->op, &m->cgh, m->cgh.n, lambda_nm, err, sizeof err) != 0 ||
        pupil_init(&m->clear, &m->op, NULL, m->cgh.n, lambda_nm, err, sizeof err) != 0)
        die("%s", err);
    m->pupil_lambda = lambda_nm;
}

static void psf_release(psf_model *m)
{
    if (m->pupil_lambda > 0) {
        pupil_free(&m->pupil);
        pupil_free(&m->clear);
    }
    if (m->have_cgh)
        cgh_free(&m->cgh);
    free(m->buf);
    m->buf = NULL;
    m->have_cgh = 0;
    m->pupil_lambda = 0;
}

/* Unwrapped θ (degrees) and p (px) at z of the two-lobe model. */
static void twolobe_geometry(const psf_model *m, double z, double *theta, double *p)
{
    *theta = m->tha + (m->thb - m->tha) * (z - m->za) / (m->zb - m->za);
    *p = m->p0 + m->dpdz * (z - m->zref);
}

/* θ wrapped into [0, 180) and p, as a camera would measure them (the optics
 * model: from the brightest lobe of the rendered PSF). */
static void psf_geometry(psf_model *m, double z, double *theta, double *p)
{
    double t;
    if (m->kind == PSF_OPTICS) {
        psf_prepare(m, m->lambda_nm);
        pupil_psf(&m->pupil, z, 0.0, 0.0, m->buf);
        psf_lobes(m->buf, m->cgh.n, 0.25 * m->cgh.n, theta, p);
        return;
    }
    twolobe_geometry(m, z, &t, p);
    t = fmod(t, 180.0);
    if (t < 0.0)
        t += 180.0;
    if (t >= 180.0)
        t = 0.0;
    *theta = t;
}

/* Radius (px) of a square kernel that holds the PSF for every z in [zlo, zhi]. */
static int psf_support(psf_model *m, double zlo, double zhi)
{
    if (m->kind == PSF_OPTICS) { /* the whole computed field: side lobes and all */
        psf_prepare(m, m->lambda_nm);
        (void)zlo;
        (void)zhi;
        return m->cgh.n / 2 - 1;
    }
    double t, pa, pb;
    twolobe_geometry(m, zlo, &t, &pa);
    twolobe_geometry(m, zhi, &t, &pb);
    double pmax = fabs(pa) > fabs(pb) ? fabs(pa) : fabs(pb); /* p is linear in z */
    return (int)ceil(pmax + 4.0 * m->sigma) + 1;
}

/* Adds weight·(a Gaussian of sd sigma centred at (cx, cy), sampled at pixel
 * centres and normalised to sum 1 over the w×h grid) to out. Separable, so the
 * normalisation is exact for any sub-pixel position. */
static void add_gaussian(float *out, int w, int h, double cx, double cy, double sigma, double weight, double *gx,
                         double *gy)
{
    double sx = 0.0, sy = 0.0, k = -0.5 / (sigma * sigma);
    for (int i = 0; i < w; i++) {
        double d = i - cx;
        gx[i] = exp(k * d * d);
        sx += gx[i];
    }
    for (int j = 0; j < h; j++) {
        double d = j - cy;
        gy[j] = exp(k * d * d);
        sy += gy[j];
    }
    if (!(sx > 0.0) || !(sy > 0.0))
        return; /* entirely off the grid */
    double s = weight / (sx * sy);
    for (int j = 0; j < h; j++) {
        double a = gy[j] * s;
        if (a < 1e-12)
            continue;
        for (int i = 0; i < w; i++)
            out[(size_t)j * w + i] += (float)(a * gx[i]);
    }
}

/* A centred nfft² PSF into the w×h grid with its centre at (cx, cy) =
 * (ix + fx, iy + fy) where the sub-pixel part was rendered by the pupil. */
static void place_psf(const double *psf, int n, int ix, int iy, float *out, int w, int h)
{
    for (int y = 0; y < h; y++) {
        int sy = y - iy + n / 2;
        if (sy < 0 || sy >= n)
            continue;
        for (int x = 0; x < w; x++) {
            int sx = x - ix + n / 2;
            if (sx >= 0 && sx < n)
                out[(size_t)y * w + x] = (float)psf[(size_t)sy * n + sx];
        }
    }
}

/* The PSF of a point at depth z whose image centre is (cx, cy), rendered into
 * the w×h grid (overwritten). The two-lobe kernel sums to 1; the optics one
 * holds what of the PSF falls on the grid (1 in the whole nfft² field). */
static void psf_render(psf_model *m, double z, double cx, double cy, float *out, int w, int h)
{
    memset(out, 0, sizeof(float) * (size_t)w * (size_t)h);
    if (m->kind == PSF_OPTICS) {
        psf_prepare(m, m->lambda_nm);
        int ix = (int)floor(cx + 0.5), iy = (int)floor(cy + 0.5);
        pupil_psf(&m->pupil, z, cx - ix, cy - iy, m->buf);
        place_psf(m->buf, m->cgh.n, ix, iy, out, w, h);
        return;
    }
    double *gx = xmalloc(sizeof(double) * (size_t)w);
    double *gy = xmalloc(sizeof(double) * (size_t)h);
    double t, p;
    psf_geometry(m, z, &t, &p);
    double dx = p * cos(t * PI / 180.0), dy = p * sin(t * PI / 180.0);
    add_gaussian(out, w, h, cx + dx, cy + dy, m->sigma, 0.5, gx, gy);
    add_gaussian(out, w, h, cx - dx, cy - dy, m->sigma, 0.5, gx, gy);
    free(gx);
    free(gy);
}

/* The all-in-focus reference: the same lens without the element, in focus
 * (optics: the clear pupil's diffraction-limited PSF at the wavelength;
 * two-lobe: one lobe at the centre). */
static void psf_render_focus(psf_model *m, double cx, double cy, float *out, int w, int h)
{
    memset(out, 0, sizeof(float) * (size_t)w * (size_t)h);
    if (m->kind == PSF_OPTICS) {
        psf_prepare(m, m->lambda_nm);
        int ix = (int)floor(cx + 0.5), iy = (int)floor(cy + 0.5);
        pupil_psf(&m->clear, m->op.z0_mm, cx - ix, cy - iy, m->buf);
        place_psf(m->buf, m->cgh.n, ix, iy, out, w, h);
        return;
    }
    double *gx = xmalloc(sizeof(double) * (size_t)w);
    double *gy = xmalloc(sizeof(double) * (size_t)h);
    add_gaussian(out, w, h, cx, cy, m->sigma, 1.0, gx, gy);
    free(gx);
    free(gy);
}

static void describe_optics(FILE *f, const optics_params *op)
{
    fprintf(f, "lambda_design %.6g nm\nfnumber %.6g\nfocal %.6g mm\naperture %.6g mm\npixel %.6g um\n", op->lambda_nm,
            op->fnum, op->focal_mm, 2 * optics_aperture_mm(op), op->pixel_um);
    fprintf(f, "z_focus %.6g mm\ndesign_range %.6g .. %.6g mm\nnfft %d\n", op->z0_mm, op->znear_mm, op->zfar_mm,
            op->nfft);
}

static void psf_describe(FILE *f, psf_model *m)
{
    if (m->kind == PSF_OPTICS) {
        fprintf(f, "psf_model optics (Fourier optics of a designed phase-only CGH)\n");
        fprintf(f, "cgh %s\n", m->cgh_path ? m->cgh_path : "(designed for this run)");
        describe_optics(f, &m->op);
        fprintf(f, "lg_waist %.6g pupil radii\n", m->cgh.waist);
        return;
    }
    fprintf(f, "psf_model two_lobe\n");
    fprintf(f, "psf_theta %.6g deg at %.6g mm, %.6g deg at %.6g mm (linear, wrapped to [0,180))\n", m->tha, m->za,
            m->thb, m->zb);
    fprintf(f, "psf_p %.6g px at %.6g mm, %.6g px/mm\n", m->p0, m->zref, m->dpdz);
    fprintf(f, "psf_sigma %.6g px\n", m->sigma);
}
/* ------------------------------------------------------------- options */

typedef enum { OPT_STR, OPT_INT, OPT_I32, OPT_DBL, OPT_WXH, OPT_FLAG } opt_type;

typedef struct {
    const char *name; /* without the leading "--" */
    opt_type type;
    void *ptr; /* const char **, long *, double *, long[2] */
    double lo, hi;
    int set;
} opt_def;

#define MAX_OPTS 96

typedef struct {
    opt_def d[MAX_OPTS];
    int n;
    const char *cmd;
} opt_table;

static void opt_add(opt_table *t, const char *name, opt_type type, void *ptr, double lo, double hi)
{
    if (t->n >= MAX_OPTS)
        die("internal: too many options");
    opt_def *d = &t->d[t->n++];
    d->name = name;
    d->type = type;
    d->ptr = ptr;
    d->lo = lo;
    d->hi = hi;
    d->set = 0;
}

static int opt_was_set(const opt_table *t, const char *name)
{
    for (int i = 0; i < t->n; i++)
        if (strcmp(t->d[i].name, name) == 0)
            return t->d[i].set;
    return 0;
}

static void opt_value(opt_def *d, const char *v)
{
    switch (d->type) {
    case OPT_STR:
        if (!*v)
            die("--%s: empty value", d->name);
        *(const char **)d->ptr = v;
        break;
    case OPT_INT:
        if (tool_parse_int(v, (long)d->lo, (long)d->hi, (long *)d->ptr) != 0)
            die("--%s: expected an integer in [%.0f, %.0f], got '%s'", d->name, d->lo, d->hi, v);
        break;
    case OPT_I32: {
        long v2;
        if (tool_parse_int(v, (long)d->lo, (long)d->hi, &v2) != 0)
            die("--%s: expected an integer in [%.0f, %.0f], got '%s'", d->name, d->lo, d->hi, v);
        *(int *)d->ptr = (int)v2;
        break;
    }
    case OPT_FLAG:
        break;
    case OPT_DBL:
        if (tool_parse_float(v, d->lo, d->hi, (double *)d->ptr) != 0)
            die("--%s: expected a number in [%g, %g], got '%s'", d->name, d->lo, d->hi, v);
        break;
    case OPT_WXH: {
        long *wh = d->ptr;
        char buf[64];
        const char *x = strchr(v, 'x');
        if (!x) {
            if (tool_parse_int(v, (long)d->lo, (long)d->hi, &wh[0]) != 0)
                die("--%s: expected N or WxH with sides in [%.0f, %.0f], got '%s'", d->name, d->lo, d->hi, v);
            wh[1] = wh[0];
            break;
        }
        size_t n = (size_t)(x - v);
        if (n == 0 || n >= sizeof buf)
            die("--%s: expected N or WxH, got '%s'", d->name, v);
        memcpy(buf, v, n);
        buf[n] = 0;
        if (tool_parse_int(buf, (long)d->lo, (long)d->hi, &wh[0]) != 0 ||
            tool_parse_int(x + 1, (long)d->lo, (long)d->hi, &wh[1]) != 0)
            die("--%s: expected N or WxH with sides in [%.0f, %.0f], got '%s'", d->name, d->lo, d->hi, v);
        break;
    }
    }
}

/* Parses argv[first..argc) as "--name value" / "--name=value"; positional
 * arguments go to pos (up to maxpos). Anything else is a fatal error. */
static int opt_parse(opt_table *t, int argc, char **argv, int first, const char **pos, int maxpos)
{
    int npos = 0;
    for (int i = first; i < argc; i++) {
        const char *a = argv[i];
        if (strncmp(a, "--", 2) != 0 || a[2] == 0) {
            if (npos >= maxpos)
                die("%s: unexpected argument '%s' (see %s --help)", t->cmd, a, PROG);
            pos[npos++] = a;
            continue;
        }
        const char *name = a + 2, *eq = strchr(name, '=');
        size_t len = eq ? (size_t)(eq - name) : strlen(name);
        opt_def *d = NULL;
        for (int k = 0; k < t->n; k++)
            if (strlen(t->d[k].name) == len && strncmp(t->d[k].name, name, len) == 0)
                d = &t->d[k];
        if (!d)
            die("%s: unknown option '%.*s' (see %s --help)", t->cmd, (int)(len + 2), a, PROG);
        const char *v = NULL;
        if (d->type == OPT_FLAG) {
            if (eq)
                die("--%s takes no value", d->name);
            *(int *)d->ptr = 1;
            d->set = 1;
            continue;
        }
        if (eq)
            v = eq + 1;
        else if (i + 1 < argc)
            v = argv[++i];
        else
            die("--%s: missing value", d->name);
        opt_value(d, v);
        d->set = 1;
    }
    return npos;
}

/* The PSF model's options; `design` says whether the element's design
 * parameters belong to this command (design, or stack/scene without --cgh). */
static void opt_add_psf(opt_table *t, psf_model *m)
{
    optics_params *op = &m->op;
    opt_add(t, "psf", OPT_STR, &m->kind_name, 0, 0);
    opt_add(t, "cgh", OPT_STR, &m->cgh_path, 0, 0);
    opt_add(t, "lambda-design", OPT_DBL, &op->lambda_nm, 200.0, 3000.0);
    opt_add(t, "fnum", OPT_DBL, &op->fnum, 0.5, 100.0);
    opt_add(t, "focal", OPT_DBL, &op->focal_mm, 0.1, 1e5);
    opt_add(t, "pixel", OPT_DBL, &op->pixel_um, 0.05, 100.0);
    opt_add(t, "z-focus", OPT_DBL, &op->z0_mm, 1.0, 1e7);
    opt_add(t, "range-near", OPT_DBL, &op->znear_mm, 1.0, 1e7);
    opt_add(t, "range-far", OPT_DBL, &op->zfar_mm, 1.0, 1e7);
    opt_add(t, "nfft", OPT_I32, &op->nfft, 64, 2048);
    opt_add(t, "gs-planes", OPT_I32, &op->planes, 1, 64);
    opt_add(t, "gs-iters", OPT_I32, &op->iters, 0, 10000);
    opt_add(t, "gs-window", OPT_DBL, &op->window, 1e-4, 0.99);
    opt_add(t, "gs-push", OPT_DBL, &op->push, 0.0, 1.0);
    opt_add(t, "waist", OPT_DBL, &op->waist, 0.0, 3.0);
    opt_add(t, "rotation", OPT_DBL, &op->rotation_deg, 1.0, 359.0);
    opt_add(t, "theta-mid", OPT_DBL, &op->theta_mid_deg, -360.0, 360.0);
    opt_add(t, "oversize", OPT_DBL, &op->oversize, 1.0, 1.5);
    opt_add(t, "psf-za", OPT_DBL, &m->za, 1.0, 1e6);
    opt_add(t, "psf-zb", OPT_DBL, &m->zb, 1.0, 1e6);
    opt_add(t, "psf-tha", OPT_DBL, &m->tha, -1e4, 1e4);
    opt_add(t, "psf-thb", OPT_DBL, &m->thb, -1e4, 1e4);
    opt_add(t, "psf-zref", OPT_DBL, &m->zref, 1.0, 1e6);
    opt_add(t, "psf-p0", OPT_DBL, &m->p0, 0.0, 200.0);
    opt_add(t, "psf-dpdz", OPT_DBL, &m->dpdz, -10.0, 10.0);
    opt_add(t, "psf-sigma", OPT_DBL, &m->sigma, 0.2, 30.0);
}

static const char *const design_opts[] = {
    "lambda-design", "fnum",     "focal",     "pixel",   "z-focus", "range-near", "range-far", "nfft",
    "gs-planes",     "gs-iters", "gs-window", "gs-push", "waist",   "rotation",   "theta-mid", "oversize"};
static const char *const twolobe_opts[] = {"psf-za",   "psf-zb", "psf-tha",  "psf-thb",
                                           "psf-zref", "psf-p0", "psf-dpdz", "psf-sigma"};

static void psf_check(const opt_table *t, psf_model *m)
{
    size_t i;
    if (strcmp(m->kind_name, "optics") == 0)
        m->kind = PSF_OPTICS;
    else if (strcmp(m->kind_name, "twolobe") == 0)
        m->kind = PSF_TWO_LOBE;
    else
        die("--psf: expected optics or twolobe, got '%s'", m->kind_name);
    if (m->kind == PSF_TWO_LOBE) {
        if (m->za == m->zb)
            die("--psf-za and --psf-zb must differ");
        for (i = 0; i < sizeof design_opts / sizeof *design_opts; i++)
            if (opt_was_set(t, design_opts[i]))
                die("--%s describes the optics model; it has no effect with --psf twolobe", design_opts[i]);
        if (opt_was_set(t, "cgh"))
            die("--cgh belongs to the optics model; drop it with --psf twolobe");
        return;
    }
    for (i = 0; i < sizeof twolobe_opts / sizeof *twolobe_opts; i++)
        if (opt_was_set(t, twolobe_opts[i]))
            die("--%s belongs to the two-lobe model: add --psf twolobe", twolobe_opts[i]);
    if (m->cgh_path) {
        for (i = 0; i < sizeof design_opts / sizeof *design_opts; i++)
            if (opt_was_set(t, design_opts[i]))
                die("--%s: the element given by --cgh fixes the optics (its .txt); design another with "
                    "'dhpsf-sim design'",
                    design_opts[i]);
        return;
    }
    if (!(m->op.znear_mm < m->op.zfar_mm))
        die("--range-near (%g) must be below --range-far (%g)", m->op.znear_mm, m->op.zfar_mm);
    if (m->op.nfft & (m->op.nfft - 1))
        die("--nfft: expected a power of two, got %d", m->op.nfft);
}
/* ----------------------------------------------------------- wavelengths */

static const char *const channel_names[3] = {"R", "G", "B"};

/* "625,540,465" → three wavelengths in nm. */
static void parse_wavelengths(const char *s, double out[3])
{
    char buf[128];
    if (strlen(s) >= sizeof buf)
        die("--wavelengths: expected R,G,B in nm, got '%s'", s);
    strcpy(buf, s);
    char *a = buf, *b = strchr(a, ','), *c = b ? strchr(b + 1, ',') : NULL;
    if (!b || !c)
        die("--wavelengths: expected R,G,B in nm, got '%s'", s);
    *b++ = 0;
    *c++ = 0;
    if (tool_parse_float(a, 200, 3000, &out[0]) || tool_parse_float(b, 200, 3000, &out[1]) ||
        tool_parse_float(c, 200, 3000, &out[2]))
        die("--wavelengths: expected three wavelengths in 200..3000 nm, got '%s'", s);
}

static int channel_index(const char *s)
{
    for (int c = 0; c < 3; c++)
        if (strcmp(s, channel_names[c]) == 0)
            return c;
    die("--channel: expected R, G or B, got '%s'", s);
    return -1;
}

/* ----------------------------------------------------------------- stack */

typedef struct {
    double z0, z1, step, photons, background, read_noise, jitter;
    long size[2], frames, seed;
} stack_opts;

/* One stack at the model's current wavelength into dir. */
static void write_stack(psf_model *m, const stack_opts *so, const char *dir, const char *channel)
{
    int w = (int)so->size[0], h = (int)so->size[1];
    long nz = (long)floor((so->z1 - so->z0) / so->step + 1e-9) + 1;
    mkdir_p(dir);
    size_t npx = (size_t)w * (size_t)h;
    float *psf = xmalloc(sizeof(float) * npx);
    float *acc = xmalloc(sizeof(float) * npx);

    /* One gain for the whole stack so that brightness is comparable across z:
     * the brightest pixel the PSF reaches over the stack (two-lobe: half the
     * in-focus lobe), with headroom for noise. */
    float kmax = 0.0f;
    if (m->kind == PSF_OPTICS) {
        for (long k = 0; k < nz; k++) {
            psf_render(m, so->z0 + k * so->step, w / 2, h / 2, psf, w, h);
            for (size_t i = 0; i < npx; i++)
                kmax = psf[i] > kmax ? psf[i] : kmax;
        }
    } else {
        psf_render_focus(m, w / 2, h / 2, psf, w, h);
        for (size_t i = 0; i < npx; i++)
            kmax = psf[i] > kmax ? psf[i] : kmax;
        kmax *= 0.5f;
    }
    double peak = so->photons * kmax + so->background;
    double gain = 0.6 * 65535.0 / peak;

    char path[4096], name[64];
    join(path, sizeof path, dir, "stack.csv");
    FILE *csv = xfopen(path, "w");
    fprintf(csv, "file,z_mm\n");
    char tpath[4096];
    join(tpath, sizeof tpath, dir, "psf_truth.csv");
    FILE *truth = xfopen(tpath, "w");
    fprintf(truth, "file,z_mm,theta_deg,p_px,sigma_px,cx_px,cy_px\n");

    for (long k = 0; k < nz; k++) {
        double z = so->z0 + k * so->step;
        rng_t r;
        rng_seed(&r, (uint64_t)so->seed, 0x5354000000000000ULL + (uint64_t)k);
        double cx = w / 2 + so->jitter * (2.0 * rng_uniform(&r) - 1.0);
        double cy = h / 2 + so->jitter * (2.0 * rng_uniform(&r) - 1.0);
        psf_render(m, z, cx, cy, psf, w, h);
        memset(acc, 0, sizeof(float) * npx);
        for (long f = 0; f < so->frames; f++)
            for (size_t i = 0; i < npx; i++) {
                double lam = so->photons * psf[i] + so->background;
                acc[i] += (float)(rng_poisson(&r, lam) + so->read_noise * rng_gauss(&r));
            }
        for (size_t i = 0; i < npx; i++)
            acc[i] = (float)(acc[i] / so->frames * gain);
        snprintf(name, sizeof name, "psf_%06.1f.pgm", z);
        join(path, sizeof path, dir, name);
        write_pgm(path, acc, w, h, 65535);
        fprintf(csv, "%s,%.3f\n", name, z);
        double th, p;
        psf_geometry(m, z, &th, &p);
        if (m->kind == PSF_OPTICS)
            fprintf(truth, "%s,%.3f,%.4f,%.4f,nan,%.4f,%.4f\n", name, z, th, p, cx, cy);
        else
            fprintf(truth, "%s,%.3f,%.4f,%.4f,%.4f,%.4f,%.4f\n", name, z, th, p, m->sigma, cx, cy);
        progress("stack", k + 1, nz);
    }
    join(path, sizeof path, dir, "stack.csv");
    xfclose(csv, path);
    xfclose(truth, tpath);

    join(path, sizeof path, dir, "params.txt");
    FILE *pf = xfopen(path, "w");
    fprintf(pf, "kind stack\nseed %ld\nsize %dx%d\nplanes %ld (z %.6g .. %.6g step %.6g mm)\n", so->seed, w, h, nz,
            so->z0, so->z0 + (nz - 1) * so->step, so->step);
    if (m->kind == PSF_OPTICS)
        fprintf(pf, "channel %s\nwavelength %.6g nm\n", channel ? channel : "grey", m->lambda_nm);
    fprintf(pf, "frames %ld (averaged)\nphotons %.6g per frame\nbackground %.6g photons/px\n", so->frames, so->photons,
            so->background);
    fprintf(pf, "read_noise %.6g e\ngain %.6g DN/photon\njitter %.6g px\n", so->read_noise, gain, so->jitter);
    psf_describe(pf, m);
    xfclose(pf, path);
    free(psf);
    free(acc);
}

static int cmd_stack(int argc, char **argv)
{
    psf_model m;
    psf_model_default(&m);
    stack_opts so = {.z0 = 950.0,
                     .z1 = 1050.0,
                     .step = 5.0,
                     .photons = 20000.0,
                     .background = 5.0,
                     .read_noise = 2.0,
                     .jitter = 1.0,
                     .size = {128, 128},
                     .frames = 10,
                     .seed = 1};
    const char *out = NULL, *channel = NULL, *wls = "625,540,465";
    double lambda = 0.0, wl[3];
    int rgb = 0;
    opt_table t = {.n = 0, .cmd = "stack"};
    opt_add(&t, "out", OPT_STR, &out, 0, 0);
    opt_add(&t, "z0", OPT_DBL, &so.z0, 1.0, 1e6);
    opt_add(&t, "z1", OPT_DBL, &so.z1, 1.0, 1e6);
    opt_add(&t, "step", OPT_DBL, &so.step, 1e-3, 1e6);
    opt_add(&t, "size", OPT_WXH, so.size, 16, 8192);
    opt_add(&t, "frames", OPT_INT, &so.frames, 1, 10000);
    opt_add(&t, "photons", OPT_DBL, &so.photons, 1.0, 1e12);
    opt_add(&t, "background", OPT_DBL, &so.background, 0.0, 1e9);
    opt_add(&t, "read-noise", OPT_DBL, &so.read_noise, 0.0, 1e6);
    opt_add(&t, "jitter", OPT_DBL, &so.jitter, 0.0, 1000.0);
    opt_add(&t, "seed", OPT_INT, &so.seed, 0, 2147483647.0);
    opt_add(&t, "wavelength", OPT_DBL, &lambda, 200.0, 3000.0);
    opt_add(&t, "channel", OPT_STR, &channel, 0, 0);
    opt_add(&t, "rgb", OPT_FLAG, &rgb, 0, 0);
    opt_add(&t, "wavelengths", OPT_STR, &wls, 0, 0);
    opt_add_psf(&t, &m);
    opt_parse(&t, argc, argv, 2, NULL, 0);
    if (!out)
        die("stack: --out DIR is required");
    if (so.z1 < so.z0)
        die("stack: --z1 (%g) must not be below --z0 (%g)", so.z1, so.z0);
    psf_check(&t, &m);
    if ((rgb || channel || lambda > 0) && m.kind != PSF_OPTICS)
        die("stack: --rgb/--channel/--wavelength need the optics model (the two-lobe PSF has no wavelength)");
    if (rgb + (channel != NULL) + (lambda > 0) > 1)
        die("stack: give one of --rgb, --channel, --wavelength");
    parse_wavelengths(wls, wl);
    long nz = (long)floor((so.z1 - so.z0) / so.step + 1e-9) + 1;
    if (nz > 100000)
        die("stack: %ld planes is too many (check --step)", nz);

    if (rgb) {
        char dir[4096];
        mkdir_p(out);
        for (int c = 0; c < 3; c++) {
            psf_prepare(&m, wl[c]);
            join(dir, sizeof dir, out, channel_names[c]);
            write_stack(&m, &so, dir, channel_names[c]);
        }
        join(dir, sizeof dir, out, "channels.csv");
        FILE *f = xfopen(dir, "w");
        fprintf(f, "channel,lambda_nm,stack\n");
        for (int c = 0; c < 3; c++)
            fprintf(f, "%s,%.6g,%s/stack.csv\n", channel_names[c], wl[c], channel_names[c]);
        xfclose(f, dir);
    } else {
        if (channel)
            lambda = wl[channel_index(channel)];
        psf_prepare(&m, lambda);
        write_stack(&m, &so, out, channel);
    }
    psf_release(&m);
    return 0;
}
/* --------------------------------------------------------------- texture */

/* 5x7 glyphs, bit 4 = leftmost column: A-Z then 0-9. */
static const uint8_t font5x7[36][7] = {
    {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}, {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E},
    {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E}, {0x1E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1E},
    {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F}, {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10},
    {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F}, {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11},
    {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E}, {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C},
    {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11}, {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F},
    {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11}, {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11},
    {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}, {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10},
    {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D}, {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11},
    {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E}, {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04},
    {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}, {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04},
    {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A}, {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11},
    {0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04}, {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F},
    {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}, {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E},
    {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}, {0x1E, 0x01, 0x01, 0x0E, 0x01, 0x01, 0x1E},
    {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}, {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E},
    {0x0E, 0x10, 0x10, 0x1E, 0x11, 0x11, 0x0E}, {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08},
    {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}, {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x01, 0x0E},
};

/* Dead leaves: opaque discs of random colour painted back to front (later
 * discs occlude earlier ones), radii with density ∝ r^-3 (scale invariant),
 * until the discs' total area is several times the image's. Values [0, 1];
 * with three planes each disc's colour is its grey mixed half-and-half with
 * a random colour, so the planes correlate as natural images do. */
static void texture_leaves(float **o, int nch, int w, int h, rng_t *r)
{
    double rmin = 1.5, rmax = (w < h ? w : h) / 6.0;
    if (rmax < 4.0)
        rmax = 4.0;
    double a2 = 1.0 / (rmin * rmin), b2 = 1.0 / (rmax * rmax);
    size_t n = (size_t)w * h;
    double bg = rng_uniform(r);
    for (int c = 0; c < nch; c++)
        for (size_t i = 0; i < n; i++)
            o[c][i] = (float)bg;
    double covered = 0.0, target = 8.0 * (w + 2.0 * rmax) * (h + 2.0 * rmax);
    while (covered < target) {
        double rad = 1.0 / sqrt(a2 - rng_uniform(r) * (a2 - b2));
        double cx = -rad + rng_uniform(r) * (w + 2.0 * rad);
        double cy = -rad + rng_uniform(r) * (h + 2.0 * rad);
        float g[3];
        g[0] = (float)rng_uniform(r);
        if (nch == 3) {
            double grey = g[0];
            for (int c = 0; c < 3; c++)
                g[c] = (float)(0.5 * grey + 0.5 * rng_uniform(r));
        }
        covered += PI * rad * rad;
        int y0 = (int)ceil(cy - rad), y1 = (int)floor(cy + rad);
        if (y0 < 0)
            y0 = 0;
        if (y1 > h - 1)
            y1 = h - 1;
        for (int y = y0; y <= y1; y++) {
            double dy = y - cy, hw2 = rad * rad - dy * dy;
            if (hw2 < 0.0)
                continue;
            double hw = sqrt(hw2);
            int x0 = (int)ceil(cx - hw), x1 = (int)floor(cx + hw);
            if (x0 < 0)
                x0 = 0;
            if (x1 > w - 1)
                x1 = w - 1;
            for (int c = 0; c < nch; c++)
                for (int x = x0; x <= x1; x++)
                    o[c][(size_t)y * w + x] = g[c];
        }
    }
}

/* Smooth value noise on a lattice of spacing s: hashed lattice values, bilinear
 * with a smoothstep weight. */
static double lattice(uint64_t seed, int oct, long ix, long iy)
{
    uint64_t k = mix64(seed ^ mix64(((uint64_t)(uint32_t)ix << 32 | (uint32_t)iy) + (uint64_t)oct * 0x51ED27ULL));
    return (double)(k >> 11) * (1.0 / 9007199254740992.0);
}

/* Octaves of value noise at spacings 2..128 px with amplitude ∝ spacing^hurst
 * (small hurst: more fine detail); each octave's lattice is shifted by a
 * random offset so that lattice lines of different octaves do not align. */
static void texture_noise(float *o, int w, int h, uint64_t seed, double hurst)
{
    size_t n = (size_t)w * h;
    for (size_t i = 0; i < n; i++)
        o[i] = 0.0f;
    for (int oct = 1; oct <= 7; oct++) {
        double s = (double)(1 << oct), amp = pow(s, hurst);
        double offx = lattice(seed, oct + 100, 0, 0) * s, offy = lattice(seed, oct + 200, 0, 0) * s;
        for (int y = 0; y < h; y++) {
            double fy = (y + offy) / s;
            long iy = (long)floor(fy);
            double ty = fy - iy;
            ty = ty * ty * (3.0 - 2.0 * ty);
            for (int x = 0; x < w; x++) {
                double fx = (x + offx) / s;
                long ix = (long)floor(fx);
                double tx = fx - ix;
                tx = tx * tx * (3.0 - 2.0 * tx);
                double v00 = lattice(seed, oct, ix, iy), v10 = lattice(seed, oct, ix + 1, iy);
                double v01 = lattice(seed, oct, ix, iy + 1), v11 = lattice(seed, oct, ix + 1, iy + 1);
                double v = (v00 + (v10 - v00) * tx) * (1.0 - ty) + (v01 + (v11 - v01) * tx) * ty;
                o[(size_t)y * w + x] += (float)(amp * v);
            }
        }
    }
    float lo = o[0], hi = o[0];
    for (size_t i = 0; i < n; i++) {
        lo = o[i] < lo ? o[i] : lo;
        hi = o[i] > hi ? o[i] : hi;
    }
    float span = hi > lo ? hi - lo : 1.0f;
    for (size_t i = 0; i < n; i++)
        o[i] = (o[i] - lo) / span;
}

/* Colour noise: a shared field plus one per plane (60/40), each plane
 * stretched to [0, 1]. */
static void texture_noise_planes(float **o, int nch, int w, int h, uint64_t seed, double hurst)
{
    texture_noise(o[0], w, h, seed, hurst);
    if (nch == 1)
        return;
    size_t n = (size_t)w * h;
    float *own = xmalloc(sizeof(float) * n);
    for (int c = nch - 1; c >= 0; c--) {
        texture_noise(own, w, h, mix64(seed + 0x5EED0000ULL + (uint64_t)c), hurst);
        float lo = INFINITY, hi = -INFINITY;
        for (size_t i = 0; i < n; i++) {
            float v = 0.6f * o[0][i] + 0.4f * own[i];
            o[c][i] = v; /* o[0] is read before it is overwritten: c = 0 comes last */
            lo = v < lo ? v : lo;
            hi = v > hi ? v : hi;
        }
        float span = hi > lo ? hi - lo : 1.0f;
        for (size_t i = 0; i < n; i++)
            o[c][i] = (o[c][i] - lo) / span;
    }
    free(own);
}

/* Lines of random words in the built-in font at random scales, each line
 * its own light background and dark ink. */
static void texture_text(float **o, int nch, int w, int h, rng_t *r)
{
    int y = 0;
    while (y < h) {
        int scale = 1 + (int)(rng_uniform(r) * 4.0); /* 1..4 px per font pixel */
        int lh = 9 * scale;
        float bg[3], ink[3];
        bg[0] = (float)(0.6 + 0.4 * rng_uniform(r));
        ink[0] = (float)(0.3 * rng_uniform(r));
        for (int c = 1; c < nch; c++) { /* tinted paper and ink */
            bg[c] = (float)(bg[0] * (0.8 + 0.2 * rng_uniform(r)));
            ink[c] = (float)(ink[0] + 0.2 * rng_uniform(r));
        }
        for (int c = 0; c < nch; c++)
            for (int yy = y; yy < y + lh && yy < h; yy++)
                for (int x = 0; x < w; x++)
                    o[c][(size_t)yy * w + x] = bg[c];
        int x = -(int)(rng_uniform(r) * 6.0 * scale);
        int word = 0, wlen = 2 + (int)(rng_uniform(r) * 8.0);
        while (x < w) {
            if (word == wlen) { /* a space, then a new word */
                x += 6 * scale;
                word = 0;
                wlen = 2 + (int)(rng_uniform(r) * 8.0);
                continue;
            }
            int g = (int)(rng_uniform(r) * 36.0);
            for (int row = 0; row < 7; row++)
                for (int col = 0; col < 5; col++) {
                    if (!(font5x7[g][row] >> (4 - col) & 1))
                        continue;
                    for (int sy = 0; sy < scale; sy++)
                        for (int sx = 0; sx < scale; sx++) {
                            int px = x + col * scale + sx, py = y + scale + row * scale + sy;
                            if (px >= 0 && px < w && py < h)
                                for (int c = 0; c < nch; c++)
                                    o[c][(size_t)py * w + px] = ink[c];
                        }
                }
            x += 6 * scale;
            word++;
        }
        y += lh;
    }
}

/* A woven-looking periodic pattern: the product of two smoothed square
 * waves of period `period` px along axes turned by `angle` degrees, so the
 * image repeats on a square lattice (and has the harmonics real fabrics,
 * tiles and bricks have). 5% dead-leaves keeps the spectrum from being a
 * pure comb. Colour: per-plane gain and offset. */
static void texture_periodic(float **o, int nch, int w, int h, double period, double angle, rng_t *r)
{
    double ca = cos(angle * PI / 180.0), sa = sin(angle * PI / 180.0), k = 2.0 * PI / period;
    float *leaf[1];
    size_t n = (size_t)w * h;
    leaf[0] = xmalloc(sizeof(float) * n);
    texture_leaves(leaf, 1, w, h, r);
    double gain[3] = {1, 1, 1}, off[3] = {0, 0, 0};
    for (int c = 0; c < nch && nch == 3; c++) {
        gain[c] = 0.7 + 0.3 * rng_uniform(r);
        off[c] = 0.15 * rng_uniform(r);
    }
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double u = x * ca + y * sa, v = -x * sa + y * ca;
            double a = tanh(3.0 * cos(k * u)), b = tanh(3.0 * cos(k * v));
            double g = 0.5 + 0.45 * a * b;
            size_t i = (size_t)y * w + x;
            g = 0.95 * g + 0.05 * leaf[0][i];
            for (int c = 0; c < nch; c++)
                o[c][i] = (float)(off[c] + gain[c] * g * (1.0 - off[c]));
        }
    free(leaf[0]);
}

/* Flat, untextured regions: `count` rectangles (sides size .. size + 0.15
 * of the short side) painted with one colour each over the texture; mask gets 1 there. */
static void flat_regions(float **o, int nch, int w, int h, long count, double size, rng_t *r, unsigned char *mask)
{
    int s = w < h ? w : h;
    memset(mask, 0, (size_t)w * h);
    for (long k = 0; k < count; k++) {
        int rw = (int)(s * (size + 0.15 * rng_uniform(r))), rh = (int)(s * (size + 0.15 * rng_uniform(r)));
        rw = rw > w ? w : rw;
        rh = rh > h ? h : rh;
        int x0 = (int)((w - rw) * rng_uniform(r)), y0 = (int)((h - rh) * rng_uniform(r));
        float v[3];
        v[0] = (float)(0.2 + 0.6 * rng_uniform(r));
        for (int c = 1; c < nch; c++)
            v[c] = (float)(v[0] * (0.8 + 0.4 * rng_uniform(r)));
        for (int y = y0; y < y0 + rh; y++)
            for (int x = x0; x < x0 + rw; x++) {
                for (int c = 0; c < nch; c++)
                    o[c][(size_t)y * w + x] = v[c] > 1.0f ? 1.0f : v[c];
                mask[(size_t)y * w + x] = 1;
            }
    }
}

/* A texture file: PGM or PPM scaled to [0, 1]; grey from colour by Rec. 601
 * luma, colour from grey by copying. */
static void texture_file(const char *path, float **o, int nch, int w, int h)
{
    img_t img;
    read_pnm(path, &img);
    if (img.width != w || img.height != h)
        die("%s is %dx%d but the scene is %dx%d", path, img.width, img.height, w, h);
    size_t n = (size_t)w * h;
    for (size_t i = 0; i < n; i++) {
        double v[3];
        for (int c = 0; c < img.channels; c++) {
            size_t k = i * (size_t)img.channels + (size_t)c;
            v[c] = (img.bytes == 1 ? ((const uint8_t *)img.data)[k] : ((const uint16_t *)img.data)[k]) /
                   (double)img.maxval;
        }
        if (nch == 1)
            o[0][i] = (float)(img.channels == 3 ? 0.299 * v[0] + 0.587 * v[1] + 0.114 * v[2] : v[0]);
        else
            for (int c = 0; c < 3; c++)
                o[c][i] = (float)(img.channels == 3 ? v[c] : v[0]);
    }
    img_free(&img);
}

/* ----------------------------------------------------------- depth maps */

static void depth_map(float *z, int w, int h, const char *shape, double znear, double zfar, long bands)
{
    if (ends_with(shape, ".pfm")) {
        float *d;
        int dw, dh;
        read_pfm1(shape, &d, &dw, &dh);
        if (dw != w || dh != h)
            die("%s is %dx%d but the scene is %dx%d", shape, dw, dh, w, h);
        for (size_t i = 0; i < (size_t)w * h; i++) {
            if (!isfinite(d[i]) || d[i] <= 0.0f)
                die("%s: depth %g at pixel %zu is not a distance in mm", shape, d[i], i);
            z[i] = (float)(floor(d[i] * 2.0 + 0.5) / 2.0);
        }
        free(d);
        return;
    }
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double v;
            if (strcmp(shape, "steps") == 0) {
                long k = (long)x * bands / w;
                v = bands > 1 ? znear + (zfar - znear) * k / (bands - 1) : znear;
            } else if (strcmp(shape, "slant") == 0) {
                v = znear + (zfar - znear) * (x + 0.5) / w;
            } else { /* sphere: a spherical cap (sphere radius 1.25× the cap's) in front of a plane at zfar */
                double R = 0.35 * (w < h ? w : h), Rs = 1.25 * R;
                double dx = x - (w - 1) / 2.0, dy = y - (h - 1) / 2.0, rr = dx * dx + dy * dy;
                double base = sqrt(Rs * Rs - R * R), top = Rs - base;
                v = zfar;
                if (rr < R * R)
                    v = zfar - (zfar - znear) * (sqrt(Rs * Rs - rr) - base) / top;
            }
            z[(size_t)y * w + x] = (float)(floor(v * 2.0 + 0.5) / 2.0); /* 0.5 mm: the kernel cache's step */
        }
}

/* ------------------------------------------------------ image formation */

/*
 * out = Σ_s o(s) · k_{idx(s)}(x − s) over sources s in the image extended by
 * the kernel radius R with the mirrored texture (and depth), so every image
 * pixel receives light from all sides. Kernels are (2R+1)² and centred;
 * kidx == NULL uses kernels[0] everywhere. A scatter: each source adds its
 * whole kernel, which keeps the loop a contiguous multiply-add per row.
 */
static void form_image(const float *o, const int32_t *kidx, int w, int h, float *const *kernels, int R, float *out,
                       const char *what)
{
    int K = 2 * R + 1, pw = w + 2 * R, ph = h + 2 * R, aw = w + 4 * R, ah = h + 4 * R;
    float *acc = xcalloc((size_t)aw * (size_t)ah, sizeof(float));
    for (int sy = 0; sy < ph; sy++) {
        int yy = mirror(sy - R, h);
        for (int sx = 0; sx < pw; sx++) {
            size_t si = (size_t)yy * w + mirror(sx - R, w);
            float v = o[si];
            if (v == 0.0f)
                continue;
            const float *k = kernels[kidx ? kidx[si] : 0];
            float *a = acc + (size_t)sy * aw + sx;
            for (int ky = 0; ky < K; ky++) {
                float *ar = a + (size_t)ky * aw;
                const float *kr = k + (size_t)ky * K;
                for (int kx = 0; kx < K; kx++)
                    ar[kx] += v * kr[kx];
            }
        }
        if ((sy & 31) == 31 || sy == ph - 1)
            progress(what, sy + 1, ph);
    }
    for (int y = 0; y < h; y++)
        memcpy(out + (size_t)y * w, acc + (size_t)(y + 2 * R) * aw + 2 * R, sizeof(float) * (size_t)w);
    free(acc);
}

/* ----------------------------------------------------------------- scene */

/* Kernels for every 0.5 mm depth quantum in the map at the model's current
 * wavelength (two-lobe model), each normalised to sum 1. */
static float **render_kernels(psf_model *m, long qlo, long nk, const int32_t *used, int R)
{
    int K = 2 * R + 1;
    float **kern = xcalloc((size_t)nk, sizeof(float *));
    for (long q = 0; q < nk; q++) {
        if (!used[q])
            continue; /* unused entries stay NULL and are never indexed */
        kern[q] = xmalloc(sizeof(float) * (size_t)K * K);
        psf_render(m, (q + qlo) / 2.0, R, R, kern[q], K, K);
        double s = 0.0;
        for (int i = 0; i < K * K; i++)
            s += kern[q][i];
        for (int i = 0; i < K * K; i++)
            kern[q][i] = (float)(kern[q][i] / s);
    }
    return kern;
}

static int pow2_at_least(int v)
{
    int p = 1;
    while (p < v)
        p <<= 1;
    return p;
}

/* The whole nfft² PSF field (centred) at depth quantum q, or the clear lens
 * in focus for q < 0. */
static const double *psf_field(psf_model *m, long q)
{
    if (q < 0)
        pupil_psf(&m->clear, m->op.z0_mm, 0.0, 0.0, m->buf);
    else
        pupil_psf(&m->pupil, q / 2.0, 0.0, 0.0, m->buf);
    return m->buf;
}

/*
 * Layered image formation with the Fourier-optics PSF, Σ_k (mask_k·o) ∗ h(z_k)
 * with h over its whole nfft² field (side lobes and diffraction tails), in
 * two parts:
 *  - near: |dx|, |dy| ≤ R1 (lobes and first rings), exact for every 0.5 mm
 *    depth quantum, by direct summation (form_image);
 *  - far: the rest of the field, by FFT convolution per depth node. With at
 *    most 24 distinct depths the nodes are those depths (exact); otherwise
 *    nodes every `far_step` quanta with hat weights, i.e. the far field is
 *    interpolated linearly in z between nodes.
 * kidx == NULL: one kernel (the clear lens in focus, q_clear < 0) everywhere.
 * Sources beyond the border are the mirrored texture and depth.
 */
static void form_optics(psf_model *m, const float *o, const int32_t *kidx, long qlo, long nk, const int32_t *used,
                        int w, int h, int R1, long far_step, float *out, const char *what)
{
    const int n = m->cgh.n, Rf = n / 2, K1 = 2 * R1 + 1;
    const int ew = w + 2 * Rf, eh = h + 2 * Rf, nx = pow2_at_least(ew), ny = pow2_at_least(eh);
    const long nq = kidx ? nk : 1;
    char label[96];

    /* near kernels */
    float **near = xcalloc((size_t)nq, sizeof(float *));
    for (long q = 0; q < nq; q++) {
        if (kidx && !used[q])
            continue;
        const double *f = psf_field(m, kidx ? q + qlo : -1);
        near[q] = xmalloc(sizeof(float) * (size_t)K1 * K1);
        for (int i = 0; i < K1; i++)
            for (int j = 0; j < K1; j++)
                near[q][(size_t)i * K1 + j] = (float)f[(size_t)(n / 2 - R1 + i) * n + n / 2 - R1 + j];
        snprintf(label, sizeof label, "%s: PSFs", what);
        progress(label, q + 1, nq);
    }
    form_image(o, kidx, w, h, near, R1, out, what);
    for (long q = 0; q < nq; q++)
        free(near[q]);
    free(near);

    /* far-field nodes (in quanta, relative to qlo) */
    long *node = xmalloc(sizeof(long) * (size_t)(nq + 2)), nn = 0, distinct = 0;
    for (long q = 0; q < nq; q++)
        distinct += !kidx || used[q];
    int exact = distinct <= 24;
    if (exact) {
        for (long q = 0; q < nq; q++)
            if (!kidx || used[q])
                node[nn++] = q;
    } else {
        long qa = 0, qb = nq - 1;
        while (!used[qa])
            qa++;
        while (!used[qb])
            qb--;
        for (long q = qa; q < qb; q += far_step)
            node[nn++] = q;
        node[nn++] = qb;
    }

    cfft_plan px, py;
    if (cfft_init(&px, nx) != 0 || cfft_init(&py, ny) != 0)
        die("out of memory (FFT %dx%d)", nx, ny);
    size_t nxy = (size_t)nx * ny;
    cpx *acc = xcalloc(nxy, sizeof(cpx)), *tw = xmalloc(sizeof(cpx) * nxy), *kw = xmalloc(sizeof(cpx) * nxy);
    snprintf(label, sizeof label, "%s: far field", what);
    for (long g = 0; g < nn; g++) {
        /* the PSF outside the near square, centred at (Rf, Rf) of kw: the
         * result comes out shifted by (Rf, Rf), which the crop undoes */
        const double *f = psf_field(m, kidx ? node[g] + qlo : -1);
        memset(kw, 0, sizeof(cpx) * nxy);
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                if (abs(i - n / 2) <= R1 && abs(j - n / 2) <= R1)
                    continue;
                kw[(size_t)i * nx + j].re = f[(size_t)i * n + j];
            }
        cfft_2d(&px, &py, kw, 0, 0, n, 0);
        /* this node's share of the (mirror-extended) texture */
        memset(tw, 0, sizeof(cpx) * nxy);
        for (int y = 0; y < eh; y++) {
            int yy = mirror(y - Rf, h);
            for (int x = 0; x < ew; x++) {
                size_t si = (size_t)yy * w + mirror(x - Rf, w);
                double wt = 1.0;
                if (kidx) {
                    long q = kidx[si];
                    if (exact) {
                        wt = q == node[g];
                    } else {
                        long a = g > 0 ? node[g - 1] : node[g], c = g + 1 < nn ? node[g + 1] : node[g];
                        if (q == node[g])
                            wt = 1.0;
                        else if (q > a && q < node[g])
                            wt = (double)(q - a) / (node[g] - a);
                        else if (q > node[g] && q < c)
                            wt = (double)(c - q) / (c - node[g]);
                        else
                            wt = 0.0;
                    }
                }
                tw[(size_t)y * nx + x].re = wt * o[si];
            }
        }
        cfft_2d(&px, &py, tw, 0, 0, eh, 0);
        for (size_t k = 0; k < nxy; k++) {
            double re = tw[k].re * kw[k].re - tw[k].im * kw[k].im;
            double im = tw[k].re * kw[k].im + tw[k].im * kw[k].re;
            acc[k].re += re;
            acc[k].im += im;
        }
        progress(label, g + 1, nn + 1);
    }
    /* only rows [2Rf, 2Rf + h) are read back */
    cfft_2d(&px, &py, acc, 1, 2 * Rf, 2 * Rf + h, 1);
    progress(label, nn + 1, nn + 1);
    const double norm = 1.0 / (double)nxy;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            out[(size_t)y * w + x] += (float)(acc[(size_t)(y + 2 * Rf) * nx + x + 2 * Rf].re * norm);
    cfft_free(&px);
    cfft_free(&py);
    free(acc);
    free(tw);
    free(kw);
    free(node);
}

/* Bilinear demosaic of an RGGB mosaic (PGM) into a PPM at the same maxval:
 * every missing sample is the mean of the same colour's samples in its 3×3
 * neighbourhood, the textbook reference a coded Bayer frame is judged by. */
static void demosaic_rggb(const char *in, const char *out)
{
    img_t m;
    read_pnm(in, &m);
    if (m.channels != 1)
        die("%s: expected a grey mosaic", in);
    int w = m.width, h = m.height;
    size_t n = (size_t)w * h;
    float *pl[3];
    for (int c = 0; c < 3; c++)
        pl[c] = xmalloc(sizeof(float) * n);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            for (int c = 0; c < 3; c++) {
                double s = 0.0;
                int k = 0;
                for (int dy = -1; dy <= 1; dy++)
                    for (int dx = -1; dx <= 1; dx++) {
                        int yy = y + dy, xx = x + dx;
                        if (yy < 0 || yy >= h || xx < 0 || xx >= w)
                            continue;
                        int cc = (yy & 1) == 0 ? ((xx & 1) == 0 ? 0 : 1) : ((xx & 1) == 0 ? 1 : 2);
                        if (cc != c)
                            continue;
                        size_t i = (size_t)yy * w + xx;
                        double v = m.bytes == 1 ? ((uint8_t *)m.data)[i] : ((uint16_t *)m.data)[i];
                        if (dx == 0 && dy == 0) { /* a sample of its own: no interpolation */
                            s = v;
                            k = 1;
                            dy = dx = 2;
                            break;
                        }
                        s += v;
                        k++;
                    }
                pl[c][(size_t)y * w + x] = (float)(k ? s / k : 0.0);
            }
    write_pnm(out, pl, 3, w, h, m.maxval);
    for (int c = 0; c < 3; c++)
        free(pl[c]);
    img_free(&m);
}

static int cmd_scene(int argc, char **argv)
{
    psf_model m;
    psf_model_default(&m);
    const char *out = NULL, *texture = "leaves", *shape = "steps", *bayer = NULL, *wls = "625,540,465";
    long size[2] = {512, 512}, bits = 8, seed = 1, bands = 4, flat = 0, near_r = 24, far_step = 10;
    double znear = 960.0, zfar = 1040.0, photons = 1800.0, read_noise = 2.0, background = 0.0;
    double lo = 0.05, hi = 0.95, hurst = 0.4, period = 16.0, flat_size = 0.35, period_angle = 20.0, lambda = 0.0, wl[3];
    int rgb = 0;
    opt_table t = {.n = 0, .cmd = "scene"};
    opt_add(&t, "out", OPT_STR, &out, 0, 0);
    opt_add(&t, "size", OPT_WXH, size, 16, 16384);
    opt_add(&t, "texture", OPT_STR, &texture, 0, 0);
    opt_add(&t, "shape", OPT_STR, &shape, 0, 0);
    opt_add(&t, "bands", OPT_INT, &bands, 1, 64);
    opt_add(&t, "z-near", OPT_DBL, &znear, 1.0, 1e6);
    opt_add(&t, "z-far", OPT_DBL, &zfar, 1.0, 1e6);
    opt_add(&t, "photons", OPT_DBL, &photons, 1e-3, 1e9);
    opt_add(&t, "background", OPT_DBL, &background, 0.0, 1e9);
    opt_add(&t, "read-noise", OPT_DBL, &read_noise, 0.0, 1e6);
    opt_add(&t, "contrast-lo", OPT_DBL, &lo, 0.0, 1.0);
    opt_add(&t, "contrast-hi", OPT_DBL, &hi, 0.0, 1.0);
    opt_add(&t, "hurst", OPT_DBL, &hurst, 0.0, 2.0);
    opt_add(&t, "period", OPT_DBL, &period, 2.0, 4096.0);
    opt_add(&t, "period-angle", OPT_DBL, &period_angle, -360.0, 360.0);
    opt_add(&t, "flat", OPT_INT, &flat, 0, 16);
    opt_add(&t, "flat-size", OPT_DBL, &flat_size, 0.01, 1.0);
    opt_add(&t, "bits", OPT_INT, &bits, 8, 16);
    opt_add(&t, "seed", OPT_INT, &seed, 0, 2147483647.0);
    opt_add(&t, "rgb", OPT_FLAG, &rgb, 0, 0);
    opt_add(&t, "bayer", OPT_STR, &bayer, 0, 0);
    opt_add(&t, "wavelength", OPT_DBL, &lambda, 200.0, 3000.0);
    opt_add(&t, "wavelengths", OPT_STR, &wls, 0, 0);
    opt_add(&t, "near-radius", OPT_INT, &near_r, 2, 1000);
    opt_add(&t, "far-step", OPT_INT, &far_step, 1, 1000);
    opt_add_psf(&t, &m);
    opt_parse(&t, argc, argv, 2, NULL, 0);
    if (!out)
        die("scene: --out DIR is required");
    if (bits != 8 && bits != 10 && bits != 12 && bits != 16)
        die("--bits: expected 8, 10, 12 or 16, got %ld", bits);
    int tex_file = ends_with(texture, ".pgm") || ends_with(texture, ".ppm");
    if (!tex_file && strcmp(texture, "leaves") && strcmp(texture, "noise") && strcmp(texture, "text") &&
        strcmp(texture, "periodic"))
        die("--texture: expected leaves, noise, text, periodic or a .pgm/.ppm file, got '%s'", texture);
    if (!ends_with(shape, ".pfm") && strcmp(shape, "steps") && strcmp(shape, "slant") && strcmp(shape, "sphere"))
        die("--shape: expected steps, slant, sphere or a .pfm depth map (mm), got '%s'", shape);
    if (zfar < znear)
        die("scene: --z-far (%g) must not be below --z-near (%g)", zfar, znear);
    if (hi < lo)
        die("scene: --contrast-hi must not be below --contrast-lo");
    if (bayer && strcmp(bayer, "RGGB") != 0)
        die("--bayer: only RGGB is simulated, got '%s'", bayer);
    if (bayer)
        rgb = 1;
    psf_check(&t, &m);
    if ((rgb || lambda > 0) && m.kind != PSF_OPTICS)
        die("scene: colour and --wavelength need the optics model (the two-lobe PSF has no wavelength)");
    if (rgb && lambda > 0)
        die("scene: --wavelength sets the grey scene's wavelength; colour scenes use --wavelengths");
    parse_wavelengths(wls, wl);

    int w = (int)size[0], h = (int)size[1], nch = rgb ? 3 : 1;
    if (tex_file) { /* the file decides the size */
        img_t probe;
        read_pnm(texture, &probe);
        w = probe.width;
        h = probe.height;
        img_free(&probe);
    }
    if (bayer && (w % 2 || h % 2))
        die("scene: a Bayer mosaic needs even sides, got %dx%d", w, h);
    size_t n = (size_t)w * h;
    int maxval = (1 << bits) - 1;
    double gain = maxval / photons; /* DN per photon: `photons` is full scale */
    double t0 = tool_now();

    /* Texture, mapped into [lo, hi] of full scale to leave headroom for noise. */
    float *o[3] = {NULL, NULL, NULL};
    for (int c = 0; c < nch; c++)
        o[c] = xmalloc(sizeof(float) * n);
    rng_t rt;
    rng_seed(&rt, (uint64_t)seed, 0x5445585400000000ULL);
    if (tex_file)
        texture_file(texture, o, nch, w, h);
    else if (strcmp(texture, "leaves") == 0)
        texture_leaves(o, nch, w, h, &rt);
    else if (strcmp(texture, "noise") == 0)
        texture_noise_planes(o, nch, w, h, mix64((uint64_t)seed + 0x4E4F495345ULL), hurst);
    else if (strcmp(texture, "periodic") == 0)
        texture_periodic(o, nch, w, h, period, period_angle, &rt);
    else
        texture_text(o, nch, w, h, &rt);
    unsigned char *flat_mask = NULL;
    if (flat > 0) {
        rng_t rf;
        rng_seed(&rf, (uint64_t)seed, 0x464C415400000000ULL);
        flat_mask = xmalloc(n);
        flat_regions(o, nch, w, h, flat, flat_size, &rf, flat_mask);
    }
    for (int c = 0; c < nch; c++)
        for (size_t i = 0; i < n; i++)
            o[c][i] = (float)(lo + (hi - lo) * o[c][i]);

    float *z = xmalloc(sizeof(float) * n);
    depth_map(z, w, h, shape, znear, zfar, bands);

    /* Kernel cache over the 0.5 mm depth steps present in the map. */
    long qlo = lround(z[0] * 2.0), qhi = qlo;
    for (size_t i = 0; i < n; i++) {
        long q = lround(z[i] * 2.0);
        qlo = q < qlo ? q : qlo;
        qhi = q > qhi ? q : qhi;
    }
    long nk = qhi - qlo + 1;
    int32_t *kidx = xmalloc(sizeof(int32_t) * n), *used = xcalloc((size_t)nk, sizeof(int32_t));
    for (size_t i = 0; i < n; i++) {
        kidx[i] = (int32_t)(lround(z[i] * 2.0) - qlo);
        used[kidx[i]] = 1;
    }

    /* One PSF per channel: the grey scene at `lambda` (default: design),
     * colour at the three wavelengths, each through the same element. */
    float *img[3] = {NULL, NULL, NULL}, *af[3] = {NULL, NULL, NULL};
    int R = 0;
    double chl[3] = {lambda, 0, 0};
    if (rgb)
        memcpy(chl, wl, sizeof chl);
    if (m.kind == PSF_OPTICS) {
        psf_prepare(&m, chl[0]);
        R = (int)(near_r < m.cgh.n / 2 - 1 ? near_r : m.cgh.n / 2 - 1);
    } else {
        R = psf_support(&m, qlo / 2.0, qhi / 2.0);
    }
    int K = 2 * R + 1;
    for (int c = 0; c < nch; c++) {
        char what[64];
        psf_prepare(&m, chl[c]);
        chl[c] = m.kind == PSF_OPTICS ? m.lambda_nm : 0.0;
        img[c] = xmalloc(sizeof(float) * n);
        af[c] = xmalloc(sizeof(float) * n);
        snprintf(what, sizeof what, "coded image%s%s", rgb ? " " : "", rgb ? channel_names[c] : "");
        if (m.kind == PSF_OPTICS) {
            form_optics(&m, o[c], kidx, qlo, nk, used, w, h, R, far_step, img[c], what);
            snprintf(what, sizeof what, "all-in-focus image%s%s", rgb ? " " : "", rgb ? channel_names[c] : "");
            form_optics(&m, o[c], NULL, qlo, nk, used, w, h, R, far_step, af[c], what);
            continue;
        }
        float **kern = render_kernels(&m, qlo, nk, used, R);
        form_image(o[c], kidx, w, h, kern, R, img[c], what);
        for (long q = 0; q < nk; q++)
            free(kern[q]);
        free(kern);
        /* the lens without the element, every depth in focus */
        float *fk = xmalloc(sizeof(float) * (size_t)K * K);
        psf_render_focus(&m, R, R, fk, K, K);
        double s = 0.0;
        for (int i = 0; i < K * K; i++)
            s += fk[i];
        for (int i = 0; i < K * K; i++)
            fk[i] = (float)(fk[i] / s);
        snprintf(what, sizeof what, "all-in-focus image");
        form_image(o[c], NULL, w, h, &fk, R, af[c], what);
        free(fk);
    }

    /* Shot noise on the expected photon count, read noise on top, then DN. */
    rng_t rn;
    rng_seed(&rn, (uint64_t)seed, 0x4E4F495300000000ULL);
    float *mosaic = NULL;
    double mean_e = 0.0;
    for (int c = 0; c < nch; c++)
        for (size_t i = 0; i < n; i++)
            mean_e += photons * img[c][i] / ((double)n * nch);
    if (bayer) {
        /* RGGB: R at (even row, even col), B at (odd, odd), G elsewhere;
         * each photosite samples its own channel's image. */
        mosaic = xmalloc(sizeof(float) * n);
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                size_t i = (size_t)y * w + x;
                int c = (y & 1) == 0 ? ((x & 1) == 0 ? 0 : 1) : ((x & 1) == 0 ? 1 : 2);
                double e = rng_poisson(&rn, photons * img[c][i] + background) + read_noise * rng_gauss(&rn);
                mosaic[i] = (float)(e * gain);
            }
    }
    /* The full-colour (or grey) coded image; with a mosaic, this is what
     * three sensors would record, a reference for PSNR. */
    rng_t rn2;
    rng_seed(&rn2, (uint64_t)seed, bayer ? 0x4E4F495300000001ULL : 0x4E4F495300000000ULL);
    for (int c = 0; c < nch; c++)
        for (size_t i = 0; i < n; i++) {
            rng_t *rr = bayer ? &rn2 : &rn;
            double e = rng_poisson(rr, photons * img[c][i] + background) + read_noise * rng_gauss(rr);
            img[c][i] = (float)(e * gain);
        }
    for (int c = 0; c < nch; c++)
        for (size_t i = 0; i < n; i++)
            af[c][i] = (float)((photons * af[c][i] + background) * gain);
    double snr = (mean_e + 0.0) / sqrt(mean_e + background + read_noise * read_noise);

    mkdir_p(out);
    char path[4096], err[512];
    const char *ext = nch == 3 ? "ppm" : "pgm", *codedname = bayer ? "coded_rgb" : "coded";
    char name[64];
    if (bayer) {
        char dm[4096];
        join(path, sizeof path, out, "coded.pgm");
        write_pgm(path, mosaic, w, h, maxval);
        join(dm, sizeof dm, out, "coded_demosaic.ppm");
        demosaic_rggb(path, dm);
    }
    snprintf(name, sizeof name, "%s.%s", codedname, ext);
    join(path, sizeof path, out, name);
    write_pnm(path, img, nch, w, h, maxval);
    snprintf(name, sizeof name, "allfocus.%s", ext);
    join(path, sizeof path, out, name);
    write_pnm(path, af, nch, w, h, maxval);
    for (int c = 0; c < nch; c++)
        for (size_t i = 0; i < n; i++)
            af[c][i] = (float)((photons * o[c][i] + background) * gain);
    snprintf(name, sizeof name, "texture.%s", ext);
    join(path, sizeof path, out, name);
    write_pnm(path, af, nch, w, h, maxval);
    join(path, sizeof path, out, "truth_depth.pfm");
    if (pfm_write(path, z, w, h, 1, err, sizeof err) != 0)
        die("%s", err);
    if (flat_mask) {
        for (size_t i = 0; i < n; i++)
            af[0][i] = flat_mask[i] ? 255.0f : 0.0f;
        join(path, sizeof path, out, "flat.pgm");
        write_pgm(path, af[0], w, h, 255);
    }

    join(path, sizeof path, out, "params.txt");
    FILE *pf = xfopen(path, "w");
    fprintf(pf, "kind scene\nseed %ld\nsize %dx%d\ntexture %s\nshape %s\n", seed, w, h, texture, shape);
    if (strcmp(shape, "steps") == 0)
        fprintf(pf, "bands %ld\n", bands);
    if (strcmp(texture, "periodic") == 0)
        fprintf(pf, "period %.6g px at %.6g deg\n", period, period_angle);
    if (flat)
        fprintf(pf, "flat_regions %ld (flat.pgm)\n", flat);
    fprintf(pf, "z_near %.6g mm\nz_far %.6g mm\nz_quantum 0.5 mm\n", znear, zfar);
    fprintf(pf, "channels %s\n",
            bayer ? "RGB, Bayer RGGB mosaic in coded.pgm (bilinear demosaic in "
                    "coded_demosaic.ppm), three-sensor RGB in coded_rgb.ppm"
            : rgb ? "RGB"
                  : "grey");
    if (m.kind == PSF_OPTICS) {
        fprintf(pf, "wavelengths");
        for (int c = 0; c < nch; c++)
            fprintf(pf, " %.6g", chl[c]);
        fprintf(pf, " nm\n");
    }
    fprintf(pf, "photons %.6g at full scale\nbackground %.6g photons/px\nread_noise %.6g e\n", photons, background,
            read_noise);
    fprintf(pf, "snr_mean %.4g (mean signal over its noise)\n", snr);
    fprintf(pf, "texture_range %.6g .. %.6g of full scale\nbits %ld\ngain %.6g DN/photon\n", lo, hi, bits, gain);
    if (m.kind == PSF_OPTICS)
        fprintf(pf,
                "psf_field %dx%d (exact within %d px for every 0.5 mm step, the rest by FFT, nodes every %.3g mm)\n",
                m.cgh.n, m.cgh.n, R, far_step / 2.0);
    else
        fprintf(pf, "kernel %dx%d\n", K, K);
    psf_describe(pf, &m);
    xfclose(pf, path);
    char kdesc[96];
    if (m.kind == PSF_OPTICS)
        snprintf(kdesc, sizeof kdesc, "PSF field %dx%d (exact within %d px)", m.cgh.n, m.cgh.n, R);
    else
        snprintf(kdesc, sizeof kdesc, "two-lobe kernel %dx%d", K, K);
    printf("scene %dx%d %s, %s on %s, z %.6g..%.6g mm, SNR %.1f at the mean, %s, %.2f s\n", w, h,
           bayer ? "Bayer RGGB"
           : rgb ? "RGB"
                 : "grey",
           texture, shape, znear, zfar, snr, kdesc, tool_now() - t0);

    for (int c = 0; c < nch; c++) {
        free(o[c]);
        free(img[c]);
        free(af[c]);
    }
    free(mosaic);
    free(flat_mask);
    free(used);
    free(kidx);
    free(z);
    psf_release(&m);
    return 0;
}
/* ---------------------------------------------------------------- design */

/* PSFs across the range as a strip (columns: depths), one row per
 * wavelength, each tile scaled to its own peak. */
static void write_montage(psf_model *m, const double *lambdas, int nl, int cols, const char *path)
{
    const int T = 72, n = m->cgh.n;
    int W = T * cols, H = T * nl;
    float *v = xcalloc((size_t)W * H, sizeof(float));
    char err[512];
    for (int r = 0; r < nl; r++) {
        psf_prepare(m, lambdas[r]);
        for (int k = 0; k < cols; k++) {
            double z = m->op.znear_mm + (m->op.zfar_mm - m->op.znear_mm) * k / (cols - 1), mx = 0.0;
            pupil_psf(&m->pupil, z, 0.0, 0.0, m->buf);
            for (int i = 0; i < n * n; i++)
                mx = m->buf[i] > mx ? m->buf[i] : mx;
            for (int i = 1; i < T - 1; i++)
                for (int j = 1; j < T - 1; j++) {
                    int sy = i - T / 2 + n / 2, sx = j - T / 2 + n / 2;
                    if (sy >= 0 && sy < n && sx >= 0 && sx < n)
                        v[(size_t)(r * T + i) * W + k * T + j] = (float)(m->buf[(size_t)sy * n + sx] / mx);
                }
        }
    }
    if (preview_image_png(path, v, W, H, 1, 0.0f, 1.0f, err, sizeof err) != 0)
        die("%s", err);
    free(v);
}

static int cmd_design(int argc, char **argv)
{
    psf_model m;
    psf_model_default(&m);
    const char *out = NULL, *wls = "625,540,465";
    long nz = 33;
    double wl[3];
    opt_table t = {.n = 0, .cmd = "design"};
    opt_add(&t, "out", OPT_STR, &out, 0, 0);
    opt_add(&t, "report-planes", OPT_INT, &nz, 3, 10000);
    opt_add(&t, "wavelengths", OPT_STR, &wls, 0, 0);
    opt_add_psf(&t, &m);
    opt_parse(&t, argc, argv, 2, NULL, 0);
    if (!out)
        die("design: --out DIR is required");
    if (m.cgh_path || opt_was_set(&t, "psf"))
        die("design: --cgh/--psf do not apply (design writes DIR/cgh.pfm)");
    psf_check(&t, &m);
    parse_wavelengths(wls, wl);
    mkdir_p(out);

    char err[1024], path[4096];
    cgh_report rep;
    if (cgh_design(&m.cgh, &m.op, design_progress, &rep, err, sizeof err) != 0)
        die("%s", err);
    m.op = m.cgh.op;
    m.have_cgh = 1;
    m.buf = xmalloc(sizeof(double) * (size_t)m.cgh.n * m.cgh.n);

    join(path, sizeof path, out, "design.csv");
    FILE *csv = xfopen(path, "w");
    if (cgh_evaluate(&m.cgh, m.op.lambda_nm, (int)nz, &rep, csv, err, sizeof err) != 0)
        die("%s", err);
    cgh_report rc[3];
    for (int c = 0; c < 3; c++) {
        rc[c] = rep;
        /* the rows of the colour planes follow the design wavelength's, header-less */
        FILE *tmp = tmpfile();
        if (cgh_evaluate(&m.cgh, wl[c], (int)nz, &rc[c], tmp, err, sizeof err) != 0)
            die("%s", err);
        if (tmp) {
            char line[256];
            rewind(tmp);
            if (fgets(line, sizeof line, tmp)) /* the header */
                while (fgets(line, sizeof line, tmp))
                    fputs(line, csv);
            fclose(tmp);
        }
    }
    xfclose(csv, path);
    join(path, sizeof path, out, "cgh.pfm");
    if (cgh_save(&m.cgh, path, &rep, err, sizeof err) != 0)
        die("%s", err);
    double lam[4] = {m.op.lambda_nm, wl[0], wl[1], wl[2]};
    join(path, sizeof path, out, "psf_montage.png");
    write_montage(&m, lam, 4, 9, path);

    const optics_params *op = &m.op;
    double um = op->pixel_um, rl = 1.22 * op->lambda_nm * 1e-3 * op->fnum / um;
    join(path, sizeof path, out, "design.txt");
    FILE *rf = xfopen(path, "w");
    for (int pass = 0; pass < 2; pass++) {
        FILE *f = pass == 0 ? stdout : rf;
        fprintf(f, "element: phase-only, %.1f samples across the %.3g mm pupil (nfft %d), oversized %.2fx\n",
                2 * m.cgh.radius, 2 * optics_aperture_mm(op), op->nfft, op->oversize);
        fprintf(f, "optics: f %.4g mm, F/%.3g, %.3g um pixels, focus %.5g mm, design %.5g nm, range %.5g..%.5g mm\n",
                op->focal_mm, op->fnum, um, op->z0_mm, op->lambda_nm, op->znear_mm, op->zfar_mm);
        fprintf(f, "defocus over the range: %.2f .. %.2f rad at the pupil edge (W20 %.3f .. %.3f um)\n",
                optics_defocus_rad(op, op->znear_mm, op->lambda_nm), optics_defocus_rad(op, op->zfar_mm, op->lambda_nm),
                optics_defocus_rad(op, op->znear_mm, op->lambda_nm) * op->lambda_nm * 1e-3 / (2 * PI),
                optics_defocus_rad(op, op->zfar_mm, op->lambda_nm) * op->lambda_nm * 1e-3 / (2 * PI));
        fprintf(f,
                "start: Gauss-Laguerre (p,l) = (0,2) (1,4) (2,6) (3,8) (4,10), equal energy, waist %.3f pupil radii\n",
                m.cgh.waist);
        fprintf(f,
                "multi-plane Gerchberg-Saxton: %d planes, %d iterations, window >= %.2g of the peak, push %.2g: "
                "%.1f%% -> %.1f%% of the light in the windows, %.2f s\n",
                op->planes, op->iters, op->window, op->push, 100 * rep.gs_start, 100 * rep.gs_end, rep.seconds);
        fprintf(f,
                "rotation: %.1f deg over %.5g..%.5g mm (%.3f deg/mm mean, %.3f deg/mm at %.5g mm), straight-line RMS "
                "%.2f deg\n",
                rep.rotation_deg, op->znear_mm, op->zfar_mm, rep.rotation_deg / (op->zfar_mm - op->znear_mm),
                rep.rate_deg_mm, op->z0_mm, rep.lin_rms_deg);
        fprintf(f, "lobe separation: %.2f px = %.1f um at %.5g mm; %.2f .. %.2f px over the range\n", rep.sep_focus_px,
                rep.sep_focus_px * um, op->z0_mm, rep.sep_min_px, rep.sep_max_px);
        fprintf(f,
                "two main lobes (discs of 1.22 lambda F# = %.2f px): %.1f%% of the energy at %.5g mm, min %.1f%%, mean "
                "%.1f%% (a clear pupil's Airy disc: %.1f%%)\n",
                rl, 100 * rep.share_focus, op->z0_mm, 100 * rep.share_min, 100 * rep.share_mean, 100 * rep.clear_share);
        fprintf(f, "brightest pixel: at least %.3f of the clear lens's in-focus peak over the range\n",
                rep.peak_ratio_min);
        for (int c = 0; c < 3; c++)
            fprintf(f,
                    "at %.0f nm (%s): rotation %.1f deg, separation %.2f px at focus (%.2f .. %.2f), lobes %.1f%% at "
                    "focus, min %.1f%%\n",
                    wl[c], channel_names[c], rc[c].rotation_deg, rc[c].sep_focus_px, rc[c].sep_min_px, rc[c].sep_max_px,
                    100 * rc[c].share_focus, 100 * rc[c].share_min);
    }
    xfclose(rf, path);
    printf("wrote %s/cgh.pfm (phase, radians), cgh.txt, cgh.pgm, cgh.png, design.txt, design.csv, "
           "psf_montage.png\n",
           out);
    psf_release(&m);
    return 0;
}
/* --------------------------------------------------------------- compare */

typedef struct {
    double lo, hi; /* truth depth range of the band, mm */
    long n, nvalid, w1, w2;
    double sumsq, sum, worst;
} band_stat;

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

static double median_of(float *v, size_t n)
{
    if (n == 0)
        return NAN;
    qsort(v, n, sizeof(float), cmp_float);
    return n & 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static double pct(long a, long b)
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
        qsort(distinct, (size_t)nd, sizeof(float), cmp_float);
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
static double psnr_files(const char *img, const char *target, long margin)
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

static int cmd_compare(int argc, char **argv)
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

/* --------------------------------------------------------------- montage */

/* The README's picture: coded | depth (colour, NaN black) | restored, side
 * by side with a white gap. */
static int cmd_montage(int argc, char **argv)
{
    const char *pos[4];
    double zlo = 950.0, zhi = 1050.0;
    opt_table t = {.n = 0, .cmd = "montage"};
    opt_add(&t, "zmin", OPT_DBL, &zlo, -1e30, 1e30);
    opt_add(&t, "zmax", OPT_DBL, &zhi, -1e30, 1e30);
    int np = opt_parse(&t, argc, argv, 2, pos, 4);
    if (np != 4)
        die("montage: usage: %s montage OUT.png CODED.pgm DEPTH.pfm RESTORED.pgm [--zmin Z --zmax Z]", PROG);
    char err[512];
    img_t a, c;
    float *d;
    int w, h, ch;
    if (img_read_pnm(pos[1], &a, err, sizeof err) != 0 || pfm_read(pos[2], &d, &w, &h, &ch, err, sizeof err) != 0 ||
        img_read_pnm(pos[3], &c, err, sizeof err) != 0)
        die("%s", err);
    if (a.width != w || c.width != w || a.height != h || c.height != h || ch != 1)
        die("montage: the three images differ in size");
    const int gap = 8, W = 3 * w + 2 * gap;
    float *out = malloc(sizeof *out * (size_t)W * h * 3);
    if (!out)
        die("out of memory");
    for (int y = 0; y < h; y++)
        for (int x = 0; x < W; x++) {
            float *o = out + ((size_t)y * W + x) * 3;
            int panel = x / (w + gap), px = x % (w + gap);
            if (px >= w) { o[0] = o[1] = o[2] = 255.0f; continue; }
            size_t i = (size_t)y * w + px;
            const img_t *g = panel == 0 ? &a : &c;
            if (panel == 1) {
                unsigned char rgb[3] = {0, 0, 0};
                if (isfinite(d[i])) preview_colour((float)((d[i] - zlo) / (zhi - zlo)), rgb);
                o[0] = rgb[0]; o[1] = rgb[1]; o[2] = rgb[2];
            } else {
                float v = g->bytes == 1 ? ((const unsigned char *)g->data)[i * g->channels]
                                        : ((const uint16_t *)g->data)[i * g->channels];
                v = v * 255.0f / (float)g->maxval;
                o[0] = o[1] = o[2] = v;
            }
        }
    if (preview_image_png(pos[0], out, W, h, 3, 0.0f, 255.0f, err, sizeof err) != 0)
        die("%s", err);
    free(out); free(d); img_free(&a); img_free(&c);
    return 0;
}

/* ------------------------------------------------------------------- png */

static int cmd_png(int argc, char **argv)
{
    const char *range = NULL, *pos[2];
    opt_table t = {.n = 0, .cmd = "png"};
    opt_add(&t, "range", OPT_STR, &range, 0, 0);
    int np = opt_parse(&t, argc, argv, 2, pos, 2);
    if (np != 2)
        die("png: usage: %s png IN.(pgm|pfm) OUT.png [--range LO:HI]", PROG);
    double lo = 0.0, hi = 0.0;
    if (range) {
        char buf[128];
        const char *c = strchr(range, ':');
        size_t n = c ? (size_t)(c - range) : 0;
        if (!c || n == 0 || n >= sizeof buf)
            die("--range: expected LO:HI, got '%s'", range);
        memcpy(buf, range, n);
        buf[n] = 0;
        if (tool_parse_float(buf, -1e30, 1e30, &lo) != 0 || tool_parse_float(c + 1, -1e30, 1e30, &hi) != 0 ||
            !(hi > lo))
            die("--range: expected LO:HI with LO < HI, got '%s'", range);
    }
    char err[512];
    if (ends_with(pos[0], ".pfm")) {
        float *d;
        int w, h, c;
        if (pfm_read(pos[0], &d, &w, &h, &c, err, sizeof err) != 0)
            die("%s", err);
        int rc;
        if (c == 1) { /* a depth map: colour */
            rc = preview_depth_png(pos[1], d, w, h, (float)lo, (float)hi, err, sizeof err);
        } else {
            if (!range) {
                size_t n = (size_t)w * h * c;
                lo = INFINITY;
                hi = -INFINITY;
                for (size_t i = 0; i < n; i++)
                    if (isfinite(d[i])) {
                        lo = d[i] < lo ? d[i] : lo;
                        hi = d[i] > hi ? d[i] : hi;
                    }
                if (!(hi > lo)) {
                    lo = 0.0;
                    hi = 1.0;
                }
            }
            rc = preview_image_png(pos[1], d, w, h, c, (float)lo, (float)hi, err, sizeof err);
        }
        free(d);
        if (rc != 0)
            die("%s", err);
        return 0;
    }
    img_t img;
    read_pnm(pos[0], &img);
    size_t n = (size_t)img.width * img.height * img.channels;
    float *f = xmalloc(sizeof(float) * n);
    for (size_t i = 0; i < n; i++)
        f[i] = img.bytes == 1 ? ((const uint8_t *)img.data)[i] : ((const uint16_t *)img.data)[i];
    if (!range) {
        lo = 0.0;
        hi = img.maxval;
    }
    int rc = preview_image_png(pos[1], f, img.width, img.height, img.channels, (float)lo, (float)hi, err, sizeof err);
    free(f);
    img_free(&img);
    if (rc != 0)
        die("%s", err);
    return 0;
}

/* -------------------------------------------------------------- evaluate */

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

/*
 * Per depth tile of `dhpsf --grid`: tile (k, j) is the M×N window at rows
 * k·M/q.., columns j·N/q.. (dhpsf_grid). Its reference depth is the truth
 * under the window, Hann-weighted as the estimator weights it; a window "at
 * one depth" spans at most --span-tol mm of truth. A flat tile's window,
 * grown by --flat-margin px (the PSF's reach), lies wholly in flat.pgm.
 */
static int cmd_evaluate(int argc, char **argv)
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
    int cols = (w - N) / sx + 1, rows = (h - M) / sy + 1;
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
        df = xfopen(dump, "w");
        fprintf(df, "row,col,truth_mm,truth_span_mm,flat,z_mm,theta_deg,conf,error_mm\n");
    }
    long ntiles = 0, nvalid = 0, nsingle = 0, nsvalid = 0, w1 = 0, w2 = 0, nflat = 0, nfvalid = 0;
    double se = 0.0, sum = 0.0, worst = 0.0, zmin = INFINITY, zmax = -INFINITY;
    for (int k = 0; k < rows; k++)
        for (int j = 0; j < cols; j++) {
            int x0 = j * sx, y0 = k * sy;
            double lo = INFINITY, hi = -INFINITY, sw = 0.0, sz = 0.0;
            for (int y = 0; y < M; y++)
                for (int x = 0; x < N; x++) {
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
/* ------------------------------------------------------------------ main */

static const char usage[] =
    "usage: dhpsf-sim COMMAND [options]      (docs/simulator.md)\n"
    "\n"
    "  design --out DIR     the phase-only CGH: DIR/cgh.pfm (phase, radians; reuse with --cgh),\n"
    "                       cgh.txt (parameters), cgh.pgm/.png (to look at), design.txt (the report),\n"
    "                       design.csv (per z and wavelength), psf_montage.png; reports rotation,\n"
    "                       lobe separation, the two main lobes' share of the energy\n"
    "        [--report-planes 33] [--wavelengths 625,540,465]\n"
    "\n"
    "  stack --out DIR      point-source calibration stack: DIR/psf_ZZZZ.Z.pgm (16 bit),\n"
    "                       DIR/stack.csv (file,z_mm), DIR/psf_truth.csv, DIR/params.txt\n"
    "        [--z0 950] [--z1 1050] [--step 5] [--size 128|WxH] [--frames 10]\n"
    "        [--photons 20000 per frame] [--background 5 photons/px] [--read-noise 2]\n"
    "        [--jitter 1 px: PSF centre within ±jitter of the image centre] [--seed 1]\n"
    "        [--wavelength NM | --channel R|G|B | --rgb (DIR/R, DIR/G, DIR/B, DIR/channels.csv)]\n"
    "        [--wavelengths 625,540,465 (R,G,B)]\n"
    "\n"
    "  scene --out DIR      DIR/coded.pgm|.ppm, truth_depth.pfm (mm), allfocus.pgm|.ppm (the lens\n"
    "                       without the CGH, every depth in focus), texture.pgm|.ppm, [flat.pgm],\n"
    "                       params.txt; with --bayer: coded.pgm is the mosaic, coded_demosaic.ppm its\n"
    "                       bilinear demosaic, coded_rgb.ppm what three sensors would record\n"
    "        [--size 512x512] [--texture leaves|noise|text|periodic|FILE.pgm|FILE.ppm]\n"
    "        [--shape steps|slant|sphere|FILE.pfm] [--bands 4 (steps)] [--z-near 960] [--z-far 1040]\n"
    "        [--flat K: K flat untextured rectangles, sides --flat-size 0.35 .. +0.15 of the short side]\n"
    "        [--period 16 --period-angle 20 (periodic)]\n"
    "        [--photons 1800 at full scale (SNR ~30 at mid grey)] [--background 0] [--read-noise 2]\n"
    "        [--contrast-lo 0.05] [--contrast-hi 0.95] [--hurst 0.4 (noise)] [--bits 8|10|12|16]\n"
    "        [--rgb] [--bayer RGGB] [--wavelength NM (grey)] [--wavelengths 625,540,465] [--seed 1]\n"
    "        [--near-radius 24 px (PSF exact per 0.5 mm step)] [--far-step 10 (far-field nodes, 0.5 mm)]\n"
    "\n"
    "  PSF model (design, stack, scene): [--psf optics|twolobe] (default optics)\n"
    "    optics: [--cgh DIR/cgh.pfm (a designed element; else one is designed for the run)]\n"
    "        [--lambda-design 550 nm] [--fnum 8.4] [--focal 83 mm] [--pixel 1.4 um] [--z-focus 1000 mm]\n"
    "        [--range-near 920 --range-far 1080 mm (design range)] [--nfft 256 (pupil sampling)]\n"
    "        [--rotation 170 deg over the range (sets the LG waist) | --waist W pupil radii]\n"
    "        [--theta-mid 90] [--gs-planes 9] [--gs-iters 40] [--gs-window 0.2] [--gs-push 1]\n"
    "        [--oversize 1.1]\n"
    "    twolobe: [--psf-za 950 --psf-tha 5 --psf-zb 1050 --psf-thb 175] θ linear, wrapped to [0,180);\n"
    "        [--psf-zref 1000 --psf-p0 7 --psf-dpdz 0.01] p = p0 + dpdz·(z − zref) px;\n"
    "        [--psf-sigma 1.3] lobe sd px\n"
    "\n"
    "  compare --truth T.pfm --depth D.pfm [--margin 0] [--band-mm 10]\n"
    "          --restored R.pgm|R.ppm|R.pfm --target A.pgm|A.ppm [--coded C] [--margin 16]\n"
    "                       depth error statistics and/or PSNR, one 'name value unit' per line\n"
    "\n"
    "  evaluate --scene DIR --grid G.pfm [--tile 128|NxM] [--q 4] [--restored R] [--coded C]\n"
    "          [--target A] [--span-tol 0.5 mm] [--flat-margin 16 px] [--margin 16 px]\n"
    "          [--tiles-out T.csv (one row per tile)]\n"
    "                       per depth tile of 'dhpsf --grid': valid share, accuracy of the tiles at\n"
    "                       one depth, flat tiles wrongly valid, PSNR against the all-in-focus image\n"
    "\n"
    "  png IN.pgm|IN.ppm|IN.pfm OUT.png [--range LO:HI]\n"
    "                       preview: PGM grey over [0, maxval], 1-channel PFM as a depth colour map\n";

int main(int argc, char **argv)
{
    if (argc < 2)
        die("missing command (design, stack, scene, compare, evaluate, png; see %s --help)", PROG);
    const char *cmd = argv[1];
    if (strcmp(cmd, "--help") == 0 || strcmp(cmd, "-h") == 0 || strcmp(cmd, "help") == 0) {
        fputs(usage, stdout);
        return 0;
    }
    for (int i = 2; i < argc; i++)
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            fputs(usage, stdout);
            return 0;
        }
    if (strcmp(cmd, "design") == 0)
        return cmd_design(argc, argv);
    if (strcmp(cmd, "stack") == 0)
        return cmd_stack(argc, argv);
    if (strcmp(cmd, "scene") == 0)
        return cmd_scene(argc, argv);
    if (strcmp(cmd, "compare") == 0)
        return cmd_compare(argc, argv);
    if (strcmp(cmd, "evaluate") == 0)
        return cmd_evaluate(argc, argv);
    if (strcmp(cmd, "png") == 0)
        return cmd_png(argc, argv);
    if (strcmp(cmd, "montage") == 0)
        return cmd_montage(argc, argv);
    die("unknown command '%s' (design, stack, scene, compare, evaluate, png, montage; see %s --help)", cmd, PROG);
    return 1;
}
