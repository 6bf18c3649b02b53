/*
 * dhpsf-sim — synthetic data for the double-helix PSF pipeline.
 *
 *   dhpsf-sim stack   point-source calibration stack (PGMs + stack.csv)
 *   dhpsf-sim scene   textured scene at known depth: coded image, truth, target
 *   dhpsf-sim compare depth error statistics, PSNR of a restored image
 *   dhpsf-sim png     PGM/PFM -> PNG preview
 *
 * The PSF model lives behind psf_geometry / psf_support / psf_render /
 * psf_render_focus (section "PSF model"): everything else only sees rendered,
 * normalised kernels, so a Fourier-optics model can replace the two-lobe one
 * by adding a psf_kind without touching image formation, noise or I/O.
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

#include "imgio.h"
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

/* ------------------------------------------------------------- PSF model */

typedef enum {
    PSF_TWO_LOBE = 0 /* two isotropic Gaussian lobes at ±p(cos θ, sin θ) */
} psf_kind;

typedef struct {
    psf_kind kind;
    double za, zb;     /* mm: θ is linear through (za, tha) and (zb, thb) */
    double tha, thb;   /* degrees */
    double zref;       /* mm */
    double p0;         /* px: p at zref */
    double dpdz;       /* px/mm */
    double sigma;      /* px: lobe sd */
} psf_model;

static void psf_model_default(psf_model *m)
{
    m->kind = PSF_TWO_LOBE;
    m->za = 950.0;
    m->zb = 1050.0;
    m->tha = 5.0;
    m->thb = 175.0;
    m->zref = 1000.0;
    m->p0 = 7.0;
    m->dpdz = 0.5 / 50.0;
    m->sigma = 1.3;
}

/* Unwrapped θ (degrees) and p (px) at z. */
static void psf_geometry_unwrapped(const psf_model *m, double z, double *theta, double *p)
{
    *theta = m->tha + (m->thb - m->tha) * (z - m->za) / (m->zb - m->za);
    *p = m->p0 + m->dpdz * (z - m->zref);
}

/* θ wrapped into [0, 180) and p, as a camera would measure them. */
static void psf_geometry(const psf_model *m, double z, double *theta, double *p)
{
    double t;
    psf_geometry_unwrapped(m, z, &t, p);
    t = fmod(t, 180.0);
    if (t < 0.0)
        t += 180.0;
    if (t >= 180.0)
        t = 0.0;
    *theta = t;
}

/* Radius (px) of a square kernel that holds the PSF for every z in [zlo, zhi]. */
static int psf_support(const psf_model *m, double zlo, double zhi)
{
    double t, pa, pb;
    psf_geometry_unwrapped(m, zlo, &t, &pa);
    psf_geometry_unwrapped(m, zhi, &t, &pb);
    double pmax = fabs(pa) > fabs(pb) ? fabs(pa) : fabs(pb); /* p is linear in z */
    return (int)ceil(pmax + 4.0 * m->sigma) + 1;
}

/* Adds weight·(a Gaussian of sd sigma centred at (cx, cy), sampled at pixel
 * centres and normalised to sum 1 over the w×h grid) to out. Separable, so the
 * normalisation is exact for any sub-pixel position. */
static void add_gaussian(float *out, int w, int h, double cx, double cy, double sigma, double weight,
                         double *gx, double *gy)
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

/* The PSF of a point at depth z whose image centre is (cx, cy), rendered into
 * the w×h grid (overwritten); sums to 1. */
static void psf_render(const psf_model *m, double z, double cx, double cy, float *out, int w, int h)
{
    double *gx = xmalloc(sizeof(double) * (size_t)w);
    double *gy = xmalloc(sizeof(double) * (size_t)h);
    memset(out, 0, sizeof(float) * (size_t)w * (size_t)h);
    switch (m->kind) {
    case PSF_TWO_LOBE: {
        double t, p;
        psf_geometry(m, z, &t, &p);
        double dx = p * cos(t * PI / 180.0), dy = p * sin(t * PI / 180.0);
        add_gaussian(out, w, h, cx + dx, cy + dy, m->sigma, 0.5, gx, gy);
        add_gaussian(out, w, h, cx - dx, cy - dy, m->sigma, 0.5, gx, gy);
        break;
    }
    }
    free(gx);
    free(gy);
}

