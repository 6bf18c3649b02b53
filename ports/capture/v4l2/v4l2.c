/* V4L2 capture backend (ports/capture/v4l2/dhpsf_v4l2.h, include/dhpsf/capture.h).
 *
 * Memory-mapped streaming I/O, single- and multi-planar, on a non-blocking
 * fd: poll with a deadline, then DQBUF. Everything the driver returns from
 * S_FMT/G_FMT/REQBUFS/QUERYBUF/DQBUF is what counts, never what was asked.
 * Every failure path leaves no mapping and no open fd behind. */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include <linux/videodev2.h>

#include "dhpsf_v4l2.h"
#include "capture_ops.h"

/* Older headers (Debian bookworm's 6.1) lack some packed formats. */
#ifndef V4L2_PIX_FMT_Y12P
#define V4L2_PIX_FMT_Y12P v4l2_fourcc('Y', '1', '2', 'P')
#endif
#ifndef V4L2_PIX_FMT_Y10P
#define V4L2_PIX_FMT_Y10P v4l2_fourcc('Y', '1', '0', 'P')
#endif

/* pixfmt.h spells the fourccs without Linux headers: they must agree. */
#define SAME(a, b) typedef char same_##a[(DHPSF_PIX_##a == V4L2_PIX_FMT_##b) ? 1 : -1]
SAME(GREY, GREY);
SAME(Y10, Y10);
SAME(Y12, Y12);
SAME(Y16, Y16);
SAME(Y10P, Y10P);
SAME(Y12P, Y12P);
SAME(YUYV, YUYV);
SAME(UYVY, UYVY);
SAME(NV12, NV12);
SAME(NV21, NV21);
SAME(NV12M, NV12M);
SAME(NV21M, NV21M);
SAME(RGB24, RGB24);
SAME(BGR24, BGR24);
SAME(SRGGB8, SRGGB8);
SAME(SBGGR8, SBGGR8);
SAME(SGRBG10, SGRBG10);
SAME(SRGGB12, SRGGB12);
SAME(SBGGR16, SBGGR16);
SAME(SRGGB10P, SRGGB10P);
SAME(SGRBG12P, SGRBG12P);

#define MAX_BUFFERS 32
#define DEFAULT_BUFFERS 4
#define MIN_ASKED 3
#define MIN_GRANTED 2
#define ERRLEN 256

typedef struct {
    void *start[DHPSF_CAPTURE_MAX_PLANES];
    size_t length[DHPSF_CAPTURE_MAX_PLANES];
    int queued;      /* owned by the driver */
} buffer;

typedef struct {
    dhpsf_capture base; /* first: the generic layer casts */
    dhpsf_v4l2_sys sys;
    int fd;
    int mplane;
    uint32_t type;      /* V4L2_BUF_TYPE_VIDEO_CAPTURE(_MPLANE) */
    int streaming;
    int lost;
    int have_seq;
    uint32_t last_seq;
    const volatile sig_atomic_t *cancel;
    const dhpsf_pixfmt_info *pf;
    buffer buf[MAX_BUFFERS];
    int nbuf;
    dhpsf_capture_info info;
    dhpsf_capture_stats stats;
    char path[128];
    char err[ERRLEN];
} v4l2_cap;

/* ------------------------------------------------------ system calls */

static int libc_open(const char *path, int flags) { return open(path, flags); }
static int libc_close(int fd) { return close(fd); }
static int libc_ioctl(int fd, unsigned long req, void *arg) { return ioctl(fd, req, arg); }
static void *libc_mmap(void *a, size_t n, int prot, int flags, int fd, off_t off)
{
    return mmap(a, n, prot, flags, fd, off);
}
static int libc_munmap(void *a, size_t n) { return munmap(a, n); }
static int libc_poll(struct pollfd *f, nfds_t n, int t) { return poll(f, n, t); }

static const dhpsf_v4l2_sys libc_sys = {libc_open, libc_close, libc_ioctl, libc_mmap, libc_munmap, libc_poll};

const dhpsf_v4l2_sys *dhpsf_v4l2_libc(void) { return &libc_sys; }

