/* dhpsf: depth map (and restored image) from one coded frame.
 *
 *   dhpsf --calib CAL.txt --in CODED.pgm [--depth D.pfm] [--conf C.pfm] [--sigma S.pfm]
 *         [--restored OUT.pgm|.ppm] [--grid G.pfm] [--depth-png P.png]
 *         [--depth-png16 D.png] [--ply CLOUD.ply --intrinsics CAM.txt] [options]
 *   dhpsf --calib CAL.txt --out-dir DIR [options] A.pgm B.ppm ...
 *
 * Every failure is one line "dhpsf: ..." on stderr: exit 1 for bad input,
 * 2 for bad usage. */
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "dhpsf/dhpsf.h"
#include "dhpsf/threads.h"
#include "dhpsf/pixfmt.h"
#include "camera.h"
#include "imgio.h"
#include "outfile.h"
#include "ply.h"
#include "preview.h"
#include "toolutil.h"

#define PROG "dhpsf"
#define ERRLEN 1024
#define PATHLEN 4096

typedef struct {
    const char *calib;
    const char **inputs;
    int n_inputs;
    const char *depth, *conf, *sigma, *restored, *grid, *depth_png, *out_dir, *tiles;
    const char *depth_png16, *ply, *camera;
    int verbose;
    int bayer;        /* dhpsf_cfa of a raw mosaic input (--bayer), 0 = none */
    int threads;      /* --threads, 0 = the online cores */
    dhpsf_config cfg; /* only what the user set; 0 = default */
} options;

/* One context, reused while frames keep the same width and plane count. */
typedef struct {
    void *ws;
    size_t ws_size;
    dhpsf_ctx *ctx;
    dhpsf_config cfg;
    dhpsf_threads *pool;  /* the runner every context gets (dhpsf/threads.h) */
    int valid;
} engine;

typedef struct {
    const char *depth, *conf, *sigma, *restored, *grid, *depth_png, *tiles;
    const char *depth_png16, *ply;
    const tool_camera *camera; /* for ply */
    int restored_add_ext; /* batch: restored is a stem, .pgm/.ppm follows the planes */
} out_paths;

static int progress_shown;

