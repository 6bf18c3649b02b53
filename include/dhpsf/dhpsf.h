/*
 * dhpsf — single-shot depth and image restoration for a double-helix PSF camera.
 *
 * Public API of the core library, the same for both arithmetic builds (float,
 * and FIXED=1: see dhpsf_arithmetic and docs/fixed-point.md). The core never allocates,
 * never prints and keeps no mutable global state: every byte it touches is
 * either the caller's workspace (see dhpsf_workspace_size / dhpsf_init), the
 * caller's input, or the caller's output sink. One context per thread.
 *
 * Conventions used throughout:
 *  - image coordinates: x = column (to the right), y = row (down);
 *  - angles θ in degrees, measured from +x towards +y, in [0, 180);
 *  - p = half the separation of the two PSF lobes, in pixels;
 *  - z = object distance in millimetres;
 *  - every function returning dhpsf_err returns DHPSF_OK (0) or a negative code.
 */
#ifndef DHPSF_DHPSF_H
#define DHPSF_DHPSF_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The one source of the version: the Makefile (SONAME libdhpsf.so.MAJOR),
 * the pkg-config file and `dhpsf --version` read these lines. */
#define DHPSF_VERSION_MAJOR 0
#define DHPSF_VERSION_MINOR 2
#define DHPSF_VERSION_PATCH 0

/* Marks every public function. The library is compiled with
 * -fvisibility=hidden, so these are the only symbols libdhpsf.so exports
 * (tests/platform/test_abi.sh checks it). A vendor may predefine DHPSF_API. */
#ifndef DHPSF_API
#if defined(__GNUC__) && __GNUC__ >= 4
#define DHPSF_API __attribute__((visibility("default")))
#else
#define DHPSF_API
#endif
#endif

/* ---------------------------------------------------------------- errors */

/* Frozen values: never renumber, only append. */
typedef enum {
    DHPSF_OK = 0,
    DHPSF_ERR_ARG = -1,            /* NULL pointer or a value out of its documented range */
    DHPSF_ERR_SIZE = -2,           /* workspace or output buffer too small */
    DHPSF_ERR_ALIGN = -3,          /* workspace not aligned to DHPSF_WORKSPACE_ALIGN */
    DHPSF_ERR_FORMAT = -4,         /* unsupported sample type / pixel format / plane count */
    DHPSF_ERR_CAL_VERSION = -5,    /* calibration: missing or unsupported version line */
    DHPSF_ERR_CAL_SYNTAX = -6,     /* calibration: a line that does not parse */
    DHPSF_ERR_CAL_TRUNCATED = -7,  /* calibration: ends before its declared content */
    DHPSF_ERR_CAL_NONFINITE = -8,  /* calibration: NaN or infinity */
    DHPSF_ERR_CAL_RANGE = -9,      /* calibration: absurd count, size or value */
    DHPSF_ERR_CAL_MONOTONE = -10,  /* calibration: z(θ) not strictly monotone */
    DHPSF_ERR_STATE = -11,         /* call out of order (e.g. rows past the frame end) */
    DHPSF_ERR_IO = -12,            /* reserved for ports and tools */
    DHPSF_ERR_DEVICE_LOST = -13,   /* reserved for ports: device vanished mid-stream */
    DHPSF_ERR_FRAME_SIZE = -14,    /* frame smaller than one tile, or wider than configured */
    DHPSF_ERR_CAL_CRC = -15,       /* calibration blob: checksum mismatch */
    DHPSF_ERR_SAMPLE = -16,        /* a float input sample is NaN, infinite or beyond DHPSF_SAMPLE_MAX (the band is not taken) */
    DHPSF_ERR_RUNNER = -17         /* the runner failed, or wants more workers than the workspace holds */
} dhpsf_err;

/* A static, human-readable string for any value (unknown codes included). */
DHPSF_API const char *dhpsf_strerror(int err);

/* The arithmetic of a build of the library: one per build (FIXED=1 is the
 * fixed-point one). The API is the same for both; what differs is listed in
 * docs/fixed-point.md (e.g. the fixed build takes no F32 samples).
 *  run time:     dhpsf_arith() == DHPSF_ARITH_FIXED
 *  compile time: DHPSF_ARITH_BUILD, defined by the build's pkg-config file
 *                (`pkg-config --cflags dhpsf` adds -DDHPSF_ARITH_BUILD=0 or
 *                1) or by a vendor's build; undefined otherwise. A program
 *                that relies on it can check it at start-up against
 *                dhpsf_arith(). */
