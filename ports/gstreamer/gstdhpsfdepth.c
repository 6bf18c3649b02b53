/* dhpsfdepth: depth (and the restored image, and confidence) from a
 * double-helix PSF camera's frames, in a GStreamer pipeline.
 *
 * One frame in, one buffer out on each linked source pad, with the input's
 * timestamps, flags and the metadata that does not describe the memory
 * layout. The buffer goes to the core as a pixel-format image
 * (dhpsf_process_image), as dhpsf-stream's frames do, so the depth pad
 * carries the samples dhpsf-stream --z16 writes; the core's rows are
 * written straight into the output buffers as they come (no full-frame
 * float copy, no second pass). */
#include "gstdhpsfdepth.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dhpsf/calib_blob.h"
#include "dhpsf/pixfmt.h"

GST_DEBUG_CATEGORY_STATIC(dhpsf_depth_debug);
#define GST_CAT_DEFAULT dhpsf_depth_debug

/* Rows converted at a time for formats the core cannot read in place. */
#define BAND_ROWS 32
/* Confidence codes per unit of confidence on the conf pad. */
#define CONF_CODES 100.0f
/* σ codes per millimetre on the sigma pad: the integer sink's 0.01 mm
 * (DHPSF_SIGMA_INVALID = 0 where the depth is invalid). */
#define SIGMA_CODES_PER_MM 100.0f

enum {
    PROP_0,
    PROP_CALIBRATION,
    PROP_CONF_MIN,
    PROP_TILE,
    PROP_Q,
    PROP_THREADS,
    PROP_DEPTH_UNIT,
    PROP_WIENER_SNR,
    PROP_WIENER_SIGMA,
    PROP_MEDIAN,
    PROP_MAX_SIGMA
};

#define BAYER_FORMATS "{ rggb, grbg, gbrg, bggr, rggb10le, grbg10le, gbrg10le, bggr10le, " \
    "rggb12le, grbg12le, gbrg12le, bggr12le, rggb16le, grbg16le, gbrg16le, bggr16le }"

static GstStaticPadTemplate sink_template = GST_STATIC_PAD_TEMPLATE(
    "sink", GST_PAD_SINK, GST_PAD_ALWAYS,
    GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE("{ GRAY8, GRAY16_LE, RGB }") "; "
                    "video/x-bayer, format = (string) " BAYER_FORMATS ", width = " GST_VIDEO_SIZE_RANGE
                    ", height = " GST_VIDEO_SIZE_RANGE ", framerate = " GST_VIDEO_FPS_RANGE));

static GstStaticPadTemplate depth_template = GST_STATIC_PAD_TEMPLATE(
    "depth", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE("GRAY16_LE")));

static GstStaticPadTemplate image_template = GST_STATIC_PAD_TEMPLATE(
    "image", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE("{ GRAY8, GRAY16_LE, RGB }")));

static GstStaticPadTemplate conf_template = GST_STATIC_PAD_TEMPLATE(
    "conf", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE("GRAY16_LE")));

static GstStaticPadTemplate sigma_template = GST_STATIC_PAD_TEMPLATE(
    "sigma", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE("GRAY16_LE")));

G_DEFINE_TYPE(GstDhpsfDepth, gst_dhpsf_depth, GST_TYPE_ELEMENT)

GType gst_dhpsf_depth_unit_get_type(void);
#define GST_TYPE_DHPSF_DEPTH_UNIT (gst_dhpsf_depth_unit_get_type())

GType gst_dhpsf_depth_unit_get_type(void)
{
    static gsize id = 0;
    static const GEnumValue values[] = {
        {GST_DHPSF_DEPTH_UNIT_TENTH_MM, "0.1 mm per code (as dhpsf-stream --z16)", "0.1mm"},
        {GST_DHPSF_DEPTH_UNIT_MM, "1 mm per code (ROS 16UC1)", "1mm"},
        {0, NULL, NULL}};
    if (g_once_init_enter(&id)) g_once_init_leave(&id, g_enum_register_static("GstDhpsfDepthUnit", values));
    return (GType)id;
}

/* ------------------------------------------------------------ calibration */

/* The largest calibration file read: the CLI's bound (TOOL_CAL_MAX_BYTES in
 * tools/common/toolutil.h); a 1024-sample RGB table is under 100 KiB. */
#define CAL_MAX_BYTES ((gsize)4 << 20)

static const char *file_kind(mode_t m)
{
    if (S_ISDIR(m)) return "a directory";
    if (S_ISFIFO(m)) return "a FIFO";
    if (S_ISCHR(m)) return "a character device";
    if (S_ISBLK(m)) return "a block device";
    if (S_ISSOCK(m)) return "a socket";
    return "not a file";
}

/* The bytes of the regular file path, at most CAL_MAX_BYTES, NUL-terminated
 * (g_free). NULL with "PATH: reason" in *why (g_free) for anything else: a
 * device such as /dev/zero would never end, a FIFO would block the
 * streaming thread. O_NONBLOCK: opening a FIFO does not wait for a writer. */