/* One error line; clears a pending progress line first so it stays readable. */
static void report(const char *fmt, ...)
{
    va_list ap;
    if (progress_shown) {
        fputs("\r\033[K", stderr);
        progress_shown = 0;
    }
    fputs(PROG ": ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

/* A toolutil call's message (in err) as this tool's one error line. */
static int with_report(int rc, const char *err)
{
    if (rc != 0) report("%s", err);
    return rc != 0;
}

static void usage(FILE *f)
{
    fputs("usage: dhpsf --calib CAL.txt --in CODED.pgm|.ppm [outputs] [options]\n"
          "       dhpsf --calib CAL.txt --out-dir DIR [options] IMAGE...\n"
          "outputs (one input):\n"
          "  --depth FILE.pfm          depth, float32 mm at input resolution, NaN = invalid\n"
          "  --conf FILE.pfm           confidence, same grid\n"
          "  --sigma FILE.pfm          the depth's 1-sigma error bar, float32 mm, NaN where\n"
          "                            the depth is NaN\n"
          "  --restored FILE.pgm|.ppm  restored image with the input's maxval (.pfm: float32)\n"
          "  --grid FILE.pfm           per depth tile (z_mm, theta_deg, conf), 3 channels\n"
          "  --depth-png FILE.png      depth preview: near red .. far blue, invalid black\n"
          "  --tiles FILE.csv          per depth tile: row,col,theta_deg,p_px,conf,z_mm,valid,sigma_mm\n"
          "  --depth-png16 FILE.png    depth as 16-bit grey PNG in mm, 0 = invalid (ROS 16UC1)\n"
          "  --ply FILE.ply            point cloud: x, y, z (mm), restored intensity, confidence,\n"
          "                            sigma (mm)\n"
          "                            of every valid pixel; needs --intrinsics\n"
          "  --intrinsics CAM.txt      camera file: focal_mm, pixel_um, principal_px (for --ply)\n"
          "batch:\n"
          "  --out-dir DIR             writes DIR/<stem>.depth.pfm, .depth.png, .restored.pgm|.ppm\n"
          "processing (absent = the calibration's suggestion or the built-in default):\n"
          "  --tile N | --tile-w N --tile-h M   tile size, power of two 32..1024\n"
          "  --q Q                     tiles every tile/Q pixels, 1..8 (2..8 with restoration)\n"
          "  --restore-q R             restoration tiles every tile/R pixels, 2..Q dividing Q (default Q)\n"
          "  --annulus LO,HI           cepstrum annulus in p units (half lobe separation, px)\n"
          "  --smooth S                cepstrum smoothing sd, px\n"
          "  --wiener-sigma S          width of the lobe spectrum H0, frequency indices\n"
          "  --snr X                   Wiener SNR, (0, 1e6]\n"
          "  --median N                median over the tile grid: 1 (off), 3, 5 (default 3\n"
          "                            for tiles under 256 px, else 1)\n"
          "  --conf-min C|none         tiles whose locus peak leads a second depth by less\n"
          "                            are invalid (> 0; none: every tile with a peak)\n"
          "  --tex-min T|none          tiles whose lobe band is less than T nats above the\n"
          "                            noise band are flat, invalid (> 0; none: no test)\n"
          "  --max-sigma MM|none       tiles and pixels whose error bar exceeds MM mm are\n"
          "                            invalid (> 0; none: no limit)\n"
          "  --peak fit|cog            sub-pixel cepstrum peak: Gaussian fit (default) or\n"
          "                            the paper's centre of gravity\n"
          "  --depth-only              no restoration\n"
          "  --threads N               workers, 1..64 (default: the online cores); outputs\n"
          "                            are bit-identical for every N\n"
          "  --bayer RGGB|GRBG|GBRG|BGGR  the input PGM is a raw Bayer mosaic: bilinear demosaic\n"
          "                            to RGB first (restored output: PPM)\n"
          "  -v, --verbose             time of each stage on stderr\n"
          "  --version, --help\n",
          f);
}

/* ------------------------------------------------------------ arguments */

#define bad_value(opt, val, want) tool_bad_value(PROG, opt, val, want)

static int parse_tile(const char *opt, const char *val, int *out)
{
    long v;
    if (tool_parse_int(val, 32, 1024, &v) != 0 || !tool_is_pow2(v))
        return bad_value(opt, val, "a power of two in 32..1024");
    *out = (int)v;
    return 0;
}

/* A positive real: the config treats 0 as "default", so 0 is not accepted. */
static int parse_pos(const char *opt, const char *val, double hi, float *out)
{
    double v;
    if (tool_parse_float(val, FLT_MIN, hi, &v) != 0) {
        char want[64];
        snprintf(want, sizeof want, "a number in (0, %g]", hi);
        return bad_value(opt, val, want);
    }
    *out = (float)v;
    return 0;
}

static int parse_annulus(const char *opt, const char *val, dhpsf_config *c)
{
    char buf[128];
    char *comma;
    double lo, hi;
    if (strlen(val) >= sizeof buf)
        return bad_value(opt, "...", "LO,HI");
    strcpy(buf, val);
    comma = strchr(buf, ',');
    if (comma == NULL)
        return bad_value(opt, val, "LO,HI");
    *comma = '\0';
    if (tool_parse_float(buf, FLT_MIN, 512, &lo) != 0 ||
        tool_parse_float(comma + 1, FLT_MIN, 512, &hi) != 0 || !(lo < hi))
        return bad_value(opt, val, "LO,HI with 0 < LO < HI <= 512");
    c->annulus_lo_px = (float)lo;
    c->annulus_hi_px = (float)hi;
    return 0;
}

/* Applies one option that takes a value. 0 ok, -1 bad value, 1 unknown. */
static int apply_valued(options *o, const char *opt, const char *val)
{
    dhpsf_config *c = &o->cfg;
    long v;
    if (strcmp(opt, "--calib") == 0)
        o->calib = val;
    else if (strcmp(opt, "--in") == 0)
        o->inputs[o->n_inputs++] = val;
    else if (strcmp(opt, "--depth") == 0)
        o->depth = val;
    else if (strcmp(opt, "--conf") == 0)
        o->conf = val;
    else if (strcmp(opt, "--sigma") == 0)
        o->sigma = val;
    else if (strcmp(opt, "--restored") == 0)
        o->restored = val;
    else if (strcmp(opt, "--grid") == 0)
        o->grid = val;
    else if (strcmp(opt, "--tiles") == 0)
        o->tiles = val;
    else if (strcmp(opt, "--depth-png") == 0)
        o->depth_png = val;
    else if (strcmp(opt, "--out-dir") == 0)
        o->out_dir = val;
    else if (strcmp(opt, "--depth-png16") == 0)
        o->depth_png16 = val;
    else if (strcmp(opt, "--ply") == 0)
        o->ply = val;
    else if (strcmp(opt, "--intrinsics") == 0)
        o->camera = val;
    else if (strcmp(opt, "--tile") == 0) {
        if (parse_tile(opt, val, &c->tile_w) != 0)
            return -1;
        c->tile_h = c->tile_w;
    } else if (strcmp(opt, "--tile-w") == 0)
        return parse_tile(opt, val, &c->tile_w);
    else if (strcmp(opt, "--tile-h") == 0)
        return parse_tile(opt, val, &c->tile_h);
    else if (strcmp(opt, "--q") == 0) {
        if (tool_parse_int(val, 1, 8, &v) != 0)
            return bad_value(opt, val, "an integer in 1..8");
        c->q = (int)v;
    } else if (strcmp(opt, "--restore-q") == 0) {
        if (tool_parse_int(val, 2, 8, &v) != 0)
            return bad_value(opt, val, "an integer in 2..8 dividing --q");
        c->restore_q = (int)v;
    } else if (strcmp(opt, "--annulus") == 0)
        return parse_annulus(opt, val, c);
    else if (strcmp(opt, "--smooth") == 0)
        return parse_pos(opt, val, 64, &c->smooth_px);
    else if (strcmp(opt, "--wiener-sigma") == 0)
        return parse_pos(opt, val, 1e4, &c->wiener_sigma);
    else if (strcmp(opt, "--snr") == 0)
        return parse_pos(opt, val, 1e6, &c->wiener_snr);
    else if (strcmp(opt, "--conf-min") == 0) {
        if (strcmp(val, "none") == 0) { c->conf_min = -1.0f; return 0; }   /* negative: every tile with a peak */
        return parse_pos(opt, val, 1e6, &c->conf_min);
    } else if (strcmp(opt, "--tex-min") == 0) {
        if (strcmp(val, "none") == 0) { c->tex_min = -1.0f; return 0; }    /* negative: no texture test */
        return parse_pos(opt, val, 100, &c->tex_min);
    } else if (strcmp(opt, "--max-sigma") == 0) {
        if (strcmp(val, "none") == 0) { c->max_sigma_mm = -1.0f; return 0; }   /* negative: no limit */
        return parse_pos(opt, val, 1e6, &c->max_sigma_mm);
    }
    else if (strcmp(opt, "--median") == 0) {
        if (tool_parse_int(val, 1, 5, &v) != 0 || v % 2 == 0)
            return bad_value(opt, val, "1, 3 or 5");
        c->median = (int)v;
    } else if (strcmp(opt, "--bayer") == 0) {
        o->bayer = (int)dhpsf_pixfmt_cfa_from_name(val);
        if (o->bayer == DHPSF_CFA_NONE)
            return bad_value(opt, val, "RGGB, GRBG, GBRG or BGGR");
    } else if (strcmp(opt, "--threads") == 0) {
        if (tool_parse_int(val, 1, DHPSF_MAX_WORKERS, &v) != 0)
            return bad_value(opt, val, "an integer in 1..64");
        o->threads = (int)v;
    } else if (strcmp(opt, "--peak") == 0) {
        if (strcmp(val, "fit") == 0) c->peak = DHPSF_PEAK_FIT;
        else if (strcmp(val, "cog") == 0) c->peak = DHPSF_PEAK_COG;
        else return bad_value(opt, val, "fit or cog");
    } else
        return 1;
    return 0;
}

static int is_valued(const char *opt)
{
    static const char *const names[] = {
        "--calib", "--in", "--depth", "--conf", "--sigma", "--restored", "--grid", "--depth-png", "--out-dir", "--tiles",
        "--depth-png16", "--ply", "--intrinsics",
        "--tile", "--tile-w", "--tile-h", "--q", "--restore-q", "--annulus", "--smooth", "--wiener-sigma",
        "--snr", "--median", "--conf-min", "--tex-min", "--max-sigma", "--peak", "--bayer", "--threads"};
    size_t i;
    for (i = 0; i < sizeof names / sizeof names[0]; i++)
        if (strcmp(opt, names[i]) == 0)
            return 1;
    return 0;
}

/* 0 = run, 1 = done (help/version printed), 2 = usage error (reported). */
static int parse_args(int argc, char **argv, options *o)
{
    int i;
    memset(o, 0, sizeof *o);
    o->inputs = calloc((size_t)argc + 1, sizeof *o->inputs);
    if (o->inputs == NULL) {
        report("out of memory");
        return 2;
    }
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        char opt[64];
        const char *val = NULL, *eq;
        if (a[0] != '-' || strcmp(a, "-") == 0) {
            o->inputs[o->n_inputs++] = a;
            continue;
        }
        if (strcmp(a, "--") == 0) {
            while (++i < argc)
                o->inputs[o->n_inputs++] = argv[i];
            break;
        }
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            usage(stdout);
            return 1;
        }
        if (strcmp(a, "--version") == 0) {
            printf("dhpsf %d.%d.%d (%s)\n", DHPSF_VERSION_MAJOR, DHPSF_VERSION_MINOR,
                   DHPSF_VERSION_PATCH, dhpsf_arithmetic());
            return 1;
        }
        if (strcmp(a, "-v") == 0 || strcmp(a, "--verbose") == 0) {
            o->verbose = 1;
            continue;
        }
        if (strcmp(a, "--depth-only") == 0) {
            o->cfg.depth_only = 1;
            continue;
        }
        /* --opt=value as well as --opt value */
        eq = strchr(a, '=');
        if (eq != NULL && (size_t)(eq - a) < sizeof opt) {
            memcpy(opt, a, (size_t)(eq - a));
            opt[eq - a] = '\0';
            val = eq + 1;
        } else {
            snprintf(opt, sizeof opt, "%s", a);
        }
        if (!is_valued(opt)) {
            report("unknown option '%s' (see --help)", a);
            return 2;
        }
        if (val == NULL) {
            if (i + 1 >= argc) {
                report("%s needs a value", opt);
                return 2;
            }
            val = argv[++i];
        }
        if (apply_valued(o, opt, val) != 0)
            return 2;
    }
    if (o->calib == NULL) {
        report("--calib CAL.txt is required (see --help)");
        return 2;
    }
    if (o->n_inputs == 0) {
        report("no input image (--in CODED.pgm, see --help)");
        return 2;
    }
    if ((o->n_inputs > 1 || o->out_dir) &&
        (o->depth || o->conf || o->sigma || o->restored || o->grid || o->depth_png || o->tiles || o->depth_png16 ||
         o->ply)) {
        report("--depth/--conf/--sigma/--restored/--grid/--depth-png/--depth-png16/--ply name one file; "
               "with --out-dir or several inputs drop them");
        return 2;
    }
    if (o->restored && o->cfg.depth_only) {
        report("--restored needs restoration: drop --depth-only");
        return 2;
    }
    if (o->ply && !o->camera) {
        report("--ply needs the camera's intrinsics: --intrinsics CAM.txt (docs/outputs.md)");
        return 2;
    }
    if (o->ply && o->cfg.depth_only) {
        report("--ply holds the restored intensity: drop --depth-only");
        return 2;
    }
    return 0;
}

