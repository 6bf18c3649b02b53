/* Shared helpers of the CMocka tests: a deterministic PRNG, synthetic
 * textures, the two-lobe image formation model with exact (pixel-integrated)
 * sub-pixel Gaussian lobes, calibrations made from formulas, aligned
 * workspaces with canaries and a checking output sink.
 *
 * Images are float, row-major, stride = width, unless stated otherwise.
 * Nothing here is used by the library; the sink callbacks never allocate (the
 * noalloc test arms an aborting malloc around the processing calls). */
#ifndef DHPSF_TESTUTIL_H
#define DHPSF_TESTUTIL_H
#include <stddef.h>
#include <stdint.h>
#include "dhpsf/dhpsf.h"

/* ------------------------------------------------------------------ PRNG */

/* splitmix64: tiny, deterministic on every platform. */
typedef struct {
    uint64_t s;
} tu_rng;

void tu_rng_seed(tu_rng *r, uint64_t seed);
uint64_t tu_rng_u64(tu_rng *r);
double tu_rng_uniform(tu_rng *r);            /* [0, 1) */
double tu_rng_gauss(tu_rng *r);              /* N(0, 1), Box-Muller */
int tu_rng_range(tu_rng *r, int lo, int hi); /* uniform integer in [lo, hi] */

/* ---------------------------------------------------------------- images */

float *tu_image(int w, int h); /* zeroed; aborts when out of memory */
void *tu_xmalloc(size_t n);    /* aborts when out of memory */

/* Uniform white noise in [lo, hi). */
void tu_texture_noise(float *img, int w, int h, float lo, float hi, uint64_t seed);
/* Dead leaves: opaque discs of scale-invariant radii (1.5..40 px) and
 * uniform grey in [lo, hi), painted over each other. Sharp edges at every
 * scale give the broadband spectrum the cepstrum needs. */
void tu_texture_leaves(float *img, int w, int h, float lo, float hi, uint64_t seed);
/* Adds N(0, sd²) to every pixel. */
void tu_add_noise(float *img, int w, int h, float sd, uint64_t seed);
void tu_fill(float *img, int w, int h, float v);

/* One Gaussian lobe of sd sigma, integrated over each pixel (erf), centred
 * at (dx, dy) px from the origin; separable. dst += weight · (src * lobe),
 * mirrored at the image borders (the edge sample not repeated). */
void tu_convolve_lobe(const float *src, float *dst, int w, int h, double dx, double dy, double sigma,
                      double weight);
/* dst = src * ½[g(· − d) + g(· + d)], d = p·(cos θ, sin θ), x = column,
 * y = row (down), θ from +x towards +y. */
void tu_render_pair(const float *src, float *dst, int w, int h, double theta_deg, double p_px,
                    double sigma_px);
/* dst = src * g (one centred lobe: the all-in-focus image). */
void tu_render_focus(const float *src, float *dst, int w, int h, double sigma_px);
/* Point source of total energy `energy` at (cx, cy): dst += the lobe pair. */
void tu_render_point_pair(float *dst, int w, int h, double cx, double cy, double theta_deg, double p_px,
                          double sigma_px, double energy);
/* i = Σ_l (src · [label == l]) * pair(θ_l, p_l): the layered depth model of
 * docs/algorithm.md §1 for a scene of nlabels depths. dst is overwritten. */
void tu_render_layers(const float *src, const unsigned char *label, int nlabels, const double *theta_deg,
                      const double *p_px, double sigma_px, float *dst, int w, int h);

/* ----------------------------------------------------------- calibration */

typedef struct {
    dhpsf_calib cal;
    float z[DHPSF_CAL_MAX_SAMPLES];
    float theta[DHPSF_CAL_MAX_SAMPLES];
    float p[DHPSF_CAL_MAX_SAMPLES];
} tu_calib;

/* n samples, z linear z0..z1, θ linear th0..th1 (unwrapped), p linear
 * p0..p1; θ and p ranges = the table ends; no suggestions. */
void tu_calib_linear(tu_calib *c, int n, float z0, float z1, float th0, float th1, float p0, float p1,
                     float sigma);