static gchar *read_calibration_file(const char *path, gsize *len, gchar **why)
{
    struct stat st;
    gchar *buf = NULL;
    gsize cap, n = 0;
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
    if (fd < 0) {
        *why = g_strdup_printf("%s: %s", path, g_strerror(errno));
        return NULL;
    }
    if (fstat(fd, &st) != 0) {
        *why = g_strdup_printf("%s: %s", path, g_strerror(errno));
        goto fail;
    }
    if (!S_ISREG(st.st_mode)) {
        *why = g_strdup_printf("%s: not a regular file (%s)", path, file_kind(st.st_mode));
        goto fail;
    }
    if ((guint64)st.st_size > CAL_MAX_BYTES) goto too_large;
    /* the size stat gives, and one byte more to see a file that grew */
    cap = (gsize)st.st_size + 1;
    buf = g_malloc(cap + 1);
    for (;;) {
        ssize_t got;
        if (n == cap) {
            if (cap > CAL_MAX_BYTES) goto too_large;
            cap = MIN(cap * 2, CAL_MAX_BYTES + 1);
            buf = g_realloc(buf, cap + 1);
        }
        got = read(fd, buf + n, cap - n);
        if (got < 0 && errno == EINTR) continue;
        if (got < 0) {
            *why = g_strdup_printf("%s: read error: %s", path, g_strerror(errno));
            goto fail;
        }
        if (got == 0) break;
        n += (gsize)got;
    }
    if (n > CAL_MAX_BYTES) goto too_large;
    close(fd);
    buf[n] = '\0';
    *len = n;
    return buf;
too_large:
    *why = g_strdup_printf("%s: larger than %" G_GSIZE_FORMAT " bytes", path, CAL_MAX_BYTES);
fail:
    g_free(buf);
    close(fd);
    return NULL;
}

/* Loads the calibration property (a file's path, or the text itself when it
 * starts like a calibration) into self->cb. FALSE with an element error
 * naming the cause. */
static gboolean load_calibration(GstDhpsfDepth *self)
{
    gchar *spec, *bytes = NULL, *why = NULL;
    gsize len = 0;
    dhpsf_err e;
    int line = 0;
    const char *magic = "dhpsf-calibration";

    GST_OBJECT_LOCK(self);
    spec = g_strdup(self->set.calibration);
    GST_OBJECT_UNLOCK(self);
    if (!spec || !*spec) {
        GST_ELEMENT_ERROR(self, RESOURCE, NOT_FOUND, ("No calibration: set calibration=FILE (text or blob)"),
                          ("the calibration property is required; dhpsf-calib writes one"));
        g_free(spec);
        return FALSE;
    }
    if (self->cal_loaded_from && strcmp(self->cal_loaded_from, spec) == 0) {
        g_free(spec);
        return TRUE;
    }
    if (strncmp(spec, magic, strlen(magic)) == 0) {
        bytes = g_strdup(spec);
        len = strlen(bytes);
    } else if ((bytes = read_calibration_file(spec, &len, &why)) == NULL) {
        GST_ELEMENT_ERROR(self, RESOURCE, OPEN_READ, ("Cannot read the calibration: %s", why),
                          ("calibration=%s", spec));
        g_free(why);
        g_free(spec);
        return FALSE;
    }
    if (!self->cb) self->cb = g_malloc(sizeof *self->cb);
    e = dhpsf_calib_load(bytes, len, self->cb, &line);
    if (e != DHPSF_OK) {
        if (line > 0)
            GST_ELEMENT_ERROR(self, RESOURCE, READ, ("Bad calibration %s:%d: %s", spec, line, dhpsf_strerror(e)),
                              (NULL));
        else
            GST_ELEMENT_ERROR(self, RESOURCE, READ, ("Bad calibration %s: %s", spec, dhpsf_strerror(e)), (NULL));
        g_free(bytes);
        g_free(spec);
        g_free(self->cal_loaded_from);
        self->cal_loaded_from = NULL;
        return FALSE;
    }
    g_free(bytes); /* cb holds a copy of the tables */
    g_free(self->cal_loaded_from);
    self->cal_loaded_from = spec;
    self->ctx = NULL; /* the context references the old tables */
    return TRUE;
}

/* ---------------------------------------------------------------- engine */

/* the runner outlives contexts (threads are not restarted per caps change) */
static void free_pool(GstDhpsfDepth *self)
{
    dhpsf_threads_destroy(self->pool);
    self->pool = NULL;
    self->pool_asked = -1;
    self->ctx = NULL;
}

static void free_engine(GstDhpsfDepth *self)
{
    free(self->ws);
    self->ws = NULL;
    self->ws_size = 0;
    self->ctx = NULL;
    g_free(self->scratch);
    self->scratch = NULL;
    self->scratch_n = 0;
}

/* A context for this frame size and these outputs, made anew only when
 * something it depends on changed. FALSE with an element error. */