/* ----------------------------------------------------------- processing */

static void engine_free(engine *en)
{
    free(en->ws);
    dhpsf_threads_destroy(en->pool);
    memset(en, 0, sizeof *en);
}

/* The option that sets a dhpsf_config member (dhpsf_problem.field). */
static const char *option_of(const char *field)
{
    static const char *const map[][2] = {
        { "tile_w", "--tile/--tile-w" }, { "tile_h", "--tile/--tile-h" }, { "q", "--q" }, { "restore_q", "--restore-q" },
        { "annulus_lo_px", "--annulus" }, { "annulus_hi_px", "--annulus" }, { "smooth_px", "--smooth" },
        { "wiener_sigma", "--wiener-sigma" }, { "wiener_snr", "--snr" }, { "median", "--median" },
        { "conf_min", "--conf-min" }, { "tex_min", "--tex-min" }, { "max_sigma_mm", "--max-sigma" }, { "peak", "--peak" }, { "depth_only", "--depth-only" },
        { "width", "the input's width" }, { "planes", "the input's planes" },
    };
    size_t i;
    for (i = 0; field && i < sizeof map / sizeof map[0]; i++)
        if (strcmp(map[i][0], field) == 0) return map[i][1];
    return field ? field : "?";
}

static int engine_prepare(engine *en, const dhpsf_config *want, const dhpsf_calib *cal,
                          const char *in, int height)
{
    dhpsf_config cfg = *want;
    dhpsf_problem why;
    dhpsf_err e;
    size_t size;
    cfg.workers = dhpsf_threads_workers(en->pool);
    e = dhpsf_config_check(&cfg, cal, &why);
    if (e == DHPSF_OK) e = dhpsf_config_resolve(&cfg, cal);
    if (e == DHPSF_OK && height < cfg.tile_h) {
        report("%s: frame %dx%d is smaller than the %dx%d tile (choose a smaller --tile)", in,
               want->width, height, cfg.tile_w, cfg.tile_h);
        return -1;
    }
    if (e == DHPSF_ERR_FRAME_SIZE) {
        report("%s: frame width %d is smaller than the tile (choose a smaller --tile)", in, want->width);
        return -1;
    }
    if (e != DHPSF_OK && why.calib) {
        if (why.index >= 0)
            report("%s: calibration rejected: %s[%d] must be %s (%s)", in, why.field, why.index, why.rule,
                   dhpsf_strerror(e));
        else
            report("%s: calibration rejected: %s must be %s (%s)", in, why.field ? why.field : "?",
                   why.rule ? why.rule : "valid", dhpsf_strerror(e));
        return -1;
    }
    if (e != DHPSF_OK) {
        report("%s: %s%s: %s must be %s", in, option_of(why.field),
               why.defaulted ? " (not given: the default from the calibration)" : "", why.field ? why.field : "?",
               why.rule ? why.rule : "valid");
        return -1;
    }
    if (en->valid && memcmp(&en->cfg, &cfg, sizeof cfg) == 0)
        return 0;
    en->valid = 0;
    size = dhpsf_workspace_size(&cfg, cal);
    if (size == 0) {
        report("%s: no workspace size for this configuration", in);
        return -1;
    }
    if (size > en->ws_size) {
        void *p = NULL;
        free(en->ws);
        en->ws = NULL;
        en->ws_size = 0;
        if (posix_memalign(&p, DHPSF_WORKSPACE_ALIGN, size) != 0) {
            report("%s: cannot allocate %zu bytes of workspace", in, size);
            return -1;
        }
        en->ws = p;
        en->ws_size = size;
    }
    e = dhpsf_init(en->ws, en->ws_size, &cfg, cal, &en->ctx);
    if (e == DHPSF_OK && cfg.workers > 1) e = dhpsf_set_runner(en->ctx, dhpsf_threads_run, en->pool);
    if (e != DHPSF_OK) {
        report("%s: init failed: %s", in, dhpsf_strerror(e));
        return -1;
    }
    en->cfg = cfg;
    en->valid = 1;
    return 0;
}