typedef enum { DHPSF_ARITH_FLOAT = 0, DHPSF_ARITH_FIXED = 1 } dhpsf_arith_kind;
DHPSF_API dhpsf_arith_kind dhpsf_arith(void);
/* The same as text: "float" or "fixed" (for messages and logs). */
DHPSF_API const char *dhpsf_arithmetic(void);

/* ----------------------------------------------------------- calibration */

#define DHPSF_CAL_MAX_SAMPLES 1024
#define DHPSF_CAL_VERSION 1

/*
 * A calibration is a table of samples z_mm[i], theta_deg[i], p_px[i], sorted
 * by increasing z. theta_deg is *unwrapped*: strictly monotone in z (either
 * direction), its total span below 180°, values may leave [0, 180).
 * The struct only points at the arrays: whoever filled it owns them, and they
 * must outlive every context initialised with it.
 */
typedef struct {
    int n;                    /* samples, 2 .. DHPSF_CAL_MAX_SAMPLES */
    const float *z_mm;        /* n values, strictly increasing, (0, 1e6] mm */
    const float *theta_deg;   /* n values, strictly monotone, span < 180° */
    const float *p_px;        /* n values, (0, 256] px */
    float sigma_px;           /* lobe width σ of one PSF lobe (Gaussian sd), px, (0, 64] */
    float theta_min_deg;      /* valid θ range (unwrapped, = table ends unless narrowed) */
    float theta_max_deg;
    float p_min_px;           /* observed range of p over the table */
    float p_max_px;
    /* Suggested processing parameters (0 = no suggestion). */
    int tile;                 /* suggested tile size M = N (power of two) */
    int q;                    /* suggested sampling factor */
    float annulus_lo_px;      /* suggested annulus, in p units (half-separation); 0 0 or 0 < lo < hi */
    float annulus_hi_px;
    float smooth_px;          /* suggested cepstrum smoothing s */
    float wiener_snr;         /* suggested Wiener SNR, 0 or [1, 1e6] */
    float conf_min;           /* suggested confidence threshold */
    /* Per-colour tables (docs/algorithm.md §4, ours): channels = 3 gives θ and p of
     * the R, G, B lobe pairs at the same z_mm samples; each theta_ch[c] obeys
     * the rules of theta_deg (same direction). The depth table
     * (theta_deg, p_px) is then the depth plane's (G). channels = 0 or 1: one
     * table for every plane, theta_ch/p_ch unused. */
    int channels;
    const float *theta_ch[3];
    const float *p_ch[3];
} dhpsf_calib;

/* Storage for a parsed text calibration: the view `cal` points into it. */
typedef struct {
    dhpsf_calib cal;
    float z_mm[DHPSF_CAL_MAX_SAMPLES];
    float theta_deg[DHPSF_CAL_MAX_SAMPLES];
    float p_px[DHPSF_CAL_MAX_SAMPLES];
    float theta_ch[3][DHPSF_CAL_MAX_SAMPLES];
    float p_ch[3][DHPSF_CAL_MAX_SAMPLES];
} dhpsf_calib_buf;

/*
 * Parses the text format of docs/calibration.md from `text` (len bytes, need
 * not be NUL-terminated). On success buf->cal is a validated view into buf.
 * If line_out is not NULL it receives the 1-based line of the first error
 * (0 when the error is not tied to a line). Never reads past text+len.
 */
DHPSF_API dhpsf_err dhpsf_calib_parse(const char *text, size_t len, dhpsf_calib_buf *buf, int *line_out);

/*
 * What a check rejected, so that a program can name it to its user. Every
 * string is static (never freed, valid for the program's life).
 */
typedef struct {
    const char *field;   /* the member as spelled in dhpsf_calib or dhpsf_config: "p_px",
                            "theta_ch[2]", "tile_w", ...; NULL when nothing was rejected */
    int index;           /* 0-based sample of an array member (z_mm, theta_deg, ...), else -1 */
    int calib;           /* 1: a dhpsf_calib member; 0: a dhpsf_config member */
    int defaulted;       /* 1: the config member was 0 and its default broke the rule */
    const char *rule;    /* the rule broken, e.g. "in (0, 256] px" */
} dhpsf_problem;