static gboolean ensure_engine(GstDhpsfDepth *self, gboolean want_image)
{
    dhpsf_config cfg;
    dhpsf_err e;
    gboolean changed;
    gsize size;
    int planes, threads;

    GST_OBJECT_LOCK(self);
    changed = self->settings_changed;
    self->settings_changed = FALSE;
    memset(&cfg, 0, sizeof cfg);
    cfg.conf_min = self->set.conf_min;
    cfg.tile_w = cfg.tile_h = self->set.tile;
    cfg.q = self->set.q;
    cfg.median = self->set.median;
    cfg.wiener_snr = self->set.wiener_snr;
    cfg.wiener_sigma = self->set.wiener_sigma;
    cfg.max_sigma_mm = self->set.max_sigma;
    threads = self->set.threads;
    self->codes_per_mm = (gint)self->set.depth_unit;
    GST_OBJECT_UNLOCK(self);

    if (changed || !self->cal_loaded_from)
        if (!load_calibration(self)) return FALSE;
    /* Depth is the depth plane's (green for colour) either way; restoring
     * colour needs all three planes. */
    planes = want_image && (self->bayer || self->fourcc == DHPSF_PIX_RGB24) ? 3 : 1;
    cfg.width = self->width;
    cfg.planes = planes;
    cfg.depth_only = want_image ? 0 : 1;
    /* the pthread runner of dhpsf/threads.h; 1 thread: none, the streaming thread works alone */
    if (threads != self->pool_asked) {
        dhpsf_threads_destroy(self->pool);
        self->pool = NULL;
        self->ctx = NULL;
        self->pool_asked = threads;
        if (threads != 1 && (self->pool = dhpsf_threads_create(threads)) == NULL) {
            GST_ELEMENT_ERROR(self, RESOURCE, FAILED, ("Cannot start %d worker threads",
                                                       threads ? threads : dhpsf_threads_online_cores()),
                              (NULL));
            return FALSE;
        }
    }
    cfg.workers = self->pool ? dhpsf_threads_workers(self->pool) : 1;
    if (self->ctx && memcmp(&cfg, &self->cfg_asked, sizeof cfg) == 0) return TRUE;

    free_engine(self);
    self->cfg_asked = cfg;
    e = dhpsf_config_resolve(&cfg, &self->cb->cal);
    if (e == DHPSF_OK && self->height < cfg.tile_h) e = DHPSF_ERR_FRAME_SIZE;
    if (e == DHPSF_ERR_FRAME_SIZE) {
        GST_ELEMENT_ERROR(self, STREAM, FORMAT,
                          ("Frame %dx%d is smaller than the %dx%d tile", self->width, self->height, cfg.tile_w,
                           cfg.tile_h),
                          ("choose a smaller tile property or a larger frame"));
        return FALSE;
    }
    if (e == DHPSF_OK && want_image && cfg.q < 2) e = DHPSF_ERR_ARG;
    if (e != DHPSF_OK) {
        GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("Configuration rejected: %s", dhpsf_strerror(e)),
                          ("tile=%d q=%d median=%d conf-min=%g max-sigma=%g wiener-snr=%g wiener-sigma=%g%s", cfg.tile_w,
                           cfg.q, cfg.median, cfg.conf_min, cfg.max_sigma_mm, cfg.wiener_snr, cfg.wiener_sigma,
                           want_image && cfg.q < 2 ? " (the image pad needs q >= 2)" : ""));
        return FALSE;
    }
    size = dhpsf_workspace_size(&cfg, &self->cb->cal);
    if (size == 0 || posix_memalign(&self->ws, DHPSF_WORKSPACE_ALIGN, size) != 0) {
        self->ws = NULL;
        GST_ELEMENT_ERROR(self, RESOURCE, NO_SPACE_LEFT, ("Cannot allocate the %zu-byte workspace", size), (NULL));
        return FALSE;
    }
    self->ws_size = size;
    e = dhpsf_init(self->ws, size, &cfg, &self->cb->cal, &self->ctx);
    if (e == DHPSF_OK && cfg.workers > 1) e = dhpsf_set_runner(self->ctx, dhpsf_threads_run, self->pool);
    if (e != DHPSF_OK) {
        self->ctx = NULL;
        GST_ELEMENT_ERROR(self, LIBRARY, INIT, ("Initialisation failed: %s", dhpsf_strerror(e)), (NULL));
        return FALSE;
    }
    /* bytes, in floats: g_new's memory is aligned for them */
    self->scratch_n = dhpsf_image_scratch_bytes(self->fourcc, self->width, planes, BAND_ROWS);
    self->scratch = g_new(float, self->scratch_n / sizeof(float) + 1);
    GST_INFO_OBJECT(self, "%dx%d, %d plane(s)%s, tile %dx%d, q %d, %d worker(s): %zu bytes of workspace",
                    self->width, self->height, planes, cfg.depth_only ? ", depth only" : "", cfg.tile_w, cfg.tile_h,
                    cfg.q, cfg.workers, size);
    return TRUE;
}

/* ------------------------------------------------------------------ caps */

typedef struct {
    const char *name;
    guint32 fourcc;
    int bytes;
} bayer_name;

static const bayer_name bayer_names[] = {
    {"rggb", DHPSF_PIX_SRGGB8, 1},      {"grbg", DHPSF_PIX_SGRBG8, 1},      {"gbrg", DHPSF_PIX_SGBRG8, 1},
    {"bggr", DHPSF_PIX_SBGGR8, 1},      {"rggb10le", DHPSF_PIX_SRGGB10, 2}, {"grbg10le", DHPSF_PIX_SGRBG10, 2},
    {"gbrg10le", DHPSF_PIX_SGBRG10, 2}, {"bggr10le", DHPSF_PIX_SBGGR10, 2}, {"rggb12le", DHPSF_PIX_SRGGB12, 2},
    {"grbg12le", DHPSF_PIX_SGRBG12, 2}, {"gbrg12le", DHPSF_PIX_SGBRG12, 2}, {"bggr12le", DHPSF_PIX_SBGGR12, 2},
    {"rggb16le", DHPSF_PIX_SRGGB16, 2}, {"grbg16le", DHPSF_PIX_SGRBG16, 2}, {"gbrg16le", DHPSF_PIX_SGBRG16, 2},
    {"bggr16le", DHPSF_PIX_SBGGR16, 2}};

/* Output caps: the input's size, rate and aspect in another format. */
static GstCaps *output_caps(GstDhpsfDepth *self, GstVideoFormat format, GstVideoInfo *info)
{
    const GstStructure *s = gst_caps_get_structure(self->in_caps, 0);
    gint fn = 0, fd = 1, pn = 1, pd = 1;
    gst_structure_get_fraction(s, "framerate", &fn, &fd);
    gst_structure_get_fraction(s, "pixel-aspect-ratio", &pn, &pd);
    gst_video_info_set_format(info, format, (guint)self->width, (guint)self->height);
    info->fps_n = fn;
    info->fps_d = fd;
    info->par_n = pn;
    info->par_d = pd;
    return gst_video_info_to_caps(info);
}