/* The summary line goes to stdout, or to stderr when an output is standard
 * output ("-", /dev/stdout): it must not end up inside that file. */
static void print_summary(const out_paths *op, const char *in, int w, int h, const dhpsf_tile *t, int n)
{
    const char *paths[] = {op->depth,     op->conf,        op->sigma, op->restored, op->grid,
                           op->depth_png, op->depth_png16, op->ply,   op->tiles};
    float *z = malloc(((size_t)n + 1) * sizeof *z);
    FILE *f = stdout;
    int i, k = 0;
    for (i = 0; i < (int)(sizeof paths / sizeof *paths); i++)
        if (paths[i] && outfile_is_stdout(paths[i])) f = stderr;
    if (z == NULL) {
        fprintf(f, "%s: %dx%d, %d tiles\n", in, w, h, n);
        return;
    }
    /* Valid = a depth the map actually shows (after the median filter). */
    for (i = 0; i < n; i++)
        if (isfinite(t[i].z_mm))
            z[k++] = t[i].z_mm;
    fprintf(f, "%s: %dx%d, %d tiles, %.1f%% valid", in, w, h, n, n > 0 ? 100.0 * k / n : 0.0);
    if (k > 0) {
        fprintf(f, ", median z %.1f mm\n", tool_median(z, (size_t)k));
    } else {
        fprintf(f, ", median z n/a\n");
    }
    fflush(f);
    free(z);
}

