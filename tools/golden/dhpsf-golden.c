/*
 * dhpsf-golden: writes the golden test vectors (docs/golden.md).
 *
 *   dhpsf-golden [--commit ID] DIR
 *
 * Renders small coded inputs from one fixed seed — tiles with known lobe
 * pairs on random texture, a one-plane and an RGB frame of layered depth —
 * runs the library on them and writes inputs and outputs to DIR/NAME.bin
 * (float build) or DIR/fixed/NAME.bin (fixed build: outputs only, naming
 * the float vector's input by its digest). The inputs depend only on this
 * file and the seed; they are quantised to integers, so libm's last-ulp
 * differences between machines do not reach them.
 *
 * It refuses (exit 1) to write vectors with a tile whose validity is a
 * coin toss — confidence within 5% of the threshold, or θ within 0.5° of
 * the calibrated range's end — because such a tile's valid flag could
 * legitimately differ between float builds.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "dhpsf/dhpsf.h"
#include "golden_fmt.h"
#include "outfile.h"
#include "toolutil.h"

#define MASTER_SEED 0x64687073676f6c64ull /* "dhpsgold" */
#define GEN_VERSION 1

static const char *prog = "dhpsf-golden";
static const char *commit = "unknown";
static int coin_tosses;
static int fixed_lib;   /* the library is the fixed build: outputs only, float vector's config */
static FILE *manifest;
static outfile manifest_out;

static void die(const char *msg)
{
    fprintf(stderr, "%s: %s\n", prog, msg);
    exit(1);
}

/* zeroed: the generator relies on it */
#define xmalloc(n) tool_xcalloc(prog, 1, (n))

/* ------------------------------------------------------------------ PRNG */

/* splitmix64: the same sequence on every platform. */
static uint64_t rng_next(uint64_t *s)
{
    uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}
static double rng_uni(uint64_t *s) { return (double)(rng_next(s) >> 11) * (1.0 / 9007199254740992.0); }
static double rng_gauss(uint64_t *s)
{
    double u = rng_uni(s), v = rng_uni(s);
    if (u < 1e-300) u = 1e-300;
    return sqrt(-2.0 * log(u)) * cos(6.283185307179586 * v);
}
static uint64_t seed_for(const char *name, int k)
{
    uint64_t h = gf_fnv1a(name, strlen(name), MASTER_SEED);
    return h ^ (0x9e3779b97f4a7c15ull * (uint64_t)(k + 1));
}

/* -------------------------------------------------------------- textures */

/* Dead leaves: opaque discs with radii of density ∝ r⁻³ in [1.5, 30] px
 * (scale invariant) and uniform values in [lo, hi) per plane, painted over
 * each other, plus fine uniform noise of ±fine: edges at every scale give the
 * broadband spectrum the cepstrum needs. planes = 3: each disc's colour is
 * a grey level plus a smaller per-channel tint. Planar, plane-major. */
static void texture_leaves(float *img, int w, int h, int planes, double lo, double hi, double fine,
                           uint64_t seed)
{
    const double a = 1.5, b = 30.0, ia2 = 1.0 / (a * a), ib2 = 1.0 / (b * b);
    const int ndisc = (int)(4.0 * (w + 2 * b) * (h + 2 * b) / 40.0);
    uint64_t s = seed;
    int i, x, y, c;
    for (i = 0; i < w * h * planes; i++) img[i] = (float)(0.5 * (lo + hi));
    for (i = 0; i < ndisc; i++) {
        double cx = -b + rng_uni(&s) * (w + 2 * b), cy = -b + rng_uni(&s) * (h + 2 * b);
        double r = 1.0 / sqrt(ia2 - rng_uni(&s) * (ia2 - ib2)), grey = lo + rng_uni(&s) * (hi - lo);
        double v[3];
        int x0 = (int)floor(cx - r), x1 = (int)ceil(cx + r), y0 = (int)floor(cy - r), y1 = (int)ceil(cy + r);
        for (c = 0; c < 3; c++) {
            double t = grey + 0.35 * (hi - lo) * (rng_uni(&s) - 0.5);
            v[c] = planes == 1 ? grey : (t < lo ? lo : t > hi ? hi : t);
        }
        for (y = y0 < 0 ? 0 : y0; y <= y1 && y < h; y++)
            for (x = x0 < 0 ? 0 : x0; x <= x1 && x < w; x++) {
                double dx = x - cx, dy = y - cy;
                if (dx * dx + dy * dy > r * r) continue;
                for (c = 0; c < planes; c++) img[(size_t)c * w * h + (size_t)y * w + x] = (float)v[c];
            }
    }
    for (i = 0; i < w * h * planes; i++) img[i] += (float)(fine * (2.0 * rng_uni(&s) - 1.0));
}