static gboolean set_caps(GstDhpsfDepth *self, GstCaps *caps)
{
    const GstStructure *s = gst_caps_get_structure(caps, 0);
    GstVideoFormat image_format;
    GstCaps *out;
    gboolean ok = TRUE;
    gint w = 0, h = 0;
    size_t i;

    self->bayer = gst_structure_has_name(s, "video/x-bayer");
    if (self->bayer) {
        const char *f = gst_structure_get_string(s, "format");
        int bytes = 0;
        self->fourcc = 0;
        for (i = 0; f && i < G_N_ELEMENTS(bayer_names); i++)
            if (strcmp(f, bayer_names[i].name) == 0) {
                self->fourcc = bayer_names[i].fourcc;
                bytes = bayer_names[i].bytes;
            }
        if (!self->fourcc || !gst_structure_get_int(s, "width", &w) || !gst_structure_get_int(s, "height", &h) ||
            w < 1 || h < 1) {
            GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("Bad Bayer caps"), ("%" GST_PTR_FORMAT, caps));
            return FALSE;
        }
        /* GStreamer's Bayer elements pad rows to 4 bytes */
        self->in_stride = GST_ROUND_UP_4((gsize)w * (gsize)bytes);
        image_format = GST_VIDEO_FORMAT_RGB;
    } else {
        if (!gst_video_info_from_caps(&self->in_info, caps)) {
            GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("Bad video caps"), ("%" GST_PTR_FORMAT, caps));
            return FALSE;
        }
        image_format = GST_VIDEO_INFO_FORMAT(&self->in_info);
        switch (image_format) {
        case GST_VIDEO_FORMAT_GRAY8: self->fourcc = DHPSF_PIX_GREY; break;
        case GST_VIDEO_FORMAT_GRAY16_LE: self->fourcc = DHPSF_PIX_Y16; break;
        case GST_VIDEO_FORMAT_RGB: self->fourcc = DHPSF_PIX_RGB24; break;
        default:
            GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("Unsupported format"), ("%" GST_PTR_FORMAT, caps));
            return FALSE;
        }
        w = GST_VIDEO_INFO_WIDTH(&self->in_info);
        h = GST_VIDEO_INFO_HEIGHT(&self->in_info);
    }
    if (w != self->width || h != self->height) free_engine(self);
    self->ctx = NULL;
    self->width = w;
    self->height = h;
    gst_caps_replace(&self->in_caps, caps);

    /* A frame smaller than a tile fails now, with the cause, not per frame. */
    if (!ensure_engine(self, FALSE)) return FALSE;

    out = output_caps(self, GST_VIDEO_FORMAT_GRAY16_LE, &self->depth_info);
    ok = gst_pad_push_event(self->depthpad, gst_event_new_caps(out)) || !gst_pad_is_linked(self->depthpad);
    gst_caps_unref(out);
    out = output_caps(self, image_format, &self->image_info);
    gst_pad_push_event(self->imagepad, gst_event_new_caps(out));
    gst_caps_unref(out);
    out = output_caps(self, GST_VIDEO_FORMAT_GRAY16_LE, &self->depth_info);
    gst_pad_push_event(self->confpad, gst_event_new_caps(out));
    gst_pad_push_event(self->sigmapad, gst_event_new_caps(out));
    gst_caps_unref(out);
    return ok;
}

/* --------------------------------------------------------------- buffers */

/* Copies timestamps, flags and the metadata that stays true of an image of
 * the same size in another format (not GstVideoMeta, which describes the
 * input's memory, nor metas tied to its memory or colour). */
static gboolean copy_meta(GstBuffer *in, GstMeta **meta, gpointer user)
{
    GstBuffer *out = user;
    const GstMetaInfo *info = (*meta)->info;
    const gchar *const *tags = gst_meta_api_type_get_tags(info->api);
    GstMetaTransformCopy copy = {FALSE, 0, (gsize)-1};
    gboolean keep = TRUE;
    if (info->api == GST_VIDEO_META_API_TYPE || !info->transform_func) return TRUE;
    for (; tags && *tags && keep; tags++)
        keep = strcmp(*tags, GST_META_TAG_VIDEO_STR) == 0 || strcmp(*tags, GST_META_TAG_VIDEO_SIZE_STR) == 0 ||
               strcmp(*tags, GST_META_TAG_VIDEO_ORIENTATION_STR) == 0;
    if (keep) info->transform_func(out, *meta, in, _gst_meta_transform_copy, &copy);
    return TRUE;
}

static GstBuffer *new_output(GstBuffer *in, const GstVideoInfo *info, GstVideoFrame *frame)
{
    GstBuffer *out = gst_buffer_new_allocate(NULL, GST_VIDEO_INFO_SIZE(info), NULL);
    gst_buffer_copy_into(out, in, GST_BUFFER_COPY_FLAGS | GST_BUFFER_COPY_TIMESTAMPS, 0, (gsize)-1);
    gst_buffer_foreach_meta(in, copy_meta, out);
    if (!gst_video_frame_map(frame, info, out, GST_MAP_WRITE)) {
        gst_buffer_unref(out);
        return NULL;
    }
    return out;
}

/* The core's rows, written into the mapped output frames as they come. */
typedef struct {
    GstDhpsfDepth *self;
    GstVideoFrame *depth, *image, *conf, *sigma;  /* NULL: not wanted */
    int bad;                             /* a row the frames cannot hold */
} row_writer;

static guint16 *frame_row16(GstVideoFrame *f, int y)
{
    return (guint16 *)(void *)((guint8 *)GST_VIDEO_FRAME_PLANE_DATA(f, 0) + (gsize)y * GST_VIDEO_FRAME_PLANE_STRIDE(f, 0));
}