/* Extension of path, or "" when it has none. */
static const char *ext_of(const char *path)
{
    const char *slash = strrchr(path, '/');
    const char *dot = strrchr(path, '.');
    return (dot != NULL && (slash == NULL || dot > slash + 1)) ? dot : "";
}

static int write_outputs(const out_paths *op, const img_t *img, const dhpsf_framebuf *fb,
                         const dhpsf_grid *g, const dhpsf_calib *cal)
{
    char err[ERRLEN];
    size_t npix = (size_t)img->width * (size_t)img->height;
    int w = img->width, h = img->height;
    if (op->depth && pfm_write(op->depth, fb->depth_mm, w, h, 1, err, sizeof err) != 0)
        goto fail;
    if (op->conf && pfm_write(op->conf, fb->conf, w, h, 1, err, sizeof err) != 0)
        goto fail;
    if (op->sigma && pfm_write(op->sigma, fb->sigma_mm, w, h, 1, err, sizeof err) != 0)
        goto fail;
    /* The calibration's z range, so previews of different frames compare. */
    if (op->depth_png && preview_depth_png(op->depth_png, fb->depth_mm, w, h, cal->z_mm[0],
                                           cal->z_mm[cal->n - 1], err, sizeof err) != 0)
        goto fail;
    if (op->depth_png16 && depth_png16_write(op->depth_png16, fb->depth_mm, w, h, err, sizeof err) != 0)
        goto fail;
    if (op->ply) {
        /* the depth plane's restoration: grey, or green */
        const float *inten = fb->restored[img->channels == 3 ? 1 : 0];
        if (ply_write(op->ply, fb->depth_mm, inten, fb->conf, fb->sigma_mm, w, h, op->camera, NULL, err, sizeof err) != 0)
            goto fail;
    }
    if (op->grid) {
        size_t n = (size_t)g->cols * (size_t)g->rows, i;
        float *cells = malloc(n * 3 * sizeof *cells);
        int rc;
        if (cells == NULL) {
            report("%s: out of memory", op->grid);
            return -1;
        }
        for (i = 0; i < n; i++) {
            cells[3 * i] = fb->tiles[i].z_mm;
            cells[3 * i + 1] = fb->tiles[i].theta_deg;
            cells[3 * i + 2] = fb->tiles[i].conf;
        }
        rc = pfm_write(op->grid, cells, g->cols, g->rows, 3, err, sizeof err);
        free(cells);
        if (rc != 0)
            goto fail;
    }
    if (op->tiles) {
        outfile out;
        FILE *f;
        int r, c2;
        if (outfile_open(&out, op->tiles, 0, err, sizeof err) != 0)
            goto fail;
        f = out.f;
        fprintf(f, "row,col,theta_deg,p_px,conf,z_mm,valid,sigma_mm\n");
        for (r = 0; r < g->rows; r++)
            for (c2 = 0; c2 < g->cols; c2++) {
                const dhpsf_tile *t = &fb->tiles[(size_t)r * g->cols + c2];
                fprintf(f, "%d,%d,%.9g,%.9g,%.9g,%.9g,%d,%.9g\n", r, c2, t->theta_deg, t->p_px, t->conf,
                        t->z_mm, (int)t->valid, t->sigma_mm);
            }
        if (outfile_commit(&out, err, sizeof err) != 0)
            goto fail;
    }
    if (op->restored) {
        int ch = img->channels, c;
        size_t i;
        float *pix = malloc(npix * (size_t)ch * sizeof *pix);
        int rc;
        if (pix == NULL) {
            report("%s: out of memory", op->restored);
            return -1;
        }
        for (c = 0; c < ch; c++)
            for (i = 0; i < npix; i++)
                pix[i * (size_t)ch + (size_t)c] = fb->restored[c][i];
        /* .pfm keeps the floats; PGM/PPM map the input's range onto itself
         * (the restoration keeps input units). */
        if (strcmp(ext_of(op->restored), ".pfm") == 0)
            rc = pfm_write(op->restored, pix, w, h, ch, err, sizeof err);
        else
            rc = img_write_pnm_float(op->restored, pix, w, h, ch, 0.0f, (float)img->maxval, img->maxval, err,
                                     sizeof err);
        free(pix);
        if (rc != 0)
            goto fail;
    }
    return 0;
fail:
    report("%s", err);
    return -1;
}