/* ------------------------------------------------------- image formation */

static int reflect(int i, int len)
{
    if (i < 0) i = -i;
    if (i >= len) i = 2 * len - 2 - i;
    return i < 0 ? 0 : (i >= len ? len - 1 : i);
}

/* Pixel-integrated 1-D Gaussian of sd s centred at c, taps -R..R. */
static void lobe1d(double *k, int R, double c, double s)
{
    int i;
    for (i = -R; i <= R; i++)
        k[i + R] = 0.5 * (erf((i + 0.5 - c) / (s * 1.4142135623730951)) - erf((i - 0.5 - c) / (s * 1.4142135623730951)));
}

/* dst += weight · src * g(· − (dx, dy)): the copy of src shifted by (dx, dy)
 * (x = column, y = row), blurred by one lobe; mirrored borders. */
static void add_lobe(const float *src, float *dst, int w, int h, double dx, double dy, double sigma, double weight)
{
    const int R = (int)ceil((fabs(dx) > fabs(dy) ? fabs(dx) : fabs(dy)) + 4.0 * sigma);
    double *kx = (double *)xmalloc(sizeof(double) * (size_t)(2 * R + 1));
    double *ky = (double *)xmalloc(sizeof(double) * (size_t)(2 * R + 1));
    double *t = (double *)xmalloc(sizeof(double) * (size_t)w * h);
    int x, y, i;
    lobe1d(kx, R, dx, sigma);
    lobe1d(ky, R, dy, sigma);
    for (y = 0; y < h; y++)
        for (x = 0; x < w; x++) {
            double acc = 0.0;
            for (i = -R; i <= R; i++) acc += kx[i + R] * src[(size_t)y * w + reflect(x - i, w)];
            t[(size_t)y * w + x] = acc;
        }
    for (y = 0; y < h; y++)
        for (x = 0; x < w; x++) {
            double acc = 0.0;
            for (i = -R; i <= R; i++) acc += ky[i + R] * t[(size_t)reflect(y - i, h) * w + x];
            dst[(size_t)y * w + x] += (float)(weight * acc);
        }
    free(kx); free(ky); free(t);
}

/* dst += src * ½[g(· − d) + g(· + d)], d = p·(cos θ, sin θ). */
static void add_pair(const float *src, float *dst, int w, int h, double theta_deg, double p, double sigma)
{
    double th = theta_deg * 0.017453292519943295, dx = p * cos(th), dy = p * sin(th);
    add_lobe(src, dst, w, h, dx, dy, sigma, 0.5);
    add_lobe(src, dst, w, h, -dx, -dy, sigma, 0.5);
}

/* Quantises v + N(0, sd²) to an integer sample in [0, maxval]. */
static int quantise(double v, double sd, double maxval, uint64_t *s)
{
    double q = floor(v + sd * rng_gauss(s) + 0.5);
    return (int)(q < 0.0 ? 0.0 : q > maxval ? maxval : q);
}

/* ---------------------------------------------------------- calibrations */

/* Linear camera model: z 950..1050 mm ↔ θ th0..th0+170° and p p0..p1. */
typedef struct {
    double th0, p0, p1, sigma;
    double dth[3], pscale[3];   /* per-colour θ offset and p scale (RGB vectors) */
    int channels;
} model;

static double model_theta(const model *m, int c, double z)
{
    return m->th0 + 170.0 * (z - 950.0) / 100.0 + (m->channels == 3 ? m->dth[c] : 0.0);
}
static double model_p(const model *m, int c, double z)
{
    return (m->p0 + (m->p1 - m->p0) * (z - 950.0) / 100.0) * (m->channels == 3 ? m->pscale[c] : 1.0);
}

typedef struct {
    dhpsf_calib_buf buf;   /* parsed back from text, so the vector holds exactly what it states */
    char text[16384];
} calib_store;

