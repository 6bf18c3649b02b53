/* The fake V4L2 device model (fakedev.h). Deliberately independent of the
 * library: its own format table and row sizes, so a shared mistake cannot
 * hide. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include <linux/videodev2.h>

#include "fakedev.h"

#ifndef V4L2_PIX_FMT_Y12P
#define V4L2_PIX_FMT_Y12P v4l2_fourcc('Y', '1', '2', 'P')
#endif

enum { K_MONO, K_YUYV, K_UYVY, K_NV12, K_NV12M, K_RGB, K_BGR, K_BAYER };

typedef struct {
    uint32_t fcc;
    const char *name;
    int kind, bits, packing;
} mfmt;

static const mfmt mfmts[] = {
    {V4L2_PIX_FMT_GREY, "GREY", K_MONO, 8, 8},
    {V4L2_PIX_FMT_Y10, "Y10", K_MONO, 10, 16},
    {V4L2_PIX_FMT_Y12, "Y12", K_MONO, 12, 16},
    {V4L2_PIX_FMT_Y16, "Y16", K_MONO, 16, 16},
    {V4L2_PIX_FMT_Y10P, "Y10P", K_MONO, 10, 10},
    {V4L2_PIX_FMT_Y12P, "Y12P", K_MONO, 12, 12},
    {V4L2_PIX_FMT_YUYV, "YUYV", K_YUYV, 8, 8},
    {V4L2_PIX_FMT_UYVY, "UYVY", K_UYVY, 8, 8},
    {V4L2_PIX_FMT_NV12, "NV12", K_NV12, 8, 8},
    {V4L2_PIX_FMT_NV21, "NV21", K_NV12, 8, 8},
    {V4L2_PIX_FMT_NV12M, "NM12", K_NV12M, 8, 8},
    {V4L2_PIX_FMT_NV21M, "NM21", K_NV12M, 8, 8},
    {V4L2_PIX_FMT_RGB24, "RGB3", K_RGB, 8, 8},
    {V4L2_PIX_FMT_BGR24, "BGR3", K_BGR, 8, 8},
    {V4L2_PIX_FMT_SRGGB8, "RGGB", K_BAYER, 8, 8},
    {V4L2_PIX_FMT_SGRBG8, "GRBG", K_BAYER, 8, 8},
    {V4L2_PIX_FMT_SGBRG8, "GBRG", K_BAYER, 8, 8},
    {V4L2_PIX_FMT_SBGGR8, "BA81", K_BAYER, 8, 8},
    {V4L2_PIX_FMT_SRGGB10, "RG10", K_BAYER, 10, 16},
    {V4L2_PIX_FMT_SGRBG10, "BA10", K_BAYER, 10, 16},
    {V4L2_PIX_FMT_SGBRG10, "GB10", K_BAYER, 10, 16},
    {V4L2_PIX_FMT_SBGGR10, "BG10", K_BAYER, 10, 16},
    {V4L2_PIX_FMT_SRGGB12, "RG12", K_BAYER, 12, 16},
    {V4L2_PIX_FMT_SGRBG12, "BA12", K_BAYER, 12, 16},
    {V4L2_PIX_FMT_SGBRG12, "GB12", K_BAYER, 12, 16},
    {V4L2_PIX_FMT_SBGGR12, "BG12", K_BAYER, 12, 16},
    {V4L2_PIX_FMT_SRGGB16, "RG16", K_BAYER, 16, 16},
    {V4L2_PIX_FMT_SGRBG16, "GR16", K_BAYER, 16, 16},
    {V4L2_PIX_FMT_SGBRG16, "GB16", K_BAYER, 16, 16},
    {V4L2_PIX_FMT_SBGGR16, "BYR2", K_BAYER, 16, 16},
    {V4L2_PIX_FMT_SRGGB10P, "pRAA", K_BAYER, 10, 10},
    {V4L2_PIX_FMT_SGRBG10P, "pgAA", K_BAYER, 10, 10},
    {V4L2_PIX_FMT_SGBRG10P, "pGAA", K_BAYER, 10, 10},
    {V4L2_PIX_FMT_SBGGR10P, "pBAA", K_BAYER, 10, 10},
    {V4L2_PIX_FMT_SRGGB12P, "pRCC", K_BAYER, 12, 12},
    {V4L2_PIX_FMT_SGRBG12P, "pgCC", K_BAYER, 12, 12},
    {V4L2_PIX_FMT_SGBRG12P, "pGCC", K_BAYER, 12, 12},
    {V4L2_PIX_FMT_SBGGR12P, "pBCC", K_BAYER, 12, 12},
};
#define N_MFMTS ((int)(sizeof mfmts / sizeof mfmts[0]))

static const mfmt *mfmt_find(uint32_t f)
{
    int i;
    for (i = 0; i < N_MFMTS; i++)
        if (mfmts[i].fcc == f) return &mfmts[i];
    return NULL;
}

int fakedev_format_known(uint32_t f) { return mfmt_find(f) != NULL; }

static size_t row_bytes(const mfmt *m, int w)
{
    size_t n = (size_t)w;
    switch (m->kind) {
    case K_YUYV:
    case K_UYVY: return 2 * n;
    case K_RGB:
    case K_BGR: return 3 * n;
    default: break;
    }
    switch (m->packing) {
    case 16: return 2 * n;
    case 10: return (n + 3) / 4 * 5;
    case 12: return (n + 1) / 2 * 3;
    default: return n;
    }
}

/* ---------------------------------------------------------------- state */