static void write_row(void *user, dhpsf_row_kind kind, int plane, int y, const float *v, int width)
{
    row_writer *rw = (row_writer *)user;
    GstVideoFrame *f = kind == DHPSF_ROW_DEPTH ? rw->depth : kind == DHPSF_ROW_CONF ? rw->conf
                     : kind == DHPSF_ROW_SIGMA ? rw->sigma : kind == DHPSF_ROW_RESTORED ? rw->image : NULL;
    int x;
    if (!f) return;
    if (y < 0 || y >= GST_VIDEO_FRAME_HEIGHT(f) || width != GST_VIDEO_FRAME_WIDTH(f)) { rw->bad = 1; return; }
    if (kind == DHPSF_ROW_DEPTH) {
        guint16 *row = frame_row16(f, y);
        dhpsf_depth_to_u16(v, (size_t)width, (float)rw->self->codes_per_mm, row);
        for (x = 0; x < width; x++) row[x] = GUINT16_TO_LE(row[x]);
    } else if (kind == DHPSF_ROW_SIGMA) {
        /* the depth pad's rounding rule (0 invalid, 1 for a valid σ that
         * would round to 0, saturating) at 0.01 mm a code: the integer
         * sink's sigma_cmm */
        guint16 *row = frame_row16(f, y);
        dhpsf_depth_to_u16(v, (size_t)width, SIGMA_CODES_PER_MM, row);
        for (x = 0; x < width; x++) row[x] = GUINT16_TO_LE(row[x]);
    } else if (kind == DHPSF_ROW_CONF) {
        guint16 *row = frame_row16(f, y);
        for (x = 0; x < width; x++) {
            float c = v[x] * CONF_CODES + 0.5f;
            row[x] = GUINT16_TO_LE(!(c > 0.0f) ? 0 : c >= 65535.0f ? 65535 : (guint16)c);
        }
    } else {
        /* the restored planes (input units) in the image pad's format, rounded as
         * dhpsf --restored rounds (lrintf: halves to even), so the image pad
         * and the CLI's PGM agree sample for sample */
        const int planes = rw->self->cfg_asked.planes;
        const float maxv = GST_VIDEO_FRAME_FORMAT(f) == GST_VIDEO_FORMAT_GRAY16_LE ? 65535.0f : 255.0f;
        guint8 *row = (guint8 *)GST_VIDEO_FRAME_PLANE_DATA(f, 0) + (gsize)y * GST_VIDEO_FRAME_PLANE_STRIDE(f, 0);
        if (plane < 0 || plane >= planes) { rw->bad = 1; return; }
        for (x = 0; x < width; x++) {
            unsigned q = !(v[x] > 0.0f) ? 0u : v[x] >= maxv ? (unsigned)maxv : (unsigned)lrintf(v[x]);
            if (maxv > 255.0f) {
                row[2 * x] = (guint8)(q & 255u);
                row[2 * x + 1] = (guint8)(q >> 8);
            } else {
                row[(gsize)x * (gsize)planes + (gsize)plane] = (guint8)q;
            }
        }
    }
}

/* Pushes a caps event first when the pad has none yet (a pad linked late). */
static GstFlowReturn push_out(GstDhpsfDepth *self, GstPad *pad, const GstVideoInfo *info, GstBuffer *buf)
{
    GstFlowReturn ret;
    if (!gst_pad_has_current_caps(pad)) {
        GstCaps *caps = gst_video_info_to_caps(info);
        gst_pad_push_event(pad, gst_event_new_caps(caps));
        gst_caps_unref(caps);
        if (self->have_segment) gst_pad_push_event(pad, gst_event_new_segment(&self->segment));
    }
    ret = gst_pad_push(pad, buf);
    return gst_flow_combiner_update_pad_flow(self->flow, pad, ret);
}

