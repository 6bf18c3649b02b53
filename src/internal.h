/* The context: everything one configuration needs, placed in the caller's
 * workspace by context.c. Not part of the public API.
 *
 * One source, two arithmetics (CELT's way): dhpsf_s is float in the float
 * build and int32 in the fixed build (DHPSF_FIXED), and the kernels are
 * written once on the types and macros of arith.h. Only what truly differs
 * (block scaling, log and power, trigonometry, the Wiener gain, Q
 * conversion) is in *_f32.c / *_q31.c, one of which each build compiles.
 * Q formats of the fixed build are listed in docs/fixed-point.md.
 *
 * Who calls whom (no two files call each other; a kernel never calls the
 * scheduler):
 *   stream.c (scheduling, every sink call) -> depthmap.c, rows.c, tile.c,
 *     cepstrum.c, wiener.c, lookup.c, grid.c
 *   context.c (init, layout) -> config.c, grid.c, setup.c
 *   setup.c -> lookup.c, rings.c, setup_*.c;  tile.c -> grid.c, tile_*.c
 *   cepstrum.c -> cepstrum_*.c, median.c;  wiener.c -> wiener_*.c */
#ifndef DHPSF_INTERNAL_H
#define DHPSF_INTERNAL_H
#include "dhpsf/dhpsf.h"
#include "fft.h"
#include "arith.h"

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
    uint64_t gain_peak;   /* fixed: the filtered spectrum's peak so far (wiener_q31.c) */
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

/* Restoration rows waiting at once (stream.c): the rows above the frame
 * (at most 2: dhpsf_axis_setup's e <= 2 for steps >= M/8) and one more; the
 * rows below the frame number at most 3. */
#define DHPSF_PEND_MAX 4

/* Final depth rows kept (ring): a border row's stand-ins come from the
 * nearest inner row, at most 3 rows away (q <= 8). */
#define DHPSF_FIN_ROWS 4

/* A tile estimate in the build's arithmetic. Float: degrees, px, ratio, mm.
 * Fixed: θ Q16 degrees, p Q16 px, conf Q16, z Q8 mm. has_peak = 0 means
 * θ and p are undefined (NaN on output). */
typedef struct {
    dhpsf_s theta, p, conf, z;
    dhpsf_s sigma;        /* 1-σ error bar of z: float mm, fixed Q16 mm; meaningful when valid */
    dhpsf_s sig0;         /* its own part, without the neighbours' (same units): what the pixels'
                             agreement test compares, since next to a depth edge the neighbours'
                             part says "which surface", not how well this one was measured */
    int32_t valid, has_peak;
} dhpsf_est;

/* One grid column of a pixel row, interpolated vertically (depthmap.c):
 * the confidence over all tiles, and the weight, z and σ sums over the
 * valid ones. Fixed: Q16 row weights times the tile's values, unshifted
 * (c, s Q32; z Q24; w Q16), so that the horizontal step rounds once. */
typedef struct {
    dhpsf_w c, w, z, s;
} dhpsf_vcol;

/* The calibration in the build's units: the caller's float arrays in the
 * float build; in the fixed build Q16 degrees, Q8 mm, Q16 px, converted once
 * at init into the workspace (ctx->qtab). */
typedef struct {
    const dhpsf_s *theta, *z, *p;
    const dhpsf_s *theta_ch[3], *p_ch[3];
    dhpsf_s theta_min, theta_max;
    int dir;                          /* +1: θ increases with z */
} dhpsf_tab;

/* Set by dhpsf_init as its last step: a zeroed or stray workspace is
 * refused (DHPSF_ERR_ARG) by every call instead of dividing by zero. */
#define DHPSF_CTX_MAGIC 0x64687066u   /* "dhpf" */
#define DHPSF_CTX_OK(c) ((c) != NULL && (c)->magic == DHPSF_CTX_MAGIC)