/* Checks every invariant listed at dhpsf_calib; parse calls it too. The
 * same as dhpsf_calib_check(cal, NULL). */
DHPSF_API dhpsf_err dhpsf_calib_validate(const dhpsf_calib *cal);

/* dhpsf_calib_validate that also says what it rejected (why may be NULL;
 * on DHPSF_OK why->field is NULL). */
DHPSF_API dhpsf_err dhpsf_calib_check(const dhpsf_calib *cal, dhpsf_problem *why);

/*
 * Writes `cal` in the text format into out[0..cap), NUL-terminated. Returns
 * the length written (excluding NUL), or DHPSF_ERR_SIZE if cap is too small,
 * or the validation error. With out == NULL (cap ignored) it only returns the
 * length the text needs (add 1 for the NUL). Values are written with 9
 * significant digits, enough to read back every float bit for bit.
 */
DHPSF_API int dhpsf_calib_format(const dhpsf_calib *cal, char *out, size_t cap);

/*
 * z for a measured orientation theta_deg in [0, 180): the unique unwrapped
 * θ + k·180° inside [theta_min, theta_max] is interpolated linearly between
 * table samples (monotone). Returns NaN when no such θ exists: outside the
 * calibrated range is invalid, never clamped. p_out (may be NULL) receives
 * the calibrated p at that θ (NaN when invalid).
 */
DHPSF_API float dhpsf_calib_z(const dhpsf_calib *cal, float theta_deg, float *p_out);

/*
 * θ and p of channel c (0..2; any c for a single-table calibration) at
 * distance z_mm, interpolated linearly in z. DHPSF_ERR_ARG outside the
 * table's z range or for a bad channel. theta_out is unwrapped (may leave
 * [0, 180)).
 */
DHPSF_API dhpsf_err dhpsf_calib_at_z(const dhpsf_calib *cal, int channel, float z_mm, float *theta_out, float *p_out);

/* ------------------------------------------------------------ processing */

/*
 * Configuration. Every field left 0 takes a default; dhpsf_config_resolve
 * shows the values actually used. Defaults come from the calibration where it
 * has an opinion, otherwise from the paper (docs/algorithm.md §2–3, §5).
 */
typedef struct {
    int width;            /* frame width in px, required; the workspace scales with it */
    int planes;           /* 1 (grey/luma) or 3 (RGB; depth from plane 1 = green); 0 → 1 */
    int depth_only;       /* 1: no restoration (smaller workspace, less work) */
    int tile_w, tile_h;   /* N, M: powers of two in [32, 1024]; 0 → calib.tile or 256 */
    int q;                /* sampling factor: tiles every M/q rows, N/q columns; [1, 8], and
                             >= 2 unless depth_only (windows must overlap); 0 → calib.q or 4 */
    float annulus_lo_px;  /* annulus, in p units (half the lobe separation); 0 → calib */
    float annulus_hi_px;  /*   defaults: 0.85·p_min and 1.15·p_max of the table; the cepstral
                             radius plus smoothing must fit: 2·hi + 3·s + 2 < min(M,N)/2 */
    float smooth_px;      /* Gaussian smoothing s of the cepstrum (sd, px), [0.25, 16];
                             0 → calib or max(0.5, 0.75·σ_lobe) */
    float wiener_sigma;   /* σ̂ of Ĥ0 in frequency-index units of max(M,N), [0.5, 1e4];
                             0 → max(M,N)/(2πσ), the calibrated lobe's own spectral width */
    float wiener_snr;     /* SNR of the Wiener filter, [1, 1e6]; 0 → the calibration's, else
                             measured per tile and frequency ring from the frame's noise */
    int median;           /* median filter size over the tile grid: 1 (off), 3, 5; 0 → 3 for
                             tiles smaller than 256 in either direction, else 1 (docs/accuracy.md) */
    float conf_min;       /* tiles with confidence below are invalid, [0, 1e6]; 0 → calib or 1;
                             negative → −1 (resolved; every tile with a peak is valid) */
    int peak;             /* sub-pixel peak: DHPSF_PEAK_FIT (ours, default) or DHPSF_PEAK_COG
                             (the paper: centre of gravity of the s-neighbourhood); 0 → FIT */
    int workers;          /* per-worker scratch sets in the workspace: the most workers a
                             runner (dhpsf_set_runner) may use, [1, DHPSF_MAX_WORKERS]; 0 → 1.
                             From 2 on, restoring contexts also hold spare depth spectra and
                             more input rows (restoration runs beside the next depth rows;
                             docs/api.md) */
    int restore_q;        /* sampling factor of the restoration grid: restoration tiles every
                             M/restore_q rows, N/restore_q columns, each on a depth tile (whose
                             spectrum it reuses), so it divides q; [2, q]; 0 → q (the depth
                             grid). 2 halves the rows and columns of restoration tiles (the
                             periodic Hann window sums to a constant at 2); ignored, and
                             resolved to q, when depth_only */
    float tex_min;        /* "is there signal?": a depth tile is flat (invalid) when the mean log
                             power of its lobe band (rings 2 .. 180·σ̂/max(M,N) of 1/90 cycles/px)
                             is less than tex_min nats above that of its noise band (above 0.456
                             cycles/px, as the Wiener filter's); 0 → 1.0 (docs/accuracy.md);
                             negative → no texture test */
    float max_sigma_mm;   /* a tile, and a pixel, is valid only when its 1-σ error bar σ_z
                             (dhpsf_tile.sigma_mm) is at most this, mm, (0, 1e6]; 0 → 12 mm
                             (docs/accuracy.md: chosen on the development cases);
                             negative → −1 (resolved; no limit) */
} dhpsf_config;