static GstFlowReturn chain(GstPad *pad, GstObject *parent, GstBuffer *in)
{
    GstDhpsfDepth *self = GST_DHPSF_DEPTH(parent);
    gboolean want_image = gst_pad_is_linked(self->imagepad), want_conf = gst_pad_is_linked(self->confpad);
    gboolean want_sigma = gst_pad_is_linked(self->sigmapad);
    GstVideoFrame inframe, of_depth, of_image, of_conf, of_sigma;
    GstMapInfo map;
    gboolean mapped_frame = FALSE, mapped_buf = FALSE;
    GstBuffer *out_depth = NULL, *out_image = NULL, *out_conf = NULL, *out_sigma = NULL;
    dhpsf_pixfmt_image img;
    row_writer rw;
    dhpsf_sink sink;
    dhpsf_err e;
    GstFlowReturn ret = GST_FLOW_OK;
    (void)pad;

    if (!self->in_caps) {
        if (!self->failed_caps) GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("A buffer before any caps"), (NULL));
        gst_buffer_unref(in);
        return GST_FLOW_NOT_NEGOTIATED;
    }
    if (!ensure_engine(self, want_image)) {
        gst_buffer_unref(in);
        return GST_FLOW_ERROR;
    }
    memset(&img, 0, sizeof img);
    img.fourcc = self->fourcc;
    img.width = self->width;
    img.height = self->height;
    if (self->bayer) {
        GstVideoMeta *vm = gst_buffer_get_video_meta(in);
        if (!gst_buffer_map(in, &map, GST_MAP_READ)) goto map_failed;
        mapped_buf = TRUE;
        gsize off = vm ? vm->offset[0] : 0, size = map.size - MIN(off, map.size);
        img.data = map.data + off;
        /* Bayer caps carry no stride: a meta's, else what the size says when
         * it is whole rows of more than the default (v4l2src on a padded
         * sensor), else GStreamer's 4-byte-aligned rows */
        if (vm && vm->stride[0] > 0) img.stride = (size_t)vm->stride[0];
        else if (size % (gsize)self->height == 0 && size / (gsize)self->height > self->in_stride)
            img.stride = size / (gsize)self->height;
        else img.stride = self->in_stride;
        img.size = size;
    } else {
        if (!gst_video_frame_map(&inframe, &self->in_info, in, GST_MAP_READ)) goto map_failed;
        mapped_frame = TRUE;
        img.data = GST_VIDEO_FRAME_PLANE_DATA(&inframe, 0);
        img.stride = (size_t)GST_VIDEO_FRAME_PLANE_STRIDE(&inframe, 0);
        img.size = gst_buffer_get_size(in) - GST_VIDEO_FRAME_PLANE_OFFSET(&inframe, 0);
    }
    memset(&rw, 0, sizeof rw);
    rw.self = self;
    if (!(out_depth = new_output(in, &self->depth_info, &of_depth))) goto alloc_failed;
    rw.depth = &of_depth;
    if (want_image) {
        if (!(out_image = new_output(in, &self->image_info, &of_image))) goto alloc_failed;
        rw.image = &of_image;
    }
    if (want_conf) {
        if (!(out_conf = new_output(in, &self->depth_info, &of_conf))) goto alloc_failed;
        rw.conf = &of_conf;
    }
    if (want_sigma) {
        if (!(out_sigma = new_output(in, &self->depth_info, &of_sigma))) goto alloc_failed;
        rw.sigma = &of_sigma;
    }
    memset(&sink, 0, sizeof sink);
    sink.row = write_row;
    sink.user = &rw;
    e = dhpsf_process_image(self->ctx, &img, &sink, BAND_ROWS, self->scratch, self->scratch_n);
    if (e == DHPSF_OK && rw.bad) e = DHPSF_ERR_SIZE;
    if (mapped_frame) gst_video_frame_unmap(&inframe);
    if (mapped_buf) gst_buffer_unmap(in, &map);
    mapped_frame = mapped_buf = FALSE;
    gst_video_frame_unmap(&of_depth);
    if (out_image) gst_video_frame_unmap(&of_image);
    if (out_conf) gst_video_frame_unmap(&of_conf);
    if (out_sigma) gst_video_frame_unmap(&of_sigma);
    if (e != DHPSF_OK) {
        GST_ELEMENT_ERROR(self, STREAM, DECODE, ("Processing failed: %s", dhpsf_strerror(e)),
                          ("frame %dx%d, stride %zu, %zu bytes", self->width, self->height, img.stride, img.size));
        gst_buffer_unref(out_depth);
        if (out_image) gst_buffer_unref(out_image);
        if (out_conf) gst_buffer_unref(out_conf);
        if (out_sigma) gst_buffer_unref(out_sigma);
        gst_buffer_unref(in);
        return GST_FLOW_ERROR;
    }
    ret = push_out(self, self->depthpad, &self->depth_info, out_depth);
    if (out_image) ret = push_out(self, self->imagepad, &self->image_info, out_image);
    if (out_conf) ret = push_out(self, self->confpad, &self->depth_info, out_conf);
    if (out_sigma) ret = push_out(self, self->sigmapad, &self->depth_info, out_sigma);
    gst_buffer_unref(in);
    return ret;

map_failed:
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("Cannot map the input buffer"), (NULL));
    gst_buffer_unref(in);
    return GST_FLOW_ERROR;
alloc_failed:
    GST_ELEMENT_ERROR(self, RESOURCE, NO_SPACE_LEFT, ("Cannot allocate an output buffer"), (NULL));
    if (out_depth) { gst_video_frame_unmap(&of_depth); gst_buffer_unref(out_depth); }
    if (out_image) { gst_video_frame_unmap(&of_image); gst_buffer_unref(out_image); }
    if (out_conf) { gst_video_frame_unmap(&of_conf); gst_buffer_unref(out_conf); }
    if (mapped_frame) gst_video_frame_unmap(&inframe);
    if (mapped_buf) gst_buffer_unmap(in, &map);
    gst_buffer_unref(in);
    return GST_FLOW_ERROR;
}

/* ---------------------------------------------------------------- events */

static gboolean sink_event(GstPad *pad, GstObject *parent, GstEvent *event)
{
    GstDhpsfDepth *self = GST_DHPSF_DEPTH(parent);
    switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS: {
        GstCaps *caps;
        gboolean ok;
        gst_event_parse_caps(event, &caps);
        /* a refused caps event comes back with every buffer: one error is enough */
        if (self->failed_caps && gst_caps_is_equal(caps, self->failed_caps)) {
            ok = FALSE;
        } else {
            ok = set_caps(self, caps);
            gst_caps_replace(&self->failed_caps, ok ? NULL : caps);
        }
        if (!ok) gst_caps_replace(&self->in_caps, NULL);
        gst_event_unref(event);
        return ok;
    }
    case GST_EVENT_SEGMENT:
        gst_event_copy_segment(event, &self->segment);
        self->have_segment = TRUE;
        break;
    case GST_EVENT_STREAM_START: {
        /* each source pad is a stream of its own */
        const gchar *id = NULL;
        guint group = 0;
        gboolean has_group = gst_event_parse_group_id(event, &group);
        GstPad *pads[4] = {self->depthpad, self->imagepad, self->confpad, self->sigmapad};
        int i;
        gst_event_parse_stream_start(event, &id);
        for (i = 0; i < 4; i++) {
            /* what gst_pad_create_stream_id makes, without its search for upstream's event */
            gchar *sid = g_strdup_printf("%s/%s", id ? id : "dhpsfdepth", GST_PAD_NAME(pads[i]));
            GstEvent *ev = gst_event_new_stream_start(sid);
            if (has_group) gst_event_set_group_id(ev, group);
            gst_pad_push_event(pads[i], ev);
            g_free(sid);
        }
        gst_event_unref(event);
        return TRUE;
    }
    case GST_EVENT_FLUSH_STOP:
        gst_flow_combiner_reset(self->flow);
        break;
    default: break;
    }
    return gst_pad_event_default(pad, parent, event);
}