static void make_calib(const model *m, calib_store *cs)
{
    static float z[21], th[21], p[21], thc[3][21], pc[3][21];
    dhpsf_calib cal;
    int i, c, len, line;
    memset(&cal, 0, sizeof cal);
    for (i = 0; i < 21; i++) {
        z[i] = (float)(950.0 + 5.0 * i);
        th[i] = (float)model_theta(m, 1, z[i]);
        p[i] = (float)model_p(m, 1, z[i]);
        for (c = 0; c < 3; c++) {
            thc[c][i] = (float)model_theta(m, c, z[i]);
            pc[c][i] = (float)model_p(m, c, z[i]);
        }
    }
    cal.n = 21; cal.z_mm = z; cal.theta_deg = th; cal.p_px = p;
    cal.sigma_px = (float)m->sigma;
    cal.theta_min_deg = th[0]; cal.theta_max_deg = th[20];
    cal.p_min_px = p[0] < p[20] ? p[0] : p[20];
    cal.p_max_px = p[0] < p[20] ? p[20] : p[0];
    if (m->channels == 3) {
        cal.channels = 3;
        for (c = 0; c < 3; c++) { cal.theta_ch[c] = thc[c]; cal.p_ch[c] = pc[c]; }
        /* the annulus must hold every colour's pair: state it */
        cal.annulus_lo_px = 0.85f * (float)(m->p0 * m->pscale[2]);
        cal.annulus_hi_px = 1.15f * (float)(m->p1 * m->pscale[0]);
    }
    len = dhpsf_calib_format(&cal, cs->text, sizeof cs->text);
    if (len < 0) die("calibration does not format");
    if (dhpsf_calib_parse(cs->text, (size_t)len, &cs->buf, &line) != DHPSF_OK) die("calibration does not parse back");
}

/* ------------------------------------------------------------- checking */

static void check_margin(const char *name, int idx, const dhpsf_tile *t, const dhpsf_calib *cal, float conf_min,
                         int range_matters)
{
    float m = 0.05f * conf_min;
    if (t->conf > conf_min - m && t->conf < conf_min + m) {
        fprintf(stderr, "%s: %s tile %d: confidence %.3f within 5%% of the threshold %.3f\n", prog, name, idx,
                (double)t->conf, (double)conf_min);
        coin_tosses++;
    }
    if (range_matters && t->conf >= conf_min && t->theta_deg == t->theta_deg) {
        int a = dhpsf_calib_z(cal, fmodf(t->theta_deg + 179.5f, 180.0f), NULL) == dhpsf_calib_z(cal, fmodf(t->theta_deg + 179.5f, 180.0f), NULL);
        int b = dhpsf_calib_z(cal, t->theta_deg, NULL) == dhpsf_calib_z(cal, t->theta_deg, NULL);
        int c = dhpsf_calib_z(cal, fmodf(t->theta_deg + 0.5f, 180.0f), NULL) == dhpsf_calib_z(cal, fmodf(t->theta_deg + 0.5f, 180.0f), NULL);
        if (a != b || b != c) {
            fprintf(stderr, "%s: %s tile %d: θ %.3f° within 0.5° of the calibrated range's end\n", prog, name, idx,
                    (double)t->theta_deg);
            coin_tosses++;
        }
    }
}

/* The confidence threshold of a vector: the middle of the widest gap between
 * the tiles' confidences inside [1.5, hi] (around the library's default of
 * 3), so that no tile sits near it. */
static float conf_gap(const float *conf, int n, float hi, int *clear)
{
    float *v = (float *)xmalloc(sizeof(float) * (size_t)(n + 2));
    float best_lo = 1.5f, best_hi = 1.5f, t;
    int i, j, k = 0;
    v[k++] = 1.5f;
    v[k++] = hi;
    for (i = 0; i < n; i++)
        if (conf[i] > 1.5f && conf[i] < hi) v[k++] = conf[i];
    for (i = 1; i < k; i++)   /* insertion sort: a few dozen values */
        for (j = i; j > 0 && v[j - 1] > v[j]; j--) { float tt = v[j]; v[j] = v[j - 1]; v[j - 1] = tt; }
    for (i = 1; i < k; i++)
        if (v[i] - v[i - 1] > best_hi - best_lo) { best_lo = v[i - 1]; best_hi = v[i]; }
    free(v);
    /* a round value: the vector states it in its config */
    t = floorf(0.5f * (best_lo + best_hi) * 100.0f + 0.5f) / 100.0f;
    *clear = best_lo <= 0.95f * t && best_hi >= 1.05f * t;   /* check_margin's 5% */
    return t;
}

/* [1.5, 5] first; a frame whose grid holds many tiles (the border tiles) may
 * leave no gap there that clears check_margin, then [1.5, 8]. */
static float pick_conf_min(const float *conf, int n)
{
    int clear;
    float t = conf_gap(conf, n, 5.0f, &clear);
    return clear ? t : conf_gap(conf, n, 8.0f, &clear);
}

/* Fixed build: the float vector DIR/NAME.bin must exist; its confidence
 * threshold is used (so both vectors state one configuration) and its input
 * must be the one just rendered. */
static float float_vector_conf_min(const char *dir, const char *name, uint32_t type, const void *input,
                                   uint32_t count)
{
    char path[4096];
    gf_file g;
    float cf[6];
    const gf_section *in;
    snprintf(path, sizeof path, "%s/%s.bin", dir, name);
    if (gf_load(path, &g) != 0 || gf_get(&g, "config_f", GF_F32, cf, 6) != 0 || !(in = gf_find(&g, "input", type))) {
        fprintf(stderr, "%s: %s: the fixed vectors need the float vector first (make golden)\n", prog, path);
        exit(1);
    }
    if (gf_section_digest(in) != gf_digest(type, input, count)) {
        fprintf(stderr, "%s: %s: its input differs from the one rendered now; regenerate the float vectors\n", prog,
                path);
        exit(1);
    }
    gf_free(&g);
    return cf[5];
}

