/* The context: everything one configuration needs, placed in the caller's
 * workspace by workspace.c. Not part of the public API.
 *
 * One source, two arithmetics (the opus way): dhpsf_s is float in the float
 * build and int32 in the fixed build (DHPSF_FIXED). Kernels that differ live
 * in *_f32.c / *_q31.c files and are reached through the generic names
 * below; the bookkeeping in stream.c is shared. Q formats of the fixed build
 * are listed in docs/fixed-point.md. */
#ifndef DHPSF_INTERNAL_H
#define DHPSF_INTERNAL_H
#include "dhpsf/dhpsf.h"
#include "fft.h"

/* Noise-adaptive Wiener (wiener_*.c): radial frequency rings 1/90 cycles/px
 * wide (rings.c); the rings from DHPSF_NOISE_RING up (ρ ≥ 0.456 cycles/px)
 * carry only noise. */
/* dhpsf_estimate_tile has no locus to compare with: its confidence is the
 * peak's height over the annulus median in robust-spread units, valid from
 * 6 (a point source scores 10 and more; white noise stays below 6). */
#define DHPSF_CONF_MIN_ANNULUS 6
#define DHPSF_RINGS 64
#define DHPSF_NOISE_RING 41
#define DHPSF_ISNR_MAX 1024.0f   /* a ring of noise: the filter gain ≤ 1/1024 */
#define DHPSF_LOGSD3 3.8476      /* three sd of the log of an exponential variable, 3·π/√6 */
#define DHPSF_MODEL_FLOOR 0.02f  /* 1/SNR of the lobe-pair model's own error: of 0.01, 0.015, 0.02, 0.03 the one whose worst
                                    development case against the paper's filter is best (docs/accuracy.md) */
#define DHPSF_MODEL_FLOOR_Q20 20972 /* the same, Q20 */
#define DHPSF_ISNR_MAX_Q20 (1 << 30) /* DHPSF_ISNR_MAX, Q20 */
/* The noise band must be white for its level to stand for the noise at the
 * signal's frequencies: its lower and upper halves (rings 41..51, 52..63)
 * may differ by a factor 2 (plus three standard errors) — an N off by 2
 * costs a Wiener filter at most 12.5% in MSE (0.5 dB) in any bin. A
 * demosaiced plane fails it by 10 to 30 dB (the interpolation shapes the
 * noise: R and B fall as cos⁴(πf) to zero at 0.5 cycles/px). Then the
 * tile's 1/SNR is at least the prior 1/DHPSF_SNR_PRIOR. */
#define DHPSF_BAND_MID 52
#define DHPSF_SNR_PRIOR 33.0f    /* the paper's SNR (Berlich et al. 2016), not chosen here */
#define DHPSF_ISNR_PRIOR_Q20 31775 /* 2^20/33 */
/* rings.c: ring_of, ring_count, ring_noise */
void dhpsf_rings_setup(dhpsf_ctx *ctx);

/* Per-tile scratch of the estimator and the filter. */
typedef struct {
    dhpsf_s *tile;        /* m*n real, windowed input then restored output */
    dhpsf_cpx *rowspec;   /* m*nh */
    dhpsf_cpx *spec;      /* nh*m, transposed half spectrum (shared by cepstrum and Wiener) */
    dhpsf_cpx *spec2;     /* nh*m, filtered copy for the restoration inverse */
    dhpsf_s *logp;        /* nh*m log power (fixed: also the Wiener gains) */
    dhpsf_cpx *colbuf;    /* 2*m */
    dhpsf_cpx *cep_rows;  /* (2r+1)*nh */
    dhpsf_s *rowout;      /* n */
    dhpsf_s *cep;         /* (2r+1)^2 cepstrum region */
    dhpsf_s *cep_tmp;     /* (2r+1)^2 */
    dhpsf_s *sel;         /* (2r+1)^2 selection scratch */
    dhpsf_s *cos_a, *sin_a; /* m: per-tile Wiener phase tables */
    dhpsf_s *cos_b, *sin_b; /* nh */
    dhpsf_s *wf;          /* m: one column of the real Wiener filter */
    dhpsf_s *ring_isnr;   /* DHPSF_RINGS: the tile's 1/SNR per frequency ring (fixed: Q20) */
    int in_shift;         /* fixed: the tile was scaled by 2^in_shift before the FFT */
    int wiener_exp;       /* fixed: spec2 = gain · spec · 2^wiener_exp */
    int flat;             /* fixed: no texture above the rounding of the mean */
} dhpsf_scratch;