static gboolean sink_query(GstPad *pad, GstObject *parent, GstQuery *query)
{
    if (GST_QUERY_TYPE(query) == GST_QUERY_CAPS) {
        GstCaps *filter, *tmpl = gst_pad_get_pad_template_caps(pad), *res;
        gst_query_parse_caps(query, &filter);
        res = filter ? gst_caps_intersect_full(filter, tmpl, GST_CAPS_INTERSECT_FIRST) : gst_caps_ref(tmpl);
        gst_query_set_caps_result(query, res);
        gst_caps_unref(res);
        gst_caps_unref(tmpl);
        return TRUE;
    }
    if (GST_QUERY_TYPE(query) == GST_QUERY_ALLOCATION) {
        /* any stride: a GstVideoMeta on the input is honoured */
        gst_query_add_allocation_meta(query, GST_VIDEO_META_API_TYPE, NULL);
        return TRUE;
    }
    return gst_pad_query_default(pad, parent, query);
}

/* ------------------------------------------------------------ properties */

static void set_property(GObject *obj, guint id, const GValue *v, GParamSpec *ps)
{
    GstDhpsfDepth *self = GST_DHPSF_DEPTH(obj);
    GST_OBJECT_LOCK(self);
    switch (id) {
    case PROP_CALIBRATION:
        g_free(self->set.calibration);
        self->set.calibration = g_value_dup_string(v);
        break;
    case PROP_CONF_MIN: self->set.conf_min = g_value_get_float(v); break;
    case PROP_TILE: self->set.tile = g_value_get_int(v); break;
    case PROP_Q: self->set.q = g_value_get_int(v); break;
    case PROP_THREADS: self->set.threads = g_value_get_int(v); break;
    case PROP_DEPTH_UNIT: self->set.depth_unit = (GstDhpsfDepthUnit)g_value_get_enum(v); break;
    case PROP_WIENER_SNR: self->set.wiener_snr = g_value_get_float(v); break;
    case PROP_WIENER_SIGMA: self->set.wiener_sigma = g_value_get_float(v); break;
    case PROP_MEDIAN: self->set.median = g_value_get_int(v); break;
    case PROP_MAX_SIGMA: self->set.max_sigma = g_value_get_float(v); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(obj, id, ps); break;
    }
    self->settings_changed = TRUE;
    GST_OBJECT_UNLOCK(self);
}

static void get_property(GObject *obj, guint id, GValue *v, GParamSpec *ps)
{
    GstDhpsfDepth *self = GST_DHPSF_DEPTH(obj);
    GST_OBJECT_LOCK(self);
    switch (id) {
    case PROP_CALIBRATION: g_value_set_string(v, self->set.calibration); break;
    case PROP_CONF_MIN: g_value_set_float(v, self->set.conf_min); break;
    case PROP_TILE: g_value_set_int(v, self->set.tile); break;
    case PROP_Q: g_value_set_int(v, self->set.q); break;
    case PROP_THREADS: g_value_set_int(v, self->set.threads); break;
    case PROP_DEPTH_UNIT: g_value_set_enum(v, (gint)self->set.depth_unit); break;
    case PROP_WIENER_SNR: g_value_set_float(v, self->set.wiener_snr); break;
    case PROP_WIENER_SIGMA: g_value_set_float(v, self->set.wiener_sigma); break;
    case PROP_MEDIAN: g_value_set_int(v, self->set.median); break;
    case PROP_MAX_SIGMA: g_value_set_float(v, self->set.max_sigma); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(obj, id, ps); break;
    }
    GST_OBJECT_UNLOCK(self);
}

/* ------------------------------------------------------------- lifecycle */

static GstStateChangeReturn change_state(GstElement *element, GstStateChange transition)
{
    GstDhpsfDepth *self = GST_DHPSF_DEPTH(element);
    GstStateChangeReturn ret;
    /* a missing or bad calibration fails the pipeline's start, not its first frame */
    if (transition == GST_STATE_CHANGE_NULL_TO_READY && !load_calibration(self)) return GST_STATE_CHANGE_FAILURE;
    if (transition == GST_STATE_CHANGE_READY_TO_PAUSED) {
        gst_segment_init(&self->segment, GST_FORMAT_UNDEFINED);
        self->have_segment = FALSE;
        gst_flow_combiner_reset(self->flow);
    }
    ret = GST_ELEMENT_CLASS(gst_dhpsf_depth_parent_class)->change_state(element, transition);
    if (transition == GST_STATE_CHANGE_PAUSED_TO_READY) {
        free_engine(self);
        free_pool(self);
        gst_caps_replace(&self->in_caps, NULL);
        gst_caps_replace(&self->failed_caps, NULL);
    }
    if (transition == GST_STATE_CHANGE_READY_TO_NULL) {
        g_free(self->cal_loaded_from);
        self->cal_loaded_from = NULL; /* reread on the next start: the file may have changed */
    }
    return ret;
}

static void finalize(GObject *obj)
{
    GstDhpsfDepth *self = GST_DHPSF_DEPTH(obj);
    free_engine(self);
    free_pool(self);
    gst_caps_replace(&self->in_caps, NULL);
    gst_caps_replace(&self->failed_caps, NULL);
    gst_flow_combiner_free(self->flow);
    g_free(self->set.calibration);
    g_free(self->cb);
    g_free(self->cal_loaded_from);
    G_OBJECT_CLASS(gst_dhpsf_depth_parent_class)->finalize(obj);
}

static GstPad *add_src(GstDhpsfDepth *self, GstStaticPadTemplate *t)
{
    GstPad *pad = gst_pad_new_from_static_template(t, t->name_template);
    gst_pad_use_fixed_caps(pad);
    gst_element_add_pad(GST_ELEMENT(self), pad);
    gst_flow_combiner_add_pad(self->flow, pad);
    return pad;
}