typedef struct {
    float *depth, *conf, *sigma, *restored[3];
    dhpsf_tile *tiles;
} frame_bufs;

static void bufs_free(frame_bufs *b)
{
    free(b->depth);
    free(b->conf);
    free(b->sigma);
    free(b->restored[0]);
    free(b->restored[1]);
    free(b->restored[2]);
    free(b->tiles);
}

/* --bayer: the single-plane mosaic in *img becomes a 3-plane RGB image of
 * the same bit depth, through the core's integer converters band by band
 * (bilinear means rounded half up; dhpsf-stream converts with the same
 * kernels, as float when the core is float). */
static int demosaic_image(const char *in, img_t *img, int cfa)
{
    enum { BAND = 64 };
    const uint32_t fourcc = dhpsf_pixfmt_bayer_fourcc((dhpsf_cfa)cfa, img->bytes == 1 ? 8 : 16, 0);
    const size_t w = (size_t)img->width, n = w * (size_t)img->height;
    const uint16_t one = 1;
    char err[ERRLEN];
    dhpsf_pixfmt_image src;
    img_t rgb;
    void *le = NULL;
    uint16_t *buf;
    int y, c;
    if (img->channels != 1) {
        report("%s: --bayer needs a single-plane PGM mosaic, not a %d-plane image", in, img->channels);
        return -1;
    }
    /* V4L2's 16-bit Bayer is little-endian; the PGM reader gives host order. */
    if (img->bytes == 2 && *(const unsigned char *)&one != 1) {
        size_t i;
        unsigned char *d = le = malloc(2 * n);
        if (le == NULL) {
            report("%s: out of memory", in);
            return -1;
        }
        for (i = 0; i < n; i++) {
            uint16_t v = ((const uint16_t *)img->data)[i];
            d[2 * i] = (unsigned char)(v & 255u);
            d[2 * i + 1] = (unsigned char)(v >> 8);
        }
    }
    if (img_alloc(&rgb, img->width, img->height, 3, img->maxval, err, sizeof err) != 0) {
        free(le);
        report("%s", err);
        return -1;
    }
    buf = malloc(3 * w * BAND * sizeof *buf);
    if (buf == NULL) {
        free(le);
        img_free(&rgb);
        report("%s: out of memory", in);
        return -1;
    }
    src.fourcc = fourcc;
    src.width = img->width;
    src.height = img->height;
    src.data = le ? le : img->data;
    src.stride = w * (size_t)img->bytes;
    src.size = n * (size_t)img->bytes;
    for (y = 0; y < img->height; y += BAND) {
        const int rows = img->height - y < BAND ? img->height - y : BAND;
        uint16_t *out[3] = {buf, buf + w * BAND, buf + 2 * w * BAND};
        size_t i;
        dhpsf_err e = dhpsf_pixfmt_convert_band_u16(&src, 3, y, rows, out, w, NULL);
        if (e != DHPSF_OK) {
            free(le);
            free(buf);
            img_free(&rgb);
            report("%s: demosaic failed: %s", in, dhpsf_strerror(e));
            return -1;
        }
        for (i = 0; i < (size_t)rows * w; i++)
            for (c = 0; c < 3; c++) {
                const size_t k = ((size_t)y * w + i) * 3 + (size_t)c;
                const uint16_t v = out[c][i] > img->maxval ? (uint16_t)img->maxval : out[c][i];
                if (img->bytes == 1)
                    ((uint8_t *)rgb.data)[k] = (uint8_t)v;
                else
                    ((uint16_t *)rgb.data)[k] = v;
            }
    }
    free(le);
    free(buf);
    img_free(img);
    *img = rgb;
    return 0;
}