/* ------------------------------------------------------------ helpers */

static void set_err(v4l2_cap *c, const char *fmt, ...)
{
    va_list ap;
    int n = snprintf(c->err, sizeof c->err, "%s: ", c->path);
    va_start(ap, fmt);
    if (n > 0 && (size_t)n < sizeof c->err) vsnprintf(c->err + n, sizeof c->err - (size_t)n, fmt, ap);
    va_end(ap);
}

/* ioctl, retried while interrupted. */
static int xioctl(v4l2_cap *c, unsigned long req, void *arg)
{
    int r;
    for (;;) {
        r = c->sys.ioctl(c->fd, req, arg);
        if (r != -1 || errno != EINTR) return r;
        c->stats.retried_eintr++;
    }
}

static int is_lost_errno(int e) { return e == ENODEV || e == EIO || e == ENXIO; }

static dhpsf_err device_lost(v4l2_cap *c, const char *what, int e)
{
    c->lost = 1;
    set_err(c, "device lost (%s: %s) after %llu frames", what, strerror(e),
            (unsigned long long)c->stats.delivered);
    return DHPSF_ERR_DEVICE_LOST;
}

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static void fourcc_text(uint32_t f, char out[5])
{
    int i;
    for (i = 0; i < 4; i++) {
        unsigned char ch = (unsigned char)(f >> (8 * i));
        out[i] = (ch >= 32 && ch < 127) ? (char)ch : '?';
    }
    out[4] = '\0';
    for (i = 3; i > 0 && out[i] == ' '; i--) out[i] = '\0';
}

static void copy_str(char *dst, size_t cap, const unsigned char *src, size_t srclen)
{
    size_t n = 0;
    while (n + 1 < cap && n < srclen && src[n]) {
        dst[n] = (char)src[n];
        n++;
    }
    dst[n] = '\0';
}

/* Unmaps every buffer; closes the fd. */
static void teardown(v4l2_cap *c)
{
    int i, p;
    if (c->streaming) {
        uint32_t type = c->type;
        xioctl(c, VIDIOC_STREAMOFF, &type); /* errors change nothing now */
        c->streaming = 0;
    }
    for (i = 0; i < c->nbuf; i++)
        for (p = 0; p < DHPSF_CAPTURE_MAX_PLANES; p++)
            if (c->buf[i].start[p]) {
                c->sys.munmap(c->buf[i].start[p], c->buf[i].length[p]);
                c->buf[i].start[p] = NULL;
            }
    c->nbuf = 0;
    if (c->fd >= 0) {
        c->sys.close(c->fd);
        c->fd = -1;
    }
}

/* ---------------------------------------------------------- negotiation */

static int wanted(const uint32_t *list, int n, uint32_t f)
{
    int i;
    for (i = 0; i < n; i++)
        if (list[i] == f) return 1;
    return 0;
}

static void enum_formats(v4l2_cap *c)
{
    struct v4l2_fmtdesc d;
    int i;
    c->info.n_offered = 0;
    for (i = 0; i < DHPSF_CAPTURE_MAX_OFFERED; i++) {
        memset(&d, 0, sizeof d);
        d.index = (uint32_t)i;
        d.type = c->type;
        if (xioctl(c, VIDIOC_ENUM_FMT, &d) != 0) break;
        c->info.offered[c->info.n_offered++] = d.pixelformat;
    }
}

/* Reads the driver's current format into info. 0, or -1 with errno. */
static int read_format(v4l2_cap *c, struct v4l2_format *f)
{
    memset(f, 0, sizeof *f);
    f->type = c->type;
    return xioctl(c, VIDIOC_G_FMT, f);
}