struct dhpsf_ctx {
    uint32_t magic;
    dhpsf_config cfg;
    const dhpsf_calib *cal;
    int m, n, nh, r;           /* tile rows/cols, n/2+1, cepstrum half-size */
    int log2_mn;               /* log2(m·n) */
    int ks;                    /* smoothing kernel radius */
    dhpsf_s ann_lo2, ann_hi2;  /* squared annulus radii in cepstrum lags (2p) */
    dhpsf_s theta_fallback, p_fallback, z_fallback;
    dhpsf_s conf_min;          /* fixed: Q16 */
    dhpsf_s max_sigma;         /* cfg.max_sigma_mm (fixed: Q16 mm); sigma_on 0: no limit */
    int sigma_on;
    dhpsf_s conf_min_annulus;  /* without the locus (dhpsf_estimate_tile): conf is the peak over the
                                  annulus median, valid from DHPSF_CONF_MIN_ANNULUS (fixed: Q16) */
    dhpsf_s cog_r2;            /* max(1.5, s)²: squared centre-of-gravity radius (fixed: Q16) */
    int cog_irad;              /* ⌈max(1.5, s)⌉ */
    unsigned char *locus;      /* (2r+1)²: LOCUS_* class of each lag */
    int tex_lo, tex_hi;        /* the texture test's lobe band: rings tex_lo..tex_hi (rings.c) */
    int tex_on;                /* 0: no texture test (cfg.tex_min negative) */
    dhpsf_d tex_min;           /* band over noise mean log power, the build's log units (float: nats;
                                  fixed: log2 Q24, as s.logp) */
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
#if DHPSF_FIXED
    int64_t wsum_q16;          /* Σ w over the 2-D window, Q16 */
    int32_t *qtab;             /* the calibration's arrays in Q formats (tab points here) */
#else
    double inv_wsum;           /* 1 / Σ w over the 2-D window */
#endif
    dhpsf_s *gauss;            /* smoothing kernel, 2*ks+1 (fixed: Q15, sums to 2^15) */
    dhpsf_tab tab;
    /* streaming state */
    dhpsf_s *ring;             /* planes × ring_rows × width: input rows, slot y % ring_rows */
    dhpsf_s *acc;              /* planes × m rows × width: overlap-add accumulator */
    dhpsf_s *wx;               /* width: 1 / overlap-added window weight per column (fixed: Q29) */
    int *col_j0; dhpsf_s *col_f; /* width: depth-map interpolation per column (fixed: Q16) */
    dhpsf_est *raw;            /* raw_rows × cols_cap depth tiles (ring) */
    dhpsf_est *fin;            /* DHPSF_FIN_ROWS × cols_cap final depth rows (ring) */
    dhpsf_tile *tiles_out;     /* cols_cap: a final row in the public form */
    dhpsf_s *zsel;             /* median scratch (median^2) */
    dhpsf_s *res_theta, *res_p, *res_z; /* cols_cap: restoration parameters of the latest depth row */
    float *row_depth, *row_conf, *row_sigma, *row_out; /* width: rows handed to the sink */
    dhpsf_vcol *vcol;          /* cols_cap: dhpsf_depth_row's vertical step */
    /* Parallel batches (stream.c). A job on worker w runs the kernels on
     * views[w]: a copy of this context, refreshed before every batch, whose
     * s is wscratch[w] (wscratch[0] = s) and fft wfft[w]: KissFFT's real
     * transforms keep a work buffer inside the plan. So kernels may write
     * only through ctx->s (their own scratch) and into the acc columns of
     * their tile. */
    dhpsf_scratch *wscratch;   /* cfg.workers */
    dhpsf_fft2 *wfft;          /* cfg.workers; [0] = fft */
    dhpsf_ctx *views;          /* cfg.workers */
    dhpsf_slot *slots;         /* rx.kd + 1, and with pipe ⌈restoration columns / passes⌉ spares:
                                  the spectra of the inner depth tiles under restoration tiles (not
                                  with depth_only), column j (restoration grid) in slot j or a spare
                                  (stream.c, slot_of) */
    dhpsf_runner_fn runner;
    void *runner_opaque;
    /* integer outputs (sink_int.c): the caller's sink, and its rows */
    dhpsf_sink_int isink;
    uint16_t *irow_depth, *irow_conf, *irow_sigma;  /* width */
    int32_t *irow_out;                 /* width */
    dhpsf_tile_int *itiles;            /* cols_cap */
    int cols_cap, raw_rows;
    int ring_rows;             /* m, or m + ry.step with pipe */
    int pipe;                  /* restoration rows run beside the next depth rows: more than one
                                  worker and restoring (stream.c, "batches") */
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
    int pend[DHPSF_PEND_MAX];  /* restoration rows waiting to run beside the next depth row (stream.c) */
    int npend;
    int pend_b;                /* their batches run so far (row b / passes, pass b % passes) */
    int pend_last;             /* the depth row by whose batches they are all run */
    dhpsf_s *snap_theta, *snap_p, *snap_z; /* cols_cap, with pipe: res_* when they became due */
    int rdone;                 /* the last inner restoration row added, −1 before row 0 */
    int top_left;              /* restoration rows above the frame not yet added */
    int bottom_done;           /* the rows below the frame ran beside the last depth row */
    int restored_y;            /* rows above it have every restoration tile added */
    int depth_rows_est;        /* raw depth rows estimated */
    int depth_rows_fin;        /* final depth rows */
    int emitted_restored;      /* restored rows emitted */
    int emitted_depth;         /* depth rows emitted */
};