static int process_one(const char *in, const out_paths *op, const options *o, const dhpsf_calib *cal,
                       engine *en)
{
    char err[ERRLEN], restored[PATHLEN];
    out_paths op_img = *op;
    img_t img;
    dhpsf_config want = o->cfg;
    dhpsf_grid g;
    dhpsf_framebuf fb;
    dhpsf_sink sink;
    dhpsf_band band;
    frame_bufs b;
    dhpsf_err e;
    size_t npix;
    int c, rc = -1;
    double t0 = tool_now(), t1, t2, t3;

    memset(&b, 0, sizeof b);
    if (img_read_pnm(in, &img, err, sizeof err) != 0) {
        report("%s", err);
        return -1;
    }
    if (o->bayer && demosaic_image(in, &img, o->bayer) != 0)
        goto out;
    if (op->restored && op->restored_add_ext) {
        snprintf(restored, sizeof restored, "%s.%s", op->restored, img.channels == 3 ? "ppm" : "pgm");
        op_img.restored = restored;
    } else if (op->restored) {
        const char *x = ext_of(op->restored);
        if ((img.channels == 3 && strcmp(x, ".pgm") == 0) ||
            (img.channels == 1 && strcmp(x, ".ppm") == 0)) {
            report("%s: input has %d plane%s; name the restored file .%s", op->restored,
                   img.channels, img.channels == 1 ? "" : "s", img.channels == 1 ? "pgm" : "ppm");
            goto out;
        }
    }
    t1 = tool_now();
    want.width = img.width;
    want.planes = img.channels;
    /* Nothing would read the restoration: skip its cost. */
    if (op->restored == NULL && op->ply == NULL)
        want.depth_only = 1;
    if (engine_prepare(en, &want, cal, in, img.height) != 0)
        goto out;
    e = dhpsf_grid_for(en->ctx, img.height, &g);
    if (e != DHPSF_OK) {
        report("%s: %s", in, dhpsf_strerror(e));
        goto out;
    }
    npix = (size_t)img.width * (size_t)img.height;
    b.tiles = calloc((size_t)g.cols * (size_t)g.rows + 1, sizeof *b.tiles);
    if (op->depth || op->depth_png || op->depth_png16 || op->ply)
        b.depth = malloc(npix * sizeof(float));
    if (op->conf || op->ply)
        b.conf = malloc(npix * sizeof(float));
    if (op->sigma || op->ply)
        b.sigma = malloc(npix * sizeof(float));
    for (c = 0; (op->restored || op->ply) && c < img.channels; c++)
        b.restored[c] = malloc(npix * sizeof(float));
    if (b.tiles == NULL || ((op->depth || op->depth_png || op->depth_png16 || op->ply) && !b.depth) ||
        ((op->conf || op->ply) && !b.conf) || ((op->sigma || op->ply) && !b.sigma) || ((op->restored || op->ply) && !b.restored[img.channels - 1])) {
        report("%s: out of memory for the outputs", in);
        goto out;
    }
    memset(&fb, 0, sizeof fb);
    fb.width = img.width;
    fb.height = img.height;
    fb.depth_mm = b.depth;
    fb.depth_stride = (size_t)img.width;
    fb.conf = b.conf;
    fb.conf_stride = (size_t)img.width;
    fb.sigma_mm = b.sigma;
    fb.sigma_stride = (size_t)img.width;
    for (c = 0; c < 3; c++)
        fb.restored[c] = b.restored[c];
    fb.restored_stride = (size_t)img.width;
    fb.tiles = b.tiles;
    fb.tiles_cols = g.cols;
    fb.tiles_rows = g.rows;
    dhpsf_framebuf_sink(&fb, &sink);

    memset(&band, 0, sizeof band);
    band.width = img.width;
    band.rows = img.height;
    band.planes = img.channels;
    band.type = img.bytes == 2 ? DHPSF_SAMPLE_U16 : DHPSF_SAMPLE_U8;
    for (c = 0; c < img.channels; c++)
        band.plane[c] = (const char *)img.data + (size_t)c * (size_t)img.bytes;
    band.pixel_stride = (size_t)img.channels;
    band.row_stride = (size_t)img.width * (size_t)img.channels * (size_t)img.bytes;
    t2 = tool_now();
    e = dhpsf_process_frame(en->ctx, &band, &sink);
    if (e != DHPSF_OK) {
        report("%s: processing failed: %s", in, dhpsf_strerror(e));
        goto out;
    }
    if (fb.overflow) {
        report("%s: internal error: output did not fit the frame buffers", in);
        goto out;
    }
    t3 = tool_now();
    if (write_outputs(&op_img, &img, &fb, &g, cal) != 0)
        goto out;
    if (progress_shown) {
        fputs("\r\033[K", stderr);
        progress_shown = 0;
    }
    print_summary(&op_img, in, img.width, img.height, b.tiles, g.cols * g.rows);
    if (o->verbose)
        fprintf(stderr, PROG ": %s: read %.1f ms, init %.1f ms, process %.1f ms, write %.1f ms\n", in,
                1e3 * (t1 - t0), 1e3 * (t2 - t1), 1e3 * (t3 - t2), 1e3 * (tool_now() - t3));
    rc = 0;
out:
    bufs_free(&b);
    img_free(&img);
    return rc;
}

/* ---------------------------------------------------------------- batch */

/* File name without directory and last extension. */
static void stem_of(const char *path, char *out, size_t cap)
{
    const char *base = strrchr(path, '/');
    const char *dot;
    size_t n;
    base = base ? base + 1 : path;
    dot = strrchr(base, '.');
    n = (dot != NULL && dot != base) ? (size_t)(dot - base) : strlen(base);
    if (n >= cap)
        n = cap - 1;
    memcpy(out, base, n);
    out[n] = '\0';
}