/* 1 = format set and accepted, 0 = the driver would not give it, < 0 = error (set). */
static int try_format(v4l2_cap *c, const dhpsf_capture_config *cfg, uint32_t want)
{
    const dhpsf_pixfmt_info *pf = dhpsf_pixfmt_find(want);
    struct v4l2_format f;
    uint32_t got, field, w, h;
    int p, np;
    char a[5];
    if (read_format(c, &f) != 0) {
        set_err(c, "VIDIOC_G_FMT: %s", strerror(errno));
        return is_lost_errno(errno) ? DHPSF_ERR_DEVICE_LOST : DHPSF_ERR_IO;
    }
    /* 0x0 keeps the driver's current size. */
    if (c->mplane) {
        if (cfg->width > 0 && cfg->height > 0) {
            f.fmt.pix_mp.width = (uint32_t)cfg->width;
            f.fmt.pix_mp.height = (uint32_t)cfg->height;
        }
        f.fmt.pix_mp.pixelformat = want;
        f.fmt.pix_mp.field = V4L2_FIELD_NONE;
        f.fmt.pix_mp.num_planes = (uint8_t)pf->mem_planes;
        for (p = 0; p < VIDEO_MAX_PLANES; p++) {
            f.fmt.pix_mp.plane_fmt[p].bytesperline = 0; /* the driver's choice */
            f.fmt.pix_mp.plane_fmt[p].sizeimage = 0;
        }
    } else {
        if (cfg->width > 0 && cfg->height > 0) {
            f.fmt.pix.width = (uint32_t)cfg->width;
            f.fmt.pix.height = (uint32_t)cfg->height;
        }
        f.fmt.pix.pixelformat = want;
        f.fmt.pix.field = V4L2_FIELD_NONE;
        f.fmt.pix.bytesperline = 0;
        f.fmt.pix.sizeimage = 0;
    }
    if (xioctl(c, VIDIOC_S_FMT, &f) != 0) {
        if (errno == EINVAL) return 0; /* some drivers refuse instead of substituting */
        fourcc_text(want, a);
        set_err(c, "VIDIOC_S_FMT %s: %s", a,
                errno == EBUSY ? "device busy (another program streams from it?)" : strerror(errno));
        return is_lost_errno(errno) ? DHPSF_ERR_DEVICE_LOST : DHPSF_ERR_IO;
    }
    /* What is set now is what counts. */
    if (read_format(c, &f) != 0) {
        set_err(c, "VIDIOC_G_FMT: %s", strerror(errno));
        return is_lost_errno(errno) ? DHPSF_ERR_DEVICE_LOST : DHPSF_ERR_IO;
    }
    got = c->mplane ? f.fmt.pix_mp.pixelformat : f.fmt.pix.pixelformat;
    if (got != want) return 0;
    w = c->mplane ? f.fmt.pix_mp.width : f.fmt.pix.width;
    h = c->mplane ? f.fmt.pix_mp.height : f.fmt.pix.height;
    field = c->mplane ? f.fmt.pix_mp.field : f.fmt.pix.field;
    fourcc_text(want, a);
    if (w < 1 || h < 1 || w > 65536 || h > 65536) {
        set_err(c, "driver set an impossible size %ux%u for %s", (unsigned)w, (unsigned)h, a);
        return DHPSF_ERR_FORMAT;
    }
    if (field == V4L2_FIELD_TOP || field == V4L2_FIELD_BOTTOM || field == V4L2_FIELD_ALTERNATE) {
        set_err(c, "%s: the driver delivers single fields (field %u), not frames", a, (unsigned)field);
        return DHPSF_ERR_FORMAT;
    }
    np = c->mplane ? f.fmt.pix_mp.num_planes : 1;
    if (np != pf->mem_planes) {
        set_err(c, "%s: driver uses %d buffer planes, the format has %d", a, np, pf->mem_planes);
        return DHPSF_ERR_FORMAT;
    }
    c->pf = pf;
    c->info.fourcc = want;
    c->info.width = (int)w;
    c->info.height = (int)h;
    c->info.mem_planes = np;
    for (p = 0; p < np; p++) {
        size_t bpl = c->mplane ? f.fmt.pix_mp.plane_fmt[p].bytesperline : f.fmt.pix.bytesperline;
        size_t size = c->mplane ? f.fmt.pix_mp.plane_fmt[p].sizeimage : f.fmt.pix.sizeimage;
        size_t line = dhpsf_pixfmt_line_bytes(pf, (int)w);
        /* bytesperline 0: the driver has no padding to report */
        if (bpl == 0) bpl = p == 0 ? line : c->info.stride[0];
        if (bpl < line) {
            set_err(c, "%s %ux%u: driver stride %zu is below one row (%zu bytes)", a, (unsigned)w,
                    (unsigned)h, bpl, line);
            return DHPSF_ERR_SIZE;
        }
        c->info.stride[p] = bpl;
        c->info.frame_bytes[p] = dhpsf_pixfmt_frame_bytes(pf, p, (int)w, (int)h, bpl);
        if (c->info.frame_bytes[p] == 0) {
            set_err(c, "%s %ux%u: plane %d stride %zu is too small", a, (unsigned)w, (unsigned)h, p, bpl);
            return DHPSF_ERR_SIZE;
        }
        if (size != 0 && size < c->info.frame_bytes[p]) {
            set_err(c, "%s %ux%u: driver sizeimage %zu is below the %zu bytes of a frame", a, (unsigned)w,
                    (unsigned)h, size, c->info.frame_bytes[p]);
            return DHPSF_ERR_SIZE;
        }
        c->info.plane_size[p] = size ? size : c->info.frame_bytes[p];
    }
    return 1;
}