/* context.c -> grid.c: the tile grid of one axis. */
void dhpsf_axis_setup(dhpsf_axis *a, int len, int tile, int step);
/* The data region of a depth tile reaching past the frame edge, frame
 * coordinates: rows R[0]..R[1]−1, columns R[2]..R[3]−1; the edges its taper
 * counts from: rows R[4], R[5]−1, columns R[6], R[7]−1 (grid.c). */
void dhpsf_tile_data_region(const dhpsf_ctx *ctx, int y0, int x0, int R[8]);

/* setup.c: windows, kernels, tables and defaults of a fresh context; the
 * arithmetic's own part of it (setup_{f32,q31}.c). */
void dhpsf_setup(dhpsf_ctx *ctx);
void dhpsf_setup_arith(dhpsf_ctx *ctx);
void dhpsf_setup_tab(dhpsf_ctx *ctx);    /* ctx->tab */
/* setup_{f32,q31}.c: three standard errors of the difference of two mean log
 * powers over a and b bins, plus log(2) when factor2 (build log units). */
dhpsf_s dhpsf_se3(int64_t a, int64_t b, int factor2);
/* setup_{f32,q31}.c: the angle of lag (u, v), degrees in [0, 180), and the
 * radius √rr, px (build units). */
dhpsf_s dhpsf_lag_angle(int u, int v);
dhpsf_s dhpsf_lag_radius(int rr);

/* lookup.c: θ (build units) -> z and p; 0 when outside the calibrated range. */
int dhpsf_lookup_z(const dhpsf_ctx *ctx, dhpsf_s theta, dhpsf_s *z, dhpsf_s *p);
/* σ_z (build units: float mm, fixed Q16 mm) of an angular σ_θ (float degrees, fixed Q16)
 * at θ: σ_θ·|dz/dθ|, the table's slope interpolated between its samples' (each the chord
 * over its two neighbours); S_SIG_INF outside the range. */
dhpsf_s dhpsf_lookup_sigma(const dhpsf_ctx *ctx, dhpsf_s theta, dhpsf_s sig_theta);
/* θ in [0, 180) and p of colour channel c at distance z (build units). */
void dhpsf_lookup_channel(const dhpsf_ctx *ctx, int c, dhpsf_s z, dhpsf_s *theta, dhpsf_s *p);
/* setup_{f32,q31}.c: an estimate in the public form (float fields, NaN where undefined). */
void dhpsf_est_public(const dhpsf_est *e, dhpsf_tile *t);

/* Lag classes of ctx->locus over the (2r+1)² cepstrum region: outside the
 * searched half-annulus; in it but off the calibrated locus; near the locus
 * (the peak's own flanks, never a rival); on the locus (searched). */
enum { LOCUS_NONE = 0, LOCUS_OFF = 1, LOCUS_GUARD = 2, LOCUS_BAND = 3 };