/* ---------------------------------------------------------------- output */

typedef struct {
    gf_out s[GF_MAX_SECTIONS];
    int n;
    int fixed;
    char prov[1024];
    char digest[32];
    int32_t cfg_i[11];
    float cfg_f[6];
} vec;

static void add(vec *v, const char *name, uint32_t type, uint32_t count, const void *data)
{
    if (v->n >= GF_MAX_SECTIONS) die("too many sections");
    v->s[v->n].name = name; v->s[v->n].type = type; v->s[v->n].count = count; v->s[v->n].data = data;
    v->n++;
}

static void vec_begin(vec *v, const char *kind, const char *name, const dhpsf_config *cfg, int height,
                      dhpsf_sample type, int pixel_stride, const calib_store *cs)
{
    memset(v, 0, sizeof *v);
    v->fixed = dhpsf_arith() == DHPSF_ARITH_FIXED;
    snprintf(v->prov, sizeof v->prov,
             "vector: %s (%s)\n"
             "generator: tools/golden/dhpsf-golden.c version %d, format %u\n"
             "seed: 0x%016llx, per-vector seeds FNV-1a(name, seed) ^ k*golden-ratio\n"
             "library: dhpsf %d.%d.%d, arithmetic %s, commit %s\n"
             "generator built with: %s\n",
             name, kind, GEN_VERSION, GF_VERSION, (unsigned long long)MASTER_SEED, DHPSF_VERSION_MAJOR,
             DHPSF_VERSION_MINOR, DHPSF_VERSION_PATCH, dhpsf_arithmetic(), commit,
#ifdef __VERSION__
             "cc " __VERSION__
#else
             "cc ?"
#endif
    );
    add(v, "kind", GF_TEXT, (uint32_t)strlen(kind), kind);
    add(v, "provenance", GF_TEXT, (uint32_t)strlen(v->prov), v->prov);
    add(v, "calib", GF_TEXT, (uint32_t)strlen(cs->text), cs->text);
    v->cfg_i[0] = cfg->width; v->cfg_i[1] = height; v->cfg_i[2] = cfg->planes; v->cfg_i[3] = cfg->depth_only;
    v->cfg_i[4] = cfg->tile_w; v->cfg_i[5] = cfg->tile_h; v->cfg_i[6] = cfg->q; v->cfg_i[7] = cfg->median;
    v->cfg_i[8] = cfg->peak; v->cfg_i[9] = (int32_t)type; v->cfg_i[10] = pixel_stride;
    v->cfg_f[0] = cfg->annulus_lo_px; v->cfg_f[1] = cfg->annulus_hi_px; v->cfg_f[2] = cfg->smooth_px;
    v->cfg_f[3] = cfg->wiener_sigma; v->cfg_f[4] = cfg->wiener_snr; v->cfg_f[5] = cfg->conf_min;
    add(v, "config", GF_I32, 11, v->cfg_i);
    add(v, "config_f", GF_F32, 6, v->cfg_f);
}

/* The input: in the float vector itself, in the fixed one by digest. */
static void vec_input(vec *v, uint32_t type, uint32_t count, const void *data)
{
    snprintf(v->digest, sizeof v->digest, "%016llx", (unsigned long long)gf_digest(type, data, count));
    if (v->fixed) add(v, "input_digest", GF_TEXT, 16, v->digest);
    else add(v, "input", type, count, data);
}

static void vec_write(vec *v, const char *dir, const char *name)
{
    char path[4096];
    long sz;
    snprintf(path, sizeof path, "%s/%s%s.bin", dir, v->fixed ? "fixed/" : "", name);
    if (gf_write(path, v->s, v->n) != 0) {
        fprintf(stderr, "%s: cannot write %s\n", prog, path);
        exit(1);
    }
    {
        /* digest of every section but the provenance: equal when the outputs are */
        gf_file g;
        uint64_t h = GF_FNV_INIT;
        int k;
        sz = -1;
        if (gf_load(path, &g) == 0) {
            sz = (long)g.len;
            for (k = 0; k < g.n; k++)
                if (strcmp(g.sec[k].name, "provenance") != 0) {
                    h = gf_fnv1a(g.sec[k].name, strlen(g.sec[k].name), h);
                    h = gf_fnv1a(g.sec[k].data, gf_type_size(g.sec[k].type) * g.sec[k].count, h);
                }
        }
        gf_free(&g);
        printf("%-40s %8ld bytes  input %s\n", path, sz, v->digest);
        if (manifest)
            fprintf(manifest, "%-11s %7ld bytes  input %s  content %016llx\n", name, sz, v->digest, (unsigned long long)h);
    }
}