static int negotiate(v4l2_cap *c, const dhpsf_capture_config *cfg)
{
    const uint32_t *list = cfg->formats;
    int n = cfg->n_formats, i, r, tried = 0;
    char a[5], have[5 * DHPSF_CAPTURE_MAX_OFFERED + 1] = "";
    if (!list) list = dhpsf_capture_default_formats(&n);
    for (i = 0; i < n; i++) {
        if (!dhpsf_pixfmt_find(list[i])) {
            fourcc_text(list[i], a);
            set_err(c, "pixel format '%s' is not one dhpsf can convert", a);
            return DHPSF_ERR_FORMAT;
        }
    }
    enum_formats(c);
    for (i = 0; i < n; i++) {
        /* An empty list: ENUM_FMT unsupported (some shims); try them all. */
        if (c->info.n_offered > 0 && !wanted(c->info.offered, c->info.n_offered, list[i])) continue;
        tried++;
        r = try_format(c, cfg, list[i]);
        if (r == 1) return DHPSF_OK;
        if (r < 0) return r;
    }
    for (i = 0; i < c->info.n_offered; i++) {
        fourcc_text(c->info.offered[i], a);
        strcat(have, i ? " " : "");
        strcat(have, a);
    }
    if (cfg->formats && n == 1) {
        fourcc_text(list[0], a);
        set_err(c, "the device does not capture %s (it offers: %s)", a, c->info.n_offered ? have : "nothing listed");
    } else {
        set_err(c, "no pixel format dhpsf can use (device offers: %s%s)", c->info.n_offered ? have : "nothing listed",
                tried ? "" : "; none of them is supported");
    }
    return DHPSF_ERR_FORMAT;
}

/* -------------------------------------------------------------- buffers */

static void fill_buf(const v4l2_cap *c, struct v4l2_buffer *b, struct v4l2_plane *planes, uint32_t index)
{
    memset(b, 0, sizeof *b);
    b->type = c->type;
    b->memory = V4L2_MEMORY_MMAP;
    b->index = index;
    if (c->mplane) {
        memset(planes, 0, sizeof(struct v4l2_plane) * VIDEO_MAX_PLANES);
        b->m.planes = planes;
        b->length = VIDEO_MAX_PLANES;
    }
}