/* cepstrum.c: estimate θ, p, conf from the spectrum in ctx->s.spec;
 * locus = 1: the peak on the calibrated locus, scored against its rivals;
 * 0: anywhere in the annulus (calibration, where θ is not known yet). */
void dhpsf_cepstrum_estimate(dhpsf_ctx *ctx, dhpsf_est *out, int locus);
/* cepstrum_{f32,q31}.c: ctx->s.logp = log power of ctx->s.spec (build units),
 * floored relative to the spectrum's peak power;
 * the log of a positive cepstrum sample (for the peak fit); the polar form
 * of a peak at lag (su, sv) (build px units): θ in [0, 180), p = |lag|/2. */
void dhpsf_log_power(dhpsf_ctx *ctx, dhpsf_pow peak);
/* Σ log |F|² over n consecutive bins (build log units, no floor): the
 * texture test's ring means (cepstrum.c). */
dhpsf_d dhpsf_log_power_sum(const dhpsf_cpx *spec, int n);
/* The texture test's noise (cepstrum.c): Σ |F|² over n consecutive bins
 * (fixed: / 2^16); the log of the mean power of n bins that sum to psum;
 * log ε, the floor dhpsf_log_power adds for this peak (build log units). */
dhpsf_d dhpsf_power_sum(const dhpsf_cpx *spec, int n);
dhpsf_d dhpsf_log_mean_power(dhpsf_d psum, int n);
dhpsf_d dhpsf_log_floor(dhpsf_pow peak);
/* free + w·(floored − free), w = ε/(ε + N) = 1/(1 + e^d) for d = log N − log ε
 * (build log units; fixed: log2, so w = 1/(1 + 2^d)). */
dhpsf_d dhpsf_floor_mix(dhpsf_d d, dhpsf_d floored, dhpsf_d free_);
dhpsf_s dhpsf_log_peak(dhpsf_s x);
void dhpsf_peak_polar(dhpsf_s su, dhpsf_s sv, dhpsf_s *theta, dhpsf_s *p);

/* wiener.c: ctx->s.spec -> ctx->s.spec2 filtered for lobe pair (theta, p),
 * with the tile's measured 1/SNR per ring (config wiener_snr 0). */
void dhpsf_wiener_apply(dhpsf_ctx *ctx, dhpsf_s theta, dhpsf_s p);
/* wiener_{f32,q31}.c: the sums of the log powers of the total bins of spec
 * per ring (sl[DHPSF_RINGS], zeroed by the caller; scratch: total samples the
 * float build keeps its logs in), N/P from its log ratio, the
 * ring's 1/SNR from Ĥ0² and N/P (capped); the lobe pair's phase tables, the
 * gain of spectrum column c (with that column's cos, sin and Ĥ0 factor)
 * and the fixed build's block scaling of the result. */
void dhpsf_ring_log_sums(const dhpsf_cpx *spec, const unsigned char *ring, int total, dhpsf_s *scratch, dhpsf_d *sl);
dhpsf_d dhpsf_ratio_of(dhpsf_d d);
dhpsf_s dhpsf_ring_isnr(dhpsf_s g2, dhpsf_d r);
void dhpsf_wiener_phases(dhpsf_ctx *ctx, dhpsf_s theta, dhpsf_s p);
void dhpsf_wiener_column(dhpsf_ctx *ctx, int c, dhpsf_s cos_b, dhpsf_s sin_b, dhpsf_s g_n);
#if DHPSF_FIXED
/* the scalar gains of column c: the reference of the vector ones (tests) */
void dhpsf_wiener_column_scalar(dhpsf_ctx *ctx, int c, int32_t cos_b, int32_t sin_b, int32_t g_n);
#endif
void dhpsf_wiener_finish(dhpsf_ctx *ctx);
#if DHPSF_FIXED
#define DHPSF_RATIO_ONE ((int64_t)1 << 30)   /* N/P = 1, Q30 */
#else
#define DHPSF_RATIO_ONE 1.0
#endif