/* The project's standard test camera: z 950..1050 mm, θ 5..175°, p 6.5..7.5
 * px, σ 1.3 px, 21 samples. */
void tu_calib_default(tu_calib *c);
/* θ and p of the linear model at z (θ unwrapped). */
double tu_model_theta(double z);
double tu_model_p(double z);

/* A config with the given frame width and tile (square), q; the rest 0. */
dhpsf_config tu_config(int width, int tile, int q);

/* ------------------------------------------------------------- workspace */

#define TU_CANARY 256 /* bytes before and after the workspace */

typedef struct {
    unsigned char *raw;
    unsigned char *ws;
    size_t size;
} tu_ws;

/* size bytes at a 64-byte aligned address, TU_CANARY canary bytes either side. */
void *tu_ws_alloc(tu_ws *w, size_t size);
int tu_ws_canary_ok(const tu_ws *w); /* 1 when no canary byte changed */
void tu_ws_free(tu_ws *w);
/* Allocates the workspace dhpsf_workspace_size asks for and inits; NULL on
 * any error (the error is stored in *err when err is not NULL). */
dhpsf_ctx *tu_ctx_new(tu_ws *w, const dhpsf_config *cfg, const dhpsf_calib *cal, dhpsf_err *err);

/* ------------------------------------------------------------------ sink */

/* Captures every output into full-frame buffers and checks the sink
 * contract: rows once each, in increasing y per kind (and plane). */
typedef struct {
    int width, height, planes;
    float *depth, *conf, *sigma, *restored[3];
    dhpsf_tile *tiles;
    int grid_cols, grid_rows;    /* capacity of tiles */
    int rows_seen[4][3];         /* [kind][plane] rows delivered */
    int next_y[4][3];            /* expected next y */
    int tile_rows_seen;
    int errors;                  /* contract violations (order, duplicates, bad sizes) */
    int restored_total;          /* restored rows of all planes, for streaming checks */
} tu_capture;

void tu_capture_init(tu_capture *c, int width, int height, int planes, int grid_cols, int grid_rows);
void tu_capture_free(tu_capture *c);
void tu_capture_sink(tu_capture *c, dhpsf_sink *sink);
/* 1 when every kind delivered all rows (restored: all planes) and the grid
 * rows 0..grid_rows-1 all arrived; restored ignored when depth_only. */
int tu_capture_complete(const tu_capture *c, int depth_only);

/* A band of rows of a float image (stride in floats). */
dhpsf_band tu_band_f32(const float *rows, int width, int nrows, size_t stride);

/* 1 when the library is the fixed-point build (dhpsf_arithmetic() "fixed"),
 * which takes no float samples. */
int tu_fixed(void);
/* Feeds a float image the way this build can take it: as F32 in the float
 * build, as U16 (rounded, clamped to 0..65535) in the fixed build. Tests
 * that need exact values keep them integral and in range. */
dhpsf_err tu_push_float(dhpsf_ctx *ctx, const float *rows, int width, int nrows, size_t stride);
dhpsf_err tu_process_float(dhpsf_ctx *ctx, const float *img, int width, int height, size_t stride,
                           const dhpsf_sink *sink);
/* The same conversion into caller memory (width*nrows samples). */
void tu_to_u16(const float *rows, int width, int nrows, size_t stride, uint16_t *out);

/* ----------------------------------------------------------------- stats */

/* RMS of a − b over the region at least `margin` px from every border. */
double tu_rms_diff(const float *a, const float *b, int w, int h, int margin);
double tu_max_abs_diff(const float *a, const float *b, int w, int h, int margin);
double tu_median(double *v, int n); /* sorts v */
/* |a − b| of two orientations, modulo 180°, in [0, 90]. */
double tu_angle_diff(double a, double b);

/* Path of a committed input file: $DHPSF_TEST_DATA/name, else tests/data/name
 * relative to the working directory, else relative to the executable
 * (build/tests/x -> ../../tests/data). Static buffer. */
const char *tu_data_path(const char *name);
/* Reads a whole file (malloc'd, NUL added, *len without it); NULL on error. */
char *tu_read_file(const char *path, size_t *len);
#endif
