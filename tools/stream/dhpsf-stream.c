/* dhpsf-stream: live depth from a V4L2 or libcamera camera.
 *
 *   dhpsf-stream --device /dev/video0 --calib CAL.txt [--size WxH] [--format FOURCC[,...]]
 *                [--frames N] [--out DIR] [--z16 FILE|-] [options]
 *   dhpsf-stream --libcamera [--camera ID] --calib CAL.txt [options as above]
 *
 * Every frame is processed (depth only); statistics go to stderr once a
 * second and at the end. --z16 writes each frame's depth as width × height
 * little-endian uint16 in units of 0.1 mm (0 = invalid, 65535 = 6553.5 mm or
 * beyond), rows top to bottom, frames back to back with no header (the size
 * is on the first stderr line; docs/v4l2.md). Ctrl-C (SIGINT) or SIGTERM
 * stops after the current frame: exit 0, like reaching --frames; a second
 * one ends the program at once, as any other fatal signal does, with every
 * temporary removed (outfile.h) and no sidecar of a file never completed.
 *
 * Every failure is one line "dhpsf-stream: ..." on stderr: exit 1 for a
 * device or processing failure, 2 for bad usage. */
#include <errno.h>
#include <float.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "dhpsf/capture.h"
#include "dhpsf/dhpsf.h"
#include "dhpsf/threads.h"
#include "dhpsf/pixfmt.h"
#include "camera.h"
#include "imgio.h"
#include "outfile.h"
#include "sidecar.h"
#include "preview.h"
#include "toolutil.h"

#define PROG "dhpsf-stream"
#define ERRLEN 1024
#define PATHLEN 4096
#define MAX_FORMATS 16

typedef struct {
    const char *device, *calib, *out_dir, *z16;
    const char *png16_dir, *intrinsics;
    const char *camera; /* libcamera id or index; NULL = the first */
    int libcamera;
    int width, height;
    uint32_t formats[MAX_FORMATS];
    int n_formats;
    long frames;
    int buffers, timeout_ms, band_rows, quiet, capture_only;
    int threads; /* --threads, 0 = the online cores */
    dhpsf_config cfg; /* only what the user set */
} options;

static volatile sig_atomic_t stop_flag;

static void on_signal(int sig)
{
    if (stop_flag) outfile_fatal_signal(sig); /* the second: no temporary left */
    stop_flag = 1;
}

#define report(...) tool_report(PROG, __VA_ARGS__)

/* A toolutil call's message (in err) as this tool's one error line. */
static int with_report(int rc, const char *err)
{
    if (rc != 0) report("%s", err);
    return rc != 0;
}

static void usage(FILE *f)
{
    fputs("usage: dhpsf-stream --device /dev/videoN --calib CAL.txt [options]\n"
          "       dhpsf-stream --libcamera [--camera ID] --calib CAL.txt [options]\n"
          "  --libcamera             capture through libcamera (default: its first camera)\n"
          "  --camera ID             the libcamera camera: an id as `cam -l` lists it, or an\n"
          "                          index 0, 1, ...; implies --libcamera\n"
          "  --size WxH              wanted frame size (the driver may adjust it; default: current)\n"
          "  --format F[,F...]       pixel formats to try, in order (default: raw grey, raw Bayer,\n"
          "                          then NV12/YUYV/RGB; see --list-formats)\n"
          "  --frames N              stop after N processed frames (default 0: until Ctrl-C)\n"
          "  --out DIR               per frame DIR/frame_NNNNNN.depth.pfm (mm, NaN invalid)\n"
          "                          and DIR/frame_NNNNNN.depth.png (preview)\n"
          "  --z16 FILE|-            raw stream: per frame width*height uint16 little-endian,\n"
          "                          depth in 0.1 mm, 0 = invalid, no header; with a FILE also\n"
          "                          FILE.json (sidecar) and FILE.frames.csv (timestamps)\n"
          "  --depth-png16 DIR       per frame DIR/frame_NNNNNN.png, 16-bit depth in mm, 0 = invalid\n"
          "                          (ROS 16UC1), with DIR/stream.json and DIR/frames.csv\n"
          "  --intrinsics CAM.txt    camera file (focal_mm, pixel_um, principal_px) for the sidecars\n"
          "  --buffers N             capture buffers to ask for (default 4)\n"
          "  --timeout MS            give up when no frame comes for MS ms (default 2000)\n"
          "  --band-rows N           rows converted at a time for formats the core cannot\n"
          "                          read in place (default 32)\n"
          "  --tile N, --q Q, --restore-q R, --conf-min C   processing, as for dhpsf\n"
          "  --threads N             workers, 1..64 (default: the online cores)\n"
          "  --quiet                 no per-second statistics (the summary stays)\n"
          "  --capture-only          capture and convert every frame, no depth (measures the\n"
          "                          capture path; no --out/--z16)\n"
          "  --list-formats          the pixel formats dhpsf converts\n"
          "  --version, --help\n",
          f);
}