#define DHPSF_MAX_WORKERS 64

enum { DHPSF_PEAK_FIT = 1, DHPSF_PEAK_COG = 2 };

/* Fills every 0 field of *cfg with its default; validates the result
 * (DHPSF_ERR_ARG for a value out of range, DHPSF_ERR_FORMAT for planes,
 * DHPSF_ERR_FRAME_SIZE when width < tile_w; the frame height is checked by
 * dhpsf_frame_begin). */
DHPSF_API dhpsf_err dhpsf_config_resolve(dhpsf_config *cfg, const dhpsf_calib *cal);

/* The checks of dhpsf_config_resolve on a copy of *cfg (cfg is not changed),
 * reporting the member that failed: a dhpsf_config member, or a dhpsf_calib
 * one (why->calib = 1) when the calibration does not validate. why may be
 * NULL. Returns what dhpsf_config_resolve and dhpsf_init would return for
 * this configuration. */
DHPSF_API dhpsf_err dhpsf_config_check(const dhpsf_config *cfg, const dhpsf_calib *cal, dhpsf_problem *why);

/* Bytes of workspace the configuration needs (0 if cfg or cal is invalid). */
DHPSF_API size_t dhpsf_workspace_size(const dhpsf_config *cfg, const dhpsf_calib *cal);

#define DHPSF_WORKSPACE_ALIGN 16

typedef struct dhpsf_ctx dhpsf_ctx;

/*
 * Places a context in ws[0..size) (caller-owned, aligned to
 * DHPSF_WORKSPACE_ALIGN, at least dhpsf_workspace_size bytes). On success
 * *ctx points into ws; nothing is allocated, now or later. The calibration
 * arrays are referenced, not copied. Errors: DHPSF_ERR_ARG, _SIZE, _ALIGN,
 * or the calibration/config validation error.
 */
DHPSF_API dhpsf_err dhpsf_init(void *ws, size_t size, const dhpsf_config *cfg,
                     const dhpsf_calib *cal, dhpsf_ctx **ctx);

/* The resolved configuration a context runs with; NULL for NULL or a
 * workspace dhpsf_init did not initialise. Every call taking a context
 * refuses such a one with DHPSF_ERR_ARG. */
DHPSF_API const dhpsf_config *dhpsf_get_config(const dhpsf_ctx *ctx);

/* Sample types of input bands. Values are used as they are (no scaling):
 * the restored output comes back in the same units, as float. */
typedef enum {
    DHPSF_SAMPLE_U8 = 1,
    DHPSF_SAMPLE_U16 = 2,
    DHPSF_SAMPLE_F32 = 3     /* finite, |v| <= DHPSF_SAMPLE_MAX; else DHPSF_ERR_SAMPLE */
} dhpsf_sample;