typedef struct {
    int memfd;
    unsigned char *mem;     /* the model's own mapping */
    size_t total;
    size_t off[2], len[2];  /* plane p at mem + off[p], len[p] bytes */
    int queued;
    unsigned long qorder;
    double qtime;           /* when it was queued */
    uint32_t bytesused[2], flags, sequence;
    struct timeval ts;
} fbuf;

typedef struct {
    void *addr;
    size_t len;
} fmap;

static struct {
    fakedev_config cfg;
    fakedev_sys sys;
    int fd;               /* the eventfd standing for the device, -1 closed */
    int nonblock;
    int event_set;
    /* format */
    const mfmt *fmt;
    uint32_t fcc;
    int w, h, nplanes;
    size_t stride[2], sizeimage[2];
    /* buffers */
    fbuf buf[FAKEDEV_MAX_BUFFERS];
    int nbuf;
    unsigned long qcounter;
    int streaming, lost, qerror;
    uint32_t seq;
    int delivered_any; /* a frame was handed out since STREAMON (repeat needs one) */
    double t0;            /* STREAMON: frame k is captured at t0 + k/fps */
    fmap maps[4 * FAKEDEV_MAX_BUFFERS];
    int nmaps;
    fakedev_report rep;
    int fault_drop_pending;
} S = {.fd = -1};