#define bad_value(opt, val, want) tool_bad_value(PROG, opt, val, want)

static int parse_size(const char *opt, const char *val, int *w, int *h)
{
    long a, b;
    char buf[64], *x;
    if (strlen(val) >= sizeof buf) return bad_value(opt, val, "WxH");
    strcpy(buf, val);
    x = strchr(buf, 'x');
    if (!x) return bad_value(opt, val, "WxH");
    *x = '\0';
    if (tool_parse_int(buf, 1, 65536, &a) != 0 || tool_parse_int(x + 1, 1, 65536, &b) != 0)
        return bad_value(opt, val, "WxH, 1..65536 each");
    *w = (int)a;
    *h = (int)b;
    return 0;
}

static int parse_formats(const char *opt, const char *val, options *o)
{
    char buf[256], *tok, *save = NULL;
    if (strlen(val) >= sizeof buf) return bad_value(opt, val, "FOURCC[,FOURCC...]");
    strcpy(buf, val);
    o->n_formats = 0;
    for (tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        uint32_t f = dhpsf_pixfmt_fourcc_from_name(tok);
        if (f == 0 || o->n_formats >= MAX_FORMATS)
            return bad_value(opt, val, "fourccs such as GREY, YUYV, RG10, pRAA");
        if (!dhpsf_pixfmt_find(f)) {
            report("%s: '%s' is not a pixel format dhpsf converts (see --list-formats)", opt, tok);
            return -1;
        }
        o->formats[o->n_formats++] = f;
    }
    if (o->n_formats == 0) return bad_value(opt, val, "FOURCC[,FOURCC...]");
    return 0;
}

static void list_formats(void)
{
    const dhpsf_pixfmt_info *f;
    int i;
    for (i = 0; (f = dhpsf_pixfmt_at(i)) != NULL; i++)
        printf("%-5s %s%s\n", f->name, f->desc,
               f->layout == DHPSF_PIXFMT_BAYER ? " (depth from bilinear green)" : "");
}

static int apply_valued(options *o, const char *opt, const char *val)
{
    long v;
    double d;
    if (strcmp(opt, "--device") == 0) o->device = val;
    else if (strcmp(opt, "--camera") == 0) {
        o->camera = val;
        o->libcamera = 1;
    }
    else if (strcmp(opt, "--calib") == 0) o->calib = val;
    else if (strcmp(opt, "--out") == 0) o->out_dir = val;
    else if (strcmp(opt, "--z16") == 0) o->z16 = val;
    else if (strcmp(opt, "--depth-png16") == 0) o->png16_dir = val;
    else if (strcmp(opt, "--intrinsics") == 0) o->intrinsics = val;
    else if (strcmp(opt, "--size") == 0) return parse_size(opt, val, &o->width, &o->height);
    else if (strcmp(opt, "--format") == 0) return parse_formats(opt, val, o);
    else if (strcmp(opt, "--frames") == 0) {
        if (tool_parse_int(val, 0, 2000000000L, &v) != 0) return bad_value(opt, val, "an integer >= 0");
        o->frames = v;
    } else if (strcmp(opt, "--buffers") == 0) {
        if (tool_parse_int(val, 3, 32, &v) != 0) return bad_value(opt, val, "an integer in 3..32");
        o->buffers = (int)v;
    } else if (strcmp(opt, "--timeout") == 0) {
        if (tool_parse_int(val, 1, 3600000L, &v) != 0) return bad_value(opt, val, "milliseconds, 1..3600000");
        o->timeout_ms = (int)v;
    } else if (strcmp(opt, "--band-rows") == 0) {
        if (tool_parse_int(val, 1, 65536, &v) != 0) return bad_value(opt, val, "an integer >= 1");
        o->band_rows = (int)v;
    } else if (strcmp(opt, "--tile") == 0) {
        if (tool_parse_int(val, 32, 1024, &v) != 0 || !tool_is_pow2(v))
            return bad_value(opt, val, "a power of two in 32..1024");
        o->cfg.tile_w = o->cfg.tile_h = (int)v;
    } else if (strcmp(opt, "--q") == 0) {
        if (tool_parse_int(val, 1, 8, &v) != 0) return bad_value(opt, val, "an integer in 1..8");
        o->cfg.q = (int)v;
    } else if (strcmp(opt, "--restore-q") == 0) {
        if (tool_parse_int(val, 2, 8, &v) != 0) return bad_value(opt, val, "an integer in 2..8 dividing --q");
        o->cfg.restore_q = (int)v;
    } else if (strcmp(opt, "--threads") == 0) {
        if (tool_parse_int(val, 1, DHPSF_MAX_WORKERS, &v) != 0) return bad_value(opt, val, "an integer in 1..64");
        o->threads = (int)v;
    } else if (strcmp(opt, "--conf-min") == 0) {
        if (tool_parse_float(val, FLT_MIN, 1e6, &d) != 0) return bad_value(opt, val, "a number in (0, 1e6]");
        o->cfg.conf_min = (float)d;
    } else
        return 1;
    return 0;
}

