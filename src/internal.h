/* The context: everything one configuration needs, placed in the caller's
 * workspace by workspace.c. Not part of the public API. */
#ifndef DHPSF_INTERNAL_H
#define DHPSF_INTERNAL_H
#include "dhpsf/dhpsf.h"
#include "fft.h"

/* Per-tile scratch of the estimator and the filter. */
typedef struct {
    float *tile;          /* m*n real, windowed input then restored output */
    dhpsf_cpx *rowspec;   /* m*nh */
    dhpsf_cpx *spec;      /* nh*m, transposed half spectrum (shared by cepstrum and Wiener) */
    dhpsf_cpx *spec2;     /* nh*m, filtered copy for the restoration inverse */
    float *logp;          /* nh*m log power */
    dhpsf_cpx *colbuf;    /* 2*m */
    dhpsf_cpx *cep_rows;  /* (2r+1)*nh */
    float *rowout;        /* n */
    float *cep;           /* (2r+1)^2 cepstrum region */
    float *cep_tmp;       /* (2r+1)^2 */
    float *sel;           /* (2r+1)^2 selection scratch */
    float *cos_a, *sin_a; /* m: per-tile Wiener phase tables */
    float *cos_b, *sin_b; /* nh */
    float *wf;            /* m: one column of the real Wiener filter */
} dhpsf_scratch;

/* Geometry of one axis of the tile grid for one frame. */
typedef struct {
    int len;      /* frame length along the axis */
    int tile;     /* tile length */
    int step;
    int kd;       /* depth tiles 0..kd (window inside the frame) */
    int kr0, kr1; /* restoration tiles kr0..kr1 (kr0 <= 0, kr1 >= kd) */
} dhpsf_axis;

struct dhpsf_ctx {
    dhpsf_config cfg;
    const dhpsf_calib *cal;
    int m, n, nh, r;           /* tile rows/cols, n/2+1, cepstrum half-size */
    int ks;                    /* smoothing kernel radius */
    float ann_lo2, ann_hi2;    /* squared annulus radii in cepstrum lags (2p) */
    float theta_fallback, p_fallback, z_fallback;
    int depth_plane;
    dhpsf_fft2 fft;
    dhpsf_scratch s;
    float *win_m, *win_n;      /* Hann windows */
    float *g_m, *g_n;          /* Gaussian Ĥ0 factors over row (signed) / column frequency */
    double inv_wsum;           /* 1 / Σ w over the 2-D window */
    float *gauss;              /* smoothing kernel, 2*ks+1 */
    /* streaming state */
    float *ring;               /* planes × m rows × width: input rows, slot y % m */
    float *acc;                /* planes × m rows × width: overlap-add accumulator */
    float *wx;                 /* width: 1 / overlap-added window weight per column */
    int *col_j0; float *col_f; /* width: depth-map interpolation per column */
    dhpsf_tile *raw;           /* raw_rows × cols_cap depth tiles (ring) */
    dhpsf_tile *fin;           /* 2 × cols_cap final depth rows (ring) */
    float *zsel;               /* median scratch (median^2) */
    float *res_theta, *res_p, *res_z; /* cols_cap: restoration parameters of the latest depth row */
    float *row_depth, *row_conf; /* width */
    int cols_cap, raw_rows;
    /* frame state */
    int in_frame;
    dhpsf_sink sink;
    dhpsf_axis ax, ay;
    int rows_in;               /* rows received */
    int next_rrow;             /* next restoration tile row to process (after the top ones) */
    int top_done;              /* top border rows processed */
    int depth_rows_est;        /* raw depth rows estimated */
    int depth_rows_fin;        /* final depth rows */
    int emitted_restored;      /* restored rows emitted */
    int emitted_depth;         /* depth rows emitted */
};

/* workspace.c */
size_t dhpsf_layout(dhpsf_ctx *ctx, char *base, const dhpsf_config *cfg, const dhpsf_calib *cal);

/* cepstrum.c: estimate θ, p, conf from the spectrum in ctx->s.spec. */
void dhpsf_cepstrum_estimate_f32(dhpsf_ctx *ctx, dhpsf_tile *out);

/* wiener.c: ctx->s.spec -> ctx->s.spec2 filtered for lobe pair (theta, p). */
void dhpsf_wiener_apply_f32(dhpsf_ctx *ctx, float theta_deg, float p_px);

/* window.c */
void dhpsf_hann_f32(float *w, int len);
void dhpsf_gauss_freq_f32(float *g, int len, int count, int scale, float sigma_hat, int signed_index);

/* median.c */
float dhpsf_median_f32(float *v, int n);

/* tile.c: windowed extraction of one tile of plane `plane` (mirrored at the frame borders). */
void dhpsf_tile_extract_f32(dhpsf_ctx *ctx, int plane, int y0, int x0, float *out, float *mean);
#endif