static dhpsf_err map_buffers(v4l2_cap *c, int asked)
{
    struct v4l2_requestbuffers rb;
    int i, p;
    memset(&rb, 0, sizeof rb);
    rb.count = (uint32_t)asked;
    rb.type = c->type;
    rb.memory = V4L2_MEMORY_MMAP;
    if (xioctl(c, VIDIOC_REQBUFS, &rb) != 0) {
        set_err(c, "VIDIOC_REQBUFS: %s", errno == EINVAL ? "no memory-mapped streaming" : strerror(errno));
        return is_lost_errno(errno) ? DHPSF_ERR_DEVICE_LOST : DHPSF_ERR_IO;
    }
    if (rb.count < MIN_GRANTED || rb.count > MAX_BUFFERS) {
        set_err(c, "driver granted %u buffers (asked %d; %d..%d usable)", (unsigned)rb.count, asked, MIN_GRANTED,
                MAX_BUFFERS);
        /* A count above the limit was allocated: give it back. */
        if (rb.count > 0) {
            rb.count = 0;
            xioctl(c, VIDIOC_REQBUFS, &rb);
        }
        return DHPSF_ERR_IO;
    }
    c->nbuf = (int)rb.count;
    for (i = 0; i < c->nbuf; i++) {
        struct v4l2_buffer b;
        struct v4l2_plane pl[VIDEO_MAX_PLANES];
        int np;
        fill_buf(c, &b, pl, (uint32_t)i);
        if (xioctl(c, VIDIOC_QUERYBUF, &b) != 0) {
            set_err(c, "VIDIOC_QUERYBUF %d: %s", i, strerror(errno));
            return is_lost_errno(errno) ? DHPSF_ERR_DEVICE_LOST : DHPSF_ERR_IO;
        }
        np = c->mplane ? (int)b.length : 1;
        if (np != c->info.mem_planes) {
            set_err(c, "buffer %d has %d planes, the format %d", i, np, c->info.mem_planes);
            return DHPSF_ERR_IO;
        }
        for (p = 0; p < np; p++) {
            size_t len = c->mplane ? pl[p].length : b.length;
            off_t off = (off_t)(c->mplane ? pl[p].m.mem_offset : b.m.offset);
            void *m;
            if (len < c->info.frame_bytes[p]) {
                set_err(c, "buffer %d plane %d holds %zu bytes, a frame needs %zu", i, p, len,
                        c->info.frame_bytes[p]);
                return DHPSF_ERR_SIZE;
            }
            m = c->sys.mmap(NULL, len, PROT_READ, MAP_SHARED, c->fd, off);
            if (m == MAP_FAILED) {
                set_err(c, "mmap of buffer %d (%zu bytes): %s", i, len, strerror(errno));
                return is_lost_errno(errno) ? DHPSF_ERR_DEVICE_LOST : DHPSF_ERR_IO;
            }
            c->buf[i].start[p] = m;
            c->buf[i].length[p] = len;
        }
    }
    c->info.buffers = c->nbuf;
    return DHPSF_OK;
}

static dhpsf_err queue(v4l2_cap *c, int index)
{
    struct v4l2_buffer b;
    struct v4l2_plane pl[VIDEO_MAX_PLANES];
    fill_buf(c, &b, pl, (uint32_t)index);
    if (c->mplane) b.length = (uint32_t)c->info.mem_planes;
    if (xioctl(c, VIDIOC_QBUF, &b) != 0) {
        if (is_lost_errno(errno)) return device_lost(c, "VIDIOC_QBUF", errno);
        set_err(c, "VIDIOC_QBUF %d: %s", index, strerror(errno));
        return DHPSF_ERR_IO;
    }
    c->buf[index].queued = 1;
    return DHPSF_OK;
}

/* ------------------------------------------------------------------ ops */

static const dhpsf_capture_info *op_info(const dhpsf_capture *cap) { return &((const v4l2_cap *)cap)->info; }

static const dhpsf_capture_stats *op_stats(const dhpsf_capture *cap) { return &((const v4l2_cap *)cap)->stats; }

static const char *op_error(const dhpsf_capture *cap) { return ((const v4l2_cap *)cap)->err; }