/* 0 = run, 1 = done (help/version/list printed), 2 = usage error (reported). */
static int parse_args(int argc, char **argv, options *o)
{
    static const char *const valued[] = {"--device", "--calib", "--out",     "--z16",  "--size",
                                         "--format", "--frames", "--buffers", "--timeout", "--band-rows",
                                         "--tile",   "--q",      "--restore-q", "--conf-min", "--camera",
                                         "--depth-png16", "--intrinsics", "--threads"};
    int i;
    memset(o, 0, sizeof *o);
    o->timeout_ms = 2000;
    o->band_rows = 32;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i], *val = NULL, *eq;
        char opt[64];
        size_t k;
        int known = 0, r;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            usage(stdout);
            return 1;
        }
        if (strcmp(a, "--version") == 0) {
            printf("dhpsf-stream %d.%d.%d (%s)\n", DHPSF_VERSION_MAJOR, DHPSF_VERSION_MINOR, DHPSF_VERSION_PATCH,
                   dhpsf_arithmetic());
            return 1;
        }
        if (strcmp(a, "--list-formats") == 0) {
            list_formats();
            return 1;
        }
        if (strcmp(a, "--quiet") == 0) {
            o->quiet = 1;
            continue;
        }
        if (strcmp(a, "--libcamera") == 0) {
            o->libcamera = 1;
            continue;
        }
        if (strcmp(a, "--capture-only") == 0) {
            o->capture_only = 1;
            continue;
        }
        eq = strchr(a, '=');
        if (eq && (size_t)(eq - a) < sizeof opt) {
            memcpy(opt, a, (size_t)(eq - a));
            opt[eq - a] = '\0';
            val = eq + 1;
        } else {
            snprintf(opt, sizeof opt, "%s", a);
        }
        for (k = 0; k < sizeof valued / sizeof valued[0]; k++)
            if (strcmp(opt, valued[k]) == 0) known = 1;
        if (!known) {
            report("unknown option '%s' (see --help)", a);
            return 2;
        }
        if (!val) {
            if (i + 1 >= argc) {
                report("%s needs a value", opt);
                return 2;
            }
            val = argv[++i];
        }
        r = apply_valued(o, opt, val);
        if (r != 0) return 2;
    }
    if (o->libcamera && o->device) {
        report("--device is for V4L2, --libcamera/--camera for libcamera: give one of them");
        return 2;
    }
    if (!o->libcamera && (!o->device || !o->device[0])) {
        report("--device /dev/videoN is required, or --libcamera (see --help)");
        return 2;
    }
    if (!o->calib) {
        report("--calib CAL.txt is required (see --help)");
        return 2;
    }
    if (o->capture_only && (o->out_dir || o->z16 || o->png16_dir)) {
        report("--capture-only makes no depth: drop --out, --z16 and --depth-png16");
        return 2;
    }
    return 0;
}

/* ------------------------------------------------------------ helpers */

static double mono_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static float median_of(float *v, int n)
{
    return n <= 0 ? NAN : (float)tool_median(v, (size_t)n);
}

static void fourcc_str(uint32_t f, char out[5])
{
    const dhpsf_pixfmt_info *p = dhpsf_pixfmt_find(f);
    int i;
    if (p) {
        snprintf(out, 5, "%s", p->name);
        return;
    }
    for (i = 0; i < 4; i++) {
        unsigned char c = (unsigned char)(f >> (8 * i));
        out[i] = c >= 32 && c < 127 ? (char)c : '?';
    }
    out[4] = '\0';
}

/* --capture-only: what dhpsf_capture_process does before the core. */
static dhpsf_err convert_only(const dhpsf_capture_frame *f, int band_rows, float *scratch, int *converted)
{
    dhpsf_pixfmt_image img;
    dhpsf_band band;
    dhpsf_err e = dhpsf_capture_frame_image(f, &img);
    int y;
    *converted = 0;
    if (e != DHPSF_OK || dhpsf_pixfmt_band_direct(&img, 1, 0, img.height, &band) == DHPSF_OK) return e;
    *converted = 1;
    for (y = 0; y < img.height && e == DHPSF_OK; y += band_rows) {
        float *out[3] = {scratch, scratch, scratch};
        e = dhpsf_pixfmt_convert_band(&img, 1, y, img.height - y < band_rows ? img.height - y : band_rows, out,
                                      (size_t)img.width, NULL);
    }
    return e;
}