/* The largest magnitude of an F32 sample: a 1024² tile of it keeps its power
 * spectrum (about 1e30) inside float's range. */
#define DHPSF_SAMPLE_MAX 1e9f

/*
 * A horizontal band of `rows` consecutive rows of the frame, all planes.
 * plane[c] points at the first sample of the band's first row of plane c;
 * samples of one row are pixel_stride samples apart (1 = planar, 3 =
 * interleaved RGB with plane[c] = base + c); rows are row_stride bytes apart.
 * The band is only read during the call. dhpsf_push_rows refuses the whole
 * band (nothing of it is taken; push it again once repaired) with
 * DHPSF_ERR_SAMPLE when a float sample is NaN or infinite, and with
 * DHPSF_ERR_ARG when the strides do not fit in one object (a row's span or
 * the last row's offset beyond PTRDIFF_MAX).
 */
typedef struct {
    int width;
    int rows;
    int planes;               /* must equal the context's planes */
    dhpsf_sample type;
    const void *plane[3];
    size_t pixel_stride;      /* in samples, >= 1 */
    size_t row_stride;        /* in bytes */
} dhpsf_band;

/* One estimate per tile of the depth grid. */
typedef struct {
    float theta_deg;      /* raw estimate, [0, 180); NaN if no peak */
    float p_px;           /* raw estimate; NaN if no peak */
    float conf;           /* (locus peak − strongest other place on the locus)/(1.4826·MAD) of
                             the smoothed annulus: the margin over a second depth; ≥ 0 */
    float z_mm;           /* after the median filter; NaN when invalid */
    int32_t valid;        /* 1 when the tile has texture (tex_min), conf ≥ conf_min, θ is
                             inside the calibrated range and sigma_mm ≤ max_sigma_mm */
    float sigma_mm;       /* 1-σ error bar of z_mm, mm, > 0 (docs/accuracy.md: the σ model);
                             NaN when invalid */
} dhpsf_tile;

/* What a sink receives. Rows arrive once each, in increasing y per kind. */
typedef enum {
    DHPSF_ROW_DEPTH = 0,     /* width floats, mm, NaN invalid (bilinear between tile centres) */
    DHPSF_ROW_CONF = 1,      /* width floats, confidence interpolated like depth */
    DHPSF_ROW_RESTORED = 2,  /* width floats of plane `plane`, input units */
    DHPSF_ROW_SIGMA = 3      /* width floats, mm: the pixel's 1-σ error bar of its depth, NaN
                                exactly where the depth row is NaN; follows the CONF row of
                                the same y */
} dhpsf_row_kind;

/*
 * Output sink. Called from inside dhpsf_push_rows / dhpsf_frame_end, on the
 * caller's thread; data is valid only during the call (copy it out).
 * Either callback may be NULL.
 */
typedef struct {
    void *user;
    void (*row)(void *user, dhpsf_row_kind kind, int plane, int y, const float *data, int width);
    /* One row of the depth grid, final (after the median filter). */
    void (*tiles)(void *user, int grid_row, const dhpsf_tile *tiles, int grid_cols);
} dhpsf_sink;

/* Geometry of the depth grid for a frame height (the width is the context's). */
typedef struct {
    int cols, rows;          /* depth tiles: the inner ones (M×N window inside the frame) and the
                              * border ones past each edge, the outermost centred within N/4
                              * (M/4) of the edge */
    int step_x, step_y;      /* N/q, M/q */
    int x0, y0;              /* centre of grid tile (0,0), a border tile: within (N/4, M/4) */
    int restore_cols, restore_rows;  /* tiles of the restoration grid: every (q/restore_q)-th depth
                                      * tile and its border tiles, so equal to cols, rows when
                                      * restore_q = q (the default); 0 with depth_only */
} dhpsf_grid;

DHPSF_API dhpsf_err dhpsf_grid_for(const dhpsf_ctx *ctx, int height, dhpsf_grid *grid);

/*
 * Streaming: frame_begin, then push_rows with bands in order until `height`
 * rows are in, then frame_end. Outputs are emitted through the sink as soon
 * as they are final. height must be >= tile_h; the band width must equal the
 * configured width (>= tile_w).
 */