static int check_stems(const options *o)
{
    char a[PATHLEN], b[PATHLEN];
    int i, j;
    for (i = 0; i < o->n_inputs; i++) {
        stem_of(o->inputs[i], a, sizeof a);
        for (j = 0; j < i; j++) {
            stem_of(o->inputs[j], b, sizeof b);
            if (strcmp(a, b) == 0) {
                report("%s and %s would both write %s/%s.*", o->inputs[j], o->inputs[i],
                       o->out_dir, a);
                return -1;
            }
        }
    }
    return 0;
}

/* DIR/<stem><suffix>; -1 when it does not fit. */
static int out_name(char *out, const char *dir, const char *stem, const char *suffix)
{
    char name[PATHLEN];
    int n = snprintf(name, sizeof name, "%s%s", stem, suffix);
    if (n < 0 || (size_t)n >= sizeof name)
        return -1;
    return tool_path_join(out, PATHLEN, dir, name);
}

static int batch_paths(const options *o, const char *in, char p[3][PATHLEN], out_paths *op)
{
    char stem[PATHLEN];
    memset(op, 0, sizeof *op);
    stem_of(in, stem, sizeof stem);
    /* ".restored" leaves room for the ".pgm"/".ppm" process_one appends */
    if (out_name(p[0], o->out_dir, stem, ".depth.pfm") != 0 ||
        out_name(p[1], o->out_dir, stem, ".depth.png") != 0 ||
        out_name(p[2], o->out_dir, stem, ".restored....") != 0)
        return -1;
    p[2][strlen(p[2]) - 4] = '\0';
    op->depth = p[0];
    op->depth_png = p[1];
    if (!o->cfg.depth_only) {
        op->restored = p[2];
        op->restored_add_ext = 1;
    }
    return 0;
}

static int run_batch(const options *o, const dhpsf_calib *cal, engine *en)
{
    char p[3][PATHLEN], err[ERRLEN];
    int i, failed = 0, tty = tool_stderr_is_tty();
    if (with_report(tool_ensure_dir(o->out_dir, err, sizeof err), err) || check_stems(o) != 0)
        return 1;
    for (i = 0; i < o->n_inputs; i++) {
        out_paths op;
        if (tty) {
            fprintf(stderr, "\r\033[K[%d/%d] %s", i + 1, o->n_inputs, o->inputs[i]);
            progress_shown = 1;
        }
        if (batch_paths(o, o->inputs[i], p, &op) != 0) {
            report("%s: output path too long", o->inputs[i]);
            failed = 1;
            continue;
        }
        if (process_one(o->inputs[i], &op, o, cal, en) != 0)
            failed = 1;
    }
    if (progress_shown) {
        fputs("\r\033[K", stderr);
        progress_shown = 0;
    }
    return failed;
}

int main(int argc, char **argv)
{
    options o;
    engine en;
    dhpsf_calib_buf *cb = NULL;
    tool_camera cam;
    char err[ERRLEN];
    int rc = parse_args(argc, argv, &o);

    memset(&en, 0, sizeof en);
    if (rc != 0) {
        free(o.inputs);
        return rc == 1 ? 0 : 2;
    }
    cb = malloc(sizeof *cb);
    en.pool = dhpsf_threads_create(o.threads);
    if (en.pool == NULL) {
        report("cannot start %d worker threads", o.threads ? o.threads : dhpsf_threads_online_cores());
        rc = 1;
    } else if (cb == NULL) {
        report("out of memory");
        rc = 1;
    } else if (with_report(tool_load_calib(o.calib, cb, err, sizeof err), err)) {
        rc = 1;
    } else if (o.camera && with_report(camera_load(o.camera, &cam, err, sizeof err), err)) {
        rc = 1;
    } else if (o.out_dir != NULL || o.n_inputs > 1) {
        if (o.out_dir == NULL) {
            /* Several inputs and nowhere to write: summaries only. */
            out_paths none;
            int i;
            memset(&none, 0, sizeof none);
            for (i = 0; i < o.n_inputs; i++)
                if (process_one(o.inputs[i], &none, &o, &cb->cal, &en) != 0)
                    rc = 1;
        } else {
            rc = run_batch(&o, &cb->cal, &en);
        }
    } else {
        out_paths op;
        memset(&op, 0, sizeof op);
        op.depth = o.depth;
        op.conf = o.conf;
        op.sigma = o.sigma;
        op.restored = o.restored;
        op.grid = o.grid;
        op.tiles = o.tiles;
        op.depth_png = o.depth_png;
        op.depth_png16 = o.depth_png16;
        op.ply = o.ply;
        op.camera = &cam;
        rc = process_one(o.inputs[0], &op, &o, &cb->cal, &en) != 0;
    }
    engine_free(&en);
    free(cb);
    free(o.inputs);
    return rc;
}