/* Statistics over a window of frames (a second) and over the whole run. */
typedef struct {
    long frames;
    double lat_sum, lat_max, proc_sum, wait_sum, valid_sum;
    float *medians;
    int n_medians, cap_medians;
} window;

static void window_add(window *w, double lat, double proc, double wait, double valid, float median)
{
    w->frames++;
    w->lat_sum += lat;
    if (lat > w->lat_max) w->lat_max = lat;
    w->proc_sum += proc;
    w->wait_sum += wait;
    w->valid_sum += valid;
    /* the median of the last cap_medians frames' medians */
    if (isfinite(median)) {
        if (w->n_medians < w->cap_medians) w->medians[w->n_medians++] = median;
        else w->medians[w->frames % w->cap_medians] = median;
    }
}

static void window_reset(window *w)
{
    w->frames = 0;
    w->lat_sum = w->lat_max = w->proc_sum = w->wait_sum = w->valid_sum = 0.0;
    w->n_medians = 0;
}

/* "valid X %, median z Y mm" over a window: the share of depth tiles with a
 * depth, and the median of the frames' median depths. */
static void depth_text(char *out, size_t cap, window *w, int capture_only)
{
    if (capture_only) {
        snprintf(out, cap, "no depth (capture only)");
        return;
    }
    if (w->n_medians > 0)
        snprintf(out, cap, "valid %.1f %%, median z %.1f mm", w->frames ? 100.0 * w->valid_sum / w->frames : 0.0,
                 median_of(w->medians, w->n_medians));
    else
        snprintf(out, cap, "valid %.1f %%, median z n/a", w->frames ? 100.0 * w->valid_sum / w->frames : 0.0);
}

/* ---------------------------------------------- sidecars and timestamps */

/* A 16-bit depth output and what describes it: a JSON sidecar and a CSV of
 * the frames' capture timestamps (docs/outputs.md). */
typedef struct {
    const char *format, *data;
    double scale_mm;
    char json[PATHLEN], csv[PATHLEN];
    outfile csvo;
    int csv_open;
    int early;   /* the data is there under its name while the stream runs (a
                    directory, a FIFO): the JSON from the first frame on;
                    else (a file renamed into place at the end) only then */
    int json_written, dropped;
} meta_target;

typedef struct {
    meta_target t[2];
    int n;
    const tool_camera *cam;
    const char *clock;
} stream_meta;

static int meta_add(stream_meta *m, const char *format, const char *data, double scale_mm, int early,
                    const char *json, const char *csv, char *err, size_t errlen)
{
    meta_target *t = &m->t[m->n];
    if (snprintf(t->json, sizeof t->json, "%s", json) >= (int)sizeof t->json ||
        snprintf(t->csv, sizeof t->csv, "%s", csv) >= (int)sizeof t->csv) {
        snprintf(err, errlen, "%s: %s", data, strerror(ENAMETOOLONG));
        return -1;
    }
    t->format = format;
    t->data = data;
    t->scale_mm = scale_mm;
    t->early = early;
    t->json_written = t->dropped = 0;
    if (outfile_open(&t->csvo, t->csv, OUTFILE_NOSYNC, err, errlen) != 0) return -1;
    t->csv_open = 1;
    m->n++;
    fprintf(t->csvo.f, "frame,sequence,timestamp_ns\n");
    return 0;
}

static void meta_frame(stream_meta *m, long index, const dhpsf_capture_frame *f)
{
    int i;
    if (!m->clock) m->clock = (f->flags & DHPSF_FRAME_TS_MONOTONIC) ? "CLOCK_MONOTONIC" : "unknown";
    for (i = 0; i < m->n; i++)
        fprintf(m->t[i].csvo.f, "%ld,%lu,%lld\n", index, (unsigned long)f->sequence, (long long)f->timestamp_ns);
}

/* Every sidecar, with `frames` (-1 while the stream runs: only the early
 * ones). */
static int meta_json(stream_meta *m, const options *o, const dhpsf_capture_info *info, const char *fcc,
                     const dhpsf_config *cfg, const dhpsf_calib *cal, long frames, char *err, size_t errlen)
{
    int i;
    for (i = 0; i < m->n; i++) {
        sidecar_info si;
        if (m->t[i].dropped || (frames < 0 && !m->t[i].early)) continue;
        memset(&si, 0, sizeof si);
        si.tool = PROG;
        si.format = m->t[i].format;
        si.data = m->t[i].data;
        si.frames_file = m->t[i].csv;
        si.width = info->width;
        si.height = info->height;
        si.depth_scale_mm = m->t[i].scale_mm;
        si.device = o->device;
        si.pixel_format = fcc;
        si.clock = m->clock ? m->clock : "unknown";
        si.camera = m->cam;
        si.calib_path = o->calib;
        si.cal = cal;
        si.cfg = cfg;
        si.frames = frames;
        if (sidecar_write(m->t[i].json, &si, err, errlen) != 0) return -1;
        m->t[i].json_written = 1;
    }
    return 0;
}