typedef struct {
    float *theta, *p, *conf, *z;
    int32_t *valid;
} tile_cols;

static void tiles_alloc(tile_cols *t, int n)
{
    t->theta = (float *)xmalloc(sizeof(float) * (size_t)n);
    t->p = (float *)xmalloc(sizeof(float) * (size_t)n);
    t->conf = (float *)xmalloc(sizeof(float) * (size_t)n);
    t->z = (float *)xmalloc(sizeof(float) * (size_t)n);
    t->valid = (int32_t *)xmalloc(sizeof(int32_t) * (size_t)n);
}
static void tiles_put(tile_cols *t, int i, const dhpsf_tile *d)
{
    t->theta[i] = d->theta_deg; t->p[i] = d->p_px; t->conf[i] = d->conf; t->z[i] = d->z_mm; t->valid[i] = d->valid;
}
static void tiles_add(vec *v, tile_cols *t, int n)
{
    add(v, "tile_theta", GF_F32, (uint32_t)n, t->theta);
    add(v, "tile_p", GF_F32, (uint32_t)n, t->p);
    add(v, "tile_conf", GF_F32, (uint32_t)n, t->conf);
    add(v, "tile_z", GF_F32, (uint32_t)n, t->z);
    add(v, "tile_valid", GF_I32, (uint32_t)n, t->valid);
}
static void tiles_free(tile_cols *t) { free(t->theta); free(t->p); free(t->conf); free(t->z); free(t->valid); }

static dhpsf_ctx *new_ctx(const dhpsf_config *cfg, const dhpsf_calib *cal, void **mem)
{
    size_t need = dhpsf_workspace_size(cfg, cal);
    dhpsf_ctx *ctx = NULL;
    char *raw;
    if (need == 0) die("configuration rejected");
    raw = (char *)xmalloc(need + DHPSF_WORKSPACE_ALIGN);
    *mem = raw;
    raw += DHPSF_WORKSPACE_ALIGN - ((uintptr_t)raw % DHPSF_WORKSPACE_ALIGN);
    if (dhpsf_init(raw, need, cfg, cal, &ctx) != DHPSF_OK) die("dhpsf_init failed");
    return ctx;
}

/* ------------------------------------------------------------ tile vectors */

typedef struct {
    double theta, p;
    int texture;   /* 0 dead leaves, 1 white noise, 2 flat (sensor noise only) */
} tile_case;

static void gen_tiles(const char *dir, const char *name, int tile, const model *md, const tile_case *cases, int k)
{
    const int S = tile + 64, T = tile * tile;
    calib_store *cs = (calib_store *)xmalloc(sizeof *cs);
    dhpsf_config cfg;
    dhpsf_ctx *ctx;
    void *mem;
    uint8_t *input = (uint8_t *)xmalloc((size_t)k * T);
    float *src = (float *)xmalloc(sizeof(float) * (size_t)S * S), *img = (float *)xmalloc(sizeof(float) * (size_t)S * S);
    float *t = (float *)xmalloc(sizeof(float) * (size_t)T), *truth_th = (float *)xmalloc(sizeof(float) * (size_t)k);
    float *truth_p = (float *)xmalloc(sizeof(float) * (size_t)k);
    tile_cols out;
    vec v;
    int i, j, x, y;
    float *all = (float *)xmalloc(sizeof(float) * (size_t)k * T);
    int pass;
    make_calib(md, cs);
    memset(&cfg, 0, sizeof cfg);
    cfg.width = tile; cfg.tile_w = cfg.tile_h = tile; cfg.q = 4; cfg.depth_only = 1;
    cfg.conf_min = -1.0f;   /* first pass: every tile with a peak, to place the threshold */
    tiles_alloc(&out, k);
    for (i = 0; i < k; i++) {
        uint64_t s = seed_for(name, i);
        memset(img, 0, sizeof(float) * (size_t)S * S);
        if (cases[i].texture == 2) {
            for (j = 0; j < S * S; j++) img[j] = 120.0f;
        } else {
            if (cases[i].texture == 0) texture_leaves(src, S, S, 1, 30.0, 220.0, 6.0, s);
            else for (j = 0; j < S * S; j++) src[j] = (float)(40.0 + 170.0 * rng_uni(&s));
            add_pair(src, img, S, S, cases[i].theta, cases[i].p, md->sigma);
        }
        for (y = 0; y < tile; y++)
            for (x = 0; x < tile; x++) {
                int q = quantise(img[(size_t)(y + 32) * S + x + 32], 1.0, 255.0, &s);
                input[(size_t)i * T + (size_t)y * tile + x] = (uint8_t)q;
                all[(size_t)i * T + (size_t)y * tile + x] = (float)q;
            }
        truth_th[i] = (float)cases[i].theta;
        truth_p[i] = (float)cases[i].p;
    }
    if (fixed_lib) cfg.conf_min = float_vector_conf_min(dir, name, GF_U8, input, (uint32_t)(k * T));
    for (pass = fixed_lib; pass < 2; pass++) {
        if (pass == 1 && !fixed_lib) cfg.conf_min = pick_conf_min(out.conf, k);
        ctx = new_ctx(&cfg, &cs->buf.cal, &mem);
        for (i = 0; i < k; i++) {
            dhpsf_tile d;
            memcpy(t, all + (size_t)i * T, sizeof(float) * (size_t)T);
            if (dhpsf_estimate_tile(ctx, t, (size_t)tile, &d) != DHPSF_OK) die("estimate_tile failed");
            /* the estimator leaves z to the caller: z(θ) of the table for valid tiles */
            d.z_mm = d.valid ? dhpsf_calib_z(&cs->buf.cal, d.theta_deg, NULL) : NAN;
            if (pass == 1 && !fixed_lib) check_margin(name, i, &d, &cs->buf.cal, cfg.conf_min, 0);
            tiles_put(&out, i, &d);
        }
        free(mem);
    }
    vec_begin(&v, "tiles", name, &cfg, tile, DHPSF_SAMPLE_U8, 1, cs);
    vec_input(&v, GF_U8, (uint32_t)(k * T), input);
    add(&v, "truth_theta", GF_F32, (uint32_t)k, truth_th);
    add(&v, "truth_p", GF_F32, (uint32_t)k, truth_p);
    tiles_add(&v, &out, k);
    vec_write(&v, dir, name);
    tiles_free(&out);
    free(cs); free(input); free(src); free(img); free(t); free(all); free(truth_th); free(truth_p);
}