/* The all-in-focus reference: one lobe at the centre, no twin; sums to 1. */
static void psf_render_focus(const psf_model *m, double cx, double cy, float *out, int w, int h)
{
    double *gx = xmalloc(sizeof(double) * (size_t)w);
    double *gy = xmalloc(sizeof(double) * (size_t)h);
    memset(out, 0, sizeof(float) * (size_t)w * (size_t)h);
    add_gaussian(out, w, h, cx, cy, m->sigma, 1.0, gx, gy);
    free(gx);
    free(gy);
}

static void psf_describe(FILE *f, const psf_model *m)
{
    fprintf(f, "psf_model two_lobe\n");
    fprintf(f, "psf_theta %.6g deg at %.6g mm, %.6g deg at %.6g mm (linear, wrapped to [0,180))\n",
            m->tha, m->za, m->thb, m->zb);
    fprintf(f, "psf_p %.6g px at %.6g mm, %.6g px/mm\n", m->p0, m->zref, m->dpdz);
    fprintf(f, "psf_sigma %.6g px\n", m->sigma);
}

/* ------------------------------------------------------------- options */

typedef enum { OPT_STR, OPT_INT, OPT_DBL, OPT_WXH } opt_type;

typedef struct {
    const char *name; /* without the leading "--" */
    opt_type type;
    void *ptr;        /* const char **, long *, double *, long[2] */
    double lo, hi;
    int set;
} opt_def;

#define MAX_OPTS 48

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

static void opt_add_psf(opt_table *t, psf_model *m)
{
    opt_add(t, "psf-za", OPT_DBL, &m->za, 1.0, 1e6);
    opt_add(t, "psf-zb", OPT_DBL, &m->zb, 1.0, 1e6);
    opt_add(t, "psf-tha", OPT_DBL, &m->tha, -1e4, 1e4);
    opt_add(t, "psf-thb", OPT_DBL, &m->thb, -1e4, 1e4);
    opt_add(t, "psf-zref", OPT_DBL, &m->zref, 1.0, 1e6);
    opt_add(t, "psf-p0", OPT_DBL, &m->p0, 0.0, 200.0);
    opt_add(t, "psf-dpdz", OPT_DBL, &m->dpdz, -10.0, 10.0);
    opt_add(t, "psf-sigma", OPT_DBL, &m->sigma, 0.2, 30.0);
}