/* The data of target i failed (and is gone): its timestamps and sidecar go
 * too, nothing may describe a file that is not there. */
static void meta_drop(stream_meta *m, int i)
{
    meta_target *t = &m->t[i];
    if (i < 0 || i >= m->n || t->dropped) return;
    t->dropped = 1;
    if (t->csv_open) outfile_abort(&t->csvo);
    t->csv_open = 0;
    if (t->json_written) unlink(t->json);
    t->json_written = 0;
}

/* The timestamp files: complete (committed) or, with keep == 0, dropped. */
static int meta_close(stream_meta *m, int keep, char *err, size_t errlen)
{
    int i, rc = 0;
    for (i = 0; i < m->n; i++) {
        if (!m->t[i].csv_open) continue;
        m->t[i].csv_open = 0;
        if (!keep) outfile_abort(&m->t[i].csvo);
        else if (outfile_commit(&m->t[i].csvo, err, errlen) != 0) rc = -1;
    }
    return rc;
}

/* ---------------------------------------------------------------- main */

typedef struct {
    dhpsf_capture *cap;
    void *ws;
    float *scratch, *depth, *zsort;
    uint16_t *z16;
    dhpsf_tile *tiles;
    FILE *z16f;  /* z16o.f while the stream is open */
    outfile z16o;
    int z16_meta; /* the z16's index in meta, -1 if none */
    dhpsf_threads *pool;
    window sec, all;
    stream_meta meta;
} resources;

static void release_all(resources *r)
{
    dhpsf_capture_close(r->cap);
    free(r->ws);
    dhpsf_threads_destroy(r->pool);
    free(r->scratch);
    free(r->depth);
    free(r->zsort);
    free(r->z16);
    free(r->tiles);
    free(r->sec.medians);
    free(r->all.medians);
    meta_close(&r->meta, 0, NULL, 0);
    if (r->z16f) outfile_abort(&r->z16o);
    r->z16f = NULL;
}