static void logf_(const char *fmt, ...)
{
    va_list ap;
    if (!S.cfg.log) return;
    va_start(ap, fmt);
    fputs("fakev4l2: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---------------------------------------------------------- configuration */

void fakedev_defaults(fakedev_config *c)
{
    int i, n = 0;
    memset(c, 0, sizeof *c);
    snprintf(c->path, sizeof c->path, "/dev/video0");
    for (i = 0; i < N_MFMTS; i++) c->formats[n++] = mfmts[i].fcc;
    c->n_formats = n;
    c->native_w = 640;
    c->native_h = 480;
    c->step_w = 8;
    c->step_h = 2;
    c->pad = 40;
    c->align = 8;
    c->extra = 4096;
    c->max_buffers = 3;
}

static const struct {
    const char *name;
    int err;
} errnames[] = {{"EINTR", EINTR},   {"EAGAIN", EAGAIN}, {"EIO", EIO},     {"ENODEV", ENODEV},
                {"EINVAL", EINVAL}, {"EBUSY", EBUSY},   {"ENOMEM", ENOMEM}, {"ENOTTY", ENOTTY},
                {"ENOENT", ENOENT}, {"EACCES", EACCES}};
static const char *const opnames[FD_OP_N] = {"open", "querycap", "enum_fmt", "g_fmt", "s_fmt",
                                             "reqbufs", "querybuf", "qbuf", "dqbuf", "streamon",
                                             "streamoff", "mmap", "poll"};

static void say(char *err, size_t cap, const char *fmt, const char *what)
{
    if (err && cap) snprintf(err, cap, fmt, what);
}

int fakedev_parse_faults(fakedev_config *cfg, const char *spec, char *err, size_t errlen)
{
    char buf[1024], *tok, *save = NULL;
    if (!spec || !*spec) return 0;
    if (strlen(spec) >= sizeof buf) {
        say(err, errlen, "fault list too long%s", "");
        return -1;
    }
    strcpy(buf, spec);
    for (tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        fakedev_fault f;
        char *colon = strchr(tok, ':'), *eq = strchr(tok, '='), *end;
        int i;
        memset(&f, 0, sizeof f);
        f.op = -1;
        if (!colon || !eq || eq < colon || cfg->n_faults >= FAKEDEV_MAX_FAULTS) {
            say(err, errlen, "bad fault '%s' (want op:N=ACTION)", tok);
            return -1;
        }
        *colon = '\0';
        *eq = '\0';
        for (i = 0; i < FD_OP_N; i++)
            if (strcmp(tok, opnames[i]) == 0) f.op = i;
        if (f.op < 0) {
            say(err, errlen, "unknown fault op '%s'", tok);
            return -1;
        }
        f.nth = (int)strtol(colon + 1, &end, 10);
        if (*end == '+') {
            f.repeat = 1;
            end++;
        }
        if (end == colon + 1 || *end || f.nth < 1) {
            say(err, errlen, "bad fault call number '%s'", colon + 1);
            return -1;
        }
        if (strcmp(eq + 1, "error") == 0) f.action = FA_FLAG_ERROR;
        else if (strcmp(eq + 1, "short") == 0) f.action = FA_SHORT;
        else if (strcmp(eq + 1, "zero") == 0) f.action = FA_ZERO;
        else if (strcmp(eq + 1, "drop") == 0) f.action = FA_DROP;
        else if (strcmp(eq + 1, "repeat") == 0) f.action = FA_REPEAT;
        else {
            for (i = 0; i < (int)(sizeof errnames / sizeof errnames[0]); i++)
                if (strcmp(eq + 1, errnames[i].name) == 0) {
                    f.action = FA_ERRNO;
                    f.err = errnames[i].err;
                }
        }
        if (!f.action || (f.action != FA_ERRNO && f.op != FD_OP_DQBUF)) {
            say(err, errlen, "bad fault action '%s'", eq + 1);
            return -1;
        }
        cfg->faults[cfg->n_faults++] = f;
    }
    return 0;
}

static uint32_t fourcc_of(const char *s)
{
    uint32_t v = 0;
    int i;
    for (i = 0; i < 4; i++) {
        unsigned char c = *s ? (unsigned char)*s++ : ' ';
        v |= (uint32_t)c << (8 * i);
    }
    return *s ? 0 : v;
}

int fakedev_parse_formats(fakedev_config *cfg, const char *list, char *err, size_t errlen)
{
    char buf[1024], *tok, *save = NULL;
    if (!list || strlen(list) >= sizeof buf) {
        say(err, errlen, "bad format list%s", "");
        return -1;
    }
    strcpy(buf, list);
    cfg->n_formats = 0;
    for (tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        uint32_t f = fourcc_of(tok);
        if (!f || cfg->n_formats >= FAKEDEV_MAX_FORMATS) {
            say(err, errlen, "bad format '%s'", tok);
            return -1;
        }
        cfg->formats[cfg->n_formats++] = f;
    }
    return cfg->n_formats ? 0 : -1;
}

/* Called at each op; returns the fault that fires on this call, or NULL. */
static const fakedev_fault *fault_at(int op)
{
    int i, n = ++S.rep.calls[op];
    for (i = 0; i < S.cfg.n_faults; i++) {
        const fakedev_fault *f = &S.cfg.faults[i];
        if (f->op == op && (n == f->nth || (f->repeat && n > f->nth))) return f;
    }
    return NULL;
}

/* An errno fault: -1 with errno set (and the device state it implies). */
static int fail_with(int e)
{
    if (e == ENODEV && !S.lost) {
        S.lost = 1;
        logf_("device unplugged");
    }
    if (e == EIO) S.qerror = 1;
    errno = e;
    return -1;
}

static int refuse(int e, const char *why)
{
    S.rep.violations++;
    logf_("refused (%s): %s", strerror(e), why);
    errno = e;
    return -1;
}

/* ---------------------------------------------------------------- format */

static int round_down(int v, int step) { return step > 1 ? v / step * step : v; }

static size_t round_up(size_t v, int a) { return a > 1 ? (v + (size_t)a - 1) / (size_t)a * (size_t)a : v; }

typedef struct {
    const mfmt *m;    /* how frames are rendered */
    uint32_t fcc;     /* what the driver reports (an unrenderable offer renders as GREY) */
    int w, h, nplanes;
    size_t stride[2], sizeimage[2];
} fmtstate;

static void compute_format(uint32_t want, int w, int h, fmtstate *o)
{
    const mfmt *m = mfmt_find(want);
    uint32_t fcc = want;
    int i, sw = S.cfg.step_w, sh = S.cfg.step_h, minw, minh;
    /* Offered formats only: replace the others by the first renderable offer. */
    for (i = 0; m && i < S.cfg.n_formats && S.cfg.formats[i] != want; i++) {}
    if (!m || i == S.cfg.n_formats) {
        m = NULL;
        for (i = 0; i < S.cfg.n_formats && !m; i++) m = mfmt_find(S.cfg.formats[i]);
        fcc = m ? m->fcc : (S.cfg.n_formats ? S.cfg.formats[0] : mfmts[0].fcc);
        if (!m) m = &mfmts[0];
    }
    if (m->kind != K_MONO && m->kind != K_RGB && m->kind != K_BGR) {
        if (sw < 2) sw = 2;
        if (sh < 2 && m->kind != K_YUYV && m->kind != K_UYVY) sh = 2;
    }
    if (m->packing == 10 && sw % 4) sw = sw * 4;
    minw = sw > 16 ? sw : 16;
    minh = sh > 16 ? sh : 16;
    if (w <= 0 || w > S.cfg.native_w) w = S.cfg.native_w;
    if (h <= 0 || h > S.cfg.native_h) h = S.cfg.native_h;
    w = round_down(w, sw);
    h = round_down(h, sh);
    if (w < minw) w = minw;
    if (h < minh) h = minh;
    o->m = m;
    o->fcc = fcc;
    o->w = w;
    o->h = h;
    o->stride[0] = round_up(row_bytes(m, w) + (size_t)S.cfg.pad, S.cfg.align);
    o->stride[1] = o->stride[0];
    o->nplanes = m->kind == K_NV12M ? 2 : 1;
    if (m->kind == K_NV12) {
        o->sizeimage[0] = o->stride[0] * ((size_t)h + (size_t)(h + 1) / 2) + (size_t)S.cfg.extra;
    } else {
        o->sizeimage[0] = o->stride[0] * (size_t)h + (size_t)S.cfg.extra;
    }
    o->sizeimage[1] = o->nplanes == 2 ? o->stride[1] * (size_t)((h + 1) / 2) + (size_t)S.cfg.extra : 0;
}

static void apply_format(const fmtstate *f)
{
    S.fmt = f->m;
    S.fcc = f->fcc;
    S.w = f->w;
    S.h = f->h;
    S.nplanes = f->nplanes;
    S.stride[0] = f->stride[0];
    S.stride[1] = f->stride[1];
    S.sizeimage[0] = f->sizeimage[0];
    S.sizeimage[1] = f->sizeimage[1];
}

static uint32_t buf_type(void)
{
    return S.cfg.mplane ? V4L2_BUF_TYPE_VIDEO_CAPTURE_MPLANE : V4L2_BUF_TYPE_VIDEO_CAPTURE;
}

static void fill_format(struct v4l2_format *f, const fmtstate *s)
{
    uint32_t type = f->type;
    int p;
    memset(&f->fmt, 0, sizeof f->fmt);
    f->type = type;
    if (S.cfg.mplane) {
        struct v4l2_pix_format_mplane *m = &f->fmt.pix_mp;
        m->width = (uint32_t)s->w;
        m->height = (uint32_t)s->h;
        m->pixelformat = s->fcc;
        m->field = V4L2_FIELD_NONE;
        m->colorspace = s->m->kind == K_BAYER ? V4L2_COLORSPACE_RAW : V4L2_COLORSPACE_SRGB;
        m->num_planes = (uint8_t)s->nplanes;
        for (p = 0; p < s->nplanes; p++) {
            m->plane_fmt[p].bytesperline = (uint32_t)s->stride[p];
            m->plane_fmt[p].sizeimage = (uint32_t)s->sizeimage[p];
        }
    } else {
        struct v4l2_pix_format *m = &f->fmt.pix;
        m->width = (uint32_t)s->w;
        m->height = (uint32_t)s->h;
        m->pixelformat = s->fcc;
        m->field = V4L2_FIELD_NONE;
        m->colorspace = s->m->kind == K_BAYER ? V4L2_COLORSPACE_RAW : V4L2_COLORSPACE_SRGB;
        m->bytesperline = (uint32_t)s->stride[0];
        m->sizeimage = (uint32_t)s->sizeimage[0];
    }
}

static void current_state(fmtstate *s)
{
    s->m = S.fmt;
    s->fcc = S.fcc;
    s->w = S.w;
    s->h = S.h;
    s->nplanes = S.nplanes;
    s->stride[0] = S.stride[0];
    s->stride[1] = S.stride[1];
    s->sizeimage[0] = S.sizeimage[0];
    s->sizeimage[1] = S.sizeimage[1];
}

/* --------------------------------------------------------------- frames */

unsigned fakedev_scale(unsigned v, int from, int to)
{
    return to >= from ? v << (to - from) : v >> (from - to);
}

uint16_t fakedev_pattern(int x, int y, uint32_t seq)
{
    uint32_t h = (uint32_t)x * 2654435761u ^ (uint32_t)y * 2246822519u ^ seq * 3266489917u;
    h ^= h >> 15;
    h *= 2246822519u;
    h ^= h >> 13;
    return (uint16_t)(h >> 8);
}

static unsigned sample(int x, int y, int bits)
{
    if (S.cfg.image) return fakedev_scale(S.cfg.image[(size_t)y * (size_t)S.cfg.native_w + (size_t)x], S.cfg.image_bits, bits);
    return fakedev_scale(fakedev_pattern(x, y, S.seq), 16, bits);
}

static void put(unsigned char *row, int x, unsigned v, int packing)
{
    switch (packing) {
    case 16:
        row[2 * x] = (unsigned char)(v & 255u);
        row[2 * x + 1] = (unsigned char)(v >> 8);
        break;
    case 10: {
        size_t g = (size_t)(x / 4) * 5;
        int k = x % 4;
        if (k == 0) row[g + 4] = 0;
        row[g + (size_t)k] = (unsigned char)(v >> 2);
        row[g + 4] |= (unsigned char)((v & 3u) << (2 * k));
    } break;
    case 12: {
        size_t g = (size_t)(x / 2) * 3;
        int k = x % 2;
        if (k == 0) row[g + 2] = 0;
        row[g + (size_t)k] = (unsigned char)(v >> 4);
        row[g + 2] |= (unsigned char)((v & 15u) << (4 * k));
    } break;
    default: row[x] = (unsigned char)v; break;
    }
}

static void render(fbuf *b)
{
    const mfmt *m = S.fmt;
    unsigned char *p0 = b->mem + b->off[0];
    int x, y, p;
    for (p = 0; p < S.nplanes; p++) memset(b->mem + b->off[p], FAKEDEV_MARKER, b->len[p]);
    for (y = 0; y < S.h; y++) {
        unsigned char *row = p0 + (size_t)y * S.stride[0];
        for (x = 0; x < S.w; x++) {
            unsigned v = sample(x, y, m->bits);
            switch (m->kind) {
            case K_YUYV:
                row[2 * x] = (unsigned char)v;
                row[2 * x + 1] = 128;
                break;
            case K_UYVY:
                row[2 * x] = 128;
                row[2 * x + 1] = (unsigned char)v;
                break;
            case K_RGB:
            case K_BGR: memset(row + 3 * x, (int)v, 3); break;
            default: put(row, x, v, m->packing); break; /* mono, NV12 Y, Bayer: same value on every site */
            }
        }
    }
    if (m->kind == K_NV12 || m->kind == K_NV12M) {
        unsigned char *c = m->kind == K_NV12 ? p0 + (size_t)S.h * S.stride[0] : b->mem + b->off[1];
        size_t cs = m->kind == K_NV12 ? S.stride[0] : S.stride[1];
        for (y = 0; y < (S.h + 1) / 2; y++) memset(c + (size_t)y * cs, 128, 2 * (size_t)((S.w + 1) / 2));
    }
}

static size_t plane_payload(int p)
{
    const mfmt *m = S.fmt;
    if (m->kind == K_NV12) return S.stride[0] * ((size_t)S.h + (size_t)(S.h + 1) / 2);
    if (m->kind == K_NV12M && p == 1) return S.stride[1] * (size_t)((S.h + 1) / 2);
    return S.stride[p] * (size_t)S.h;
}

/* ------------------------------------------------------------ buffers */

static void free_buffers(void)
{
    int i;
    for (i = 0; i < S.nbuf; i++) {
        if (S.buf[i].mem) S.sys.munmap(S.buf[i].mem, S.buf[i].total);
        if (S.buf[i].memfd >= 0) S.sys.close(S.buf[i].memfd);
    }
    memset(S.buf, 0, sizeof S.buf);
    S.nbuf = 0;
    S.rep.buffers = 0;
}

static int oldest_queued(void)
{
    int i, best = -1;
    for (i = 0; i < S.nbuf; i++)
        if (S.buf[i].queued && (best < 0 || S.buf[i].qorder < S.buf[best].qorder)) best = i;
    return best;
}

/* Paced: the sensor captures frame k at t0 + k/fps whether or not a buffer
 * waits; the oldest queued buffer gets the first frame not yet handed out
 * that was captured after it was queued (frames before that are dropped,
 * as a real driver drops them when it has no buffer). */
static double due_of(int b, uint32_t *k_out)
{
    double k = ceil((S.buf[b].qtime - S.t0) * S.cfg.fps - 1e-9);
    if (k < (double)S.seq) k = (double)S.seq;
    if (k_out) *k_out = (uint32_t)k;
    return S.t0 + k / S.cfg.fps;
}

static int ready(void)
{
    int b;
    if (!S.streaming || S.lost || S.qerror || (b = oldest_queued()) < 0) return 0;
    return S.cfg.fps <= 0 || now_s() >= due_of(b, NULL);
}

/* The eventfd is readable exactly when poll would report an event. */
static void sync_event(void)
{
    int want = S.fd >= 0 && (ready() || S.lost || S.qerror);
    uint64_t v = 1;
    if (S.fd < 0 || want == S.event_set) return;
    if (want) {
        if (write(S.fd, &v, sizeof v) == (ssize_t)sizeof v) S.event_set = 1;
    } else {
        if (read(S.fd, &v, sizeof v) == (ssize_t)sizeof v) S.event_set = 0;
    }
}

static unsigned long cookie(int index, int plane) { return ((unsigned long)index * 4 + (unsigned long)plane) << 20; }

static int reqbufs(struct v4l2_requestbuffers *rb)
{
    int i, p, n;
    const fakedev_fault *f = fault_at(FD_OP_REQBUFS);
    if (S.lost) return fail_with(ENODEV);
    if (f) return fail_with(f->err);
    if (rb->type != buf_type()) return refuse(EINVAL, "REQBUFS: wrong buffer type");
    if (rb->memory != V4L2_MEMORY_MMAP) return refuse(EINVAL, "REQBUFS: only MMAP memory");
    if (S.streaming) return refuse(EBUSY, "REQBUFS while streaming");
    if (S.nmaps > 0) return refuse(EBUSY, "REQBUFS while buffers are mapped");
    free_buffers();
    if (rb->count == 0) return 0;
    n = (int)rb->count;
    if (n > S.cfg.max_buffers) n = S.cfg.max_buffers;
    if (n > FAKEDEV_MAX_BUFFERS) n = FAKEDEV_MAX_BUFFERS;
    for (i = 0; i < n; i++) {
        fbuf *b = &S.buf[i];
        size_t page = (size_t)sysconf(_SC_PAGESIZE), off = 0;
        b->memfd = memfd_create("fakev4l2-buffer", MFD_CLOEXEC);
        for (p = 0; p < S.nplanes; p++) {
            b->off[p] = off;
            b->len[p] = S.sizeimage[p];
            off += round_up(S.sizeimage[p], (int)page);
        }
        b->total = off;
        if (b->memfd < 0 || ftruncate(b->memfd, (off_t)b->total) != 0) {
            S.nbuf = i + 1;
            free_buffers();
            errno = ENOMEM;
            return -1;
        }
        b->mem = S.sys.mmap(NULL, b->total, PROT_READ | PROT_WRITE, MAP_SHARED, b->memfd, 0);
        if (b->mem == MAP_FAILED) {
            b->mem = NULL;
            S.nbuf = i + 1;
            free_buffers();
            errno = ENOMEM;
            return -1;
        }
        S.nbuf = i + 1;
    }
    rb->count = (uint32_t)n;
    S.rep.buffers = n;
    logf_("REQBUFS granted %d", n);
    return 0;
}

static int check_planes_arg(const struct v4l2_buffer *b)
{
    if (!S.cfg.mplane) return 0;
    if (!b->m.planes || b->length < (uint32_t)S.nplanes || b->length > VIDEO_MAX_PLANES)
        return refuse(EINVAL, "mplane buffer without a planes array of num_planes entries");
    return 0;
}

static void describe(struct v4l2_buffer *b, int i)
{
    fbuf *fb = &S.buf[i];
    int p;
    b->index = (uint32_t)i;
    b->flags = fb->flags | (fb->queued ? V4L2_BUF_FLAG_QUEUED : 0u);
    b->field = V4L2_FIELD_NONE;
    b->sequence = fb->sequence;
    b->timestamp = fb->ts;
    if (S.cfg.mplane) {
        for (p = 0; p < S.nplanes; p++) {
            b->m.planes[p].length = (uint32_t)fb->len[p];
            b->m.planes[p].m.mem_offset = (uint32_t)cookie(i, p);
            b->m.planes[p].bytesused = fb->bytesused[p];
            b->m.planes[p].data_offset = 0;
        }
        b->length = (uint32_t)S.nplanes;
    } else {
        b->length = (uint32_t)fb->len[0];
        b->m.offset = (uint32_t)cookie(i, 0);
        b->bytesused = fb->bytesused[0];
    }
}

static int querybuf(struct v4l2_buffer *b)
{
    const fakedev_fault *f = fault_at(FD_OP_QUERYBUF);
    if (S.lost) return fail_with(ENODEV);
    if (f) return fail_with(f->err);
    if (b->type != buf_type() || b->memory != V4L2_MEMORY_MMAP) return refuse(EINVAL, "QUERYBUF: type/memory");
    if (b->index >= (uint32_t)S.nbuf) return refuse(EINVAL, "QUERYBUF: index out of range");
    if (check_planes_arg(b)) return -1;
    describe(b, (int)b->index);
    return 0;
}

static int qbuf(struct v4l2_buffer *b)
{
    const fakedev_fault *f = fault_at(FD_OP_QBUF);
    fbuf *fb;
    if (S.lost) return fail_with(ENODEV);
    if (f) return fail_with(f->err);
    if (b->type != buf_type() || b->memory != V4L2_MEMORY_MMAP) return refuse(EINVAL, "QBUF: type/memory");
    if (b->index >= (uint32_t)S.nbuf) return refuse(EINVAL, "QBUF: index out of range");
    if (check_planes_arg(b)) return -1;
    fb = &S.buf[b->index];
    if (fb->queued) return refuse(EINVAL, "QBUF of a buffer already queued");
    fb->queued = 1;
    fb->qorder = ++S.qcounter;
    fb->qtime = now_s();
    describe(b, (int)b->index);
    sync_event();
    return 0;
}

static int dqbuf(struct v4l2_buffer *b)
{
    const fakedev_fault *f = fault_at(FD_OP_DQBUF);
    int best, p;
    uint32_t k = S.seq;
    double t, due = 0.0;
    fbuf *fb;
    if (S.lost) return fail_with(ENODEV);
    if (f && f->action == FA_ERRNO) return fail_with(f->err);
    if (b->type != buf_type() || b->memory != V4L2_MEMORY_MMAP) return refuse(EINVAL, "DQBUF: type/memory");
    if (check_planes_arg(b)) return -1;
    if (!S.streaming) return refuse(EINVAL, "DQBUF while not streaming");
    if (S.qerror) {
        errno = EIO;
        return -1;
    }
    best = oldest_queued();
    if (best < 0) {
        if (!S.nonblock) return refuse(EINVAL, "blocking DQBUF with no buffer queued would hang");
        errno = EAGAIN;
        return -1;
    }
    if (S.cfg.fps > 0) {
        due = due_of(best, &k);
        if (now_s() < due && S.nonblock) {
            errno = EAGAIN;
            return -1;
        }
        while (now_s() < due) {
            struct timespec d = {0, 1000000};
            nanosleep(&d, NULL);
        }
    }
    fb = &S.buf[best];
    if (f && f->action == FA_DROP) k++;
    if (f && f->action == FA_REPEAT && S.delivered_any) k--;
    S.seq = k;
    render(fb);
    fb->queued = 0;
    fb->sequence = S.seq++;
    S.delivered_any = 1;
    /* capture time: the frame's slot when paced, now otherwise */
    t = S.cfg.fps > 0 ? due : now_s();
    fb->ts.tv_sec = (time_t)t;
    fb->ts.tv_usec = (suseconds_t)((t - (double)(time_t)t) * 1e6);
    fb->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_EOF;
    for (p = 0; p < S.nplanes; p++) fb->bytesused[p] = (uint32_t)plane_payload(p);
    if (f && f->action == FA_FLAG_ERROR) fb->flags |= V4L2_BUF_FLAG_ERROR;
    if (f && f->action == FA_SHORT) fb->bytesused[0] /= 2;
    if (f && f->action == FA_ZERO)
        for (p = 0; p < S.nplanes; p++) fb->bytesused[p] = 0;
    S.rep.frames++;
    describe(b, best);
    sync_event();
    return 0;
}

/* ----------------------------------------------------------------- API */

void fakedev_init(const fakedev_config *cfg, const fakedev_sys *sys)
{
    fmtstate f;
    memset(&S, 0, sizeof S);
    S.cfg = *cfg;
    S.sys = *sys;
    S.fd = -1;
    compute_format(cfg->n_formats ? cfg->formats[0] : V4L2_PIX_FMT_GREY, cfg->native_w, cfg->native_h, &f);
    apply_format(&f);
}

int fakedev_is_path(const char *path) { return path && S.cfg.path[0] && strcmp(path, S.cfg.path) == 0; }

int fakedev_is_fd(int fd) { return fd >= 0 && fd == S.fd; }

int fakedev_is_mapping(const void *addr)
{
    int i;
    for (i = 0; i < S.nmaps; i++)
        if (S.maps[i].addr == addr) return 1;
    return 0;
}

int fakedev_open(const char *path, int flags)
{
    const fakedev_fault *f = fault_at(FD_OP_OPEN);
    (void)path;
    if (f) {
        errno = f->err;
        return -1;
    }
    if (S.fd >= 0) return refuse(EBUSY, "the fake allows one open at a time");
    if ((flags & O_ACCMODE) != O_RDWR && (flags & O_ACCMODE) != O_RDONLY) return refuse(EINVAL, "open mode");
    S.fd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    if (S.fd < 0) return -1;
    S.nonblock = (flags & O_NONBLOCK) != 0;
    S.event_set = 0;
    S.lost = 0;
    S.qerror = 0;
    S.rep.open = 1;
    S.rep.opens++;
    logf_("open %s -> fd %d%s", path, S.fd, S.nonblock ? " (non-blocking)" : "");
    return S.fd;
}

int fakedev_close(int fd)
{
    int r;
    if (!fakedev_is_fd(fd)) {
        errno = EBADF;
        return -1;
    }
    if (S.streaming) {
        S.rep.closed_streaming++;
        logf_("closed while streaming");
    }
    S.streaming = 0;
    /* Client mappings stay valid until munmap, as with vb2. */
    free_buffers();
    r = S.sys.close(S.fd);
    S.fd = -1;
    S.rep.open = 0;
    S.rep.closes++;
    logf_("close");
    return r;
}

int fakedev_ioctl(int fd, unsigned long req, void *arg)
{
    const fakedev_fault *f;
    fmtstate st;
    (void)fd;
    if (!arg) return refuse(EFAULT, "NULL ioctl argument");
    switch (req) {
    case VIDIOC_QUERYCAP: {
        struct v4l2_capability *c = arg;
        uint32_t caps;
        f = fault_at(FD_OP_QUERYCAP);
        if (S.lost) return fail_with(ENODEV);
        if (f) return fail_with(f->err);
        memset(c, 0, sizeof *c);
        snprintf((char *)c->driver, sizeof c->driver, "fakev4l2");
        snprintf((char *)c->card, sizeof c->card, "fake DH-PSF camera");
        snprintf((char *)c->bus_info, sizeof c->bus_info, "platform:fakev4l2");
        c->version = 0x060100;
        caps = S.cfg.no_capture ? V4L2_CAP_VIDEO_OUTPUT
                                : (S.cfg.mplane ? V4L2_CAP_VIDEO_CAPTURE_MPLANE : V4L2_CAP_VIDEO_CAPTURE);
        if (!S.cfg.no_streaming) caps |= V4L2_CAP_STREAMING;
        c->device_caps = caps;
        c->capabilities = caps | V4L2_CAP_DEVICE_CAPS;
        return 0;
    }
    case VIDIOC_ENUM_FMT: {
        struct v4l2_fmtdesc *d = arg;
        f = fault_at(FD_OP_ENUM_FMT);
        if (S.lost) return fail_with(ENODEV);
        if (f) return fail_with(f->err);
        if (S.cfg.enum_fmt_enotty) {
            errno = ENOTTY;
            return -1;
        }
        if (d->type != buf_type()) return refuse(EINVAL, "ENUM_FMT: wrong buffer type");
        if (d->index >= (uint32_t)S.cfg.n_formats) {
            errno = EINVAL; /* the end of the list, not a mistake */
            return -1;
        }
        d->pixelformat = S.cfg.formats[d->index];
        d->flags = 0;
        {
            const mfmt *m = mfmt_find(d->pixelformat);
            snprintf((char *)d->description, sizeof d->description, "%s", m ? m->name : "other");
        }
        return 0;
    }
    case VIDIOC_G_FMT:
    case VIDIOC_S_FMT:
    case VIDIOC_TRY_FMT: {
        struct v4l2_format *fm = arg;
        int set = req == VIDIOC_S_FMT;
        f = fault_at(req == VIDIOC_G_FMT ? FD_OP_G_FMT : FD_OP_S_FMT);
        if (S.lost) return fail_with(ENODEV);
        if (f) return fail_with(f->err);
        if (fm->type != buf_type()) return refuse(EINVAL, "FMT: wrong buffer type");
        if (req == VIDIOC_G_FMT) {
            current_state(&st);
        } else {
            uint32_t want = S.cfg.mplane ? fm->fmt.pix_mp.pixelformat : fm->fmt.pix.pixelformat;
            int w = (int)(S.cfg.mplane ? fm->fmt.pix_mp.width : fm->fmt.pix.width);
            int h = (int)(S.cfg.mplane ? fm->fmt.pix_mp.height : fm->fmt.pix.height);
            if (set && (S.nbuf > 0 || S.streaming)) return refuse(EBUSY, "S_FMT with buffers allocated");
            compute_format(want, w, h, &st);
            if (set) {
                apply_format(&st);
                logf_("S_FMT %s %dx%d stride %zu", st.m->name, st.w, st.h, st.stride[0]);
            }
        }
        fill_format(fm, &st);
        return 0;
    }
    case VIDIOC_REQBUFS: return reqbufs(arg);
    case VIDIOC_QUERYBUF: return querybuf(arg);
    case VIDIOC_QBUF: return qbuf(arg);
    case VIDIOC_DQBUF: return dqbuf(arg);
    case VIDIOC_STREAMON:
    case VIDIOC_STREAMOFF: {
        int on = req == VIDIOC_STREAMON, i;
        f = fault_at(on ? FD_OP_STREAMON : FD_OP_STREAMOFF);
        if (!on) {
            /* Even a failing STREAMOFF ends streaming for the client's books. */
            S.streaming = 0;
            for (i = 0; i < S.nbuf; i++) S.buf[i].queued = 0;
            S.qerror = 0;
            sync_event();
        }
        if (S.lost) return fail_with(ENODEV);
        if (f) return fail_with(f->err);
        if (*(const uint32_t *)arg != buf_type()) return refuse(EINVAL, "STREAMON/OFF: wrong buffer type");
        if (on) {
            if (S.nbuf == 0) return refuse(EINVAL, "STREAMON without buffers");
            S.streaming = 1;
            S.t0 = now_s();
            S.seq = S.cfg.seq_start;
            S.delivered_any = 0;
        }
        S.rep.streaming = S.streaming;
        logf_("%s", on ? "STREAMON" : "STREAMOFF");
        sync_event();
        return 0;
    }
    default: errno = ENOTTY; return -1;
    }
}

void *fakedev_mmap(void *addr, size_t len, int prot, int flags, int fd, int64_t off)
{
    const fakedev_fault *f = fault_at(FD_OP_MMAP);
    int i, p;
    void *m;
    (void)fd;
    if (S.lost) {
        errno = ENODEV;
        return MAP_FAILED;
    }
    if (f) {
        errno = f->err;
        return MAP_FAILED;
    }
    if (!(flags & MAP_SHARED) || !(prot & PROT_READ)) {
        refuse(EINVAL, "mmap needs MAP_SHARED and PROT_READ");
        return MAP_FAILED;
    }
    for (i = 0; i < S.nbuf; i++)
        for (p = 0; p < S.nplanes; p++)
            if (off >= 0 && (uint64_t)off == (uint64_t)cookie(i, p)) {
                fbuf *b = &S.buf[i];
                if (len == 0 || len > round_up(b->len[p], (int)sysconf(_SC_PAGESIZE))) {
                    refuse(EINVAL, "mmap length beyond the buffer");
                    return MAP_FAILED;
                }
                if (S.nmaps >= (int)(sizeof S.maps / sizeof S.maps[0])) {
                    errno = ENOMEM;
                    return MAP_FAILED;
                }
                m = S.sys.mmap(addr, len, prot & (PROT_READ | PROT_WRITE), MAP_SHARED, b->memfd, (int64_t)b->off[p]);
                if (m == MAP_FAILED) return m;
                S.maps[S.nmaps].addr = m;
                S.maps[S.nmaps].len = len;
                S.nmaps++;
                S.rep.maps++;
                S.rep.mappings = S.nmaps;
                return m;
            }
    refuse(EINVAL, "mmap offset is no buffer's");
    return MAP_FAILED;
}

int fakedev_munmap(void *addr, size_t len)
{
    int i;
    for (i = 0; i < S.nmaps; i++)
        if (S.maps[i].addr == addr) {
            if (len != S.maps[i].len) logf_("munmap length %zu differs from the mapping's %zu", len, S.maps[i].len);
            S.maps[i] = S.maps[--S.nmaps];
            S.rep.unmaps++;
            S.rep.mappings = S.nmaps;
            return S.sys.munmap(addr, len);
        }
    errno = EINVAL;
    return -1;
}

static short revents_of(short events)
{
    if (S.lost) return POLLERR | POLLHUP;
    if (!S.streaming || S.qerror) return POLLERR;
    if (ready()) return (short)(events & (POLLIN | POLLRDNORM));
    return 0;
}

int fakedev_poll(struct pollfd *fds, nfds_t n, int timeout)
{
    const fakedev_fault *f = fault_at(FD_OP_POLL);
    double deadline = timeout >= 0 ? now_s() + timeout / 1000.0 : 0;
    nfds_t i;
    if (f) {
        errno = f->err;
        return -1;
    }
    for (;;) {
        int count = 0, r, t = timeout, mine = 0;
        sync_event();
        for (i = 0; i < n; i++)
            if (fakedev_is_fd(fds[i].fd) && revents_of(fds[i].events)) mine = 1;
        if (timeout >= 0) {
            double left = deadline - now_s();
            t = left <= 0 ? 0 : (int)(left * 1000.0 + 0.999);
        }
        if (mine) {
            t = 0;
        } else if (S.streaming && S.cfg.fps > 0 && oldest_queued() >= 0) {
            /* wake up when the next frame is due */
            int due = (int)((due_of(oldest_queued(), NULL) - now_s()) * 1000.0 + 0.999);
            if (due < 0) due = 0;
            if (t < 0 || due < t) t = due;
        }
        r = S.sys.poll(fds, n, t);
        if (r < 0) return r;
        for (i = 0; i < n; i++) {
            if (fakedev_is_fd(fds[i].fd)) fds[i].revents = revents_of(fds[i].events);
            count += fds[i].revents != 0;
        }
        if (count > 0) return count;
        if (timeout >= 0 && now_s() >= deadline) return 0;
    }
}

void fakedev_get_report(fakedev_report *r)
{
    S.rep.lost = S.lost;
    S.rep.streaming = S.streaming;
    S.rep.mappings = S.nmaps;
    *r = S.rep;
}

int fakedev_leaks(char *msg, size_t cap)
{
    if (S.fd >= 0) {
        snprintf(msg, cap, "the device is still open");
        return 1;
    }
    if (S.nmaps > 0) {
        snprintf(msg, cap, "%d buffer mapping%s never unmapped", S.nmaps, S.nmaps == 1 ? "" : "s");
        return 1;
    }
    if (S.rep.closed_streaming > 0) {
        snprintf(msg, cap, "closed while streaming (no VIDIOC_STREAMOFF)");
        return 1;
    }
    if (msg && cap) msg[0] = '\0';
    return 0;
}