DHPSF_API dhpsf_err dhpsf_frame_begin(dhpsf_ctx *ctx, int height, const dhpsf_sink *sink);
DHPSF_API dhpsf_err dhpsf_push_rows(dhpsf_ctx *ctx, const dhpsf_band *band);
DHPSF_API dhpsf_err dhpsf_frame_end(dhpsf_ctx *ctx);

/* The three calls above with the whole frame as one band (band->rows = height). */
DHPSF_API dhpsf_err dhpsf_process_frame(dhpsf_ctx *ctx, const dhpsf_band *frame, const dhpsf_sink *sink);

/*
 * A ready-made sink that writes into caller-owned full-frame buffers.
 * Any pointer may be NULL. Strides are in floats (elements).
 */
typedef struct {
    int width, height;
    float *depth_mm;   size_t depth_stride;
    float *conf;       size_t conf_stride;
    float *sigma_mm;   size_t sigma_stride;
    float *restored[3]; size_t restored_stride;
    dhpsf_tile *tiles; int tiles_cols; int tiles_rows;   /* capacity of the grid buffer */
    int overflow;      /* set to 1 if anything did not fit (rows or grid) */
} dhpsf_framebuf;

/* Fills *sink so that it writes into *fb. */
DHPSF_API void dhpsf_framebuf_sink(dhpsf_framebuf *fb, dhpsf_sink *sink);

/* ------------------------------------------------------ integer outputs */

/*
 * The same outputs in integers, for firmware that must not touch floating
 * point (the FIXED=1 build links no float helper when only these are used):
 * dhpsf_frame_begin_int / dhpsf_process_frame_int beside their float
 * versions, from the same context; dhpsf_push_rows and dhpsf_frame_end are
 * shared. Each value is the float output rounded to nearest (halves away
 * from zero) in the unit stated, converted without floating point, so both
 * builds give exactly the float interface's numbers in these units.
 */
#define DHPSF_DEPTH_INVALID 0u      /* depth_dmm of an invalid pixel or tile */
#define DHPSF_DEPTH_DMM_MAX 65535u  /* depth_dmm saturates here (z >= 6553.45 mm) */
#define DHPSF_CONF_ROW_FRAC 8       /* conf rows: uint16, Q8.8 (conf·256), saturating at 65535 */
#define DHPSF_TILE_FRAC 16          /* the Q16.16 fields of dhpsf_tile_int */
/* sigma rows: uint16 in 0.01 mm (σ·100 rounded), saturating at 65535 (655.35 mm);
 * 0 marks an invalid pixel, so a valid σ that would round to 0 reads 1 */
#define DHPSF_SIGMA_INVALID 0u

/* One estimate per tile of the depth grid, in integers (dhpsf_tile). */
typedef struct {
    int32_t theta_q16;    /* θ in degrees, Q16.16, [0, 180·2^16); -1 if no peak */
    int32_t p_q16;        /* p in px, Q16.16; -1 if no peak */
    int32_t conf_q16;     /* confidence, Q16.16, >= 0, saturating at INT32_MAX */
    uint16_t z_dmm;       /* z in 0.1 mm after the median filter, 1..65535; 0 = invalid */
    uint16_t valid;       /* 1 when valid (then z_dmm != 0), else 0 */
    int32_t sigma_q16;    /* σ of z in mm, Q16.16, saturating at INT32_MAX; -1 when invalid */
} dhpsf_tile_int;

/*
 * Integer sink. Called like dhpsf_sink (caller's thread, data valid only
 * during the call, any callback may be NULL).
 *  depth:    pixel row y: depth_dmm[width] (0.1 mm, DHPSF_DEPTH_INVALID = 0
 *            for invalid) and conf_q8[width] (Q8.8, see DHPSF_CONF_ROW_FRAC);
 *  restored: plane `plane` of row y, width values in the input's units
 *            (a U8 input gives ~0..255), not clamped: the Wiener filter may
 *            ring slightly below 0 or above the input's maximum;
 *  tiles:    one final row of the depth grid;
 *  sigma:    pixel row y: sigma_cmm[width], the 1-σ error bar of the depth in
 *            0.01 mm (DHPSF_SIGMA_INVALID = 0 exactly where depth_dmm is 0),
 *            after the depth callback of the same y.
 */