/* A depth tile's forward spectrum, kept from its estimate to its
 * restoration (a later batch, maybe another worker), with the tile's mean
 * and what the fixed build's inverse needs to undo its scaling. */
typedef struct {
    dhpsf_cpx *spec;      /* nh*m */
    dhpsf_s mu;
    int in_shift, flat;
} dhpsf_slot;

/* Geometry of one axis of the tile grid for one frame. */
typedef struct {
    int len;      /* frame length along the axis */
    int tile;     /* tile length */
    int step;
    int kd;       /* inner tiles 0..kd (window inside the frame) */
    int kr0, kr1; /* tiles kr0..kr1 (kr0 <= 0, kr1 >= kd), centres to within M/4
                   * of the edges: the restoration grid and the depth grid */
} dhpsf_axis;

/* The tile grid of one axis (stream.c). */
void dhpsf_axis_setup(dhpsf_axis *a, int len, int tile, int step);

/* The data region of a depth tile reaching past the frame edge, frame
 * coordinates: rows R[0]..R[1]−1, columns R[2]..R[3]−1; the edges its taper
 * counts from: rows R[4], R[5]−1, columns R[6], R[7]−1 (stream.c). */
void dhpsf_tile_data_region(const dhpsf_ctx *ctx, int y0, int x0, int R[8]);

/* Final depth rows kept (ring): a border row's stand-ins come from the
 * nearest inner row, at most 3 rows away (q <= 8). */
#define DHPSF_FIN_ROWS 4

/* A tile estimate in the build's arithmetic. Float: degrees, px, ratio, mm.
 * Fixed: θ Q16 degrees, p Q16 px, conf Q16, z Q8 mm. has_peak = 0 means
 * θ and p are undefined (NaN on output). */
typedef struct {
    dhpsf_s theta, p, conf, z;
    int32_t valid, has_peak;
} dhpsf_est;

/* The calibration converted once at init (fixed build); pointers into the
 * workspace. The float build uses the caller's table directly. */
typedef struct {
    int32_t *theta, *z, *p;           /* Q16 deg, Q8 mm, Q16 px */
    int32_t *theta_ch[3], *p_ch[3];
    int32_t theta_min, theta_max;     /* Q16 deg */
    int32_t dir;                      /* +1: θ increases with z */
} dhpsf_qcal;