static dhpsf_err op_start(dhpsf_capture *cap)
{
    v4l2_cap *c = (v4l2_cap *)cap;
    uint32_t type = c->type;
    int i;
    dhpsf_err e;
    if (c->lost) return DHPSF_ERR_DEVICE_LOST;
    if (c->streaming) return DHPSF_OK;
    for (i = 0; i < c->nbuf; i++)
        if (!c->buf[i].queued && (e = queue(c, i)) != DHPSF_OK) return e;
    if (xioctl(c, VIDIOC_STREAMON, &type) != 0) {
        if (is_lost_errno(errno)) return device_lost(c, "VIDIOC_STREAMON", errno);
        set_err(c, "VIDIOC_STREAMON: %s", strerror(errno));
        return DHPSF_ERR_IO;
    }
    c->streaming = 1;
    c->have_seq = 0;
    return DHPSF_OK;
}

static dhpsf_err op_stop(dhpsf_capture *cap)
{
    v4l2_cap *c = (v4l2_cap *)cap;
    uint32_t type = c->type;
    int i, r;
    if (!c->streaming) return DHPSF_OK;
    r = xioctl(c, VIDIOC_STREAMOFF, &type);
    /* Off either way: the driver owns no buffer after STREAMOFF, and a lost
     * device owns nothing at all. */
    c->streaming = 0;
    for (i = 0; i < c->nbuf; i++) c->buf[i].queued = 0;
    if (r != 0) {
        if (is_lost_errno(errno)) return device_lost(c, "VIDIOC_STREAMOFF", errno);
        set_err(c, "VIDIOC_STREAMOFF: %s", strerror(errno));
        return DHPSF_ERR_IO;
    }
    return DHPSF_OK;
}

static void op_close(dhpsf_capture *cap)
{
    v4l2_cap *c = (v4l2_cap *)cap;
    teardown(c);
    free(c);
}

/* The buffer's payload in each plane, or 0 when the frame is short. */
static int payload(v4l2_cap *c, const struct v4l2_buffer *b, const struct v4l2_plane *pl, dhpsf_capture_frame *f)
{
    int p, np = c->info.mem_planes;
    const buffer *bb = &c->buf[b->index];
    for (p = 0; p < np; p++) {
        size_t used = c->mplane ? pl[p].bytesused : b->bytesused;
        size_t off = c->mplane ? pl[p].data_offset : 0;
        /* bytesused counts data_offset; never trust it past the mapping */
        if (used > bb->length[p]) used = bb->length[p];
        if (off > used || used - off < c->info.frame_bytes[p]) return 0;
        f->plane[p].data = (const uint8_t *)bb->start[p] + off;
        f->plane[p].stride = c->info.stride[p];
        f->plane[p].bytesused = used - off;
    }
    return 1;
}