typedef struct {
    void *user;
    void (*depth)(void *user, int y, const uint16_t *depth_dmm, const uint16_t *conf_q8, int width);
    void (*restored)(void *user, int plane, int y, const int32_t *data, int width);
    void (*tiles)(void *user, int grid_row, const dhpsf_tile_int *tiles, int grid_cols);
    void (*sigma)(void *user, int y, const uint16_t *sigma_cmm, int width);
} dhpsf_sink_int;

/* dhpsf_frame_begin with an integer sink (NULL: outputs discarded). */
DHPSF_API dhpsf_err dhpsf_frame_begin_int(dhpsf_ctx *ctx, int height, const dhpsf_sink_int *sink);

/* dhpsf_process_frame with an integer sink. */
DHPSF_API dhpsf_err dhpsf_process_frame_int(dhpsf_ctx *ctx, const dhpsf_band *frame, const dhpsf_sink_int *sink);

/*
 * Depth in millimetres to 16-bit codes, codes_per_mm per mm (10: 0.1 mm, the
 * --z16 stream and the GStreamer depth pad; 1: mm, ROS 16UC1 / PNG16):
 * round half up of z·codes_per_mm; 0 for an invalid depth (NaN, infinite,
 * <= 0); 1 for a valid depth that would round to 0; 65535 from there on
 * (saturating). n values from z_mm to out (host order); codes_per_mm > 0.
 * DHPSF_ERR_ARG (nothing written) for a NULL array with n > 0 or
 * codes_per_mm not above 0.
 */
DHPSF_API dhpsf_err dhpsf_depth_to_u16(const float *z_mm, size_t n, float codes_per_mm, uint16_t *out);

/* ------------------------------------------------------------ parallelism */

/*
 * The core never creates a thread; the caller may hand it a runner that
 * spreads independent jobs over workers (the model of libjxl's
 * JxlParallelRunner). For every batch of jobs the core calls
 *
 *     runner(runner_opaque, jobs, init, run, begin, end)
 *
 * and the runner must, on the calling thread, first call init(jobs, W) with
 * the number of workers W >= 1 it will use; if init returns non-zero, return
 * that value at once. Otherwise call run(jobs, i, worker) exactly once for
 * every i in [begin, end), from any threads, with 0 <= worker < W and never
 * two calls with the same worker id at the same time; return 0 once every
 * call has returned (non-zero if it could not run them). Jobs of one batch
 * are independent, so any order is fine.
 *
 * Per-worker scratch lives in the workspace: W must not exceed
 * dhpsf_config.workers (init fails with DHPSF_ERR_RUNNER otherwise). Outputs
 * are bit-identical for every W, with or without a runner. The sink is only
 * ever called on the caller's thread, between batches.
 * A ready pthread runner ships outside the core: dhpsf/threads.h, libdhpsf_threads.
 */
typedef int (*dhpsf_job_init_fn)(void *jobs, int workers);
typedef void (*dhpsf_job_fn)(void *jobs, int index, int worker);
typedef int (*dhpsf_runner_fn)(void *runner_opaque, void *jobs, dhpsf_job_init_fn init,
                               dhpsf_job_fn run, int begin, int end);

/*
 * Sets the runner for the following frames (runner == NULL: serial, on the
 * caller's thread, the default). runner_opaque is passed through and must
 * outlive its use. DHPSF_ERR_STATE inside a frame. A runner that fails
 * mid-frame makes dhpsf_push_rows / dhpsf_frame_end return DHPSF_ERR_RUNNER
 * and abandons the frame (start the next with dhpsf_frame_begin).
 */
DHPSF_API dhpsf_err dhpsf_set_runner(dhpsf_ctx *ctx, dhpsf_runner_fn runner, void *runner_opaque);

/* -------------------------------------------------------- tile estimator */

/*
 * The per-tile estimator on its own, for calibration tools and tests: the
 * cepstrum of one M×N tile (tile_w × tile_h from the context) given as floats
 * (row stride in floats) → θ, p, confidence; valid by the context's conf_min
 * only (no calibration range check, z and sigma_mm left NaN). Uses the context's
 * workspace, so it must not run concurrently with streaming on the same ctx.
 */
DHPSF_API dhpsf_err dhpsf_estimate_tile(dhpsf_ctx *ctx, const float *tile, size_t stride, dhpsf_tile *out);

#ifdef __cplusplus
}
#endif
#endif /* DHPSF_DHPSF_H */
