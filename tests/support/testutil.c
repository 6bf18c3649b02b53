/* Shared test helpers; see testutil.h. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "testutil.h"

#define TU_PI 3.14159265358979323846

/* ------------------------------------------------------------------ PRNG */

void tu_rng_seed(tu_rng *r, uint64_t seed) { r->s = seed * 0x9e3779b97f4a7c15ULL + 0x632be59bd9b4e019ULL; }

uint64_t tu_rng_u64(tu_rng *r)
{
    uint64_t z = (r->s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

double tu_rng_uniform(tu_rng *r) { return (double)(tu_rng_u64(r) >> 11) * (1.0 / 9007199254740992.0); }

double tu_rng_gauss(tu_rng *r)
{
    double u = tu_rng_uniform(r), v = tu_rng_uniform(r);
    if (u < 1e-300) u = 1e-300;
    return sqrt(-2.0 * log(u)) * cos(2.0 * TU_PI * v);
}

int tu_rng_range(tu_rng *r, int lo, int hi)
{
    return lo + (int)(tu_rng_u64(r) % (uint64_t)(hi - lo + 1));
}

/* ---------------------------------------------------------------- images */

void *tu_xmalloc(size_t n)
{
    void *p = malloc(n ? n : 1);
    if (!p) {
        fprintf(stderr, "testutil: out of memory (%zu bytes)\n", n);
        abort();
    }
    return p;
}

float *tu_image(int w, int h)
{
    float *p = (float *)calloc((size_t)w * (size_t)h, sizeof(float));
    if (!p) {
        fprintf(stderr, "testutil: out of memory (%dx%d image)\n", w, h);
        abort();
    }
    return p;
}

void tu_fill(float *img, int w, int h, float v)
{
    size_t i, n = (size_t)w * (size_t)h;
    for (i = 0; i < n; i++) img[i] = v;
}

void tu_texture_noise(float *img, int w, int h, float lo, float hi, uint64_t seed)
{
    tu_rng r;
    size_t i, n = (size_t)w * (size_t)h;
    tu_rng_seed(&r, seed);
    for (i = 0; i < n; i++) img[i] = lo + (hi - lo) * (float)tu_rng_uniform(&r);
}

void tu_texture_leaves(float *img, int w, int h, float lo, float hi, uint64_t seed)
{
    const double rmin = 1.5, rmax = 40.0, a = (rmin / rmax) * (rmin / rmax);
    tu_rng r;
    long k, count = (long)w * h / 10;
    tu_rng_seed(&r, seed);
    tu_fill(img, w, h, 0.5f * (lo + hi));
    for (k = 0; k < count; k++) {
        /* density ∝ 1/r³ on [rmin, rmax]: scale invariant */
        double u = tu_rng_uniform(&r), rad = rmin / sqrt(a + u * (1.0 - a));
        double cx = tu_rng_uniform(&r) * (w + 2 * rmax) - rmax, cy = tu_rng_uniform(&r) * (h + 2 * rmax) - rmax;
        float v = lo + (hi - lo) * (float)tu_rng_uniform(&r);
        int x0 = (int)floor(cx - rad), x1 = (int)ceil(cx + rad), y0 = (int)floor(cy - rad), y1 = (int)ceil(cy + rad);
        int x, y;
        if (x0 < 0) x0 = 0;
        if (y0 < 0) y0 = 0;
        if (x1 > w - 1) x1 = w - 1;
        if (y1 > h - 1) y1 = h - 1;
        for (y = y0; y <= y1; y++)
            for (x = x0; x <= x1; x++)
                if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= rad * rad) img[(size_t)y * w + x] = v;
    }
}

void tu_add_noise(float *img, int w, int h, float sd, uint64_t seed)
{
    tu_rng r;
    size_t i, n = (size_t)w * (size_t)h;
    tu_rng_seed(&r, seed ^ 0x5eed0123456789ULL);
    for (i = 0; i < n; i++) img[i] += sd * (float)tu_rng_gauss(&r);
}

/* ------------------------------------------------------- image formation */

static int reflect(int i, int len)
{
    if (len == 1) return 0;
    while (i < 0 || i >= len) {
        if (i < 0) i = -i;
        if (i >= len) i = 2 * len - 2 - i;
    }
    return i;
}

/* Pixel-integrated 1-D Gaussian centred at d: k[i + R], i in [-R, R]. */
static int lobe_kernel(double d, double sigma, double *k, int cap)
{
    int R = (int)ceil(fabs(d) + 5.0 * sigma) + 1, i;
    double s = 0.0, c = 1.0 / (sigma * sqrt(2.0));
    if (2 * R + 1 > cap) R = (cap - 1) / 2;
    for (i = -R; i <= R; i++) {
        k[i + R] = 0.5 * (erf((i + 0.5 - d) * c) - erf((i - 0.5 - d) * c));
        s += k[i + R];
    }
    for (i = 0; i < 2 * R + 1; i++) k[i] /= s;
    return R;
}

void tu_convolve_lobe(const float *src, float *dst, int w, int h, double dx, double dy, double sigma,
                      double weight)
{
    double kx[512], ky[512];
    int rx = lobe_kernel(dx, sigma, kx, 512), ry = lobe_kernel(dy, sigma, ky, 512), x, y, i;
    double *tmp = (double *)tu_xmalloc(sizeof(double) * (size_t)w * h);
    /* image(x) = Σ_i src(x − i)·k(i): a point at 0 lands at +d */
    for (y = 0; y < h; y++) {
        const float *s = src + (size_t)y * w;
        double *t = tmp + (size_t)y * w;
        for (x = 0; x < w; x++) {
            double acc = 0.0;
            if (x - rx >= 0 && x + rx < w)
                for (i = -rx; i <= rx; i++) acc += kx[i + rx] * s[x - i];
            else
                for (i = -rx; i <= rx; i++) acc += kx[i + rx] * s[reflect(x - i, w)];
            t[x] = acc;
        }
    }
    for (y = 0; y < h; y++) {
        float *d = dst + (size_t)y * w;
        for (x = 0; x < w; x++) {
            double acc = 0.0;
            for (i = -ry; i <= ry; i++) acc += ky[i + ry] * tmp[(size_t)reflect(y - i, h) * w + x];
            d[x] += (float)(weight * acc);
        }
    }
    free(tmp);
}

void tu_render_pair(const float *src, float *dst, int w, int h, double theta_deg, double p_px, double sigma_px)
{
    double th = theta_deg * TU_PI / 180.0, dx = p_px * cos(th), dy = p_px * sin(th);
    memset(dst, 0, sizeof(float) * (size_t)w * h);
    tu_convolve_lobe(src, dst, w, h, dx, dy, sigma_px, 0.5);
    tu_convolve_lobe(src, dst, w, h, -dx, -dy, sigma_px, 0.5);
}

void tu_render_focus(const float *src, float *dst, int w, int h, double sigma_px)
{
    memset(dst, 0, sizeof(float) * (size_t)w * h);
    tu_convolve_lobe(src, dst, w, h, 0.0, 0.0, sigma_px, 1.0);
}

static void add_point_lobe(float *dst, int w, int h, double cx, double cy, double sigma, double e)
{
    double kx[512], ky[512];
    int ix = (int)floor(cx), iy = (int)floor(cy);
    int rx = lobe_kernel(cx - ix, sigma, kx, 512), ry = lobe_kernel(cy - iy, sigma, ky, 512), i, j;
    for (j = -ry; j <= ry; j++)
        for (i = -rx; i <= rx; i++) {
            int x = ix + i, y = iy + j;
            if (x >= 0 && x < w && y >= 0 && y < h) dst[(size_t)y * w + x] += (float)(e * kx[i + rx] * ky[j + ry]);
        }
}

void tu_render_point_pair(float *dst, int w, int h, double cx, double cy, double theta_deg, double p_px,
                          double sigma_px, double energy)
{
    double th = theta_deg * TU_PI / 180.0, dx = p_px * cos(th), dy = p_px * sin(th);
    add_point_lobe(dst, w, h, cx + dx, cy + dy, sigma_px, 0.5 * energy);
    add_point_lobe(dst, w, h, cx - dx, cy - dy, sigma_px, 0.5 * energy);
}

void tu_render_layers(const float *src, const unsigned char *label, int nlabels, const double *theta_deg,
                      const double *p_px, double sigma_px, float *dst, int w, int h)
{
    size_t i, n = (size_t)w * h;
    float *masked = tu_image(w, h);
    int l;
    memset(dst, 0, sizeof(float) * n);
    for (l = 0; l < nlabels; l++) {
        double th = theta_deg[l] * TU_PI / 180.0, dx = p_px[l] * cos(th), dy = p_px[l] * sin(th);
        for (i = 0; i < n; i++) masked[i] = label[i] == l ? src[i] : 0.0f;
        tu_convolve_lobe(masked, dst, w, h, dx, dy, sigma_px, 0.5);
        tu_convolve_lobe(masked, dst, w, h, -dx, -dy, sigma_px, 0.5);
    }
    free(masked);
}

/* ----------------------------------------------------------- calibration */

void tu_calib_linear(tu_calib *c, int n, float z0, float z1, float th0, float th1, float p0, float p1, float sigma)
{
    int i;
    memset(c, 0, sizeof *c);
    for (i = 0; i < n; i++) {
        double f = (double)i / (double)(n - 1);
        c->z[i] = (float)(z0 + f * (z1 - z0));
        c->theta[i] = (float)(th0 + f * (th1 - th0));
        c->p[i] = (float)(p0 + f * (p1 - p0));
    }
    c->cal.n = n;
    c->cal.z_mm = c->z;
    c->cal.theta_deg = c->theta;
    c->cal.p_px = c->p;
    c->cal.sigma_px = sigma;
    c->cal.theta_min_deg = th0 < th1 ? th0 : th1;
    c->cal.theta_max_deg = th0 < th1 ? th1 : th0;
    c->cal.p_min_px = p0 < p1 ? p0 : p1;
    c->cal.p_max_px = p0 < p1 ? p1 : p0;
}

void tu_calib_default(tu_calib *c) { tu_calib_linear(c, 21, 950.0f, 1050.0f, 5.0f, 175.0f, 6.5f, 7.5f, 1.3f); }

double tu_model_theta(double z) { return 5.0 + 170.0 * (z - 950.0) / 100.0; }
double tu_model_p(double z) { return 6.5 + (z - 950.0) / 100.0; }

dhpsf_config tu_config(int width, int tile, int q)
{
    dhpsf_config c;
    memset(&c, 0, sizeof c);
    c.width = width;
    c.tile_w = c.tile_h = tile;
    c.q = q;
    return c;
}

/* ------------------------------------------------------------- workspace */

void *tu_ws_alloc(tu_ws *w, size_t size)
{
    size_t i;
    w->raw = (unsigned char *)tu_xmalloc(size + 2 * TU_CANARY + 64);
    w->ws = w->raw + TU_CANARY + (64 - ((uintptr_t)(w->raw + TU_CANARY) % 64)) % 64;
    w->size = size;
    for (i = 0; i < TU_CANARY; i++) {
        w->ws[-1 - (long)i] = (unsigned char)(0xA5 ^ i);
        w->ws[size + i] = (unsigned char)(0x5A ^ i);
    }
    return w->ws;
}

int tu_ws_canary_ok(const tu_ws *w)
{
    size_t i;
    for (i = 0; i < TU_CANARY; i++)
        if (w->ws[-1 - (long)i] != (unsigned char)(0xA5 ^ i) || w->ws[w->size + i] != (unsigned char)(0x5A ^ i))
            return 0;
    return 1;
}

void tu_ws_free(tu_ws *w)
{
    free(w->raw);
    w->raw = w->ws = NULL;
    w->size = 0;
}

dhpsf_ctx *tu_ctx_new(tu_ws *w, const dhpsf_config *cfg, const dhpsf_calib *cal, dhpsf_err *err)
{
    size_t size = dhpsf_workspace_size(cfg, cal);
    dhpsf_ctx *ctx = NULL;
    dhpsf_err e;
    memset(w, 0, sizeof *w);
    if (size == 0) {
        dhpsf_config c = *cfg;
        e = dhpsf_config_resolve(&c, cal);
        if (err) *err = e ? e : DHPSF_ERR_ARG;
        return NULL;
    }
    tu_ws_alloc(w, size);
    e = dhpsf_init(w->ws, size, cfg, cal, &ctx);
    if (err) *err = e;
    if (e) {
        tu_ws_free(w);
        return NULL;
    }
    return ctx;
}

/* ------------------------------------------------------------------ sink */

static void cap_row(void *user, dhpsf_row_kind kind, int plane, int y, const float *data, int width)
{
    tu_capture *c = (tu_capture *)user;
    float *dst;
    if ((int)kind < 0 || (int)kind > 3 || plane < 0 || plane >= c->planes || (kind != DHPSF_ROW_RESTORED && plane != 0) ||
        width != c->width || y < 0 || y >= c->height || !data) {
        c->errors++;
        return;
    }
    if (y != c->next_y[kind][plane]) c->errors++;
    c->next_y[kind][plane] = y + 1;
    c->rows_seen[kind][plane]++;
    if (kind == DHPSF_ROW_RESTORED) c->restored_total++;
    dst = kind == DHPSF_ROW_DEPTH ? c->depth : kind == DHPSF_ROW_CONF ? c->conf
        : kind == DHPSF_ROW_SIGMA ? c->sigma : c->restored[plane];
    memcpy(dst + (size_t)y * c->width, data, sizeof(float) * (size_t)width);
}

static void cap_tiles(void *user, int grid_row, const dhpsf_tile *tiles, int cols)
{
    tu_capture *c = (tu_capture *)user;
    if (grid_row != c->tile_rows_seen || grid_row >= c->grid_rows || cols != c->grid_cols || !tiles) {
        c->errors++;
        return;
    }
    c->tile_rows_seen++;
    memcpy(c->tiles + (size_t)grid_row * c->grid_cols, tiles, sizeof(dhpsf_tile) * (size_t)cols);
}

void tu_capture_init(tu_capture *c, int width, int height, int planes, int grid_cols, int grid_rows)
{
    int p;
    size_t n = (size_t)width * height;
    memset(c, 0, sizeof *c);
    c->width = width;
    c->height = height;
    c->planes = planes;
    c->depth = tu_image(width, height);
    c->conf = tu_image(width, height);
    c->sigma = tu_image(width, height);
    for (p = 0; p < planes; p++) c->restored[p] = tu_image(width, height);
    for (p = 0; p < planes; p++) memset(c->restored[p], 0xff, n * sizeof(float)); /* NaN until written */
    memset(c->depth, 0xff, n * sizeof(float));
    memset(c->conf, 0xff, n * sizeof(float));
    memset(c->sigma, 0xff, n * sizeof(float));
    c->grid_cols = grid_cols;
    c->grid_rows = grid_rows;
    c->tiles = (dhpsf_tile *)calloc((size_t)(grid_cols > 0 ? grid_cols : 1) * (grid_rows > 0 ? grid_rows : 1),
                                    sizeof(dhpsf_tile));
    if (!c->tiles) abort();
}

void tu_capture_free(tu_capture *c)
{
    int p;
    free(c->depth);
    free(c->conf);
    free(c->sigma);
    for (p = 0; p < 3; p++) free(c->restored[p]);
    free(c->tiles);
    memset(c, 0, sizeof *c);
}

void tu_capture_sink(tu_capture *c, dhpsf_sink *sink)
{
    sink->user = c;
    sink->row = cap_row;
    sink->tiles = cap_tiles;
}

int tu_capture_complete(const tu_capture *c, int depth_only)
{
    int p;
    if (c->errors) return 0;
    if (c->rows_seen[DHPSF_ROW_DEPTH][0] != c->height || c->rows_seen[DHPSF_ROW_CONF][0] != c->height ||
        c->rows_seen[DHPSF_ROW_SIGMA][0] != c->height) return 0;
    if (c->tile_rows_seen != c->grid_rows) return 0;
    if (!depth_only)
        for (p = 0; p < c->planes; p++)
            if (c->rows_seen[DHPSF_ROW_RESTORED][p] != c->height) return 0;
    return 1;
}

dhpsf_band tu_band_f32(const float *rows, int width, int nrows, size_t stride)
{
    dhpsf_band b;
    memset(&b, 0, sizeof b);
    b.width = width;
    b.rows = nrows;
    b.planes = 1;
    b.type = DHPSF_SAMPLE_F32;
    b.plane[0] = rows;
    b.pixel_stride = 1;
    b.row_stride = stride * sizeof(float);
    return b;
}

int tu_fixed(void) { return dhpsf_arith() == DHPSF_ARITH_FIXED; }

void tu_to_u16(const float *rows, int width, int nrows, size_t stride, uint16_t *out)
{
    int x, y;
    for (y = 0; y < nrows; y++)
        for (x = 0; x < width; x++) {
            float v = rows[(size_t)y * stride + x];
            long q = v != v ? 0 : v <= 0.0f ? 0 : v >= 65535.0f ? 65535 : lroundf(v);
            out[(size_t)y * width + x] = (uint16_t)q;
        }
}

dhpsf_err tu_push_float(dhpsf_ctx *ctx, const float *rows, int width, int nrows, size_t stride)
{
    dhpsf_band b = tu_band_f32(rows, width, nrows, stride);
    dhpsf_err e;
    uint16_t *u;
    if (!tu_fixed() || nrows <= 0) return dhpsf_push_rows(ctx, &b);
    u = (uint16_t *)tu_xmalloc(sizeof(uint16_t) * (size_t)width * nrows);
    tu_to_u16(rows, width, nrows, stride, u);
    b.type = DHPSF_SAMPLE_U16;
    b.plane[0] = u;
    b.row_stride = sizeof(uint16_t) * (size_t)width;
    e = dhpsf_push_rows(ctx, &b);
    free(u);
    return e;
}

dhpsf_err tu_process_float(dhpsf_ctx *ctx, const float *img, int width, int height, size_t stride,
                           const dhpsf_sink *sink)
{
    dhpsf_err e = dhpsf_frame_begin(ctx, height, sink);
    if (e) return e;
    e = tu_push_float(ctx, img, width, height, stride);
    return e ? e : dhpsf_frame_end(ctx);
}

/* ----------------------------------------------------------------- stats */

double tu_rms_diff(const float *a, const float *b, int w, int h, int margin)
{
    double s = 0.0;
    long n = 0;
    int x, y;
    for (y = margin; y < h - margin; y++)
        for (x = margin; x < w - margin; x++) {
            double d = (double)a[(size_t)y * w + x] - b[(size_t)y * w + x];
            s += d * d;
            n++;
        }
    return n ? sqrt(s / n) : NAN;
}

double tu_max_abs_diff(const float *a, const float *b, int w, int h, int margin)
{
    double m = 0.0;
    int x, y;
    for (y = margin; y < h - margin; y++)
        for (x = margin; x < w - margin; x++) {
            double d = fabs((double)a[(size_t)y * w + x] - b[(size_t)y * w + x]);
            if (!(d <= m)) m = d; /* NaN propagates */
        }
    return m;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y ? 1 : 0;
}

double tu_median(double *v, int n)
{
    if (n <= 0) return NAN;
    qsort(v, (size_t)n, sizeof(double), cmp_double);
    return n & 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double tu_angle_diff(double a, double b)
{
    double d = fmod(fabs(a - b), 180.0);
    return d > 90.0 ? 180.0 - d : d;
}

/* ----------------------------------------------------------------- files */

const char *tu_data_path(const char *name)
{
    static char buf[4096];
    const char *env = getenv("DHPSF_TEST_DATA");
    char exe[2048];
    ssize_t n;
    if (env && *env) {
        snprintf(buf, sizeof buf, "%s/%s", env, name);
        return buf;
    }
    snprintf(buf, sizeof buf, "tests/data/%s", name);
    if (access(buf, R_OK) == 0) return buf;
    n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n > 0) {
        char *slash;
        exe[n] = '\0';
        slash = strrchr(exe, '/');
        if (slash) {
            *slash = '\0';
            snprintf(buf, sizeof buf, "%s/../../tests/data/%s", exe, name);
            if (access(buf, R_OK) == 0) return buf;
        }
    }
    snprintf(buf, sizeof buf, "tests/data/%s", name);
    return buf;
}

char *tu_read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    char *buf;
    long n;
    if (!f) return NULL;
    if (fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        return NULL;
    }
    buf = (char *)tu_xmalloc((size_t)n + 1);
    if (fread(buf, 1, (size_t)n, f) != (size_t)n) {
        fclose(f);
        free(buf);
        return NULL;
    }
    fclose(f);
    buf[n] = '\0';
    if (len) *len = (size_t)n;
    return buf;
}