static void psf_check(const psf_model *m)
{
    if (m->za == m->zb)
        die("--psf-za and --psf-zb must differ");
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

static void write_pgm(const char *path, const float *dn, int w, int h, int maxval)
{
    img_t img;
    char err[512];
    if (img_alloc(&img, w, h, 1, maxval, err, sizeof err) != 0)
        die("%s", err);
    size_t n = (size_t)w * (size_t)h;
    for (size_t i = 0; i < n; i++) {
        double v = floor(dn[i] + 0.5);
        if (!(v > 0.0))
            v = 0.0;
        if (v > maxval)
            v = maxval;
        if (img.bytes == 1)
            ((uint8_t *)img.data)[i] = (uint8_t)v;
        else
            ((uint16_t *)img.data)[i] = (uint16_t)v;
    }
    if (img_write_pnm(path, &img, err, sizeof err) != 0)
        die("%s", err);
    img_free(&img);
}

/* One sample of a PNM image as a double (first channel). */
static double img_sample(const img_t *img, size_t i)
{
    size_t k = i * (size_t)img->channels;
    return img->bytes == 1 ? ((const uint8_t *)img->data)[k] : ((const uint16_t *)img->data)[k];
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

/* ----------------------------------------------------------------- stack */

static int cmd_stack(int argc, char **argv)
{
    psf_model m;
    psf_model_default(&m);
    const char *out = NULL;
    double z0 = 950.0, z1 = 1050.0, step = 5.0, photons = 20000.0, background = 5.0, read_noise = 2.0;
    double jitter = 1.0;
    long size[2] = {128, 128}, frames = 10, seed = 1;
    opt_table t = {.n = 0, .cmd = "stack"};
    opt_add(&t, "out", OPT_STR, &out, 0, 0);
    opt_add(&t, "z0", OPT_DBL, &z0, 1.0, 1e6);
    opt_add(&t, "z1", OPT_DBL, &z1, 1.0, 1e6);
    opt_add(&t, "step", OPT_DBL, &step, 1e-3, 1e6);
    opt_add(&t, "size", OPT_WXH, size, 16, 8192);
    opt_add(&t, "frames", OPT_INT, &frames, 1, 10000);
    opt_add(&t, "photons", OPT_DBL, &photons, 1.0, 1e12);
    opt_add(&t, "background", OPT_DBL, &background, 0.0, 1e9);
    opt_add(&t, "read-noise", OPT_DBL, &read_noise, 0.0, 1e6);
    opt_add(&t, "jitter", OPT_DBL, &jitter, 0.0, 1000.0);
    opt_add(&t, "seed", OPT_INT, &seed, 0, 2147483647.0);
    opt_add_psf(&t, &m);
    opt_parse(&t, argc, argv, 2, NULL, 0);
    if (!out)
        die("stack: --out DIR is required");
    if (z1 < z0)
        die("stack: --z1 (%g) must not be below --z0 (%g)", z1, z0);
    psf_check(&m);
    int w = (int)size[0], h = (int)size[1];
    long nz = (long)floor((z1 - z0) / step + 1e-9) + 1;
    if (nz > 100000)
        die("stack: %ld planes is too many (check --step)", nz);

    mkdir_p(out);
    size_t npx = (size_t)w * (size_t)h;
    float *psf = xmalloc(sizeof(float) * npx);
    float *acc = xmalloc(sizeof(float) * npx);

    /* One gain for the whole stack so that brightness is comparable across z:
     * the brightest pixel a lobe can give, with headroom for noise. */
    psf_render_focus(&m, w / 2, h / 2, psf, w, h);
    float kmax = 0.0f;
    for (size_t i = 0; i < npx; i++)
        kmax = psf[i] > kmax ? psf[i] : kmax;
    double peak = 0.5 * photons * kmax + background;
    double gain = 0.6 * 65535.0 / peak;

    char path[4096], name[64];
    join(path, sizeof path, out, "stack.csv");
    FILE *csv = xfopen(path, "w");
    fprintf(csv, "file,z_mm\n");
    char tpath[4096];
    join(tpath, sizeof tpath, out, "psf_truth.csv");
    FILE *truth = xfopen(tpath, "w");
    fprintf(truth, "file,z_mm,theta_deg,p_px,sigma_px,cx_px,cy_px\n");

    for (long k = 0; k < nz; k++) {
        double z = z0 + k * step;
        rng_t r;
        rng_seed(&r, (uint64_t)seed, 0x5354000000000000ULL + (uint64_t)k);
        double cx = w / 2 + jitter * (2.0 * rng_uniform(&r) - 1.0);
        double cy = h / 2 + jitter * (2.0 * rng_uniform(&r) - 1.0);
        psf_render(&m, z, cx, cy, psf, w, h);
        memset(acc, 0, sizeof(float) * npx);
        for (long f = 0; f < frames; f++)
            for (size_t i = 0; i < npx; i++) {
                double lam = photons * psf[i] + background;
                acc[i] += (float)(rng_poisson(&r, lam) + read_noise * rng_gauss(&r));
            }
        for (size_t i = 0; i < npx; i++)
            acc[i] = (float)(acc[i] / frames * gain);
        snprintf(name, sizeof name, "psf_%06.1f.pgm", z);
        join(path, sizeof path, out, name);
        write_pgm(path, acc, w, h, 65535);
        fprintf(csv, "%s,%.3f\n", name, z);
        double th, p;
        psf_geometry(&m, z, &th, &p);
        fprintf(truth, "%s,%.3f,%.4f,%.4f,%.4f,%.4f,%.4f\n", name, z, th, p, m.sigma, cx, cy);
        progress("stack", k + 1, nz);
    }
    join(path, sizeof path, out, "stack.csv");
    xfclose(csv, path);
    xfclose(truth, tpath);

    join(path, sizeof path, out, "params.txt");
    FILE *pf = xfopen(path, "w");
    fprintf(pf, "kind stack\nseed %ld\nsize %dx%d\nplanes %ld (z %.6g .. %.6g step %.6g mm)\n", seed, w, h,
            nz, z0, z0 + (nz - 1) * step, step);
    fprintf(pf, "frames %ld (averaged)\nphotons %.6g per frame\nbackground %.6g photons/px\n", frames,
            photons, background);
    fprintf(pf, "read_noise %.6g e\ngain %.6g DN/photon\njitter %.6g px\n", read_noise, gain, jitter);
    psf_describe(pf, &m);
    xfclose(pf, path);
    free(psf);
    free(acc);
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

/* Dead leaves: opaque discs of random grey painted back to front (later
 * discs occlude earlier ones), radii with density ∝ r^-3 (scale invariant),
 * until the discs' total area is several times the image's. Values [0, 1]. */
static void texture_leaves(float *o, int w, int h, rng_t *r)
{
    double rmin = 1.5, rmax = (w < h ? w : h) / 6.0;
    if (rmax < 4.0)
        rmax = 4.0;
    double a2 = 1.0 / (rmin * rmin), b2 = 1.0 / (rmax * rmax);
    size_t n = (size_t)w * h;
    double bg = rng_uniform(r);
    for (size_t i = 0; i < n; i++)
        o[i] = (float)bg;
    double covered = 0.0, target = 8.0 * (w + 2.0 * rmax) * (h + 2.0 * rmax);
    while (covered < target) {
        double rad = 1.0 / sqrt(a2 - rng_uniform(r) * (a2 - b2));
        double cx = -rad + rng_uniform(r) * (w + 2.0 * rad);
        double cy = -rad + rng_uniform(r) * (h + 2.0 * rad);
        float g = (float)rng_uniform(r);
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
            for (int x = x0; x <= x1; x++)
                o[(size_t)y * w + x] = g;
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

/* Lines of random words in the built-in font at random scales, each line
 * its own light background and dark ink. */
static void texture_text(float *o, int w, int h, rng_t *r)
{
    int y = 0;
    while (y < h) {
        int scale = 1 + (int)(rng_uniform(r) * 4.0); /* 1..4 px per font pixel */
        int lh = 9 * scale;
        float bg = (float)(0.6 + 0.4 * rng_uniform(r)), ink = (float)(0.3 * rng_uniform(r));
        for (int yy = y; yy < y + lh && yy < h; yy++)
            for (int x = 0; x < w; x++)
                o[(size_t)yy * w + x] = bg;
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
                                o[(size_t)py * w + px] = ink;
                        }
                }
            x += 6 * scale;
            word++;
        }
        y += lh;
    }
}

/* ----------------------------------------------------------- depth maps */

static void depth_map(float *z, int w, int h, const char *shape, double znear, double zfar, long bands)
{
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
static void form_image(const float *o, const int32_t *kidx, int w, int h, float *const *kernels, int R,
                       float *out, const char *what)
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

static int cmd_scene(int argc, char **argv)
{
    psf_model m;
    psf_model_default(&m);
    const char *out = NULL, *texture = "leaves", *shape = "steps";
    long size[2] = {512, 512}, bits = 8, seed = 1, bands = 4;
    double znear = 960.0, zfar = 1040.0, photons = 1000.0, read_noise = 2.0, background = 0.0;
    double lo = 0.05, hi = 0.95, hurst = 0.4;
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
    opt_add(&t, "bits", OPT_INT, &bits, 8, 16);
    opt_add(&t, "seed", OPT_INT, &seed, 0, 2147483647.0);
    opt_add_psf(&t, &m);
    opt_parse(&t, argc, argv, 2, NULL, 0);
    if (!out)
        die("scene: --out DIR is required");
    if (bits != 8 && bits != 16)
        die("--bits: expected 8 or 16, got %ld", bits);
    if (strcmp(texture, "leaves") && strcmp(texture, "noise") && strcmp(texture, "text"))
        die("--texture: expected leaves, noise or text, got '%s'", texture);
    if (strcmp(shape, "steps") && strcmp(shape, "slant") && strcmp(shape, "sphere"))
        die("--shape: expected steps, slant or sphere, got '%s'", shape);
    if (zfar < znear)
        die("scene: --z-far (%g) must not be below --z-near (%g)", zfar, znear);
    if (hi < lo)
        die("scene: --contrast-hi must not be below --contrast-lo");
    psf_check(&m);

    int w = (int)size[0], h = (int)size[1];
    size_t n = (size_t)w * h;
    int maxval = bits == 8 ? 255 : 65535;
    double gain = maxval / photons; /* DN per photon: `photons` is full scale */
    double t0 = tool_now();

    /* Texture, mapped into [lo, hi] of full scale to leave headroom for noise. */
    float *o = xmalloc(sizeof(float) * n);
    rng_t rt;
    rng_seed(&rt, (uint64_t)seed, 0x5445585400000000ULL);
    if (strcmp(texture, "leaves") == 0)
        texture_leaves(o, w, h, &rt);
    else if (strcmp(texture, "noise") == 0)
        texture_noise(o, w, h, mix64((uint64_t)seed + 0x4E4F495345ULL), hurst);
    else
        texture_text(o, w, h, &rt);
    for (size_t i = 0; i < n; i++)
        o[i] = (float)(lo + (hi - lo) * o[i]);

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
    int R = psf_support(&m, qlo / 2.0, qhi / 2.0);
    int K = 2 * R + 1;
    float **kern = xcalloc((size_t)nk, sizeof(float *));
    int32_t *kidx = xmalloc(sizeof(int32_t) * n);
    for (size_t i = 0; i < n; i++) {
        long q = lround(z[i] * 2.0) - qlo;
        kidx[i] = (int32_t)q;
        if (!kern[q]) {
            kern[q] = xmalloc(sizeof(float) * (size_t)K * K);
            psf_render(&m, (q + qlo) / 2.0, R, R, kern[q], K, K);
        }
    }
    /* Unused entries stay NULL and are never indexed. */

    float *img = xmalloc(sizeof(float) * n);
    form_image(o, kidx, w, h, kern, R, img, "coded image");

    /* Shot noise on the expected photon count, read noise on top, then DN. */
    rng_t rn;
    rng_seed(&rn, (uint64_t)seed, 0x4E4F495300000000ULL);
    for (size_t i = 0; i < n; i++) {
        double e = rng_poisson(&rn, photons * img[i] + background) + read_noise * rng_gauss(&rn);
        img[i] = (float)(e * gain);
    }

    float *focus_k = xmalloc(sizeof(float) * (size_t)K * K);
    psf_render_focus(&m, R, R, focus_k, K, K);
    float *af = xmalloc(sizeof(float) * n);
    form_image(o, NULL, w, h, &focus_k, R, af, "all-in-focus image");
    for (size_t i = 0; i < n; i++)
        af[i] = (float)((photons * af[i] + background) * gain);

    mkdir_p(out);
    char path[4096], err[512];
    join(path, sizeof path, out, "coded.pgm");
    write_pgm(path, img, w, h, maxval);
    join(path, sizeof path, out, "allfocus.pgm");
    write_pgm(path, af, w, h, maxval);
    for (size_t i = 0; i < n; i++)
        af[i] = (float)((photons * o[i] + background) * gain);
    join(path, sizeof path, out, "texture.pgm");
    write_pgm(path, af, w, h, maxval);
    join(path, sizeof path, out, "truth_depth.pfm");
    if (pfm_write(path, z, w, h, 1, err, sizeof err) != 0)
        die("%s", err);

    join(path, sizeof path, out, "params.txt");
    FILE *pf = xfopen(path, "w");
    fprintf(pf, "kind scene\nseed %ld\nsize %dx%d\ntexture %s\nshape %s\n", seed, w, h, texture, shape);
    if (strcmp(shape, "steps") == 0)
        fprintf(pf, "bands %ld\n", bands);
    fprintf(pf, "z_near %.6g mm\nz_far %.6g mm\nz_quantum 0.5 mm\n", znear, zfar);
    fprintf(pf, "photons %.6g at full scale\nbackground %.6g photons/px\nread_noise %.6g e\n", photons,
            background, read_noise);
    fprintf(pf, "texture_range %.6g .. %.6g of full scale\nbits %ld\ngain %.6g DN/photon\n", lo, hi, bits,
            gain);
    fprintf(pf, "kernel %dx%d\n", K, K);
    psf_describe(pf, &m);
    xfclose(pf, path);
    if (tool_stderr_is_tty() && tool_now() - t0 >= 0.5)
        fprintf(stderr, "scene: %dx%d in %.2f s\n", w, h, tool_now() - t0);

    for (long q = 0; q < nk; q++)
        free(kern[q]);
    free(kern);
    free(kidx);
    free(focus_k);
    free(af);
    free(img);
    free(z);
    free(o);
    return 0;
}

/* --------------------------------------------------------------- compare */

typedef struct {
    double lo, hi;       /* truth depth range of the band, mm */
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
        printf("band %.1f %.1f %ld %.2f %.2f %.2f %.3f %.3f %.3f %.3f\n", s->lo, s->hi, s->n,
               pct(s->nvalid, s->n), pct(s->w1, s->nvalid), pct(s->w2, s->nvalid),
               s->nvalid ? sqrt(s->sumsq / s->nvalid) : NAN, median_of(tmp, k),
               s->nvalid ? s->sum / s->nvalid : NAN, s->nvalid ? s->worst : NAN);
    }
    free(tmp);
    free(err);
    free(eb);
    free(bs);
    free(T);
    free(D);
}

/* An image as doubles on the target's scale: PGM scaled by maxval ratio, PFM as is. */
static double *load_on_scale(const char *path, int *w, int *h, double target_max)
{
    size_t n;
    double *v;
    if (ends_with(path, ".pfm")) {
        float *f;
        read_pfm1(path, &f, w, h);
        n = (size_t)*w * *h;
        v = xmalloc(sizeof(double) * n);
        for (size_t i = 0; i < n; i++)
            v[i] = f[i];
        free(f);
        return v;
    }
    img_t img;
    read_pnm(path, &img);
    if (img.channels != 1)
        die("%s: expected a grey image (PGM)", path);
    *w = img.width;
    *h = img.height;
    n = (size_t)*w * *h;
    double s = target_max > 0 ? target_max / img.maxval : 1.0;
    v = xmalloc(sizeof(double) * n);
    for (size_t i = 0; i < n; i++)
        v[i] = img_sample(&img, i) * s;
    img_free(&img);
    return v;
}

static double psnr(const double *a, const double *ref, int w, int h, long margin, double peak)
{
    double se = 0.0;
    long n = 0;
    for (int y = (int)margin; y < h - margin; y++)
        for (int x = (int)margin; x < w - margin; x++) {
            size_t i = (size_t)y * w + x;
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

static void compare_psnr(const char *rpath, const char *apath, const char *cpath, long margin)
{
    img_t tgt;
    read_pnm(apath, &tgt);
    if (tgt.channels != 1)
        die("%s: expected a grey image (PGM)", apath);
    int w = tgt.width, h = tgt.height;
    double peak = tgt.maxval;
    img_free(&tgt);
    int aw, ah;
    double *A = load_on_scale(apath, &aw, &ah, peak);
    if (2 * margin >= w || 2 * margin >= h)
        die("--margin %ld leaves nothing of a %dx%d image", margin, w, h);
    printf("# PSNR against %s (peak %.0f), margin %ld px\n", apath, peak, margin);
    double pr = NAN, pc = NAN;
    const char *paths[2] = {rpath, cpath};
    for (int k = 0; k < 2; k++) {
        if (!paths[k])
            continue;
        int iw, ih;
        double *I = load_on_scale(paths[k], &iw, &ih, peak);
        if (iw != w || ih != h)
            die("compare: %s is %dx%d but %s is %dx%d", paths[k], iw, ih, apath, w, h);
        double v = psnr(I, A, w, h, margin, peak);
        if (k == 0)
            pr = v;
        else
            pc = v;
        printf("%s %.2f dB\n", k == 0 ? "psnr_restored" : "psnr_coded", v);
        free(I);
    }
    if (rpath && cpath)
        printf("psnr_gain %.2f dB\n", pr - pc);
    free(A);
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
    int rc = preview_image_png(pos[1], f, img.width, img.height, img.channels, (float)lo, (float)hi, err,
                               sizeof err);
    free(f);
    img_free(&img);
    if (rc != 0)
        die("%s", err);
    return 0;
}

/* ------------------------------------------------------------------ main */

static const char usage[] =
    "usage: dhpsf-sim COMMAND [options]\n"
    "\n"
    "  stack --out DIR      point-source calibration stack: DIR/psf_ZZZZ.Z.pgm (16 bit),\n"
    "                       DIR/stack.csv (file,z_mm), DIR/psf_truth.csv, DIR/params.txt\n"
    "        [--z0 950] [--z1 1050] [--step 5] [--size 128|WxH] [--frames 10]\n"
    "        [--photons 20000 per frame] [--background 5 photons/px] [--read-noise 2]\n"
    "        [--jitter 1 px: PSF centre within ±jitter of the image centre] [--seed 1]\n"
    "\n"
    "  scene --out DIR      DIR/coded.pgm, truth_depth.pfm (mm), allfocus.pgm, texture.pgm,\n"
    "                       params.txt\n"
    "        [--size 512x512] [--texture leaves|noise|text] [--shape steps|slant|sphere]\n"
    "        [--bands 4 (steps)] [--z-near 960] [--z-far 1040] [--photons 1000 at full scale]\n"
    "        [--background 0] [--read-noise 2] [--contrast-lo 0.05] [--contrast-hi 0.95]\n"
    "        [--hurst 0.4 (noise: octave amplitude ∝ spacing^hurst)] [--bits 8|16] [--seed 1]\n"
    "\n"
    "  PSF model (stack and scene): [--psf-za 950 --psf-tha 5 --psf-zb 1050 --psf-thb 175]\n"
    "        θ linear through (za, tha), (zb, thb), wrapped to [0,180);\n"
    "        [--psf-zref 1000 --psf-p0 7 --psf-dpdz 0.01] p = p0 + dpdz·(z − zref) px;\n"
    "        [--psf-sigma 1.3] lobe sd px\n"
    "\n"
    "  compare --truth T.pfm --depth D.pfm [--margin 0] [--band-mm 10]\n"
    "          --restored R.pgm|R.pfm --target A.pgm [--coded C.pgm] [--margin 16]\n"
    "                       depth error statistics and/or PSNR, one 'name value unit' per line\n"
    "\n"
    "  png IN.pgm|IN.pfm OUT.png [--range LO:HI]\n"
    "                       preview: PGM grey over [0, maxval], 1-channel PFM as a depth colour map\n";

int main(int argc, char **argv)
{
    if (argc < 2)
        die("missing command (stack, scene, compare, png; see %s --help)", PROG);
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
    if (strcmp(cmd, "stack") == 0)
        return cmd_stack(argc, argv);
    if (strcmp(cmd, "scene") == 0)
        return cmd_scene(argc, argv);
    if (strcmp(cmd, "compare") == 0)
        return cmd_compare(argc, argv);
    if (strcmp(cmd, "png") == 0)
        return cmd_png(argc, argv);
    die("unknown command '%s' (stack, scene, compare, png; see %s --help)", cmd, PROG);
    return 1;
}