static int op_next(dhpsf_capture *cap, dhpsf_capture_frame *frame, int timeout_ms)
{
    v4l2_cap *c = (v4l2_cap *)cap;
    const int64_t deadline = timeout_ms >= 0 ? now_ns() + (int64_t)timeout_ms * 1000000 : 0;
    int i, queued = 0, spins;
    if (c->lost) return DHPSF_ERR_DEVICE_LOST;
    if (!c->streaming) {
        set_err(c, "not streaming");
        return DHPSF_ERR_STATE;
    }
    for (i = 0; i < c->nbuf; i++) queued += c->buf[i].queued;
    if (queued == 0) {
        set_err(c, "every buffer is held by the caller: release frames first");
        return DHPSF_ERR_STATE;
    }
    for (spins = 0;; spins++) {
        struct pollfd pfd;
        struct v4l2_buffer b;
        struct v4l2_plane pl[VIDEO_MAX_PLANES];
        dhpsf_capture_frame f;
        int r, wait = -1;
        uint32_t seq;
        dhpsf_err e;
        if (c->cancel && *c->cancel) return DHPSF_CAPTURE_CANCELLED;
        /* Retries (interrupts, spurious wake-ups, bad frames) end at the deadline too. */
        if (spins > 0 && timeout_ms >= 0 && now_ns() >= deadline) {
            c->stats.timeouts++;
            set_err(c, "no good frame within %d ms", timeout_ms);
            return DHPSF_CAPTURE_TIMEOUT;
        }
        if (timeout_ms >= 0) {
            int64_t left = deadline - now_ns();
            wait = left <= 0 ? 0 : (int)((left + 999999) / 1000000);
        }
        pfd.fd = c->fd;
        pfd.events = POLLIN;
        pfd.revents = 0;
        r = c->sys.poll(&pfd, 1, wait);
        if (r < 0) {
            if (errno == EINTR) {
                c->stats.retried_eintr++;
                continue;
            }
            if (errno == EAGAIN) {
                c->stats.retried_eagain++;
                continue;
            }
            set_err(c, "poll: %s", strerror(errno));
            return DHPSF_ERR_IO;
        }
        if (r == 0) {
            c->stats.timeouts++;
            set_err(c, "no frame within %d ms", timeout_ms);
            return DHPSF_CAPTURE_TIMEOUT;
        }
        if (pfd.revents & POLLNVAL) {
            set_err(c, "poll: the device fd is not open");
            return DHPSF_ERR_IO;
        }
        fill_buf(c, &b, pl, 0);
        if (xioctl(c, VIDIOC_DQBUF, &b) != 0) {
            if (errno == EAGAIN) {
                /* An error condition that DQBUF does not explain is a dead device. */
                if (pfd.revents & (POLLERR | POLLHUP)) return device_lost(c, "poll", ENODEV);
                c->stats.retried_eagain++;
                continue;
            }
            if (is_lost_errno(errno)) return device_lost(c, "VIDIOC_DQBUF", errno);
            set_err(c, "VIDIOC_DQBUF: %s", strerror(errno));
            return DHPSF_ERR_IO;
        }
        if (b.index >= (uint32_t)c->nbuf || !c->buf[b.index].queued) {
            set_err(c, "VIDIOC_DQBUF returned buffer %u, which is not queued", (unsigned)b.index);
            return DHPSF_ERR_IO;
        }
        c->buf[b.index].queued = 0;
        seq = b.sequence;
        if (c->have_seq) {
            /* modulo 2^32, so the counter wraps without a gap; a number seen
             * again (delta 0) or one behind (a driver that restarted its
             * count) drops nothing: only a forward jump counts */
            uint32_t delta = seq - c->last_seq;
            if (delta > 1u && delta < 0x80000000u) c->stats.dropped += delta - 1u;
        }
        c->have_seq = 1;
        c->last_seq = seq;
        memset(&f, 0, sizeof f);
        if ((b.flags & V4L2_BUF_FLAG_ERROR) || !payload(c, &b, pl, &f)) {
            if (b.flags & V4L2_BUF_FLAG_ERROR) c->stats.skipped_error++;
            else c->stats.skipped_short++;
            if ((e = queue(c, (int)b.index)) != DHPSF_OK) return e;
            continue;
        }
        f.fourcc = c->info.fourcc;
        f.width = c->info.width;
        f.height = c->info.height;
        f.mem_planes = c->info.mem_planes;
        f.sequence = seq;
        f.timestamp_ns = (int64_t)b.timestamp.tv_sec * 1000000000 + (int64_t)b.timestamp.tv_usec * 1000;
        if ((b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC)
            f.flags |= DHPSF_FRAME_TS_MONOTONIC;
        f.index = (int)b.index;
        c->stats.delivered++;
        *frame = f;
        return DHPSF_OK;
    }
}

static dhpsf_err op_release(dhpsf_capture *cap, const dhpsf_capture_frame *frame)
{
    v4l2_cap *c = (v4l2_cap *)cap;
    if (frame->index < 0 || frame->index >= c->nbuf || c->buf[frame->index].queued) {
        set_err(c, "release of buffer %d, which the caller does not hold", frame->index);
        return DHPSF_ERR_ARG;
    }
    /* After stop (or loss) the buffer waits for the next start. */
    if (!c->streaming || c->lost) return c->lost ? DHPSF_ERR_DEVICE_LOST : DHPSF_OK;
    return queue(c, frame->index);
}

static const dhpsf_capture_ops v4l2_ops = {op_info, op_start, op_next, op_release,
                                           op_stop, op_close, op_stats, op_error};

/* ----------------------------------------------------------------- open */

dhpsf_err dhpsf_v4l2_open(dhpsf_capture **cap, const char *device, const dhpsf_capture_config *cfg_in,
                          const dhpsf_v4l2_sys *sys, char *err, size_t errlen)
{
    dhpsf_capture_config cfg;
    struct v4l2_capability qc;
    uint32_t caps;
    v4l2_cap *c;
    dhpsf_err e;
    int asked;
    if (err && errlen) err[0] = '\0';
    if (cap) *cap = NULL;
    if (!cap || !device || !device[0]) {
        if (err && errlen) snprintf(err, errlen, "no device given");
        return DHPSF_ERR_ARG;
    }
    if (cfg_in) {
        cfg = *cfg_in;
    } else {
        memset(&cfg, 0, sizeof cfg);
    }
    if (sys && (!sys->open || !sys->close || !sys->ioctl || !sys->mmap || !sys->munmap || !sys->poll)) {
        if (err && errlen) snprintf(err, errlen, "%s: incomplete system call table", device);
        return DHPSF_ERR_ARG;
    }
    if (cfg.width < 0 || cfg.height < 0 || cfg.buffers < 0 || cfg.buffers > MAX_BUFFERS || cfg.n_formats < 0 ||
        (cfg.formats && cfg.n_formats == 0)) {
        if (err && errlen) snprintf(err, errlen, "%s: bad capture configuration", device);
        return DHPSF_ERR_ARG;
    }
    c = (v4l2_cap *)calloc(1, sizeof *c);
    if (!c) {
        if (err && errlen) snprintf(err, errlen, "%s: out of memory", device);
        return DHPSF_ERR_IO;
    }
    c->base.ops = &v4l2_ops;
    c->sys = sys ? *sys : libc_sys;
    c->fd = -1;
    c->cancel = cfg.cancel;
    c->info.backend = DHPSF_CAPTURE_V4L2;
    snprintf(c->path, sizeof c->path, "%s", device);

    c->fd = c->sys.open(device, O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (c->fd < 0) {
        set_err(c, "cannot open: %s", strerror(errno));
        e = DHPSF_ERR_IO;
        goto fail;
    }
    memset(&qc, 0, sizeof qc);
    if (xioctl(c, VIDIOC_QUERYCAP, &qc) != 0) {
        set_err(c, "not a V4L2 device (VIDIOC_QUERYCAP: %s)", strerror(errno));
        e = DHPSF_ERR_IO;
        goto fail;
    }
    copy_str(c->info.driver, sizeof c->info.driver, qc.driver, sizeof qc.driver);
    copy_str(c->info.card, sizeof c->info.card, qc.card, sizeof qc.card);
    copy_str(c->info.bus, sizeof c->info.bus, qc.bus_info, sizeof qc.bus_info);
    caps = (qc.capabilities & V4L2_CAP_DEVICE_CAPS) ? qc.device_caps : qc.capabilities;
    if (caps & V4L2_CAP_VIDEO_CAPTURE) {
        c->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    } else if (caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE) {
        c->type = V4L2_BUF_TYPE_VIDEO_CAPTURE_MPLANE;
        c->mplane = 1;
    } else {
        set_err(c, "not a video capture device (driver '%s', card '%s')", c->info.driver, c->info.card);
        e = DHPSF_ERR_IO;
        goto fail;
    }
    c->info.multiplanar = c->mplane;
    if (!(caps & V4L2_CAP_STREAMING)) {
        set_err(c, "no streaming I/O (driver '%s', card '%s')", c->info.driver, c->info.card);
        e = DHPSF_ERR_IO;
        goto fail;
    }
    e = negotiate(c, &cfg);
    if (e) goto fail;
    asked = cfg.buffers ? cfg.buffers : DEFAULT_BUFFERS;
    if (asked < MIN_ASKED) asked = MIN_ASKED;
    e = map_buffers(c, asked);
    if (e) goto fail;
    *cap = &c->base;
    return DHPSF_OK;
fail:
    if (err && errlen) snprintf(err, errlen, "%s", c->err);
    teardown(c);
    free(c);
    return e;
}