/* tile.c: the tile cut and the overlap-add. */
/* Windowed, mean-removed tile of plane `plane` at origin (y0, x0) into
 * ctx->s.tile; returns the mean μ (ring units). Outside the frame the image
 * is mirrored (fill 0: restoration), or (fill 1: depth) replaced by the
 * window-weighted mean of the tile's data region, which is zero after the
 * mean's removal: a mirror would hold the lobe pair mirrored, at the
 * opposite angle. */
dhpsf_s dhpsf_tile_extract(dhpsf_ctx *ctx, int plane, int y0, int x0, int fill);
/* Inverse of ctx->s.spec2, then acc += restored·w + μ·w over the frame part. */
void dhpsf_tile_overlap_add(dhpsf_ctx *ctx, int plane, int y0, int x0, dhpsf_s mu);
/* tile_{f32,q31}.c: removes μ·w from the windowed tile whose sum is `sum`
 * (and, fixed, scales it up: block floating point); returns μ. The caller's
 * float tile (estimate_tile) into ctx->s.tile, windowed, mean removed. The
 * inverse's scale for the overlap-add. */
dhpsf_s dhpsf_tile_finish(dhpsf_ctx *ctx, dhpsf_d sum);
void dhpsf_tile_load(dhpsf_ctx *ctx, const float *tile, size_t stride);
dhpsf_oa dhpsf_oa_scale(const dhpsf_ctx *ctx);

/* rows.c: rows in and out of the rings. */
/* One input row of one plane into the ring. */
void dhpsf_row_store(const dhpsf_ctx *ctx, dhpsf_s *dst, const void *row, dhpsf_sample type, size_t ps);
/* 1 / Σ_k w(y − a_k) for the restoration rows covering y (fixed: Q29). */
dhpsf_s dhpsf_inv_weight(const dhpsf_ctx *ctx, int y);
/* acc row y of plane pl -> ctx->row_out (float, input units); clears it. */
void dhpsf_row_restored(dhpsf_ctx *ctx, int pl, int y, dhpsf_s inv_wy);

/* depthmap.c: the depth map's post-processing. */
/* Final row r of the grid (0 = tile row ay.kr0), columns from 0. */
dhpsf_est *dhpsf_fin_row(dhpsf_ctx *ctx, int r);
/* Grid row r: the median over the grid into the final ring (tiles keep
 * their own estimates), then, after the tile sink, the stand-ins of invalid
 * border tiles. */
void dhpsf_depth_median(dhpsf_ctx *ctx, int r);
void dhpsf_depth_stand_ins(dhpsf_ctx *ctx, int r);
/* Grid row whose final values pixel row y needs last. */
int dhpsf_depth_row_needed(const dhpsf_ctx *ctx, int y);
/* Depth, confidence and σ of pixel row y into ctx->row_depth / row_conf / row_sigma. */
void dhpsf_depth_row(dhpsf_ctx *ctx, int y);

/* sigma.c: a tile's error bar. _tile: the raw estimate's peak spread (degrees) into
 * σ_z without the neighbours (mm), once θ is known to be in range; _final: with the
 * neighbours of raw row r, column j (from 0) added, returns whether the tile stays
 * valid under max_sigma_mm. */
void dhpsf_sigma_tile(const dhpsf_ctx *ctx, dhpsf_est *t);
int dhpsf_sigma_final(const dhpsf_ctx *ctx, int r, int j, dhpsf_est *t);

/* window_f32.c (float build), setup_q31.c (fixed): the 1-D Hann window (fixed: Q30) */
void dhpsf_hann_q30(int32_t *w, int len);
void dhpsf_hann_f32(float *w, int len);
void dhpsf_gauss_freq_f32(float *g, int len, int count, int scale, float sigma_hat, int signed_index);

/* sink_int.c: the float sink that converts for ctx->isink. */
void dhpsf_sink_int_bind(dhpsf_ctx *ctx, dhpsf_sink *sink);

/* median.c */
dhpsf_s dhpsf_median(dhpsf_s *v, int n);
void dhpsf_median_pair(dhpsf_s *v, int n, dhpsf_s *lo, dhpsf_s *hi);
#endif