static void gst_dhpsf_depth_init(GstDhpsfDepth *self)
{
    self->flow = gst_flow_combiner_new();
    self->sinkpad = gst_pad_new_from_static_template(&sink_template, "sink");
    gst_pad_set_chain_function(self->sinkpad, chain);
    gst_pad_set_event_function(self->sinkpad, sink_event);
    gst_pad_set_query_function(self->sinkpad, sink_query);
    gst_element_add_pad(GST_ELEMENT(self), self->sinkpad);
    self->depthpad = add_src(self, &depth_template);
    self->imagepad = add_src(self, &image_template);
    self->confpad = add_src(self, &conf_template);
    self->sigmapad = add_src(self, &sigma_template);
    self->set.threads = 0;
    self->pool_asked = -1; /* no runner made yet */
    self->set.depth_unit = GST_DHPSF_DEPTH_UNIT_TENTH_MM;
    self->codes_per_mm = GST_DHPSF_DEPTH_UNIT_TENTH_MM;
}

static void gst_dhpsf_depth_class_init(GstDhpsfDepthClass *klass)
{
    GObjectClass *oc = G_OBJECT_CLASS(klass);
    GstElementClass *ec = GST_ELEMENT_CLASS(klass);
    const GParamFlags rw = G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_PLAYING;

    GST_DEBUG_CATEGORY_INIT(dhpsf_depth_debug, "dhpsfdepth", 0, "dhpsf depth from a double-helix PSF camera");
    oc->set_property = set_property;
    oc->get_property = get_property;
    oc->finalize = finalize;
    ec->change_state = change_state;

    g_object_class_install_property(
        oc, PROP_CALIBRATION,
        g_param_spec_string("calibration", "Calibration",
                            "Required. A calibration file (text or DHPC blob, as dhpsf-calib / dhpsf-caltool write "
                            "it), or the calibration text itself",
                            NULL, rw));
    g_object_class_install_property(
        oc, PROP_CONF_MIN,
        g_param_spec_float("conf-min", "Confidence threshold",
                           "Tiles with a lower confidence are invalid (depth 0); 0 = the calibration's suggestion "
                           "or 1; negative = no confidence threshold",
                           -1.0f, 1e6f, 0.0f, rw));
    g_object_class_install_property(
        oc, PROP_TILE,
        g_param_spec_int("tile", "Tile size",
                         "Tile size in pixels, a power of two 32..1024; 0 = the calibration's suggestion or 256", 0,
                         1024, 0, rw));
    g_object_class_install_property(
        oc, PROP_Q,
        g_param_spec_int("q", "Sampling factor",
                         "A tile every tile/q pixels, 1..8 (2..8 while the image pad is linked); 0 = the "
                         "calibration's suggestion or 4",
                         0, 8, 0, rw));
    g_object_class_install_property(
        oc, PROP_THREADS,
        g_param_spec_int("threads", "Threads",
                         "Workers for the core's tiles (the pthread runner of dhpsf/threads.h; the streaming "
                         "thread is one of them); 0 = the online cores, 1 = the streaming thread alone",
                         0, DHPSF_MAX_WORKERS, 0, rw));
    g_object_class_install_property(
        oc, PROP_DEPTH_UNIT,
        g_param_spec_enum("depth-unit", "Depth unit", "Millimetres per code on the depth pad (0 = invalid)",
                          GST_TYPE_DHPSF_DEPTH_UNIT, GST_DHPSF_DEPTH_UNIT_TENTH_MM, rw));
    g_object_class_install_property(
        oc, PROP_WIENER_SNR,
        g_param_spec_float("wiener-snr", "Wiener SNR",
                           "Signal-to-noise ratio of the restoration's Wiener filter, 1..1e6; 0 = the "
                           "calibration's suggestion, else measured per tile and frequency ring",
                           0.0f, 1e6f, 0.0f, rw));
    g_object_class_install_property(
        oc, PROP_WIENER_SIGMA,
        g_param_spec_float("wiener-sigma", "Wiener sigma",
                           "Width of the lobe spectrum H0, frequency indices of the tile, 0.5..1e4; 0 = "
                           "tile/(2*pi*sigma_lobe)",
                           0.0f, 1e4f, 0.0f, rw));
    g_object_class_install_property(
        oc, PROP_MEDIAN,
        g_param_spec_int("median", "Median", "Median filter over the depth tiles: 1 (off), 3 or 5; 0 = 3 under 256 px tiles, else 1", 0, 5, 0,
                         rw));
    g_object_class_install_property(
        oc, PROP_MAX_SIGMA,
        g_param_spec_float("max-sigma", "Largest error bar",
                           "Pixels whose 1-sigma depth error bar exceeds this many mm are invalid (depth 0); "
                           "0 = the library's default (docs/accuracy.md); negative = no limit",
                           -1.0f, 1e6f, 0.0f, rw));

    gst_element_class_add_static_pad_template(ec, &sink_template);
    gst_element_class_add_static_pad_template(ec, &depth_template);
    gst_element_class_add_static_pad_template(ec, &image_template);
    gst_element_class_add_static_pad_template(ec, &conf_template);
    gst_element_class_add_static_pad_template(ec, &sigma_template);
    gst_element_class_set_static_metadata(
        ec, "Double-helix PSF depth", "Filter/Analyzer/Video",
        "Depth map (GRAY16_LE, 0.1 mm or 1 mm, 0 = invalid), its per-pixel error bar (0.01 mm), restored "
        "all-in-focus image and confidence from a double-helix PSF camera's frames",
        "dhpsf project");
    gst_type_mark_as_plugin_api(GST_TYPE_DHPSF_DEPTH_UNIT, 0);
}