/* ----------------------------------------------------------- frame vectors */

typedef double (*depth_fn)(int x, int y, int w, int h);

/* One plane: a gently slanted plane (a tile should lie at one depth: θ
 * turns 1.7° per mm), two small patches at other depths (outliers for the
 * median filter) and a textureless block (invalid tiles). */
static double depth_grey(int x, int y, int w, int h)
{
    if (x >= 70 && x < 90 && y >= 40 && y < 60) return 1038.0;
    if (x >= 120 && x < 140 && y >= 96 && y < 116) return 962.0;
    return 985.0 + 12.0 * x / (w - 1) + 2.0 * y / (h - 1);
}
static int flat_grey(int x, int y) { return x >= 120 && y >= 0 && y < 56; }

/* RGB: depth changing with the row and a little with the column. */
static double depth_rgb(int x, int y, int w, int h) { return 990.0 + 10.0 * y / (h - 1) + 2.0 * x / (w - 1); }
static int flat_none(int x, int y) { (void)x; (void)y; return 0; }

static void gen_frame(const char *dir, const char *name, int w, int h, int planes, dhpsf_sample type, double maxval,
                      const model *md, depth_fn depth, int (*flat)(int, int))
{
    enum { LAYERS = 40 };
    const size_t npx = (size_t)w * h;
    calib_store *cs = (calib_store *)xmalloc(sizeof *cs);
    dhpsf_config cfg;
    dhpsf_ctx *ctx;
    dhpsf_grid grid;
    dhpsf_framebuf fb;
    dhpsf_sink sink;
    dhpsf_band band;
    dhpsf_tile *tiles = NULL;
    void *mem;
    float *src = (float *)xmalloc(sizeof(float) * npx * planes), *img = (float *)xmalloc(sizeof(float) * npx * planes);
    float *layer = (float *)xmalloc(sizeof(float) * npx), *zmap = (float *)xmalloc(sizeof(float) * npx);
    float *depth_out = (float *)xmalloc(sizeof(float) * npx), *restored = (float *)xmalloc(sizeof(float) * npx * planes);
    float *sigma_out = (float *)xmalloc(sizeof(float) * npx);
    float *truth_z;
    void *input = xmalloc(npx * planes * (type == DHPSF_SAMPLE_U16 ? 2 : 1));
    double zlo = 1e9, zhi = -1e9, scale = maxval / 255.0;
    uint64_t s = seed_for(name, 0);
    tile_cols out;
    vec v;
    int i, c, l, x, y, ntiles = 0, pass;
    int32_t gridv[2];
    make_calib(md, cs);
    memset(&cfg, 0, sizeof cfg);
    cfg.width = w; cfg.planes = planes; cfg.tile_w = cfg.tile_h = 64; cfg.q = 4; cfg.median = 3;
    cfg.conf_min = -1.0f;   /* first pass: every tile with a peak, to place the threshold */

    /* layered depth model (docs/algorithm.md §1): each depth layer's texture blurred by its own pairs */
    texture_leaves(src, w, h, planes, 30.0 * scale, 220.0 * scale, 6.0 * scale, s);
    for (y = 0; y < h; y++)
        for (x = 0; x < w; x++) {
            double z = depth(x, y, w, h);
            zmap[(size_t)y * w + x] = (float)z;
            if (z < zlo) zlo = z;
            if (z > zhi) zhi = z;
            if (flat(x, y))
                for (c = 0; c < planes; c++) src[(size_t)c * npx + (size_t)y * w + x] = (float)(140.0 * scale);
        }
    for (l = 0; l < LAYERS; l++) {
        double a = zlo + (zhi - zlo) * l / LAYERS, b = zlo + (zhi - zlo) * (l + 1) / LAYERS, zc = 0.5 * (a + b);
        int any = 0;
        for (c = 0; c < planes; c++) {
            for (i = 0; i < (int)npx; i++) {
                int in = zmap[i] >= a && (zmap[i] < b || (l == LAYERS - 1 && zmap[i] <= b));
                layer[i] = in ? src[(size_t)c * npx + i] : 0.0f;
                any |= in;
            }
            if (any) add_pair(layer, img + (size_t)c * npx, w, h, model_theta(md, c, zc), model_p(md, c, zc), md->sigma);
        }
    }
    for (y = 0; y < h; y++)
        for (x = 0; x < w; x++)
            for (c = 0; c < planes; c++) {
                int q = quantise(img[(size_t)c * npx + (size_t)y * w + x], 1.0 * scale, maxval, &s);
                size_t k = ((size_t)y * w + x) * planes + c;   /* interleaved */
                if (type == DHPSF_SAMPLE_U16) ((uint16_t *)input)[k] = (uint16_t)q;
                else ((uint8_t *)input)[k] = (uint8_t)q;
            }

    if (fixed_lib)
        cfg.conf_min = float_vector_conf_min(dir, name, type == DHPSF_SAMPLE_U16 ? GF_U16 : GF_U8, input,
                                             (uint32_t)(npx * planes));
    for (pass = fixed_lib; pass < 2; pass++) {
        if (pass == 1 && !fixed_lib) {
            float *conf = (float *)xmalloc(sizeof(float) * (size_t)ntiles);
            for (i = 0; i < ntiles; i++) conf[i] = tiles[i].conf;
            cfg.conf_min = pick_conf_min(conf, ntiles);
            free(conf);
            free(tiles);
        }
        ctx = new_ctx(&cfg, &cs->buf.cal, &mem);
        if (dhpsf_grid_for(ctx, h, &grid) != DHPSF_OK) die("grid_for failed");
        ntiles = grid.cols * grid.rows;
        tiles = (dhpsf_tile *)xmalloc(sizeof(dhpsf_tile) * (size_t)ntiles);
        memset(&fb, 0, sizeof fb);
        fb.width = w; fb.height = h;
        fb.depth_mm = depth_out; fb.depth_stride = (size_t)w;
        fb.sigma_mm = sigma_out; fb.sigma_stride = (size_t)w;
        for (c = 0; c < planes; c++) fb.restored[c] = restored + (size_t)c * npx;
        fb.restored_stride = (size_t)w;
        fb.tiles = tiles; fb.tiles_cols = grid.cols; fb.tiles_rows = grid.rows;
        dhpsf_framebuf_sink(&fb, &sink);
        memset(&band, 0, sizeof band);
        band.width = w; band.rows = h; band.planes = planes; band.type = type;
        for (c = 0; c < planes; c++)
            band.plane[c] = (const char *)input + (size_t)c * (type == DHPSF_SAMPLE_U16 ? 2 : 1);
        band.pixel_stride = (size_t)planes;
        band.row_stride = (size_t)w * planes * (type == DHPSF_SAMPLE_U16 ? 2 : 1);
        if (dhpsf_process_frame(ctx, &band, &sink) != DHPSF_OK || fb.overflow) die("process_frame failed");
        free(mem);
    }
    truth_z = (float *)xmalloc(sizeof(float) * (size_t)ntiles);
    tiles_alloc(&out, ntiles);
    for (i = 0; i < ntiles; i++) {
        int gx = grid.x0 + (i % grid.cols) * grid.step_x, gy = grid.y0 + (i / grid.cols) * grid.step_y;
        tiles_put(&out, i, &tiles[i]);
        truth_z[i] = zmap[(size_t)gy * w + gx];
        if (!fixed_lib) check_margin(name, i, &tiles[i], &cs->buf.cal, cfg.conf_min, 1);
    }
    gridv[0] = grid.cols; gridv[1] = grid.rows;
    vec_begin(&v, "frame", name, &cfg, h, type, planes, cs);
    vec_input(&v, type == DHPSF_SAMPLE_U16 ? GF_U16 : GF_U8, (uint32_t)(npx * planes), input);
    add(&v, "grid", GF_I32, 2, gridv);
    add(&v, "truth_z", GF_F32, (uint32_t)ntiles, truth_z);
    tiles_add(&v, &out, ntiles);
    add(&v, "depth", GF_F32, (uint32_t)npx, depth_out);
    add(&v, "sigma", GF_F32, (uint32_t)npx, sigma_out);
    add(&v, "restored", GF_F32, (uint32_t)(npx * planes), restored);
    vec_write(&v, dir, name);
    tiles_free(&out);
    free(cs); free(src); free(img); free(layer); free(zmap); free(depth_out); free(sigma_out); free(restored);
    free(input); free(tiles); free(truth_z);
}