struct dhpsf_ctx {
    dhpsf_config cfg;
    const dhpsf_calib *cal;
    int m, n, nh, r;           /* tile rows/cols, n/2+1, cepstrum half-size */
    int log2_mn;               /* log2(m·n) */
    int ks;                    /* smoothing kernel radius */
    dhpsf_s ann_lo2, ann_hi2;  /* squared annulus radii in cepstrum lags (2p) */
    dhpsf_s theta_fallback, p_fallback, z_fallback;
    dhpsf_s conf_min;          /* fixed: Q16 */
    dhpsf_s conf_min_annulus;  /* without the locus (dhpsf_estimate_tile): conf is the peak over the
                                  annulus median, valid from DHPSF_CONF_MIN_ANNULUS (fixed: Q16) */
    dhpsf_s cog_radius;        /* max(1.5, s): centre-of-gravity radius (fixed: Q16) */
    unsigned char *locus;      /* (2r+1)²: LOCUS_* class of each lag */
    int locus_guard2;          /* squared lag distance within which a lag belongs to the peak */
    dhpsf_s inv_snr;           /* fixed: Q30 */
    int depth_plane;
    dhpsf_fft2 fft;
    dhpsf_scratch s;
    dhpsf_s *win_m, *win_n;    /* Hann windows (fixed: Q30) */
    dhpsf_s *g_m, *g_n;        /* Gaussian Ĥ0 factors over row (signed) / column frequency (fixed: Q30) */
    unsigned char *ring_of;    /* nh·m (spectrum layout): ring of each frequency bin */
    int ring_count[DHPSF_RINGS]; /* bins per ring */
    int ring_noise;            /* first ring of the noise band */
    dhpsf_s ring_g2[DHPSF_RINGS]; /* Ĥ0² at each ring's centre (fixed: Q30) */
    dhpsf_s ring_thr[DHPSF_RINGS]; /* three standard errors of ring mean minus noise mean, log power
                                      (float: natural log; fixed: log2, Q24) */
    dhpsf_s band_thr;          /* the noise band's halves may differ by this, log power (as ring_thr) */
    double inv_wsum;           /* float: 1 / Σ w over the 2-D window */
    int64_t wsum_q16;          /* fixed: Σ w over the 2-D window, Q16 */
    dhpsf_s *gauss;            /* smoothing kernel, 2*ks+1 (fixed: Q15, sums to 2^15) */
    dhpsf_qcal qcal;
    /* streaming state */
    dhpsf_s *ring;             /* planes × m rows × width: input rows, slot y % m */
    dhpsf_s *acc;              /* planes × m rows × width: overlap-add accumulator */
    dhpsf_s *wx;               /* width: 1 / overlap-added window weight per column (fixed: Q29) */
    int *col_j0; dhpsf_s *col_f; /* width: depth-map interpolation per column (fixed: Q16) */
    dhpsf_est *raw;            /* raw_rows × cols_cap depth tiles (ring) */
    dhpsf_est *fin;            /* DHPSF_FIN_ROWS × cols_cap final depth rows (ring) */
    dhpsf_tile *tiles_out;     /* cols_cap: a final row in the public form */
    dhpsf_s *zsel;             /* median scratch (median^2) */
    dhpsf_s *res_theta, *res_p, *res_z; /* cols_cap: restoration parameters of the latest depth row */
    float *row_depth, *row_conf, *row_out; /* width: rows handed to the sink */
    /* Parallel batches (stream.c). A job on worker w runs the kernels on
     * views[w]: a copy of this context, refreshed before every batch, whose
     * s is wscratch[w] (wscratch[0] = s) and fft wfft[w]: KissFFT's real
     * transforms keep a work buffer inside the plan. So kernels may write
     * only through ctx->s (their own scratch) and into the acc columns of
     * their tile. */
    dhpsf_scratch *wscratch;   /* cfg.workers */
    dhpsf_fft2 *wfft;          /* cfg.workers; [0] = fft */
    dhpsf_ctx *views;          /* cfg.workers */
    dhpsf_slot *slots;         /* ax.kd + 1: the inner tiles' spectra (not with depth_only) */
    dhpsf_runner_fn runner;
    void *runner_opaque;
    /* integer outputs (sink_int.c): the caller's sink, and its rows */
    dhpsf_sink_int isink;
    uint16_t *irow_depth, *irow_conf;  /* width */
    int32_t *irow_out;                 /* width */
    dhpsf_tile_int *itiles;            /* cols_cap */
    int cols_cap, raw_rows;
    /* frame state */
    int in_frame;
    dhpsf_sink sink;
    dhpsf_axis ax, ay;
    dhpsf_axis rx, ry;         /* the restoration grid: every rr-th depth tile (restore_q) */
    int rr;                    /* q / restore_q */
    dhpsf_sample frame_type;   /* sample type of the frame's first band */
    int ring_shift;            /* fixed: ring samples are input << ring_shift */
    int rows_in;               /* rows received */
    int next_rrow;             /* next restoration tile row to process (after the top ones) */
    int depth_rows_est;        /* raw depth rows estimated */
    int depth_rows_fin;        /* final depth rows */
    int emitted_restored;      /* restored rows emitted */
    int emitted_depth;         /* depth rows emitted */
};

#if DHPSF_FIXED
#define DHPSF_K(name) name##_q31
#else
#define DHPSF_K(name) name##_f32
#endif

/* workspace.c */
size_t dhpsf_layout(dhpsf_ctx *ctx, char *base, const dhpsf_config *cfg, const dhpsf_calib *cal);

/* setup_{f32,q31}.c: windows, kernels, tables and defaults of a fresh context. */
void DHPSF_K(dhpsf_setup)(dhpsf_ctx *ctx);
#define dhpsf_setup DHPSF_K(dhpsf_setup)
/* θ (build units, [0,180)) -> z and p; 0 when outside the calibrated range. */
int DHPSF_K(dhpsf_lookup_z)(const dhpsf_ctx *ctx, dhpsf_s theta, dhpsf_s *z, dhpsf_s *p);
#define dhpsf_lookup_z DHPSF_K(dhpsf_lookup_z)
/* θ and p of colour channel c at distance z (build units). */
void DHPSF_K(dhpsf_lookup_channel)(const dhpsf_ctx *ctx, int c, dhpsf_s z, dhpsf_s *theta, dhpsf_s *p);
#define dhpsf_lookup_channel DHPSF_K(dhpsf_lookup_channel)
/* An estimate in the public form (float fields, NaN where undefined). */
void DHPSF_K(dhpsf_est_public)(const dhpsf_est *e, dhpsf_tile *t);
#define dhpsf_est_public DHPSF_K(dhpsf_est_public)

/* Lag classes of ctx->locus over the (2r+1)² cepstrum region: outside the
 * searched half-annulus; in it but off the calibrated locus; near the locus
 * (the peak's own flanks, never a rival); on the locus (searched). */