int main(int argc, char **argv)
{
    options o;
    resources r;
    dhpsf_calib_buf *cb = NULL;
    tool_camera cam;
    dhpsf_capture_config cc;
    const dhpsf_capture_info *info = NULL;
    dhpsf_config cfg;
    dhpsf_ctx *ctx = NULL;
    dhpsf_grid g;
    dhpsf_framebuf fb;
    dhpsf_sink sink;
    struct sigaction sa;
    char err[ERRLEN], fcc[5];
    size_t npix, ws_size, scratch_n;
    double t_start = 0.0, t_sec = 0.0;
    long processed = 0;
    int rc = parse_args(argc, argv, &o), ntiles, exit_code = 1, converted_any = 0;
    dhpsf_err e;

    if (rc != 0) return rc == 1 ? 0 : 2;
    memset(&r, 0, sizeof r);
    r.z16_meta = -1;
    cb = malloc(sizeof *cb);
    if (!cb) {
        report("out of memory");
        return 1;
    }
    if (with_report(tool_load_calib(o.calib, cb, err, sizeof err), err)) goto done;
    if (o.out_dir && with_report(tool_ensure_dir(o.out_dir, err, sizeof err), err)) goto done;
    /* a frame's files are renamed into place when complete; not synced one by one */
    if (o.out_dir || o.png16_dir) outfile_set_default_flags(OUTFILE_NOSYNC);
    if (o.png16_dir && with_report(tool_ensure_dir(o.png16_dir, err, sizeof err), err)) goto done;
    if (o.intrinsics) {
        if (with_report(camera_load(o.intrinsics, &cam, err, sizeof err), err)) goto done;
        r.meta.cam = &cam;
    }

    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    /* A second Ctrl-C kills at once (on_signal); writes restart, poll
     * reports EINTR. */
    sa.sa_flags = SA_RESTART;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    memset(&cc, 0, sizeof cc);
    cc.width = o.width;
    cc.height = o.height;
    cc.formats = o.n_formats ? o.formats : NULL;
    cc.n_formats = o.n_formats;
    cc.buffers = o.buffers;
    cc.cancel = &stop_flag;
    /* libcamera's INFO/WARN lines would drown ours: errors only, unless asked */
    if (o.libcamera && !getenv("LIBCAMERA_LOG_LEVELS")) setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 1);
    e = dhpsf_capture_open(&r.cap, o.libcamera ? DHPSF_CAPTURE_LIBCAMERA : DHPSF_CAPTURE_V4L2,
                           o.libcamera ? o.camera : o.device, &cc, err, sizeof err);
    if (e != DHPSF_OK) {
        report("%s%s", err,
               o.libcamera && e == DHPSF_ERR_ARG ? " (built without libcamera: install libcamera-dev, rebuild)" : "");
        goto done;
    }
    info = dhpsf_capture_get_info(r.cap);
    if (o.libcamera) o.device = info->bus; /* the camera's id, in every message */
    fourcc_str(info->fourcc, fcc);
    fprintf(stderr, PROG ": %s: %s '%s', %s %dx%d, stride %zu, %d buffers%s%s\n", o.device, info->driver,
            info->card, fcc, info->width, info->height, info->stride[0], info->buffers,
            info->multiplanar ? ", multi-planar" : "",
            (o.width && (o.width != info->width || o.height != info->height)) ? " (size adjusted by the driver)"
                                                                               : "");

    /* The context follows the frame the driver gives. */
    cfg = o.cfg;
    cfg.width = info->width;
    cfg.planes = 1;
    cfg.depth_only = 1;
    r.pool = dhpsf_threads_create(o.threads);
    if (!r.pool) {
        report("cannot start %d worker threads", o.threads ? o.threads : dhpsf_threads_online_cores());
        goto done;
    }
    cfg.workers = dhpsf_threads_workers(r.pool);
    e = dhpsf_config_resolve(&cfg, &cb->cal);
    if (e == DHPSF_OK && info->height < cfg.tile_h) e = DHPSF_ERR_FRAME_SIZE;
    if (e == DHPSF_ERR_FRAME_SIZE) {
        report("%s: frame %dx%d is smaller than the %dx%d tile (choose a smaller --tile or a larger --size)",
               o.device, info->width, info->height, cfg.tile_w, cfg.tile_h);
        goto done;
    }
    if (e != DHPSF_OK) {
        report("configuration rejected: %s", dhpsf_strerror(e));
        goto done;
    }
    ws_size = dhpsf_workspace_size(&cfg, &cb->cal);
    if (ws_size == 0 || posix_memalign(&r.ws, DHPSF_WORKSPACE_ALIGN, ws_size) != 0) {
        r.ws = NULL;
        report("cannot allocate the workspace");
        goto done;
    }
    e = dhpsf_init(r.ws, ws_size, &cfg, &cb->cal, &ctx);
    if (e == DHPSF_OK && cfg.workers > 1) e = dhpsf_set_runner(ctx, dhpsf_threads_run, r.pool);
    if (e == DHPSF_OK) e = dhpsf_grid_for(ctx, info->height, &g);
    if (e != DHPSF_OK) {
        report("init failed: %s", dhpsf_strerror(e));
        goto done;
    }
    npix = (size_t)info->width * (size_t)info->height;
    ntiles = g.cols * g.rows;
    scratch_n = dhpsf_capture_scratch_floats(info->fourcc, info->width, 1, o.band_rows);
    r.scratch = malloc((scratch_n ? scratch_n : 1) * sizeof(float));
    r.tiles = calloc((size_t)ntiles + 1, sizeof *r.tiles);
    r.zsort = malloc(((size_t)ntiles + 1) * sizeof(float));
    r.sec.cap_medians = r.all.cap_medians = 4096;
    r.sec.medians = malloc(4096 * sizeof(float));
    r.all.medians = malloc(4096 * sizeof(float));
    if (o.out_dir || o.z16 || o.png16_dir) r.depth = malloc(npix * sizeof(float));
    if (o.z16) r.z16 = malloc(npix * 2);
    if (!r.scratch || !r.tiles || !r.zsort || !r.sec.medians || !r.all.medians ||
        ((o.out_dir || o.z16 || o.png16_dir) && !r.depth) || (o.z16 && !r.z16)) {
        report("out of memory");
        goto done;
    }
    if (o.z16) {
        if (outfile_open(&r.z16o, o.z16, 0, err, sizeof err) != 0) {
            report("%s", err);
            goto done;
        }
        r.z16f = r.z16o.f;
    }
    {
        char json[PATHLEN], csv[PATHLEN];
        int bad = 0;
        if (o.z16 && strcmp(o.z16, "-") != 0) {
            bad = snprintf(json, sizeof json, "%s.json", o.z16) >= (int)sizeof json ||
                  snprintf(csv, sizeof csv, "%s.frames.csv", o.z16) >= (int)sizeof csv;
            r.z16_meta = r.meta.n;
            if (bad || meta_add(&r.meta, "z16", o.z16, 0.1, r.z16o.tmp[0] == '\0', json, csv, err, sizeof err) != 0) {
                report("%s", bad ? "--z16: path too long for its sidecar" : err);
                goto done;
            }
        }
        if (o.png16_dir) {
            bad = tool_path_join(json, sizeof json, o.png16_dir, "stream.json") != 0 ||
                  tool_path_join(csv, sizeof csv, o.png16_dir, "frames.csv") != 0;
            if (bad || meta_add(&r.meta, "png16", o.png16_dir, 1.0, 1, json, csv, err, sizeof err) != 0) {
                report("%s", bad ? "--depth-png16: path too long" : err);
                goto done;
            }
        }
    }
    memset(&fb, 0, sizeof fb);
    fb.width = info->width;
    fb.height = info->height;
    fb.depth_mm = r.depth;
    fb.depth_stride = (size_t)info->width;
    fb.tiles = r.tiles;
    fb.tiles_cols = g.cols;
    fb.tiles_rows = g.rows;
    dhpsf_framebuf_sink(&fb, &sink);

    e = dhpsf_capture_start(r.cap);
    if (e != DHPSF_OK) {
        report("%s", dhpsf_capture_error(r.cap));
        goto done;
    }
    t_start = t_sec = mono_now();
    for (;;) {
        dhpsf_capture_frame f;
        double t0, t1, t2, lat;
        int got, converted = 0, k = 0, i;
        if (o.frames > 0 && processed >= o.frames) break;
        t0 = mono_now();
        got = dhpsf_capture_next(r.cap, &f, o.timeout_ms);
        if (got == DHPSF_CAPTURE_CANCELLED) break;
        if (got == DHPSF_CAPTURE_TIMEOUT) {
            const dhpsf_capture_stats *st = dhpsf_capture_get_stats(r.cap);
            report("%s: no frame within %d ms after %ld frames (%llu corrupt and %llu short frames skipped)",
                   o.device, o.timeout_ms, processed, (unsigned long long)st->skipped_error,
                   (unsigned long long)st->skipped_short);
            goto done;
        }
        if (got != DHPSF_OK) {
            report("%s", dhpsf_capture_error(r.cap));
            goto done;
        }
        t1 = mono_now();
        fb.overflow = 0;
        if (o.capture_only)
            e = convert_only(&f, o.band_rows, r.scratch, &converted);
        else
            e = dhpsf_capture_process(ctx, &f, &sink, o.band_rows, r.scratch, scratch_n, &converted);
        t2 = mono_now();
        if (e == DHPSF_OK && fb.overflow) e = DHPSF_ERR_SIZE;
        if (e != DHPSF_OK) {
            dhpsf_capture_release(r.cap, &f);
            report("frame %u: processing failed: %s", (unsigned)f.sequence, dhpsf_strerror(e));
            goto done;
        }
        converted_any |= converted;
        meta_frame(&r.meta, processed, &f);
        /* Capture-to-depth latency when the driver's clock is ours. */
        lat = (f.flags & DHPSF_FRAME_TS_MONOTONIC) ? t2 - 1e-9 * (double)f.timestamp_ns : t2 - t1;
        if (lat < 0) lat = t2 - t1;
        e = dhpsf_capture_release(r.cap, &f);
        if (e != DHPSF_OK && e != DHPSF_ERR_DEVICE_LOST) {
            report("%s", dhpsf_capture_error(r.cap));
            goto done;
        }
        for (i = 0; i < ntiles && !o.capture_only; i++)
            if (isfinite(r.tiles[i].z_mm)) r.zsort[k++] = r.tiles[i].z_mm;
        {
            float med = median_of(r.zsort, k);
            double valid = ntiles ? (double)k / ntiles : 0.0;
            window_add(&r.sec, lat, t2 - t1, t1 - t0, valid, med);
            window_add(&r.all, lat, t2 - t1, t1 - t0, valid, med);
        }
        if (o.out_dir) {
            char name[64], path[PATHLEN];
            snprintf(name, sizeof name, "frame_%06ld.depth.pfm", processed);
            if (tool_path_join(path, sizeof path, o.out_dir, name) != 0) {
                report("%s/%s: %s", o.out_dir, name, strerror(ENAMETOOLONG));
                goto done;
            }
            if (pfm_write(path, r.depth, info->width, info->height, 1, err, sizeof err) != 0) {
                report("%s", err);
                goto done;
            }
            snprintf(name, sizeof name, "frame_%06ld.depth.png", processed);
            if (tool_path_join(path, sizeof path, o.out_dir, name) != 0) {
                report("%s/%s: %s", o.out_dir, name, strerror(ENAMETOOLONG));
                goto done;
            }
            if (preview_depth_png(path, r.depth, info->width, info->height, cb->cal.z_mm[0],
                                  cb->cal.z_mm[cb->cal.n - 1], err, sizeof err) != 0) {
                report("%s", err);
                goto done;
            }
        }
        if (o.z16) {
            size_t j;
            dhpsf_depth_to_u16(r.depth, npix, 10.0f, r.z16);
            /* little-endian on every host, in place */
            for (j = 0; j < npix; j++) {
                uint16_t v = r.z16[j];
                ((unsigned char *)r.z16)[2 * j] = (unsigned char)(v & 255u);
                ((unsigned char *)r.z16)[2 * j + 1] = (unsigned char)(v >> 8);
            }
            if (fwrite(r.z16, 2, npix, r.z16f) != npix || fflush(r.z16f) != 0) {
                int we = r.z16o.err ? r.z16o.err : EIO;
                /* the file's own error: nothing of it is kept (outfile.h) */
                outfile_abort(&r.z16o);
                r.z16f = NULL;
                if (we == EPIPE) {
                    report("%s: the reader went away; stopping", o.z16);
                    processed++;
                    break;
                }
                report("%s: %s", o.z16, strerror(we));
                meta_drop(&r.meta, r.z16_meta);
                goto done;
            }
        }
        if (o.png16_dir) {
            char name[64], path[PATHLEN];
            snprintf(name, sizeof name, "frame_%06ld.png", processed);
            if (tool_path_join(path, sizeof path, o.png16_dir, name) != 0 ||
                depth_png16_write(path, r.depth, info->width, info->height, err, sizeof err) != 0) {
                report("%s", err);
                goto done;
            }
        }
        /* the sidecars exist from the first frame on (the clock is known then) */
        if (processed == 0 && meta_json(&r.meta, &o, info, fcc, &cfg, &cb->cal, -1, err, sizeof err) != 0) {
            report("%s", err);
            goto done;
        }
        processed++;
        if (!o.quiet && mono_now() - t_sec >= 1.0) {
            const dhpsf_capture_stats *st = dhpsf_capture_get_stats(r.cap);
            double now = mono_now(), span = now - t_sec;
            char dt[96];
            depth_text(dt, sizeof dt, &r.sec, o.capture_only);
            fprintf(stderr,
                    PROG ": %.1f s: %.1f fps, latency %.1f ms (max %.1f), processing %.1f ms, %s, "
                         "skipped %llu, dropped %llu\n",
                    now - t_start, r.sec.frames / span, 1e3 * r.sec.lat_sum / r.sec.frames, 1e3 * r.sec.lat_max,
                    1e3 * r.sec.proc_sum / r.sec.frames, dt,
                    (unsigned long long)(st->skipped_error + st->skipped_short), (unsigned long long)st->dropped);
            window_reset(&r.sec);
            t_sec = now;
        }
    }
    exit_code = 0;