int main(int argc, char **argv)
{
    static const tile_case cases64[] = {
        {12.5, 5.3, 0}, {33.0, 6.1, 0}, {47.3, 6.8, 1}, {60.0, 7.6, 0}, {88.8, 5.8, 0}, {90.0, 7.0, 1},
        {105.2, 6.4, 0}, {122.0, 5.5, 0}, {141.7, 7.3, 1}, {166.0, 6.6, 0}, {178.6, 6.0, 0}, {0.0, 0.0, 2},
    };
    static const tile_case cases128[] = {
        {8.0, 8.4, 0}, {51.5, 10.2, 0}, {97.3, 11.6, 1}, {133.3, 9.1, 0}, {0.0, 0.0, 2},
    };
    model m64 = {5.0, 5.0, 8.0, 1.3, {0, 0, 0}, {1, 1, 1}, 1};
    model m128 = {5.0, 8.0, 12.0, 1.6, {0, 0, 0}, {1, 1, 1}, 1};
    model mgrey = {5.0, 5.5, 7.5, 1.3, {0, 0, 0}, {1, 1, 1}, 1};
    model mrgb = {5.0, 5.5, 7.5, 1.3, {3.0, 0.0, -3.0}, {1.08, 1.0, 0.93}, 3};
    const char *dir = NULL;
    int i;
    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--commit") == 0 && i + 1 < argc) commit = argv[++i];
        else if (argv[i][0] == '-') {
            fprintf(stderr, "usage: %s [--commit ID] DIR\n", prog);
            return 2;
        } else dir = argv[i];
    }
    if (!dir) {
        fprintf(stderr, "usage: %s [--commit ID] DIR\n", prog);
        return 2;
    }
    fixed_lib = dhpsf_arith() == DHPSF_ARITH_FIXED;
    {
        /* MANIFEST: what a regeneration changed shows in one small text diff */
        char path[4096];
        snprintf(path, sizeof path, "%s/%sMANIFEST", dir, fixed_lib ? "fixed/" : "");
        char err[4200];
        if (outfile_open(&manifest_out, path, 0, err, sizeof err) != 0) die(err);
        manifest = manifest_out.f;
        fprintf(manifest, "# golden vectors (docs/golden.md): tools/golden/dhpsf-golden.c version %d, format %u, seed 0x%016llx\n"
                          "# library dhpsf %d.%d.%d, arithmetic %s, commit %s; FNV-1a 64 digests\n",
                GEN_VERSION, GF_VERSION, (unsigned long long)MASTER_SEED, DHPSF_VERSION_MAJOR, DHPSF_VERSION_MINOR,
                DHPSF_VERSION_PATCH, dhpsf_arithmetic(), commit);
    }
    gen_tiles(dir, "tile64", 64, &m64, cases64, (int)(sizeof cases64 / sizeof cases64[0]));
    gen_tiles(dir, "tile128", 128, &m128, cases128, (int)(sizeof cases128 / sizeof cases128[0]));
    gen_frame(dir, "frame_grey", 192, 160, 1, DHPSF_SAMPLE_U16, 4095.0, &mgrey, depth_grey, flat_grey);
    gen_frame(dir, "frame_rgb", 128, 96, 3, DHPSF_SAMPLE_U8, 255.0, &mrgb, depth_rgb, flat_none);
    {
        char err[4200];
        if (outfile_commit(&manifest_out, err, sizeof err) != 0) die(err);
    }
    if (coin_tosses) {
        fprintf(stderr, "%s: %d tile(s) too close to a validity threshold; change the scene or seed\n", prog,
                coin_tosses);
        return 1;
    }
    return 0;
}