enum { LOCUS_NONE = 0, LOCUS_OFF = 1, LOCUS_GUARD = 2, LOCUS_BAND = 3 };
/* setup_{f32,q31}.c: fills ctx->locus from the calibration's p(θ). */
void DHPSF_K(dhpsf_locus_setup)(dhpsf_ctx *ctx);
#define dhpsf_locus_setup DHPSF_K(dhpsf_locus_setup)

/* cepstrum_{f32,q31}.c: estimate θ, p, conf from the spectrum in ctx->s.spec;
 * locus = 1: the peak on the calibrated locus, scored against its rivals;
 * 0: anywhere in the annulus (calibration, where θ is not known yet). */
void DHPSF_K(dhpsf_cepstrum_estimate)(dhpsf_ctx *ctx, dhpsf_est *out, int locus);
#define dhpsf_cepstrum_estimate DHPSF_K(dhpsf_cepstrum_estimate)

/* wiener_{f32,q31}.c: ctx->s.spec -> ctx->s.spec2 filtered for lobe pair (theta, p). */
void DHPSF_K(dhpsf_wiener_apply)(dhpsf_ctx *ctx, dhpsf_s theta, dhpsf_s p);
#define dhpsf_wiener_apply DHPSF_K(dhpsf_wiener_apply)

/* tile_{f32,q31}.c: the per-pixel work. */
/* Windowed, mean-removed tile of plane `plane` at origin (y0, x0) into
 * ctx->s.tile; returns the mean μ (ring units). Outside the frame the image
 * is mirrored (fill 0: restoration), or (fill 1: depth) replaced by the
 * window-weighted mean of the tile's part inside the frame, which is zero
 * after the mean's removal: a mirror would hold the lobe pair mirrored, at
 * the opposite angle. */
dhpsf_s DHPSF_K(dhpsf_tile_extract)(dhpsf_ctx *ctx, int plane, int y0, int x0, int fill);
#define dhpsf_tile_extract DHPSF_K(dhpsf_tile_extract)
/* The caller's float tile (estimate_tile) into ctx->s.tile, windowed, mean removed. */
void DHPSF_K(dhpsf_tile_load)(dhpsf_ctx *ctx, const float *tile, size_t stride);
#define dhpsf_tile_load DHPSF_K(dhpsf_tile_load)
/* Inverse of ctx->s.spec2, then acc += restored·w + μ·w over the frame part. */
void DHPSF_K(dhpsf_tile_overlap_add)(dhpsf_ctx *ctx, int plane, int y0, int x0, dhpsf_s mu);
#define dhpsf_tile_overlap_add DHPSF_K(dhpsf_tile_overlap_add)
/* One input row of one plane into the ring. */
void DHPSF_K(dhpsf_row_store)(dhpsf_ctx *ctx, dhpsf_s *dst, const void *row, dhpsf_sample type, size_t ps);
#define dhpsf_row_store DHPSF_K(dhpsf_row_store)
/* acc row y (all planes) -> ctx->row_out per plane -> sink; clears the slot. */
void DHPSF_K(dhpsf_row_restored)(dhpsf_ctx *ctx, int y, dhpsf_s inv_wy);
#define dhpsf_row_restored DHPSF_K(dhpsf_row_restored)
/* 1 / Σ_k w(y − a_k) for the restoration rows covering y (build units). */
dhpsf_s DHPSF_K(dhpsf_inv_weight)(const dhpsf_ctx *ctx, int y);
#define dhpsf_inv_weight DHPSF_K(dhpsf_inv_weight)
/* Depth and confidence of pixel row y from final grid rows t0, t1 (weight fy). */
void DHPSF_K(dhpsf_row_depth)(dhpsf_ctx *ctx, const dhpsf_est *t0, const dhpsf_est *t1, int y);
#define dhpsf_row_depth DHPSF_K(dhpsf_row_depth)

/* window_f32.c (float build) */
void dhpsf_hann_f32(float *w, int len);
void dhpsf_gauss_freq_f32(float *g, int len, int count, int scale, float sigma_hat, int signed_index);

/* sink_int.c: the float sink that converts for ctx->isink. */
void dhpsf_sink_int_bind(dhpsf_ctx *ctx, dhpsf_sink *sink);

/* median.c */
dhpsf_s dhpsf_median(dhpsf_s *v, int n);
void dhpsf_median_pair(dhpsf_s *v, int n, dhpsf_s *lo, dhpsf_s *hi);
#endif