done:
    if (r.cap && processed > 0) {
        const dhpsf_capture_stats *st = dhpsf_capture_get_stats(r.cap);
        double span = mono_now() - t_start;
        long n = r.all.frames;
        char dt[96];
        depth_text(dt, sizeof dt, &r.all, o.capture_only);
        fprintf(stderr,
                PROG ": %ld frames in %.2f s (%.1f fps)%s, latency mean %.1f ms max %.1f ms, processing mean %.1f ms, "
                     "waiting mean %.1f ms, %s, skipped %llu (%llu corrupt, %llu short), "
                     "dropped %llu, retries %llu\n",
                processed, span, span > 0 ? processed / span : 0.0, converted_any ? ", converted" : ", in place",
                n ? 1e3 * r.all.lat_sum / n : 0.0, 1e3 * r.all.lat_max, n ? 1e3 * r.all.proc_sum / n : 0.0,
                n ? 1e3 * r.all.wait_sum / n : 0.0, dt,
                (unsigned long long)(st->skipped_error + st->skipped_short), (unsigned long long)st->skipped_error,
                (unsigned long long)st->skipped_short, (unsigned long long)st->dropped,
                (unsigned long long)(st->retried_eintr + st->retried_eagain));
    }
    /* the frames written are complete ones: kept however the capture ended */
    if (r.z16f) {
        r.z16f = NULL;
        if (outfile_commit(&r.z16o, err, sizeof err) != 0) {
            report("%s", err);
            meta_drop(&r.meta, r.z16_meta);
            exit_code = 1;
        }
    }
    /* the timestamps of the frames written, and the final count */
    if (processed > 0 && r.meta.n > 0) {
        if (meta_close(&r.meta, 1, err, sizeof err) != 0 ||
            meta_json(&r.meta, &o, info, fcc, &cfg, &cb->cal, processed, err, sizeof err) != 0) {
            report("%s", err);
            exit_code = 1;
        }
    }
    release_all(&r);
    free(cb);
    return exit_code;
}
